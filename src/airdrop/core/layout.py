"""Every index of the compiled core in one place: the slot table.

- The flat parameter vector ``par`` that the kernels read. The thin layer
  (`airdrop.scenario.compile`) fills it from a scenario and keeps a map from dotted scenario paths
  (``parachutes.main.cd``) to indices, so Monte Carlo and identification change a parameter by
  writing one float. Blocks: globals (``G_*``), then one block per parachute (``C_*``, starting at
  :func:`chute_base`), then one block per event (``E_*``, starting at :func:`event_base`).
- The 13-value state vector (``Y_*``), the diagnostics ``rhs`` writes (``A_*``), the runtime canopy
  state (``CS_*``), the event structure and runtime event state (``EI_*`` / ``ES_*``), the event
  record (``R_*``), the summary vector (``S_*``), the trajectory row (``T_*``, derived from
  ``TRAJ_COLUMNS``) and the solver options (``O_*``).
- The atmosphere state ``atm`` (``ATM_*``: US76 layer bases or a sounding table's columns) and the
  flight model the right-hand side reads (:class:`FlightModel`, a named tuple of the arrays above).

See docs/model.md for the frames and equations behind the state vector.
"""

from collections import namedtuple

from numba import njit

# --- state vector (JSBSim's eU/eV/eW style) -------------------------------------------------
# position of the centre of mass C in the local north-east-down frame, m
Y_NORTH = 0
Y_EAST = 1
Y_DOWN = 2
# velocity of C in body axes (x forward along the system axis, y right, z down), m/s
Y_U = 3
Y_V = 4
Y_W = 5
# body rates about x, y, z (roll, pitch, yaw rate), rad/s
Y_P = 6
Y_Q = 7
Y_R = 8
# attitude quaternion body -> NED, scalar first
Y_Q0 = 9
Y_Q1 = 10
Y_Q2 = 11
Y_Q3 = 12
N_STATE = 13

# --- global block --------------------------------------------------------------------------
G_GROUND_ALT = 0  # ground altitude, m
G_GRAVITY = 1  # standard gravity at sea level, m/s2
G_TEMP_OFFSET = 2  # US76 temperature offset, K
G_WIND_SPEED = 3  # reference wind speed, m/s
G_WIND_FROM = 4  # direction the wind blows from, deg clockwise from north
G_WIND_REF_ALT = 5  # reference height above ground for power/log profiles, m
G_WIND_EXPONENT = 6  # power-law exponent, -
G_WIND_ROUGHNESS = 7  # log-law roughness length, m
G_WIND_SCALE = 8  # multiplier on table winds, -
G_MASS = 9  # total mass at release, kg
G_IXX = 10  # inertia about the centre of mass, kg m2
G_IYY = 11
G_IZZ = 12
G_REF_AREA = 13  # payload reference area, m2
G_CD = 14  # payload drag coefficient (used when no aero table), -
G_REF_LENGTH = 15  # payload reference length for moments, m
G_CMQ = 16  # payload pitch/yaw damping derivative Cmq, per rad (q L / 2V)
G_REL_ALT = 17  # release altitude, m
G_REL_SPEED = 18  # release speed (ground-relative), m/s
G_REL_FPA = 19  # release flight-path angle above the horizon, deg
G_REL_HEADING = 20  # release heading, deg clockwise from north
G_REL_PITCH = 21  # release attitude, deg (NaN: body axis along the velocity)
G_REL_YAW = 22
G_REL_ROLL = 23
G_REL_P = 24  # release body rates, deg/s
G_REL_Q = 25
G_REL_R = 26
G_DENSITY_SCALE = 27  # multiplier on the atmosphere's density, -
G_TURB_SCALE = 28  # multiplier on the turbulence gusts, -
G_WIND_SHEAR = 29  # linear extra wind shear along the wind direction, (m/s) per km above ground
G_GRAVITY_MODEL = 30  # 0 constant g0, 1 inverse-square with height
N_WIND_NODES = 12  # inline wind profile: up to this many (altitude, east, north) nodes
G_WIND_NODES = 31  # number of nodes in use
G_WIND_NODE_ALT = 32  # N_WIND_NODES altitudes, m (increasing)
G_WIND_NODE_EAST = G_WIND_NODE_ALT + N_WIND_NODES  # east wind at each node, m/s
G_WIND_NODE_NORTH = G_WIND_NODE_EAST + N_WIND_NODES  # north wind at each node, m/s
# pitot probe (vehicle.pitot): position on the body and recovery law (dynamics.pitot_reading)
G_PITOT_X = G_WIND_NODE_NORTH + N_WIND_NODES  # probe position from the release centre of mass, body axes, m
G_PITOT_Y = G_PITOT_X + 1
G_PITOT_Z = G_PITOT_X + 2
G_PITOT_LAW = G_PITOT_X + 3  # PITOT_COS2 | PITOT_FLAT_COS2 | PITOT_TABLE
G_PITOT_ALPHA0 = G_PITOT_X + 4  # flat_then_cos2: angle up to which the probe reads full pressure, deg
N_PITOT_NODES = 12  # recovery table: up to this many (alpha_deg, recovery) nodes
G_PITOT_NODES = G_PITOT_X + 5  # number of table nodes in use
G_PITOT_NODE_ALPHA = G_PITOT_NODES + 1  # N_PITOT_NODES angles of attack at the probe, deg (increasing)
G_PITOT_NODE_REC = G_PITOT_NODE_ALPHA + N_PITOT_NODES  # reading / dynamic pressure at each node, -
# mean vertical air motion (wind.vertical_wind): up-positive m/s at up to N_VUP_NODES altitudes, linear
# between, constant beyond; 0 nodes: still air vertically, 1 node: a constant updraft or downdraft
N_VUP_NODES = 12
G_VUP_NODES = G_PITOT_NODE_REC + N_PITOT_NODES  # number of vertical-wind nodes in use
G_VUP_NODE_ALT = G_VUP_NODES + 1  # N_VUP_NODES altitudes, m (increasing)
G_VUP_NODE_MPS = G_VUP_NODE_ALT + N_VUP_NODES  # vertical wind (up positive) at each node, m/s
# humidity term of the air density (atmosphere.air): the water vapour's partial pressure e makes
# rho = (p - e) / (R_d T) + e / (R_v T)
G_HUMIDITY_RH = G_VUP_NODE_MPS + N_VUP_NODES  # US76: relative humidity at every altitude, % (0: dry)
G_HUMIDITY_SCALE = G_HUMIDITY_RH + 1  # table: multiplier on the table's vapour pressure, - (1: as tabulated)
N_GLOBAL = G_HUMIDITY_SCALE + 1

