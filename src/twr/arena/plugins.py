"""Plug-in laws: a Python file with a class implementing the controller protocol, run
through the same protocol as the built-in entrants (``twr arena --controller FILE.py:Class``).

The class is constructed as ``Class(params, plant)`` (the robot's
:class:`~twr.params.RobotParams` and its :class:`~twr.plants.Plant`); its instances are called
``law(state, speed_ref)`` with states of shape (N, 4) (x m, xdot m/s, theta rad, thetadot
rad/s) and return a :class:`~twr.controllers.base.ControlOutput` or an array of N torques
(N m). ``lyapunov`` is optional.

:class:`Guarded` checks every call: a law that raises, returns a non-finite torque for a
finite state, returns the wrong shape, takes longer than the per-step limit or makes one run
take longer than the per-run limit raises :class:`PluginFault`, whose one-line message the
arena reports for that entrant before it goes on with the others.
"""

from __future__ import annotations

import contextlib
import importlib.util
import signal
import threading
import time
from pathlib import Path

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus

__all__ = [
    "PluginFault",
    "Guarded",
    "load_plugin",
    "plugin_name",
    "build_plugin",
    "STEP_LIMIT_S",
    "RUN_LIMIT_S",
    "start_run",
    "first_line",
]

#: Longest one call of a plug-in may take, s: 200 periods of a 200 Hz loop, so that a busy
#: host's pauses do not cut off a law that is fast enough on the robot.
STEP_LIMIT_S = 1.0
#: Longest one run may spend in a plug-in, s.
RUN_LIMIT_S = 60.0


class PluginFault(Exception):
    """A plug-in law misbehaved; the message is one line naming it and what it did."""


def first_line(exc: BaseException) -> str:
    """``Type: the first line of its message``, for a report of one line."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def plugin_name(spec: str) -> str:
    """The name an entry shows for ``FILE.py:Class``: the class and the file's name."""
    path, _, cls = str(spec).rpartition(":")
    return f"{cls} ({Path(path).name})"


def load_plugin(spec: str):
    """The class named by ``FILE.py:Class``. A malformed spec or a missing file is a
    ``ValueError`` (bad input); a file that fails to import or has no such class is a
    :class:`PluginFault` (the entrant's fault)."""
    path, sep, cls = str(spec).rpartition(":")
    if not sep or not path.endswith(".py") or not cls.isidentifier():
        raise ValueError(f"--controller must be FILE.py:Class; got {spec!r}")
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"--controller {spec}: no file {path}")
    module_name = f"twr_arena_plugin_{abs(hash(file.resolve()))}"
    try:
        module_spec = importlib.util.spec_from_file_location(module_name, file)
        module = importlib.util.module_from_spec(module_spec)
        module_spec.loader.exec_module(module)
    except Exception as exc:  # any failure of the user's file is its own fault
        what = f"importing it raised {first_line(exc)}"
        raise PluginFault(f"{plugin_name(spec)}: {what}") from None
    law = getattr(module, cls, None)
    if not callable(law):
        raise PluginFault(f"{plugin_name(spec)}: {path} has no class {cls}")
    return law


def build_plugin(spec: str, params, plant, step_limit_s=STEP_LIMIT_S, run_limit_s=RUN_LIMIT_S):
    """The plug-in of ``spec`` constructed for the robot, inside its :class:`Guarded`."""
    law = load_plugin(spec)
    try:
        inner = law(params, plant)
    except Exception as exc:  # the user's constructor
        what = f"constructing it raised {first_line(exc)}"
        raise PluginFault(f"{plugin_name(spec)}: {what}") from None
    return Guarded(inner, plugin_name(spec), step_limit_s, run_limit_s)


class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _deadline(seconds: float):
    """Interrupt the block after ``seconds`` (SIGALRM, in the main thread where it exists;
    elsewhere the caller checks the time after the call)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def interrupt(_signum, _frame):
        raise _Timeout

    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-4))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def start_run(ctrl) -> None:
    """Start a run: the per-run clock of every :class:`Guarded` in a chain of wrappers
    (``inner``), and ``reset()`` of every law in it that keeps a memory between samples (the
    cascade's integrators, the MPCs' warm starts: :mod:`twr.controllers.sampled`)."""
    while ctrl is not None:
        if isinstance(ctrl, Guarded):
            ctrl.start_run()
        elif callable(getattr(ctrl, "reset", None)):
            ctrl.reset()
        ctrl = getattr(ctrl, "inner", None)


class Guarded:
    """A plug-in law whose every call is checked (see the module)."""

    def __init__(self, inner, label: str, step_limit_s: float, run_limit_s: float):
        self.inner, self.label = inner, label
        self.name = label
        self.step_limit_s, self.run_limit_s = float(step_limit_s), float(run_limit_s)
        self._run_start = time.perf_counter()

    def start_run(self) -> None:
        self._run_start = time.perf_counter()

    def _fault(self, what: str) -> PluginFault:
        return PluginFault(f"{self.label}: {what}")

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        left = self.run_limit_s - (time.perf_counter() - self._run_start)
        limit = min(self.step_limit_s, left)
        start = time.perf_counter()
        try:
            with _deadline(limit):
                out = self.inner(state, speed_ref)
        except _Timeout:
            out = None
        except Exception as exc:  # the user's law
            raise self._fault(f"raised {first_line(exc)}") from None
        took = time.perf_counter() - start
        if out is None or took > limit:
            if limit < self.step_limit_s:
                what = f"one run took more than the per-run limit {self.run_limit_s:g} s"
            else:
                what = f"a step took more than the per-step limit {self.step_limit_s:g} s"
            raise self._fault(what)
        return self._checked(state, out)

    def _checked(self, state, out) -> ControlOutput:
        torque = getattr(out, "torque", out)
        try:
            torque = np.asarray(torque, dtype=float)
        except (TypeError, ValueError):
            raise self._fault(f"returned {type(torque).__name__}, not numbers") from None
        want = state.shape[:-1]
        if torque.shape != want:
            raise self._fault(
                f"returned a torque of shape {torque.shape} for states of shape {state.shape} "
                f"(want {want})"
            )
        finite_state = np.all(np.isfinite(state), axis=-1)
        bad = finite_state & ~np.isfinite(torque)
        if np.any(bad):
            where = np.array2string(state[bad][0], precision=4)
            raise self._fault(f"returned a non-finite torque ({torque[bad][0]}) at state {where}")
        status = getattr(out, "status", None)
        if status is None:
            status = np.full(want, ControlStatus.OK, dtype=np.int8)
        status = np.asarray(status)
        if status.shape != want:
            raise self._fault(f"returned a status of shape {status.shape} (want {want})")
        return ControlOutput(torque, status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        fn = getattr(self.inner, "lyapunov", None)
        shape = np.shape(state)[:-1]
        if fn is None:
            return np.full(shape, np.nan)
        try:
            value = np.asarray(fn(state, speed_ref), dtype=float)
        except Exception:  # an optional function: its failure only loses V
            return np.full(shape, np.nan)
        return value if value.shape == shape else np.full(shape, np.nan)
