"""The interactive report and the batch index in a real browser (headless Chromium).

Skipped only when Chromium or Playwright is missing (``.ci/run`` installs
Chromium).  Each page is opened from ``file://`` and inspected through
BokehJS's own views: what each plot has drawn, its time range, the hover's
tooltip, and the pixels of a screenshot.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flightlog.log.synthetic import synthetic_session
from flightlog.report import Run, write_report
from flightlog.report.context import ReportContext
from flightlog.report.interactive.render import write_interactive
from flightlog.report.sources import replay_run
from flightlog.run.replay import replay
from tests.browser.browser import RENDER_TIMEOUT_MS, chromium_missing, launch, open_page

REPO = Path(__file__).resolve().parents[2]

if chromium_missing() is not None and os.environ.get("FLIGHTLOG_REQUIRE_BROWSER"):
    raise RuntimeError(f"FLIGHTLOG_REQUIRE_BROWSER is set but {chromium_missing()}")
pytestmark = pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))

PLOTS = """() => [...Bokeh.index.query(v => v.model.type === 'Figure')].map(p => {
  const lines = [...p.renderer_views.values()].filter(
    v => v.model.glyph && v.model.glyph.type === 'Line' && v.model.visible);
  const xr = p.frame.x_scale.source_range;
  return {
    lines: lines.length,
    drawn: lines.map(v => {
      const sx = v.glyph.sx, sy = v.glyph.sy; let n = 0;
      for (let i = 0; i < sx.length; i++) if (isFinite(sx[i]) && isFinite(sy[i])) n++;
      return n;
    }),
    start: xr.start, end: xr.end,
  };
})"""


TOOLTIP = """() => { const out = [];
  (function walk(root) { for (const el of root.querySelectorAll('*')) {
    if (el.classList.contains('bk-Tooltip') && el.shadowRoot) {
      const c = el.shadowRoot.querySelector('.bk-tooltip-content');
      if (c && c.innerText.trim()) out.push(c.innerText);
    }
    if (el.shadowRoot) walk(el.shadowRoot); } })(document);
  return out.join('\\n'); }"""


@pytest.fixture(scope="module")
def browser() -> Any:
    with launch() as context:
        yield context


@pytest.fixture(scope="module")
def sample_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The whole report of the closed-loop sample throw (paper test 1, MCAP)."""
    out = tmp_path_factory.mktemp("sample") / "report"
    run = replay_run(replay(REPO / "sample_logs" / "paper-test-1.mcap"))
    write_report([run], out, formats=("png",))
    return out


def _sample_duration() -> float:
    """The length of the sample throw's log [s] (the hover must land inside it)."""
    from flightlog.importers import open_log

    return open_log(REPO / "sample_logs" / "paper-test-1.mcap").duration


@pytest.fixture(scope="module")
def long_page(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Run]:
    """The interactive page of a 3-minute 1 kHz session: decimated levels and event windows."""
    tmp = tmp_path_factory.mktemp("long")
    log = tmp / "session.csv"
    synthetic_session(180.0, 1000.0).to_csv(log, index=False)
    run = replay_run(replay(log))
    return write_interactive(ReportContext((run,)), tmp, "long"), run


def test_loads_offline_without_errors_and_every_plot_draws(browser: Any, sample_report: Path):
    page, errors = open_page(browser, sample_report / "interactive.html")
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.reload()
    page.wait_for_selector("body[data-rendered]", timeout=RENDER_TIMEOUT_MS)
    plots = page.evaluate(PLOTS)
    assert errors == []
    assert [u for u in requests if not u.startswith("file://")] == []  # nothing fetched
    assert len(plots) >= 20  # every time figure's panels (no altitude-less log here)
    for i, p in enumerate(plots):
        assert p["lines"] >= 1, f"plot {i} has no line"
        assert all(n >= 1000 for n in p["drawn"]), f"plot {i} drew {p['drawn']} points"
    page.close()


