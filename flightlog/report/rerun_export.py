"""A Trace as a rerun recording (``.rrd``): the vehicle in 3-D and every signal as a series.

Written with rerun's columnar API (:func:`rerun.RecordingStream.send_columns`
with one :class:`rerun.TimeColumn`), one call per entity and block of
:data:`BLOCK_TICKS` ticks, so a 10-minute 1 kHz Trace takes a couple of seconds,
not the minutes of one ``log`` call per tick.  Entities (:data:`SERIES` for the
scalar groups):

* ``world``: ENU, z up (static ``ViewCoordinates``); ``world/vehicle``: a
  ``Transform3D`` per tick, the attitude ``q`` (rerun wants ``xyzw``) and, in
  closed loop, the position (the plant's truth; open loop: the origin, rerun's
  default, so no translation is recorded);
  ``world/vehicle/body``: a static ``Boxes3D`` the airframe's size with its
  body axes as static ``Arrows3D``; ``world/path``: the decimated path, when
  known.
* ``signals/<group>``: multi-series scalars (switches, quaternions, torque,
  thrust, motor speeds, ...), each series named and coloured as in the report.
* ``events``: a ``TextLog`` line at every launch, free-fall start and recovery.

The file is recorded under a temporary name beside the target and renamed into
place once rerun has finalised it; no viewer is spawned.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import Trace
from flightlog.fileio import atomic_path
from flightlog.report.context import Trajectory
from flightlog.report.decimate import envelope
from flightlog.report.style import COMPONENT, MOTOR, SIGNAL

FloatArray = npt.NDArray[np.float64]

BLOCK_TICKS = 100_000
"""Ticks per ``send_columns`` call (one chunk of the recording).

Sent whole, a long Trace's columns become chunks of hundreds of megabytes that rerun
copies and encodes in buffers it maps fresh from the system each time.  For 10 minutes
at 1 kHz, ``flightlog replay LOG --rerun F.rrd`` took 681 k page faults, 3.9 s of
system time and 11.7 s; in blocks of 100 k ticks, 241 k, 2.0 s and 6.7 s (issue 27).
A log shorter than a block is sent in one call per entity, as before.
"""

TIMELINE = "time"
"""The recording's timeline: seconds from the Trace's first tick (a rerun duration)."""

_XYZ = [COMPONENT[c] for c in "xyz"]
_WXYZ = [COMPONENT[c] for c in "wxyz"]

SERIES: dict[str, tuple[tuple[str, ...], tuple[str, ...], list[str]]] = {
    "switches": (
        ("gamma_mu", "gamma_a", "gamma_R", "gamma_theta", "gamma_Omega"),
        ("γ_μ", "γ_a", "γ_R", "γ_θ", "γ_Ω"),
        [SIGNAL[n] for n in ("gamma_mu", "gamma_a", "gamma_R", "gamma_theta", "gamma_Omega")],
    ),
    "acc_norm": (("acc_norm",), ("‖a‖ [m/s²]",), [SIGNAL["acc_norm"]]),
    "q": (("q_w", "q_x", "q_y", "q_z"), ("q_w", "q_x", "q_y", "q_z"), _WXYZ),
    "q_d": (("q_d_w", "q_d_x", "q_d_y", "q_d_z"), ("q_d_w", "q_d_x", "q_d_y", "q_d_z"), _WXYZ),
    "q_r": (("q_r_w", "q_r_x", "q_r_y", "q_r_z"), ("q_r_w", "q_r_x", "q_r_y", "q_r_z"), _WXYZ),
    "q_j": (("q_j_w", "q_j_x", "q_j_y", "q_j_z"), ("q_j_w", "q_j_x", "q_j_y", "q_j_z"), _WXYZ),
    "error": (("err_x", "err_y", "err_z"), ("e_x [rad]", "e_y [rad]", "e_z [rad]"), _XYZ),
    "gyro": (("gyro_x", "gyro_y", "gyro_z"), ("Ω_x [rad/s]", "Ω_y [rad/s]", "Ω_z [rad/s]"), _XYZ),
    "torque": (("tau_x", "tau_y", "tau_z"), ("τ_x [N m]", "τ_y [N m]", "τ_z [N m]"), _XYZ),
    "thrust": (("F",), ("F [N]",), [SIGNAL["F"]]),
    "rotor_thrust": (
        ("f_1", "f_2", "f_3", "f_4"),
        ("f_1 [N]", "f_2 [N]", "f_3 [N]", "f_4 [N]"),
        list(MOTOR),
    ),
    "motor_speed": (
        ("omega_1", "omega_2", "omega_3", "omega_4"),
        ("ω_1 [rad/s]", "ω_2 [rad/s]", "ω_3 [rad/s]", "ω_4 [rad/s]"),
        list(MOTOR),
    ),
    "altitude": (
        ("z", "z_d", "z_dot"),
        ("z [m]", "z_d [m]", "ż [m/s]"),
        [SIGNAL["z"], SIGNAL["z_d"], SIGNAL["z_dot"]],
    ),
}
"""``signals/<group>``: Trace columns, series names, colours."""

BOX_HALF_HEIGHT = 0.04
"""Half-height of the vehicle box [m]."""


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def _half_extent(trace: Trace) -> float:
    """Half-width of the airframe box [m]: the motors' largest lever (AR.Drone 2 when unknown)."""
    xy = trace.metadata.get("params", {}).get("airframe", {}).get("motor_xy")
    if not xy:
        return 0.18
    return float(np.max(np.abs(np.asarray(xy, dtype=np.float64))))


