"""Every page flightlog writes keeps what a log contains inert, and shows it literally
(issue 26).

A log travels between labs, and a report is HTML built from the strings it supplies.
Here every string a ROS bag can carry holds a payload: the file name, its folder, the IMU
topic, an extra topic, the IMU's frame id, ``/rosout`` messages (name, text, file,
function), and a sweep file's name and contender labels.  Beside the bag, in the same
folder, a PX4 ULog (``tests/flightlog/ulog_synth.py``) and an ArduPilot DataFlash log
(``tests/flightlog/dataflash_synth.py``) carry payloads in their file names, their logged
texts (ULog ``L`` messages, DataFlash ``MSG``; both become the report's events) and their
parameter names (ULog ``P``, DataFlash ``PARM``).  Parameter names reach no page (the
report lists the controller's parameters, not the log's), so for them the check is that
the pages stay inert; DataFlash mode names come from the firmware's table by number,
not from the log, so they carry no payload.  Each payload would set
``window.flPwned`` if it ran: an ``onerror`` image, a ``</script><script>`` break-out, an
``<svg onload>``, a quote that ends an attribute and adds ``autofocus onfocus``.  The real
commands write the pages (``flightlog replay FOLDER/ --report``: each log's report, its
interactive page and the batch index; ``flightlog sweep``: the sweep report with its
shoot-out), then Chromium opens each one and checks that

* no payload ran (``window.flPwned`` stays undefined, also after focusing and hovering
  every element), and no element carries an event-handler attribute or a ``src=x`` that
  came from a payload;
* the text is legible: wherever a payload shows, it shows as written, never
  double-escaped (``&lt;img``) in the page, a tooltip, a label or a Bokeh model's text.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.browser.browser import chromium_missing, launch, open_page
from tests.hostile import damage as D
from tests.hostile.harness import run_cli

if chromium_missing() is not None and os.environ.get("FLIGHTLOG_REQUIRE_BROWSER"):
    raise RuntimeError(f"FLIGHTLOG_REQUIRE_BROWSER is set but {chromium_missing()}")
pytestmark = pytest.mark.skipif(chromium_missing() is not None, reason=str(chromium_missing()))

# what would run, by where it sits; none holds a "/" where it names a file or folder
IMG = "<img src=x onerror=window.flPwned=1>"
QUOTE = 'x" autofocus onfocus="window.flPwned=2" y=\''
SCRIPT = "</script><script>window.flPwned=3</script>"
SVG = "<svg onload=window.flPwned=4>"
AMP = "&amp; &lt;b&gt; a&b"  # must show as typed, not be decoded once more

FILE = f"throw {IMG}.bag"
FOLDER = f"lab {QUOTE}"
IMU_TOPIC = f"/imu{SCRIPT}"
OTHER_TOPIC = f"/cam{QUOTE}"
FRAME = f"imu{IMG}"
ROSOUT = [f"launch {IMG}", f"hand {SCRIPT}", f"gps {QUOTE}", f"mode {SVG}", f"note {AMP}"]
SWEEP_FILE = f"sweep {SVG}.toml"
ULOG_FILE = f"px4 {SVG}.ulg"
ULOG_TEXTS = [f"takeoff {IMG}", f"arm {SCRIPT}", f"ekf {QUOTE}", f"rtl {SVG}", f"note {AMP}"]
ULOG_PARAMS = {"<svg/onload=window.flPwned=5>": 1.0, "MPC&amp;X": 2.0}  # a ULog key has no space
BIN_FILE = f"copter {QUOTE}.bin"
MSG_TEXTS = [f"Throw {IMG}", f"EKF3 {SCRIPT}", f"GPS {QUOTE}", f"PreArm {SVG}", f"note {AMP}"]
PARM_NAMES = ["<img src=x>", "<b>&amp;</b>"]  # PARM names hold 16 characters
LABELS = [f"mine {IMG}", f"theirs {QUOTE}"]

PAYLOADS = [IMG, QUOTE, SCRIPT, SVG]
ESCAPED = [html.escape(p)[:14] for p in PAYLOADS]
"""How each payload's start reads once escaped: text showing it was escaped twice."""

