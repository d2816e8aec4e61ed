"""Paper-style figure reports of one controller run, or two compared.

::

    from flightlog.report import Run, write_report
    write_report([Run("throw", trace)], "report/")                  # flightlog report
    write_report([Run("paper-errata-gated", a), Run("paper", b)], "cmp/")  # flightlog compare

The figure set mirrors the paper's Figs. 5-23
(:data:`flightlog.report.figures.catalog.FIGURES`). The folder holds every output of a run:

- :mod:`.build` draws a whole report into a folder, atomically, from a :mod:`.context`
  (the runs and their shared axes) built from Trace files or replays (:mod:`.sources`);
- ``figures/`` -- the paper's figures by topic (detection, attitude, actuation, trajectory);
- :mod:`.html`, :mod:`.metrics`, :mod:`.paper_check` -- the page, the numbers beside the
  figures, the "paper vs this run" table;
- ``interactive/`` -- ``interactive.html``, every time figure zoomable;
- :mod:`.rerun_export` -- the rerun recording; :mod:`.views` writes it and the report together
  (:mod:`.forked`: a writer in a child process);
- :mod:`.style`, :mod:`.marks`, :mod:`.decimate` -- the shared look, the event marks of every
  output, long logs drawn fast.

The names are imported on first use (:mod:`controller.lazy_exports`): importing a light
submodule (:mod:`.forked`, :mod:`.interactive.job`) loads no matplotlib.
"""

from typing import TYPE_CHECKING

from controller.lazy_exports import install

if TYPE_CHECKING:
    from flightlog.report.build import ReportResult, write_report
    from flightlog.report.context import ReportContext, Run, Trajectory, unique_labels
    from flightlog.report.figures.catalog import FIGURES, FigureSpec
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

install(
    __name__,
    {
        "FIGURES": "flightlog.report.figures.catalog",
        "FigureSpec": "flightlog.report.figures.catalog",
        "Metric": "flightlog.report.metrics",
        "ReportContext": "flightlog.report.context",
        "ReportResult": "flightlog.report.build",
        "Run": "flightlog.report.context",
        "Trajectory": "flightlog.report.context",
        "run_metrics": "flightlog.report.metrics",
        "unique_labels": "flightlog.report.context",
        "write_report": "flightlog.report.build",
    },
)
