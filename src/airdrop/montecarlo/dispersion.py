"""Monte Carlo dispersions: the ``dispersions:`` and ``correlations:`` sections of a scenario.

A dispersion is keyed by the same dotted path as ``--set`` (``vehicle.mass_kg``,
``parachutes.test.cd``, ``sequence.test_eject.when.dynamic_pressure_pa``) and gives one marginal
distribution::

    dispersions:
      release.speed_mps: {normal: {sigma: 2}}                     # mean = nominal value
      vehicle.mass_kg: {normal: {sigma_pct: 1}}                   # sigma = 1 % of the mean
      parachutes.test.cd: {truncated_normal: {sigma_pct: 5, low: 0.6, high: 0.9}}
      environment.wind.from_deg: {uniform: [0, 360]}              # or {low: 0, high: 360}
      parachutes.main.cd: {lognormal: {sigma_log: 0.05}}          # median = nominal value
    correlations:
      - {between: [vehicle.mass_kg, vehicle.inertia_kgm2.1], rho: 0.6}

Correlated factors use a Gaussian copula: per sample a vector of independent standard normals
``z`` is drawn, correlated as ``y = C z`` with ``C`` the Cholesky factor of the correlation matrix
(an error if it is not positive definite), and each factor is ``x_j = F_j^-1(Phi(y_j))``. ``rho`` is
therefore the correlation of the normal scores; for normal marginals it is the Pearson correlation of
the factors, for others the rank correlation is ``6/pi asin(rho/2)``.

Keys may also be nested sections (``vehicle: {mass_kg: {normal: ...}}``), which is what
``--set dispersions.vehicle.mass_kg={normal: {sigma: 5}}`` writes; such an override replaces that one
factor and keeps the order of the others. Sampled values are flown as drawn, without the range
checks of the scenario format: use ``truncated_normal`` to keep a factor physical (a positive speed).

Sample ``i`` of a run with seed ``s`` is decided by ``(s, i)`` alone: its normals come from
``numpy.random.default_rng([s, i])`` and its turbulence seed from ``SeedSequence([s, i, 1])``, so
results do not depend on the number of samples, the chunking, the number of jobs or the backend.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import special

from ..errors import InputError
from ..scenario import located
from ..scenario.compile import Compiled, parameter_slot

KINDS = ("normal", "truncated_normal", "uniform", "lognormal")
GUST_STREAM = 1  # third SeedSequence word of the turbulence seed stream


# ----------------------------------------------------------------------------- distributions
@dataclass(frozen=True)
class Distribution:
    """One marginal distribution, in the units of the dispersed parameter.

    Attributes
    ----------
    kind : str
        ``normal``, ``truncated_normal``, ``uniform`` or ``lognormal``.
    params : dict
        Resolved parameters: ``mean``/``sigma`` (normal), ``mean``/``sigma``/``low``/``high``
        (truncated normal, bounds may be infinite), ``low``/``high`` (uniform),
        ``median``/``sigma_log`` (lognormal, sigma of the natural log).
    """

    kind: str
    params: dict

    def from_normal(self, y: np.ndarray) -> np.ndarray:
        """Map standard normal scores ``y`` to this distribution, ``F^-1(Phi(y))``.

        Parameters
        ----------
        y : numpy.ndarray
            Standard normal scores (any shape).

        Returns
        -------
        numpy.ndarray
            Values in the parameter's units, same shape as ``y``.
        """
        y = np.asarray(y, dtype=float)
        p = self.params
        if self.kind == "normal":
            return p["mean"] + p["sigma"] * y
        if self.kind == "lognormal":
            return p["median"] * np.exp(p["sigma_log"] * y)
        if self.kind == "uniform":
            return p["low"] + (p["high"] - p["low"]) * special.ndtr(y)
        from scipy import stats

        a, b = self._ab()
        lo_side = stats.truncnorm.ppf(special.ndtr(y), a, b)
        hi_side = stats.truncnorm.isf(special.ndtr(-y), a, b)  # keeps precision in the upper tail
        return p["mean"] + p["sigma"] * np.where(y <= 0.0, lo_side, hi_side)

    def _ab(self):
        p = self.params
        return (p["low"] - p["mean"]) / p["sigma"], (p["high"] - p["mean"]) / p["sigma"]

    def moments(self) -> tuple[float, float]:
        """Theoretical mean and standard deviation (parameter units)."""
        p = self.params
        if self.kind == "normal":
            return p["mean"], p["sigma"]
        if self.kind == "lognormal":
            s2 = p["sigma_log"] ** 2
            return p["median"] * math.exp(s2 / 2), p["median"] * math.sqrt(math.expm1(s2) * math.exp(s2))
        if self.kind == "uniform":
            return 0.5 * (p["low"] + p["high"]), (p["high"] - p["low"]) / math.sqrt(12.0)
        from scipy import stats

        a, b = self._ab()
        m, v = stats.truncnorm.stats(a, b, moments="mv")
        return p["mean"] + p["sigma"] * float(m), p["sigma"] * math.sqrt(float(v))

    def describe(self) -> dict:
        """JSON-able description: kind, resolved parameters, theoretical mean and std."""
        mean, std = self.moments()
        params = {k: (None if not math.isfinite(v) else float(v)) for k, v in self.params.items()}
        return {"distribution": self.kind, **params, "expected_mean": mean, "expected_std": std}


@dataclass(frozen=True)
class Factor:
    """A dispersed parameter: dotted ``path``, its ``slot`` in the parameter vector, its
    ``nominal`` value (parameter units) and its marginal ``dist``."""

    path: str
    slot: int
    nominal: float
    dist: Distribution


@dataclass
class DispersionPlan:
    """The parsed dispersions of a scenario: factors, correlation matrix and its Cholesky factor."""

    factors: list[Factor]
    correlation: np.ndarray
    cholesky: np.ndarray
    correlations: list[dict] = field(default_factory=list)

    @property
    def paths(self) -> list[str]:
        """Dotted paths of the dispersed factors, in sampling order."""
        return [f.path for f in self.factors]

    @property
    def slots(self) -> np.ndarray:
        """Parameter-vector slots of the factors."""
        return np.array([f.slot for f in self.factors], dtype=np.int64)

    def normal_scores(self, seed: int, start: int, stop: int) -> np.ndarray:
        """Correlated standard normal scores of samples ``start .. stop - 1``, shape (n, k)."""
        k = len(self.factors)
        z = np.empty((stop - start, k))
        for row, i in enumerate(range(start, stop)):
            z[row] = np.random.default_rng([seed, i]).standard_normal(k)
        return z @ self.cholesky.T

    def sample(self, seed: int, start: int, stop: int, sampler=None) -> np.ndarray:
        """Factor values of samples ``start .. stop - 1``, shape (n, k), parameter units.

        Parameters
        ----------
        seed : int
            Run seed (non-negative).
        start, stop : int
            Sample index range (sample ``i`` depends only on ``(seed, i)``).
        sampler : airdrop.montecarlo.sampling.Sampler, optional
            Where the independent normal scores come from (default: pseudo-random, as ``random``).
        """
        if sampler is None or sampler.kind == "random":
            y = self.normal_scores(seed, start, stop)
        else:
            y = sampler.normal_scores(seed, start, stop, len(self.factors)) @ self.cholesky.T
        x = np.empty_like(y)
        for j, f in enumerate(self.factors):
            x[:, j] = f.dist.from_normal(y[:, j])
        return x

    def apply(self, p: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Parameter matrix (n, len(p)): the nominal vector ``p`` with the factor values written in."""
        P = np.tile(np.asarray(p, dtype=float), (values.shape[0], 1))
        if self.factors:
            P[:, self.slots] = values
        return P

    def describe(self) -> dict:
        """JSON-able plan: each factor with its nominal value and distribution, and the correlations."""
        return {"factors": [{"path": f.path, "nominal": f.nominal, **f.dist.describe()} for f in self.factors],
                "correlations": self.correlations}

    def fingerprint(self) -> str:
        """SHA-256 of the resolved plan (used to check that a resumed run is the same run)."""
        text = json.dumps(self.describe(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()


def gust_seeds(seed: int, start: int, stop: int) -> np.ndarray:
    """Turbulence seeds of samples ``start .. stop - 1``, each from ``SeedSequence([seed, i, 1])``."""
    return np.array([int(np.random.SeedSequence([seed, i, GUST_STREAM]).generate_state(1, np.uint32)[0])
                     for i in range(start, stop)], dtype=np.int64)


# ----------------------------------------------------------------------------- parsing
def _number(where: str, key: str, value, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise InputError(f"{where}: {key} must be a finite number (got {value!r})")
    if positive and value <= 0:
        raise InputError(f"{where}: {key} must be positive (got {value!r})")
    return float(value)


def _keys(where: str, spec, allowed: tuple[str, ...]) -> dict:
    if not isinstance(spec, dict):
        raise InputError(f"{where}: expected a mapping with keys {', '.join(allowed)} (got {spec!r})")
    for k in spec:
        if k not in allowed:
            hint = difflib.get_close_matches(str(k), allowed, n=1)
            raise InputError(f"{where}: unknown key '{k}'" + (f"; did you mean '{hint[0]}'?" if hint else "")
                             + f" (allowed: {', '.join(allowed)})")
    return spec


def _sigma(where: str, spec: dict, mean: float) -> float:
    given = [k for k in ("sigma", "sigma_pct") if k in spec]
    if len(given) != 1:
        raise InputError(f"{where}: give exactly one of sigma (parameter units) or sigma_pct (% of the mean)")
    if given[0] == "sigma":
        return _number(where, "sigma", spec["sigma"], positive=True)
    pct = _number(where, "sigma_pct", spec["sigma_pct"], positive=True)
    if mean == 0.0:
        raise InputError(f"{where}: sigma_pct is relative to the mean, which is 0 here; give sigma instead")
    return abs(mean) * pct / 100.0


def parse_distribution(path: str, spec, nominal: float) -> Distribution:
    """Parse one dispersion entry.

    Parameters
    ----------
    path : str
        Dotted parameter path (for messages).
    spec : dict
        ``{kind: parameters}`` with kind one of ``normal`` ({mean?, sigma | sigma_pct}),
        ``truncated_normal`` ({mean?, sigma | sigma_pct, low?, high?}, at least one bound),
        ``uniform`` ([low, high] or {low, high}) or ``lognormal`` ({sigma_log, median?}).
    nominal : float
        The scenario's value, the default mean (normal kinds) or median (lognormal).

    Returns
    -------
    Distribution

    Raises
    ------
    InputError
        For an unknown kind, unknown or missing keys, or values out of range.
    """
    where = f"dispersions.{path}"
    if not isinstance(spec, dict) or len(spec) != 1:
        raise InputError(f"{where}: give one distribution, e.g. {{normal: {{sigma: 2}}}} (kinds: {', '.join(KINDS)})")
    (kind, args), = spec.items()
    if kind not in KINDS:
        hint = difflib.get_close_matches(str(kind), KINDS, n=1)
        raise InputError(f"{where}: unknown distribution '{kind}'" + (f"; did you mean '{hint[0]}'?" if hint else "")
                         + f" (allowed: {', '.join(KINDS)})")
    where = f"{where}.{kind}"
    if kind == "uniform":
        if isinstance(args, (list, tuple)):
            if len(args) != 2:
                raise InputError(f"{where}: give [low, high] (got {args!r})")
            args = {"low": args[0], "high": args[1]}
        _keys(where, args, ("low", "high"))
        if "low" not in args or "high" not in args:
            raise InputError(f"{where}: give both low and high")
        low, high = _number(where, "low", args["low"]), _number(where, "high", args["high"])
        if not low < high:
            raise InputError(f"{where}: low ({low:g}) must be below high ({high:g})")
        return Distribution(kind, {"low": low, "high": high})
    if kind == "lognormal":
        _keys(where, args, ("sigma_log", "median"))
        if "sigma_log" not in args:
            raise InputError(f"{where}: give sigma_log (standard deviation of the natural log)")
        median = _number(where, "median", args.get("median", nominal))
        if median <= 0:
            raise InputError(f"{where}: the median must be positive (got {median:g}"
                             + ("; the nominal value is used when median is not given)" if "median" not in args else ")"))
        return Distribution(kind, {"median": median, "sigma_log": _number(where, "sigma_log", args["sigma_log"], True)})
    allowed = ("mean", "sigma", "sigma_pct") + (("low", "high") if kind == "truncated_normal" else ())
    _keys(where, args, allowed)
    mean = _number(where, "mean", args.get("mean", nominal))
    sigma = _sigma(where, args, mean)
    if kind == "normal":
        return Distribution(kind, {"mean": mean, "sigma": sigma})
    if "low" not in args and "high" not in args:
        raise InputError(f"{where}: give low and/or high (without bounds use normal)")
    low = _number(where, "low", args["low"]) if "low" in args else -math.inf
    high = _number(where, "high", args["high"]) if "high" in args else math.inf
    if not low < high:
        raise InputError(f"{where}: low ({low:g}) must be below high ({high:g})")
    mass = special.ndtr((high - mean) / sigma) - special.ndtr((low - mean) / sigma)
    if mass < 1e-9:
        raise InputError(f"{where}: [low, high] = [{low:g}, {high:g}] holds almost none of N({mean:g}, {sigma:g}^2)")
    return Distribution(kind, {"mean": mean, "sigma": sigma, "low": low, "high": high})


def _correlation(cors, paths: list[str]) -> tuple[np.ndarray, list[dict]]:
    k = len(paths)
    c = np.eye(k)
    seen: dict[tuple[int, int], int] = {}
    clean = []
    if cors is None:
        return c, clean
    if not isinstance(cors, list):
        raise InputError("correlations: expected a list of {between: [pathA, pathB], rho: value}")
    for n, item in enumerate(cors):
        where = f"correlations[{n}]"
        _keys(where, item, ("between", "rho"))
        pair, rho = item.get("between"), item.get("rho")
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(s, str) for s in pair):
            raise InputError(f"{where}: between must be two dotted paths, e.g. [vehicle.mass_kg, parachutes.test.cd]")
        for s in pair:
            if s not in paths:
                hint = difflib.get_close_matches(s, paths, n=1)
                raise InputError(f"{where}: '{s}' is not a dispersed factor" + (f"; did you mean '{hint[0]}'?" if hint else "")
                                 + " (correlated factors need an entry under dispersions:)")
        if pair[0] == pair[1]:
            raise InputError(f"{where}: a factor cannot be correlated with itself ({pair[0]})")
        rho = _number(where, "rho", rho)
        if not -1.0 < rho < 1.0:
            raise InputError(f"{where}: rho must be strictly between -1 and 1 (got {rho:g})")
        a, b = sorted((paths.index(pair[0]), paths.index(pair[1])))
        if (a, b) in seen:
            raise InputError(f"{where}: the pair {pair} is already correlated in correlations[{seen[(a, b)]}]")
        seen[(a, b)] = n
        c[a, b] = c[b, a] = rho
        clean.append({"between": list(pair), "rho": rho})
    return c, clean


def flatten(disp: dict, index: dict, prefix: str = "", out: dict | None = None) -> dict:
    """Dotted path -> distribution spec, from flat keys, nested sections or a mix.

    ``--set dispersions.vehicle.mass_kg={normal: {sigma: 5}}`` writes the nested form
    ``{vehicle: {mass_kg: {...}}}``; a key is a leaf when its path is a numeric parameter of the
    scenario (``index``) or its value is not a section. A path given twice (flat in the file, nested by
    ``--set``) keeps its first position with the later value, so an override does not reorder factors.
    """
    out = {} if out is None else out
    for key, value in disp.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        nested = (path not in index and isinstance(value, dict) and value and not set(value) & set(KINDS)
                  and all(isinstance(v, dict) for v in value.values()))
        if nested:
            flatten(value, index, path, out)
        else:
            out[path] = value
    return out


def parse_dispersions(scen, comp: Compiled) -> DispersionPlan:
    """Validate a scenario's ``dispersions:`` and ``correlations:`` against its compiled parameters.

    Parameters
    ----------
    scen : airdrop.scenario.Scenario
        The validated scenario (``scen.dispersions``, ``scen.correlations`` are raw mappings).
    comp : airdrop.scenario.compile.Compiled
        The compiled scenario: nominal values and dotted-path slots.

    Returns
    -------
    DispersionPlan
        Factors in the order written, the correlation matrix and its Cholesky factor.

    Raises
    ------
    InputError
        A path that is not a numeric parameter, a bad distribution, a bad correlation entry, or a
        correlation matrix that is not positive definite; with the file, line and column of the
        entry when the scenario came from a file.
    """
    with located(scen):
        return _parse_dispersions(scen, comp)


def _parse_dispersions(scen, comp: Compiled) -> DispersionPlan:
    disp = flatten(scen.dispersions or {}, comp.index)
    factors = []
    for path, spec in disp.items():
        try:
            slot = parameter_slot(comp, str(path))
        except InputError as exc:
            raise InputError(f"dispersions.{exc}") from None
        nominal = float(comp.p[slot])
        factors.append(Factor(str(path), slot, nominal, parse_distribution(str(path), spec, nominal)))
    paths = [f.path for f in factors]
    corr, clean = _correlation(scen.correlations, paths)
    try:
        chol = np.linalg.cholesky(corr)
    except np.linalg.LinAlgError:
        lam = float(np.linalg.eigvalsh(corr).min())
        raise InputError(f"correlations: the correlation matrix is not positive definite (smallest eigenvalue "
                         f"{lam:.3g}); the rho values contradict each other") from None
    return DispersionPlan(factors, corr, chol, clean)
