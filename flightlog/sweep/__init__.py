"""Monte Carlo throw sweeps: the sweep file, its chunks, the backends and the envelope report.

::

    from flightlog.sweep import load_spec, run_chunk, run_sweep, write_report
    spec = load_spec("sample_logs/sweeps/envelope.toml")
    table = run_sweep(spec, Path("out/envelope"), run_chunk)  # local Dask cluster by default
    write_report(table, Path("out/envelope"))

Modules: :mod:`.spec` (the file format and the per-throw draws), :mod:`.chunk`
(one chunk flown by the batched closed loop of :mod:`sim`), :mod:`.backend`
(local or remote Dask), :mod:`.runner` (chunks on disk, resume), :mod:`.report`.
"""

from flightlog.sweep.backend import BackendError, dask_client
from flightlog.sweep.chunk import outcome_columns, run_chunk
from flightlog.sweep.load import load_spec
from flightlog.sweep.report import summary_table, write_report
from flightlog.sweep.runner import chunk_path, run_sweep
from flightlog.sweep.spec import Contender, SweepSpec, draw_chunk, draw_throw, parse_spec
from flightlog.sweep.tally import wilson

__all__ = [
    "BackendError",
    "Contender",
    "SweepSpec",
    "chunk_path",
    "dask_client",
    "draw_chunk",
    "draw_throw",
    "load_spec",
    "outcome_columns",
    "parse_spec",
    "run_chunk",
    "run_sweep",
    "summary_table",
    "wilson",
    "write_report",
]
