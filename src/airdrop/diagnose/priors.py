"""How well each input of a scenario is known: the priors of the diagnosis.

A candidate effect moves some inputs away from the values the scenario states. How far, in units of
how well those inputs are known, decides between effects the data cannot tell apart (an 18 %
heavier payload or a 25 % larger drag area give the same descent; a weighed payload is known to
about 2 %, a drag coefficient to about 15 %).

The prior of a parameter is Gaussian, centred on the scenario's value. Its sigma comes from

1. the scenario's ``dispersions:`` entry for that path (the standard deviation of the stated
   distribution, :mod:`airdrop.montecarlo.dispersion`), else
2. the documented defaults below (:data:`DEFAULTS`, first match by path pattern).

Default sigmas (relative ones are fractions of the stated value):

- measured quantities: payload mass 2 %, canopy area 2 %;
- aerodynamic coefficients: canopy drag coefficient 15 %, drag-law slopes 0.15 (Reynolds, per
  e-fold), 0.3 per kPa (dynamic pressure), 0.5 (Mach^2), drag-spline factors 0.15 (each a factor on cd,
  known like cd itself), apparent-mass coefficient 1.0, opening
  fill time 50 % but at least 1.5 s (a scenario's "instant" opening states 0 s), opening gain 0.3,
  filling-distance constant 4, overshoot peak factor 0.3;
- the day: temperature offset 10 K, density scale 0.05, wind components 15 m/s, vertical air motion
  0.5 m/s (mean vertical winds in stratiform air are cm/s to tens of cm/s, convective up- and
  downdrafts m/s: Wallace & Hobbs, Atmospheric Science, 2006), relative humidity 30 % points,
  humidity scale of a sounding 0.5 (loose: dry air is 2 sigmas from the measured humidity);
- sensors: altitude offset 10 m, position offset 10 m, speed offset 0.5 m/s, other offsets 5 % of the
  channel's range, lag 1 s, height scale (GPS versus barometric height) 1 %.
"""

from __future__ import annotations

import fnmatch
import math

import numpy as np

# (path pattern, "rel" or "abs", sigma[, floor]): a relative sigma is a fraction of the stated value, never
# below ``floor`` (the spread of the quantity over real hardware, for a value stated as zero or guessed small)
DEFAULTS: tuple[tuple, ...] = (
    ("vehicle.mass_kg", "rel", 0.02),
    ("parachutes.*.area_m2", "rel", 0.02),
    ("parachutes.*.cd", "rel", 0.15),
    ("parachutes.*.drag_law.reynolds_slope", "abs", 0.15),
    ("parachutes.*.drag_law.qbar_slope_per_kpa", "abs", 0.3),
    ("parachutes.*.drag_law.mach2", "abs", 0.5),
    ("parachutes.*.drag_law.spline.factors.*", "abs", 0.15),
    ("parachutes.*.apparent_mass.k11", "abs", 1.0),
    # fill times of real canopies: t_f = n D0 / v, 0.1-5 s from pilot chutes to large mains (Knacke 1992,
    # ch. 5 and Table 5-1, n ~ 2-14): a scenario that says "instant" states 0 s, known to about 1.5 s
    ("parachutes.*.inflation.fill_time_s", "rel", 0.5, 1.5),
    ("parachutes.*.inflation.gain", "abs", 0.3),
    ("parachutes.*.inflation.fill_constant_n", "abs", 4.0),
    # opening-force overshoot: opening-force coefficients 1.05-1.8 (Knacke 1992, Table 5-1)
    ("parachutes.*.inflation.overshoot.peak_factor", "abs", 0.3),
    # the elastic riser's start values are guesses from the payload's weight and the data (effects.py): the
    # stiffness is known only to its search box (a factor 30 either way: nylon to aramid lines), so its prior
    # is about as wide as the box; the ejection speed to a half
    ("parachutes.*.riser.stiffness_n_per_m", "rel", 10.0),
    ("parachutes.*.riser.damping_ratio", "abs", 0.3),
    ("parachutes.*.riser.ejection_speed_mps", "rel", 0.5),
    ("environment.atmosphere.temperature_offset_k", "abs", 10.0),
    ("environment.atmosphere.density_scale", "abs", 0.05),
    ("environment.wind.vertical_mps", "abs", 0.5),
    ("environment.wind.up_mps.*", "abs", 0.5),
    ("environment.atmosphere.relative_humidity_pct", "abs", 30.0),
    ("environment.atmosphere.humidity_scale", "abs", 0.5),
    ("environment.wind.*", "abs", 15.0),
    ("sensor.altitude_m.bias", "abs", 10.0),
    ("sensor.north_m.bias", "abs", 10.0),
    ("sensor.east_m.bias", "abs", 10.0),
    ("sensor.v_*.bias", "abs", 0.5),
    ("sensor.airspeed_mps.bias", "abs", 0.5),
    ("sensor.*.lag_s", "abs", 1.0),
    ("sensor.*.scale", "abs", 0.01),
)
FALLBACK_REL = 0.15  # an input the table does not know: 15 % of its value (or of its search box)


