"""The catalogue of candidate model extensions that ``diagnose`` tries, one physical effect each.

Each effect is switched on in a copy of the scenario (plain data) and exposes a few parameters:
scenario paths (fitted through the simulator) or sensor parameters (applied to the simulated
channels by :func:`apply_sensors`). The effect names are a contract: ``wind``, ``atmosphere``,
``drag_coefficient``, ``drag_law``, ``apparent_mass``, ``inflation``, ``mass``, ``sensor_lag``,
``sensor_bias``, ``height_reference``, ``riser_elasticity``, ``vertical_air``, ``humidity``.

Sensor models:
- first-order lag of a channel, tau dy_m/dt = y - y_m, discretised exactly for a piecewise-linear
  input between samples (the ramp-invariant transform; Franklin, Powell & Workman, Digital Control
  of Dynamic Systems, 1998, sec. 6.3), started in equilibrium with the first sample;
- constant offset of a channel.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..scenario import set_path
from .criteria import box, value
from .priors import prior_sigma
from .residuals import flight_rows

EFFECTS = ("wind", "atmosphere", "drag_coefficient", "drag_law", "apparent_mass", "inflation", "mass",
           "height_reference", "sensor_lag", "sensor_bias", "riser_elasticity", "vertical_air", "humidity")
SENSOR_FAULTS = ("sensor_lag", "sensor_bias")
"""Effects that are faults of an instrument, not physics: named only when they beat every physical effect."""

# the channels that would identify an effect the data at hand cannot pin
IDENTIFIED_BY = {
    "wind": "horizontal position or velocity (north_m/east_m or v_north_mps/v_east_mps)",
    "mass": "the riser force (force_n), which separates mass from drag area",
    "drag_coefficient": "the riser force (force_n), which separates drag area from mass",
    "drag_law": "speeds over a wider range of the flow variable (v_up_mps or airspeed_mps)",
    "apparent_mass": "the riser force (force_n) sampled fast through the opening",
    "inflation": "the riser force (force_n) sampled fast through the opening",
    "atmosphere": "a temperature or pressure sounding, or descent speeds over a wider altitude range",
    "height_reference": "a second, independent height (GPS next to barometric)",
    "sensor_lag": "a faster independent sensor of the same channel",
    "sensor_bias": "an independent sensor of the same channel",
    "riser_elasticity": "the axial accelerometer (accel_axial_mps2) or the riser force sampled fast through line stretch",
    "vertical_air": "the air-relative vertical speed (a pitot or airspeed_mps next to v_up_mps), or the riser force "
                    "(force_n), which separates air motion from drag area",
    "humidity": "a humidity sounding (relative_humidity_pct in the data, or a humidity column in the atmosphere "
                "table) and descent speeds through moist warm air, where the vapour term is ~1 % of the density",
}
# the keys of a wind block that describe the vertical air motion (kept when the horizontal wind is replaced)
VERTICAL_KEYS = ("vertical_mps", "up_mps", "up_altitudes_m")


@dataclass
class Candidate:
    """One way to extend the model.

    ``apply`` edits a scenario mapping in place (switches the effect on); ``params`` are
    (path, lower, upper, start) scenario parameters; ``extras`` are (name, lower, upper, start)
    sensor parameters named ``sensor.<channel>.lag_s`` or ``sensor.<channel>.bias``.
    """

    effect: str
    label: str
    apply: Callable[[dict], None]
    params: list[tuple[str, float, float, float]] = field(default_factory=list)
    extras: list[tuple[str, float, float, float]] = field(default_factory=list)
    starts: dict[str, float] = field(default_factory=dict)  # fit starts other than the scenario's values
    variable: str | None = None  # the flow variable a drag_law candidate follows (FLOW_VARIABLES keys)

    @property
    def n_params(self) -> int:
        return len(self.params) + len(self.extras)


def lag_filter(t: np.ndarray, y: np.ndarray, tau_s: float) -> np.ndarray:
    """Exact first-order lag of a piecewise-linear signal sampled at times ``t`` (s); NaN-safe."""
    out = np.array(y, dtype=float, copy=True)
    if tau_s <= 0.0 or y.size < 2:
        return out
    good = np.isfinite(y)
    if not good.any():
        return out
    idx = np.flatnonzero(good)
    tt, yy = t[idx], y[idx]
    res = np.empty_like(yy)
    res[0] = yy[0]
    for k in range(1, yy.size):
        dt = tt[k] - tt[k - 1]
        a = math.exp(-dt / tau_s)
        slope = (yy[k] - yy[k - 1]) / dt if dt > 0 else 0.0
        # y_m(t+dt) = y(t+dt) - slope*tau + (y_m(t) - y(t) + slope*tau) a
        res[k] = yy[k] - slope * tau_s + (res[k - 1] - yy[k - 1] + slope * tau_s) * a
    out[idx] = res
    return out


def apply_sensors(times: np.ndarray, sim: np.ndarray, channels: list[str], names: list[str], values: np.ndarray,
                  ground_m: float = 0.0) -> np.ndarray:
    """Apply sensor height scales, lags and biases to simulated channels (in that order).

    Parameters
    ----------
    times : (T,) sample times, s.
    sim : (n, T, C) simulated channels (modified copy returned).
    channels : the C channel names.
    names : sensor parameter names ``sensor.<channel>.lag_s`` / ``.bias`` / ``.scale``.
    values : (n, len(names)) parameter values.
    ground_m : ground altitude, m (the height scale acts on the height above it).
    """
    out = np.array(sim, copy=True)
    for j, name in enumerate(names):
        _, ch, kind = name.split(".")
        if kind == "scale":
            c = channels.index(ch)
            off = ground_m if ch == "altitude_m" else 0.0
            out[:, :, c] = off + (out[:, :, c] - off) * (1.0 + values[:, j][:, None])
    for j, name in enumerate(names):
        _, ch, kind = name.split(".")
        c = channels.index(ch)
        for i in range(out.shape[0]):
            if kind == "lag_s":
                out[i, :, c] = lag_filter(times, out[i, :, c], float(values[i, j]))
    for j, name in enumerate(names):
        _, ch, kind = name.split(".")
        if kind == "bias":
            out[:, :, channels.index(ch)] += values[:, j][:, None]
    return out


def sensors_from_scenario(raw: dict) -> tuple[list[str], np.ndarray]:
    """The scenario's ``sensors`` section as (names, values) for :func:`apply_sensors`."""
    names, vals = [], []
    for ch, spec in (raw.get("sensors") or {}).items():
        for kind in ("lag_s", "bias", "scale"):
            if spec.get(kind):
                names.append(f"sensor.{ch}.{kind}")
                vals.append(float(spec[kind]))
    return names, np.array([vals], dtype=float)


