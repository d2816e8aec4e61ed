"""Index layout of a contender's flat arrays: parameters ``cp``, state ``cs``, record row.

Like :mod:`controller.layout`, numba freezes these module-level integers as
compile-time constants.  ``cp[CP_KIND]`` selects the tick the closed loop runs
(:data:`KIND_PAPER`: the deployment controller, :func:`controller.kernel.step_kernel`).
"""

from __future__ import annotations

KIND_PAPER = 0
KIND_ARDUPILOT = 1
KIND_PX4 = 2

# ---- parameters (one row per vehicle) ------------------------------------------
CP_KIND = 0
CP_GPS = 1  # 1: this throw has GPS fixes
CP_GPS_PERIOD = 2  # [s] between fixes
CP_GPS_POS_NOISE = 3  # [m], one sigma per horizontal axis
CP_GPS_VEL_NOISE = 4  # [m/s]
CP_ANG_P = 5  # 3 values, angle loop [1/s]
CP_RATE_P = 8  # 3 values, rate loop [1/s]
CP_RATE_I = 11  # 3 values [1/s^2]
CP_RATE_D = 14  # 3 values [-]
CP_RATE_MAX = 17  # 3 values [rad/s]
CP_RATE_IMAX = 20  # integrator limit [rad/s^2]
CP_YAW_W = 21  # weight of the heading error in the yaw rate set-point [-]
CP_Z_P = 22  # [1/s]
CP_VZ_P = 23  # [1/s]
CP_VZ_I = 24  # [1/s^2]
CP_VZ_UP = 25  # [m/s]
CP_VZ_DN = 26  # [m/s]
CP_AZ_MAX = 27  # [m/s^2]
CP_XY_P = 28  # [1/s]
CP_VXY_P = 29  # [1/s]
CP_VXY_I = 30  # [1/s^2]
CP_VXY_MAX = 31  # [m/s]
CP_TILT_MAX = 32  # [rad]
CP_THR_MIN = 33  # minimum collective in flight, fraction of 4 f_max
CP_SPIN_MIN = 34  # MOT_SPIN_MIN: actuator output where thrust starts [0-1]
CP_SPIN_ARM = 35  # MOT_SPIN_ARM: actuator output when armed and spinning [0-1]
CP_SPOOL_TIME = 36  # [s]
CP_HIGH_SPEED = 37  # throw speed threshold [m/s]
CP_VERT_SPEED = 38  # climb (or descent) speed threshold [m/s]
CP_THROW_TYPE = 39  # 0 upward, 1 drop
CP_MOT_START = 40  # 0 stopped, 1 running slowly while waiting
CP_ALT_ACSND = 41  # [m]
CP_ALT_DCSND = 42  # [m]
CP_NEWER = 43  # 1: the 2026 behaviour (ArduPilot)
CP_SPEED_AND = 44  # 1: speed AND free fall (documented), 0: OR (the source)
CP_UPRIGHT_THR = 45  # collective while uprighting, fraction of 4 f_max
CP_V_LAND = 46  # landing descent speed [m/s]
CP_IDLE_THRUST = 47  # thrust at MOT_SPIN_MIN, fraction of a rotor's f_max (below: quadratic)
CP_VZ_IMAX = 48  # vertical-speed integrator limit [m/s^2]
CP_AZ_CLAMP = 49  # 1: the vertical loop's output clamped to CP_AZ_MAX; 0: thrust-limited
CP_THR_MAX = 50  # maximum collective in flight, fraction of 4 f_max (PX4 MPC_THR_MAX)
CP_THR_XY_MARG = 51  # horizontal thrust kept when the vertical saturates (PX4 MPC_THR_XY_MARG)
CP_HOLD_Z = 52  # [m/s] below this vertical speed the altitude is locked (PX4 MPC_HOLD_MAX_Z)
N_CP = 53

# ---- state ---------------------------------------------------------------------
CS_STAGE = 0
CS_T_STAGE = 1  # time the stage was entered [s]
CS_FF_T = 2  # time a possible throw was recorded [s]
CS_FF_VZ = 3  # vertical speed then [m/s]
CS_YAW_T = 4  # heading target [rad]
CS_I_RATE = 5  # 3 values, rate integrators [rad/s^2]
CS_W_PREV = 8  # 3 values, last gyro sample [rad/s]
CS_I_VZ = 11  # vertical-speed integrator [m/s^2]
CS_I_VXY = 12  # 2 values
CS_TARGET = 14  # 3 values, position target (x, y, z) [m]
CS_VZ_FF = 17  # decaying vertical-speed feed-forward of the height stage [m/s]
CS_XY_HOLD = 18  # 1: horizontal position held
CS_I_R = 19  # the handover integral of (40), for the recovery verdict
CS_T_PREV = 20
CS_STARTED = 21
CS_LAND_T = 22  # time spent landed [s]
CS_Z_HOLD = 23  # 1: altitude locked (PX4 position mode)
CS_NAV = 24  # 2 x 5 values: horizontal filter (x, vx, P11, P12, P22), then y
N_NAV = 5
CS_SPIN_UP = CS_NAV + 2 * N_NAV  # ArduPilot's _spin_up_ratio (AP_MotorsMulticopter)
CS_SPOOL = CS_SPIN_UP + 1  # ArduPilot's spool state (SPOOL_* below)
N_CS = CS_SPOOL + 1

# ---- ArduPilot spool states (AP_Motors::SpoolState) ------------------------------
SPOOL_SHUT_DOWN = 0
SPOOL_GROUND_IDLE = 1
SPOOL_SPOOLING_UP = 2
SPOOL_THROTTLE_UNLIMITED = 3

# ---- stages ----------------------------------------------------------------------
ST_WAITING = 1  # ArduPilot Throw_Detecting; PX4 ARMED (motors locked)
ST_SPOOL = 2  # ArduPilot Throw_Wait_Throttle_Unlimited; PX4 UNSAFE (speed seen, waiting to fall)
ST_UPRIGHT = 3  # ArduPilot Throw_Uprighting; PX4 FLYING (stabilising)
ST_HEIGHT = 4  # ArduPilot Throw_HgtStabilise
ST_HOLD = 5  # ArduPilot Throw_PosHold; PX4 holding (position or altitude mode)
ST_LAND = 6  # the pilot's landing (descending)
ST_LANDED = 7  # on the ground, motors off

# ---- recorded contender row (per controller tick) --------------------------------
R_STAGE = 0
R_EST_P = 1  # 3 values, estimated position [m]
R_EST_V = 4  # 3 values, estimated velocity [m/s]
R_NAV_OK = 7  # 1: the horizontal estimate is valid (GPS-aided)
R_GPS_FIX = 8  # 1: a GPS fix arrived this tick
R_TARGET = 9  # 3 values, position target [m]
N_CREC = 12
CREC_COLUMNS: tuple[str, ...] = (
    "stage", "est_x", "est_y", "est_z", "est_vx", "est_vy", "est_vz", "nav_ok", "gps_fix",
    "target_x", "target_y", "target_z",
)  # fmt: skip
"""Names of the recorded contender row (``N_CREC`` values per tick)."""
assert len(CREC_COLUMNS) == N_CREC