def _static_scene(rec: Any, rr: Any, trace: Trace, trajectory: Trajectory | None) -> None:
    half = _half_extent(trace)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "world/vehicle/body",
        rr.Boxes3D(
            half_sizes=[[half, half, BOX_HALF_HEIGHT]], colors=[(120, 120, 120)], fill_mode="solid"
        ),
        static=True,
    )
    rec.log(
        "world/vehicle/axes",
        rr.Arrows3D(
            vectors=np.eye(3) * 1.6 * half,
            colors=[_rgb(c) for c in _XYZ],
            labels=["x (forward)", "y (left)", "z (up)"],
        ),
        static=True,
    )
    if trajectory is not None:
        idx = np.arange(len(trajectory.t), dtype=np.float64)
        _, keep = envelope(idx, idx, 5000)
        rec.log(
            "world/path",
            rr.LineStrips3D([trajectory.position[keep.astype(np.int64)]], colors=[(60, 60, 60)]),
            static=True,
        )


def _series_styles(rec: Any, rr: Any, groups: Sequence[str]) -> None:
    for group in groups:
        _, names, colours = SERIES[group]
        rec.log(
            f"signals/{group}",
            rr.SeriesLines(names=list(names), colors=[_rgb(c) for c in colours]),
            static=True,
        )


def _columns(trace: Trace, names: Sequence[str]) -> FloatArray:
    """``(N, len(names))`` C-contiguous copy of Trace columns (what rerun's arrays take)."""
    out = np.empty((len(trace), len(names)))
    for j, name in enumerate(names):
        out[:, j] = trace[name]
    return out


def _events(rec: Any, rr: Any, trace: Trace) -> None:
    from flightlog.report.marks import event_meaning  # the legend's words, under the verdict

    ev = trace.events
    items = [(t, event_meaning("launch", trace)) for t in ev.launches]
    items += [(a, f"{event_meaning('free_fall', trace)}, {b - a:.3f} s") for a, b in ev.free_falls]
    items += [(t, event_meaning("recovery", trace)) for t in ev.recoveries]
    if not items:
        return
    items.sort()
    rec.send_columns(
        "events",
        indexes=[rr.TimeColumn(TIMELINE, duration=np.array([t for t, _ in items]))],
        columns=rr.TextLog.columns(text=[s for _, s in items], level=["INFO"] * len(items)),
    )


def export_rerun(
    trace: Trace,
    path: str | Path,
    trajectory: Trajectory | None = None,
    groups: Sequence[str] | None = None,
) -> Path:
    """Write ``trace`` as a rerun recording to ``path`` (``.rrd``), atomically.

    ``trajectory`` places the vehicle (closed loop); without it the box turns
    at the origin.  ``groups`` limits the ``signals/*`` series (default: all of
    :data:`SERIES`; the altitude group only when the Trace has an altitude).
    """
    import rerun as rr

    out = Path(path)
    t = trace.time
    chosen = [g for g in (groups or SERIES) if g != "altitude" or np.isfinite(trace["z"]).any()]
    q = _columns(trace, ("q_x", "q_y", "q_z", "q_w"))  # rerun's order: xyzw
    # without a trajectory the vehicle stays at the origin, rerun's default translation:
    # no column of zeros to record (and encode) per tick
    position = trajectory.at(t) if trajectory is not None else None
    rec_id = str(trace.metadata.get("source_sha256") or "flightlog")
    with atomic_path(out) as tmp:
        rec = rr.RecordingStream("flightlog", recording_id=rec_id, send_properties=False)
        # recorded in memory and written here, so a full disk or a read-only folder is an
        # OSError of this process (one line naming the file), not a log line of rerun's thread
        stream = rec.binary_stream()  # type: ignore[misc]
        with rec:
            # at least one block: a Trace without ticks still declares its columns
            ticks = range(0, max(len(t), 1), BLOCK_TICKS)
            blocks = [slice(i, i + BLOCK_TICKS) for i in ticks]
            times = [rr.TimeColumn(TIMELINE, duration=t[b]) for b in blocks]
            _static_scene(rec, rr, trace, trajectory)
            _series_styles(rec, rr, chosen)
            for b, time_col in zip(blocks, times, strict=True):
                rec.send_columns(
                    "world/vehicle",
                    indexes=[time_col],
                    columns=rr.Transform3D.columns(
                        translation=None if position is None else position[b], quaternion=q[b]
                    ),
                )
            for group in chosen:
                values = _columns(trace, SERIES[group][0])
                for b, time_col in zip(blocks, times, strict=True):
                    rec.send_columns(
                        f"signals/{group}",
                        indexes=[time_col],
                        columns=rr.Scalars.columns(scalars=values[b]),
                    )
            _events(rec, rr, trace)
        tmp.write_bytes(stream.read(flush=True) or b"")
        rec.disconnect()
    return out
