"""An independent reference for synthetic measurements: a 3-DOF point mass under staged canopies.

It shares no code with the simulator: its own atmosphere (the US76 layers with a day's offset, the
pressure carried as a state variable and integrated hydrostatically), its own wind, drag laws,
opening and added-mass law, its own event sequence and sensor models (scipy.signal.lsim for a lag,
its own AR(1) noise). The laws are the published ones the simulator also follows (docs/model.md),
written again from their sources:

- US Standard Atmosphere 1976, Table 4 (layer bases and lapse rates), hydrostatic pressure;
- drag area C_D S0 K (Knacke 1992, ch. 5) with C_D (1 + k_q q / 1 kPa)(1 + k_M M^2)(1 + k_Re ln(Re/1e5))
  and an optional factor f(x) of one flow variable;
- opening K_I = gain (t / t_fill)^exponent up to t_fill, then 1 (Cao & Wei 2020, eq. 6); reefing from
  r0 to r1 as r0 + (r1 - r0) K_I; unloading after a separation K_off = 1 - (1 - p4) exp(-t / p5) (eq. 8);
- added mass k rho (2/3) pi R_p^3, R_p = 0.65 sqrt(S0 / pi), growing as s^1.5 with s = (t / t_fill)^exponent,
  in (m + m_a) dv/dt = m g + D - (dm_a/dt) v_r + m_a dW/dt, and m v- = (m + m_a) v+ at an instant opening.

The diagnosis tests and the diagnosis-accuracy benchmark hide effects in it and ask ``diagnose`` to
name them. A point mass has no attitude: its canopies pull along the air-relative velocity, which is
what the 6-DOF model does in a vertical release (the scenarios built here release vertically).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.signal import lsim

G0 = 9.80665
R_AIR = 8.31432 / 0.0289644  # R*/M0 of US76, J/(kg K)
R_E = 6356766.0  # US76 effective Earth radius for geopotential altitude, m
# US76 Table 4: geopotential layer bases (m) and lapse rates (K/m), base temperature 288.15 K
_H_BASE = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0)
_LAPSE = (-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028)
_T_BASE = [288.15]
for _i in range(len(_H_BASE) - 1):
    _T_BASE.append(_T_BASE[-1] + _LAPSE[_i] * (_H_BASE[_i + 1] - _H_BASE[_i]))


def temperature(z, dT=0.0):
    """Temperature (K) at geometric altitude z (m) on a day ``dT`` (K) warmer than US76 everywhere."""
    h = R_E * z / (R_E + z)
    i = 0
    while i + 1 < len(_H_BASE) and h >= _H_BASE[i + 1]:
        i += 1
    return _T_BASE[i] + _LAPSE[i] * (h - _H_BASE[i]) + dT


def dp_dz(z, p, dT):
    """Hydrostatic pressure gradient (Pa/m) in geometric altitude: -g0 p / (R T) (dH/dz)."""
    return -G0 * p / (R_AIR * temperature(z, dT)) * (R_E / (R_E + z)) ** 2


def pressure_at(z, dT=0.0):
    """Pressure (Pa) at geometric z (m), integrated from 101325 Pa at sea level."""
    if z == 0:
        return 101325.0
    sol = solve_ivp(lambda h, p: [dp_dz(h, p[0], dT)], (0.0, z), [101325.0], rtol=1e-12, atol=1e-6)
    return float(sol.y[0, -1])


def viscosity(temp_k):
    """Sutherland's law for air (mu_ref 1.716e-5 Pa s at 273.15 K, S = 110.4 K; White, Viscous Fluid Flow, eq. 1-36)."""
    return 1.716e-5 * (temp_k / 273.15) ** 1.5 * (273.15 + 110.4) / (temp_k + 110.4)


