"""Scenario format: the pydantic v2 models of a scenario file.

A scenario is data: the environment, the vehicle, the release state, the parachutes and the event
sequence. Every numeric value is addressed by a dotted path (``parachutes.main.cd``,
``sequence.test_eject.when.dynamic_pressure_pa``, ``vehicle.inertia_kgm2.1``); list items with a
``name`` are addressed by that name. The same paths name parameters in ``--set``, dispersions and
identification.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import Field, PrivateAttr, model_validator

from .base import NonNegFloat, PathError, PositiveFloat, Strict, unknown_key_message  # noqa: F401  (re-exported)
from .sections import AsWritten, Correlation, DispersionEntry, Identification, KeepRaw


# ----------------------------------------------------------------------------- environment
class US76(Strict):
    """US76 shifted by ``temperature_offset_k``; dry unless ``relative_humidity_pct`` (over water, the
    same at every altitude) adds the vapour term of the density."""

    model: Literal["us76"] = "us76"
    temperature_offset_k: float = 0.0
    density_scale: PositiveFloat = 1.0
    relative_humidity_pct: Annotated[float, Field(ge=0.0, le=100.0)] = 0.0


class AtmosphereTable(Strict):
    """Sounding table (altitude_m, pressure_pa, temperature_k and optionally one humidity column:
    vapour_pressure_pa, relative_humidity_pct or dewpoint_k); ``humidity_scale`` multiplies its
    vapour pressure (0: dry air)."""

    model: Literal["table"]
    file: str
    density_scale: PositiveFloat = 1.0
    humidity_scale: NonNegFloat = 1.0


class _Wind(Strict):
    """Every wind model can add a linear shear along ``from_deg``: (m/s) per km above the ground, and a
    mean vertical air motion (up positive): ``vertical_mps`` (constant) or ``up_mps`` at the altitudes
    ``up_altitudes_m`` (up to 12 nodes, linear between, constant beyond; on the ``profile`` model they
    default to its ``altitudes_m``)."""

    shear_mps_per_km: float = 0.0
    from_deg: float = 0.0
    vertical_mps: float = 0.0
    up_mps: Annotated[list[float], Field(min_length=1, max_length=12)] | None = None
    up_altitudes_m: Annotated[list[float], Field(min_length=1, max_length=12)] | None = None

    @model_validator(mode="after")
    def _vertical(self):
        if self.up_mps is None:
            if self.up_altitudes_m is not None:
                raise ValueError("up_altitudes_m needs up_mps (the vertical wind at those altitudes)")
            return self
        if self.vertical_mps != 0.0:
            raise ValueError("give either vertical_mps (a constant) or up_mps (a profile), not both")
        alts = self.up_altitudes_m if self.up_altitudes_m is not None else getattr(self, "altitudes_m", None)
        if alts is None:
            raise ValueError("up_mps needs up_altitudes_m (the altitudes of its nodes)")
        if len(alts) != len(self.up_mps):
            raise ValueError(f"up_mps must have one value per altitude ({len(alts)})")
        if any(b <= a for a, b in zip(alts, alts[1:])):
            raise ValueError("up_altitudes_m must be strictly increasing")
        return self

    def vertical_nodes(self) -> tuple[list[float], list[float]]:
        """(altitudes m, up-positive vertical wind m/s) of the vertical air motion; empty: none."""
        if self.up_mps is not None:
            alts = self.up_altitudes_m if self.up_altitudes_m is not None else self.altitudes_m
            return list(alts), list(self.up_mps)
        if self.vertical_mps != 0.0:
            return [0.0], [self.vertical_mps]
        return [], []


class NoWind(_Wind):
    model: Literal["none"] = "none"


class ConstantWind(_Wind):
    model: Literal["constant"]
    speed_mps: NonNegFloat
    from_deg: float


class TableWind(_Wind):
    """Table of (altitude_m, east_mps, north_mps) rows, times ``scale``."""

    model: Literal["table"]
    file: str
    scale: float = 1.0


class _ProfileLaw(_Wind):
    speed_mps: NonNegFloat
    from_deg: float
    reference_height_m: PositiveFloat = 10.0


class PowerLawWind(_ProfileLaw):
    model: Literal["power_law"]
    exponent: NonNegFloat = 1.0 / 7.0


class LogWind(_ProfileLaw):
    model: Literal["log"]
    roughness_m: PositiveFloat = 0.03


class ProfileWind(_Wind):
    """Inline wind profile: east/north components at up to 12 altitudes (linear between, constant beyond)."""

    model: Literal["profile"]
    altitudes_m: Annotated[list[float], Field(min_length=1, max_length=12)]
    east_mps: Annotated[list[float], Field(min_length=1, max_length=12)]
    north_mps: Annotated[list[float], Field(min_length=1, max_length=12)]

    @model_validator(mode="after")
    def _nodes(self):
        n = len(self.altitudes_m)
        if len(self.east_mps) != n or len(self.north_mps) != n:
            raise ValueError(f"altitudes_m, east_mps and north_mps must have the same length ({n})")
        if any(b <= a for a, b in zip(self.altitudes_m, self.altitudes_m[1:])):
            raise ValueError("altitudes_m must be strictly increasing")
        return self


Wind = Annotated[Union[NoWind, ConstantWind, TableWind, PowerLawWind, LogWind, ProfileWind], Field(discriminator="model")]
Atmosphere = Annotated[Union[US76, AtmosphereTable], Field(discriminator="model")]


class Turbulence(Strict):
    """Dryden gusts (MIL-F-8785C) as a frozen field crossed at ``crossing_speed_mps``."""

    model: Literal["dryden"] = "dryden"
    sigma_mps: NonNegFloat = 1.0
    length_scale_m: PositiveFloat = 300.0
    crossing_speed_mps: PositiveFloat = 10.0
    seed: int = 0
    scale: NonNegFloat = 1.0


class Gravity(Strict):
    model: Literal["inverse_square", "constant"] = "inverse_square"
    g0_mps2: NonNegFloat = 9.80665


class Ground(Strict):
    """Ground from a digital elevation model (docs/terrain.md): ``dem`` (GeoTIFF, needs the ``terrain``
    extra, or netCDF; relative to the scenario) on a regular latitude/longitude grid, ``datum`` its
    vertical datum: ``egm96`` (SRTM, NASADEM), ``egm2008`` (Copernicus GLO-30) or ``ellipsoid``
    (WGS-84; converted with ``geoid_grid``, a raster of the geoid undulation N in m, or the constant
    ``geoid_undulation_m``, or ``release.geoid_height_m``). Outside the DEM the ground is the flat
    ``environment.ground_altitude_m``, and the summary says so."""

    dem: str
    datum: Literal["egm96", "egm2008", "ellipsoid"]
    geoid_grid: str | None = None
    geoid_undulation_m: Annotated[float, Field(ge=-120, le=100)] | None = None

    @model_validator(mode="after")
    def _geoid(self):
        if self.datum != "ellipsoid" and (self.geoid_grid is not None or self.geoid_undulation_m is not None):
            raise ValueError(f"geoid_grid and geoid_undulation_m convert an ellipsoidal DEM (datum: ellipsoid); "
                             f"a {self.datum} DEM is already above mean sea level")
        if self.geoid_grid is not None and self.geoid_undulation_m is not None:
            raise ValueError("give geoid_grid or geoid_undulation_m, not both")
        return self


class Environment(Strict):
    ground_altitude_m: float = 0.0  # flat ground above mean sea level, m (with ground.dem: outside the DEM)
    ground: Ground | None = None
    atmosphere: Atmosphere = Field(default_factory=US76)
    wind: Wind = Field(default_factory=NoWind)
    turbulence: Turbulence | None = None
    gravity: Gravity = Field(default_factory=Gravity)


# ----------------------------------------------------------------------------- vehicle
class AeroTable(Strict):
    """CFD-style payload table: CA, CN, CM (about the CM) on a Mach x total-alpha grid, or a CSV file
    with columns mach, alpha_deg, ca, cn, cm."""

    file: str | None = None
    mach: list[float] | None = None
    alpha_deg: list[float] | None = None
    ca: list[list[float]] | None = None
    cn: list[list[float]] | None = None
    cm: list[list[float]] | None = None

    @model_validator(mode="after")
    def _complete(self):
        inline = [self.mach, self.alpha_deg, self.ca, self.cn, self.cm]
        if self.file is None and any(v is None for v in inline):
            raise ValueError("give either file (CSV: mach, alpha_deg, ca, cn, cm) or all of mach, alpha_deg, ca, cn, cm")
        if self.file is None:
            nm, na = len(self.mach), len(self.alpha_deg)
            for key in ("ca", "cn", "cm"):
                grid = getattr(self, key)
                if len(grid) != nm or any(len(r) != na for r in grid):
                    raise ValueError(f"{key} must be {nm} rows (mach) of {na} values (alpha_deg)")
            for key in ("mach", "alpha_deg"):
                ax = getattr(self, key)
                if any(b <= a for a, b in zip(ax, ax[1:])):
                    raise ValueError(f"{key} must be strictly increasing")
        return self


class Pitot(Strict):
    """The pitot probe the ``dynamic_pressure_pa`` triggers read (core/pitot.py). ``position_m``: on the
    body, body axes (x toward the nose, y right, z down) from the centre of mass at release; the probe
    reads q_p R(alpha_p) with q_p and alpha_p from its own air-relative velocity V_r + Omega x r_p.
    ``recovery``: ``cos2`` (R = cos^2 alpha_p, i.e. 1/2 rho u_p^2; the default),
    ``flat_then_cos2`` (R = 1 up to ``alpha0_deg``, then cos^2 of the remaining angle stretched to
    90 deg) or ``table`` (``alpha_deg`` / ``ratio`` nodes, linear, constant beyond the ends)."""

    position_m: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    recovery: Literal["cos2", "flat_then_cos2", "table"] = "cos2"
    alpha0_deg: Annotated[float, Field(ge=0, lt=90)] = 20.0
    alpha_deg: Annotated[list[Annotated[float, Field(ge=0, le=180)]], Field(min_length=1, max_length=12)] | None = None
    ratio: Annotated[list[Annotated[float, Field(ge=0, le=1.5)]], Field(min_length=1, max_length=12)] | None = None

    @model_validator(mode="after")
    def _table(self):
        given = self.alpha_deg is not None or self.ratio is not None
        if self.recovery == "table":
            if self.alpha_deg is None or self.ratio is None:
                raise ValueError("recovery: table needs alpha_deg and ratio (up to 12 nodes each)")
            if len(self.alpha_deg) != len(self.ratio):
                raise ValueError(f"alpha_deg and ratio must have the same length ({len(self.alpha_deg)} vs {len(self.ratio)})")
            if any(b <= a for a, b in zip(self.alpha_deg, self.alpha_deg[1:])):
                raise ValueError("alpha_deg must be strictly increasing")
        elif given:
            raise ValueError(f"alpha_deg and ratio belong to recovery: table (recovery is {self.recovery})")
        return self


class Vehicle(Strict):
    mass_kg: PositiveFloat
    inertia_kgm2: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
    reference_area_m2: PositiveFloat
    cd: NonNegFloat = 0.0
    reference_length_m: PositiveFloat = 1.0
    cmq: float = 0.0
    aero: AeroTable | None = None
    pitot: Pitot = Field(default_factory=Pitot)


class Attitude(Strict):
    pitch_deg: float
    yaw_deg: float
    roll_deg: float = 0.0


class Release(Strict):
    altitude_m: float
    speed_mps: NonNegFloat
    flight_path_deg: Annotated[float, Field(ge=-90, le=90)] = -90.0
    heading_deg: float = 0.0
    latitude_deg: Annotated[float, Field(ge=-90, le=90)] | None = None
    longitude_deg: Annotated[float, Field(ge=-180, le=360)] | None = None
    # geoid height N above the WGS-84 ellipsoid at the release point (e.g. EGM2008), m: outputs give
    # height_ellipsoid_m = altitude_m + N; without it N = 0 is taken and the summaries say so
    geoid_height_m: Annotated[float, Field(ge=-120, le=100)] | None = None
    attitude: Attitude | None = None
    rates_dps: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(default_factory=lambda: [0.0, 0.0, 0.0])


# ----------------------------------------------------------------------------- parachutes
class InstantInflation(Strict):
    model: Literal["instant"] = "instant"


class PowerInflation(Strict):
    """Cao & Wei eq. (6): K_I = gain * ((t - t_LS) / fill_time_s) ** exponent, then 1."""

    model: Literal["power"]
    fill_time_s: PositiveFloat
    gain: PositiveFloat = 1.0
    exponent: PositiveFloat = 1.0


class Overshoot(Strict):
    """Drag area exceeding its steady value during filling: K peaks at ``peak_factor`` at ``peak_at`` of the
    fill time, then falls to 1 by a half-cosine at full inflation."""

    peak_factor: Annotated[float, Field(ge=1.0, le=5.0)] = 1.0
    peak_at: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0


class FillingDistanceInflation(Strict):
    """Constant filling distance (Knacke 1992, ch. 5): fill time t_f = n D0 / v_ls, v_ls the airspeed at line
    stretch and D0 = sqrt(4 S0 / pi); K = peak (tau / tau_p)^exponent, tau = (t - t_LS) / t_f."""

    model: Literal["filling_distance"]
    fill_constant_n: PositiveFloat
    exponent: PositiveFloat = 1.0
    overshoot: Overshoot = Field(default_factory=Overshoot)


Inflation = Annotated[Union[InstantInflation, PowerInflation, FillingDistanceInflation], Field(discriminator="model")]


class Unloading(Strict):
    """Cao & Wei eq. (8): K_off = 1 - (1 - initial_ratio) exp(-(t - t_sep) / recovery_time_s)."""

    initial_ratio: Annotated[float, Field(gt=0, le=2)] = 1.0
    recovery_time_s: PositiveFloat = 1.0


class ApparentMass(Strict):
    """Canopy apparent mass: ``canopy`` (from geometry and local density), ``none``, or ``fixed``."""

    model: Literal["canopy", "none", "fixed"] = "canopy"
    k11: NonNegFloat = 1.0
    k33: NonNegFloat = 0.5
    k66: NonNegFloat = 0.1
    projected_diameter_ratio: PositiveFloat = 0.65
    alpha11_kg: NonNegFloat = 0.0
    alpha33_kg: NonNegFloat = 0.0
    alpha66_kgm2: NonNegFloat = 0.0
    alpha26_kgm: float = 0.0
    # Froude-Krylov force rho V_enclosed DW/Dt of the air's own acceleration on the enclosed volume
    # (off by default); the volume defaults to the hemisphere of the projected radius, 2/3 pi R_p^3
    froude_krylov: bool = False
    enclosed_volume_m3: PositiveFloat | None = None

    @model_validator(mode="before")
    @classmethod
    def _fixed_by_keys(cls, data):
        if isinstance(data, dict) and "model" not in data and any(k.startswith("alpha") for k in data):
            data = {**data, "model": "fixed"}
        return data


MAX_CD_KNOTS = 6  # core.layout.N_CD_KNOTS


class DragSpline(Strict):
    """cd times a free smooth function of one flow variable: the monotone cubic through ``factors`` at
    ``knots`` (core/dragspline.py), constant beyond the end knots, kept >= 0.1. Knots in the variable's
    units: altitude m, Reynolds number on the nominal diameter (interpolated in ln Re), Mach number,
    dynamic pressure ``qbar`` Pa."""

    variable: Literal["altitude", "reynolds", "mach", "qbar"]
    knots: Annotated[list[float], Field(min_length=1, max_length=MAX_CD_KNOTS)]
    factors: Annotated[list[PositiveFloat], Field(min_length=1, max_length=MAX_CD_KNOTS)]

    @model_validator(mode="after")
    def _knots(self):
        if len(self.factors) != len(self.knots):
            raise ValueError(f"knots and factors must have the same length (got {len(self.knots)} knots, "
                             f"{len(self.factors)} factors)")
        if any(b <= a for a, b in zip(self.knots, self.knots[1:])):
            raise ValueError("knots must be strictly increasing")
        if self.variable == "reynolds" and self.knots[0] <= 0.0:
            raise ValueError("Reynolds-number knots must be positive")
        return self


class DragLaw(Strict):
    """Optional drag-coefficient variation with the flow: cd * (1 + qbar_slope_per_kpa qbar/1 kPa)
    (1 + mach2 M^2) (1 + reynolds_slope ln(Re/1e5)); Re on the nominal diameter (with a Reynolds
    term, cd is the value at Re = 1e5); times the factor of ``spline`` when given."""

    qbar_slope_per_kpa: float = 0.0
    mach2: float = 0.0
    reynolds_slope: float = 0.0
    spline: DragSpline | None = None


class RigidRiser(Strict):
    """The paper's model: the canopy is part of the rigid body, ``offset_m`` behind its centre of mass."""

    model: Literal["rigid"] = "rigid"


