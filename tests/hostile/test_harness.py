"""The harness itself: it must catch what it promises to catch."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.hostile.harness import (
    CliResult,
    assert_clean_failure,
    assert_unchanged,
    run_cli,
    snapshot,
)


def test_a_missing_file_is_one_clean_line(tmp_path: Path) -> None:
    before = snapshot(tmp_path)
    result = run_cli(["info", str(tmp_path / "nope.mcap")], cwd=tmp_path)
    assert_clean_failure(result, names="nope.mcap")
    assert_unchanged(tmp_path, before)


def test_the_checks_fail_on_what_they_forbid(tmp_path: Path) -> None:
    ok = CliResult(("x",), 0, "", "", 0.0)
    with pytest.raises(AssertionError, match="expected a failure"):
        assert_clean_failure(ok)
    tb = CliResult(("x",), 1, "", "Traceback (most recent call last):\n  boom\n", 0.0)
    with pytest.raises(AssertionError, match="traceback"):
        assert_clean_failure(tb)
    two = CliResult(("x",), 2, "", "error: a\nerror: b\n", 0.0)
    with pytest.raises(AssertionError, match="one error line"):
        assert_clean_failure(two)
    before = snapshot(tmp_path)
    (tmp_path / "stray.tmp").write_text("x")
    with pytest.raises(AssertionError, match=r"stray\.tmp"):
        assert_unchanged(tmp_path, before)
    assert_unchanged(tmp_path, before, allowed=["stray.tmp"])
