"""The example notebook runs headless (nbclient + ipykernel) and shows what it promises."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "notebooks" / "example.ipynb"


def test_the_example_notebook_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    nbformat = pytest.importorskip("nbformat", reason="the dev extra's nbformat is missing")
    nbclient = pytest.importorskip("nbclient", reason="the dev extra's nbclient is missing")
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")  # jupyter_core's own migration notice
    monkeypatch.setenv("MPLBACKEND", os.environ.get("MPLBACKEND", "Agg"))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": NOTEBOOK.parent}}
    )
    client.execute()  # raises CellExecutionError on any failing cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("imu" in h and "<table>" in h for h in html)  # the FlightLog's view
    trace_html = next(h for h in html if "<svg" in h)  # the Trace's view with its figure
    assert "7.010 s" in trace_html and trace_html.count("<polyline") == 3
    texts = "".join(o.get("text", "") for o in outputs) + "".join(
        o.get("data", {}).get("text/plain", "") for o in outputs
    )
    assert "<FlightLog " in texts and "alpha_mu = 24" in texts
    assert any("image/png" in o.get("data", {}) for o in outputs)  # trace.plot()
