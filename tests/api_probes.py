"""Bad calls derived from a valid one, and the judge of what each does.

An :class:`Entry` of the registry (``tests/api_registry.py``) is a valid call: a public
callable and arguments that work. :func:`bad_calls` replaces one numeric argument at a time
(those of the call and those the signature defaults to a number) by NaN, +-inf, a huge value,
zero, a negative value, a bool, a string and None (an integer also by a fraction; an array by
one NaN or inf entry, the wrong length and strings). :func:`judge` runs one bad call under a
time and a memory limit and says what is wrong with what it did, if anything: every bad call
must raise a one-line ``ValueError`` (the project's error for bad input) that names the
argument, and the allowed range when the value was out of range, unless the registry says the
argument takes that kind of value; a call that is taken must not answer NaN."""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import math
import re
import resource
import signal
from collections.abc import Callable

import numpy as np

__all__ = [
    "Entry", "valid", "bad_calls", "judge", "answer_nan", "run_limited", "MAX_PROBES_PER_ARGUMENT",
]  # fmt: skip

#: Kinds of value for an argument of one real number, and the value of each.
REAL_PROBES = {"nan": math.nan, "+inf": math.inf, "-inf": -math.inf, "huge": 1e308,
               "zero": 0.0, "negative": -1.0, "bool": True, "str": "1", "None": None}  # fmt: skip
#: For an integer: no infinities (an int has none) but a fraction, and 2**64 as huge (beyond
#: a C long: an OverflowError, not a ValueError, when nothing checks it).
INT_PROBES = {"nan": math.nan, "huge": 2**64, "zero": 0, "negative": -1, "fraction": 1.5,
              "bool": True, "str": "1", "None": None}  # fmt: skip
#: Most bad calls derived from one argument (the corpus's time grows with it).
MAX_PROBES_PER_ARGUMENT = 9
#: Kinds whose refusal must state the allowed range (the value is a number, only outside it).
RANGE_KINDS = frozenset({"huge", "zero", "negative", "fraction"})
#: Kinds an argument of data (a state, a series) is probed with: any real entry and any shape
#: is allowed there (NaN propagates, as in numpy), but not what is no number at all.
DATA_KINDS = ("dtype", "str", "None")
#: Per call: a bad call that hangs or allocates without bound is stopped here.
TIME_LIMIT_S = 2.0
MEMORY_LIMIT_BYTES = 2 << 30
#: Words that state a range in a message ("> 0", "in [1, 64]", "in (1.81, 90) degrees", "at
#: most 10 s", "greater than 1.001", "one of ...").
RANGE_WORDS = re.compile(
    r"[<>≤≥]|[\[(][^\[\]()]*,[^\[\]()]*[\])]|at (least|most)|between|one of|positive|integer"
    r"|(greater|more|less|fewer|smaller|larger) than|nonzero"
)
#: Unit suffixes of argument names a message may leave out (theta_tilde for theta_tilde_rad).
UNIT_SUFFIXES = ("_rad", "_deg", "_deg_s", "_m_s", "_s", "_Nm", "_N", "_m")


@dataclasses.dataclass(frozen=True)
class Entry:
    """A valid call of a public callable, with what its arguments legitimately take.

    ``kwargs`` are the call's keywords (``"*axes"``: the values of ``*axes``); ``accepts`` maps
    an argument to the probe kinds it may take (``"huge zero"``: a huge value
    and zero are in its range); ``data`` names arguments that are values of a state or series
    (probed only with what is no number); ``skip`` maps an argument not to probe to the reason;
    ``nan_result`` says why a NaN in the answer is meaningful (a metric that is "not settled"),
    when it is; ``then`` is applied to the answer (step an environment it built); ``aliases``
    maps an argument to the name its errors use instead (the option it stands for)."""

    target: Callable
    kwargs: dict
    accepts: dict[str, frozenset[str]]
    data: frozenset[str]
    skip: dict[str, str]
    nan_result: str
    then: Callable | None
    aliases: dict[str, str] = dataclasses.field(default_factory=dict)


def valid(
    target, /, *, accepts=None, data=(), skip=None, nan_result="", then=None, aliases=None,
    **kwargs,
):  # fmt: skip
    """An :class:`Entry`: ``target(**kwargs)`` works; ``accepts`` as ``{"arg": "huge zero"}``."""
    kinds = {k: frozenset(v.split()) for k, v in (accepts or {}).items()}
    skip, aliases = dict(skip or {}), dict(aliases or {})
    return Entry(target, kwargs, kinds, frozenset(data), skip, nan_result, then, aliases)