# pitot recovery laws stored in G_PITOT_LAW
PITOT_COS2 = 0
PITOT_FLAT_COS2 = 1
PITOT_TABLE = 2

# --- parachute block ----------------------------------------------------------------------
C_CD = 0  # drag coefficient on the nominal area, -
C_AREA = 1  # nominal area S0, m2
C_OFFSET = 2  # centre of mass -> canopy centre of pressure, m (behind the CM along -x)
C_INFL_MODEL = 3  # 0 instant, 1 power law
C_FILL_TIME = 4  # s
C_GAIN = 5  # K_I gain, -
C_EXPONENT = 6  # K_I exponent, -
C_UNLOAD_RATIO = 7  # K_off initial ratio p4, -
C_UNLOAD_TIME = 8  # K_off recovery time p5, s
C_AM_MODEL = 9  # 0 none, 1 canopy geometry, 2 fixed
C_A11 = 10  # fixed apparent masses: kg, kg, kg m2, kg m
C_A33 = 11
C_A66 = 12
C_A26 = 13
C_K11 = 14  # canopy-model coefficients on rho * hemisphere volume, -
C_K33 = 15
C_K66 = 16
C_PROJ_RATIO = 17  # projected / nominal diameter, -
C_CD_QSLOPE = 18  # drag-law extension: relative change of cd per kPa of dynamic pressure, 1/kPa
C_CD_MACH2 = 19  # drag-law extension: cd *= 1 + k M^2, -
C_CD_RE = 20  # drag-law extension: cd *= 1 + k ln(Re / 1e5), Re on the nominal diameter, -
C_FK = 21  # 1: Froude-Krylov force rho V_enclosed DW/Dt on the canopy, 0: off
C_VOLUME = 22  # enclosed volume of the open canopy, m3 (NaN: the hemisphere of the projected radius)
# filling-distance inflation (INFL_FILLING): t_fill = n D0 / v_ls, with an optional overshoot
C_FILL_N = 23  # canopy fill constant n, - (Knacke 1992, ch. 5)
C_OVER_PEAK = 24  # drag-area overshoot: peak K of the drag-area ratio during filling, - (1: none)
C_OVER_AT = 25  # time of the peak as a fraction of the fill time, - (1: at full inflation)
# riser model (core/riser.py): rigid (the canopy is part of the body) or elastic (its own point mass)
C_RISER = 26  # RISER_RIGID | RISER_ELASTIC
C_RISER_STATE = 27  # index of the canopy's first state slot (RS_* offsets), -1 for a rigid riser
C_RISER_LENGTH = 28  # unstretched riser + suspension-line length L0, m
C_RISER_ATTACH = 29  # attachment point's distance behind the payload's centre of mass along -x, m
C_RISER_K = 30  # line stiffness, N/m
C_RISER_ZETA = 31  # damping ratio on the reduced mass of canopy and payload, -
C_CANOPY_MASS = 32  # canopy + lines mass, kg
C_EJECT_SPEED = 33  # speed of the pack away from the attachment point at deployment (backwards), m/s
C_PACK_CDS = 34  # drag area of the pack (bag, pilot chute) before line stretch, m2
# drag-coefficient spline (core/dragspline.py): cd times a monotone cubic through factors at knots of one flow variable
N_CD_KNOTS = 6  # at most this many knots
C_CD_SPLINE_VAR = 35  # CDV_NONE | CDV_ALTITUDE | CDV_REYNOLDS | CDV_MACH | CDV_QBAR
C_CD_SPLINE_N = 36  # number of knots in use (0: no spline)
C_CD_SPLINE_X = 37  # N_CD_KNOTS knots: altitude m, Reynolds number -, Mach number -, or dynamic pressure Pa (increasing)
C_CD_SPLINE_F = C_CD_SPLINE_X + N_CD_KNOTS  # N_CD_KNOTS factors on cd at the knots, -
N_CHUTE = C_CD_SPLINE_F + N_CD_KNOTS