STRINGS = """() => { const out = [];
  (function walk(root) {
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
    }
    out.push(root.body ? root.body.innerText : root.textContent);
  })(document);
  out.push(document.title);
  if (window.Bokeh) for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    for (const k of ['text', 'title', 'axis_label', 'label', 'tooltips', 'name']) {
      let v; try { v = m[k]; } catch (e) { continue; }
      if (typeof v === 'string') out.push(v);
      else if (v && typeof v.text === 'string') out.push(v.text);
      else if (Array.isArray(v)) out.push(JSON.stringify(v));
    }
  }
  return out.join('\\n'); }"""

INJECTED = """() => { const bad = [];
  (function walk(root) { for (const el of root.querySelectorAll('*')) {
    for (const a of el.attributes) {
      if (/^on/i.test(a.name) && /flPwned/.test(a.value)) bad.push(el.tagName + ' ' + a.name);
      if (a.name === 'autofocus' && el.tagName !== 'INPUT') bad.push(el.tagName + ' autofocus');
    }
    if ((el.tagName === 'IMG' || el.tagName === 'image') && el.getAttribute('src') === 'x')
      bad.push('img src=x');
    if (el.tagName === 'SCRIPT' && /^\\s*window\\.flPwned/.test(el.textContent))
      bad.push('script');
    if (el.shadowRoot) walk(el.shadowRoot); } })(document);
  return bad; }"""

POKE = """() => { for (const el of document.querySelectorAll('*')) {
    try { el.focus(); } catch (e) {}
    for (const t of ['mouseover', 'mouseenter', 'click']) {
      // a link would navigate away; a summary's click would fold its details out of sight
      if (el.tagName === 'A' || (t === 'click' && el.tagName === 'SUMMARY')) continue;
      try { el.dispatchEvent(new MouseEvent(t, {bubbles: true})); } catch (e) {}
    } } return window.flPwned; }"""


