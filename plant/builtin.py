"""The built-in throws: the paper's two tests (section VII) and a throw that fails.

:func:`load_scenario` takes a built-in name or the path of a TOML scenario.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from controller.errors import ParameterError
from plant.scenario import Hand, Pilot, Scenario


def paper_test_1() -> Scenario:
    """Section VII.A: launched horizontally, smoothly spinning about yaw.

    On the ground from t = 0 (all initial conditions zero), grabbed at 4 s,
    lifted in 2 s, launched at 7 s: a 0.3 s push, mostly horizontal, spinning up
    to 9 rad/s about body z (two turns before recovery, Figs. 10 and 13), release
    at 7.3 s and 1.6 m.  The pilot holds ``z_usr = 0.5`` m and level, identity
    ``q_usr``; lands from 16.5 s (z_usr down at 0.3 m/s, on the ground near 18 s).
    """
    return Scenario(
        name="paper-test-1",
        description="VII.A: horizontal launch, smooth spin about yaw",
        duration=20.0,
        hand=Hand(),
        pilot=Pilot(),
    )


def paper_test_2() -> Scenario:
    """Section VII.B: multiple rotations about all three axes, passing upside down.

    The same timeline as test 1, thrown upward and forward at 1.7 m while the
    body spins at (7, -6, 8) rad/s: it passes vertical and inverted poses, rolls
    past 150 deg and yaws several turns before it is recovered (Figs. 16-23).
    """
    return Scenario(
        name="paper-test-2",
        description="VII.B: multiple rotations about all three axes, upside down",
        duration=20.0,
        hand=Hand(
            push_acc=20.0,
            push_direction=(0.4, 0.0, 1.0),
            spin=(7.0, -6.0, 8.0),
            release_height=1.7,
        ),
        pilot=Pilot(),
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
