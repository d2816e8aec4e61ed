"""Figure reports: files, self-contained page, event markers, atomic output, comparisons."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection

from controller import Trace
from flightlog.errors import OutputError
from flightlog.fileio import MARKER
from flightlog.log.synthetic import synthetic_throw
from flightlog.report import (
    FIGURES,
    ReportContext,
    Run,
    Trajectory,
    write_report,
)
from flightlog.report.decimate import envelope
from flightlog.report.figures import catalog as report_figures
from flightlog.report.figures import switching as fig_switching
from flightlog.report.figures import trajectory as fig_trajectory
from flightlog.report.metrics import run_metrics
from flightlog.run.replay import replay

ALWAYS = (
    "acceleration",
    "switching",
    "references",
    "attitude",
    "euler",
    "rates_error",
    "actuation",
)


def _trace(tmp: Path, name: str = "throw.csv", with_altitude: bool = False, **kw: object) -> Trace:
    df = synthetic_throw(rate=400.0, **kw)  # type: ignore[arg-type]
    if with_altitude:
        df["z"] = 1.0 + 0.2 * np.sin(df["t"])
        df["z_dot"] = 0.2 * np.cos(df["t"])
    path = tmp / name
    df.to_csv(path, index=False)
    return replay(path).trace


@pytest.fixture(scope="module")
def trace(tmp_path_factory: pytest.TempPathFactory) -> Trace:
    return _trace(tmp_path_factory.mktemp("log"))


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory, trace: Trace) -> Path:
    out = tmp_path_factory.mktemp("rep") / "report"
    write_report([Run("paper", trace)], out, formats=("png", "svg"))
    return out


def test_figures_are_png_only_unless_svg_is_asked_for(tmp_path: Path, trace: Trace) -> None:
    out = tmp_path / "png-only"
    result = write_report([Run("paper", trace)], out)
    assert (out / "switching.png").is_file() and not list(out.glob("*.svg"))
    drawn = [f for f in result.figures if f.skipped is None]
    assert drawn and all(f.files == (f"{f.name}.png",) for f in drawn)


def test_every_figure_is_written_as_png_and_svg(report: Path) -> None:
    for name in (*ALWAYS, "free_fall_zoom"):
        for ext in ("png", "svg"):
            f = report / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    assert (report / "index.html").is_file()
    # nothing hidden but the marker that lets --force replace this folder later
    assert {p.name for p in report.iterdir() if p.name.startswith(".")} == {MARKER}


def test_figures_without_data_are_skipped_with_a_note(report: Path) -> None:
    assert not (report / "altitude.png").exists()
    assert not (report / "trajectory.png").exists()
    page = (report / "index.html").read_text()
    assert "the log has no altitude" in page
    assert "no vehicle position" in page
    figures = json.loads((report / "metrics.json").read_text())["figures"]
    assert isinstance(figures["altitude"], str) and figures["acceleration"] == [
        "acceleration.png",
        "acceleration.svg",
    ]


def test_html_is_self_contained(report: Path) -> None:
    page = (report / "index.html").read_text()
    assert "http://" not in page and "https://" not in page
    assert "<link" not in page and "<script" not in page and "@import" not in page
    srcs = re.findall(r"src=['\"]([^'\"]*)", page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    hrefs = re.findall(r"href=['\"]([^'\"]*)", page)  # anchors, and the interactive view beside
    assert all(h.startswith("#") or h == "interactive.html" for h in hrefs)
    assert len(srcs) == sum(1 for _ in report.glob("*.png"))


def test_html_shows_input_hash_parameters_and_metrics(report: Path, trace: Trace) -> None:
    page = (report / "index.html").read_text()
    assert trace.metadata["source_sha256"] in page
    assert "throw.csv" in page
    assert "gains.alpha_a" in page and "recovery time after launch" in page
    data = json.loads((report / "metrics.json").read_text())
    m = data["runs"][0]["metrics"]
    assert m["recovery_after_launch"]["value"] == pytest.approx(
        trace.events.t_recovered - trace.events.t_launch  # type: ignore[operator]
    )


def test_event_letters_and_lines_are_drawn(trace: Trace) -> None:
    assert trace.events.launches and trace.events.free_falls and trace.events.recoveries
    fig = fig_switching.switching(ReportContext((Run("paper", trace),)))
    top = fig.axes[0]
    letters = sorted(t.get_text() for t in top.texts)
    assert letters == ["a", "b", "c"]
    lines = [c for c in top.collections if isinstance(c, LineCollection)]
    assert sum(len(c.get_segments()) for c in lines) == 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("a: tossing detected") for t in legend)
    assert any(t.startswith("c: recovery achieved") for t in legend)


def test_svg_carries_the_event_letters(report: Path) -> None:
    svg = (report / "switching.svg").read_text()
    assert "tossing detected" in svg and "recovery achieved" in svg


def test_no_events_no_letters_and_no_zoom(tmp_path: Path) -> None:
    t = np.arange(600) / 200.0
    zero = np.zeros_like(t)
    df = pd.DataFrame(
        {
            "t": t,
            "acc_x": zero,
            "acc_y": zero,
            "acc_z": zero + 9.81,
            "gyro_x": zero,
            "gyro_y": zero,
            "gyro_z": zero,
            "q_w": zero + 1.0,
            "q_x": zero,
            "q_y": zero,
            "q_z": zero,
        }
    )
    df.to_csv(tmp_path / "rest.csv", index=False)
    tr = replay(tmp_path / "rest.csv").trace
    ctx = ReportContext((Run("rest", tr),))
    assert ctx.marks == []
    assert fig_switching.zoom_reason(ctx) is not None
    fig = fig_switching.switching(ctx)
    assert [t.get_text() for t in fig.axes[0].texts] == []


def test_refuses_a_non_empty_directory_unless_forced(tmp_path: Path, trace: Trace) -> None:
    out = tmp_path / "rep"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(OutputError, match="flightlog did not write"):
        write_report([Run("paper", trace)], out)
    with pytest.raises(OutputError, match="flightlog did not write"):
        write_report([Run("paper", trace)], out, force=True)  # never someone else's files
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    (out / "keep.txt").unlink()
    write_report([Run("paper", trace)], out)  # an empty folder is filled
    with pytest.raises(OutputError, match="use --force"):
        write_report([Run("paper", trace)], out)
    first = (out / "index.html").stat().st_mtime_ns
    write_report([Run("paper", trace)], out, force=True)  # flightlog's own: replaced
    assert (out / "index.html").stat().st_mtime_ns >= first and (out / MARKER).is_file()


def test_a_failure_mid_report_leaves_nothing_half_written(
    tmp_path: Path, trace: Trace, monkeypatch: pytest.MonkeyPatch
) -> None:
    def boom(ctx: ReportContext) -> object:
        raise RuntimeError("disk full")

    failing = (*FIGURES[:3], dataclasses.replace(FIGURES[3], draw=boom), *FIGURES[4:])  # type: ignore[arg-type]
    monkeypatch.setattr(report_figures, "FIGURES", failing)
    out = tmp_path / "rep"
    with pytest.raises(RuntimeError, match="disk full"):
        write_report([Run("paper", trace)], out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary directory left behind
    monkeypatch.setattr(report_figures, "FIGURES", FIGURES)
    write_report([Run("paper", trace)], out)
    before = sorted(p.name for p in out.iterdir())
    monkeypatch.setattr(report_figures, "FIGURES", failing)
    with pytest.raises(RuntimeError):
        write_report([Run("paper", trace)], out, force=True)
    assert sorted(p.name for p in out.iterdir()) == before  # the old report stays whole
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_compare_overlays_both_runs(tmp_path: Path, trace: Trace) -> None:
    other = _trace(tmp_path, "spin.csv", spin=(2.0, 0.0, 4.0))
    out = tmp_path / "cmp"
    write_report([Run("paper", trace), Run("robust", other)], out)
    page = (out / "index.html").read_text()
    assert page.count("<th>paper</th>") >= 2 and page.count("<th>robust</th>") >= 2
    fig = fig_switching.switching(ReportContext((Run("paper", trace), Run("robust", other))))
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "paper (solid)" in legend and "robust (dash-dot)" in legend
    assert "a, a′: tossing detected (γ_μ ≥ 0.5)" in legend
    letters = {t.get_text() for t in fig.axes[0].texts}
    assert {"a", "a′"} <= letters
    styles = {line.get_linestyle() for line in fig.axes[0].lines}
    assert {"-", "-."} <= styles


def test_altitude_figure_when_the_log_has_altitude(tmp_path: Path) -> None:
    tr = _trace(tmp_path, with_altitude=True)
    out = tmp_path / "rep"
    write_report([Run("alt", tr)], out, formats=("png", "svg"))
    assert (out / "altitude.png").is_file() and (out / "altitude.svg").is_file()


def test_envelope_keeps_spikes_and_extremes() -> None:
    t = np.arange(200_000) / 1000.0
    y = np.sin(t)
    y[123_457] = 50.0
    y[5] = -40.0
    y[1000:1100] = np.nan
    td, yd = envelope(t, y, 500)
    assert len(yd) <= 2 * 500 + 2
    assert np.nanmax(yd) == 50.0 and np.nanmin(yd) == -40.0
    assert np.all(np.diff(td) >= 0)
    short_t, short_y = envelope(t[:100], y[:100], 500)
    assert len(short_t) == len(short_y) == 100  # short series are drawn as they are
    _, table = envelope(t, np.stack([y, -y], axis=1), 500)
    assert table.shape[1] == 2 and np.nanmin(table[:, 1]) == -50.0


def test_long_traces_are_decimated_for_plotting(trace: Trace) -> None:
    reps = 60
    data = np.concatenate([trace.data] * reps)
    dt = float(trace.time[-1] - trace.time[0]) + 1.0 / 400.0
    data[:, 0] = np.concatenate([trace.time + k * dt for k in range(reps)])
    long = Trace.from_array(data, trace.metadata)
    fig = fig_switching.switching(ReportContext((Run("long", long),)))
    assert len(long) > 100_000
    assert max(len(line.get_xdata()) for line in fig.axes[0].lines) <= 2 * 1600 + 2  # type: ignore[arg-type]


def test_trajectory_figure_from_position_and_attitude_arrays(trace: Trace) -> None:
    t = trace.time
    pos = np.stack([0.5 * t, 0.1 * t, 1.0 + np.sin(t)], axis=1)
    traj = Trajectory(t, pos, trace.quaternion("q"))
    ctx = ReportContext((Run("sim", trace, traj),))
    assert fig_trajectory.trajectory_reason(ctx) is None
    fig = fig_trajectory.trajectory(ctx)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x east [m]" and ax.get_zlabel() == "z up [m]"  # type: ignore[attr-defined]
    assert len(ax.collections) >= 3  # one quiver per body axis
    R = fig_trajectory.rotation_matrices(np.array([[np.cos(0.5), 0, 0, np.sin(0.5)]]))
    assert R[0] @ np.array([1.0, 0, 0]) == pytest.approx([np.cos(1.0), np.sin(1.0), 0.0])
    with pytest.raises(ValueError, match="trajectory shapes"):
        Trajectory(t, pos[:, :2], trace.quaternion("q"))


def test_trajectory_is_drawn_in_the_report(tmp_path: Path, trace: Trace) -> None:
    t = trace.time
    pos = np.stack([0.3 * t, 0.0 * t, 1.0 + 0.1 * t], axis=1)
    out = tmp_path / "rep"
    write_report([Run("sim", trace, Trajectory(t, pos, trace.quaternion("q")))], out)
    assert (out / "trajectory.png").is_file()


def test_metrics_of_a_throw(trace: Trace) -> None:
    m = {x.key: x for x in run_metrics(trace)}
    assert m["launches"].value == 1
    assert m["free_fall_duration"].value == pytest.approx(0.8, abs=0.02)
    assert 0.0 <= m["rotor_saturation"].value <= 1.0  # type: ignore[operator]
    assert m["z_max"].value is None and m["z_max"].text() == "—"


def test_parallel_workers_write_the_same_report(tmp_path: Path, trace: Trace) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    write_report([Run("paper", trace)], one, workers=1, formats=("png", "svg"))
    write_report([Run("paper", trace)], two, workers=2, formats=("png", "svg"))
    names = sorted(p.name for p in one.iterdir())
    assert names == sorted(p.name for p in two.iterdir())
    for name in names:
        if name.endswith((".png", ".svg")):
            assert (one / name).read_bytes() == (two / name).read_bytes(), name


def test_ardrone_free_fall_is_zoomed_on(real_logs: Path) -> None:
    """The real AR.Drone bag: its 0.45 s free fall near t = 21.4 s is the zoomed deployment."""
    tr = replay(real_logs / "ardrone_imu.bag").trace
    m = {x.key: x.value for x in run_metrics(tr)}
    assert m["t_free_fall"] == pytest.approx(21.40, abs=0.05)
    assert m["free_fall_duration"] == pytest.approx(0.48, abs=0.05)
    ctx = ReportContext((Run("ardrone", tr),))
    span = fig_switching.zoom_span(ctx)
    assert span is not None and span[0] < 21.3 and 21.9 < span[1] < 23.5
    letters = [(m.letter, m.t) for m in ctx.marks if m.letter == "b"]
    assert any(abs(t - 21.40) < 0.05 for _, t in letters)


def test_each_figure_is_drawn_once_per_file_and_as_matplotlib_saves_it(
    tmp_path: Path, trace: Trace, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 27: ``save_figure`` lays a figure out once and renders each file once (a "none"
    layout engine made savefig draw it a second time, unseen), with the one renderer that
    measured its text for the layout (so the PNG finds every size in matplotlib's cache);
    the PNG is the one matplotlib's own ``savefig`` writes with the constrained layout
    left on."""
    import matplotlib
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.figure import Figure

    from flightlog.report.context import ReportContext
    from flightlog.report.style import DPI, RC, save_figure

    ctx = ReportContext((Run("paper", trace),))
    spec = next(s for s in report_figures.FIGURES if s.name == "switching")
    draws = []
    draw = Figure.draw

    def counted(self: Figure, renderer: object) -> None:
        draws.append(self)
        draw(self, renderer)

    renderers = []
    init = RendererAgg.__init__

    def counted_renderer(self: RendererAgg, *args: object) -> None:
        renderers.append(self)
        init(self, *args)

    with matplotlib.rc_context(RC):
        monkeypatch.setattr(Figure, "draw", counted)
        monkeypatch.setattr(RendererAgg, "__init__", counted_renderer)
        (ours,) = save_figure(spec.draw(ctx), tmp_path, "ours", ("png",))
        assert len(draws) == 1 and len(renderers) == 1
        save_figure(spec.draw(ctx), tmp_path, "both", ("png", "svg"))
        assert len(draws) == 3
        monkeypatch.setattr(Figure, "draw", draw)
        fig = spec.draw(ctx)
        theirs = tmp_path / "theirs.png"
        fig.savefig(
            theirs, dpi=DPI, metadata={"Software": "flightlog"}, pil_kwargs={"compress_level": 3}
        )
    assert ours.read_bytes() == theirs.read_bytes()


def test_prepare_leaves_the_euler_angles_for_the_figures_and_the_page(trace: Trace) -> None:
    """Issue 27: the angles are converted once, before any worker forks (the page's writer,
    started before the replay, would otherwise load the compiled conversion itself); they
    are scipy's ZYX angles of the attitude, and read-only, being shared."""
    from scipy.spatial.transform import Rotation

    from flightlog.report.build import prepare
    from flightlog.report.context import ReportContext

    ctx = ReportContext((Run("paper", trace),))
    prepare(ctx)
    assert set(ctx._euler) == {(0, "q"), (0, "q_d")}
    for prefix in ("q", "q_d"):
        angles = ctx.euler(0, prefix)
        assert angles is ctx._euler[(0, prefix)] and not angles.flags.writeable
        q = trace.quaternion(prefix)
        yaw_pitch_roll = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX")
        np.testing.assert_allclose(angles, yaw_pitch_roll[:, ::-1], atol=1e-9)
