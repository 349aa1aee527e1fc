"""``diagnose``: what the simulation gets wrong against measured data, why, and the gain of fixing it.

1. Noise: each channel's noise sigma is read off the record itself (:mod:`airdrop.diagnose.noise`),
   or given (``--sigma``); residuals are in its units, and what the instrument can resolve
   (identifiability) is judged with it, never with the misfit.
2. Baseline: the scenario as given is flown at the data times; each channel's residual is
   described (RMSE and bias; by stage, altitude band and time; tests for structure).
3. Held-out data: many short blocks alternating fit / held out inside every stage
   (:mod:`airdrop.diagnose.holdout`).
4. Candidates (:mod:`airdrop.diagnose.effects`) are screened (:mod:`airdrop.diagnose.search`) and
   whole explanations built stepwise with removals and swaps, scored by one number, the Laplace
   evidence under the likelihood of each explanation's own residuals (effective samples)
   (:mod:`airdrop.diagnose.explanations`); every threshold is in :mod:`airdrop.diagnose.criteria`.
5. The report: the chosen explanation with its intervals, the equivalent ones and the measurement
   that would separate them, the posterior probabilities of the explanations visited, the
   implausible candidates and what they absorb, and the misfit left by stage, band and channel.
6. Flights that land before the data end are continued past the ground at their landing velocity
   (:mod:`airdrop.identify.sampling`): residuals stay finite and smooth, and the baseline is scored
   exactly like every candidate.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..core import layout as L
from ..errors import InputError
from ..identify.optimisers import parameter_uncertainty
from ..identify.problem import fly_sampled
from ..identify.sampling import CONTINUATION, sampled
from ..scenario import scenario_dict, validate_data
from ..scenario.compile import compile_scenario
from .criteria import table as criteria_table
from .criteria import value
from .dragvariable import drag_verdict
from .effects import (
    apply_sensors,
    baseline_flow,
    catalogue,
    drift_wind,
    line_stretch_delays,
    sensors_from_scenario,
)
from .explanations import accepted_table, implausible_table, misfit_left, pooled, posterior_table, search
from .holdout import blocks
from .noise import channel_noise
from .report import report_text
from .residuals import _stage_and_state, baseline_flight, describe_residuals
from .scoring import ar1
from .search import at_bound, spec_key, write_values

POOL_THREADS = min(2, os.cpu_count() or 1)  # threads flying a batch; candidates screened side by side
FLIGHT_CACHE = 400  # flights kept for reuse (each n_t x n_channels floats: ~30 MB for 3,000 x 3)
PRIORS_TEXT = ("Gaussian, centred on the scenario's values; sigma from dispersions: or the defaults of "
               "airdrop.diagnose.priors.DEFAULTS (sensor faults start with prior odds e^-1 against physics)")


def _fly_rows(item) -> np.ndarray:
    """One chunk of a batch's rows, flown and sampled: ``item`` is (compiled scenario, rows, times, channels)
    (a module-level function of plain data, so a process or Dask worker can run it)."""
    comp, P, times, channels = item
    return fly_sampled(comp, P, times, channels)


class Fitter:
    """Weighted residuals of a model (scenario mapping + fitted parameters) against the data."""

    def __init__(self, raw: dict, base: Path, times: np.ndarray, data: np.ndarray, channels: list[str], sigma: np.ndarray):
        self.base = base
        self.times = times
        self.data = data
        self.channels = channels
        self.sigma = sigma
        self.mask = np.isfinite(data)
        self.n = int(self.mask.sum())
        self.set_stages(np.zeros(times.size, dtype=object), np.full(times.size, np.nan))
        self.raw = raw
        self.ground = float(raw["environment"].get("ground_altitude_m", 0.0))
        self.evaluations = 0  # distinct flights (scenario, parameter row) the diagnosis needed
        self._counted: set = set()  # their keys: a count that thread timing and cache eviction leave alone
        self.penalty = 1e3
        self.pool = None  # a parallel.TaskPool for the rows of a batch (threads, loky or Dask), or None
        self._compiled: dict = {}
        self._keys: dict[int, str] = {}  # id of a memoised compiled scenario -> its key
        self._flights: OrderedDict = OrderedDict()  # (scenario key, parameter row) -> sampled channels
        self._lock = threading.Lock()

    def set_stages(self, stages: np.ndarray, altitude_m: np.ndarray) -> None:
        """The nominal flight's stage and altitude at every data row; the held-out blocks follow the stages."""
        self.stages = np.asarray(stages, dtype=object)
        self.altitude = np.asarray(altitude_m, float)
        self.block = blocks(self.stages, self.times)
        self.train_rows = self.block % 2 == 0

    def compile(self, raw: dict):
        """The scenario mapping compiled, windowed to the data (memoised: fits and holdouts share it)."""
        key = json.dumps(raw, sort_keys=True, default=str)
        comp = self._compiled.get(key)
        if comp is None:
            comp = compile_scenario(validate_data(raw), self.base)
            comp.opts[L.O_MAX_TIME] = min(comp.opts[L.O_MAX_TIME], float(self.times[-1]) + 1e-6)
            with self._lock:  # two threads may compile the same scenario: both get the first one stored
                comp = self._compiled.setdefault(key, comp)
                self._keys[id(comp)] = key
        return comp

    def remember(self, comp, p: np.ndarray, sim: np.ndarray) -> None:
        """Keep ``sim`` (n_t, n_channels), flown elsewhere, as the sampled channels of the row ``p`` of
        ``comp`` (a compiled scenario of :meth:`compile`): :meth:`simulate` then does not fly it again."""
        row = (self._keys[id(comp)], p.tobytes())
        with self._lock:
            self._count([row])
            self._flights[row] = sim.copy()

    def _count(self, rows: list) -> None:
        """Count the distinct flights among ``rows`` (under the lock): two threads that both miss the cache
        for one row, or a row flown again after the cache dropped it, count once, so ``simulations`` in
        ``diagnosis.json`` does not depend on thread timing."""
        for r in rows:
            if r[0] is None:
                self.evaluations += 1
            elif r not in self._counted:
                self._counted.add(r)
                self.evaluations += 1

    def _fly(self, comp, P: np.ndarray) -> np.ndarray:
        """Sampled channels of the rows of ``P``; a row flown before (same scenario, same values) is not
        flown again: a sensor-model fit, the baseline of every candidate and, with several flights, the
        flights a per-flight effect leaves alone all reuse their flights."""
        key = self._keys.get(id(comp))
        rows = [(key, P[i].tobytes()) for i in range(P.shape[0])]
        with self._lock:  # least recently used out first: a baseline every candidate needs stays
            out = [self._flights.get(r) if key is not None else None for r in rows]
            for r, o in zip(rows, out):
                if o is not None:
                    self._flights.move_to_end(r)
        todo = [i for i, o in enumerate(out) if o is None]
        if todo:
            Pt = P[todo]
            if self.pool is not None and len(todo) >= 2:
                chunks = np.array_split(Pt, min(len(todo), self.pool.workers))
                sims = np.concatenate(self.pool.map(_fly_rows, [(comp, c, self.times, self.channels) for c in chunks]))
            else:
                sims = fly_sampled(comp, Pt, self.times, self.channels)
            with self._lock:
                self._count([rows[i] for i in todo])
                for i, sim in zip(todo, sims):
                    out[i] = sim
                    if key is not None:  # a copy: a view would keep the whole batch alive
                        self._flights[rows[i]] = sim.copy()
                while len(self._flights) > FLIGHT_CACHE:
                    self._flights.popitem(last=False)
        return np.stack(out)

    def simulate(self, raw: dict, comp, paths: list[str], extras: list[str], X: np.ndarray) -> np.ndarray:
        """(n, T, C) simulated channels after the sensors, for rows of ``paths + extras`` values."""
        X = np.atleast_2d(X)
        ns = len(paths)
        slots = [comp.index[p] for p in paths]
        uniq, inv = np.unique(X[:, :ns], axis=0, return_inverse=True) if ns else (np.zeros((1, 0)), np.zeros(X.shape[0], int))
        P = np.tile(comp.p, (uniq.shape[0], 1))
        if ns:
            P[:, slots] = uniq
        sim = self._fly(comp, P)[np.ravel(inv)]
        # the scenario's own sensor models, except those being fitted now
        names, vals = sensors_from_scenario(raw)
        keep = [i for i, n in enumerate(names) if n not in extras]
        if keep:
            sim = apply_sensors(self.times, sim, self.channels, [names[i] for i in keep],
                                np.repeat(vals[:, keep], sim.shape[0], axis=0), self.ground)
        if extras:
            sim = apply_sensors(self.times, sim, self.channels, extras, X[:, ns:], self.ground)
        return sim

    def residuals(self, sim: np.ndarray, rows=None) -> np.ndarray:
        """(n, m) weighted residuals over the finite data points of ``rows`` (all by default)."""
        mask = self.mask if rows is None else self.mask & rows[:, None]
        r = (sim - self.data[None]) / self.sigma[None, None, :]
        out = r[:, mask]
        # a flight that failed or ended early: a finite penalty far above any misfit seen so far
        return np.where(np.isfinite(out), out, self.penalty)

    def chi2(self, sim, rows=None) -> float:
        return float(np.sum(self.residuals(sim, rows) ** 2))