class ElasticRiser(Strict):
    """The canopy as its own point mass on lines that are slack until line stretch, then a spring-damper.

    Stiffness: ``stiffness_n_per_m``, or ``ea_n`` (k = EA / L0), or ``rated_load_n`` with
    ``strain_at_rated`` (k = F / (strain L0)). Deployment: the pack leaves the attachment point at
    ``ejection_speed_mps`` backwards along the payload axis, or, with ``deployment_time_s``, at L0 / t_dep
    (the bag strips the lines in that time if nothing else acts); ``pack_drag_area_m2`` drags it back."""

    model: Literal["elastic"]
    canopy_mass_kg: PositiveFloat
    length_m: PositiveFloat | None = None  # unstretched riser + lines; default offset_m - attach_offset_m
    attach_offset_m: NonNegFloat = 0.0
    stiffness_n_per_m: PositiveFloat | None = None
    ea_n: PositiveFloat | None = None
    rated_load_n: PositiveFloat | None = None
    strain_at_rated: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    damping_ratio: NonNegFloat = 0.1
    ejection_speed_mps: NonNegFloat | None = None
    deployment_time_s: PositiveFloat | None = None
    pack_drag_area_m2: NonNegFloat = 0.0

    @model_validator(mode="after")
    def _one_stiffness(self):
        given = [self.stiffness_n_per_m is not None, self.ea_n is not None,
                 self.rated_load_n is not None or self.strain_at_rated is not None]
        if sum(given) != 1:
            raise ValueError("give exactly one of stiffness_n_per_m, ea_n, or rated_load_n with strain_at_rated")
        if given[2] and (self.rated_load_n is None or self.strain_at_rated is None):
            raise ValueError("rated_load_n and strain_at_rated go together")
        if self.ejection_speed_mps is not None and self.deployment_time_s is not None:
            raise ValueError("give ejection_speed_mps or deployment_time_s, not both")
        return self


