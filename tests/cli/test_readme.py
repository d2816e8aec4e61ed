"""Every code block of the README runs as written.

Python blocks run in a fresh interpreter from the repository root.  Shell
blocks: the ``flightlog`` commands in them run through this checkout's
command line in a scratch folder that sees ``sample_logs/``; the set-up parts
(a virtual environment, ``pip install``, the test suite itself) are what
``.ci/run`` runs verbatim, in a fresh copy of the repository, in README order.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(language: str) -> list[str]:
    """The README's fenced blocks of ``language``, in order."""
    return [body for lang, body in FENCE.findall(README.read_text()) if lang == language]


def test_the_readme_has_its_blocks() -> None:
    assert len(blocks("python")) >= 2
    sh = blocks("sh")
    assert "pip install ." in sh[0] and "flightlog replay" in sh[0]
    assert 'pip install -e ".[dev]"' in sh[1] and "pytest" in sh[1]
    ci = (REPO / ".ci" / "run").read_text()
    assert "README.md" in ci and "readme_command" in ci  # CI runs the two commands verbatim


@pytest.mark.parametrize("index", range(len(blocks("python"))))
def test_python_block_runs(index: int) -> None:
    code = blocks("python")[index]
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, f"README python block {index} failed:\n{code}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr


def flightlog_commands() -> list[list[str]]:
    """Each ``flightlog ...`` command of the shell blocks, as argv after the program name."""
    out: list[list[str]] = []
    for body in blocks("sh"):
        for line in body.splitlines():
            for part in line.split("&&"):
                words = shlex.split(part)
                if words and words[0].endswith("flightlog"):
                    out.append(words[1:])
    return out


@pytest.mark.parametrize("argv", flightlog_commands(), ids=lambda a: " ".join(a)[:60])
def test_shell_block_commands_run(argv: list[str], tmp_path: Path) -> None:
    (tmp_path / "sample_logs").symlink_to(REPO / "sample_logs")
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-m", "cli.main", *argv],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"flightlog {' '.join(argv)} failed:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr
    if "--report" in argv:
        report = tmp_path / argv[argv.index("--report") + 1]
        assert (report / "index.html").is_file()
        assert f"report written to {report.relative_to(tmp_path) / 'index.html'}" in proc.stdout


def test_the_documented_real_logs_variable_is_honoured(tmp_path: Path) -> None:
    """The README's FLIGHTLOG_REAL_LOGS block: a test needing the recordings skips, naming
    the folder, when the variable names an absent one (and runs when it names them)."""
    block = next(b for b in blocks("sh") if "FLIGHTLOG_REAL_LOGS=" in b)
    assert shlex.split(block)[0].startswith("FLIGHTLOG_REAL_LOGS=")
    one = "tests/flightlog/test_csv_mapping.py"
    for folder, expect in (
        (tmp_path / "absent", "skipped"),
        (
            Path(os.environ.get("FLIGHTLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs")),
            "passed",
        ),
    ):
        if expect == "passed" and not (folder / "SOURCES.md").is_file():
            continue  # no recordings on this machine: only the skip can be shown
        env = {**os.environ, "FLIGHTLOG_REAL_LOGS": str(folder), "MPLBACKEND": "Agg"}
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", "-n", "0",
             one, "-k", "ansfl_path_7"],  # -n 0: one test, no workers of its own
            cwd=REPO, env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert expect in proc.stdout, proc.stdout
        if expect == "skipped":
            assert str(folder) in proc.stdout, proc.stdout
