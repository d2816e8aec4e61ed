"""The tutorial's commands, run as written (``out/`` in a temporary folder), and the
output it shows found in what they print; the docs' reference tables against the code."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
TUTORIAL = DOCS / "tutorial.md"


def real_logs() -> Path | None:
    env = os.environ.get("FLIGHTLOG_REAL_LOGS")
    path = Path(env) if env else REPO.parent / "shared" / "real_logs"
    return path if path.is_dir() else None


def blocks(text: str) -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced block, in order."""
    return [(m[0], m[1]) for m in re.findall(r"^```(\w*)\n(.*?)^```", text, re.S | re.M)]


def steps() -> list[tuple[str, list[str]]]:
    """Each ``sh`` command with the output lines the tutorial shows right after it."""
    out: list[tuple[str, list[str]]] = []
    for lang, body in blocks(TUTORIAL.read_text()):
        if lang == "sh":
            out.append((body.strip(), []))
        elif lang == "text" and out and not out[-1][1]:
            out[-1][1].extend(line for line in body.splitlines() if line.strip())
    return out


def run(command: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    args = shlex.split(command)
    assert args[0] == "flightlog", command
    logs = real_logs()
    fixed = []
    for a in args[1:]:
        a = a.replace("out/", f"{tmp}/out/")
        if a.startswith("../shared/real_logs"):
            if logs is None:
                pytest.skip("the real recordings (../shared/real_logs) are not here")
            a = a.replace("../shared/real_logs", str(logs))
        fixed.append(a)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "cli.main", *fixed],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )


def test_the_tutorial_has_the_steps_it_describes() -> None:
    commands = [c for c, _ in steps()]
    assert len(commands) == 5
    assert any("paper-test-1.mcap --report" in c and "--out" in c for c in commands)
    assert any("ardrone_imu.bag --start 15 --end 30" in c for c in commands)


def test_the_tutorials_commands_run_and_print_what_it_shows(tmp_path: Path) -> None:
    printed: dict[str, str] = {}
    for command, shown in steps():
        if "real_logs" in command and real_logs() is None:
            continue
        proc = run(command, tmp_path)
        assert proc.returncode == 0, f"{command}\n{proc.stderr[-2000:]}"
        printed[command] = proc.stdout
        for line in shown:
            if "..." in line:  # abridged in the tutorial: its start must be there
                line = line.split("(...)")[0].split("...")[0].rstrip()
            assert line.strip() in proc.stdout, f"{command}: {line!r} not printed"
    out = tmp_path / "out" / "tutorial"
    assert (out / "paper-test-1" / "index.html").is_file()
    assert (out / "paper-test-1.mcap").is_file()
    first, again = (
        next(v for k, v in printed.items() if "paper-test-1.mcap --report" in k),
        next(v for k, v in printed.items() if k.endswith("out/tutorial/paper-test-1.mcap")),
    )
    events = lambda text: [x for x in text.splitlines() if re.match(r"(launch|free|recov)", x)]  # noqa: E731
    assert events(again) == events(first) and events(first)


def test_the_sweep_reference_lists_every_outcome_column_and_category() -> None:
    from flightlog.sweep.chunk import OUTCOME_COLUMNS
    from sim.outcome import CATEGORIES

    text = (DOCS / "reference" / "sweeps.md").read_text()
    assert all(f"`{c}`" in text for c in OUTCOME_COLUMNS)
    assert all(f"- {c}" in text for c in CATEGORIES)


def test_the_variants_table_names_every_variant() -> None:
    from controller.params import VARIANTS

    text = (DOCS / "reference" / "equations.md").read_text()
    assert all(f"`{v}`" in text for v in VARIANTS)


def test_every_page_of_the_nav_exists() -> None:
    nav = re.findall(r":\s*([\w/.-]+\.md)\s*$", (REPO / "mkdocs.yml").read_text(), re.M)
    assert len(nav) >= 12
    assert all((DOCS / p).is_file() for p in nav), [p for p in nav if not (DOCS / p).is_file()]
