"""Shared fixtures: the real recordings, matplotlib on Agg; the collector off the imports."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = Path(os.environ.get("FLIGHTLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
SAMPLE_LOGS = REPO / "sample_logs"


def pytest_collection_finish(session: pytest.Session) -> None:
    """Freeze what collecting imported (numpy, pandas, numba, matplotlib, the tests):
    each test process keeps it to the end, and full collections would traverse it
    again and again, as a command's would (:func:`cli.common.loading`)."""
    gc.freeze()


@pytest.fixture(scope="session")
def real_logs() -> Path:
    """``../shared/real_logs`` (or $FLIGHTLOG_REAL_LOGS); skips when absent."""
    if not (REAL_LOGS / "SOURCES.md").is_file():
        pytest.skip(f"real recordings not available: {REAL_LOGS} is absent (see shared/real_logs)")
    return REAL_LOGS


@pytest.fixture(autouse=True)
def _close_figures() -> object:
    yield
    import matplotlib.pyplot as plt

    plt.close("all")