Riser = Annotated[Union[RigidRiser, ElasticRiser], Field(discriminator="model")]


class Parachute(Strict):
    name: str
    cd: PositiveFloat
    area_m2: PositiveFloat
    offset_m: NonNegFloat = 0.0
    inflation: Inflation = Field(default_factory=InstantInflation)
    unloading: Unloading = Field(default_factory=Unloading)
    apparent_mass: ApparentMass = Field(default_factory=ApparentMass)
    drag_law: DragLaw = Field(default_factory=DragLaw)
    riser: Riser = Field(default_factory=RigidRiser)


# ----------------------------------------------------------------------------- sequence
class After(Strict):
    event: str
    delay_s: NonNegFloat = 0.0


class When(Strict):
    time_s: NonNegFloat | None = None
    altitude_m: float | None = None
    dynamic_pressure_pa: PositiveFloat | None = None
    after: After | None = None
    direction: Literal["any", "rising", "falling"] = "any"
    armed_by: str | None = None

    @model_validator(mode="after")
    def _one_trigger(self):
        given = [k for k in ("time_s", "altitude_m", "dynamic_pressure_pa", "after") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one trigger: time_s, altitude_m (descending through), dynamic_pressure_pa "
                f"(pitot reading) or after: {{event, delay_s}}; got {given or 'none'}"
            )
        return self