# the flow variable of the drag-coefficient spline (C_CD_SPLINE_VAR)
CDV_NONE = 0
CDV_ALTITUDE = 1
CDV_REYNOLDS = 2
CDV_MACH = 3
CDV_QBAR = 4

RISER_RIGID = 0
RISER_ELASTIC = 1
# --- elastic canopy state block (after the 13 body states, one block per elastic canopy) -------
RS_N = 0  # canopy position NED, m
RS_E = 1
RS_D = 2
RS_VN = 3  # canopy velocity NED (ground-relative), m/s
RS_VE = 4
RS_VD = 5
RS_WORK = 6  # work done on the canopy by its drag and gravity since deployment, J
RS_DISS = 7  # energy dissipated: line damping and the entrainment of added mass, J
N_RISER_STATE = 8

# model codes stored in the parachute block
INFL_INSTANT = 0  # C_INFL_MODEL
INFL_POWER = 1
INFL_FILLING = 2  # constant filling distance: the fill time is set at line stretch from the speed there
AM_NONE = 0  # C_AM_MODEL
AM_CANOPY = 1
AM_FIXED = 2

# --- event block ----------------------------------------------------------------------------
E_VALUE = 0  # trigger value: time s, altitude m, or pitot dynamic pressure Pa
E_DELAY = 1  # delay after the referenced event, s
E_JETTISON = 2  # mass dropped when the event fires, kg
# separation mass properties of the remaining body (NaN: not given, jettison_kg scales the inertia)
E_SEP_MASS = 3  # kg
E_SEP_IXX = 4  # kg m2, about the remaining body's centre of mass
E_SEP_IYY = 5
E_SEP_IZZ = 6
E_SEP_DX = 7  # shift of the centre of mass along body x (toward the nose), m
N_EVENT_FIXED = 8  # followed by one reef ratio per parachute (NaN: no change)


@njit(cache=True)
def chute_base(i):
    """Index of parachute ``i``'s first slot (``C_*`` offsets follow) in the parameter vector."""
    return N_GLOBAL + i * N_CHUTE


@njit(cache=True)
def event_base(e, n_chutes):
    """Index of event ``e``'s first slot (``E_*`` offsets, then the reef ratios) in the parameter vector."""
    return N_GLOBAL + n_chutes * N_CHUTE + e * (N_EVENT_FIXED + n_chutes)


