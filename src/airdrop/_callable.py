"""Callable command modules: ``airdrop.simulate(s)``, ``airdrop.montecarlo(s, n=100)``,
``airdrop.identify(...)`` and ``airdrop.diagnose(...)`` call the Python API while
``airdrop.montecarlo.runner`` and friends stay importable submodules.

A package attribute named like a subpackage is replaced by that subpackage as soon as it is
imported, so an API *function* named ``montecarlo`` on the ``airdrop`` package would be overwritten
by ``import airdrop.montecarlo.runner``. Instead the module itself is callable: its class becomes
:class:`CallableModule`, whose ``__call__`` imports the API function lazily (``airdrop --help``
imports none of the numerical code) and forwards to it. Which one is imported first does not matter,
as the attribute is the module object in every case.
"""

from __future__ import annotations

import importlib
import inspect
import sys
import types


class CallableModule(types.ModuleType):
    """A module whose call forwards to ``__api__`` = ``"module.path:function"`` (imported on first call)."""

    def _api(self):
        mod, _, fn = self.__dict__["__api__"].partition(":")
        return getattr(importlib.import_module(mod), fn)

    def __call__(self, *args, **kwargs):
        return self._api()(*args, **kwargs)

    @property
    def __signature__(self):
        return inspect.signature(self._api())


def make_callable(name: str, api: str) -> None:
    """Make module ``name`` callable, forwarding to ``api`` (``"package.module:function"``)."""
    mod = sys.modules[name]
    mod.__api__ = api
    mod.__class__ = CallableModule
