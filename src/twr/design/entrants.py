"""The arena's entrants by name: each a design function (params, plant, **options) ->
Controller that builds the law for any robot and either planar plant by its stated rule
(docs/arena.md, "Entrants").

======================  ==========================================================  ==========
name                    law and rule                                                memory
======================  ==========================================================  ==========
``lfb-paper``           the paper's LFB law (corrected), ``designed`` gains         none
                        (:func:`twr.design.lfb_gains`), the paper's plant model
``lfb-reaction``        the LFB law re-derived for the reaction plant, its          none
                        ``designed`` gains
``lqr``                 LQR on the plant's linearisation, Bryson weights on the     none
                        robot's scales (:func:`twr.design.lqr_default_weights`)
``pole-placement``      Bessel poles at the unstable pole (:mod:`...pole_placement`) none
``pid-cascade``         pitch I-PD in a speed PI (:mod:`...pid_cascade`)             sampled
``sliding-mode``        boundary-layer SMC (:mod:`...sliding_mode`)                  none
``energy-shaping``      controlled Lagrangian (:mod:`...energy_shaping`)             none
``mpc-linear``          condensed QP, OSQP (:mod:`...mpc_linear`), LQR weights       sampled
``mpc-nonlinear``       multiple shooting, IPOPT (:mod:`...mpc_nonlinear`)           sampled
======================  ==========================================================  ==========

A law with memory has a ``control_period`` (s) and ``reset()``: run it sampled at that period
and reset it before each run (:mod:`twr.controllers.sampled`); the others have
``control_period = None``. Options a design does not take are a ``ValueError`` naming them.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Callable

from twr.controllers.base import Controller
from twr.controllers.energy_shaping import design_energy_shaping
from twr.controllers.lqr import LQRController
from twr.controllers.pid_cascade import design_pid_cascade
from twr.controllers.pole_placement import design_pole_placement
from twr.controllers.sliding_mode import design_sliding_mode
from twr.design import LFB_LAWS, lfb_gains, lqr_default_weights
from twr.params import RobotParams
from twr.plants import Plant, get_plant

__all__ = ["ENTRANT_NAMES", "entrant_designs", "design_entrant"]


def _continuous(law):
    """``law`` with ``control_period = None``, as every entrant without memory has."""
    law.control_period = None
    return law


def _lfb(law_plant: str):
    def design(
        params: RobotParams,
        plant: str | Plant = "paper",
        *,
        preset: str = "designed",
        theta_tilde_deg: float | None = None,
    ) -> Controller:
        """The LFB law derived for the ``law_plant`` plant (whatever plant it runs on), with
        the gain ``preset`` at ``theta_tilde_deg`` (default: the law's default tilt)."""
        get_plant(plant)
        tilt = None if theta_tilde_deg is None else math.radians(theta_tilde_deg)
        law = LFB_LAWS[law_plant]
        return _continuous(law.build(params, lfb_gains(params, preset, tilt, law_plant)))

    return design


def _lqr(params: RobotParams, plant: str | Plant = "paper") -> Controller:
    """LQR on ``plant``'s linearisation with the default weights of the robot."""
    q, r = lqr_default_weights(params)
    return _continuous(LQRController.lqr(params, q=q, r=r, plant=plant))


def _mpc(module: str, function: str, package: str):
    """The MPC design ``module.function`` with the LQR entrant's weights by default. Its module
    is imported when the entrant is designed: its solver (``package``) comes with the ``arena``
    extra, and the other entrants need none of it."""

    def with_weights(params: RobotParams, plant: str | Plant = "paper", **options) -> Controller:
        try:
            design = getattr(importlib.import_module(f"twr.controllers.{module}"), function)
        except ModuleNotFoundError as exc:
            raise ModuleNotFoundError(
                f"the {module.replace('_', ' ')} entrant needs {package}: pip install "
                f"'twr[arena]' ({exc.name} is not installed)"
            ) from None
        q, r = lqr_default_weights(params)
        options.setdefault("q", q)
        options.setdefault("r", r)
        return design(params, plant, **options)

    with_weights.__doc__ = f"{module}.{function} with the LQR entrant's weights."
    return with_weights


_DESIGNS: dict[str, Callable[..., Controller]] = {
    "lfb-paper": _lfb("paper"),
    "lfb-reaction": _lfb("reaction"),
    "lqr": _lqr,
    "pole-placement": design_pole_placement,
    "pid-cascade": design_pid_cascade,
    "sliding-mode": design_sliding_mode,
    "energy-shaping": design_energy_shaping,
    "mpc-linear": _mpc("mpc_linear", "design_linear_mpc", "OSQP"),
    "mpc-nonlinear": _mpc("mpc_nonlinear", "design_nonlinear_mpc", "CasADi"),
}

#: The entrants' stable names, in the order of docs/arena.md.
ENTRANT_NAMES = tuple(_DESIGNS)


def entrant_designs() -> dict[str, Callable[..., Controller]]:
    """Entrant name -> its design function ``(params, plant, **options) -> Controller``."""
    return dict(_DESIGNS)


def _options_of(design) -> set[str] | None:
    """The keyword options a design takes (None: any, passed on to a class)."""
    target = inspect.unwrap(design)
    params = inspect.signature(target).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    return {p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}


def design_entrant(
    name: str, params: RobotParams, plant: str | Plant = "paper", **options
) -> Controller:
    """The entrant ``name`` designed for ``params`` on ``plant``; an unknown name or option
    is a ``ValueError`` naming it and what is allowed."""
    if name not in _DESIGNS:
        raise ValueError(f"entrant must be one of {list(ENTRANT_NAMES)}; got {name!r}")
    design = _DESIGNS[name]
    allowed = _options_of(design)
    unknown = set(options) - allowed if allowed is not None else set()
    if unknown:
        raise ValueError(
            f"entrant {name!r} takes the options {sorted(allowed)}; got {sorted(unknown)}"
        )
    try:
        return design(params, get_plant(plant), **options)
    except TypeError as exc:  # an option a class below does not take
        raise ValueError(f"entrant {name!r}: {exc}") from None
