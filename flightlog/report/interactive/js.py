"""The scripts of the interactive page, as strings (BokehJS callbacks and plain page scripts).

* :data:`RANGE_CALLBACK`: a Bokeh ``CustomJS`` run whenever the shared time
  range changes (zoom, pan, reset) and once when the page is ready.  For each
  run it picks what to show (see :mod:`flightlog.report.interactive.data`): the coarsest
  min/max level with at least one pair per pixel column; zoomed past the finest
  level, that level with the full-resolution event windows spliced in.  It
  slices to the visible range plus one range of margin on each side (typed-array
  views, no copy, when one block covers it), shows a dot at every sample when
  the samples themselves are shown and few are visible, tells the 3-D view the
  visible span and writes what is shown into the status line.
* :data:`VISIBLE_CALLBACK`: keeps a line's sample dots hidden with it (legend clicks).
* :data:`PAGE_SCRIPT`: the zoom buttons and event list, and the ``data-rendered``
  stamp (milliseconds from navigation start to the first complete render of
  every plot) that the browser tests and the benchmark wait for.
* :data:`VIEW3D_SCRIPT`: a small canvas 3-D view of the trajectory (drag to
  turn, wheel to zoom, double-click to reset), written here because Bokeh has
  no 3-D plot and a WebGL library would add a dependency and size for a
  polyline, a few arrows and letters.
"""

from __future__ import annotations

SPARSE_SAMPLES = 400
"""Fewer samples than this in view (at full resolution): each sample is drawn as a dot."""

RANGE_CALLBACK = """
const a = xr.start, b = xr.end, span = Math.max(b - a, 1e-9);
const lo = a - span, hi = b + span;
function lower(t, x) {
  let l = 0, h = t.length;
  while (l < h) { const k = (l + h) >> 1; if (t[k] < x) l = k + 1; else h = k; }
  return l;
}
function view(arr, i0, i1) {
  const C = arr instanceof Float64Array ? Float64Array : Float32Array;
  return new C(arr.buffer, arr.byteOffset + i0 * C.BYTES_PER_ELEMENT, i1 - i0);
}
const status = [];
window.flightlogSparse = window.flightlogSparse || [];
for (let r = 0; r < shown.length; r++) {
  const lv = levels[r], gr = groups[r], ws = windows[r];
  let pick = lv.length - 1;
  for (let i = 0; i < lv.length; i++) { if (gr[i] <= span / px) { pick = i; break; } }
  const base = lv[pick].data;
  let parts = [[base, lower(base.t, lo), lower(base.t, hi)]];
  let full = gr[pick] === 0;
  if (!full && gr[pick] > span / px) {
    parts = [];
    let cur = lo, covered = false;
    for (const w of ws) {
      const d = w.data, t0 = d.t[0], t1 = d.t[d.t.length - 1];
      if (t1 < lo || t0 > hi) continue;
      if (t0 > cur) parts.push([base, lower(base.t, cur), lower(base.t, t0)]);
      parts.push([d, lower(d.t, Math.max(cur, t0)), lower(d.t, Math.min(hi, t1) + 1e-12)]);
      cur = t1 + 1e-12;
      if (t0 <= a && t1 >= b) covered = true;
    }
    parts.push([base, lower(base.t, cur), lower(base.t, hi)]);
    parts = parts.filter(p => p[2] > p[1]);
    full = covered;
  }
  const out = {};
  for (const key of Object.keys(base)) {
    if (parts.length === 1) {
      out[key] = view(parts[0][0][key], parts[0][1], parts[0][2]);
      continue;
    }
    let n = 0;
    for (const p of parts) n += p[2] - p[1];
    const C = base[key] instanceof Float64Array ? Float64Array : Float32Array;
    const col = new C(n);
    let o = 0;
    for (const p of parts) { col.set(view(p[0][key], p[1], p[2]), o); o += p[2] - p[1]; }
    out[key] = col;
  }
  shown[r].data = out;
  const tt = out.t, nvis = lower(tt, b) - lower(tt, a);
  const sparse = full && nvis < sparse_max;
  window.flightlogSparse[r] = sparse;
  for (const line of lines[r]) { const dot = line.tags[0]; dot.visible = line.visible && sparse; }
  const what = full ? `samples (${nvis} in view)`
    : `min/max of ${(gr[pick] * 1000).toPrecision(3)} ms groups`;
  status.push((shown.length > 1 ? labels[r] + ': ' : '') + what);
}
const el = document.getElementById('fl-status');
if (el) el.textContent = `${a.toFixed(3)} to ${b.toFixed(3)} s: ` + status.join('; ');
if (window.flightlog3d) window.flightlog3d.span(a, b);
"""

