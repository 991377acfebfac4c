"""The public callables the registry (tests/api_registry.py) does not call, each with the
reason. Three rules exclude by what a callable is (an exception, an enum or a Protocol: no
input to probe; a command of twr.cli: it takes argv strings, probed over the option table by
tests/test_bad_input_options.py and the command corpus of tests/test_bad_input.py); every
other exclusion is named below under its reason."""

from __future__ import annotations

import enum
import inspect

__all__ = ["exclusion_reason", "EXCLUDED"]

NO_NUMBERS = "takes no number, array, robot or spec: names, paths, text, flags or nothing"
RECORD = (
    "a result record or data table the library fills from what it computed, read or "
    "validated (a Trajectory, a margin set, a certificate, a rule, the options make_config "
    "checked): no input of a user to validate"
)
SEARCH = (
    "a search over many designs or runs (Brent's method, differential evolution): over a "
    "second for one valid call, past the corpus's limit per call; its numbers are probed "
    "through the scenario corpus of the experiments that run it"
)
RESULTS = "takes only result records the library computed (trajectories, rows, metrics)"
TABLES = (
    "reads a parsed TOML table, refused key by key: probed by the robot-file, motor and "
    "sensor corpus of tests/test_bad_input.py"
)
SERIALISE = "serialises any value, NaN included (NaN <-> null is its job)"
EXPERIMENTS = (
    "an experiment's own code: it takes a scenario table that load_scenario validates (the "
    "scenario corpus of tests/test_bad_input.py), and runs for seconds to minutes"
)
BENCH = "a benchmark of twr bench: a fixed workload that runs for seconds to minutes"
TOOLS = "needs the Arm toolchain or the emulator of the firmware's cycle counts"
SOS = (
    "the SOS program (the sos extra, cvxpy): its building blocks take exponent tuples, "
    "monomial indexes and solutions it built itself, and a certificate takes seconds"
)
COVERED = (
    "probed by tests/test_bad_input_api.py over options its signature does not show "
    "(Gymnasium's **options) or with what it needs built once (a compiled firmware, a "
    "Dask cluster)"
)
FIRMWARE = (
    "runs a compiled firmware folder in a child process: its numbers come from "
    "sil_simulate, probed by tests/test_bad_input_api.py"
)
MATPLOTLIB = "draws into matplotlib axes or figures a caller made"
VIDEO = (
    "writes a video through matplotlib's writers (seconds for one valid call); its numbers "
    "are frame_times', which the registry probes"
)
INTERNAL = (
    "the inside of an engine or environment: it takes the spec, the config or the state "
    "arrays that the public call above it validated, on every step"
)