def _setter(changes: dict) -> Callable[[dict], None]:
    def apply(data: dict) -> None:
        for k, v in changes.items():
            set_path(data, k, copy.deepcopy(v))

    return apply


def _wind_setter(wind: dict) -> Callable[[dict], None]:
    """Replace the horizontal wind, keeping the vertical air motion the scenario has at that point."""
    def apply(data: dict) -> None:
        old = data["environment"].get("wind") or {}
        new = copy.deepcopy(wind)
        for k in VERTICAL_KEYS:
            if old.get(k) not in (None, 0.0):
                new[k] = copy.deepcopy(old[k])
        if old.get("up_mps") is not None and old.get("up_altitudes_m") is None:  # the old profile's altitudes
            new["up_altitudes_m"] = list(old["altitudes_m"])
        data["environment"]["wind"] = new

    return apply


def _vertical_setter(nodes: list[float] | None, values: list[float]) -> Callable[[dict], None]:
    """Give the scenario's wind (whatever its model) a vertical air motion: constant (``nodes`` None) or
    ``up_mps`` at ``up_altitudes_m``."""
    def apply(data: dict) -> None:
        w = data["environment"].setdefault("wind", {"model": "none"})
        for k in VERTICAL_KEYS:
            w.pop(k, None)
        if nodes is None:
            w["vertical_mps"] = float(values[0])
        else:
            w["up_altitudes_m"] = [float(z) for z in nodes]
            w["up_mps"] = [float(v) for v in values]

    return apply


def _current_wind(raw: dict, altitudes: list[float], comp) -> tuple[list[float], list[float]]:
    """East/north components of the scenario's mean wind at the given altitudes (start values)."""
    from ..core.wind import mean_wind

    east, north = [], []
    for z in altitudes:
        n, e = mean_wind(comp.wmodel, comp.p, comp.wtab, float(z))
        east.append(float(e))
        north.append(float(n))
    return east, north


