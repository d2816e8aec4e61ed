"""CSV files: the canonical layout, any layout through a column map, and PlotJuggler exports.

- :mod:`.canonical` -- the registered importer (``IMPORTER``) and the canonical layout
  (SPEC section 4);
- :mod:`.mapping` -- any layout, read through a TOML column/unit map;
- :mod:`.plotjuggler` -- PlotJuggler-style wide CSVs, one column per message field.
"""

from __future__ import annotations

from typing import Any


def read_csv(path: Any, **kwargs: Any) -> Any:
    """``pandas.read_csv`` with every number read to the float64 it was written from.

    pandas before 3.0 parses floats with its own fast routine, which is off by one unit in
    the last place for about a third of 17-digit values (a Trace or a log written with
    ``%.17g`` did not read back equal); ``float_precision="round_trip"`` is exact there
    (2.5x slower to parse).  pandas 3 parses exactly by default and deprecates the option.
    """
    import pandas as pd

    if int(pd.__version__.split(".")[0]) < 3:
        kwargs.setdefault("float_precision", "round_trip")
    return pd.read_csv(path, **kwargs)