EXCLUDED: dict[str, str] = {
    **dict.fromkeys(
        [
            "twr.params.load_params", "twr.params.preset", "twr.analysis.region.Outcome",
            "twr.design.default_theta_tilde_deg", "twr.design.LFBLaw", "twr.design.lfb_law",
            "twr.figures.animation.load_run", "twr.figures.animation.check_output",
            "twr.firmware.config.c_comment", "twr.firmware.kalman.exported_blocks",
            "twr.firmware.sil.Firmware", "twr.firmware.sil.read_config",
            "twr.firmware.sil_filters.FirmwareEstimator", "twr.firmware.sil_filters.folder_filter",
            "twr.firmware.sil_process.FirmwareProcess", "twr.hardware.contact.accelerations_of",
            "twr.hardware.estimators.Estimator", "twr.hardware.instruments.load_instruments",
            "twr.hardware.motor.load_motor", "twr.interop.sweep.spec.load_spec",
            "twr.interop.sweep.spec.parse_spec", "twr.interop.sweep.store.read_rows",
            "twr.interop.sweep.store.SweepStore", "twr.plants.base.Plant",
            "twr.plants.get_plant", "twr.plants.robot_file_plant",
            "twr.plants.turning.TurningPlant",
            "twr.report.errata_markdown", "twr.report.html.to_html", "twr.report.html.table_cell",
            "twr.robot.robot_preset", "twr.robot.load_robot", "twr.sim.c.binding.available",
            "twr.sim.c.binding.supports", "twr.sim.c.binding.precision_bits",
            "twr.sim.c.reaction.rk4_step_of", "twr.sim.c.sources.csrc_dir",
            "twr.sim.c.sources.source_lists", "twr.sim.c.sources.library_sources",
            "twr.sim.c.sources.controller_sources", "twr.sim.c.sources.tool_csrc_dir",
            "twr.sim.engines.libtwr.unsupported", "twr.sim.engines.libtwr.usable",
            "twr.sim.simulate.memory_limit", "twr.sim.trajectory.load_npz",
            "twr.util.outputs.locked", "twr.util.outputs.output_set",
            "twr.util.outputs.command_output", "twr.util.outputs.command_set",
            "twr.util.outputs.check_output_folder", "twr.util.outputs.carry_over",
            "twr.util.outputs.recover", "twr.util.provenance.package_version",
            "twr.util.provenance.command_line", "twr.util.provenance.provenance",
            "twr.util.webserver.default_dist",
            "twr.util.webserver.host_allowed", "twr.firmware.config.export_sources",
        ],
        NO_NUMBERS,
    ),
    **dict.fromkeys(
        [
            "twr.sim.trajectory.Trajectory", "twr.analysis.claims.ClaimRule",
            "twr.analysis.margins.Margins", "twr.analysis.motor_limits.RecoveryResult",
            "twr.analysis.region.RoaResult", "twr.analysis.sos_region.SosCertificate",
            "twr.controllers.base.ControlOutput", "twr.design.matching.MatchResult",
            "twr.design.pareto.LQRFamily", "twr.figures.compare.Compared",
            "twr.firmware.sil.FirmwareConfig", "twr.firmware.sil.SilResult",
            "twr.hardware.contact_turning.WheelForces", "twr.hardware.contact_turning.SteadyTurn",
            "twr.hardware.instruments.Readings", "twr.interop.sweep.run.SweepRun",
            "twr.sim.loop.EngineResult", "twr.sim.mujoco.MujocoRun",
            "twr.sim.numerics.IntegrationCheck", "twr.sim.slip.SlipRun",
            "twr.interop.gym.config.BalanceConfig", "twr.interop.sweep.spec.SweepSpec",
            "twr.figures.sos_region_plot.RegionPanel",
        ],
        RECORD,
    ),
    **dict.fromkeys(
        [
            "twr.analysis.claims.judge_all", "twr.analysis.judges.verdict_over_families",
            "twr.analysis.metrics.summary", "twr.analysis.region.classify",
            "twr.analysis.region.max_lyapunov_increase", "twr.analysis.sos_region.compare_with_roa",
            "twr.analysis.sos_region.lfb_compare_with_roa", "twr.design.pareto.run_metrics",
            "twr.design.settling_search.settling_text", "twr.figures.compare.metrics_table",
            "twr.figures.plotting.plot_transient",
            "twr.figures.sos_region_plot.certified_regions_figure",
            "twr.firmware.m4_trace.m4_trace_line", "twr.hardware.contact_turning.friction_demands",
            "twr.hardware.estimators.accel_tilt", "twr.interop.sweep.plot.summary_figure",
            "twr.interop.sweep.plot.marginals", "twr.report.write_report",
            "twr.sim.c.binding.step_metrics",
        ],
        RESULTS,
    ),
    **dict.fromkeys(
        [
            "twr.design.matching.match_initial_torque", "twr.design.matching.match_settling_time",
            "twr.design.settling_search.search_fastest_settling",
        ],
        SEARCH,
    ),
    **dict.fromkeys(
        [
            "twr.hardware.instruments.instruments_from_table",
            "twr.hardware.motor.motor_from_table",
            "twr.params.table_values", "twr.params.from_table", "twr.params.check_fields",
            "twr.plants.plant_of_table", "twr.robot.robot_from_data",
        ],
        TABLES,
    ),
    **dict.fromkeys(
        [
            "twr.util.serialise.jsonable", "twr.util.serialise.nan_for_null",
            "twr.util.serialise.dumps", "twr.util.serialise.write_json",
            "twr.util.serialise.read_json", "twr.util.serialise.value_text",
            "twr.util.serialise.write_atomic", "twr.util.serialise.atomic_path",
        ],
        SERIALISE,
    ),
    **dict.fromkeys(
        [
            "twr.bench.roa_states", "twr.bench.run_roa", "twr.bench.bench_all",
            "twr.bench.ecosystem.vector_env_throughput", "twr.bench.ecosystem.sweep_throughput",
            "twr.bench.ecosystem.ecosystem_section", "twr.bench.kernels.callgrind_per_state_step",
            "twr.bench.kernels.law_ns_per_call", "twr.bench.kernels.peak",
            "twr.bench.kernels.c_report_lines", "twr.bench.kernels.machine_description",
            "twr.bench.kernels.deviation_from_numpy", "twr.bench.kernels.numpy_final",
            "twr.bench.kernels.rollout_states", "twr.report.reproduce",
            "twr.bench.kernels.callgrind_per_step", "twr.bench.sensed.sensed_rates",
            "twr.bench.sensed.sensed_callgrind_per_member_step",
            "twr.bench.sensed.sensed_report_lines",
        ],
        BENCH,
    ),
    **dict.fromkeys(
        [
            "twr.firmware.m4.m4_cycle_estimate", "twr.firmware.m4.m4_tool",
            "twr.firmware.m4.m4_sources", "twr.firmware.m4.m4_image",
            "twr.firmware.m4.m4_disassembly", "twr.firmware.m4.m4_instructions",
            "twr.firmware.m4_trace.m4_measure",
        ],
        TOOLS,
    ),
    **dict.fromkeys(
        [
            "twr.analysis.sos.Poly", "twr.analysis.sos.MonomialIndex", "twr.analysis.sos.gram_map",
            "twr.analysis.sos.product_map", "twr.analysis.sos.free_map",
            "twr.analysis.sos.project_gram", "twr.analysis.sos.positive_definite_exact",
            "twr.analysis.sos_region.certify_lqr", "twr.analysis.sos_region.verify_gram",
            "twr.analysis.sos_region.verify_by_sampling",
            "twr.analysis.sos_region.lyapunov_derivative", "twr.analysis.sos_region.certified_mask",
        ],
        SOS,
    ),
    **dict.fromkeys(
        [
            "twr.firmware.sil.sil_simulate", "twr.interop.gym.env.BalanceEnv",
            "twr.interop.gym.vector.BalanceVectorEnv", "twr.interop.sweep.run.run_sweep",
        ],
        COVERED,
    ),
    **dict.fromkeys(
        [
            "twr.firmware.sil.FirmwareController", "twr.firmware.sil_filters.FirmwareFilters",
            "twr.firmware.sil_filters.python_twin",
        ],
        FIRMWARE,
    ),
    # its workers are run_sweep's, whose workers the API corpus probes; it starts a cluster
    "twr.interop.sweep.run.open_client": "starts a Dask cluster of run_sweep's workers, "
    "which tests/test_bad_input_api.py probes (run_sweep workers=...)",
    "twr.figures.animation.save": VIDEO,
    **dict.fromkeys(
        [
            "twr.figures.drawing.RobotArtist", "twr.figures.drawing.draw_robot",
            "twr.figures.plotting.use_symlog_if_wide", "twr.figures.plotting.figure_png",
        ],
        MATPLOTLIB,
    ),
    **dict.fromkeys(
        [
            "twr.sim.engines.libtwr.run", "twr.sim.engines.numpy_rk4.run",
            "twr.sim.engines.scipy_reference.run", "twr.sim.engines.libtwr_sensed.run_sensed",
            "twr.sim.engines.libtwr_sensed.needs_sensed",
            "twr.sim.engines.libtwr_sensed.c_motor",
            "twr.sim.engines.libtwr_sensed.motor_constants", "twr.sim.numerics.rk4_amplification",
            "twr.sim.engines.libtwr_sensed.complementary_constants",
            "twr.sim.engines.observers.step_observers", "twr.sim.numerics.closed_loop_jacobian",
            "twr.sim.numerics.rk4_unstable_modes", "twr.sim.numerics.StiffnessMonitor",
            "twr.sim.numerics.stiff_steps", "twr.sim.stepmetrics.StepAccumulator",
            "twr.sim.stepmetrics.series_metrics", "twr.sim.stepmetrics.record_extras",
            "twr.sim.chunking.run_in_chunks", "twr.sim.chunking.chunk_steps",
            "twr.sim.chunking.lcm", "twr.sim.engines.libtwr_sensed.c_kalman",
            "twr.hardware.estimators.EstimatorRun", "twr.interop.gym.core.reset_options",
            "twr.interop.gym.core.sample_start", "twr.interop.gym.core.advance",
            "twr.interop.gym.core.observation_bounds", "twr.interop.gym.core.observe",
            "twr.interop.gym.core.reward", "twr.interop.gym.core.fallen",
        ],
        INTERNAL,
    ),
}  # fmt: skip


def exclusion_reason(name: str, obj) -> str | None:
    """Why the public callable ``name`` is not in the registry, or None if nothing says."""
    if inspect.isclass(obj) and issubclass(obj, BaseException | enum.Enum):
        return "an exception or an enum: no input to probe"
    if getattr(obj, "_is_protocol", False):
        return "a Protocol (an interface): no input to probe"
    if name.startswith("twr.cli."):
        return "a command of twr.cli: argv strings, probed over the option table"
    if name.startswith("twr.experiments."):
        return EXPERIMENTS
    return EXCLUDED.get(name)
