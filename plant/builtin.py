"""The built-in throws: the paper's two tests (section VII) and a throw that fails.

:func:`load_scenario` takes a built-in name or the path of a TOML scenario.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from controller.errors import ParameterError
from plant.scenario import Hand, Pilot, Scenario


def _tilted(angle_deg: float) -> tuple[float, float, float, float]:
    """A hold attitude tilted ``angle_deg`` about the body's (1, 1, 0) diagonal (w, x, y, z)."""
    half = math.radians(angle_deg) / 2.0
    s = math.sin(half) / math.sqrt(2.0)
    return (math.cos(half), s, s, 0.0)


def paper_test_1() -> Scenario:
    """Section VII.A: launched level-ish, smoothly rotating about yaw (Figs. 5-15)."""
    return Scenario(
        name="paper-test-1",
        description="VII.A: launched smoothly rotating about yaw, two turns, z_usr = 0.5 m",
        duration=20.0,
        hand=Hand(
            t_grab=4.0,
            t_lift=1.5,
            hold_attitude=_tilted(15.0),
            t_push=6.9,
            push_duration=0.4,
            push_acc=28.0,
            push_direction=(0.3, 0.0, 1.0),
            spin=(0.0, 0.0, 7.0),
            spin_time=1.6,
            release_height=1.9,
        ),
        pilot=Pilot(z_usr=0.5, t_land=14.8),
    )


def paper_test_2() -> Scenario:
    """Section VII.B: multiple rotations about all three axes, passing upside down (Figs. 16-23)."""
    return Scenario(
        name="paper-test-2",
        description="VII.B: rotating about all three axes, through vertical and inverted poses",
        duration=20.0,
        hand=Hand(
            t_grab=4.0,
            t_lift=1.5,
            hold_attitude=_tilted(20.0),
            t_push=6.9,
            push_duration=0.4,
            push_acc=36.0,
            push_direction=(0.3, 0.0, 1.0),
            spin=(13.0, -6.0, 12.0),
            spin_time=0.8,
            release_height=2.0,
        ),
        pilot=Pilot(z_usr=0.5, t_land=14.8),
    )


def failed_low_release() -> Scenario:
    """A throw that fails: released 0.5 m above the ground, tipping over and thrown downward.

    The motors start at the push, but the ESCs' start-up time (0.5 s) is longer
    than the fall: it hits the ground tilted and fast, a crash.
    """
    return Scenario(
        name="failed-low-release",
        description="released too low (0.5 m), thrown down while rolling: crashes",
        duration=10.0,
        hand=Hand(
            push_acc=22.0,
            push_direction=(1.0, 0.0, -0.3),
            spin=(6.0, 0.0, 2.0),
            release_height=0.5,
        ),
        pilot=Pilot(t_land=9.0),
    )


BUILTIN: dict[str, Callable[[], Scenario]] = {
    "paper-test-1": paper_test_1,
    "paper-test-2": paper_test_2,
    "failed-low-release": failed_low_release,
}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a TOML scenario file."""
    key = str(name_or_path)
    if key in BUILTIN:
        return BUILTIN[key]()
    p = Path(key)
    if p.suffix.lower() == ".toml" or p.exists():
        return Scenario.from_toml(p)
    raise ParameterError(
        "scenario", f"{key!r} is neither a built-in ({', '.join(BUILTIN)}) nor a TOML file"
    )


__all__ = ["BUILTIN", "failed_low_release", "load_scenario", "paper_test_1", "paper_test_2"]