@dataclass
class Canopy:
    """One canopy of the reference. ``cds`` is C_D S0 (m2) at Re 1e5 and no drag law."""

    name: str
    cds: float
    area: float
    fill_time: float = 0.0  # s; 0: opens at once
    gain: float = 1.0
    exponent: float = 1.0
    added_mass_k: float = 0.0
    re_slope: float = 0.0
    qbar_slope_per_kpa: float = 0.0
    mach2: float = 0.0
    factor: tuple | None = None  # (variable, f): "mach", "qbar" (Pa), "altitude" (m), "reynolds"
    unloading: tuple = (1.0, 1.0)  # (p4, p5 s) after a separation

    def inflation(self, tau):
        """(K_I, s) at ``tau`` s since the transition started: drag-area ratio and geometric size."""
        if self.fill_time <= 0.0 or tau >= self.fill_time:
            return 1.0, 1.0
        x = max(tau, 0.0) / self.fill_time
        s = x ** self.exponent
        return self.gain * s, s


@dataclass
class Event:
    """An event of the reference's sequence: one trigger, then its actions."""

    name: str
    time_s: float | None = None
    after: tuple | None = None  # (event name, delay s)
    qbar_rising_pa: float | None = None
    altitude_descending_m: float | None = None
    armed_by: str | None = None
    deploy: list = field(default_factory=list)
    release: list = field(default_factory=list)
    reef: dict = field(default_factory=dict)  # {canopy: ratio}, applied with (or after) the deploy
    jettison_kg: float = 0.0


@dataclass
class _Open:
    """The state of an open canopy: its transition (from r0 to r1, started at t0) and its unloading."""

    r0: float
    r1: float
    t0: float
    t_sep: float | None = None


