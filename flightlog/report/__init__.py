"""Paper-style figure reports of one controller run, or two compared.

::

    from flightlog.report import Run, write_report
    write_report([Run("throw", trace)], "report/")                  # flightlog report
    write_report([Run("paper-errata-gated", a), Run("paper", b)], "cmp/")  # flightlog compare

The figure set mirrors the paper's Figs. 5-23 (see :data:`figures.FIGURES`);
modules by topic: :mod:`.fig_switching` (detection), :mod:`.fig_attitude`
(quaternions, Euler), :mod:`.fig_actuation` (altitude, rates, motors),
:mod:`.fig_trajectory` (3-D path); :mod:`.metrics` and :mod:`.html` make the
page, :mod:`.decimate` keeps long logs fast; :mod:`.marks` describes every event
mark (time, letter, colour, label) once, for the figures and any other output.
"""

from flightlog.report.build import ReportResult, write_report
from flightlog.report.context import ReportContext, Run, Trajectory, unique_labels
from flightlog.report.figures import FIGURES, FigureSpec
from flightlog.report.metrics import Metric, run_metrics

__all__ = [
    "FIGURES",
    "FigureSpec",
    "Metric",
    "ReportContext",
    "ReportResult",
    "Run",
    "Trajectory",
    "run_metrics",
    "unique_labels",
    "write_report",
]
