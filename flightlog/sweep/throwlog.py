"""Throw-mode flights as logs and reports: stage changes as log events, the paper's view beside.

ArduPilot writes its flight-mode changes (``MODE``, Throw = 18) and its status
texts (``MSG``) into its logs; :attr:`flightlog.log.types.FlightLog.events` carries
them and :attr:`flightlog.report.context.Run.log_events` draws them in every
figure.  No public ArduPilot log of a Throw-mode flight was found (see
``/work/shared/real_logs/ardupilot/SOURCES.md`` for the real logs, none in mode
18), so :func:`throw_mode_log` makes a faithful one: the ``ardupilot-throw``
contender's closed-loop flight (:mod:`sim.contenders`) with its stage changes
as a ``MODE`` event (THROW, 18) and the stage texts ArduPilot sends, and says
in its metadata that it is simulated.  :func:`paper_beside_stages` replays such
a log (or a real one) open loop through the paper's controller and writes the
figure report, the log's stage changes on the same time axis as the
controller's launch, free fall and recovery.

:func:`stage_events` and :func:`contender_runs` serve the sweep's throw replay
(``flightlog sweep SWEEP.toml --replay N``) too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from controller import ControllerParams
from flightlog.log.types import FlightLog, LogEvent
from flightlog.report.context import Run, Trajectory
from flightlog.run.to_log import result_to_log
from plant.scenario import Scenario
from sim import SimResult, simulate
from sim.contenders import ArduPilotThrow

COPTER_THROW = 18
"""ArduCopter's mode number of Throw."""

STAGE_TEXTS = {
    "Throw_Detecting": "waiting for throw",
    "Throw_Wait_Throttle_Unlimited": "throw detected - spooling motors",
    "Throw_Uprighting": "uprighting",
    "Throw_HgtStabilise": "uprighted - controlling height",
    "Throw_PosHold": "height achieved - controlling position",
}
"""Stage -> the status text ArduPilot's Throw mode sends on entering it."""


def stage_events(result: SimResult) -> list[LogEvent]:
    """A contender's stage changes as log events: a message per stage (mode THROW first).

    The list ends at a crash: a vehicle lying on the ground is in no stage, whatever
    the strategy's state machine still says."""
    out: list[LogEvent] = []
    g = result.trace.events.ground
    t_end = None if g is None or not g.crashed else (g.t_crash or g.t_contact)
    changes = [c for c in result.stage_changes() if t_end is None or c[0] <= t_end]
    ardupilot = result.contender is not None and result.contender.name == "ardupilot-throw"
    if ardupilot and changes:
        out.append(LogEvent(changes[0][0], "mode", "THROW", COPTER_THROW))
    for t, code, name in changes:
        text = STAGE_TEXTS.get(name, name) if ardupilot else name
        out.append(LogEvent(t, "message", text, code))
    return out


def throw_mode_log(
    scenario: Scenario,
    strategy: ArduPilotThrow | None = None,
    seed: int = 0,
    gps: bool = True,
    params: ControllerParams | None = None,
) -> tuple[FlightLog, SimResult]:
    """A simulated ArduPilot Throw-mode flight as a log with its MODE/MSG events."""
    res = simulate(scenario, params, seed=seed, contender=strategy or ArduPilotThrow(), gps=gps)
    log = result_to_log(res, controller=False)
    log.events = stage_events(res)
    log.metadata.source = f"simulated:{scenario.name}:ardupilot-throw"
    return log, res


def _trajectory(result: SimResult) -> Trajectory:
    pf = result.plant_frame()
    return Trajectory(
        pf["t"].to_numpy(),
        pf[["x", "y", "z"]].to_numpy(),
        pf[["q_w", "q_x", "q_y", "q_z"]].to_numpy(),
    )


SWITCH_ANOMALIES = frozenset(
    {"launch without a throw", "handover before launch", "fall after handover",
     "fall with motors off"}
)  # fmt: skip
"""Anomalies of the paper's switches (gamma_mu, gamma_a, gamma_R): a contender has none."""


def contender_runs(results: Sequence[tuple[str, SimResult]]) -> list[Run]:
    """Report runs of closed-loop results, with each contender's stages as log events.

    A contender's run carries only what applies to it: its stages (to its crash), not
    the paper's switch anomalies (:data:`SWITCH_ANOMALIES`)."""
    runs = []
    for label, r in results:
        trace = r.trace
        if r.contender is not None:
            ev = trace.events
            kept = tuple(a for a in ev.anomalies if a.kind not in SWITCH_ANOMALIES)
            trace = replace(trace, events=replace(ev, anomalies=kept))
        events = tuple(stage_events(r)) if r.contender else ()
        runs.append(Run(label, trace, _trajectory(r), events))
    return runs


def paper_beside_stages(
    log: FlightLog, out: Path, params: ControllerParams | None = None, force: bool = False
) -> Path:
    """Replay ``log`` open loop through the paper's controller; report with the log's events."""
    from flightlog.report.build import write_report
    from flightlog.report.sources import replay_run
    from flightlog.run.replay import replay_log

    result = replay_log(log, params)
    run = replay_run(result, label="paper's controller, open loop")
    title = f"{log.metadata.source}: the paper's controller beside the log's stage changes"
    return write_report([run], out, force=force, title=title).index
