"""Plant models: each is a :class:`Plant` (:mod:`.base`) that says everything the rest of twr
needs of it (accelerations for the state layout of :mod:`twr.plants.model`, and where it has them
its linearisation, normalised form, PFL, power, holding torque, friction-bound pieces and libtwr
code); a piece it lacks is refused by name.

A new plant is one module here with its ``PLANT`` plus one entry in :data:`PLANTS`; a simulation
picks it by name or takes the object (``LoopSpec.plant``, ``simulate(..., plant=...)``).

- ``paper``: eqs. 1-2 as printed, the torque does not act on the body (the reproduction).
- ``reaction``: the motor sits between body and wheels, so the body feels the reaction -T
  (every real two-wheeled robot); see docs/reaction-plant.md.

Beside them, :mod:`.turning` is the robot in 3-D (heading, pose, two motors), a
:class:`~.turning.TurningPlant` with its own state layout and inputs; it is not in
:data:`PLANTS`, which the planar engines run (docs/turning.md).
"""

from __future__ import annotations

from twr.params import read_toml
from twr.plants import paper, reaction
from twr.plants.base import PIECES, Accelerations, Plant

__all__ = [
    "PLANTS",
    "PLANT_NAMES",
    "PLANT_CODES",
    "PAPER",
    "REACTION",
    "ROBOT_FILE_PLANT",
    "PIECES",
    "Accelerations",
    "Plant",
    "get_plant",
    "plant_of_table",
    "robot_file_plant",
]

#: The paper's plant (the default of the library's functions) and the reaction plant.
PAPER, REACTION = paper.PLANT, reaction.PLANT

#: Registered plants by name.
PLANTS: dict[str, Plant] = {p.name: p for p in (PAPER, REACTION)}

#: Their names, the paper's first.
PLANT_NAMES = tuple(PLANTS)

#: Each plant's code in libtwr (``twr_plant_kind`` of twr/twr.h: the rollouts' plant and the
#: export's ``TWR_CFG_PLANT``), from the plants themselves.
PLANT_CODES = {name: p.code for name, p in PLANTS.items() if p.code is not None}

#: The plant of a robot file that names none: a new robot is a real one, whose motors push
#: back on its body. The paper's presets and experiments keep ``paper``.
ROBOT_FILE_PLANT = "reaction"


def get_plant(plant: str | Plant) -> Plant:
    """The :class:`Plant` called ``plant`` (a :class:`Plant` is returned as it is).

    Raises
    ------
    ValueError
        For a name not in :data:`PLANTS`, listing the known ones.
    """
    if isinstance(plant, Plant):
        return plant
    try:
        return PLANTS[plant]
    except (KeyError, TypeError):
        raise ValueError(f"plant must be one of {sorted(PLANTS)}; got {plant!r}") from None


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
