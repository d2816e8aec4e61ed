"""The built-in throws: the paper's two tests (section VII) and a throw that fails.

:func:`load_scenario` takes a built-in name or the path of a TOML scenario.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from controller.errors import ParameterError
from plant.scenario import Hand, Pilot, Scenario, tilted


def paper_test_1() -> Scenario:
    """Section VII.A, "first launching test: single axis rotation" (Figs. 5-15).

    Where each number comes from (P: the paper; S: SPEC's AR.Drone values or
    readings; C: our choice, and why):

    * on the ground from t = 0 with every initial condition zero, grabbed at
      ``t_grab = 4`` s (P: "At t ~ 4s, an operator grabs the vehicle");
    * ``t_lift = 1.5`` s to the hold point, held tilted 15 deg about the body
      diagonal (C: the paper says the vehicle "starts its launching far from the
      reference in the x and y axes", Figs. 11-13; 15 deg makes q_1, q_2 swing by
      +-0.13 and is corrected "aggressively" at thrust, Fig. 12);
    * the yaw spin-up starts ``spin_time = 1.6`` s before the release and reaches
      ``spin = 7`` rad/s about body z (P: "launching the vehicle ... smoothly
      rotating over its z (yaw) axis", two complete rotations, Figs. 10, 13, 14;
      C: the rotation starts in the hand because the AR.Drone cannot stop a
      faster spin in time: its yaw authority is c_tau F / J_zz ~ 16 rad/s^2 at
      the thrust of the recovery, so two turns in the air alone would hold the
      handover until ~9 s; with this profile q_j changes sign at 7.85 s, P: "around
      t ~ 8s", Fig. 8, and the vehicle ends two turns from where it started);
    * the push ``t_push = 6.9`` s, 0.4 s of ``sin^2`` acceleration peaking at
      ``push_acc = 28`` m/s^2 towards (0.3, 0, 1): the launch is detected at
      7.01 s (P: "launch it at t ~ 7s") and the release is at 7.3 s, when the
      free fall begins (P: "7.3s < t < 8.1s"); C: upward at 6.7 m/s from a
      ``release_height`` of 1.9 m (an overhead release), so the vehicle is still
      2.9 m high when the free fall ends (P: 8.1 s; the ardrone2 ESC start-up of
      1.0 s, counted from the launch detection, sets it) and has room to stop;
    * the pilot holds the identity ``q_usr`` and ``z_usr = 0.5`` m (P: "in this
      case z_usr = 0.5m") and lands from ``t_land = 14.8`` s at 0.3 m/s (C: the
      touchdown and the controller's reset then come at ~17 s, P: "At t ~ 17s the
      vertical reference lands the vehicle").

    With the default controller (seed 0): launch 7.01 s, free fall 7.305-8.020 s,
    gamma_R >= 0.5 at 8.725 s, q_d on q_j by 8.86 s, reset 17.10 s, ground
    contact 17.135 s (``tests/sim/test_paper_timeline.py``; ``flightlog simulate
    paper-test-1`` prints the comparison with the paper).
    """
    return Scenario(
        name="paper-test-1",
        description="VII.A: launched smoothly rotating about yaw, two turns, z_usr = 0.5 m",
        duration=20.0,
        hand=Hand(
            t_grab=4.0,
            t_lift=1.5,
            hold_attitude=tilted(15.0),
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
    """Section VII.B, "second launching test: multiple axis rotation" (Figs. 16-23).

    P: the paper; C: our choice, and why.  The paper gives no times for this
    test: the timeline is test 1's (C), grabbed at 4 s, pushed at 6.9 s, released
    at 7.3 s, landed from 14.8 s.  What the table of ``flightlog simulate
    paper-test-2`` calls a *result* is measured after the release on the plant's
    truth, so the tumble below happens in the air, not in the hand.

    * held tilted 20 deg about the body diagonal (C: a start far from level);
    * spun up over the last ``spin_time = 0.8`` s before the release to ``spin =
      (24, 0, 13)`` rad/s, 1560 deg/s, inside the gyro's 2000 deg/s per axis (P:
      "launched while rotating multiple times over all of its three axes, passing
      through vertical inclinations, and even pointing its propellers downwards at
      some times"; C: the rates whose free tumble, with the motors still starting,
      tips the thrust axis 137 deg from the vertical after the release (the hand's
      spin-up tips it as far before, which the table does not count), 0.35 s of
      it past 90 deg, propellers down, and turns the vehicle twice about the
      vertical before the handover; P: roll "almost 150 deg in multiple occasions",
      Fig. 21, "spins three times", Fig. 20: we found no throw that the Table I
      loop recovers with more of both, see the README);
    * pushed 0.4 s at up to ``push_acc = 40`` m/s^2 towards (0.3, 0, 1) from a
      ``release_height`` of 2.0 m (C: about 7.8 m/s upwards: a tumble that takes
      2.6 s to recover from needs that height; P: "at the end, the proposed
      algorithm successfully recovers the quadrotor").

    With the default controller (seed 0): launch 7.00 s, free fall 7.305-8.03 s,
    gamma_R >= 0.5 at 9.885 s, no ground contact until the landing.  The throw
    survives spin +-5 %, release height +-0.1 m, ESC start-up +-0.05 s, rotor lag
    12.5-17.5 ms and torque scaling +-20 % (``tests/sim/test_paper_timeline.py``).
    """
    return Scenario(
        name="paper-test-2",
        description="VII.B: rotating about all three axes, through vertical and inverted poses",
        duration=20.0,
        hand=Hand(
            t_grab=4.0,
            t_lift=1.5,
            hold_attitude=tilted(20.0),
            t_push=6.9,
            push_duration=0.4,
            push_acc=40.0,
            push_direction=(0.3, 0.0, 1.0),
            spin=(24.0, 0.0, 13.0),
            spin_time=0.8,
            release_height=2.0,
        ),
        pilot=Pilot(z_usr=0.5, t_land=14.8),
    )


def failed_low_release() -> Scenario:
    """A throw that fails: released 0.5 m above the ground, tipping over and thrown downward.

    The motors start at the push, but the ESCs' start-up time (1.0 s) is longer
    than the fall: it hits the ground tilted and fast, a crash.
    """
    return Scenario(
        name="failed-low-release",
        description="released too low (0.5 m), thrown down while rolling: crashes",
        duration=10.0,
        hand=Hand(
            t_lift=2.0,
            hold_attitude=(1.0, 0.0, 0.0, 0.0),
            t_push=7.0,
            push_duration=0.3,
            push_acc=22.0,
            push_direction=(1.0, 0.0, -0.3),
            spin=(6.0, 0.0, 2.0),
            spin_time=0.0,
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