def _kind_of(value) -> str | None:
    """How a valid value is probed: "real", "int", "array", or None (not a number)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | np.integer):
        return "int"
    if isinstance(value, float | np.floating):
        return "real"
    if isinstance(value, list | tuple | np.ndarray) and len(value):
        try:
            array = np.asarray(value)
        except ValueError:  # ragged
            return None
        numeric = np.issubdtype(array.dtype, np.number) and array.dtype != bool
        return "array" if numeric else None
    return None


def _array_probes(value) -> dict:
    array = np.array(value)
    array = array.astype(np.result_type(float, array.dtype))
    nan, inf = array.copy(), array.copy()
    nan.flat[0], inf.flat[-1] = math.nan, math.inf
    n = array.shape[-1]
    shape = array[..., :-1] if n > 1 else np.concatenate([array, array], axis=-1)
    return {"nan": nan, "+inf": inf, "shape": shape, "dtype": np.full(array.shape, "a"),
            "str": "1", "None": None}  # fmt: skip


def _signature(target):
    try:
        return inspect.signature(target).parameters
    except (TypeError, ValueError):
        return {}


def probed_arguments(entry: Entry) -> dict:
    """Argument -> valid value of every numeric argument: the call's and the defaults'."""
    values = {}
    for name, p in _signature(entry.target).items():
        if p.default is not inspect.Parameter.empty and _kind_of(p.default):
            values[name] = p.default
    values.update({k: v for k, v in entry.kwargs.items() if _kind_of(v)})
    return {k: v for k, v in values.items() if k not in entry.skip}


def bad_calls(entry: Entry):
    """(argument, kind, value) of every bad call derived from ``entry``."""
    params = _signature(entry.target)
    for name, value in probed_arguments(entry).items():
        kind = _kind_of(value)
        probes = {"real": REAL_PROBES, "int": INT_PROBES}.get(kind) or _array_probes(value)
        if name in entry.data:
            probes = {k: v for k, v in probes.items() if k in DATA_KINDS}
        optional = name in params and (
            params[name].default is None or "None" in str(params[name].annotation)
        )
        for probe, bad in probes.items():
            if probe == "None" and (optional or name.startswith("*")):  # valid, or Python's own
                continue
            yield name, probe, bad


class ProbeTimeout(BaseException):
    """A bad call ran past :data:`TIME_LIMIT_S` (a BaseException: no ``except Exception`` of
    the library swallows it)."""


def _on_alarm(signum, frame):
    raise ProbeTimeout


def _virtual_size() -> int:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[0]) * resource.getpagesize()


@contextlib.contextmanager
def _limits():
    """:data:`TIME_LIMIT_S` of wall time and :data:`MEMORY_LIMIT_BYTES` more address space."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = _virtual_size() + MEMORY_LIMIT_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit if hard < 0 else min(limit, hard), hard))
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    # and again every 0.2 s, should a library catch the first one
    signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT_S, 0.2)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def run_limited(entry: Entry, kwargs: dict):
    """``entry.target(**kwargs)`` (and ``entry.then`` of its answer) under the limits."""
    # "*name": the values of a function's *name (its positional arguments)
    args = next((v for k, v in kwargs.items() if k.startswith("*")), ())
    kwargs = {k: v for k, v in kwargs.items() if not k.startswith("*")}
    with _limits():
        answer = entry.target(*args, **kwargs)
        if entry.then is not None:
            answer = entry.then(answer)
    return answer


def answer_nan(answer, depth: int = 0) -> bool:
    """Whether a NaN is anywhere in an answer (numbers, arrays, containers, dataclasses)."""
    if depth > 4:
        return False
    if isinstance(answer, float | np.floating):
        return math.isnan(answer)
    if isinstance(answer, np.ndarray):
        return np.issubdtype(answer.dtype, np.inexact) and bool(np.isnan(answer).any())
    if isinstance(answer, dict):
        return any(answer_nan(v, depth + 1) for v in answer.values())
    if isinstance(answer, list | tuple):
        return any(answer_nan(v, depth + 1) for v in answer[:1000])
    if dataclasses.is_dataclass(answer) and not isinstance(answer, type):
        return any(
            answer_nan(getattr(answer, f.name), depth + 1) for f in dataclasses.fields(answer)
        )
    return False


def _names(argument: str) -> tuple[str, ...]:
    stems = {argument} | {argument.removesuffix(s) for s in UNIT_SUFFIXES}
    return tuple(
        stems | {s.replace("_", " ") for s in stems} | {s.replace("_", "-") for s in stems}
    )


def judge(entry: Entry, argument: str, kind: str, value) -> str | None:
    """What is wrong with the bad call ``argument=value`` (of kind ``kind``), or None."""
    accepted = kind in entry.accepts.get(argument, ())
    try:
        answer = run_limited(entry, {**entry.kwargs, argument: value})
    except ProbeTimeout:
        return f"ran past the {TIME_LIMIT_S:g} s limit"
    except ValueError as exc:
        text = str(exc).strip()
        if "\n" in text:
            return f"a ValueError of several lines: {text!r}"
        if not any(name in text for name in _names(entry.aliases.get(argument, argument))):
            return f"a ValueError not naming {argument}: {text!r}"
        if kind in RANGE_KINDS and not accepted and not RANGE_WORDS.search(text):
            return f"a ValueError without the allowed range: {text!r}"
        return None
    except Exception as exc:  # noqa: BLE001 (what this corpus looks for)
        return f"{type(exc).__name__}: {str(exc)[:200]!r}"
    if not accepted:
        return "was taken" + (" and answered NaN" if answer_nan(answer) else "")
    if answer_nan(answer) and not entry.nan_result:
        return "was taken and answered NaN"
    return None
