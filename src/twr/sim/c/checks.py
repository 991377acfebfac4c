"""Checks of every value handed to libtwr: C trusts the shapes and numbers it is given, so a
wrong shape would read out of bounds and a NaN step would loop forever. :mod:`twr.sim.c.binding`
and :mod:`twr.sim.c.reaction` pass every array and scalar through here."""

from __future__ import annotations

import numpy as np

from twr.params import finite_real

__all__ = ["c_states", "c_scalar", "MAX_STEP_S"]

#: Longest RK4 step libtwr takes, s: the loop's fastest modes are tens of ms, and a longer step
#: overflows the state in one step.
MAX_STEP_S = 1.0


def c_states(states, name: str = "states") -> np.ndarray:
    """``states`` as the (N, 4) C-contiguous float64 array that C reads N x 4 doubles from.

    Every array this module hands to libtwr goes through here (or :func:`c_scalar`): C
    trusts the row count, so a wrong shape would read out of bounds. A single state (4,) is
    one row; NaN and inf entries are allowed (libtwr reports them as NONFINITE).

    Raises
    ------
    ValueError
        Naming ``name``, for a value that is not real numbers of shape (4,) or (N, 4), N >= 1.
    """
    array = np.asarray(states)
    if array.dtype == bool or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise ValueError(f"{name} must be real numbers; got dtype {array.dtype}")
    if array.ndim == 1:
        array = array[np.newaxis, :]
    if array.ndim != 2 or array.shape[1] != 4 or array.shape[0] < 1:
        raise ValueError(
            f"{name} must have shape (4,) or (N, 4) with N >= 1; got {np.shape(states)}"
        )
    return np.ascontiguousarray(array, dtype=np.float64)


def c_scalar(value, name: str, unit: str = "", **bounds) -> float:
    """``value`` as a finite float for a C argument (``bounds``: ``positive``, ``low``,
    ``high``): the one check of a real number, :func:`twr.params.finite_real`.

    Raises
    ------
    ValueError
        Naming ``name``, for a bool, a non-number, NaN, inf (or a value <= 0 when positive).
    """
    return finite_real(value, name, unit, **bounds)