VISIBLE_CALLBACK = """
const dot = cb_obj.tags[0], run = cb_obj.tags[1];
dot.visible = cb_obj.visible && !!(window.flightlogSparse || [])[run];
"""

PAGE_SCRIPT = """
(function () {
  function doc() { return window.Bokeh && Bokeh.documents && Bokeh.documents[0]; }
  function zoom(a, b) {
    const d = doc(); if (!d) return;
    const xr = d.get_model_by_name('fl-time');
    xr.setv({start: a, end: b});
  }
  window.flightlogZoom = zoom;
  document.querySelectorAll('[data-zoom]').forEach(function (el) {
    el.addEventListener('click', function (ev) {
      ev.preventDefault();
      const s = el.getAttribute('data-zoom').split(',').map(Number);
      zoom(s[0], s[1]);
    });
  });
  const sel = document.getElementById('fl-events');
  if (sel) sel.addEventListener('change', function () {
    if (!sel.value) return;
    const s = sel.value.split(',').map(Number);
    zoom(s[0], s[1]);
  });
  function stamp() {
    const d = doc();
    if (!d) { setTimeout(stamp, 10); return; }
    const cb = d.get_model_by_name('fl-update');
    if (cb) cb.execute(d.get_model_by_name('fl-time'));
    const done = function () {
      const b = document.body;
      if (!b.dataset.rendered) b.dataset.rendered = performance.now().toFixed(1);
    };
    if (d.is_idle) done(); else d.idle.connect(done);
  }
  stamp();
})();
"""