def _bag(path: Path) -> Path:
    """A thrown IMU's bag (rosbags' own writer) whose every string carries a payload."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    st = get_typestore(Stores.ROS1_NOETIC)
    T = st.types
    Hdr, Time, V3 = (
        T["std_msgs/msg/Header"],
        T["builtin_interfaces/msg/Time"],
        T["geometry_msgs/msg/Vector3"],
    )
    z9 = np.zeros(9)
    table = D.canonical_table(rate=200.0)
    with Writer(path) as w:
        imu = w.add_connection(IMU_TOPIC, "sensor_msgs/msg/Imu", typestore=st)
        cam = w.add_connection(OTHER_TOPIC, "std_msgs/msg/String", typestore=st)
        log = w.add_connection("/rosout", "rosgraph_msgs/msg/Log", typestore=st)
        marks = np.linspace(0, len(table) - 1, len(ROSOUT) + 2).astype(int)[1:-1]
        for i, r in enumerate(table.itertuples()):
            ns = D.START_NS + round(r.t * 1e9)
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            hdr = Hdr(seq=i, stamp=stamp, frame_id=FRAME)
            q = T["geometry_msgs/msg/Quaternion"](x=r.q_x, y=r.q_y, z=r.q_z, w=r.q_w)
            g = V3(x=r.gyro_x, y=r.gyro_y, z=r.gyro_z)
            a = V3(x=r.acc_x, y=r.acc_y, z=r.acc_z)
            msg = T["sensor_msgs/msg/Imu"](hdr, q, z9, g, z9, a, z9)
            w.write(imu, ns, st.serialize_ros1(msg, "sensor_msgs/msg/Imu"))
            if i % 100 == 0:
                s = T["std_msgs/msg/String"](data=f"frame {IMG}")
                w.write(cam, ns, st.serialize_ros1(s, "std_msgs/msg/String"))
            for k in np.flatnonzero(marks == i):
                text = ROSOUT[int(k)]
                m = T["rosgraph_msgs/msg/Log"](
                    header=hdr,
                    level=4,
                    name=f"/node{SVG}",
                    msg=text,
                    file=f"{QUOTE}.cpp",
                    function=SCRIPT,
                    line=7,
                    topics=[IMU_TOPIC],
                )
                w.write(log, ns, st.serialize_ros1(m, "rosgraph_msgs/msg/Log"))
    return path


def _ulog(path: Path) -> Path:
    """A thrown IMU's ULog whose logged texts and parameter names carry payloads."""
    from pyulog import ULog

    from tests.flightlog.ulog_synth import imu_log

    table = D.canonical_table(rate=200.0)
    marks = np.linspace(0, len(table) - 1, len(ULOG_TEXTS) + 2).astype(int)[1:-1]
    imu_log(
        path,
        table["t"].to_numpy(),
        table[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(),
        table[["acc_x", "acc_y", "acc_z"]].to_numpy(),
        table[["q_w", "q_x", "q_y", "q_z"]].to_numpy(),
        ULOG_PARAMS,
        [(int(i), text) for i, text in zip(marks, ULOG_TEXTS, strict=True)],
    )
    u = ULog(str(path))  # the format's own reader sees the payloads as written
    assert [m.message for m in u.logged_messages] == ULOG_TEXTS
    assert u.initial_parameters == ULOG_PARAMS
    return path


def _dataflash(path: Path) -> Path:
    """The synthetic Throw-mode DataFlash log, with payloads in MSG texts and PARM names."""
    from tests.flightlog.dataflash_synth import Writer, throw_log

    throw_log(path)
    w = Writer()  # the records below use throw_log's PARM (132) and MSG (133) types
    w.out, w.types = bytearray(), {"PARM": (132, "QNff"), "MSG": (133, "QZ")}
    for i, name in enumerate(PARM_NAMES):
        w.add("PARM", 2000, name, float(i), 0.0)
    for i, text in enumerate(MSG_TEXTS):
        assert len(text.encode()) <= 64, text
        w.add("MSG", 1_200_000 + 500_000 * i, text)
    with path.open("ab") as f:
        f.write(bytes(w.out))
    from flightlog.importers import open_log

    log = open_log(path)  # flightlog reads the payloads as written
    assert set(PARM_NAMES) <= set(log.metadata.extra["parameters"])
    assert [e.text for e in log.events if e.text in MSG_TEXTS] == MSG_TEXTS
    return path


def _report_of(reports: list[Path], name: str) -> Path:
    """The report (folder) whose page names input ``name``."""
    (hit,) = [r for r in reports if html.escape(name) in (r / "index.html").read_text()]
    return hit


@pytest.fixture(scope="module")
def browser() -> Any:
    with launch() as context:
        yield context


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every page flightlog writes, from the real commands, strings full of payloads."""
    root = tmp_path_factory.mktemp("inert")
    folder = root / "logs" / FOLDER
    folder.mkdir(parents=True)
    bag = _bag(folder / FILE)
    _ulog(folder / ULOG_FILE)
    _dataflash(folder / BIN_FILE)
    out = root / f"out {SVG}"
    replay = ["replay", str(root / "logs"), "--report", str(out), "--workers", "1"]
    result = run_cli(replay, timeout=600)  # three reports: minutes on a loaded machine
    assert result.code == 0, result.stderr
    reports = [p.parent for p in out.rglob("interactive.html")]
    assert len(reports) == 3, sorted(out.rglob("*.html"))
    sweep = root / SWEEP_FILE
    sweep.write_text(
        "throws = 8\nchunk = 8\nduration = 7.5\nlift = 2.0\nseed = 3\n[gps]\nfraction = 0.5\n"
        f"[[compare]]\nlabel = {json.dumps(LABELS[0])}\n"
        f'[[compare]]\nlabel = {json.dumps(LABELS[1])}\ncontender = "ardupilot-throw"\n'
    )
    sw = root / "sw"
    result = run_cli(["sweep", str(sweep), "--out", str(sw), "--workers", "1"], timeout=900)
    assert result.code == 0, result.stderr
    assert bag.is_file()
    ros, px4, ardu = (_report_of(reports, n) for n in (FILE, ULOG_FILE, BIN_FILE))
    return {
        "report": ros / "index.html",
        "interactive page": ros / "interactive.html",
        "PX4 report": px4 / "index.html",
        "PX4 interactive page": px4 / "interactive.html",
        "ArduPilot report": ardu / "index.html",
        "ArduPilot interactive page": ardu / "interactive.html",
        "batch index": out / "index.html",
        "sweep and shoot-out report": sw / "report" / "index.html",
    }


SHOWN = {  # strings each page must show, literally (at least these; more is fine)
    "report": [FILE, IMU_TOPIC, *ROSOUT],
    "interactive page": [FILE],
    "PX4 report": [ULOG_FILE, *ULOG_TEXTS],
    "PX4 interactive page": [ULOG_FILE],
    "ArduPilot report": [BIN_FILE, *MSG_TEXTS],
    "ArduPilot interactive page": [BIN_FILE],
    "batch index": [FILE, ULOG_FILE, BIN_FILE],
    "sweep and shoot-out report": [SWEEP_FILE.removesuffix(".toml"), *LABELS],
}


@pytest.mark.parametrize("name", list(SHOWN))
def test_every_payload_is_inert_and_legible(
    browser: Any, pages: dict[str, Path], name: str
) -> None:
    page, errors = open_page(browser, pages[name])
    try:
        assert page.evaluate("() => window.flPwned") is None, f"{name}: a payload ran"
        assert page.evaluate(INJECTED) == [], f"{name}: markup injected"
        assert page.evaluate(POKE) is None, f"{name}: a payload ran when poked"
        text = page.evaluate(STRINGS)
        for s in SHOWN[name]:
            assert s in text, f"{name} does not show {s!r} as written"
        for mark in ESCAPED:
            assert mark not in text, f"{name} shows {mark!r}: escaped twice"
        assert "&amp;amp;" not in text and "&amp;lt;" not in text, name
        assert not [e for e in errors if "flPwned" in e], errors
    finally:
        page.close()


@pytest.mark.parametrize(
    ("prefix", "texts"), [("", ROSOUT), ("PX4 ", ULOG_TEXTS), ("ArduPilot ", MSG_TEXTS)]
)
def test_the_report_shows_the_logs_own_messages_as_written(
    browser: Any, pages: dict[str, Path], prefix: str, texts: list[str]
) -> None:
    """The /rosout texts, ULog logged messages and DataFlash MSG texts are the log's
    events: each shows verbatim somewhere in the report or its interactive page (an
    ampersand entity stays the five characters typed)."""
    seen = ""
    for name in ("report", "interactive page"):
        page, _ = open_page(browser, pages[prefix + name])
        seen += page.evaluate(STRINGS)
        page.close()
    missing = [m for m in texts if m not in seen]
    assert missing == [], f"not shown as written: {missing}"


def test_the_checks_catch_a_page_that_runs_or_mangles_a_payload(
    browser: Any, tmp_path: Path
) -> None:
    """Controls: the same checks on pages that paste the payloads raw, or escape them twice,
    fail (so a pass above means something)."""
    raw = tmp_path / "raw.html"
    raw.write_text(
        f"<!doctype html><html><body><p>{IMG}</p><p>{SVG}</p>"
        f'<div title="{QUOTE}">q</div><script>var s = "{SCRIPT}";</script></body></html>'
    )
    page, _ = open_page(browser, raw)
    page.wait_for_timeout(200)
    assert page.evaluate("() => window.flPwned") is not None
    assert page.evaluate(INJECTED) != []
    page.close()
    twice = tmp_path / "twice.html"
    body = "".join(f"<p>{html.escape(html.escape(p))}</p>" for p in PAYLOADS)
    twice.write_text(f"<!doctype html><body>{body}</body>")
    page, _ = open_page(browser, twice)
    text = page.evaluate(STRINGS)
    page.close()
    assert all(mark in text for mark in ESCAPED)