@dataclasses.dataclass
class FlightSetup:
    """One flight prepared for the diagnosis: its fitter, baseline and candidate effects."""

    name: str
    raw: dict
    fitter: Fitter
    sim0: np.ndarray
    baseline: dict
    catalogue: list


def _setup(raw: dict, base: Path, data, channels: list[str], sigma: dict | None, name: str) -> FlightSetup:
    t_all = data["time_s"].to_numpy(float)
    sel = t_all >= 0.0
    times = np.ascontiguousarray(t_all[sel])
    values = data.loc[sel, channels].to_numpy(dtype=float, na_value=np.nan)
    keep = np.isfinite(values).any(axis=1)
    times, values = times[keep], values[keep]
    if times.size < 20:
        raise InputError(f"diagnose: {name}: {times.size} data rows from release on; need at least 20")
    sig = np.array([channel_noise(c, values[:, j], (sigma or {}).get(c)) for j, c in enumerate(channels)])
    if not np.all(np.isfinite(sig)) or np.any(sig <= 0):
        bad = [c for c, s in zip(channels, sig) if not (np.isfinite(s) and s > 0)]
        raise InputError(f"diagnose: {name}: cannot estimate the noise of {', '.join(bad)}; give --sigma CHANNEL=VALUE")
    fit = Fitter(raw, base, times, values, channels, sig)
    comp0 = fit.compile(raw)
    flight0 = baseline_flight(comp0, times)  # flown once: the baseline's channels, stages, flow and line stretch
    fit.remember(comp0, comp0.p, sampled(flight0, times, channels)[0])
    sim0 = fit.simulate(raw, comp0, [], [], np.zeros((1, 0)))
    # failed flights (never a landing: flights continue past the ground) cost a fixed finite
    # penalty, set once before anything is scored, the same for the baseline and every candidate
    fit.penalty = 10.0 * max(1e3, float(np.nanmax(np.abs((sim0[0] - values) / sig))))
    stages, alt, qbar, fired = _stage_and_state(comp0, times, flight0)
    fit.set_stages(stages, alt)
    baseline_desc = describe_residuals(times, sim0[0] - values, channels, sig, stages, alt, qbar)
    active, opened = [], []  # which parachutes matter for these data
    for e in raw.get("sequence", []):
        if e["name"] in fired and fired[e["name"]] <= times[-1]:
            for ch in e.get("deploy", []):
                if ch not in active:
                    active.append(ch)
                if fired[e["name"]] >= times[0] - 1e-9 and ch not in opened:
                    opened.append(ch)
    ranges = {c: float(np.nanmax(values[:, j]) - np.nanmin(values[:, j])) for j, c in enumerate(channels)}
    alt_ref = values[:, channels.index("altitude_m")] if "altitude_m" in channels else alt
    rh = data.loc[sel, "relative_humidity_pct"].to_numpy(float) if "relative_humidity_pct" in data.columns else np.zeros(0)
    deploy_t = {ch: fired[e["name"]] for e in raw.get("sequence", []) if e["name"] in fired
                for ch in e.get("deploy", []) if ch in opened}
    cands = catalogue(raw, comp0, channels, alt_ref[np.isfinite(alt_ref)] if np.isfinite(alt_ref).any() else alt, ranges,
                      active, opened, drift=lambda nodes: drift_wind(times, values, channels, nodes),
                      humidity_pct=float(np.nanmedian(rh)) if np.isfinite(rh).any() else None,
                      flow=baseline_flow(flight0, times),
                      line_stretch=_line_stretch(comp0, flight0, times, values, channels, sig, deploy_t))
    return FlightSetup(name, raw, fit, sim0, baseline_desc, cands)


