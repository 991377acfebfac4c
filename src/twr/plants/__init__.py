"""Plant models: each module gives ``accelerations(params, theta, thetadot, torque) ->
(xddot, thetaddot)`` (m/s^2, rad/s^2) for the state layout of :mod:`twr.model`.

A new plant is one module here plus one entry in :data:`PLANTS`; a simulation picks it by
name (``LoopSpec.plant``, ``simulate(..., plant=...)``).

- ``paper``: eqs. 1-2 as printed, the torque does not act on the body (the reproduction).
- ``reaction``: the motor sits between body and wheels, so the body feels the reaction -T
  (every real two-wheeled robot); see docs/reaction-plant.md.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..params import read_toml
from . import paper, reaction

__all__ = [
    "PLANTS",
    "PLANT_NAMES",
    "PLANT_CODES",
    "ROBOT_FILE_PLANT",
    "Accelerations",
    "get_plant",
    "plant_of_table",
    "robot_file_plant",
]


class Accelerations(Protocol):
    """What a plant module provides: wheel and pitch accelerations (m/s^2, rad/s^2) at the
    pitch theta (rad), pitch rate thetadot (rad/s) and total wheel torque T (N m)."""

    def __call__(
        self, params, theta: np.ndarray, thetadot: np.ndarray, torque: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


#: Registered plants by name.
PLANTS: dict[str, Accelerations] = {
    "paper": paper.accelerations,
    "reaction": reaction.accelerations,
}

#: Their names, the paper's first.
PLANT_NAMES = tuple(PLANTS)

#: Each plant's code in libtwr (``twr_plant_kind`` of twr/twr.h: the rollouts' plant and the
#: export's ``TWR_CFG_PLANT``).
PLANT_CODES = {"paper": 0, "reaction": 1}

#: The plant of a robot file that names none: a new robot is a real one, whose motors push
#: back on its body. The paper's presets and experiments keep ``paper``.
ROBOT_FILE_PLANT = "reaction"


def get_plant(name: str) -> Accelerations:
    """The ``accelerations`` function of the plant called ``name``.

    Raises
    ------
    ValueError
        For a name not in :data:`PLANTS`, listing the known ones.
    """
    try:
        return PLANTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"plant must be one of {sorted(PLANTS)}; got {name!r}") from None


def plant_of_table(table, where: str, default: str) -> str:
    """The ``plant`` key of a robot or scenario table (``default`` when absent), checked
    against :data:`PLANTS`; a ``ValueError`` naming ``where`` otherwise."""
    name = table.get("plant", default) if isinstance(table, dict) else default
    if not isinstance(name, str) or name not in PLANTS:  # ["reaction"] is not hashable
        raise ValueError(f"{where}: plant must be one of {list(PLANTS)}; got {name!r}")
    return name


def robot_file_plant(path) -> str:
    """The plant a robot file names (``plant = "paper"`` or ``"reaction"`` beside its
    parameters, under ``[robot]`` or at the top level), :data:`ROBOT_FILE_PLANT` if none."""
    data = read_toml(path, "robot file")
    return plant_of_table(data.get("robot", data), f"robot file {path}", ROBOT_FILE_PLANT)
