"""Start-up: building the argument parser (``flightlog --help``) loads no heavy library.

Issue 27: the parser of every sub-command, and their help texts, are made without
importing the report, matplotlib, bokeh, rerun, dask or pandas; each command
imports what it needs when it runs.  Checked in a fresh interpreter, where nothing
else has imported them yet.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

HEAVY = ("pandas", "matplotlib", "bokeh", "rerun", "dask", "distributed", "flightlog.report")

PROBE = """
import json, sys, argparse
from cli.main import build_parser
parser = build_parser()
parser.format_help()
for action in parser._actions:
    if isinstance(action, argparse._SubParsersAction):
        for sub in action.choices.values():
            sub.format_help()
heavy = %r
print(json.dumps(sorted({h for h in heavy for m in sys.modules
                         if m == h or m.startswith(h + ".")})))
"""


def test_the_parser_and_every_help_text_import_no_heavy_library() -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE % (HEAVY,)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout) == []


def test_help_still_lists_every_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "cli.main", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    for name in ("info", "replay", "report", "simulate", "compare", "sweep", "cache"):
        assert name in out.stdout