def _line_stretch(comp, flight0, times, values, channels, sig, deploy_t) -> dict:
    """Line stretch seen by an accelerometer (effects.line_stretch_delays), with the baseline's airspeed
    (``flight0``: residuals.baseline_flight) at each deploy event (the last data time before it)."""
    seen = line_stretch_delays(times, values, channels, sig, deploy_t)
    if seen:
        vq = sampled(flight0, times, ["airspeed_mps", "qbar_pa"])[0]
        for name, rec in seen.items():
            k = max(int(np.searchsorted(times, deploy_t[name], side="right")) - 1, 0)
            v, q = float(vq[k, 0]), float(vq[k, 1])
            rec["airspeed_mps"] = v if np.isfinite(v) else None
            # the open canopy's axial air mass, aerodynamics.apparent_mass: k11 rho (2/3) pi r_p^3
            pre = f"parachutes.{name}."
            try:
                k11 = float(comp.p[comp.index[pre + "apparent_mass.k11"]])
                ratio = float(comp.p[comp.index[pre + "apparent_mass.projected_diameter_ratio"]])
                area = float(comp.p[comp.index[pre + "area_m2"]])
            except KeyError:
                continue
            rho = 2.0 * q / (v * v) if v > 0.0 and np.isfinite(q) else 0.0
            rec["air_mass_kg"] = k11 * rho * 2.0 / 3.0 * math.pi * (ratio * math.sqrt(area / math.pi)) ** 3
    return seen


