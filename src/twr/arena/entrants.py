"""The entrants of the arena: name -> a design function ``design(params, plant, **options)
-> Controller`` with its stated rule and the options a tuning search may move.

Every entrant is designed for the robot by its rule (no hand tuning per robot); the
options are the rule's own parameters, each with the range the tuning search covers
(:mod:`twr.arena.tuning`). A new law is one :class:`Entrant` in :data:`ENTRANTS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from twr.controllers.base import Controller
from twr.controllers.lfb import LFBController
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.controllers.lqr import LQRController
from twr.design import (
    DEFAULT_REACTION_THETA_TILDE_DEG,
    DEFAULT_THETA_TILDE_DEG,
    design_lfb,
    lqr_default_weights,
)
from twr.params import RobotParams
from twr.plants import Plant

__all__ = [
    "Tunable",
    "Entrant",
    "ENTRANTS",
    "get_entrant",
    "design_lfb_paper",
    "design_lfb_reaction_law",
    "design_lqr",
    "entrants_of",
    "default_roster",
    "NEW_LAW_TUNABLES",
    "NOT_BY_DEFAULT",
]


@dataclass(frozen=True)
class Tunable:
    """One option a tuning search moves: its range [low, high] (in the option's unit),
    searched on a log scale when ``log``."""

    low: float
    high: float
    log: bool = False


@dataclass(frozen=True)
class Entrant:
    """A law of the arena: ``design(params, plant, **options) -> Controller``, the ``rule``
    in words, and ``tunables`` (option name -> :class:`Tunable`)."""

    name: str
    design: Callable[..., Controller]
    rule: str
    tunables: dict[str, Tunable] = field(default_factory=dict)


def design_lfb_paper(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    theta_tilde_deg: float = DEFAULT_THETA_TILDE_DEG,
    kv: float = 1.0,
) -> LFBController:
    """The paper's LFB law (corrected) with the ``designed`` gains certifying theta_tilde
    (deg): :func:`twr.design.design_lfb`; the same law on either plant."""
    return LFBController(params, design_lfb(params, math.radians(theta_tilde_deg), kv=kv))


def design_lfb_reaction_law(
    params: RobotParams,
    plant: str | Plant = "reaction",
    *,
    theta_tilde_deg: float = DEFAULT_REACTION_THETA_TILDE_DEG,
    kv: float = 1.0,
) -> LFBReactionController:
    """The LFB law re-derived for the reaction plant with its ``designed`` gains
    (:func:`twr.controllers.lfb_reaction.design_lfb_reaction`); the same law on either plant."""
    gains = design_lfb_reaction(params, math.radians(theta_tilde_deg), kv=kv)
    return LFBReactionController(params, gains)


def design_lqr(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    q_speed_scale: float = 1.0,
    q_pitch_scale: float = 1.0,
    q_rate_scale: float = 1.0,
) -> LQRController:
    """LQR on the linearisation of ``plant`` with Bryson's weights on the robot's own scales
    (:func:`twr.design.lqr_default_weights`), each state weight times its scale."""
    q, r = lqr_default_weights(params)
    scales = (q_speed_scale, q_pitch_scale, q_rate_scale)
    return LQRController.lqr(
        params, tuple(w * s for w, s in zip(q, scales, strict=True)), r, plant=plant
    )


_LOG_SCALE = Tunable(1e-2, 1e2, log=True)

#: The entrants by name, in the order of the leaderboard.
ENTRANTS: dict[str, Entrant] = {
    e.name: e
    for e in (
        Entrant(
            "lfb-paper",
            design_lfb_paper,
            f"the paper's LFB law, designed gains certifying {DEFAULT_THETA_TILDE_DEG:g} deg "
            "(triple linear pole at the fastest rate the structure allows)",
            {"theta_tilde_deg": Tunable(30.0, 88.0), "kv": Tunable(0.2, 5.0, log=True)},
        ),
        Entrant(
            "lfb-reaction",
            design_lfb_reaction_law,
            f"the LFB law re-derived for the reaction plant, designed gains with the "
            f"singularity at {DEFAULT_REACTION_THETA_TILDE_DEG:g} deg",
            {"theta_tilde_deg": Tunable(30.0, 89.5), "kv": Tunable(0.2, 5.0, log=True)},
        ),
        Entrant(
            "lqr",
            design_lqr,
            "LQR on the plant's linearisation, Bryson's rule on the robot's scales (speed "
            "sqrt(g l), 70 deg, pitch rate sqrt(g/l), torque M g r)",
            {"q_speed_scale": _LOG_SCALE, "q_pitch_scale": _LOG_SCALE, "q_rate_scale": _LOG_SCALE},
        ),
    )
}


#: The tunable options of the entrants of :mod:`twr.design.entrants` (their rules' own
#: parameters: the pole ratio to the pendulum's unstable pole, the cascade's loop separation,
#: the sliding layer's width). The MPCs' weights are the LQR entrant's: their tuned entry is
#: their designed one.
_RATIO = Tunable(0.5, 4.0, log=True)
NEW_LAW_TUNABLES: dict[str, dict[str, Tunable]] = {
    "pole-placement": {"ratio": _RATIO},
    "pid-cascade": {"ratio": _RATIO, "separation": Tunable(2.0, 20.0, log=True)},
    "sliding-mode": {"ratio": _RATIO, "layer_ratio": Tunable(1.0, 10.0, log=True)},
    "energy-shaping": {"ratio": _RATIO},
}
#: Entrants left out of the default roster of ``twr arena``: the nonlinear MPC solves an IPOPT
#: problem each step (4-12 ms, above the 5 ms period), hours over the arena's grids; name it
#: with ``--entrants`` to run it.
NOT_BY_DEFAULT = ("mpc-nonlinear",)


def entrants_of(designs: dict[str, Callable[..., Controller]], tunables=None) -> dict:
    """Entrants from a registry of design functions (name -> ``design(params, plant,
    **options)``): each rule the first line of its function's docstring, its tunable options
    those ``tunables[name]`` gives (none otherwise: its tuned entry is its designed one). A
    registry of laws joins the arena as ``ENTRANTS.update(entrants_of(registry))``."""
    tunables = tunables or {}
    out = {}
    for name, design in designs.items():
        doc = (design.__doc__ or name).strip().splitlines()[0]
        out[name] = Entrant(name, design, doc, dict(tunables.get(name, {})))
    return out


def _join_the_new_laws() -> None:
    """The laws of :func:`twr.design.entrants.entrant_designs` that the arena has no entry of
    yet, in their registry's order after the LFB laws and the LQR."""
    from twr.design.entrants import entrant_designs

    designs = {k: v for k, v in entrant_designs().items() if k not in ENTRANTS}
    ENTRANTS.update(entrants_of(designs, NEW_LAW_TUNABLES))


_join_the_new_laws()


def default_roster() -> list[str]:
    """The entrants ``twr arena`` runs when none are named."""
    return [name for name in ENTRANTS if name not in NOT_BY_DEFAULT]


def get_entrant(name: str) -> Entrant:
    """The entrant ``name``; a ``ValueError`` listing the known ones otherwise."""
    try:
        return ENTRANTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"entrant must be one of {list(ENTRANTS)}; got {name!r}") from None