def drift_wind(times: np.ndarray, data: np.ndarray, channels: list[str], nodes) -> dict | None:
    """Start values of a wind profile from the measured drift: a canopy near terminal speed drifts with
    the wind, so the median measured horizontal velocity around each node altitude estimates it.

    Returns ``{"east": [...], "north": [...]}`` at ``nodes`` (m/s), or None without horizontal data
    or altitude."""
    if "altitude_m" not in channels:
        return None
    z = data[:, channels.index("altitude_m")]
    vel = {}
    for comp_, pos, v in (("north", "north_m", "v_north_mps"), ("east", "east_m", "v_east_mps")):
        if v in channels:
            vel[comp_] = data[:, channels.index(v)]
        elif pos in channels:
            y = data[:, channels.index(pos)]
            good = np.isfinite(y)
            if good.sum() < 5:
                return None
            vel[comp_] = np.interp(times, times[good], np.gradient(y[good], times[good]))
        else:
            return None
    nodes = np.asarray(nodes, float)
    half = 0.5 * (np.ptp(nodes) / max(nodes.size - 1, 1)) if nodes.size > 1 else np.inf
    out = {"east": [], "north": []}
    for zn in nodes:
        sel = np.isfinite(z) & (np.abs(z - zn) <= half)
        for k in out:
            vk = vel[k][sel]
            vk = vk[np.isfinite(vk)]
            out[k].append(float(np.clip(np.median(vk), -55.0, 55.0)) if vk.size else float("nan"))
    if any(not math.isfinite(v) for k in out for v in out[k]):
        return None
    return out


