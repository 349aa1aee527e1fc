"""``diagnose``: what the simulation gets wrong against measured data, why, and the gain of fixing it.

1. Baseline: the scenario as given is flown at the data times; each channel's residual is
   described (RMSE and bias; by stage, altitude band and time; Ljung-Box test for structure,
   Spearman trends against altitude, dynamic pressure and time).
2. Candidates (:mod:`airdrop.diagnose.effects`): each physical effect is switched on and its few
   parameters fitted by bounded least squares (:func:`airdrop.identify.optimisers.refine`) with the
   effects already accepted held at their values; the chosen one is then refitted jointly with them.
3. Scoring: the Bayesian information criterion with the noise known per channel,
   BIC = chi^2 + k ln n (Schwarz 1978), and the RMSE on held-out data: the record is cut into 8
   consecutive blocks of equal sample counts, the candidate is fitted on the even blocks and scored on the odd ones. An effect is
   accepted when it lowers the BIC by more than 10 ("very strong" evidence, Kass & Raftery 1995),
   lowers the held-out RMSE by at least 5 % and the misfit exceeds the noise (held-out RMSE > 1.1
   noise sigmas). Effects are added greedily while one pays off, so two real effects can both be
   found. Candidates that explain the data equally well (held-out RMSE within 2 % of the best) are
   tied: the lowest BIC among them is taken and the others are reported as indistinguishable;
   parameters the data cannot separate are reported as unidentifiable.

Noise sigmas come from the data themselves (second differences, robust), or are given.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

from ..core import layout as L
from ..errors import InputError
from ..identify.optimisers import parameter_uncertainty, refine
from ..identify.problem import fly_sampled
from ..scenario import scenario_dict, set_path, validate_data
from ..scenario.compile import compile_scenario
from .effects import Candidate, apply_sensors, catalogue, sensors_from_scenario

N_BLOCKS = 8
BIC_MIN_DROP = 10.0
HOLDOUT_MIN_GAIN = 0.05
NOISE_FLOOR = 1.1
AMBIGUOUS = 0.02
MAX_EFFECTS = 3


# Noise floors: the finest resolution a flight record can claim per channel (GPS and baro
# altitude to 0.5 m, speeds to 0.05 m/s, ...). Filtered records (GPS solutions are smoothed)
# have second differences far below their real error; the floor keeps the noise honest.
NOISE_FLOORS = {"altitude_m": 0.5, "north_m": 0.5, "east_m": 0.5, "v_up_mps": 0.05, "v_north_mps": 0.05,
                "v_east_mps": 0.05, "airspeed_mps": 0.05, "qbar_pa": 1.0, "force_n": 1.0, "alpha_deg": 0.1,
                "pitch_deg": 0.1, "yaw_deg": 0.1, "roll_deg": 0.1, "mach": 1e-4}


def noise_sigma(t: np.ndarray, y: np.ndarray) -> float:
    """Noise sigma of a sampled signal from its second differences: 1.4826 MAD(d2 y) / sqrt(6).

    For white noise of variance s^2 the second difference has variance 6 s^2; a smooth signal adds
    only its curvature, which is small at the sampling rates of flight data.
    """
    good = np.isfinite(y)
    yy = y[good]
    if yy.size < 5:
        return float("nan")
    d2 = yy[2:] - 2 * yy[1:-1] + yy[:-2]
    mad = np.median(np.abs(d2 - np.median(d2)))
    s = 1.4826 * mad / math.sqrt(6.0)
    floor = 1e-6 * max(np.nanmax(np.abs(yy)), 1.0)
    return float(max(s, floor))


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
        # blocks of equal sample counts (not equal durations: a record sampled fast through the
        # opening and slowly after it must have the opening in both halves)
        block = (N_BLOCKS * np.arange(times.size)) // times.size
        self.train_rows = block % 2 == 0
        self.raw = raw
        self.evaluations = 0
        self.penalty = 1e3
        self.pool = None
        self._compiled: dict = {}

    def compile(self, raw: dict):
        """The scenario mapping compiled, windowed to the data (memoised: fits and holdouts share it)."""
        key = json.dumps(raw, sort_keys=True, default=str)
        if key not in self._compiled:
            comp = compile_scenario(validate_data(raw), self.base)
            comp.opts[L.O_MAX_TIME] = min(comp.opts[L.O_MAX_TIME], float(self.times[-1]) + 1e-6)
            self._compiled[key] = comp
        return self._compiled[key]

    def simulate(self, raw: dict, comp, paths: list[str], extras: list[str], X: np.ndarray) -> np.ndarray:
        """(n, T, C) simulated channels after the sensors, for rows of ``paths + extras`` values."""
        X = np.atleast_2d(X)
        ns = len(paths)
        slots = [comp.index[p] for p in paths]
        uniq, inv = np.unique(X[:, :ns], axis=0, return_inverse=True) if ns else (np.zeros((1, 0)), np.zeros(X.shape[0], int))
        P = np.tile(comp.p, (uniq.shape[0], 1))
        if ns:
            P[:, slots] = uniq
        if self.pool is not None and P.shape[0] >= 4:
            from joblib import delayed

            lite = dataclasses.replace(comp, scenario=None)
            parts = self.pool(delayed(fly_sampled)(lite, c, self.times, self.channels) for c in np.array_split(P, 2))
            sim = np.concatenate(parts)[np.ravel(inv)]
        else:
            sim = fly_sampled(comp, P, self.times, self.channels)[np.ravel(inv)]
        self.evaluations += uniq.shape[0]
        # the scenario's own sensor models, except those being fitted now
        names, vals = sensors_from_scenario(raw)
        keep = [i for i, n in enumerate(names) if n not in extras]
        if keep:
            sim = apply_sensors(self.times, sim, self.channels, [names[i] for i in keep],
                                np.repeat(vals[:, keep], sim.shape[0], axis=0))
        if extras:
            sim = apply_sensors(self.times, sim, self.channels, extras, X[:, ns:])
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

    def fit(self, raw: dict, params: list, extras: list, rows=None, starts=None, max_nfev=50):
        """Fit (path, lo, hi, start) + (name, lo, hi, start) parameters; returns (x, chi2, jac, resid)."""
        comp = self.compile(raw)
        paths = [p[0] for p in params]
        names = [e[0] for e in extras]
        lo = np.array([p[1] for p in params + extras], float)
        hi = np.array([p[2] for p in params + extras], float)
        x0 = np.array([p[3] for p in params + extras], float)

        def batch(X):
            return self.residuals(self.simulate(raw, comp, paths, names, X), rows)

        # start just inside the box: the trust-region reflective method scales a variable by its
        # distance to an active bound, so a start exactly on one (a lag of 0) would never move
        inset = 1e-3 * (hi - lo)
        tries = [np.clip(x0, lo + inset, hi - inset)] + list(starts or [])
        best = None
        for x in tries:
            res = refine(None, x, lo, hi, residual_batch=batch, max_nfev=max_nfev, diff_step=1e-3)
            c = float(np.sum(res.residuals ** 2))
            if best is None or c < best[1]:
                best = (res.x, c, res.jac, res.residuals)
        return best

    def holdout_rmse(self, raw, params, extras, x) -> float:
        comp = self.compile(raw)
        sim = self.simulate(raw, comp, [p[0] for p in params], [e[0] for e in extras], np.asarray(x)[None])
        hold = ~self.train_rows
        m = int((self.mask & hold[:, None]).sum())
        return math.sqrt(self.chi2(sim, hold) / max(m, 1))


def _stage_and_state(comp, times):
    """Stage names, altitude and qbar of the nominal flight at the data times, and its event times."""
    from ..scenario.compile import run_batch

    _, ev, trajs, rows = run_batch(comp, comp.p[None], t_out=times, event_rows=False)
    tr = trajs[0, :times.size].copy()
    tr[rows[0]:] = np.nan
    col = {c: k for k, c in enumerate(L.TRAJ_COLUMNS)}
    stage = tr[:, col["stage"]]
    stage_idx = np.where(np.isfinite(stage), stage, -1).astype(int)
    names = np.array(comp.stage_names + ["(after the flight ended)"], dtype=object)
    fired = {name: ev[0, i, L.R_TIME] for i, name in enumerate(comp.event_names) if ev[0, i, L.R_FIRED] == 1.0}
    return names[stage_idx], tr[:, col["altitude_m"]], tr[:, col["qbar_pa"]], fired


def describe_residuals(times, resid, channels, sigma, stages, alt, qbar) -> dict:
    """Per channel: RMSE, bias, where it concentrates, and whether it is structured."""
    from scipy.stats import spearmanr
    from statsmodels.stats.diagnostic import acorr_ljungbox

    out = {}
    for j, ch in enumerate(channels):
        r = resid[:, j]
        good = np.isfinite(r)
        rg = r[good]
        if rg.size < 3:
            out[ch] = {"n": int(rg.size), "reason": "too few points"}
            continue
        d = {"n": int(rg.size), "rmse": float(np.sqrt(np.mean(rg ** 2))), "bias": float(np.mean(rg)),
             "noise_sigma": float(sigma[j]), "rmse_over_noise": float(np.sqrt(np.mean(rg ** 2)) / sigma[j])}
        by_stage = {}
        for s in dict.fromkeys(stages[good]):
            sel = good & (stages == s)
            by_stage[str(s)] = {"n": int(sel.sum()), "rmse": float(np.sqrt(np.mean(r[sel] ** 2))), "bias": float(np.mean(r[sel]))}
        d["by_stage"] = by_stage
        fa = good & np.isfinite(alt)
        if fa.sum() >= 10:
            edges = np.quantile(alt[fa], np.linspace(0, 1, 6))
            bands = []
            for a, b in zip(edges[:-1], edges[1:]):
                sel = fa & (alt >= a) & (alt <= b)
                bands.append({"altitude_m": [float(a), float(b)], "rmse": float(np.sqrt(np.mean(r[sel] ** 2))),
                              "bias": float(np.mean(r[sel]))})
            d["by_altitude_band"] = bands
        thirds = np.array_split(np.flatnonzero(good), 3)
        d["by_time"] = [{"time_s": [float(times[i[0]]), float(times[i[-1]])], "rmse": float(np.sqrt(np.mean(r[i] ** 2))),
                         "bias": float(np.mean(r[i]))} for i in thirds if i.size]
        lags = int(min(10, max(1, rg.size // 5)))
        lb = acorr_ljungbox(rg, lags=[lags])
        d["ljung_box"] = {"lag": lags, "stat": float(lb["lb_stat"].iloc[0]), "p": float(lb["lb_pvalue"].iloc[0])}
        d["lag1_autocorrelation"] = float(np.corrcoef(rg[:-1], rg[1:])[0, 1]) if np.std(rg) > 0 else 0.0
        trends = {}
        for name, x in (("altitude_m", alt), ("qbar_pa", qbar), ("time_s", times)):
            sel = good & np.isfinite(x)
            if sel.sum() >= 10 and np.std(x[sel]) > 0:
                rho, p = spearmanr(x[sel], r[sel])
                slope = np.polyfit(x[sel], r[sel], 1)[0]
                trends[name] = {"spearman_rho": float(rho), "p": float(p), "slope_per_unit": float(slope)}
        d["trends"] = trends
        d["structured"] = bool(d["ljung_box"]["p"] < 0.01 or any(v["p"] < 0.01 for v in trends.values()))
        out[ch] = d
    return out


def _apply_values(raw: dict, cands: list[Candidate], params, extras, x) -> dict:
    """The scenario mapping with the effects switched on and the fitted values written in."""
    data = copy.deepcopy(raw)
    for c in cands:
        c.apply(data)
    for (path, *_), v in zip(params, x[:len(params)]):
        set_path(data, path, float(v))
    for (name, *_), v in zip(extras, x[len(params):]):
        _, ch, kind = name.split(".")
        data.setdefault("sensors", {}).setdefault(ch, {})[kind] = float(v)
    return data


def _pooled(chi2, n) -> float:
    return math.sqrt(chi2 / max(n, 1))


def diagnose(raw: dict, base: Path, data, channels: list[str], sigma: dict | None = None, seed: int = 0,
             max_effects: int = MAX_EFFECTS, progress=None) -> dict:
    """Diagnose a scenario (plain mapping with defaults) against measured data.

    Returns a dict with the diagnosis.json content plus ``_extended_raw`` (the extended scenario
    mapping) and ``_frames`` (times, data, baseline and extended simulations) for outputs and plots.
    """
    t_all = data["time_s"].to_numpy(float)
    sel = t_all >= 0.0
    times = np.ascontiguousarray(t_all[sel])
    values = data.loc[sel, channels].to_numpy(dtype=float, na_value=np.nan)
    keep = np.isfinite(values).any(axis=1)
    times, values = times[keep], values[keep]
    if times.size < 20:
        raise InputError(f"diagnose: {times.size} data rows from release on; need at least 20")
    sig = np.array([float((sigma or {}).get(c, max(noise_sigma(times, values[:, j]), NOISE_FLOORS.get(c, 0.0))))
                    for j, c in enumerate(channels)])
    if not np.all(np.isfinite(sig)) or np.any(sig <= 0):
        bad = [c for c, s in zip(channels, sig) if not (np.isfinite(s) and s > 0)]
        raise InputError(f"diagnose: cannot estimate the noise of {', '.join(bad)}; give --sigma CHANNEL=VALUE")
    fit = Fitter(raw, base, times, values, channels, sig)
    comp0 = fit.compile(raw)
    sim0 = fit.simulate(raw, comp0, [], [], np.zeros((1, 0)))
    chi2_0 = fit.chi2(sim0)
    fit.penalty = 10.0 * max(1e3, float(np.nanmax(np.abs((sim0[0] - values) / sig))))
    hold = ~fit.train_rows
    n_hold = int((fit.mask & hold[:, None]).sum())
    hold_0 = math.sqrt(fit.chi2(sim0, hold) / max(n_hold, 1))
    stages, alt, qbar, fired = _stage_and_state(comp0, times)
    resid0 = sim0[0] - values
    baseline_desc = describe_residuals(times, resid0, channels, sig, stages, alt, qbar)

    # which parachutes matter for these data
    active, opened = [], []
    for e in raw.get("sequence", []):
        if e["name"] in fired and fired[e["name"]] <= times[-1]:
            for ch in e.get("deploy", []):
                if ch not in active:
                    active.append(ch)
                if fired[e["name"]] >= times[0] - 1e-9 and ch not in opened:
                    opened.append(ch)
    ranges = {c: float(np.nanmax(values[:, j]) - np.nanmin(values[:, j])) for j, c in enumerate(channels)}
    alt_ref = values[:, channels.index("altitude_m")] if "altitude_m" in channels else alt
    cands = catalogue(raw, comp0, channels, alt_ref[np.isfinite(alt_ref)] if np.isfinite(alt_ref).any() else alt, ranges,
                      active, opened)

    from joblib import Parallel

    with Parallel(n_jobs=min(2, os.cpu_count() or 1), backend="loky") as pool:
        fit.pool = pool if (os.cpu_count() or 1) > 1 else None
        try:
            return _greedy(raw, fit, cands, channels, values, sig, times, chi2_0, hold_0, baseline_desc, sim0,
                           max_effects, progress)
        finally:
            fit.pool = None


def _greedy(raw, fit, cands, channels, values, sig, times, chi2_0, hold_0, baseline_desc, sim0, max_effects, progress):
    """Add effects while one pays off; the result dict of :func:`diagnose`."""
    accepted: list[dict] = []
    acc_cands: list[Candidate] = []
    params: list = []
    extras: list = []
    x_cur = np.zeros(0)
    chi2_cur, hold_cur = chi2_0, hold_0
    tried_log = []
    for _round in range(max_effects):
        results = []
        base_raw = _apply_values(raw, acc_cands, params, extras, x_cur)
        taken = {p[0] for p in params} | {e[0] for e in extras}
        for cand in cands:
            if any(cand.effect == a["effect"] for a in accepted):
                continue
            if taken & ({p[0] for p in cand.params} | {e[0] for e in cand.extras}):
                continue  # its parameters are already fitted by an accepted effect
            if progress:
                progress(f"round {_round + 1}: {cand.effect} ({cand.label})")
            trial_raw = copy.deepcopy(base_raw)
            cand.apply(trial_raw)
            # screening: the candidate's own parameters, the accepted effects held at their values
            pj, ej = list(cand.params), list(cand.extras)
            x_all, chi2_all, jac, res = fit.fit(trial_raw, pj, ej)
            d_bic = chi2_all - chi2_cur + cand.n_params * math.log(fit.n)
            x_tr, *_ = fit.fit(trial_raw, [(p[0], p[1], p[2], v) for p, v in zip(pj, x_all[:len(pj)])],
                               [(e[0], e[1], e[2], v) for e, v in zip(ej, x_all[len(pj):])], rows=fit.train_rows, max_nfev=25)
            h_after = fit.holdout_rmse(trial_raw, pj, ej, x_tr)
            ok = d_bic < -BIC_MIN_DROP and h_after < (1 - HOLDOUT_MIN_GAIN) * hold_cur and hold_cur > NOISE_FLOOR
            results.append({"cand": cand, "pj": pj, "ej": ej, "x": x_all, "chi2": chi2_all, "jac": jac, "res": res,
                            "delta_bic": d_bic, "holdout_after": h_after, "accepted": ok, "x_train": x_tr})
            tried_log.append({"round": _round + 1, "effect": cand.effect, "label": cand.label, "delta_bic": d_bic,
                              "rmse_after": _pooled(chi2_all, fit.n), "holdout_rmse_after": h_after, "passes": bool(ok)})
        passing = [r for r in results if r["accepted"]]
        if not passing:
            break
        # candidates whose held-out RMSE is within 2 % of the best are tied on the data; among them
        # the information criterion (which charges for parameters) picks, and the rest are reported
        h_best = min(r["holdout_after"] for r in passing)
        tied = sorted([r for r in passing if r["holdout_after"] <= h_best * (1 + AMBIGUOUS)], key=lambda r: r["delta_bic"])
        best = tied[0]
        twins = sorted({r["cand"].effect for r in tied[1:] if r["cand"].effect != best["cand"].effect})
        # the chosen effect is refitted jointly with the accepted ones
        pj = [(p[0], p[1], p[2], v) for p, v in zip(params, x_cur[:len(params)])] + \
            [(p[0], p[1], p[2], v) for p, v in zip(best["pj"], best["x"][:len(best["pj"])])]
        ej = [(e[0], e[1], e[2], v) for e, v in zip(extras, x_cur[len(params):])] + \
            [(e[0], e[1], e[2], v) for e, v in zip(best["ej"], best["x"][len(best["pj"]):])]
        if params or extras:
            joint_raw = _apply_values(raw, acc_cands + [best["cand"]], [], [], np.zeros(0))
            x_j, chi2_j, jac_j, res_j = fit.fit(joint_raw, pj, ej, max_nfev=30)
            if chi2_j <= best["chi2"]:
                best.update(x=x_j, chi2=chi2_j, jac=jac_j, res=res_j)
            else:
                best.update(x=np.concatenate([x_cur, best["x"]]))
        best.update(pj=pj, ej=ej)
        names = [p[0] for p in best["pj"]] + [e[0] for e in best["ej"]]
        unc = parameter_uncertainty(best["jac"], best["res"], x=best["x"], names=names) if best["jac"].shape[1] == len(names) \
            else parameter_uncertainty(best["jac"], best["res"], x=best["x"][len(x_cur):], names=names[len(x_cur):])
        new_names = [p[0] for p in best["cand"].params] + [e[0] for e in best["cand"].extras]
        accepted.append({
            "effect": best["cand"].effect,
            "label": best["cand"].label,
            "parameters": {n: unc["parameters"][n] for n in new_names},
            "delta_bic": best["delta_bic"],
            "rmse_before": _pooled(chi2_cur, fit.n),
            "rmse_after": _pooled(best["chi2"], fit.n),
            "holdout_rmse_before": hold_cur,
            "holdout_rmse_after": best["holdout_after"],
            "explained_share": max(0.0, 1.0 - best["chi2"] / chi2_cur) if chi2_cur > 0 else 0.0,
            "indistinguishable_from": twins,
            "unidentifiable": unc.get("unidentifiable", []),
        })
        acc_cands.append(best["cand"])
        params, extras, x_cur = best["pj"], best["ej"], best["x"]
        chi2_cur, hold_cur = best["chi2"], best["holdout_after"]

    ext_raw = _apply_values(raw, acc_cands, params, extras, x_cur)
    comp1 = fit.compile(ext_raw)
    sim1 = fit.simulate(ext_raw, comp1, [], [], np.zeros((1, 0)))
    resid1 = sim1[0] - values

    def stats(resid):
        return ({c: float(np.sqrt(np.nanmean(resid[:, j] ** 2))) for j, c in enumerate(channels)},
                {c: float(np.nanmean(resid[:, j])) for j, c in enumerate(channels)})

    rb, bb = stats(sim0[0] - values)
    re_, be = stats(resid1)
    result = {
        "cause": accepted[0]["effect"] if accepted else "none",
        "effects": accepted,
        "baseline": {"rmse": rb, "bias": bb, "rmse_pooled_noise_units": _pooled(chi2_0, fit.n), "residuals": baseline_desc},
        "extended": {"rmse": re_, "bias": be, "rmse_pooled_noise_units": _pooled(fit.chi2(sim1), fit.n)},
        "gain": {"rmse_ratio": math.sqrt(fit.chi2(sim1) / chi2_0) if chi2_0 > 0 else 1.0,
                 "holdout_rmse_ratio": hold_cur / hold_0 if hold_0 > 0 else 1.0},
        "noise_sigma": {c: float(s) for c, s in zip(channels, sig)},
        "channels": channels,
        "n_points": fit.n,
        "candidates_tried": tried_log,
        "criteria": {"bic_drop_min": BIC_MIN_DROP, "holdout_gain_min": HOLDOUT_MIN_GAIN, "noise_floor": NOISE_FLOOR,
                     "holdout_blocks": N_BLOCKS, "ambiguity": AMBIGUOUS},
        "simulations": fit.evaluations,
    }
    result["_extended_raw"] = ext_raw
    result["_frames"] = {"times": times, "data": values, "baseline": sim0[0], "extended": sim1[0]}
    return result


def _fmt_params(params: dict) -> str:
    parts = []
    for name, v in params.items():
        ci = v.get("ci95") or [None, None]
        txt = f"{name} = {v['value']:.4g}"
        if ci[0] is not None and ci[1] is not None:
            txt += f" (95 % {ci[0]:.4g} to {ci[1]:.4g})"
        parts.append(txt)
    return "; ".join(parts)


def report_text(res: dict, scenario_name: str) -> str:
    """The diagnosis in plain sentences (report.md)."""
    lines = [f"# Diagnosis of `{scenario_name}`", ""]
    base = res["baseline"]
    worst = max(res["channels"], key=lambda c: base["residuals"][c].get("rmse_over_noise", 0.0))
    w = base["residuals"][worst]
    lines.append(f"As given, the model misses the data by {base['rmse_pooled_noise_units']:.3g} noise sigmas (pooled RMSE over "
                 f"{res['n_points']} points); the worst channel is `{worst}`, off by {w['rmse']:.4g} RMS with a bias of {w['bias']:.4g} "
                 f"({w['rmse_over_noise']:.3g} times its noise of {w['noise_sigma']:.3g}).")
    structured = [c for c in res["channels"] if base["residuals"][c].get("structured")]
    if structured:
        lines.append(f"The residuals of {', '.join(f'`{c}`' for c in structured)} are structured, not noise (Ljung-Box or trend p < 0.01).")
    if "north_m" in res["channels"] and "east_m" in res["channels"]:
        fr = res["_frames"]
        i = np.flatnonzero(np.isfinite(fr["data"][:, res["channels"].index("north_m")]))
        if i.size:
            k = i[-1]
            jn, je = res["channels"].index("north_m"), res["channels"].index("east_m")
            miss0 = math.hypot(fr["baseline"][k, jn] - fr["data"][k, jn], fr["baseline"][k, je] - fr["data"][k, je])
            miss1 = math.hypot(fr["extended"][k, jn] - fr["data"][k, jn], fr["extended"][k, je] - fr["data"][k, je])
            lines.append(f"At the last measured point the model is {miss0 / 1000:.3g} km from the measured position; "
                         f"the extended model is {miss1:.4g} m from it.")
    lines.append("")
    if not res["effects"]:
        lines.append("No candidate effect beats the noise: cause `none`. The model already explains these data "
                     "(or what is left is not one of the catalogued effects).")
    for k, e in enumerate(res["effects"]):
        lead = "The main cause" if k == 0 else "Next"
        lines.append(f"{lead}: **{e['effect']}** ({e['label']}): {_fmt_params(e['parameters'])}. It explains "
                     f"{100 * e['explained_share']:.1f} % of the remaining squared misfit; BIC falls by {-e['delta_bic']:.4g}; "
                     f"held-out RMSE {e['holdout_rmse_before']:.3g} -> {e['holdout_rmse_after']:.3g} noise sigmas.")
        if e["indistinguishable_from"]:
            lines.append(f"  The data cannot tell it apart from: {', '.join(e['indistinguishable_from'])} (held-out RMSE within "
                         f"{100 * AMBIGUOUS:.0f} %); this is a choice, not a finding.")
        if e["unidentifiable"]:
            lines.append(f"  Parameters the data cannot separate: {e['unidentifiable']}.")
    g = res["gain"]
    lines += ["", f"Gain: RMSE ratio (extended / baseline, pooled, noise-weighted) {g['rmse_ratio']:.3g}; held-out "
              f"{g['holdout_rmse_ratio']:.3g}. `scenario_extended.yaml` holds the extended model, ready to simulate.", "",
              "| channel | noise sigma | baseline RMSE | baseline bias | extended RMSE | extended bias |", "|---|---|---|---|---|---|"]
    for c in res["channels"]:
        lines.append(f"| {c} | {res['noise_sigma'][c]:.4g} | {res['baseline']['rmse'][c]:.4g} | {res['baseline']['bias'][c]:.4g} | "
                     f"{res['extended']['rmse'][c]:.4g} | {res['extended']['bias'][c]:.4g} |")
    return "\n".join(lines) + "\n"


def _absolute_files(node, base: Path):
    """Table file names made absolute, so the extended scenario works from its new folder."""
    if isinstance(node, dict):
        return {k: (str((base / v).resolve()) if k == "file" and isinstance(v, str) and not Path(v).is_absolute()
                    else _absolute_files(v, base)) for k, v in node.items()}
    if isinstance(node, list):
        return [_absolute_files(v, base) for v in node]
    return node


def run_diagnose(scenario_path, data_path, channels, overrides, seed, out, plots=False, overwrite=False,
                 sigma_items=None, progress=None, tables: dict | None = None) -> dict:
    """The ``diagnose`` job: read, diagnose, write diagnosis.json, scenario_extended.yaml, report.md.

    ``scenario_path`` is a path or anything :func:`airdrop.load` takes; with ``out=None`` nothing is
    written, and ``tables`` (a dict), when given, receives ``frames`` (times, data, baseline and
    extended simulations), ``channels``, ``extended_scenario`` (dict) and ``report`` (Markdown).
    """

    from ..identify.data import data_channels, read_measured
    from ..identify.options import parse_sigma
    from ..output.io import atomic_write_text, prepare_out_dir, write_json
    from ..scenario.loaded import resolve

    scen, base, _ = resolve(scenario_path, overrides)
    data = read_measured(data_path)
    usable = [c for c in data_channels(data) if c not in ("mass_kg",)]
    chans = list(channels) if channels else usable
    for c in chans:
        if c not in usable:
            raise InputError(f"--channel {c}: not a usable channel of {data_path} (its channels: {', '.join(usable) or 'none'})")
    if not chans:
        raise InputError(f"{data_path}: no channel to compare (need e.g. altitude_m, v_up_mps, north_m, east_m)")
    sigma = parse_sigma(sigma_items) if sigma_items else None
    out = prepare_out_dir(out, ["diagnosis.json", "scenario_extended.yaml", "report.md"], overwrite) if out is not None else None
    raw = scenario_dict(scen)
    res = diagnose(raw, base, data, chans, sigma=sigma, seed=seed, progress=progress)
    ext = _absolute_files(res.pop("_extended_raw"), base)
    text = report_text(res, scen.name)
    frames = res.pop("_frames")
    if tables is not None:
        tables.update(frames=frames, channels=chans, extended_scenario=ext, report=text)
    if out is None:
        return res
    from ..scenario.yamledit import rewrite_scenario  # the user's file with only the changed values edited

    ext_yaml = rewrite_scenario(scen, ext, "# scenario extended by `airdrop diagnose`: the accepted effects are written in\n")
    atomic_write_text(out / "scenario_extended.yaml", ext_yaml)
    if plots:
        from ..output.plots import diagnosis_plots

        res["plots"] = [p.name for p in diagnosis_plots(frames, chans, out)]
    atomic_write_text(out / "report.md", text)
    write_json(out / "diagnosis.json", res)
    return res
