"""A ``flightlog`` command in a process of its own without paying a fresh interpreter's
imports each time: the test suite's fork server.

A fresh ``python -m cli.main`` spends about 2 s of CPU importing numpy, pandas, pyarrow,
numba, matplotlib and flightlog before it reads its first byte, and the hostile tests run
some hundreds of commands.  This process imports all of that once (in the environment
every such command gets), then forks one child per command: the child has its own pid,
its own limits (``RLIMIT_AS``, ``RLIMIT_FSIZE``), working folder and stdio, runs
``cli.main.main()`` as ``python -m cli.main`` does and exits with its code; the harness
waits for it with the same wall-clock limit and kills it past that.  What a fork cannot
give (an environment read at import: ``NUMBA_*``, ``XDG_CACHE_HOME``, ...) the harness
keeps for a fresh interpreter (:func:`tests.hostile.harness.run_cli` with ``env``).

The protocol, over an ``AF_UNIX`` ``SOCK_SEQPACKET`` socket (fd ``argv[1]``): the harness
sends one JSON request with the command's stdin, stdout and stderr as file descriptors
(``socket.send_fds``); this process answers ``{"pid": N}`` when the child runs and
``{"code": C}`` when it has been waited for (C < 0: killed by signal -C).
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import io
import json
import os
import resource
import socket
import sys
import traceback
from typing import Any


def preload() -> None:
    """Import what the commands import (not the kernels' compiled code: each child loads
    the cached kernels it calls, as a fresh interpreter does)."""
    import matplotlib

    matplotlib.use("Agg")
    import numba  # noqa: F401
    import numpy  # noqa: F401
    import pandas  # noqa: F401
    import pyarrow
    import pyarrow.parquet  # noqa: F401

    import cli.main  # noqa: F401
    import controller.core  # noqa: F401
    import flightlog
    import flightlog.importers
    import flightlog.run.replay  # noqa: F401


def _stdio(fd: int, mode: str, errors: str) -> io.TextIOWrapper:
    """A text stream on ``fd`` as the interpreter makes it at start-up (not a TTY here)."""
    raw = io.FileIO(fd, mode, closefd=False)
    buffered: Any = io.BufferedWriter(raw) if mode == "w" else io.BufferedReader(raw)
    return io.TextIOWrapper(buffered, encoding="utf-8", errors=errors, line_buffering=fd == 2)


def child(request: dict[str, Any], fds: list[int]) -> None:
    """Become the command: stdio, limits, folder, environment, then ``cli.main`` as
    ``__main__``; exit with its code (never returns)."""
    code = 1
    try:
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        sys.stdin = _stdio(0, "r", "strict")
        sys.stdout = _stdio(1, "w", "strict")
        sys.stderr = _stdio(2, "w", "backslashreplace")
        memory, fsize = request["memory"], request["fsize"]
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        if request["cwd"] is not None:
            os.chdir(request["cwd"])
        import cli.main

        sys.argv = [cli.main.__file__, *request["argv"]]
        try:
            raise SystemExit(cli.main.main())  # what `python -m cli.main` runs
        except SystemExit as stop:  # as the interpreter turns SystemExit into a status
            if stop.code is None:
                code = 0
            elif isinstance(stop.code, int):
                code = stop.code & 0xFF
            else:
                print(stop.code, file=sys.stderr)
                code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
        atexit._run_exitfuncs()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
    finally:
        os._exit(code)


def serve(sock: socket.socket) -> None:
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(sock, 1 << 20, 3)
        except (ConnectionError, OSError):
            return
        if not message:  # the harness closed its end
            return
        request = json.loads(message)
        pid = os.fork()
        if pid == 0:
            sock.close()
            child(request, fds)
        for fd in fds:
            os.close(fd)
        sock.send(json.dumps({"pid": pid}).encode())
        _, status = os.waitpid(pid, 0)
        sock.send(json.dumps({"code": os.waitstatus_to_exitcode(status)}).encode())


def main() -> None:
    sock = socket.socket(fileno=int(sys.argv[1]))
    preload()
    gc.freeze()  # each child's collections skip what it inherits (as cli.common.loading)
    sock.send(b'{"ready": true}')
    serve(sock)


if __name__ == "__main__":
    main()