def diagnose(raw: dict, base: Path, data, channels: list[str], sigma: dict | None = None, seed: int = 0,
             max_effects: int | None = None, progress=None, explanations: int | None = None) -> dict:
    """Diagnose a scenario (plain mapping with defaults) against measured data (one flight).

    Returns a dict with the diagnosis.json content plus ``_extended_raw`` (the extended scenario
    mapping) and ``_frames`` (times, data, baseline and extended simulations) for outputs and plots.
    ``seed`` is accepted for the API's symmetry: the diagnosis draws no random numbers.
    """
    res = diagnose_flights([(raw, base, data, "flight")], channels, sigma=sigma, max_effects=max_effects,
                           progress=progress, explanations=explanations)
    res["_extended_raw"] = res.pop("_extended_raws")[0]
    res["_frames"] = res.pop("_frames_all")[0]
    return res


def diagnose_flights(flights: list[tuple], channels: list[str], sigma: dict | None = None,
                     max_effects: int | None = None, progress=None, explanations: int | None = None,
                     backend: str = "threads", jobs: int = -1, scheduler: str | None = None) -> dict:
    """Diagnose several flights at once: ``flights`` are (raw, base, data, name).

    Hardware effects share their parameters across the flights; the day and the instruments are
    per flight (:mod:`airdrop.diagnose.search`). The channels must be in every flight's data.
    ``explanations``: how many of the most probable other candidates each accepted effect is swapped
    against (default: criteria ``swap_alternatives``). ``backend``, ``jobs``, ``scheduler``: where the
    flights of a batch are flown (:func:`airdrop.parallel.task_pool`: threads of this process, loky
    processes or a Dask cluster); the answer does not depend on them (every flight is deterministic).
    """
    max_effects = int(value("max_effects")) if max_effects is None else max_effects
    setups = [_setup(raw, base, data, channels, sigma, name) for raw, base, data, name in flights]
    from ..parallel import task_pool

    # the flight kernel releases the GIL: threads fly a batch's rows (and screen candidates) side by side
    workers = POOL_THREADS if backend == "threads" and jobs == -1 else jobs
    with task_pool(backend, workers, scheduler) as pool:
        for s in setups:
            s.fitter.pool = pool if pool.workers > 1 or backend != "threads" else None
        try:
            ctx, ex = search(setups, max_effects, progress, POOL_THREADS, explanations)
            return _finish(setups, ctx, ex, channels)
        finally:
            for s in setups:
                s.fitter.pool = None