def catalogue(raw: dict, comp, channels: list[str], data_alt: np.ndarray, data_range: dict[str, float],
              active_chutes: list[str], deployed_in_window: list[str], drift=None,
              humidity_pct: float | None = None, flow=None,
              line_stretch: dict[str, float] | None = None) -> list[Candidate]:
    """Candidate extensions for a scenario and a data set.

    Parameters
    ----------
    raw : the scenario mapping (defaults filled). comp : its compiled form (for current values).
    channels : the data channels. data_alt : measured or simulated altitudes of the data, m.
    data_range : peak-to-peak range of each channel (bounds for biases).
    active_chutes : parachutes open during the data; deployed_in_window : those that open in it.
    drift : callable ``nodes -> {"east", "north"}`` or None: wind fit starts from the measured drift
        (:func:`drift_wind`); the prior stays centred on the scenario's wind.
    humidity_pct : median relative humidity the data carry (%), or None.
    flow : the flow variables of the baseline flight at the data times (:func:`baseline_flow`), or None:
        no drag-spline candidates.
    line_stretch : {parachute: seconds from its deploy event to line stretch} read off the data
        (:func:`line_stretch_delays`), or None: the elastic riser's deployment starts there.
    """
    out: list[Candidate] = []
    lo, hi = float(np.nanmin(data_alt)), float(np.nanmax(data_alt))
    ground = float(raw["environment"].get("ground_altitude_m", 0.0))
    # wind: a constant vector (one node), then a profile by altitude (four nodes over the data)
    # profile nodes about every 1.5 km of the data's altitude span: 4 to 12 nodes
    n_nodes = int(min(12, max(4, round((hi - max(lo, ground)) / 1500.0) + 1)))
    # nodes at altitude quantiles of the samples (equal shares of the data between nodes, the ends at
    # the data's lowest and highest points), not equally spaced: a fast fall through the upper air
    # leaves equally spaced top nodes with too few samples to pin them
    za = np.asarray(data_alt, float)
    za = za[np.isfinite(za) & (za >= ground)]
    nodes_q = np.unique(np.round(np.quantile(za, np.linspace(0.0, 1.0, n_nodes)), 1)) if za.size >= n_nodes else []
    if len(nodes_q) < 2:
        nodes_q = np.linspace(max(lo, ground), hi, n_nodes)
    for label, nodes in (("constant wind", [0.5 * (lo + hi)]), ("wind profile by altitude", [float(z) for z in nodes_q])):
        east, north = _current_wind(raw, nodes, comp)
        wind = {"model": "profile", "altitudes_m": [float(z) for z in nodes], "east_mps": east, "north_mps": north}
        params, starts = [], {}
        est = drift(nodes) if drift is not None else None
        # only the components a channel sees: one horizontal channel pins one component (the other stays the
        # scenario's, not a guess the identifiability test would refuse the whole wind for)
        sees_east = bool({"east_m", "v_east_mps"} & set(channels))
        sees_north = bool({"north_m", "v_north_mps"} & set(channels))
        for k in range(len(nodes)):
            if sees_east or not sees_north:
                params.append((f"environment.wind.east_mps.{k}", *box("wind_mps"), east[k]))
            if sees_north or not sees_east:
                params.append((f"environment.wind.north_mps.{k}", *box("wind_mps"), north[k]))
            if est is not None:
                starts[f"environment.wind.east_mps.{k}"] = est["east"][k]
                starts[f"environment.wind.north_mps.{k}"] = est["north"][k]
        out.append(Candidate("wind", label, _wind_setter(wind), params, starts=starts))
    out += air_motion_and_humidity(raw, comp, nodes_q, humidity_pct)
    atm = raw["environment"]["atmosphere"]
    if atm.get("model", "us76") == "us76":
        out.append(Candidate("atmosphere", "temperature offset (hot or cold day)", _setter({}),
                             [("environment.atmosphere.temperature_offset_k", *box("temperature_offset_k"), float(atm.get("temperature_offset_k", 0.0)))]))
    else:
        out.append(Candidate("atmosphere", "off-standard density", _setter({}),
                             [("environment.atmosphere.density_scale", *box("density_scale"), float(atm.get("density_scale", 1.0)))]))
    chutes = {c["name"]: c for c in raw.get("parachutes", [])}
    several = len(active_chutes) > 1
    for n in active_chutes:
        out += _canopy_candidates(chutes[n], f" of {n}" if several else "", n in deployed_in_window)
    if several:  # every canopy's drag area off by one factor (one make, one error)
        out.append(Candidate("drag_coefficient", "drag area of every canopy off by a factor", _setter({}),
                             [(f"parachutes.{n}.cd", *box("cd", chutes[n]["cd"]), chutes[n]["cd"]) for n in active_chutes]))
    if active_chutes:
        out += _drag_splines(chutes, active_chutes[-1:], flow)  # the canopy that carries the record's end
    if deployed_in_window:
        out += [c for c in (_filling_distance(chutes, deployed_in_window), _riser_elasticity(raw, chutes, deployed_in_window,
                                                                                         line_stretch))
                if c is not None]
    m = float(raw["vehicle"]["mass_kg"])
    out.append(Candidate("mass", "payload mass", _setter({}), [("vehicle.mass_kg", *box("mass_kg", m), m)]))
    sensors = raw.get("sensors") or {}
    for ch in channels:
        cur = sensors.get(ch, {})
        out.append(Candidate("sensor_lag", f"first-order lag of {ch}", _setter({}), [],
                             [(f"sensor.{ch}.lag_s", *box("lag_s"), float(cur.get("lag_s", 0.0)))]))
        if ch in ("altitude_m", "v_up_mps"):
            # GPS (geometric) versus barometric (pressure) height: a reading scaled about the ground
            out.append(Candidate("height_reference", f"GPS versus barometric height: scale of {ch}", _setter({}), [],
                                 [(f"sensor.{ch}.scale", *box("scale"), float(cur.get("scale", 0.0)))]))
        out.append(Candidate("sensor_bias", f"constant offset of {ch}", _setter({}), [],
                             [(f"sensor.{ch}.bias", *_bias_box(ch, data_range), float(cur.get("bias", 0.0)))]))
    return out