class Reference:
    """The point mass, its canopies and its day; :meth:`fly` integrates a flight from release."""

    def __init__(self, *, mass, canopies, events, z0, v0_down, dT=0.0, wind=None, w_up=None, ground=0.0,
                 payload_cds=0.0, g_scale=1.0):
        self.mass0 = mass
        self.canopies = {c.name: c for c in canopies}
        self.events = events
        self.z0, self.v0 = z0, v0_down
        self.dT = dT
        self.wind = wind or (lambda z: (0.0, 0.0))
        self.w_up = w_up or (lambda z: 0.0)
        self.ground = ground
        self.payload_cds = payload_cds
        self.g = G0 * g_scale

    # ------------------------------------------------------------------ the air and the canopies
    def _vh(self, c):
        rp = 0.65 * math.sqrt(c.area / math.pi)
        return 2.0 / 3.0 * math.pi * rp ** 3

    def _drag_area(self, c, st, t, rho, speed, z):
        k, _ = c.inflation(t - st.t0)
        ratio = st.r0 + (st.r1 - st.r0) * k
        if st.t_sep is not None:
            p4, p5 = c.unloading
            ratio *= 1.0 - (1.0 - p4) * math.exp(-(t - st.t_sep) / p5)
        temp = temperature(z, self.dT)
        qbar = 0.5 * rho * speed * speed
        mach = speed / math.sqrt(1.4 * R_AIR * temp)
        cd = c.cds
        if c.re_slope:
            re = rho * speed * math.sqrt(4.0 * c.area / math.pi) / viscosity(temp)
            cd *= max(1.0 + c.re_slope * math.log(max(re, 1.0) / 1e5), 0.1)
        cd *= max(1.0 + c.qbar_slope_per_kpa * qbar / 1000.0, 0.1) * max(1.0 + c.mach2 * mach * mach, 0.1)
        if c.factor is not None:
            var, f = c.factor
            x = {"mach": mach, "qbar": qbar, "altitude": z,
                 "reynolds": rho * speed * math.sqrt(4.0 * c.area / math.pi) / viscosity(temp)}[var]
            cd *= f(x)
        return cd * ratio

    def _added_mass(self, c, st, t, rho):
        """(m_a, d m_a / d t at constant density, per unit density) of one canopy."""
        if not c.added_mass_k:
            return 0.0, 0.0
        vh = self._vh(c)
        size = self._size(c, st, t)
        ma = c.added_mass_k * rho * vh * size ** 1.5
        # rate of the size along its law (numerical derivative of the closed form, 1e-6 s)
        ds = (self._size(c, st, t + 1e-6) - self._size(c, st, t - 1e-6)) / 2e-6 if c.fill_time > 0 else 0.0
        dma = c.added_mass_k * vh * 1.5 * max(size, 1e-12) ** 0.5 * ds
        return ma, dma

    def _size(self, c, st, t):
        if c.fill_time <= 0.0:
            return st.r1
        _, s = c.inflation(t - st.t0)
        return st.r0 + (st.r1 - st.r0) * s

    def _loads(self, t, s, open_):
        """Acceleration (north, east, up), canopy pull on the payload (N), qbar (Pa) and airspeed (m/s) at (t, s)."""
        _, _, z, vn, ve, vz, p = s
        temp = temperature(z, self.dT)
        rho = p / (R_AIR * temp)
        wn, we = self.wind(z)
        wu = self.w_up(z)
        rn, re_, ru = vn - wn, ve - we, vz - wu
        speed = math.sqrt(rn * rn + re_ * re_ + ru * ru)
        cds, ma, dma_rate = 0.0, 0.0, 0.0
        for name, st in open_.items():
            c = self.canopies[name]
            cds += self._drag_area(c, st, t, rho, speed, z)
            m_i, dm_i = self._added_mass(c, st, t, rho)
            ma += m_i
            dma_rate += dm_i * rho
        k_drag = -0.5 * rho * speed * cds
        k_pay = -0.5 * rho * speed * self.payload_cds
        dma = dma_rate
        if ma:
            # density rate along the path: d rho/dt = (d rho/dz) vz, from the hydrostatic law and dT/dz
            dz = 0.5
            g = dp_dz(z, p, self.dT)
            rho_up = (p + dz * g) / (R_AIR * temperature(z + dz, self.dT))
            rho_dn = (p - dz * g) / (R_AIR * temperature(z - dz, self.dT))
            dma += (ma / rho) * (rho_up - rho_dn) / (2 * dz) * vz
        wn2, we2 = self.wind(z + 1.0)
        dwn, dwe, dwu = (wn2 - wn) * vz, (we2 - we) * vz, (self.w_up(z + 1.0) - wu) * vz
        m = self._mass
        mt = m + ma
        an = ((k_drag + k_pay - dma) * rn + ma * dwn) / mt
        ae = ((k_drag + k_pay - dma) * re_ + ma * dwe) / mt
        au = (-m * self.g + (k_drag + k_pay - dma) * ru + ma * dwu) / mt
        # the pull on the payload: Newton on the payload alone, m a = m g + D_payload + F
        pn, pe, pu = m * an - k_pay * rn, m * ae - k_pay * re_, m * (au + self.g) - k_pay * ru
        return (an, ae, au), math.sqrt(pn * pn + pe * pe + pu * pu), 0.5 * rho * speed * speed, speed

    def _rhs(self, t, s, open_):
        (an, ae, au), _, _, _ = self._loads(t, s, open_)
        return [s[3], s[4], s[5], an, ae, au, dp_dz(s[2], s[6], self.dT) * s[5]]

    # ------------------------------------------------------------------ the sequence
    def _due_time(self, ev, fired):
        if ev.armed_by is not None and ev.armed_by not in fired:
            return None
        if ev.time_s is not None:
            return ev.time_s
        if ev.after is not None and ev.after[0] in fired:
            return fired[ev.after[0]] + ev.after[1]
        return None

    def _past_threshold(self, ev, t, s, fired, open_):
        """A state trigger armed when its switch is already closed fires at once."""
        if ev.armed_by is not None and ev.armed_by not in fired:
            return False
        if ev.qbar_rising_pa is not None:
            return self._loads(t, s, open_)[2] >= ev.qbar_rising_pa
        return ev.altitude_descending_m is not None and s[2] <= ev.altitude_descending_m

    def _state_events(self, fired, open_):
        funcs = []
        for ev in self.events:
            if ev.name in fired or (ev.armed_by is not None and ev.armed_by not in fired):
                continue
            if ev.qbar_rising_pa is not None:
                def f(t, s, ev=ev):
                    return self._loads(t, s, open_)[2] - ev.qbar_rising_pa
                f.direction = 1.0
            elif ev.altitude_descending_m is not None:
                def f(t, s, ev=ev):
                    return s[2] - ev.altitude_descending_m
                f.direction = -1.0
            else:
                continue
            f.terminal = True
            f.event = ev
            funcs.append(f)
        return funcs

    def _fire(self, ev, t, s, open_, fired):
        fired[ev.name] = t
        ma_before = self._total_added_mass(t, s, open_)
        for name in ev.release:
            open_.pop(name, None)
        for name in ev.deploy:
            open_[name] = _Open(0.0, ev.reef.get(name, 1.0), t)
        for name, r in ev.reef.items():
            if name in open_ and name not in ev.deploy:
                st = open_[name]
                open_[name] = _Open(self._current_ratio(name, st, t), r, t, st.t_sep)
        if ev.jettison_kg:
            self._mass -= ev.jettison_kg
            for st in open_.values():
                st.t_sep = t
        ma_after = self._total_added_mass(t, s, open_)
        if ma_after > ma_before:  # an instant opening: (m + m_a-) v_r- = (m + m_a+) v_r+
            wn, we = self.wind(s[2])
            w = np.array([wn, we, self.w_up(s[2])])
            vr = (s[3:6] - w) * (self._mass + ma_before) / (self._mass + ma_after)
            s = s.copy()
            s[3:6] = vr + w
        return s

    def _current_ratio(self, name, st, t):
        k, _ = self.canopies[name].inflation(t - st.t0)
        return st.r0 + (st.r1 - st.r0) * k

    def _total_added_mass(self, t, s, open_):
        rho = s[6] / (R_AIR * temperature(s[2], self.dT))
        return sum(self._added_mass(self.canopies[n], st, t, rho)[0] for n, st in open_.items())

    def _breaks(self, t, open_):
        """Ends of the fills under way (K_I jumps from its gain to 1 there)."""
        out = []
        for name, st in open_.items():
            c = self.canopies[name]
            if c.fill_time > 0 and st.t0 + c.fill_time > t + 1e-9:
                out.append(st.t0 + c.fill_time)
        return out

    def fly(self, t_max=20000.0):
        """Integrate from release to the ground. Returns (list of dense segments, landing time, fired events)."""
        self._mass = self.mass0
        fired: dict[str, float] = {}
        open_: dict[str, _Open] = {}
        s = np.array([0.0, 0.0, self.z0, 0.0, 0.0, -self.v0, pressure_at(self.z0, self.dT)])
        t = 0.0
        segments = []
        for _ in range(200):
            for ev in self.events:  # timers due now, and state triggers armed past their threshold, fire in order
                if ev.name not in fired and (self._past_threshold(ev, t, s, fired, open_) or (
                        self._due_time(ev, fired) is not None and self._due_time(ev, fired) <= t + 1e-12)):
                    s = self._fire(ev, t, s, open_, fired)
            timers = [self._due_time(ev, fired) for ev in self.events if ev.name not in fired]
            nxt = min([x for x in timers if x is not None and x > t] + self._breaks(t, open_) + [t_max])
            ground = lambda tt, ss: ss[2] - self.ground  # noqa: E731
            ground.terminal, ground.direction = True, -1.0
            state_evs = self._state_events(fired, open_)
            snap = {k: _Open(v.r0, v.r1, v.t0, v.t_sep) for k, v in open_.items()}
            mass = self._mass
            sol = solve_ivp(lambda tt, ss: self._rhs(tt, ss, snap), (t, nxt), s, events=[ground] + state_evs,
                            rtol=1e-10, atol=1e-8, dense_output=True, max_step=0.5)
            segments.append((t, sol.t[-1], sol.sol, snap, mass))
            t, s = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.status == 1:
                if sol.t_events[0].size:  # the ground
                    return segments, t, fired
                for f, te in zip(state_evs, sol.t_events[1:]):
                    if te.size:
                        s = self._fire(f.event, t, s, open_, fired)
                        break
            elif t >= t_max - 1e-9:
                return segments, t, fired
        raise RuntimeError("reference: too many segments")

    def channels(self, tf, segments, names):
        """Noise-free channels ``names`` at the times ``tf`` (within the flight)."""
        states = np.empty((7, tf.size))
        seg_of = np.zeros(tf.size, int)
        for i, (t0, t1, sol, _, _) in enumerate(segments):
            # right-continuous: a time on a segment boundary takes the later segment
            sel = (tf >= t0 - 1e-12) & ((tf < t1) | (i == len(segments) - 1))
            if sel.any():
                states[:, sel] = sol(np.clip(tf[sel], t0, t1))
                seg_of[sel] = i
        out = {}
        for name, j in (("north_m", 0), ("east_m", 1), ("altitude_m", 2), ("v_north_mps", 3), ("v_east_mps", 4),
                        ("v_up_mps", 5)):
            out[name] = states[j]
        loads = [n for n in ("force_n", "qbar_pa", "airspeed_mps") if n in names]
        if loads:
            vals = np.empty((3, tf.size))
            for k, t in enumerate(tf):
                _, _, _, snap, mass = segments[seg_of[k]]
                self._mass = mass
                vals[:, k] = self._loads(t, states[:, k], snap)[1:]
            out.update(force_n=vals[0], qbar_pa=vals[1], airspeed_mps=vals[2])
        return {n: out[n] for n in names}


