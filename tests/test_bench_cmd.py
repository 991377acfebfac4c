"""``twr bench roa`` is scriptable: JSON with the rate, the count and the converged fraction
(no speed is asserted here: speed claims live in docs/benchmarks.md)."""

import json

import numpy as np

from twr.cli import main
from twr.cli.bench_cmd import roa_states


def test_roa_grid_covers_the_workload():
    x0 = roa_states(100)
    assert x0.shape == (100, 4)
    assert np.isclose(np.degrees(x0[:, 2]).min(), -85) and np.isclose(
        np.degrees(x0[:, 2]).max(), 85
    )
    assert x0[:, 3].min() == -2.0 and x0[:, 3].max() == 2.0


def test_bench_roa_json_reports_rate_count_and_convergence(capsys):
    results = {}
    for engine, threads in (("c", "2"), ("scalar-c", "1")):
        assert (
            main(["bench", "roa", "--engine", engine, "--threads", threads, "--n", "12", "--json"])
            == 0
        )
        results[engine] = json.loads(capsys.readouterr().out)
    for r in results.values():
        assert r["n_trajectories"] == 12 and r["state_steps_per_s"] > 0
        assert 0.0 < r["converged_fraction"] <= 1.0
    # the two C engines integrate the same trajectories
    assert results["c"]["converged_fraction"] == results["scalar-c"]["converged_fraction"]


def test_ecosystem_section_reports_the_vector_env_and_the_sweep(monkeypatch):
    from twr.bench import ecosystem as bench_ecosystem

    fake = {"rows": 8, "member_steps_per_row": 500, "plain_c_rows_per_s": 100.0}
    for n, rate in ((1, 60.0), (2, 90.0)):
        fake |= {
            f"sweep_{n}_workers_rows_per_s": rate,
            f"sweep_{n}_workers_vs_plain": rate / 100.0,
            f"sweep_{n}_workers_startup_s": 1.5,
        }
    monkeypatch.setattr(bench_ecosystem, "sweep_throughput", lambda **_: fake)
    text = bench_ecosystem.ecosystem_section(quick=True)
    assert "`BalanceVectorEnv` (64 robots, C batch)" in text and "SyncVectorEnv" in text
    assert "| `twr sweep`, 2 Dask worker(s) | 90 rows/s | 0.9x the plain batch" in text

    def missing(**_):
        raise ImportError("No module named 'distributed'")

    monkeypatch.setattr(bench_ecosystem, "sweep_throughput", missing)
    assert "Sweep not measured: No module named 'distributed'" in (
        bench_ecosystem.ecosystem_section(quick=True)
    )