@njit(cache=True)
def n_params(n_chutes, n_events):
    """Length of the parameter vector for ``n_chutes`` parachutes and ``n_events`` events."""
    return event_base(n_events, n_chutes)

# event kinds (integer table)
K_TIME = 0
K_ALTITUDE = 1
K_QBAR = 2
K_AFTER = 3
K_GROUND = 4  # not a scenario trigger: the landing, height above the ground under the payload (terrain.clearance)

# --- event structure ``ev_int`` (n_events, N_EI), integers ------------------------------------
EI_KIND = 0  # K_*
EI_REF = 1  # event a K_AFTER event follows
EI_ARMED_BY = 2  # event that arms this one (-1: armed at release)
EI_DIRECTION = 3  # pitot crossing direction: 1 rising, -1 falling, 0 any
N_EI = 4

# --- runtime event state ``es`` (n_events, N_ES), kernel-owned --------------------------------
ES_FIRED = 0
ES_ARMED = 1
ES_TSCHED = 2  # scheduled firing time for time/after events (NaN: not scheduled)
ES_GPREV = 3  # last value of the event function for state events
N_ES = 4

# --- runtime canopy state ``cs`` (n_chutes, N_CS), kernel-owned --------------------------------
CS_DEPLOYED = 0
CS_T0 = 1  # start of the current opening transition, s
CS_FROM = 2  # opening ratio at the start of the transition
CS_TO = 3  # target opening ratio (reef ratio or 1)
CS_TSEP = 4  # separation time for unloading (NaN: none)
CS_FILL = 5  # fill time of the current transition, s (set when it starts: power law or filling distance)
# elastic riser (core/riser.py, core/riser_events.py)
CS_LS = 6  # line-stretch time, s (NaN: lines slack since deployment, or rigid)
CS_EVENT = 7  # event that deployed the canopy
CS_SNATCH = 8  # snatch peak: first maximum of the line tension after line stretch, N
CS_T_SNATCH = 9  # its time, s
CS_PHASE = 10  # 0 slack, 1 tension rising after line stretch, 2 past the snatch peak
CS_TPREV = 11  # line tension at the last step end, N
CS_OPEN = 12  # opening peak: largest tension after the snatch peak, N
CS_T_OPEN = 13  # its time, s
N_CS = 14

# --- runtime mass properties ``rt`` -------------------------------------------------------------
RT_MASS = 0  # kg
RT_IXX = 1  # kg m2, about the centre of mass
RT_IYY = 2
RT_IZZ = 3
RT_CM_X = 4  # centre-of-mass shift along body x since release (separations), m
N_RT = 5

# --- atmosphere state ``atm`` (atmosphere.us76_state / table_state, read by atmosphere.air) -----
ATM_MODEL = 0  # ATM_US76 | ATM_TABLE
ATM_US76 = 0.0
ATM_TABLE = 1.0
# US76: [model, temperature offset, N_US76_LAYERS base temperatures, N_US76_LAYERS base pressures, humidity]
N_US76_LAYERS = 8  # layers of the standard below 86 km (its Table 4)
ATM_T_OFFSET = 1  # temperature offset of the day, K
ATM_T_BASE = 2  # temperature at each layer's base, K
ATM_P_BASE = ATM_T_BASE + N_US76_LAYERS  # pressure at each layer's base, Pa
N_ATM_US76 = ATM_P_BASE + N_US76_LAYERS + 1
# sounding table: [model, n rows, then N_ATM_COLS columns of n values (atm_column), humidity]
ATM_N_ROWS = 1
ATM_COL_ALT = 0  # geometric altitude, m (increasing)
ATM_COL_LNP = 1  # natural log of the pressure in Pa
ATM_COL_T = 2  # temperature, K
ATM_COL_E = 3  # water-vapour partial pressure, Pa (0: dry)
N_ATM_COLS = 4
ATM_HUMIDITY = -1  # either's last slot: US76's relative humidity (a fraction), a table's multiplier on e


@njit(cache=True)
def atm_column(n_rows, col):
    """Index of the first value of sounding-table column ``col`` (``ATM_COL_*``) in ``atm``."""
    return ATM_N_ROWS + 1 + col * n_rows