# ----------------------------------------------------------------------------- issue 11: air motion, humidity
def air_motion_and_humidity(raw: dict, comp, wind_nodes, humidity_pct: float | None) -> list[Candidate]:
    """``vertical_air``: a mean vertical wind (up positive), constant or at three nodes over the data's
    altitudes (its lowest, median and highest sample; start: the scenario's vertical wind there).
    ``humidity``: the vapour term of the density, offered only where the data or the scenario carry
    humidity: the scale of a sounding table's vapour pressure, or a US76 day's relative humidity started at
    the data's median (``humidity_pct``)."""
    from ..core import layout as L
    from ..core.atmosphere import ATM_US76
    from ..core.wind import vertical_wind

    out: list[Candidate] = []
    up0 = float(vertical_wind(comp.p, 0.5 * (wind_nodes[0] + wind_nodes[-1]))[0])
    out.append(Candidate("vertical_air", "constant vertical air motion", _vertical_setter(None, [up0]),
                         [("environment.wind.vertical_mps", *box("vertical_mps"), up0)]))
    nodes = [float(wind_nodes[0]), float(np.median(wind_nodes)), float(wind_nodes[-1])]
    if len(set(nodes)) == 3:
        ups = [float(vertical_wind(comp.p, z)[0]) for z in nodes]
        out.append(Candidate("vertical_air", "vertical air motion by altitude", _vertical_setter(nodes, ups),
                             [(f"environment.wind.up_mps.{k}", *box("vertical_mps"), ups[k]) for k in range(3)]))
    atm = raw["environment"]["atmosphere"]
    n = int(comp.atm[L.ATM_N_ROWS]) if comp.atm[L.ATM_MODEL] != ATM_US76 else 0
    if n and np.any(comp.atm[L.atm_column(n, L.ATM_COL_E):L.atm_column(n, L.ATM_COL_E) + n] > 0.0):
        out.append(Candidate("humidity", "humidity term of the density (scale of the sounding's vapour pressure)",
                             _setter({}), [("environment.atmosphere.humidity_scale", *box("humidity_scale"),
                                            float(atm.get("humidity_scale", 1.0)))]))
    elif comp.atm[L.ATM_MODEL] == ATM_US76 and humidity_pct is not None and math.isfinite(humidity_pct):
        rh = float(np.clip(humidity_pct, 0.0, 100.0))
        out.append(Candidate("humidity", "humidity term of the density (the data's relative humidity on US76)",
                             _setter({"environment.atmosphere.relative_humidity_pct": rh}),
                             [("environment.atmosphere.relative_humidity_pct", *box("relative_humidity_pct"), rh)]))
    return out


# ----------------------------------------------------------------------------- one canopy's candidates
def _canopy_candidates(c: dict, suffix: str, deployed: bool) -> list[Candidate]:
    """Drag area, drag laws and, for a canopy that opens in the record, its added mass and opening."""
    n = c["name"]
    pre = f"parachutes.{n}."
    law = c.get("drag_law", {}) or {}
    out = [Candidate("drag_coefficient", f"drag area{suffix} off by a factor", _setter({}),
                     [(pre + "cd", *box("cd", c["cd"]), c["cd"])]),
           Candidate("drag_law", f"drag coefficient{suffix} varying with dynamic pressure", _setter({}),
                     [(pre + "drag_law.qbar_slope_per_kpa", *box("qbar_slope_per_kpa", 0.0),
                       law.get("qbar_slope_per_kpa", 0.0))], variable="qbar"),
           # the Reynolds law pins cd at Re = 1e5, so its level is fitted with its slope
           Candidate("drag_law", f"drag coefficient{suffix} varying with Reynolds number", _setter({}),
                     [(pre + "cd", *box("cd", c["cd"]), c["cd"]),
                      (pre + "drag_law.reynolds_slope", *box("reynolds_slope", 0.0), law.get("reynolds_slope", 0.0))],
                     variable="reynolds")]
    am = c.get("apparent_mass", {})
    changes = {}
    if am.get("model", "canopy") != "canopy":
        changes[pre + "apparent_mass"] = {"model": "canopy", "k11": 0.0, "k33": 0.0}
    out.append(Candidate("apparent_mass", f"canopy apparent (added) mass{suffix}", _setter(changes),
                         [(pre + "apparent_mass.k11", *box("k11", 0.0), 0.0 if changes else am.get("k11", 1.0))]))
    if deployed:
        infl = c.get("inflation", {"model": "instant"})
        changes, starts = {}, {}
        stated = infl.get("model") == "power"
        if not stated:  # the scenario says the canopy opens at once: fill time 0 is its value (the prior's centre)
            infl = {"model": "power", "fill_time_s": 0.5, "gain": 1.0, "exponent": 2.0}
            changes[pre + "inflation"] = infl
            starts[pre + "inflation.fill_time_s"] = 0.5
        fill = (pre + "inflation.fill_time_s", *box("fill_time_s", 0.0), infl["fill_time_s"] if stated else 0.0)
        out.append(Candidate("inflation", f"canopy fill time and opening overshoot{suffix}", _setter(changes),
                             [fill, (pre + "inflation.gain", *box("gain", 0.0), infl.get("gain", 1.0))], starts=starts))
        # the fill time alone at the stated overshoot: in K = gain (t / t_fill)^2 the two move the force
        # through the fill alike (only gain / t_fill^2 shows until the fill ends), so a record often
        # resolves the fill time and not both
        out.append(Candidate("inflation", f"canopy fill time{suffix}", _setter(changes), [fill], starts=starts))
    return out


