"""Description of a model's residuals against measured data: by stage, altitude band and time, tests for structure."""

from __future__ import annotations

import numpy as np

from ..core import layout as L


def baseline_flight(comp, times: np.ndarray) -> tuple:
    """The scenario as given flown once at the data times: :func:`~airdrop.scenario.compile.run_batch`'s
    (summaries, events, trajectories, rows) of the one row ``comp.p``, shared by everything that needs it."""
    from ..scenario.compile import run_batch

    return run_batch(comp, comp.p[None], t_out=times, event_rows=False)


def flight_rows(flight: tuple, times: np.ndarray) -> np.ndarray:
    """The trajectory of :func:`baseline_flight` at the data times, NaN after the flight ended."""
    _, _, trajs, rows = flight
    tr = trajs[0, :times.size].copy()
    tr[rows[0]:] = np.nan
    return tr


def _stage_and_state(comp, times, flight: tuple):
    """Stage names, altitude and qbar of the nominal flight (:func:`baseline_flight`) at the data times,
    and its event times."""
    ev = flight[1]
    tr = flight_rows(flight, times)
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