def _parameter_table(ctx, ex, accepted) -> None:
    """Final values (the one source for the report, diagnosis.json and the extended scenario) and intervals:
    the least-squares covariance under each channel's AR(1) residuals (identify.optimisers)."""
    if not ex.specs:
        return
    raws = write_values(ctx.raws0, [p for i in ex.members for p in ctx.opts[i].parts], [], [])
    fixed = [dataclasses.replace(s, start=v) for s, v in zip(ex.specs, ex.x)]
    _, _, jac, res = ctx.joint.fit(raws, fixed, max_nfev=1)  # the Jacobian at the final values
    names = [spec_key(s) for s in ex.specs]
    unc = parameter_uncertainty(jac, res, x=ex.x, names=names, channel_index=ctx.joint.labels_all)
    for a in accepted:
        i0, i1 = a["spec_index"]
        a["parameters"] = {}
        for s, v, nm in zip(ex.specs[i0:i1], ex.x[i0:i1], names[i0:i1]):
            p = dict(unc["parameters"][nm])
            p["value"] = float(v)
            p["at_bound"] = at_bound(s, v)
            p["search_box"] = [s.lo, s.hi]
            a["parameters"][nm] = p
        centre, sigma, src = ctx.priors.of([(s.name, s.lo, s.hi, s.prior_centre) for s in ex.specs[i0:i1]])
        from .priors import describe

        a["priors"] = describe(names[i0:i1], centre, sigma, src, ex.x[i0:i1])
        a["unidentifiable"] = [g for g in unc.get("unidentifiable", []) if set(g) & set(names[i0:i1])]


def _written_values(ex, accepted) -> np.ndarray:
    """The fitted values as the extended scenario carries them: to the precision their 95 % interval
    supports (output.units.round_to_interval), not 16 digits."""
    from ..output.units import round_to_interval

    half = {}
    for a in accepted:
        for name, p in a.get("parameters", {}).items():
            lo, hi = p.get("ci95") or (None, None)
            half[name] = 0.5 * (hi - lo) if lo is not None and hi is not None else None
    return np.array([round_to_interval(v, half.get(spec_key(s))) for s, v in zip(ex.specs, ex.x)])


def _stats(resid, channels):
    return ({c: float(np.sqrt(np.nanmean(resid[:, j] ** 2))) for j, c in enumerate(channels)},
            {c: float(np.nanmean(resid[:, j])) for j, c in enumerate(channels)})


