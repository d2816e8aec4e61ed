"""Index layout of the three flat float64 arrays the compiled kernel works on.

* ``params`` (``P_*``): every gain, limit and airframe value, packed once by
  :meth:`controller.params.ControllerParams.pack`.
* ``state`` (``S_*``): the controller's memory between ticks (the two integrals
  of (40) and (46), the altitude-ramp latch of (49)-(50), the landing timer).
* a Trace row (``C_*``): every intermediate signal of one tick, named by
  :data:`TRACE_COLUMNS` (SPEC section 2).

numba freezes module-level integers as compile-time constants, so indexing by
name costs nothing.
"""

from __future__ import annotations

# ---- parameters --------------------------------------------------------------
P_ALPHA_A = 0
P_BETA_A = 1
P_ALPHA_TH = 2
P_BETA_TH = 3
P_ALPHA_OM = 4
P_BETA_OM = 5
P_ALPHA_MU = 6
P_BETA_MU = 7
P_ZETA_MU = 8
P_BETA_R = 9
P_KPZ = 10
P_KDZ = 11
P_KP = 12  # 3 values
P_KD1 = 15  # 3 values
P_KD2 = 18  # 3 values
P_MASS = 21
P_J = 22  # 3 values
P_G = 25
P_KF = 26
P_FMIN = 27
P_FMAX = 28
P_FMOTOR = 29
P_COS_MIN = 30
P_ZMIN = 31
P_VZR = 32
P_TSCALE = 33  # 3 values
P_FSCALE = 36
P_MIXINV = 37  # 16 values, row-major (4 x 4), f = M (tau_x, tau_y, tau_z, F)
P_SHORT_BLEND = 53
P_GATED_HANDOVER = 54
P_Z_LAND = 55
P_T_LAND = 56
P_V_LAND = 57
N_PARAMS = 58

# ---- state -------------------------------------------------------------------
S_STARTED = 0
S_T_PREV = 1
S_I_MU = 2  # integral in (46)
S_I_R = 3  # integral in (40)
S_TZ0 = 4  # t_z0 of (49); NaN until latched
S_Z0 = 5  # z0 of (50)
S_FF_SEEN = 6  # 'gated-handover' variant: a free fall was seen after launch
S_LAND_T = 7  # time spent landed (reset after landing, section VI)
S_RESETS = 8  # number of resets so far
S_FF_T = 9  # gated variants: net time free of the hand since the launch [s] (-1: none)
S_REARM = 10  # after a landing reset: how long the vehicle has been still [s] (-1: (46) armed)
N_STATE = 11

# ---- Trace columns -----------------------------------------------------------
TRACE_COLUMNS: tuple[str, ...] = (
    "t",
    "acc_norm",
    "gamma_a",
    "gamma_mu",
    "gamma_theta",
    "gamma_Omega",
    "gamma_R",
    "q_w",
    "q_x",
    "q_y",
    "q_z",
    "q_r_w",
    "q_r_x",
    "q_r_y",
    "q_r_z",
    "q_j_w",
    "q_j_x",
    "q_j_y",
    "q_j_z",
    "q_d_w",
    "q_d_x",
    "q_d_y",
    "q_d_z",
    "err_x",
    "err_y",
    "err_z",
    "tau_x",
    "tau_y",
    "tau_z",
    "F",
    "f_1",
    "f_2",
    "f_3",
    "f_4",
    "omega_1",
    "omega_2",
    "omega_3",
    "omega_4",
    "z",
    "z_d",
    "cos_xy",
    "z_dot",
    "gyro_x",
    "gyro_y",
    "gyro_z",
)

COLUMN_UNITS: dict[str, str] = {
    "t": "s",
    "acc_norm": "m/s^2",
    **{f"gamma_{k}": "1" for k in ("a", "mu", "theta", "Omega", "R")},
    **{f"{q}_{c}": "1" for q in ("q", "q_r", "q_j", "q_d", "q_usr") for c in "wxyz"},
    **{f"err_{c}": "rad" for c in "xyz"},
    **{f"tau_{c}": "N m" for c in "xyz"},
    "F": "N",
    **{f"f_{i}": "N" for i in range(1, 5)},
    **{f"omega_{i}": "rad/s" for i in range(1, 5)},
    "z": "m",
    "z_d": "m",
    "z_usr": "m",
    "cos_xy": "1",
    "z_dot": "m/s",
    **{f"acc_{c}": "m/s^2" for c in "xyz"},
    **{f"gyro_{c}": "rad/s" for c in "xyz"},
    "stick_roll": "1",
    "stick_pitch": "1",
    "stick_yaw": "1",
    "throttle": "1",
}
"""SI unit of every Trace column and canonical stream column (``1``: dimensionless; the
quaternions are unit quaternions, the switches and sticks fractions).  The one table:
Trace files carry it, the report and ``flightlog info`` name their units from it.  The
torques and thrusts are physical (the law's output after the actuator scaling).  Angles
are rad here and everywhere but on plots, which show degrees."""

_IDX = {name: i for i, name in enumerate(TRACE_COLUMNS)}
C_T = _IDX["t"]
C_ACC_NORM = _IDX["acc_norm"]
C_GAMMA_A = _IDX["gamma_a"]
C_GAMMA_MU = _IDX["gamma_mu"]
C_GAMMA_TH = _IDX["gamma_theta"]
C_GAMMA_OM = _IDX["gamma_Omega"]
C_GAMMA_R = _IDX["gamma_R"]
C_Q = _IDX["q_w"]
C_QR = _IDX["q_r_w"]
C_QJ = _IDX["q_j_w"]
C_QD = _IDX["q_d_w"]
C_ERR = _IDX["err_x"]
C_TAU = _IDX["tau_x"]
C_F = _IDX["F"]
C_FM = _IDX["f_1"]
C_OMEGA = _IDX["omega_1"]
C_Z = _IDX["z"]
C_ZD = _IDX["z_d"]
C_COS = _IDX["cos_xy"]
C_ZDOT = _IDX["z_dot"]
C_GYRO = _IDX["gyro_x"]
N_COLS = len(TRACE_COLUMNS)