class Separation(Strict):
    """Mass properties of the body that remains after a separation: its mass, its inertia about its
    own centre of mass, and the shift of that centre of mass along the body x axis (toward the nose
    positive). The state moves to the new centre of mass (velocity V + Omega x dr); canopy offsets and
    the pitot position stay fixed on the body, measured from the centre of mass at release."""

    mass_kg: PositiveFloat
    inertia_kgm2: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
    cm_shift_m: float = 0.0


class Event(Strict):
    name: str
    when: When
    deploy: list[str] = Field(default_factory=list)
    release: list[str] = Field(default_factory=list)
    jettison_kg: NonNegFloat = 0.0
    reef: dict[str, Annotated[float, Field(gt=0, le=1)]] = Field(default_factory=dict)
    separation: Separation | None = None

    @model_validator(mode="after")
    def _one_mass_law(self):
        if self.separation is not None and self.jettison_kg > 0.0:
            raise ValueError("give either jettison_kg (the inertia scales with the mass) or separation: "
                             "{mass_kg, inertia_kgm2, cm_shift_m}, not both")
        return self


class Solver(Strict):
    """Integration settings. ``method``: ``auto`` (Dormand-Prince 5(4), switching to the L-stable
    Rosenbrock-W method ROS34PW2 where the flight is stiff), ``explicit`` or ``rosenbrock`` (ROS34PW2
    throughout: a long steady descent, e.g. a balloon payload under its canopy, at about half the cost)."""

    method: Literal["auto", "explicit", "rosenbrock"] = "auto"
    rtol: Annotated[float, Field(gt=0, lt=0.1)] = 1e-6
    atol: PositiveFloat = 1e-6
    max_steps: Annotated[int, Field(gt=0)] = 200_000
    max_time_s: PositiveFloat = 36_000.0
    max_step_s: PositiveFloat = 2.0
    initial_step_s: PositiveFloat = 1e-3
    event_tol_s: Annotated[float, Field(gt=0, le=1e-3)] = 1e-6
    max_rate_rad_s: PositiveFloat = 200.0
    max_speed_mps: PositiveFloat = 5000.0