def _finish(setups, ctx, ex, channels) -> dict:
    names = [s.name for s in setups]
    accepted = accepted_table(ctx, ex, names)
    _parameter_table(ctx, ex, accepted)
    # the cause first: the effect the data need most (the largest loss of evidence without it), not the
    # one that happened to enter the search first
    accepted.sort(key=lambda a: a["minus2_ln_bayes"])
    parts = [p for i in ex.members for p in ctx.opts[i].parts]
    ext_raws = write_values(ctx.raws0, parts, ex.specs, _written_values(ex, accepted))
    sims1 = ctx.joint.simulate(ext_raws, [], np.zeros((1, 0)))
    chi2_1 = float(np.sum(ctx.joint.residuals(sims1) ** 2))
    rho_left = ar1(ex.r, ctx.joint.labels_all, ctx.joint.n_channels)
    per_flight = []
    for k, (s, sim1) in enumerate(zip(setups, sims1)):
        rb, bb = _stats(s.sim0[0] - s.fitter.data, channels)
        re_, be = _stats(sim1[0] - s.fitter.data, channels)
        per_flight.append({"name": s.name, "n_points": s.fitter.n, "baseline": {"rmse": rb, "bias": bb,
                           "residuals": s.baseline}, "extended": {"rmse": re_, "bias": be},
                           "noise_sigma": {c: float(v) for c, v in zip(channels, s.fitter.sigma)},
                           "residual_correlation_left": {c: float(rho_left[k * len(channels) + j])
                                                         for j, c in enumerate(channels)}})
    for a in accepted:
        a.pop("spec_index")
        a.pop("scope_index")
    left = misfit_left(ctx, ex.r)
    unexplained = [d for d in left if d["above_noise"]]
    first = per_flight[0]
    sse0, sse1 = float(np.sum(ctx.held_0 ** 2)), float(np.sum(ex.held ** 2))
    result = {
        "cause": accepted[0]["effect"] if accepted else "none",
        "effects": accepted,
        "baseline": {**first["baseline"], "rmse_pooled_noise_units": pooled(ctx.chi2_0, ctx.n)},
        "extended": {**first["extended"], "rmse_pooled_noise_units": pooled(chi2_1, ctx.n)},
        "gain": {"rmse_ratio": math.sqrt(chi2_1 / ctx.chi2_0) if ctx.chi2_0 > 0 else 1.0,
                 "holdout_rmse_ratio": math.sqrt(sse1 / sse0) if sse0 > 0 else 1.0},
        "noise_sigma": first["noise_sigma"],
        "residual_correlation_left": first["residual_correlation_left"],
        "unexplained": {"at_noise": not unexplained, "segments": unexplained[:12],
                        "share_of_baseline_misfit": chi2_1 / ctx.chi2_0 if ctx.chi2_0 > 0 else 0.0},
        "explanations": posterior_table(ctx, ex),
        "implausible": implausible_table(ctx),
        "channels": channels,
        "n_points": ctx.n,
        "candidates_tried": ctx.tried,
        "drag_follows": drag_verdict(accepted, ctx.tried),
        "criteria": {**criteria_table(),
                     "likelihood": "Gaussian per channel, scale profiled, the misfit counted by the effective "
                                   "samples n (1 - rho) / (1 + rho) of each explanation's own residuals; "
                                   "identifiability from the instrument's noise",
                     "after_landing": CONTINUATION, "priors": PRIORS_TEXT},
        "simulations": int(sum(f.evaluations for f in ctx.joint.fitters)),
    }
    if len(setups) > 1:
        result["flights"] = per_flight
        result["shared_effects"] = [a["effect"] for a in accepted if a["scope"] == "all flights"]
    result["_extended_raws"] = ext_raws
    result["_frames_all"] = [{"times": s.fitter.times, "data": s.fitter.data, "baseline": s.sim0[0], "extended": sim1[0]}
                             for s, sim1 in zip(setups, sims1)]
    return result


def _absolute_files(node, base: Path):
    """Table file names made absolute, so the extended scenario works from its new folder."""
    if isinstance(node, dict):
        return {k: (str((base / v).resolve()) if k == "file" and isinstance(v, str) and not Path(v).is_absolute()
                    else _absolute_files(v, base)) for k, v in node.items()}
    if isinstance(node, list):
        return [_absolute_files(v, base) for v in node]
    return node


def extended_yaml_text(scen, ext: dict) -> str:
    """The extended scenario as YAML text: the user's file with only the changed values edited (comments
    and layout survive), or a plain dump when the scenario did not come from a file."""
    from ..scenario.yamledit import rewrite_scenario

    return rewrite_scenario(scen, ext, "# scenario extended by `airdrop diagnose`: the accepted effects are written in\n")


def _flight_names(paths) -> list[str]:
    names = []
    for p in paths:
        stem = Path(p).stem
        name, k = stem, 2
        while name in names:
            name, k = f"{stem}_{k}", k + 1
        names.append(name)
    return names