# --- the flight model: what the right-hand side reads besides (t, y) (dynamics.flight_rhs) ----
FlightModel = namedtuple("FlightModel", [
    "par",  # parameter vector (G_*, C_*, E_* blocks)
    "chutes",  # (n_chutes, N_CHUTE) parachute blocks, changed by separations (C_OFFSET, C_RISER_ATTACH)
    "cs",  # (n_chutes, N_CS) runtime canopy states
    "rt",  # (N_RT) runtime mass properties
    "atm",  # atmosphere state (ATM_*)
    "wmodel",  # wind model code (wind.W_*)
    "wtab",  # (rows, N_WT) wind table
    "gtab",  # (rows, 4) gust table (wind.dryden_gusts)
    "mach_axis",  # payload aero table: Mach axis, -
    "alpha_axis",  # angle-of-attack axis, deg
    "aero_coef",  # coefficients (aerodynamics.payload_aero)
])

# --- diagnostics ``aux`` written by dynamics.rhs ----------------------------------------------
A_QBAR = 0  # dynamic pressure at the centre of mass, Pa
A_MACH = 1
A_AIRSPEED = 2  # m/s
A_VA_X = 3  # air-relative velocity of C along body x, m/s (with A_VA_Y, A_VA_Z: the total angle of attack)
A_PITOT = 4  # nose pitot dynamic pressure, Pa
A_FORCE = 5  # canopy pull on the payload, N
A_ACCEL_X = 6  # specific force at C along body x (what an axial accelerometer reads), m/s2
A_ACCEL = 7  # magnitude of the specific force at C, m/s2
A_VA_Y = 8  # air-relative velocity of C along body y, m/s
A_VA_Z = 9  # along body z, m/s
N_AUX = 10

# wind table rows (``scenario.tables.wind_table``, read by ``wind.mean_wind_gradient``): a level and the
# slope of the linear piece above it (0 on the last row), so a lookup divides by nothing
WT_ALT = 0  # altitude, m (increasing)
WT_EAST = 1  # east wind, m/s
WT_NORTH = 2  # north wind, m/s
WT_D_EAST = 3  # (east wind at the next level - this one) / (altitude step), (m/s) per m
WT_D_NORTH = 4
N_WT = 5

# terrain table ``tt`` (``airdrop.terrain.table``, read by ``terrain.ground_height``): a flat array, empty
# for flat ground; the DEM's regular grid of heights above mean sea level (m) follows the header, row i
# (latitude TT_LAT0 + i TT_DLAT, increasing) of TT_N_LON values (longitude TT_LON0 + j TT_DLON)
TT_N_LAT = 0  # grid rows (latitudes), >= 2
TT_N_LON = 1  # grid columns (longitudes), >= 2
TT_LAT0 = 2  # latitude of row 0, deg
TT_DLAT = 3  # latitude step, deg (> 0)
TT_LON0 = 4  # longitude of column 0, deg
TT_DLON = 5  # longitude step, deg (> 0)
TT_X0 = 6  # ECEF position of the flight frame's origin (on the WGS-84 ellipsoid at the origin's height), m
TT_Y0 = 7
TT_Z0 = 8
TT_SIN_LAT0 = 9  # sine and cosine of the origin's geodetic latitude and longitude
TT_COS_LAT0 = 10
TT_SIN_LON0 = 11
TT_COS_LON0 = 12
TT_MAX_H = 13  # highest height of the grid, m: above it (and above the flat fallback) no lookup is needed
TT_HEIGHTS = 14  # first of the TT_N_LAT * TT_N_LON heights, m

# --- apparent mass of one canopy about its own centre (aerodynamics.apparent_mass) -------------
ALPHA11 = 0  # kg
ALPHA33 = 1  # kg (= alpha22)
ALPHA66 = 2  # kg m2 (= alpha55)
ALPHA26 = 3  # kg m (= -alpha35)
N_ALPHA = 4

# --- apparent mass transferred to the centre of mass (dynamics.transfer_to_cm) -----------------
AC_UU = 0  # A_uu, kg
AC_VV = 1  # A_vv = A_ww, kg
AC_VR = 2  # A_vr, kg m
AC_WQ = 3  # A_wq, kg m
AC_RR = 4  # A_qq = A_rr, kg m2
N_AC = 5

