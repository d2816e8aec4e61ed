"""A run's views written together: the figure report and the rerun recording.

:func:`write_views` is what ``flightlog replay --report DIR --rerun FILE.rrd``
calls.  When both are asked for, the recording is written on a second thread
while the figures are drawn: rerun encodes and writes in native code and
numpy copies release the GIL, so on two cores the two overlap instead of
adding up.  Each output stays atomic on its own; an error in either is raised
after both have finished.
"""

from __future__ import annotations

import threading
from pathlib import Path

from flightlog.report import Run, write_report
from flightlog.rerun_export import export_rerun


def write_views(
    run: Run,
    report: Path | None = None,
    rerun: Path | None = None,
    force: bool = False,
) -> dict[str, Path]:
    """Write the report directory and/or the ``.rrd`` of ``run``.

    Returns ``{"report": <index.html>, "rerun": <.rrd>}`` for what was asked.
    """
    written: dict[str, Path] = {}
    failure: list[BaseException] = []

    def record() -> None:
        try:
            assert rerun is not None
            written["rerun"] = export_rerun(run.trace, rerun, run.trajectory)
        except BaseException as err:  # re-raised in the caller's thread
            failure.append(err)

    worker = None
    if rerun is not None and report is not None:
        worker = threading.Thread(target=record, name="flightlog-rerun-export", daemon=True)
        worker.start()
    try:
        if report is not None:
            written["report"] = write_report([run], report, force=force).index
    finally:
        if worker is not None:
            worker.join()
    if rerun is not None and worker is None:
        record()
    if failure:
        raise failure[0]
    return {k: written[k] for k in ("report", "rerun") if k in written}
