"""The registry of the public API is complete: every public callable of twr (as
tests/public_api.py defines it) is either called by the registry of valid calls, from which
the bad-input corpus is derived, or excluded with a reason, so that a public function added
tomorrow cannot slip through unprobed."""

from __future__ import annotations

from api_backlog import BACKLOG
from api_exclusions import EXCLUDED, exclusion_reason
from api_registry import REGISTRY
from public_api import public_callables

HOW_TO_ADD = """
Add each to tests/api_registry.py, in _ENTRIES under its package, as a valid call:
    valid(module.function, argument=value, ...)
with arguments that work and run fast (a tenth of a second of simulated time, a few
states); say accepts={{"argument": "zero huge"}} for the probe kinds in an argument's range,
data=("state",) for values of a state or series. The corpus of
tests/test_bad_input_registry.py then gives each numeric argument NaN, +-inf, a huge value,
0, -1, a bool, a string and None, and the call must refuse them with a one-line ValueError
naming the argument (twr.params.finite_real, whole_number, real_array do that).
Only if it takes no number, array, robot or spec: its name and the reason in EXCLUDED of
tests/api_exclusions.py."""


def test_every_public_callable_is_registered_or_excluded():
    public = public_callables()
    missing = sorted(
        name
        for name, obj in public.items()
        if name not in REGISTRY and exclusion_reason(name, obj) is None and name not in BACKLOG
    )
    assert not missing, (
        f"{len(missing)} public callables are neither in the registry of valid calls nor "
        f"excluded:\n  " + "\n  ".join(missing) + HOW_TO_ADD.format()
    )


def test_the_registry_and_the_exclusions_name_public_callables_only():
    public = public_callables()
    # a method is registered under its class's name: the class must be public
    stale = sorted(n for n in REGISTRY if n not in public and n.rsplit(".", 1)[0] not in public)
    assert not stale, f"registered but not public (renamed or removed?): {stale}"
    gone = sorted(n for n in EXCLUDED if n not in public)
    assert not gone, f"excluded but not public (renamed or removed?): {gone}"
    both = sorted(set(EXCLUDED) & set(REGISTRY))
    assert not both, f"both registered and excluded: {both}"


def test_the_backlog_only_shrinks():
    """A name of tests/api_backlog.py is public and neither registered nor excluded: one that
    has been registered (or excluded, or removed) must leave the backlog."""
    public = public_callables()
    stale = sorted(
        name
        for name in BACKLOG
        if name not in public or name in REGISTRY or exclusion_reason(name, public[name])
    )
    assert not stale, "remove from tests/api_backlog.py: " + ", ".join(stale)