# --- per-event record written by the kernel -------------------------------------------------
EVREC_NAMES = (
    "fired", "time_s", "north_m", "east_m", "altitude_m", "qbar_pa", "pitot_qbar_pa",
    "alpha_deg", "airspeed_mps", "mass_kg", "force_n", "impulse_ns",
    # design loads (appended): dynamic pressure just before the event's actions (at line stretch for a
    # deploy), steady drag area of the canopies the event opens or reefs, the peak canopy pull from the
    # event to the next one and its time, and the fill time the event started
    "qbar_ls_pa", "drag_area_m2", "peak_force_n", "t_peak_force_s", "fill_time_s",
    # elastic riser: line stretch, snatch peak and opening peak of the line tension (NaN: rigid)
    "t_line_stretch_s", "snatch_n", "t_snatch_s", "opening_n", "t_opening_s",
)
N_EVREC = len(EVREC_NAMES)
R_FIRED = EVREC_NAMES.index("fired")
R_TIME = EVREC_NAMES.index("time_s")
R_NORTH = EVREC_NAMES.index("north_m")
R_EAST = EVREC_NAMES.index("east_m")
R_ALT = EVREC_NAMES.index("altitude_m")
R_QBAR = EVREC_NAMES.index("qbar_pa")
R_QBAR_PITOT = EVREC_NAMES.index("pitot_qbar_pa")
R_ALPHA = EVREC_NAMES.index("alpha_deg")
R_AIRSPEED = EVREC_NAMES.index("airspeed_mps")
R_MASS = EVREC_NAMES.index("mass_kg")
R_FORCE = EVREC_NAMES.index("force_n")
R_IMPULSE = EVREC_NAMES.index("impulse_ns")  # |m dV| of an opening impulse (apparent mass added at once), N s
R_QBAR_LS = EVREC_NAMES.index("qbar_ls_pa")  # Pa, before the actions (continuous through an impulse's left side)
R_CDS = EVREC_NAMES.index("drag_area_m2")  # sum of cd S0 r_target over the canopies this event deploys or reefs
R_PEAK_FORCE = EVREC_NAMES.index("peak_force_n")  # peak canopy pull from this event to the next, N
R_T_PEAK_FORCE = EVREC_NAMES.index("t_peak_force_s")  # its time, s
R_FILL = EVREC_NAMES.index("fill_time_s")  # longest fill time started by this event, s (0: instant)
R_T_LS = EVREC_NAMES.index("t_line_stretch_s")
R_SNATCH = EVREC_NAMES.index("snatch_n")
R_T_SNATCH = EVREC_NAMES.index("t_snatch_s")
R_OPENING = EVREC_NAMES.index("opening_n")
R_T_OPENING = EVREC_NAMES.index("t_opening_s")

# --- summary vector -----------------------------------------------------------------------------
S_STATUS = 0
S_LAND_TIME = 1
S_LAND_NORTH = 2
S_LAND_EAST = 3
S_LAND_SPEED = 4
S_LAND_VUP = 5
S_MAX_QBAR = 6
S_PEAK_FORCE = 7
S_T_MAX_QBAR = 8
S_T_PEAK_FORCE = 9
S_STEPS = 10
S_REJECTED = 11
S_RHS = 12
S_LAST_TIME = 13
S_LAST_ALT = 14
S_STATE = 15  # final state vector (N_STATE values) at the end of the run
S_STIFF_STEPS = S_STATE + N_STATE  # steps taken by the Rosenbrock method
N_RISER_REPORT = 2  # final RS_* blocks of the first elastic canopies kept in the summary
S_RISER_STATE = S_STIFF_STEPS + 1  # N_RISER_REPORT blocks of N_RISER_STATE values (NaN: none)
N_SUMMARY = S_RISER_STATE + N_RISER_REPORT * N_RISER_STATE

STATUS_LANDED = 0
STATUS_STEP_CAP = 1
STATUS_NAN = 2
STATUS_RUNAWAY = 3
STATUS_STEP_UNDERFLOW = 4
STATUS_TIME_LIMIT = 5
STATUS_BAD_MASS = 6
STATUS_TEXT = {
    STATUS_LANDED: "landed",
    STATUS_STEP_CAP: "step cap reached before landing (solver.max_steps)",
    STATUS_NAN: "state diverged (NaN or infinite value)",
    STATUS_RUNAWAY: "runaway state (angular rate or speed beyond solver limits)",
    STATUS_STEP_UNDERFLOW: "step size underflow (the equations are too stiff or discontinuous here)",
    STATUS_TIME_LIMIT: "did not land before solver.max_time_s",
    STATUS_BAD_MASS: "the payload's mass or inertia went to zero or below (lighter than the elastic canopies it "
                     "carried packed, or than what a separation or jettison took away)",
}