def _dispersion_sigmas(raw: dict, base) -> dict[str, float]:
    """Standard deviation of every ``dispersions:`` entry, by dotted path (empty when there are none)."""
    if not raw.get("dispersions"):
        return {}
    from ..montecarlo.dispersion import parse_dispersions
    from ..scenario import validate_data
    from ..scenario.compile import compile_scenario

    scen = validate_data(raw)
    plan = parse_dispersions(scen, compile_scenario(scen, base))
    return {f.path: float(f.dist.moments()[1]) for f in plan.factors}


def prior_sigma(name: str, center: float, box: tuple[float, float], given: dict[str, float],
                channel_range: dict[str, float]) -> tuple[float, str]:
    """Prior sigma of one parameter and where it comes from (``dispersions`` or ``default``)."""
    if name in given and given[name] > 0:
        return given[name], "dispersions"
    for pattern, kind, s, *floor in DEFAULTS:
        if fnmatch.fnmatchcase(name, pattern):
            if kind == "rel":
                return max(abs(center) * s, floor[0] if floor else 1e-12), "default"
            return s, "default"
    if name.startswith("sensor.") and name.endswith(".bias"):
        ch = name.split(".")[1]
        return max(0.05 * channel_range.get(ch, 1.0), 1e-9), "default"
    scale = abs(center) if center != 0 else 0.5 * (box[1] - box[0])
    return max(FALLBACK_REL * scale, 1e-12), "default"


class Priors:
    """Gaussian priors of the candidate parameters of one diagnosis."""

    def __init__(self, raw: dict, base, channel_range: dict[str, float]):
        self.given = _dispersion_sigmas(raw, base)
        self.channel_range = channel_range

    def of(self, specs) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """(centres, sigmas, sources) of (name, lo, hi, scenario value) parameter specs."""
        c, s, src = [], [], []
        for name, lo, hi, start in specs:
            sig, where = prior_sigma(name, float(start), (float(lo), float(hi)), self.given, self.channel_range)
            c.append(float(start))
            s.append(sig)
            src.append(where)
        return np.array(c), np.array(s), src


def prior_z(x: np.ndarray, centre: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """How far the fitted values moved, in prior sigmas."""
    return (np.asarray(x, float) - centre) / sigma


def describe(names, centre, sigma, sources, x) -> dict:
    """``{name: {prior_value, prior_sigma, source, shift_sigmas}}`` for the reports."""
    z = prior_z(x, centre, sigma)
    return {n: {"prior_value": float(c), "prior_sigma": float(s), "source": src,
                "shift_sigmas": float(v) if math.isfinite(v) else None}
            for n, c, s, src, v in zip(names, centre, sigma, sources, z)}
