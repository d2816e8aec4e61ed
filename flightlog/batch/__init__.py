"""A day's logs at once: every log of a folder (or a glob) through the controller.

- :mod:`.runner` -- the batch replay (one summary table, on Dask when asked) and
  ``replay DIR/ --report OUT``;
- :mod:`.index` -- ``OUT/index.html``, the day's logs at a glance, from the runner's table;
- :mod:`flightlog.report.figures.catalog` -- the index's summary figures.
"""