def run_diagnose(scenario_path, data_path, channels, overrides, seed, out, plots=False, overwrite=False,
                 sigma_items=None, progress=None, tables: dict | None = None, explanations: int | None = None,
                 backend: str = "threads", jobs: int = -1, scheduler: str | None = None) -> dict:
    """The ``diagnose`` job: read, diagnose, write diagnosis.json, scenario_extended.yaml, report.md.

    ``data_path`` may be a list (several flights); ``scenario_path`` then one scenario for all or
    one per flight (each a path or anything :func:`airdrop.load` takes). With several flights one
    extended scenario per flight is written (``scenario_extended_<data file stem>.yaml``). With
    ``out=None`` nothing is written, and ``tables`` (a dict), when given, receives ``frames`` (times,
    data, baseline and extended simulations of the first flight), ``channels``, ``extended_scenario``
    (dict, first flight) and ``report`` (Markdown).
    """
    from ..identify.options import parse_sigma
    from ..importers.measured import data_channels, read_measured
    from ..output.io import atomic_write_text, prepare_out_dir, write_json
    from ..scenario.loaded import resolve

    data_paths = list(data_path) if isinstance(data_path, (list, tuple)) else [data_path]
    scen_paths = list(scenario_path) if isinstance(scenario_path, (list, tuple)) else [scenario_path]
    if len(scen_paths) not in (1, len(data_paths)):
        raise InputError(f"diagnose: {len(scen_paths)} scenarios for {len(data_paths)} --data files; give one scenario "
                         "for all flights or one per flight")
    scen_paths = scen_paths * len(data_paths) if len(scen_paths) == 1 else scen_paths
    names = _flight_names(data_paths)
    loaded = [resolve(sp, overrides) for sp in scen_paths]
    datas = [read_measured(dp) for dp in data_paths]
    usable = [c for c in data_channels(datas[0]) if c not in ("mass_kg",)]
    for d in datas[1:]:
        usable = [c for c in usable if c in data_channels(d)]
    chans = list(channels) if channels else usable
    for c in chans:
        if c not in usable:
            where = data_paths[0] if len(data_paths) == 1 else "every --data file"
            raise InputError(f"--channel {c}: not a usable channel of {where} (usable: {', '.join(usable) or 'none'})")
    if not chans:
        raise InputError(f"{data_paths[0]}: no channel to compare (need e.g. altitude_m, v_up_mps, north_m, east_m)")
    sigma = parse_sigma(sigma_items) if sigma_items else None
    ext_names = ["scenario_extended.yaml"] if len(datas) == 1 else [f"scenario_extended_{n}.yaml" for n in names]
    if out is not None:
        out = prepare_out_dir(out, ["diagnosis.json", "report.md"] + ext_names, overwrite)
    flights = [(scenario_dict(scen), base, d, n) for (scen, base, _), d, n in zip(loaded, datas, names)]
    from ..scenario.provenance import open_placeholders

    several = len(datas) > 1
    placeholders = [f"{n}: {p}" if several else p for (scen, _, _), n in zip(loaded, names)
                    for p in open_placeholders(scen, overrides)]
    notes = [f"{n}: {note}" if several else note for d, n in zip(datas, names) for note in d.attrs.get("notes", [])]
    res = diagnose_flights(flights, chans, sigma=sigma, progress=progress, explanations=explanations, backend=backend,
                           jobs=jobs, scheduler=scheduler)
    frames = res.pop("_frames_all")
    ext_raws = [_absolute_files(ext, base) for ext, (_, base, _) in zip(res.pop("_extended_raws"), loaded)]
    res["extended_scenarios"] = ext_names
    res["placeholders"] = placeholders
    res["data_notes"] = notes
    if len(datas) > 1:
        res["data"] = [str(p) for p in data_paths]
    text = report_text(res, loaded[0][0].name, frames)
    if tables is not None:
        tables.update(frames=frames[0], channels=chans, extended_scenario=ext_raws[0], report=text)
    if out is None:
        return res
    for (scen, _, _), ext, fname in zip(loaded, ext_raws, ext_names):
        atomic_write_text(out / fname, extended_yaml_text(scen, ext))
    if plots:
        from ..output.plots import diagnosis_plots

        res["plots"] = [p.name for p in diagnosis_plots(frames[0], chans, out)]
    atomic_write_text(out / "report.md", text)
    write_json(out / "diagnosis.json", res)
    return res
