"""Where each number sits in the flat parameter vector ``p`` that the compiled kernels read.

The thin layer (`airdrop.scenario.compile`) fills ``p`` from a scenario and keeps a map from dotted scenario
paths (``parachutes.main.cd``) to indices, so Monte Carlo and identification change a parameter by
writing one float. Blocks: globals, then one block per parachute, then one block per event.
"""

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
N_GLOBAL = G_WIND_NODE_NORTH + N_WIND_NODES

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
N_CHUTE = 21

# --- event block ----------------------------------------------------------------------------
E_VALUE = 0  # trigger value: time s, altitude m, or pitot dynamic pressure Pa
E_DELAY = 1  # delay after the referenced event, s
E_JETTISON = 2  # mass dropped when the event fires, kg
N_EVENT_FIXED = 3  # followed by one reef ratio per parachute (NaN: no change)

# event kinds (integer table)
K_TIME = 0
K_ALTITUDE = 1
K_QBAR = 2
K_AFTER = 3

# --- per-event record written by the kernel -------------------------------------------------
R_FIRED = 0
R_TIME = 1
R_NORTH = 2
R_EAST = 3
R_ALT = 4
R_QBAR = 5
R_QBAR_PITOT = 6
R_ALPHA = 7
R_AIRSPEED = 8
R_MASS = 9
R_FORCE = 10
N_EVREC = 11
EVREC_NAMES = (
    "fired", "time_s", "north_m", "east_m", "altitude_m", "qbar_pa", "pitot_qbar_pa",
    "alpha_deg", "airspeed_mps", "mass_kg", "force_n",
)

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
S_STATE = 15  # final state vector (13 values) at the end of the run
S_STIFF_STEPS = 28  # steps taken by the Rosenbrock method
N_SUMMARY = 29

STATUS_LANDED = 0
STATUS_STEP_CAP = 1
STATUS_NAN = 2
STATUS_RUNAWAY = 3
STATUS_STEP_UNDERFLOW = 4
STATUS_TIME_LIMIT = 5
STATUS_TEXT = {
    STATUS_LANDED: "landed",
    STATUS_STEP_CAP: "step cap reached before landing (solver.max_steps)",
    STATUS_NAN: "state diverged (NaN or infinite value)",
    STATUS_RUNAWAY: "runaway state (angular rate or speed beyond solver limits)",
    STATUS_STEP_UNDERFLOW: "step size underflow (the equations are too stiff or discontinuous here)",
    STATUS_TIME_LIMIT: "did not land before solver.max_time_s",
}

# --- trajectory record columns ------------------------------------------------------------------
TRAJ_COLUMNS = (
    "time_s", "north_m", "east_m", "altitude_m", "v_north_mps", "v_east_mps", "v_up_mps",
    "airspeed_mps", "mach", "qbar_pa", "alpha_deg", "pitch_deg", "yaw_deg", "roll_deg",
    "mass_kg", "force_n", "stage",
)
N_TRAJ = len(TRAJ_COLUMNS)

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
N_OPTS = 11