def ar1_noise(rng, n, sigma, phi=0.0):
    """Stationary AR(1) noise of standard deviation ``sigma`` and lag-1 correlation ``phi`` (white for 0)."""
    e = rng.normal(0.0, sigma, size=n)
    if phi <= 0.0 or n == 0:
        return e
    out = np.empty(n)
    out[0] = e[0]
    c = math.sqrt(1.0 - phi * phi)
    for k in range(1, n):
        out[k] = phi * out[k - 1] + c * e[k]
    return out


CHANNELS = ("altitude_m", "v_up_mps", "north_m", "east_m", "force_n", "airspeed_mps", "v_north_mps", "v_east_mps",
            "qbar_pa")


def measure(ref: Reference, times=None, *, sample_dt=1.0, seed=0, noise=None, noise_phi=None, lag=None, bias=None,
            scale=None, t_end=None, channels=CHANNELS):
    """A measured-like record of ``ref``: ``channels`` at ``times`` (default: every ``sample_dt`` s to the landing
    or ``t_end``) with sensor faults (``lag`` {channel: tau s}, first-order; ``bias`` {channel: offset};
    ``scale`` {channel: s}, the reading (1 + s) times the height above the ground) and noise (``noise``
    {channel: sigma}, AR(1) with ``noise_phi`` {channel: lag-1 correlation} per sample, white by default).

    Returns a dict: ``time_s``, the channels, ``_fired`` (event name -> time) and ``_t_land``."""
    segments, t_land, fired = ref.fly()
    times = np.arange(0.0, t_land if t_end is None else t_end, sample_dt) if times is None else np.asarray(times, float)
    times = times[times < t_land]
    channels = list(channels)
    # a lagged channel is filtered on a fine uniform grid (lsim needs equal steps) and read at the samples by
    # linear interpolation (error ~ (grid step / lag)^2), the others read at the samples
    tf = np.arange(0.0, t_land, 0.01) if lag else times
    chans = ref.channels(tf, segments, channels)
    for ch, s in (scale or {}).items():
        chans[ch] = ref.ground + (chans[ch] - ref.ground) * (1.0 + s) if ch == "altitude_m" else chans[ch] * (1.0 + s)
    for ch, tau in (lag or {}).items():
        _, chans[ch], _ = lsim(([1.0], [tau, 1.0]), chans[ch], tf, X0=[chans[ch][0] * tau])
    rng = np.random.default_rng(seed)
    out = {"time_s": times}
    for ch in channels:
        v = np.interp(times, tf, chans[ch]) + (bias or {}).get(ch, 0.0)
        out[ch] = v + ar1_noise(rng, times.size, (noise or {}).get(ch, 0.0), (noise_phi or {}).get(ch, 0.0))
    out["_fired"] = fired
    out["_t_land"] = t_land
    return out


