"""The bad-input corpus of the whole public API, derived from the registry of valid calls
(tests/api_registry.py): each numeric argument of each registered call replaced by NaN,
+-inf, a huge value, zero, a negative value, a bool, a string or None (arrays: a NaN or inf
entry, the wrong length, strings) must be refused with a one-line ValueError naming the
argument (and its range, for a number outside it), within a time and a memory limit, unless
the registry says the argument takes it; a call that is taken must not answer NaN. The
arguments of tests/api_open_defects.py are known to fail still, and must."""

from __future__ import annotations

from collections import Counter

import pytest

from api_open_defects import OPEN_DEFECTS
from api_probes import MAX_PROBES_PER_ARGUMENT, answer_nan, bad_calls, judge, run_limited
from api_registry import REGISTRY


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_bad_call_is_refused_in_one_line(name):
    entry = REGISTRY[name]
    answer = run_limited(entry, entry.kwargs)  # the valid call itself works
    assert entry.nan_result or not answer_nan(answer), f"the valid call of {name} answers NaN"
    open_defects = OPEN_DEFECTS.get(name, {})
    wrong, still_open = [], set()
    for argument, kind, value in bad_calls(entry):
        verdict = judge(entry, argument, kind, value)
        if verdict and argument in open_defects:
            still_open.add(argument)
        elif verdict:
            shown = (
                value if kind in ("str", "None", "bool") or not hasattr(value, "shape") else kind
            )
            wrong.append(f"{argument}={shown!r} ({kind}): {verdict}")
    assert not wrong, f"{name}, {len(wrong)} bad calls:\n" + "\n".join(wrong)
    fixed = sorted(set(open_defects) - still_open)
    assert not fixed, f"{name}: {fixed} now pass every probe: remove them from api_open_defects"


def test_the_corpus_derives_every_kind_of_bad_value():
    kinds = {kind for entry in REGISTRY.values() for _, kind, _ in bad_calls(entry)}
    assert {"nan", "+inf", "-inf", "huge", "zero", "negative", "bool", "str", "None"} <= kinds
    assert {"fraction", "shape", "dtype"} <= kinds
    per_argument = Counter(
        (name, argument) for name, e in REGISTRY.items() for argument, _, _ in bad_calls(e)
    )
    assert max(per_argument.values()) <= MAX_PROBES_PER_ARGUMENT


def test_the_open_defects_name_registered_arguments():
    for name, arguments in OPEN_DEFECTS.items():
        assert name in REGISTRY, f"{name} of api_open_defects is not registered"
        probed = {argument for argument, _, _ in bad_calls(REGISTRY[name])}
        assert set(arguments) <= probed, f"{name}: {set(arguments) - probed} are not probed"
