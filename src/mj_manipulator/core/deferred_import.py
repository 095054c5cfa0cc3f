"""Import a package while some of the modules it imports are only loaded when first used.

TOPP-RA's package ``__init__`` imports its plotting and spline front ends, which pull in
``matplotlib.pyplot`` and ``scipy.interpolate`` (0.8 s of a 1.1 s start-up with a warm
bytecode cache, 3 s without one), although its solver needs neither.
:func:`import_deferring` imports such a package with stand-ins for the named modules: a
stand-in hands out placeholders for the names the package binds at import time
(``from scipy.interpolate import CubicSpline``) and, afterwards, loads the real module
on the first attribute access. Placeholders load the real object when called or read.
The stand-ins leave ``sys.modules`` when the import returns, so any later
``import matplotlib.pyplot`` gets the real module; modules imported before are used as
they are (``tests/core/test_deferred_import.py`` checks both with the real modules, and
that no module outside the package keeps a stand-in). The one window is the package's
own import: another thread importing a deferred module at that moment would get the
stand-in (which still loads the real module on use, but is not it).
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Sequence
from typing import Any


class _Placeholder:
    """A name a package bound from a deferred module; the real object is loaded on use."""

    __slots__ = ("_module", "_name")

    def __init__(self, module: str, name: str) -> None:
        self._module, self._name = module, name

    def _real(self) -> Any:
        return getattr(importlib.import_module(self._module), self._name)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._real()(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real(), name)

    def __repr__(self) -> str:
        return f"<deferred {self._module}.{self._name}>"


class DeferredModule(types.ModuleType):
    """Stand-in for a module: placeholders while importing, the real module's attributes after."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.__dict__["_importing"] = True

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)  # import machinery probes (__path__, __spec__, ...)
        if self.__dict__["_importing"]:
            return _Placeholder(self.__name__, name)
        return getattr(importlib.import_module(self.__name__), name)


def import_deferring(package: str, deferred: Sequence[str]) -> types.ModuleType:
    """Import ``package`` with the modules named in ``deferred`` replaced by stand-ins.

    Modules already imported are used as they are; a parent package that is not listed
    is imported for real (``scipy`` for ``scipy.interpolate``). Stand-ins of a module and
    of its submodule are linked (``matplotlib.pyplot`` is an attribute of ``matplotlib``).
    """
    if package in sys.modules:
        return sys.modules[package]
    stand_ins = {name: DeferredModule(name) for name in deferred if name not in sys.modules}
    for name, module in stand_ins.items():
        parent, _, child = name.rpartition(".")
        if parent in stand_ins:
            stand_ins[parent].__dict__[child] = module
        elif parent:
            importlib.import_module(parent)
    sys.modules.update(stand_ins)
    try:
        return importlib.import_module(package)
    finally:
        for name, module in stand_ins.items():
            module.__dict__["_importing"] = False
            if sys.modules.get(name) is module:
                del sys.modules[name]