def _wait_for(page: Any, predicate: str, arg: Any = None) -> None:
    """Wait up to 20 s for ``predicate`` to hold; the test's own assertions judge what follows."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    with contextlib.suppress(PlaywrightTimeout):
        page.wait_for_function(predicate, arg=arg, timeout=20_000)


RANGE = """(k) => { const p = [...Bokeh.index.query(v => v.model.type === 'Figure')][k];
  const r = p.frame.x_scale.source_range; return [r.start, r.end]; }"""


def _drag(page: Any, plot: int, f0: float, f1: float) -> None:
    """Drag across plot ``plot`` from fraction ``f0`` to ``f1`` of its data area (x box zoom).

    Returns once that plot's time range has changed (a loaded machine may take
    longer than any fixed wait to apply the zoom), or after 20 s without.
    """
    before = page.evaluate(RANGE, plot)
    box = page.evaluate(
        """(k) => { const p = [...Bokeh.index.query(v => v.model.type === 'Figure')][k];
        p.el.scrollIntoView(); const r = p.el.getBoundingClientRect(), b = p.frame.bbox;
        return [r.left + b.left, r.top + b.top, b.width, b.height]; }""",
        plot,
    )
    x, y, w, h = box
    page.mouse.move(x + f0 * w, y + h / 2)
    page.mouse.down()
    page.mouse.move(x + (f0 + f1) / 2 * w, y + h / 2, steps=4)
    page.mouse.move(x + f1 * w, y + h / 2, steps=4)
    page.mouse.up()
    a, b = before
    changed = f"(k) => {{ const r = ({RANGE})(k); return r[0] !== {a!r} || r[1] !== {b!r}; }}"
    _wait_for(page, changed, plot)
    page.wait_for_timeout(100)  # the linked plots follow in the same tick; margin for a slow one


def test_zooming_one_plot_zooms_all(browser: Any, sample_report: Path):
    page, errors = open_page(browser, sample_report / "interactive.html")
    before = page.evaluate(PLOTS)
    _drag(page, 5, 0.25, 0.5)  # a plot of the references figure
    after = page.evaluate(PLOTS)
    t0, t1 = before[0]["start"], before[0]["end"]
    expect = (t0 + 0.25 * (t1 - t0), t0 + 0.5 * (t1 - t0))
    for p in after:
        assert p["start"] == pytest.approx(expect[0], abs=0.02 * (t1 - t0))
        assert p["end"] == pytest.approx(expect[1], abs=0.02 * (t1 - t0))
    assert errors == []
    page.close()


def test_hover_answers_with_time_value_and_unit(browser: Any, sample_report: Path):
    page, _ = open_page(browser, sample_report / "interactive.html")
    xy = page.evaluate(
        """() => { const p = [...Bokeh.index.query(v => v.model.type === 'Figure')][0];
        p.el.scrollIntoView(); const r = p.el.getBoundingClientRect();
        const v = [...p.renderer_views.values()].find(v => v.model.glyph.type === 'Line');
        const i = Math.floor(v.glyph.sx.length * 0.6);
        return [r.left + v.glyph.sx[i], r.top + v.glyph.sy[i]]; }"""
    )
    page.mouse.move(xy[0] - 30, xy[1])
    page.mouse.move(xy[0], xy[1], steps=5)
    page.wait_for_function(f"({TOOLTIP})().length > 0", timeout=10_000)
    text = page.evaluate(TOOLTIP)
    assert "‖a‖" in text and "m/s²" in text
    t = float(re.search(r"t\s*:?\s*([-0-9.]+) s", text).group(1))
    assert 0.0 <= t <= _sample_duration()
    page.close()


def test_free_fall_zooms_to_its_samples(browser: Any, sample_report: Path):
    page, errors = open_page(browser, sample_report / "interactive.html")
    page.click("button:has-text('first free fall')")
    page.wait_for_function("document.getElementById('fl-status').textContent.includes('samples')")
    plots = page.evaluate(PLOTS)
    assert plots[0]["end"] - plots[0]["start"] < 4.0  # launch to recovery, as the zoomed figure
    page.evaluate("window.flightlogZoom(2.4, 2.95)")  # the free fall, 2.505-2.825 s
    dots_js = """() => [...Bokeh.index.query(v => v.model.type === 'Figure')][0].model.renderers
        .filter(r => r.glyph.type === 'Scatter' && r.visible).length"""
    _wait_for(page, f"({dots_js})() >= 1")  # drawn on the range's change, maybe late
    dots = page.evaluate(dots_js)
    assert dots >= 1  # few samples in view: each is drawn
    path = sample_report.parent / "free_fall.png"
    page.locator("#acceleration").scroll_into_view_if_needed()
    page.screenshot(path=str(path))
    assert errors == []
    page.close()


def test_screenshot_is_not_blank(browser: Any, sample_report: Path):
    from PIL import Image

    page, _ = open_page(browser, sample_report / "interactive.html")
    png = page.screenshot(full_page=False)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    not_white = (img.sum(axis=2) < 700).mean()
    assert not_white > 0.03, f"only {not_white:.1%} of the page is not white"
    orange = np.abs(img - np.array([255, 127, 14])).sum(axis=2) < 60  # the free-fall line colour
    assert orange.sum() > 50
    page.close()


def test_long_log_swaps_resolution_on_zoom(browser: Any, long_page: tuple[Path, Run]):
    path, run = long_page
    page, errors = open_page(browser, path)
    status = page.evaluate("document.getElementById('fl-status').textContent")
    assert "min/max" in status  # overview: envelopes
    a, b = next(iv for iv in run.trace.events.free_falls if iv[1] - iv[0] > 0.1)
    page.evaluate(f"window.flightlogZoom({a - 0.2}, {b + 0.2})")
    page.wait_for_function("document.getElementById('fl-status').textContent.includes('samples')")
    n = page.evaluate(
        """() => { const s = Bokeh.documents[0].get_model_by_name('fl-time');
        const p = [...Bokeh.index.query(v => v.model.type === 'Figure')][0];
        const v = [...p.renderer_views.values()].find(v => v.model.glyph.type === 'Line');
        const t = v.model.data_source.data.t; let k = 0;
        for (const x of t) if (x >= s.start && x <= s.end) k++; return k; }"""
    )
    ticks = int(np.count_nonzero((run.trace.time >= a - 0.2) & (run.trace.time <= b + 0.2)))
    assert n == ticks  # every sample in view, none dropped or repeated
    assert errors == []
    page.close()


def test_batch_index_links_open_their_reports(browser: Any, tmp_path: Path):
    from cli.main import main

    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "throw.csv").write_text(
        (REPO / "sample_logs" / "synthetic-throw.csv").read_text(), encoding="utf-8"
    )
    (logs / "broken.csv").write_text("t,acc_x\n0,zero\n", encoding="utf-8")
    out = tmp_path / "out"
    argv = ["replay", str(logs), "--report", str(out), "--workers", "1", "--allow-partial"]
    assert main(argv) == 0  # one of the two logs is broken on purpose
    page, errors = open_page(browser, out / "index.html")
    rows = page.locator("#logs tbody tr")
    assert rows.count() == 2
    broken = page.locator("#logs tbody tr", has_text="broken.csv")
    assert "unreadable" in broken.inner_text()
    page.fill("#filter", "throw")
    assert page.inner_text("#count").startswith("1 of 2")
    page.click("#logs tbody tr >> a:has-text('throw.csv')")
    page.wait_for_selector("body[data-rendered]", timeout=RENDER_TIMEOUT_MS)
    assert page.url.endswith("/throw.csv/interactive.html")
    assert len(page.evaluate(PLOTS)) >= 20
    page.go_back()
    page.click("#logs tbody tr >> a:has-text('figures')")
    page.wait_for_load_state("load")  # the click returns once the page starts loading
    assert page.url.endswith("/throw.csv/index.html")
    assert page.locator("img").count() >= 8
    assert errors == []
    page.close()