def truth_flight(*, mass=100.0, cds=20.0, z0=3000.0, v0_down=10.0, dT=0.0, wind=None, added_mass_k=0.0,
                 canopy_area=25.0, times=None, seed=0, noise=None, lag=None, bias=None, sample_dt=1.0,
                 g_scale=1.0, cd_re_slope=0.0, cd_factor=None, t_end=None, w_up=None):
    """Measured-like record of a vertical release under one canopy that opens at once at release.

    Parameters
    ----------
    wind : callable z -> (north, east) m/s, or None.
    added_mass_k : coefficient on rho * (2/3) pi R_p^3 with R_p = 0.65 sqrt(area/pi).
    noise : {channel: sigma}; lag : {channel: tau_s}; bias : {channel: offset}.
    g_scale : gravity of the flown world relative to 9.80665 m/s2 (the atmosphere keeps G0).
    cd_re_slope : drag area times 1 + k ln(Re / 1e5), Re on the nominal diameter sqrt(4 area / pi).
    cd_factor : (variable, f): drag area times f(x), x the Mach number, the dynamic pressure in Pa or the
        altitude in m of the air-relative flow (variable "mach", "qbar", "altitude").
    t_end : last sample time, s (default: the landing).
    w_up : callable z -> vertical air motion (m/s, up positive), or None (still air vertically).

    Returns
    -------
    dict of numpy arrays: time_s and the channels altitude_m, v_up_mps, north_m, east_m, force_n,
    airspeed_mps (and v_north_mps, v_east_mps, qbar_pa).
    """
    canopy = Canopy("main", cds, canopy_area, added_mass_k=added_mass_k, re_slope=cd_re_slope, factor=cd_factor)
    ref = Reference(mass=mass, canopies=[canopy], events=[Event("open", time_s=0.0, deploy=["main"])], z0=z0,
                    v0_down=v0_down, dT=dT, wind=wind, w_up=w_up, g_scale=g_scale)
    out = measure(ref, times, sample_dt=sample_dt, t_end=t_end, seed=seed, noise=noise, lag=lag, bias=bias,
                  channels=CHANNELS[:6])
    out.pop("_fired")
    out.pop("_t_land")
    return out


