"""airdrop: parachute airdrop analysis.

Staged 6-DOF parachute-payload flight (Cao & Wei 2020), landing dispersion by Monte Carlo,
identification of parachute parameters from drop-test data, and diagnosis of model misfit.

Python API (for notebooks; nothing is written unless ``out=`` is given)::

    import airdrop
    s = airdrop.load("scenarios/paper_airdrop.yaml", set={"parachutes.main.cd": 0.75})
    r = airdrop.simulate(s)                 # r.trajectory (DataFrame), r.summary (dict)
    mc = airdrop.montecarlo(s, n=200, seed=1)   # mc.samples, mc.summary["cep_m"]
    fit = airdrop.identify(s, data="drop.csv", param=["parachutes.test.cd=0.5:1.0"], channel=["v_up_mps"])
    dg = airdrop.diagnose(s, data="drop.csv")

``simulate``, ``montecarlo``, ``identify`` and ``diagnose`` are the command modules themselves, made
callable (see :mod:`airdrop._callable`), so ``airdrop.montecarlo.runner`` stays importable.
"""

__version__ = "0.1.0"

_LAZY = {"load": ("airdrop.scenario.loaded", "load"), "LoadedScenario": ("airdrop.scenario.loaded", "LoadedScenario"),
         "Result": ("airdrop.output.results", "Result")}
_COMMANDS = ("simulate", "montecarlo", "identify", "diagnose")


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    if name in _COMMANDS:
        return importlib.import_module(f"airdrop.{name}")  # the import also sets the attribute
    raise AttributeError(f"module 'airdrop' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_LAZY, *_COMMANDS])