def _bias_box(ch: str, data_range: dict) -> tuple[float, float]:
    """Search box of a constant offset of channel ``ch``: half the channel's range in the record, and never
    less than ``bias_prior_sigmas`` of its prior (a position that barely moves in still air may still read
    tens of metres off: its range says nothing of its offset)."""
    span = max(data_range.get(ch, 1.0), 1e-6)
    lo, hi = box("bias_span", span)
    sigma, _ = prior_sigma(f"sensor.{ch}.bias", 0.0, (lo, hi), {}, data_range)
    reach = value("bias_prior_sigmas") * sigma
    return min(lo, -reach), max(hi, reach)


# ----------------------------------------------------------------------------- issue 12 candidates
def _filling_distance(chutes: dict, deployed: list[str]) -> Candidate | None:
    """Inflation by constant filling distance (Knacke 1992, ch. 5): t_f = n D0 / v_ls with an overshoot; fits
    the fill constant n and the overshoot's peak factor. Start n = 8 (solid textile canopies)."""
    changes, params = {}, []
    for n in deployed:
        infl = chutes[n].get("inflation", {"model": "instant"})
        if infl.get("model") != "filling_distance":
            infl = {"model": "filling_distance", "fill_constant_n": 8.0, "exponent": 2.0,
                    "overshoot": {"peak_factor": 1.2, "peak_at": 0.7}}
            changes[f"parachutes.{n}.inflation"] = infl
        over = infl.get("overshoot") or {}
        params.append((f"parachutes.{n}.inflation.fill_constant_n", *box("fill_constant_n"), float(infl["fill_constant_n"])))
        params.append((f"parachutes.{n}.inflation.overshoot.peak_factor", *box("peak_factor"), float(over.get("peak_factor", 1.0))))
    if not params:
        return None
    return Candidate("inflation", "filling-distance inflation with overshoot", _setter(changes), params)


ACCEL_CHANNELS = ("accel_axial_mps2", "accel_mps2")
SPIKE_SIGMAS = 8.0  # a line-stretch spike: an excursion this many noise sigmas beyond the channel's median


def line_stretch_delays(times: np.ndarray, data: np.ndarray, channels: list[str], sigma: np.ndarray,
                        deploy_times: dict[str, float]) -> dict[str, dict]:
    """Line stretch of each canopy deployed in the data, as an accelerometer shows it.

    The snatch at line stretch is the first sharp pull after the event: the first accelerometer sample
    (``accel_axial_mps2`` or ``accel_mps2``) deviating from the channel's median by more than
    ``SPIKE_SIGMAS`` noise sigmas. The pull peaks within a quarter period of the line spring of line
    stretch, and the sample before it read less, so line stretch is put half a sample interval before
    that sample. Returns {parachute: {"delay_s": from the deploy event, "peak_mps2": the largest excursion
    within two samples of it}}; {} without an accelerometer channel or a spike."""
    out: dict[str, dict] = {}
    for j, ch in enumerate(channels):
        if ch not in ACCEL_CHANNELS:
            continue
        a = data[:, j]
        good = np.isfinite(a)
        if good.sum() < 5:
            continue
        dev = np.abs(a - np.median(a[good]))
        dt = float(np.median(np.diff(times[good])))
        for name, t_dep in deploy_times.items():
            hit = np.flatnonzero(good & (times > t_dep) & (dev > SPIKE_SIGMAS * sigma[j]))
            if hit.size and name not in out:
                near = good & (np.abs(times - times[hit[0]]) <= 2.0 * dt + 1e-9)
                out[name] = {"delay_s": max(float(times[hit[0]]) - t_dep - 0.5 * dt, 0.5 * dt),
                             "peak_mps2": float(dev[near].max())}
    return out