def scenario(*, z0=3000.0, v0_down=10.0, cd=0.8, area=25.0, mass=100.0):
    """The 6-DOF scenario a user would write for that drop: no wind, standard day, no apparent mass.

    The pitch inertia includes the canopy and lines 5 m from the centre of mass (~5 kg), as a rigid
    parachute-payload body must."""
    return {
        "name": "synthetic-drop",
        "environment": {"ground_altitude_m": 0.0, "atmosphere": {"model": "us76"}, "wind": {"model": "none"},
                        "gravity": {"model": "constant"}},
        "vehicle": {"mass_kg": mass, "inertia_kgm2": [10.0, 150.0, 150.0], "reference_area_m2": 0.01, "cd": 0.0},
        "release": {"altitude_m": z0, "speed_mps": v0_down, "flight_path_deg": -90.0, "heading_deg": 0.0,
                    "attitude": {"pitch_deg": -90.0, "yaw_deg": 0.0}},
        "parachutes": [{"name": "main", "cd": cd, "area_m2": area, "offset_m": 5.0, "inflation": {"model": "instant"},
                        "apparent_mass": {"model": "none"}}],
        "sequence": [{"name": "open", "when": {"time_s": 0.0}, "deploy": ["main"]}],
    }


# ----------------------------------------------------------------------------- the paper's staged drop
PAPER_MASS_KG = 5500.0
PAPER_CANOPIES = {  # name: (cd, area m2, fill time s, gain, exponent); Cao & Wei 2020 and scenarios/paper_airdrop.yaml
    "guide": (0.6, 6.0, 0.0, 1.0, 1.0),
    "test": (0.7616, 170.0, 1.2, 1.191, 4.393),
    "main": (0.8, 1150.0, 3.0, 1.0, 2.0),
}
PAPER_UNLOADING = (0.747, 1.093)
PAPER_PAYLOAD_CD, PAPER_REF_AREA = 0.35, 0.785


