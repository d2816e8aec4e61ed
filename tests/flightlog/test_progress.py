"""Progress bars: silent off a terminal, a rich bar with rate and time left on one."""

from __future__ import annotations

import sys

import pytest

from flightlog.progress import progress, rate_text


def test_silent_when_not_a_tty(capsys: pytest.CaptureFixture[str]) -> None:
    with progress("throws", 10) as bar:
        for _ in range(10):
            bar.advance()
    assert capsys.readouterr().err == ""


def test_bar_on_a_terminal_runs_and_names_the_rate(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with progress("throws", 100) as bar:
        assert type(bar).__name__ == "_Rich"
        for _ in range(100):
            bar.advance()
    assert rate_text(412.4, "throws") == "412 throws/s"
    assert rate_text(48.2e6, "B") == "48.2 MB/s"
    assert rate_text(None, "throws") == ""
