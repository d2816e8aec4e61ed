"""Seeded random byte-level damage of every sample format ends clean: a warning with what
was lost, or one error line naming the file; never a traceback, a hang, a silent loss or a
message without the file.  A few cases per format here (each in a forked child with time
and memory limits); ``python -m tests.hostile.random_damage --cases 200`` runs hundreds.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.hostile.random_damage import BAD_CLASSES, FORMATS, run_format, warm

CASES = range(8)


@pytest.mark.parametrize("fmt", FORMATS)
def test_random_damage_ends_clean(tmp_path: Path, fmt: str) -> None:
    warm()
    rows = run_format(fmt, CASES, seed=12, tmp=tmp_path)
    bad = [r for r in rows if r["class"] in BAD_CLASSES]
    assert bad == [], "\n".join(
        f"#{r['case']} [{r['class']}] {r['damage']}: "
        f"{r.get('crash') or r.get('error') or r.get('hang')} {r.get('where', '')}"
        for r in bad
    )
    assert {r["class"] for r in rows} - {"intact", "warned", "clean", "uncounted"} == set()