class Output(Strict):
    """What ``simulate`` writes to trajectory.parquet: a row every ``dt_s`` seconds from release, plus a
    row at every event, at each stage's peak pull, at the flight's peak pull and qbar and at the landing
    (their ``mark`` column says which), so the table holds the loads the summary states at any ``dt_s``."""

    dt_s: PositiveFloat = Field(0.1, description="Interval of the trajectory's regular rows, s (event, peak and "
                                "landing rows are added to them).")


class Sensor(Strict):
    """How an instrument reads a channel: a first-order lag and a constant offset (used by diagnose and
    identify when comparing with measurements; trajectory.parquet stays the true state)."""

    lag_s: NonNegFloat = 0.0
    bias: float = 0.0
    # height reference: the reading is ground + (1 + scale) (true height - ground), as a barometric
    # altimeter reads on a non-standard day against a GPS (geometric) height
    scale: float = 0.0


class Scenario(Strict):
    name: str = "scenario"
    description: str | None = None
    environment: Environment = Field(default_factory=Environment)
    vehicle: Vehicle
    release: Release
    parachutes: list[Parachute] = Field(default_factory=list)
    sequence: list[Event] = Field(default_factory=list)
    solver: Solver = Field(default_factory=Solver)
    output: Output = Field(default_factory=Output)
    sensors: dict[str, Sensor] | None = None
    dispersions: Annotated[dict[str, DispersionEntry] | None, KeepRaw, AsWritten] = None
    correlations: Annotated[list[Correlation] | None, KeepRaw, AsWritten] = None
    identification: Annotated[Identification | None, KeepRaw, AsWritten] = None
    placeholders: list[str] | None = Field(None, description=(
        "Dotted paths of values nobody measured or gave (written by `airdrop import` where the source is "
        "silent); `airdrop validate` warns about each (exit 2 with --strict). Remove a path once its value is real."))
    _source: Any = PrivateAttr(default=None)  # yaml12.Source of the file it was loaded from


    @model_validator(mode="after")
    def _references(self):
        from ..core.layout import TRAJ_COLUMNS

        for ch in self.sensors or {}:
            if ch not in TRAJ_COLUMNS or ch in ("time_s", "stage"):
                raise PathError(("sensors", ch), f"not a trajectory channel (allowed: {', '.join(TRAJ_COLUMNS[1:-1])})")
        if self.environment.ground is not None and (self.release.latitude_deg is None or self.release.longitude_deg is None):
            raise PathError(("environment", "ground", "dem"), "a DEM needs release.latitude_deg and "
                            "release.longitude_deg: where the release point lies on it")
        if self.release.altitude_m <= self.environment.ground_altitude_m:
            raise PathError(("release", "altitude_m"), f"{self.release.altitude_m:g} m must be above "
                            f"environment.ground_altitude_m ({self.environment.ground_altitude_m:g} m): both are "
                            "heights above sea level, and the flight ends at the ground")
        names = [c.name for c in self.parachutes]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise PathError(("parachutes", i, "name"), f"duplicate parachute name '{n}'")
        events = [e.name for e in self.sequence]
        for i, n in enumerate(events):
            if n in events[:i]:
                raise PathError(("sequence", i, "name"), f"duplicate event name '{n}'")
        for i, e in enumerate(self.sequence):
            for key in ("deploy", "release"):
                for j, n in enumerate(getattr(e, key)):
                    if n not in names:
                        raise PathError(("sequence", i, key, j), f"unknown parachute '{n}' (known: {', '.join(names) or 'none'})")
            for n in e.reef:
                if n not in names:
                    raise PathError(("sequence", i, "reef", n), f"unknown parachute '{n}' (known: {', '.join(names) or 'none'})")
            for ref, what in ((e.when.after.event if e.when.after else None, ("after", "event")), (e.when.armed_by, ("armed_by",))):
                if ref is not None and ref not in events:
                    raise PathError(("sequence", i, "when", *what), f"unknown event '{ref}' (known: {', '.join(events)})")
                if ref == e.name:
                    raise PathError(("sequence", i, "when", *what), "an event cannot wait for itself")
        # cycles through after/armed_by
        deps = {e.name: {d for d in ((e.when.after.event if e.when.after else None), e.when.armed_by) if d} for e in self.sequence}
        state: dict[str, int] = {}

        def visit(n, path):
            if state.get(n) == 1:
                cyc = path[path.index(n):] + [n]
                raise PathError(("sequence", events.index(n), "when"), f"events wait for each other in a cycle: {' -> '.join(cyc)}")
            if state.get(n) == 2:
                return
            state[n] = 1
            for d in deps[n]:
                visit(d, path + [n])
            state[n] = 2

        for n in deps:
            visit(n, [])
        return self