VIEW3D_SCRIPT = """
(function () {
  const src = document.getElementById('fl-traj-data');
  const cv = document.getElementById('fl-traj');
  if (!src || !cv) return;
  const D = JSON.parse(src.textContent);
  const g = cv.getContext('2d');
  const W = cv.width, H = cv.height;
  const lo = D.low, hi = D.high;
  const c = [0, 1, 2].map(i => (lo[i] + hi[i]) / 2);
  const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  let az = -0.8, el = 0.5, zoom = 1.0, win = null;
  function P(x, y, z) {
    const s = 0.8 * Math.min(W, H) / size * zoom;
    const X = x - c[0], Y = y - c[1], Z = z - c[2];
    const ca = Math.cos(az), sa = Math.sin(az), ce = Math.cos(el), se = Math.sin(el);
    const x1 = ca * X - sa * Y, y1 = sa * X + ca * Y;
    return [W / 2 + s * x1, H / 2 - s * (ce * Z + se * y1)];
  }
  function seg(a, b, colour, w) {
    const p = P(a[0], a[1], a[2]), q = P(b[0], b[1], b[2]);
    g.strokeStyle = colour; g.lineWidth = w;
    g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke();
  }
  function path(run, i0, i1, z, colour, w) {
    g.strokeStyle = colour; g.lineWidth = w; g.beginPath();
    for (let i = i0; i < i1; i++) {
      const q = P(run.x[i], run.y[i], z === null ? run.z[i] : z);
      if (i === i0) g.moveTo(q[0], q[1]); else g.lineTo(q[0], q[1]);
    }
    g.stroke();
  }
  function lower(t, x) {
    let l = 0, h = t.length;
    while (l < h) { const k = (l + h) >> 1; if (t[k] < x) l = k + 1; else h = k; }
    return l;
  }
  function text(s, x, y, z, colour, dx) {
    const q = P(x, y, z); g.fillStyle = colour; g.fillText(s, q[0] + (dx || 0), q[1]);
  }
  function draw() {
    g.clearRect(0, 0, W, H);
    g.font = '12px system-ui, sans-serif';
    const corners = [];
    for (const i of [0, 1]) for (const j of [0, 1]) for (const k of [0, 1])
      corners.push([[lo[0], hi[0]][i], [lo[1], hi[1]][j], [lo[2], hi[2]][k]]);
    for (let m = 0; m < 8; m++) for (let n = m + 1; n < 8; n++) {
      const d = [0, 1, 2].filter(i => corners[m][i] !== corners[n][i]);
      if (d.length === 1) seg(corners[m], corners[n], '#d8d8d8', 1);
    }
    const step = D.grid;
    for (let x = Math.ceil(lo[0] / step) * step; x <= hi[0]; x += step)
      seg([x, lo[1], lo[2]], [x, hi[1], lo[2]], '#eeeeee', 1);
    for (let y = Math.ceil(lo[1] / step) * step; y <= hi[1]; y += step)
      seg([lo[0], y, lo[2]], [hi[0], y, lo[2]], '#eeeeee', 1);
    text(`x east [m] ${lo[0].toFixed(1)} to ${hi[0].toFixed(1)}`, hi[0], lo[1], lo[2], '#555', 4);
    text(`y north [m] ${lo[1].toFixed(1)} to ${hi[1].toFixed(1)}`, lo[0], hi[1], lo[2], '#555', 4);
    text(`z up [m] ${lo[2].toFixed(1)} to ${hi[2].toFixed(1)}`, lo[0], lo[1], hi[2], '#555', 4);
    for (const run of D.runs) {
      g.setLineDash(run.dash);
      const n = run.t.length;
      path(run, 0, n, lo[2], '#b0b0b0', 1);
      let i0 = 0, i1 = n;
      if (win) {
        i0 = Math.max(lower(run.t, win[0]) - 1, 0);
        i1 = Math.min(lower(run.t, win[1]) + 1, n);
      }
      const part = win && (i0 > 0 || i1 < n);
      path(run, 0, n, null, part ? 'rgba(48,48,48,0.4)' : '#303030', 1.4);
      if (part && i1 > i0) path(run, i0, i1, null, '#303030', 2.6);
      g.setLineDash([]);
      for (const f of run.frames) {
        if (win && (f.t < win[0] || f.t > win[1])) continue;
        for (let k = 0; k < 3; k++) {
          const a = D.arrow;
          const e = [f.p[0] + a * f.R[k], f.p[1] + a * f.R[3 + k], f.p[2] + a * f.R[6 + k]];
          seg(f.p, e, D.axis[k], 1.6);
        }
      }
      for (const m of run.marks) {
        const q = P(m.p[0], m.p[1], m.p[2]);
        g.fillStyle = m.colour; g.beginPath(); g.arc(q[0], q[1], 3.5, 0, 2 * Math.PI); g.fill();
        g.font = 'bold 13px system-ui, sans-serif'; g.fillText(m.letter, q[0] + 5, q[1] - 5);
        g.font = '12px system-ui, sans-serif';
      }
    }
  }
  let drag = null;
  cv.addEventListener('mousedown', e => { drag = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', () => { drag = null; });
  window.addEventListener('mousemove', e => {
    if (!drag) return;
    az += (e.clientX - drag[0]) * 0.01;
    el = Math.max(-1.5, Math.min(1.5, el + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY]; draw();
  });
  cv.addEventListener('wheel', e => {
    e.preventDefault(); zoom *= Math.exp(-e.deltaY * 0.001); draw();
  }, {passive: false});
  cv.addEventListener('dblclick', () => { az = -0.8; el = 0.5; zoom = 1.0; draw(); });
  window.flightlog3d = {span: function (a, b) { win = [a, b]; draw(); }, draw: draw};
  draw();
})();
"""