def _riser_elasticity(raw: dict, chutes: dict, deployed: list[str], line_stretch: dict | None = None) -> Candidate | None:
    """Elastic riser on the canopies that open in the data (core/riser.py): snatch at line stretch, then the
    opening. Fits the line stiffness and damping ratio of each; the canopy mass starts from 0.05 kg per m2 of
    canopy (a solid nylon canopy with its lines) and the stiffness from a 5 % stretch under the payload's
    weight, both start values to be replaced by the hardware's when known. The vehicle's mass stays: it holds
    the packed canopies for both riser models, and the core takes each canopy out at its deploy event.

    With line stretch seen by an accelerometer (``line_stretch``, :func:`line_stretch_delays`) the deployment
    is fitted instead: the pack leaves with no drag of its own at the ejection speed L0 / delay (the bag strips
    the lines in that time, ``deployment_time_s``), fitted in a box of a factor 4 either way. A logged
    accelerometer (10 Hz on an Altus Metrum TeleMega in descent) samples the snatch once or twice: it pins the
    time of line stretch but neither the lines' damping nor their stiffness (above a few 1e4 N/m the sampled
    peak is the canopy's drag and air mass taken up at line stretch, whatever the stiffness). Both are then
    held: the damping ratio at its value, the stiffness at the spring that stops the canopy (its mass and its
    full air mass alpha11, ``air_mass_kg``) from the payload's airspeed v at the measured pull F = m a_peak:
    k = F^2 / (m_red v^2) with the two-body reduced mass m_red (the peak of a spring-mass impact,
    F = v sqrt(k m_red); kept inside the stiffness box), m the vehicle's mass (the payload leaves the
    canopy's few per mille of it at the event: within what this estimate knows)."""
    changes, params = {}, []
    g0 = 9.80665
    m = float(raw["vehicle"]["mass_kg"])
    for n in deployed:
        c = chutes[n]
        riser = c.get("riser") or {"model": "rigid"}
        seen = (line_stretch or {}).get(n)
        if riser.get("model") != "elastic":
            length = max(float(c.get("offset_m", 0.0)), 1.0)
            k0 = m * g0 / (0.05 * length)
            riser = {"model": "elastic", "canopy_mass_kg": max(0.05 * float(c["area_m2"]), 0.05), "length_m": length,
                     "stiffness_n_per_m": k0, "damping_ratio": 0.1,
                     # a pilot-chute-like pack (1 % of the canopy's drag area) ejected at 2 m/s stretches the lines
                     "pack_drag_area_m2": 0.01 * float(c["cd"]) * float(c["area_m2"]), "ejection_speed_mps": 2.0}
            if seen is not None:  # the deployment seen in the data: a drag-free pack at L0 / delay
                riser.update(pack_drag_area_m2=0.0, ejection_speed_mps=length / seen["delay_s"])
                v = seen.get("airspeed_mps")
                if v and v > 0.0:
                    # the spring stops the canopy with its air mass (taken up at once at line stretch) relative
                    # to the payload: the two-body reduced mass
                    mc = riser["canopy_mass_kg"] + float(seen.get("air_mass_kg") or 0.0)
                    k_hit = (m * seen["peak_mps2"]) ** 2 / (mc * m / (mc + m) * v * v)
                    riser["stiffness_n_per_m"] = float(np.clip(k_hit, k0 / 30.0, k0 * 30.0))
            changes[f"parachutes.{n}.riser"] = riser
        if seen is None:
            k0 = float(riser.get("stiffness_n_per_m") or 1e4)
            params.append((f"parachutes.{n}.riser.stiffness_n_per_m", *box("riser_stiffness", k0), k0))
            params.append((f"parachutes.{n}.riser.damping_ratio", *box("riser_damping"), float(riser.get("damping_ratio", 0.1))))
        else:
            length = float(riser.get("length_m") or max(float(c.get("offset_m", 0.0)), 1.0))
            v0 = float(riser.get("ejection_speed_mps") or length / seen["delay_s"])
            params.append((f"parachutes.{n}.riser.ejection_speed_mps", *box("ejection_speed", v0), v0))
    if not params:
        return None
    label = ("elastic riser: snatch at line stretch, stiffness and damping" if not line_stretch else
             "elastic riser: deployment to line stretch, then the snatch")
    return Candidate("riser_elasticity", label, _setter(changes), params)


