"""A report's first line is the log's verdict; a non-throw is never "recovered" in it.

``ardrone_imu.bag`` (handled by hand, motors off) makes the controller hand over at
41.162 s; before issue 22 its report and replay called that a recovery and gave an
"RMS attitude error after recovery" of 122 deg.
"""

from __future__ import annotations

import re
from pathlib import Path

from flightlog.report import write_report
from flightlog.report.marks import event_marks
from flightlog.report.metrics import run_metrics
from flightlog.report.sources import replay_run
from flightlog.run.replay import replay


def test_non_throw_report_says_what_the_log_is(real_logs: Path, tmp_path: Path) -> None:
    result = replay(real_logs / "ardrone_imu.bag")
    trace = result.trace
    assert trace.events.recoveries  # the controller's handover is still there ...
    text = trace.events.summary(thrown=False)
    assert "recovered" not in text and "a handover, not a recovery" in text
    metrics = {m.key: m for m in run_metrics(trace)}
    assert metrics["t_recovered"].value is None  # ... but it is no recovery
    assert metrics["rms_error_recovered"].value is None
    assert "no recovery" in metrics["recoveries"].label
    marks = [m for m in event_marks(trace) if m.kind in ("launch", "free_fall", "recovery")]
    assert marks and all("not a" in m.meaning for m in marks)
    assert not any("recovered" in m.label for m in marks)
    page = write_report([replay_run(result)], tmp_path / "rep").index.read_text()
    body = page[page.index("<h1>") :]
    first = re.sub(r"<[^>]+>", "", body[body.index("</h1>") + 5 :]).strip()
    assert first.startswith("verdict: handling ("), first[:200]
    assert "recovered (gamma_R" not in page
    assert "the recorded flight" in page  # an open-loop replay's outcome is the log's