# --- trajectory record columns ------------------------------------------------------------------
TRAJ_COLUMNS = (
    "time_s", "north_m", "east_m", "altitude_m", "v_north_mps", "v_east_mps", "v_up_mps",
    "airspeed_mps", "mach", "qbar_pa", "alpha_deg", "pitch_deg", "yaw_deg", "roll_deg",
    "mass_kg", "force_n", "accel_axial_mps2", "accel_mps2", "stage",
)
N_TRAJ = len(TRAJ_COLUMNS)
T_TIME = TRAJ_COLUMNS.index("time_s")
T_NORTH = TRAJ_COLUMNS.index("north_m")
T_EAST = TRAJ_COLUMNS.index("east_m")
T_ALT = TRAJ_COLUMNS.index("altitude_m")
T_V_NORTH = TRAJ_COLUMNS.index("v_north_mps")
T_V_EAST = TRAJ_COLUMNS.index("v_east_mps")
T_V_UP = TRAJ_COLUMNS.index("v_up_mps")
T_AIRSPEED = TRAJ_COLUMNS.index("airspeed_mps")
T_MACH = TRAJ_COLUMNS.index("mach")
T_QBAR = TRAJ_COLUMNS.index("qbar_pa")
T_ALPHA = TRAJ_COLUMNS.index("alpha_deg")
T_PITCH = TRAJ_COLUMNS.index("pitch_deg")
T_YAW = TRAJ_COLUMNS.index("yaw_deg")
T_ROLL = TRAJ_COLUMNS.index("roll_deg")
T_MASS = TRAJ_COLUMNS.index("mass_kg")
T_FORCE = TRAJ_COLUMNS.index("force_n")
# specific force at the centre of mass (accelerometer reading: inertial acceleration minus gravity):
# along body x (+ toward the nose; a canopy pulling from behind reads negative) and its magnitude
T_ACCEL_X = TRAJ_COLUMNS.index("accel_axial_mps2")
T_ACCEL = TRAJ_COLUMNS.index("accel_mps2")
T_STAGE = TRAJ_COLUMNS.index("stage")

# --- solver options vector --------------------------------------------------------------------
O_RTOL = 0
O_ATOL = 1
O_MAX_STEPS = 2
O_MAX_TIME = 3
O_H_MAX = 4
O_H_INIT = 5
O_MAX_RATE = 6  # rad/s
O_MAX_SPEED = 7  # m/s
O_EVENT_TOL = 8  # s
O_EVENT_ROWS = 9  # 1: also write trajectory rows at events and landing; 0: only at t_out
O_METHOD = 10  # 0 auto (explicit, stiff detection switches to Rosenbrock), 1 explicit, 2 Rosenbrock
O_PEAKS = 11  # 1: search the steps for the flight's peak qbar and canopy pull; 0: not (those summary
# entries are NaN; a fit to sampled channels needs neither, and a steady descent, where both stay near
# their peak, would search every step)
N_OPTS = 12

# --- stiffness switch state ``sw`` (integrator.update_stiffness), kernel-owned ------------------
SW_STIFF = 0  # 1 while the Rosenbrock method is in use
SW_N_STIFF = 1  # consecutive stiff-looking explicit steps
SW_N_CALM = 2  # calm explicit steps since the last stiff-looking one
SW_COOLDOWN = 3  # explicit steps left before the stiffness test may switch again
SW_BACKOFF = 4  # length of the next cooldown, steps
SW_H_EXPLICIT = 5  # explicit step size when the switch happened, s
SW_SEG_N = 6  # Rosenbrock steps since the last pay-off check
SW_ERR_OLD = 7  # error norm of the last accepted explicit step (PI step control; starts at ERR_OLD_MIN)
SW_REJECTED = 8  # 1 when the last trial step was rejected
SW_JAC_AGE = 9  # accepted Rosenbrock steps since the Jacobian in use was evaluated; < 0: evaluate a new one
N_SW = 10