# ----------------------------------------------------------------------------- drag coefficient versus the flow
FLOW_VARIABLES = {"altitude": "altitude", "reynolds": "Reynolds number", "mach": "Mach number", "qbar": "dynamic pressure"}
"""The flow variables a drag spline can follow (scenario ``drag_law.spline.variable``) and their names in labels."""
SPLINE_KNOTS = (3,)  # a free drag function with 3 knots per flow variable: a level, a slope and a bend


def baseline_flow(flight: tuple, times: np.ndarray) -> dict[str, np.ndarray]:
    """Flow variables of the flight as given (``flight``: :func:`~airdrop.diagnose.residuals.baseline_flight`)
    at the data times: altitude (m), Mach number, dynamic pressure (Pa) and Reynolds number per metre of
    length (rho V / mu, 1/m; mu by Sutherland's law, US76 eq. 51, at the temperature (V / M)^2 / (gamma R));
    NaN where the flight has ended."""
    from ..core.aerodynamics import viscosity
    from ..core.atmosphere import GAMMA, R_AIR
    from ..core.layout import TRAJ_COLUMNS

    tr = flight_rows(flight, times)
    col = {c: k for k, c in enumerate(TRAJ_COLUMNS)}
    v, mach, qbar = tr[:, col["airspeed_mps"]], tr[:, col["mach"]], tr[:, col["qbar_pa"]]
    ok = np.isfinite(v) & (v > 0.1) & np.isfinite(mach) & (mach > 0.0) & (qbar > 0.0)
    re_per_m = np.full(times.size, np.nan)
    if ok.any():
        temp = (v[ok] / mach[ok]) ** 2 / (GAMMA * R_AIR)
        mu = np.array([viscosity(float(t)) for t in temp])
        re_per_m[ok] = 2.0 * qbar[ok] / v[ok] ** 2 * v[ok] / mu
    nan = np.where(ok, 0.0, np.nan)
    return {"altitude": tr[:, col["altitude_m"]] + nan, "mach": mach + nan, "qbar": qbar + nan, "reynolds_per_m": re_per_m}


def spline_knots(x: np.ndarray, n: int) -> list[float] | None:
    """``n`` knots at quantiles of the variable's values (equal shares of the data between knots, the ends at
    its extremes), or None when they are not distinct (the variable barely changes over the data)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size < 2 * n:
        return None
    k = np.quantile(x, np.linspace(0.0, 1.0, n))
    span = float(k[-1] - k[0])
    if not span > 1e-3 * max(abs(float(k[-1])), abs(float(k[0])), 1e-12):
        return None
    k = [float(f"{v:.6g}") for v in k]
    if any(b - a <= 1e-3 * span for a, b in zip(k, k[1:])):
        return None
    return k


def _drag_splines(chutes: dict, active: list[str], flow: dict | None) -> list[Candidate]:
    """Candidates: cd of every active canopy times a free smooth function of one flow variable
    (core/dragspline.py), 2 to 5 knots at quantiles of the variable over the data, the factors fitted
    (start 1, prior 15 % as for cd). A canopy that already has a spline keeps it (no candidate)."""
    out: list[Candidate] = []
    if flow is None:
        return out
    todo = [n for n in active if not (chutes[n].get("drag_law") or {}).get("spline")]
    for var, name in FLOW_VARIABLES.items():
        for n_knots in SPLINE_KNOTS:
            changes, params = {}, []
            for n in todo:
                if var == "reynolds":
                    x = flow["reynolds_per_m"] * 2.0 * math.sqrt(float(chutes[n]["area_m2"]) / math.pi)
                else:
                    x = flow[var]
                knots = spline_knots(x, n_knots)
                if knots is None:
                    continue
                changes[f"parachutes.{n}.drag_law.spline"] = {"variable": var, "knots": knots, "factors": [1.0] * n_knots}
                params += [(f"parachutes.{n}.drag_law.spline.factors.{k}", *box("spline_factor"), 1.0) for k in range(n_knots)]
            if params:
                out.append(Candidate("drag_law", f"drag coefficient as a free function of {name} ({n_knots} knots)",
                                     _setter(changes), params, variable=var))
    return out
