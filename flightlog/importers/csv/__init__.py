"""CSV files: the canonical layout, any layout through a column map, and PlotJuggler exports.

- :mod:`.canonical` -- the registered importer (``IMPORTER``) and the canonical layout
  (SPEC section 4);
- :mod:`.mapping` -- any layout, read through a TOML column/unit map;
- :mod:`.plotjuggler` -- PlotJuggler-style wide CSVs, one column per message field.
"""

from __future__ import annotations

import contextlib
import os
import threading
from typing import Any

SERIAL_ABOVE = 256 << 20
"""[bytes] Files larger than this are parsed on one thread.  pandas 3.1 parses a file in
parallel by mapping all of it: the mapped pages count as the process's memory, and each
thread's columns live beside the joined result.  On the 10 M-row log of issue 27 (684 MB)
that read peaks at 1.83 GB against 1.19 GB on one thread (6.0 s against 3.6 s): the
largest share of a long replay's peak, for 2.4 s.  Smaller files keep the threads."""


def read_csv(path: Any, **kwargs: Any) -> Any:
    """``pandas.read_csv`` with every number read to the float64 it was written from.

    pandas before 3.0 parses floats with its own fast routine, which is off by one unit in
    the last place for about a third of 17-digit values (a Trace or a log written with
    ``%.17g`` did not read back equal); ``float_precision="round_trip"`` is exact there
    (2.5x slower to parse).  pandas 3 parses exactly by default and deprecates the option.
    A file larger than :data:`SERIAL_ABOVE` is parsed on one thread (the same values).
    """
    import pandas as pd

    if int(pd.__version__.split(".")[0]) < 3:
        kwargs.setdefault("float_precision", "round_trip")
    with _one_thread_if_large(path):
        return pd.read_csv(path, **kwargs)


def _one_thread_if_large(path: Any) -> contextlib.AbstractContextManager[Any]:
    """pandas' ``mode.max_threads`` at 1 while ``path`` (a file larger than
    :data:`SERIAL_ABOVE`) is read, where pandas has the option (3.1 on) and the user has
    not set it.  The option is the process's: such reads take :data:`_SERIAL` in turn, so
    that two threads never leave it set."""
    import pandas as pd

    try:
        large = os.path.getsize(os.path.expanduser(path)) > SERIAL_ABOVE
    except (OSError, TypeError, ValueError):  # not a path: pandas reads it as it is
        large = False
    if not large:
        return contextlib.nullcontext()
    try:
        if pd.get_option("mode.max_threads") is not None:  # the user's choice
            return contextlib.nullcontext()
    except pd.errors.OptionError:  # pandas before 3.1 parses on one thread anyway
        return contextlib.nullcontext()
    stack = contextlib.ExitStack()
    stack.enter_context(_SERIAL)
    stack.enter_context(pd.option_context("mode.max_threads", 1))
    return stack


_SERIAL = threading.Lock()
"""Held while a large file is read on one thread (see :func:`_one_thread_if_large`)."""
