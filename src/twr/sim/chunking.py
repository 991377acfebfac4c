"""Long C rollouts in chunks, so that Ctrl-C stops them within a second.

Python handles a signal only between two calls into C; one call that integrates a long
horizon ignores Ctrl-C until it returns. :func:`run_in_chunks` cuts the horizon into chunks of
at most about :data:`CHUNK_WORK` member-steps each (whole control periods, so the law is
evaluated at the same steps as in one call, sampled finely enough to hold every sample of the
run) and continues the members still running from where the chunk left them, with their
step metrics' accumulators (``carry``). The fixed-step method has no other memory, so the
chunked result equals the one-call result bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHUNK_WORK", "run_in_chunks", "chunk_steps", "lcm"]

#: Member-steps of one call into C: the slowest path (one member, no SIMD lanes) runs about
#: 1.5e6 per second here, so a chunk takes at most about a third of a second.
CHUNK_WORK = 500_000

#: Status of a member still running at the end of a chunk (twr.sim.loop.SimStatus.COMPLETED).
_RUNNING = 0


def chunk_steps(n_steps: int, n_members: int, unit: int, every: int, work: int | None = None):
    """Steps per chunk: a multiple of ``unit`` (the control period in steps) worth at most
    about ``work`` member-steps (default :data:`CHUNK_WORK`; at least one ``unit``), a whole
    number of sampling periods ``every`` when that fits, and no more than ``n_steps``."""
    work = CHUNK_WORK if work is None else work
    per = max(unit, (work // max(n_members, 1)) // unit * unit)
    both = lcm(every, unit)
    return min(per // both * both if per >= both else per, n_steps)


def run_in_chunks(
    x0, n_steps: int, record_every: int, unit: int, run_chunk, n_rec: int = 0, carry=None
):
    """Integrate ``n_steps`` from the (N, 4) states ``x0`` by calls ``run_chunk(x, m, r)``
    of ``m`` steps each (a multiple of ``unit`` but for the last) sampled every ``r`` steps
    (``r`` divides the chunk's start, its length and ``record_every``, so every sample of the
    run is a sample of a chunk). ``run_chunk`` returns a dict with ``status`` (N_alive,),
    ``end_step`` (local), ``final_state`` (N_alive, 4) and, when ``n_rec`` > 0, ``states``,
    ``torques``, ``saturated`` with ``m // r + 1`` samples. Returns the same keys for the
    whole run (``end_step`` global, unwritten samples NaN / False).

    ``carry`` (name -> (N, ...) initial array) is per-member state that goes on from chunk to
    chunk (the step metrics' accumulators): each call gets ``run_chunk(x, m, r, rows)`` with
    the rows of the members still running and returns them updated under the same names; the
    result holds each member's rows as its last chunk left them."""
    n = x0.shape[0]
    out = {
        "status": np.full(n, _RUNNING, dtype=np.int8),
        "end_step": np.full(n, n_steps, dtype=np.int64),
        "final_state": np.array(x0, dtype=float, copy=True),
    }
    if n_rec:
        out["states"] = np.full((n, n_rec, 4), np.nan)
        out["torques"] = np.full((n, n_rec), np.nan)
        out["saturated"] = np.zeros((n, n_rec), dtype=bool)
    carry = {} if carry is None else carry
    for key, rows in carry.items():
        out[key] = np.array(rows, copy=True)
    alive = np.arange(n)
    k0 = 0
    while True:
        m = chunk_steps(n_steps - k0, len(alive), unit, record_every)
        r = math.gcd(record_every, m, k0) or record_every
        if carry:
            part = run_chunk(out["final_state"][alive], m, r, {k: out[k][alive] for k in carry})
            for key in carry:
                out[key][alive] = part[key]
        else:
            part = run_chunk(out["final_state"][alive], m, r)
        if n_rec:
            k = k0 + r * np.arange(m // r + 1)
            keep = (k % record_every == 0) & ((k > k0) | (k0 == 0))  # sample k0 is kept
            for key in ("states", "torques", "saturated"):
                out[key][alive[:, None], k[keep] // record_every] = part[key][:, keep]
        out["final_state"][alive] = part["final_state"]
        ended = (part["status"] != _RUNNING) | (part["end_step"] < m)
        out["status"][alive] = part["status"]
        out["end_step"][alive] = k0 + part["end_step"]
        k0 += m
        alive = alive[~ended]
        if k0 >= n_steps or not len(alive):
            return out


def lcm(a: int, b: int | None) -> int:
    """Least common multiple of ``a`` and ``b`` (``b`` None counts as 1)."""
    return a if b is None else a * b // math.gcd(a, b)
