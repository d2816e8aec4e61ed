"""Index layout of the plant's flat float64 arrays (one row per vehicle in a batch).

* vehicle state ``x`` (``X_*``, :data:`N_X` values): position and velocity in the
  world (ENU) [m, m/s], attitude quaternion (body FLU to world, scalar first),
  body rate [rad/s] and the four rotor speeds [rad/s];
* plant parameters ``pp`` (``PP_*``): the airframe as the rigid body, motor and
  sensor models need it, packed by :func:`plant.params.pack_airframe`;
* scenario ``sc`` (``SC_*``): a throw as numbers, packed by
  :meth:`plant.scenario.Scenario.pack` (durations, hand trajectory, pilot
  references, sensor noise, ground, step sizes).

Like :mod:`controller.layout`, numba freezes these integers as compile-time
constants, so indexing by name costs nothing.
"""

from __future__ import annotations

# ---- vehicle state -----------------------------------------------------------
X_P = 0  # position (x, y, z), world ENU [m]
X_V = 3  # velocity, world [m/s]
X_Q = 6  # attitude (w, x, y, z), body to world
X_W = 10  # body rate Omega [rad/s]
X_M = 13  # rotor speeds w_1..w_4 [rad/s]
N_X = 17

# ---- plant (airframe) parameters ---------------------------------------------
PP_MASS = 0
PP_J = 1  # 3 values, principal inertia [kg m^2]
PP_G = 4
PP_KF = 5
PP_CTAU = 6
PP_WMAX = 7  # rotor speed limit [rad/s] (speed at f_max)
PP_TAU_M = 8
PP_ESC = 9  # ESC start-up dead time [s]
PP_ESC_ARM = 10  # command above which an ESC counts as enabled [rad/s]
PP_DRAG = 11  # 3 values, linear drag per body axis [N/(m/s)]
PP_MXY = 14  # 8 values: x_1, y_1, ..., x_4, y_4 [m]
PP_SPIN = 22  # 4 values, +1 counter-clockwise seen from above
PP_GYRO_RANGE = 26
PP_ACC_RANGE = 27
PP_ALT_MIN = 28
PP_ALT_MAX = 29
PP_ALT_COS_CONE = 30  # cos of the sonar cone half-angle
PP_INV_MASS = 31  # 1 / mass, 1 / J (3), 1 / tau_motor: the derivative multiplies
PP_INV_J = 32
PP_INV_TAU_M = 35
N_PP = 36

# ---- scenario ----------------------------------------------------------------
SC_DURATION = 0
SC_DT = 1  # physics step [s]
SC_N_CTRL = 2  # physics steps per controller tick
SC_N_IMU = 3  # physics steps per IMU sample
SC_N_ALT = 4  # physics steps per altimeter sample
SC_GROUND_Q = 5  # 4 values, attitude on the ground before the grab
SC_T_GRAB = 9
SC_T_LIFT = 10
SC_HOLD_P = 11  # 3 values, where the hand holds it before the push [m]
SC_HOLD_Q = 14  # 4 values, attitude in the hand before the push
SC_T_PUSH = 18
SC_PUSH_DUR = 19
SC_PUSH_ACC = 20  # peak hand acceleration [m/s^2]
SC_PUSH_DIR = 21  # 3 values, unit, world
SC_PUSH_PROFILE = 24  # PROFILE_* code
SC_SPIN = 25  # 3 values, body rate at release [rad/s]
SC_Z_USR = 28
SC_Q_USR = 29  # 4 values
SC_T_LAND = 33  # pilot starts landing (z_usr ramps to 0); inf: never
SC_V_LAND = 34
SC_N_KEYS = 35
SC_KEYS = 36  # MAX_KEYS x (t, roll, pitch, yaw)
MAX_KEYS = 16
SC_ACC_NOISE = SC_KEYS + 4 * MAX_KEYS
SC_GYRO_NOISE = SC_ACC_NOISE + 1
SC_GYRO_BIAS = SC_ACC_NOISE + 2
SC_ATT_NOISE = SC_ACC_NOISE + 3
SC_ALT_NOISE = SC_ACC_NOISE + 4
SC_KF_ACC_SIGMA = SC_ACC_NOISE + 5
SC_CRASH_SPEED = SC_ACC_NOISE + 6
SC_COS_CRASH_TILT = SC_ACC_NOISE + 7
SC_SETTLE = SC_ACC_NOISE + 8  # window of the settled attitude error [s]
SC_FROM_LOG = SC_ACC_NOISE + 9  # 1: the hand phase is a recording (release state below)
SC_T_RELEASE = SC_ACC_NOISE + 10
SC_REL_X = SC_ACC_NOISE + 11  # N_X values: state at release (from a log)
SC_SPIN_TIME = SC_REL_X + 17  # the spin-up lasts this long, ending at the release [s]
SC_JOLT_T = SC_SPIN_TIME + 1  # a knock while held: start [s]
SC_JOLT_DUR = SC_SPIN_TIME + 2  # its duration [s]
SC_JOLT_ACC = SC_SPIN_TIME + 3  # its peak horizontal acceleration [m/s^2] (0: none)
N_SC = SC_SPIN_TIME + 4

PROFILE_SIN2 = 0.0
PROFILE_RAMP = 1.0
PROFILE_CONSTANT = 2.0
PROFILES = {"sin2": PROFILE_SIN2, "ramp": PROFILE_RAMP, "constant": PROFILE_CONSTANT}

# ---- phases of a throw ---------------------------------------------------------
PHASE_GROUND = 0  # resting on the ground (before the grab, or after a landing)
PHASE_HAND = 1  # held and moved by the hand (kinematic)
PHASE_FLIGHT = 2  # free rigid body
PHASE_CRASHED = 3  # hit the ground too hard: frozen
