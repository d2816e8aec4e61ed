"""A writer run in a forked child process: what it sent back when it ended."""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.connection import Connection


def child_result(conn: Connection, proc: mp.process.BaseProcess) -> str | None:
    """What a forked writer sent back (None: done, else its error's text), once it ended."""
    try:
        message: str | None = conn.recv()
    except EOFError:
        message = "the process writing it ended without a word"
    proc.join()
    conn.close()
    return message
