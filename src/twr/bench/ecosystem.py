"""Benchmarks of the ecosystem pieces, as functions returning plain dicts (the ``twr bench``
command formats them):

- :func:`vector_env_throughput`: environment steps per second of
  :class:`~twr.interop.gym.vector.BalanceVectorEnv` (the batch on the C engine) against
  ``gymnasium.vector.SyncVectorEnv`` of the single environment, same robots, same actions;
- :func:`sweep_throughput`: rows (members simulated to the horizon) per second of
  ``twr sweep`` on a LocalCluster of 1 and 2 worker processes against the plain C batch of
  the same rows in this process, so the scheduler's overhead is a measured number. Cluster
  start-up is timed apart from the run.

An environment step is one control period of one robot (default 100 Hz, 5 RK4 steps).
"""

from __future__ import annotations

import importlib
import math
import time

import numpy as np

__all__ = ["vector_env_throughput", "sweep_throughput", "ecosystem_section", "SWEEP_SPEC"]

#: The sweep of :func:`sweep_throughput`: 16384 rows of 10 s at 2 ms in chunks of 1024.
SWEEP_SPEC = """
[sweep]
controller = "lfb"
gains = "designed"
t_final_s = 10.0
dt_s = 0.002
chunk_size = 1024

[grid]
theta_tilde_deg = [60.0, 86.0]
pitch0_deg = [-80, -70, -60, -50, -40, -30, -20, -10, 10, 20, 30, 40, 50, 60, 70, 80]
pitch_rate0_deg_s = [-120, -90, -60, -30, 0, 30, 60, 90, 120, 150, 180, 210, 240, 270, 300, 330]
speed0_m_s = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0]
M = [43.0, 50.0, 60.0, 70.0]
"""


def _drive(env, n_steps: int, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for k in range(n_steps):
        env.step(actions[k])
    return time.perf_counter() - start


def vector_env_throughput(num_envs: int = 64, n_steps: int = 200) -> dict:
    """Steps/s (robots x control periods per second of wall time) of the C-batch vector env
    and of a SyncVectorEnv of single envs, under the same small random torques."""
    import gymnasium

    from twr.interop.gym import ENV_ID, BalanceVectorEnv

    if not (isinstance(num_envs, int) and num_envs >= 1 and n_steps >= 1):
        raise ValueError("num_envs and n_steps must be integers >= 1")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-5.0, 5.0, size=(n_steps, num_envs, 1))
    vec = BalanceVectorEnv(num_envs)
    sync = gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync")
    t_vec = _drive(vec, n_steps, actions)
    t_sync = _drive(sync, n_steps, actions)
    sync.close()
    steps = num_envs * n_steps
    return {
        "num_envs": num_envs,
        "n_steps": n_steps,
        "vector_env_steps_per_s": steps / t_vec,
        "sync_vector_env_steps_per_s": steps / t_sync,
        "speedup": t_sync / t_vec,
    }


def sweep_throughput(workers=(1, 2), spec_text: str = SWEEP_SPEC) -> dict:
    """Rows/s of the plain C batch and of the sweep on LocalClusters of each worker count
    (cluster start-up timed apart); each sweep writes to a fresh temporary directory."""
    import tempfile

    from distributed import Client, LocalCluster

    from twr.interop.sweep import parse_spec, run_rows, run_sweep
    from twr.interop.sweep.run import FREE_LOOPBACK_PORT

    spec = parse_spec(spec_text)
    start = time.perf_counter()
    run_rows(spec, np.arange(spec.n_rows))
    plain = time.perf_counter() - start
    out = {
        "rows": spec.n_rows,
        "chunks": spec.n_chunks,
        "member_steps_per_row": int(round(spec.t_final / spec.dt)),
        "plain_c_rows_per_s": spec.n_rows / plain,
    }
    for n in workers:
        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=FREE_LOOPBACK_PORT
        )
        client = Client(cluster)
        client.wait_for_workers(n)
        # start-up includes importing twr on every worker (about a second per process)
        client.run(importlib.import_module, "twr.interop.sweep.compute")
        startup = time.perf_counter() - start
        try:
            with tempfile.TemporaryDirectory() as tmp:
                run = run_sweep(spec, tmp, client=client, progress=False)
        finally:
            client.close()
            cluster.close()
        out[f"sweep_{n}_workers_rows_per_s"] = spec.n_rows / run.seconds
        out[f"sweep_{n}_workers_startup_s"] = startup
        out[f"sweep_{n}_workers_vs_plain"] = plain / run.seconds
    out["ideal_speedup_2_workers"] = 2.0 if 2 in workers else math.nan
    return out


def ecosystem_section(quick: bool = False) -> str:
    """The Markdown section of ``twr bench all`` on the ecosystem: the vector environment
    against SyncVectorEnv, and the sweep on 1 and 2 Dask workers against the plain C batch
    (skipped with the reason when the ``sweep`` extra is not installed)."""
    env = vector_env_throughput(num_envs=64, n_steps=50 if quick else 200)
    lines = [
        "## Ecosystem",
        "",
        "| what | rate | against |",
        "| --- | ---: | --- |",
        f"| `BalanceVectorEnv` ({env['num_envs']} robots, C batch) | "
        f"{env['vector_env_steps_per_s']:.3g} steps/s | {env['speedup']:.3g}x "
        f"`gymnasium.vector.SyncVectorEnv` ({env['sync_vector_env_steps_per_s']:.3g} steps/s) |",
    ]
    try:
        spec = SWEEP_SPEC.replace("t_final_s = 10.0", "t_final_s = 1.0") if quick else SWEEP_SPEC
        sweep = sweep_throughput(spec_text=spec)
    except ImportError as exc:  # the sweep extra (dask, distributed, pyarrow) is optional
        lines += ["", f"Sweep not measured: {exc} (install the `sweep` extra)."]
    else:
        lines.append(
            f"| plain C batch ({sweep['rows']} rows of {sweep['member_steps_per_row']} steps) | "
            f"{sweep['plain_c_rows_per_s']:.3g} rows/s | 1x |"
        )
        for n in (1, 2):
            lines.append(
                f"| `twr sweep`, {n} Dask worker(s) | {sweep[f'sweep_{n}_workers_rows_per_s']:.3g}"
                f" rows/s | {sweep[f'sweep_{n}_workers_vs_plain']:.3g}x the plain batch "
                f"(cluster start-up {sweep[f'sweep_{n}_workers_startup_s']:.2g} s apart) |"
            )
    lines += [
        "",
        "An environment step is one control period of one robot (100 Hz, 5 RK4 steps); a sweep "
        "row is one member simulated to the horizon. The ratios are measured in the same run.",
        "",
    ]
    return "\n".join(lines)