def paper_events():
    """The paper's sequence (its Figure 2) as reference events."""
    return [Event("guide_deploy", time_s=0.5, deploy=["guide"]),
            Event("test_eject", qbar_rising_pa=750.0, armed_by="guide_deploy", release=["guide"], deploy=["test"]),
            Event("separation", after=("test_eject", 10.0), jettison_kg=1000.0),
            Event("main_deploy", after=("separation", 8.0), release=["test"], deploy=["main"], reef={"main": 0.12}),
            Event("main_disreef", after=("main_deploy", 8.0), reef={"main": 1.0})]


def paper_reference(*, z0=3350.0, v0_down=30.0, mass=PAPER_MASS_KG, canopy_changes=None, **day):
    """The paper's staged drop released vertically: guide, test (power-law fill, unloading after the
    separation) and the reefed main. ``canopy_changes`` {name: {Canopy field: value}} hides effects
    in one canopy; ``day`` goes to :class:`Reference` (dT, wind, w_up)."""
    canopies = []
    for name, (cd, area, fill, gain, expo) in PAPER_CANOPIES.items():
        c = Canopy(name, cd * area, area, fill, gain, expo, unloading=PAPER_UNLOADING)
        for k, v in ((canopy_changes or {}).get(name) or {}).items():
            setattr(c, k, v)
        canopies.append(c)
    return Reference(mass=mass, canopies=canopies, events=paper_events(), z0=z0, v0_down=v0_down,
                     payload_cds=PAPER_PAYLOAD_CD * PAPER_REF_AREA, **day)


def paper_scenario(*, z0=3350.0, v0_down=30.0, mass=PAPER_MASS_KG):
    """The 6-DOF scenario of the paper's drop released vertically, as a user would write it for the
    reference: still air, standard day, no apparent mass, a constant payload drag coefficient."""
    chutes = []
    for name, (cd, area, fill, gain, expo) in PAPER_CANOPIES.items():
        infl = {"model": "instant"} if fill <= 0 else {"model": "power", "fill_time_s": fill, "gain": gain,
                                                       "exponent": expo}
        chute = {"name": name, "cd": cd, "area_m2": area, "offset_m": {"guide": 12.0, "test": 30.0, "main": 45.0}[name],
                 "inflation": infl, "apparent_mass": {"model": "none"}}
        if name == "test":
            chute["unloading"] = {"initial_ratio": PAPER_UNLOADING[0], "recovery_time_s": PAPER_UNLOADING[1]}
        chutes.append(chute)
    return {
        "name": "paper-drop-vertical",
        "environment": {"ground_altitude_m": 0.0, "atmosphere": {"model": "us76"}, "wind": {"model": "none"},
                        "gravity": {"model": "constant"}},
        "vehicle": {"mass_kg": mass, "inertia_kgm2": [700.0, 16000.0, 16000.0], "reference_area_m2": PAPER_REF_AREA,
                    "cd": PAPER_PAYLOAD_CD},
        "release": {"altitude_m": z0, "speed_mps": v0_down, "flight_path_deg": -90.0, "heading_deg": 0.0,
                    "attitude": {"pitch_deg": -90.0, "yaw_deg": 0.0}},
        "parachutes": chutes,
        "sequence": [
            {"name": "guide_deploy", "when": {"time_s": 0.5}, "deploy": ["guide"]},
            {"name": "test_eject", "when": {"dynamic_pressure_pa": 750.0, "direction": "rising", "armed_by": "guide_deploy"},
             "release": ["guide"], "deploy": ["test"]},
            {"name": "separation", "when": {"after": {"event": "test_eject", "delay_s": 10.0}}, "jettison_kg": 1000.0},
            {"name": "main_deploy", "when": {"after": {"event": "separation", "delay_s": 8.0}}, "release": ["test"],
             "deploy": ["main"], "reef": {"main": 0.12}},
            {"name": "main_disreef", "when": {"after": {"event": "main_deploy", "delay_s": 8.0}}, "reef": {"main": 1.0}},
        ],
    }
