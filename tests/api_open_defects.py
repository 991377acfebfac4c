"""The bad calls of the registry's corpus that still fail, by callable and argument, each with
why it is not fixed yet (issue 22). tests/test_bad_input_registry.py holds them to it both
ways: a listed argument must still fail a probe (fixed: remove it here), and an argument not
listed must pass them all."""

from __future__ import annotations

__all__ = ["OPEN_DEFECTS"]

#: twr.util is in the layer of twr.params and may not import its validators (docs/
#: architecture.md): its checks wait for the validators to move to a module both can import.
UTIL_LAYER = "twr.util cannot import twr.params' validators (same layer)"

OPEN_DEFECTS: dict[str, dict[str, str]] = {
    "twr.util.progress.Progress": {"total": UTIL_LAYER, "width": UTIL_LAYER},
    "twr.util.webserver.make_server": {"port": UTIL_LAYER},
}
