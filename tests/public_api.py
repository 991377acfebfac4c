"""The public callables of twr, found by introspection (read by the registry's completeness
test and the corpus derived from the registry).

What "public" means here, precisely:

- a *public module* is a module of the ``twr`` package none of whose dotted parts below
  ``twr`` starts with ``_`` (``twr.sim.c.binding`` is one, ``twr._libtwr`` is not);
- its *public names* are its ``__all__`` when it defines one; otherwise every name it binds
  that does not start with ``_`` and whose object it defines itself (``obj.__module__`` is the
  module: a name it imports is another module's);
- a *public callable* is a function or a class among the public names of a public module. It
  is known by the module that defines it and its qualified name (``twr.controllers.lfb.V0``),
  so a re-export (``twr.simulate``) is one callable, not two.

Methods are not enumerated (a class is probed through its constructor); the registry may
probe a method besides, under ``module.Class.method``."""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil

import twr

__all__ = ["public_callables", "callable_name"]


def _public_modules():
    yield twr
    for info in pkgutil.walk_packages(twr.__path__, "twr."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            yield importlib.import_module(info.name)


def _public_names(module) -> list[str]:
    names = getattr(module, "__all__", None)
    if names is not None:
        return list(names)
    return [
        name
        for name, value in vars(module).items()
        if not name.startswith("_") and getattr(value, "__module__", None) == module.__name__
    ]


def callable_name(obj) -> str:
    """``module.qualname`` of a function, class or method: its key in the registry."""
    target = getattr(obj, "__func__", obj)  # a bound method: its function
    return f"{target.__module__}.{target.__qualname__}"


@functools.cache
def public_callables() -> dict[str, object]:
    """Every public callable of twr, by :func:`callable_name`."""
    found = {}
    for module in _public_modules():
        for name in _public_names(module):
            value = getattr(module, name)
            if inspect.isfunction(value) or inspect.isclass(value):
                found[callable_name(value)] = value
    return found
