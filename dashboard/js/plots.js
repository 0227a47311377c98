// plots.js — uPlot charts of the dashboard. One generic builder, chart(), takes named
// curves with their own x arrays (aligned with uPlot.join), axis labels with units, an
// optional log-frequency x axis and markers (peak, loss-of-contact intervals, a reference
// level) drawn in uPlot hooks. Every chart has a live legend (hover read-out) and x zoom
// by dragging (double-click resets); charts of the same `sync` key share the cursor.
import uPlot from '../node_modules/uplot/dist/uPlot.esm.js';

export const PALETTE = ['#1f5fa8', '#d1495b', '#2a9d55', '#e08e0b', '#7b4fa6', '#0f8b8d', '#8c564b', '#c2408f', '#5d6d7e', '#6b8e23'];

const charts = new Map(); // element id → uPlot
const drawnFrom = new Map(); // element id → signature() of the spec it was last drawn from

// A hash of a number array's values (their IEEE bits; anything else as NaN).
const f64 = new Float64Array(1);
const u32 = new Uint32Array(f64.buffer);
function hashNumbers(a) {
  let h = 0x811c9dc5 ^ a.length;
  for (const v of a) {
    f64[0] = v ?? NaN;
    h = Math.imul(h ^ u32[0], 16777619);
    h = Math.imul(h ^ u32[1], 16777619);
  }
  return h >>> 0;
}

// What a chart shows, as a string: the spec with every number array replaced by its length
// and hash. The page re-renders every plot after each step of a run (the detail case, then
// the sweep); a plot whose spec did not change is left as it is (no new canvas, the zoom kept,
// and no layout forced by reading its width: a window resize is resizeAll()'s).
function signature(spec) {
  const numbers = (v) => Array.isArray(v) && v.length > 8 && typeof v.find((x) => x != null) === 'number';
  return JSON.stringify(spec, (k, v) => (numbers(v) ? `#${v.length}:${hashNumbers(v)}` : v));
}

function fmt(v, digits) {
  if (v == null || !Number.isFinite(v)) return '–';
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(3);
  return v.toFixed(digits);
}

function seriesOf(c, i, unit, digits) {
  return {
    label: c.label,
    stroke: c.color || PALETTE[i % PALETTE.length],
    width: c.width || 1.6,
    dash: c.dash,
    spanGaps: !!c.spanGaps,
    points: { show: !!c.points, size: 5, fill: c.color || PALETTE[i % PALETTE.length] },
    value: (u, v) => (v == null ? '–' : `${fmt(v, digits)} ${unit}`),
  };
}

// Saves the canvas state and clips it to the plot area: {ctx, left, top, width, height,
// px (device pixels per CSS pixel)}; the caller restores ctx.
function clipToPlot(u) {
  const { ctx } = u;
  const { left, top, width, height } = u.bbox;
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, width, height);
  ctx.clip();
  return { ctx, left, top, width, height, px: devicePixelRatio || 1 };
}

function drawMarkers(u, marks) {
  const { ctx, left, top, width, height, px } = clipToPlot(u);
  if (marks.window && Number.isFinite(marks.window.start) && Number.isFinite(marks.window.end)) {
    const x0 = u.valToPos(marks.window.start, 'x', true);
    const x1 = u.valToPos(marks.window.end, 'x', true);
    ctx.fillStyle = 'rgba(31, 95, 168, 0.07)';
    ctx.fillRect(Math.min(x0, x1), top, Math.abs(x1 - x0), height);
    ctx.strokeStyle = 'rgba(31, 95, 168, 0.5)';
    ctx.lineWidth = px;
    ctx.setLineDash([2 * px, 3 * px]);
    for (const x of [x0, x1]) {
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = 'rgba(31, 95, 168, 0.9)';
    ctx.font = `${11 * px}px sans-serif`;
    ctx.textAlign = 'right';
    ctx.textBaseline = 'top';
    ctx.fillText(marks.window.text || 'analysis window', Math.max(x0, x1) - 4 * px, top + 4 * px);
  }
  for (const iv of marks.intervals || []) {
    const x0 = u.valToPos(iv.start, 'x', true);
    const x1 = u.valToPos(iv.end, 'x', true);
    ctx.fillStyle = 'rgba(209, 73, 91, 0.16)';
    ctx.fillRect(Math.min(x0, x1), top, Math.max(Math.abs(x1 - x0), px), height);
  }
  if (Number.isFinite(marks.hline)) {
    const y = u.valToPos(marks.hline, 'y', true);
    ctx.strokeStyle = '#777';
    ctx.setLineDash([4 * px, 4 * px]);
    ctx.lineWidth = px;
    ctx.beginPath();
    ctx.moveTo(left, y);
    ctx.lineTo(left + width, y);
    ctx.stroke();
    ctx.setLineDash([]);
  }
  for (const p of marks.points || []) drawPoint(u, p, '#9fd3ff', px);
  if (marks.peak) drawPoint(u, marks.peak, '#ffd23f', px);
  ctx.restore();
}

// A labelled point (the peak, P2): a filled circle and its text beside it, inside the plot.
function drawPoint(u, p, fill, px) {
  if (!Number.isFinite(p.x) || !Number.isFinite(p.y)) return;
  const { ctx } = u;
  const { left, top, width } = u.bbox;
  const x = u.valToPos(p.x, 'x', true);
  const y = u.valToPos(p.y, 'y', true);
  ctx.strokeStyle = '#111';
  ctx.fillStyle = fill;
  ctx.lineWidth = 1.5 * px;
  ctx.beginPath();
  ctx.arc(x, y, 5 * px, 0, 2 * Math.PI);
  ctx.fill();
  ctx.stroke();
  ctx.fillStyle = '#111';
  ctx.font = `${12 * px}px sans-serif`;
  ctx.textAlign = 'left';
  ctx.textBaseline = 'alphabetic';
  const text = p.text || '';
  const tw = ctx.measureText(text).width;
  const tx = x + 8 * px + tw > left + width ? x - 8 * px - tw : x + 8 * px;
  ctx.fillText(text, tx, Math.max(top + 12 * px, y - 6 * px));
}

// A tick of a log axis, small or large values in powers of ten ("1e-9", "2e-9").
function logTick(v) {
  if (v == null || !Number.isFinite(v)) return '';
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-2 || a >= 1e5) ? v.toExponential(0).replace('e+', 'e') : String(v);
}

// The x scale of a chart that opens on [lo, hi] of its data: uPlot ranges x to the whole
// data when it autoscales (on creation and on a double-click, also one forwarded by a
// synced chart), and that case alone becomes [lo, hi]; a drag zoom keeps what was dragged.
function openOn(range, xs) {
  if (!Array.isArray(range) || !xs.length) return {};
  const [first, last] = [xs[0], xs[xs.length - 1]];
  return { range: (u, min, max) => (min === first && max === last ? [Math.max(first, range[0]), Math.min(last, range[1])] : [min, max]) };
}

// spec: {title, x: {label, log, range: [lo, hi] to open on}, y: {label, unit, digits, invert, log}, curves: [{label, x, y,
// color, dash, points}], marks: {peak: {x, y, text}, points: [{x, y, text}], intervals:
// [{start, end}], hline, window: {start, end, text}},
// sync, height, empty: the note shown without data ('' for none)}. Returns the uPlot, or
// null without data. A spec equal to the one the chart was last drawn from (signature())
// leaves it as it is.
export function chart(el, spec) {
  const sig = signature(spec);
  if (drawnFrom.get(el.id) === sig) return charts.get(el.id) || null;
  drawnFrom.set(el.id, sig);
  const old = charts.get(el.id);
  if (old) old.destroy();
  charts.delete(el.id);
  el.uplot = null;
  el.replaceChildren();
  const curves = (spec.curves || []).filter((c) => Array.isArray(c.x) && Array.isArray(c.y) && c.x.length > 0);
  if (curves.length === 0) {
    if (spec.empty !== '') {
      const p = document.createElement('p');
      p.className = 'empty';
      p.textContent = spec.empty || 'Nothing to draw for this run.';
      el.append(p);
    }
    el.dataset.drawn = 'false';
    return null;
  }
  const tables = curves.map((c) => {
    const idx = c.x.map((_, i) => i).filter((i) => Number.isFinite(c.x[i]) && (!spec.x.log || c.x[i] > 0));
    idx.sort((a, b) => c.x[a] - c.x[b]);
    const ok = (v) => Number.isFinite(v) && (!spec.y.log || v > 0);
    return [idx.map((i) => c.x[i]), idx.map((i) => (ok(c.y[i]) ? c.y[i] : null))];
  });
  const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
  const yDigits = spec.y.digits ?? 2;
  const xDigits = spec.x.digits ?? 3;
  const marks = spec.marks || {};
  const opts = {
    title: spec.title,
    width: Math.max(280, el.clientWidth || 600),
    height: spec.height || 260,
    cursor: { drag: { x: true, y: false, setScale: true }, sync: spec.sync ? { key: spec.sync } : undefined },
    legend: { live: true },
    scales: {
      x: spec.x.log ? { time: false, distr: 3, log: 10 } : { time: false, ...openOn(spec.x.range, data[0]) },
      y: spec.y.log ? { distr: 3, log: 10 } : { dir: spec.y.invert ? -1 : 1 },
    },
    axes: [
      { label: spec.x.label, stroke: '#333', grid: { stroke: '#e6e6e6' }, ticks: { stroke: '#ccc' } },
      { label: spec.y.label, stroke: '#333', grid: { stroke: '#e6e6e6' }, ticks: { stroke: '#ccc' }, size: 60, ...(spec.y.log ? { values: (u, splits) => splits.map(logTick) } : {}) },
    ],
    series: [
      { label: spec.x.label, value: (u, v) => (v == null ? '–' : `${fmt(v, xDigits)} ${spec.x.unit || ''}`) },
      ...curves.map((c, i) => seriesOf(c, i, spec.y.unit || '', yDigits)),
    ],
    hooks: { draw: [(u) => drawMarkers(u, marks)] },
  };
  const u = new uPlot(opts, data, el);
  charts.set(el.id, u);
  el.uplot = u; // for the end-to-end test (scales after a zoom)
  el.dataset.drawn = 'true';
  return u;
}

export function resizeAll() {
  for (const [id, u] of charts) {
    const el = document.getElementById(id);
    if (el && el.clientWidth) u.setSize({ width: el.clientWidth, height: u.height });
  }
}

// The strip chart's sections: alternate ones shaded (under the grid and the points, so
// each reads as a band of the line) ...
function shadeSections(u, sections) {
  const { ctx, top, height } = clipToPlot(u);
  ctx.fillStyle = 'rgba(20, 50, 79, 0.05)';
  sections.forEach((s, i) => {
    if (i % 2 === 0) return;
    const x0 = u.valToPos(s.start_m, 'x', true);
    ctx.fillRect(x0, top, u.valToPos(s.end_m, 'x', true) - x0, height);
  });
  ctx.restore();
}

// ... and, over the grid, their boundaries (dashed) and labels at the top of the plot
// ("S3 · 160 km/h"), cut to the section's width.
function markSections(u, sections) {
  const { ctx, left, top, height, px } = clipToPlot(u);
  ctx.font = `${11 * px}px sans-serif`;
  ctx.textBaseline = 'top';
  ctx.textAlign = 'left';
  sections.forEach((s, i) => {
    const x0 = u.valToPos(s.start_m, 'x', true);
    const x1 = u.valToPos(s.end_m, 'x', true);
    ctx.strokeStyle = '#6b7885';
    ctx.lineWidth = 1.2 * px;
    ctx.setLineDash([5 * px, 4 * px]);
    for (const x of i === 0 ? [x0, x1] : [x1]) {
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    const room = x1 - Math.max(x0, left) - 8 * px;
    if (room > 20 * px) {
      let t = s.label;
      while (t.length > 1 && ctx.measureText(t).width > room) t = `${t.slice(0, -2)}…`;
      ctx.fillStyle = '#14324f';
      ctx.fillText(t, Math.max(x0, left) + 4 * px, top + 4 * px);
    }
  });
  ctx.restore();
}

// The y scales of the strip chart reach this much above their highest point: room for the
// section labels.
const HEADROOM = 1.3;

// The strip chart of a line: spec {x: [line chainage, m], ratio: [...], excess: [...],
// sections: [{start_m, end_m, label}], names: [joint label per point], onPick(i), height}.
// Peak force ratio on the left axis, level excess on the right one, one point per joint;
// a click picks the joint nearest to the cursor.
export function stripChart(el, spec) {
  drawnFrom.delete(el.id);
  const old = charts.get(el.id);
  if (old) old.destroy();
  charts.delete(el.id);
  el.replaceChildren();
  const end = spec.sections.length ? spec.sections[spec.sections.length - 1].end_m : Math.max(1, ...spec.x);
  // filled dots for the ratio, larger open rings for the excess: a joint's two points may
  // coincide, and the dot then shows inside the ring
  const pointSeries = (label, stroke, scale, unit, digits, shape) => ({
    label,
    scale,
    stroke,
    width: 0,
    paths: () => null,
    points: { show: true, size: shape === 'open' ? 13 : 8, width: 1.8, stroke, fill: shape === 'open' ? 'rgba(0, 0, 0, 0)' : stroke },
    value: (u, v) => (v == null ? '–' : `${fmt(v, digits)}${unit ? ` ${unit}` : ''}`),
  });
  const opts = {
    width: Math.max(280, el.clientWidth || 800),
    height: spec.height || 300,
    cursor: { drag: { x: true, y: false, setScale: true }, points: { size: 12 } },
    legend: { live: true },
    scales: { x: { time: false, range: (u, min, max) => (min === spec.x[0] && max === spec.x[spec.x.length - 1] ? [0, end] : [min, max]) }, ratio: { range: (u, min, max) => [0, Math.max(1, max) * HEADROOM] }, excess: { range: (u, min, max) => [Math.min(0, min) * HEADROOM, Math.max(1, max) * HEADROOM] } },
    axes: [
      { label: 'line chainage (m): the sections end to end, in the order of the inventory', stroke: '#333', grid: { stroke: '#e6e6e6' }, ticks: { stroke: '#ccc' } },
      { scale: 'ratio', label: 'peak force / static wheel load (–)', stroke: '#1f5fa8', grid: { stroke: '#e6e6e6' }, ticks: { stroke: '#ccc' }, size: 60 },
      { scale: 'excess', side: 1, label: 'level excess over rolling noise (dB(A))', stroke: '#d1495b', grid: { show: false }, ticks: { stroke: '#ccc' }, size: 60 },
    ],
    series: [
      { label: 'joint', value: (u, v, sid, i) => (i == null || spec.names[i] == null ? '–' : spec.names[i]) },
      pointSeries('peak force / static load, max over trains', '#1f5fa8', 'ratio', '', 3, 'filled'),
      pointSeries('level excess, max over trains', '#d1495b', 'excess', 'dB(A)', 1, 'open'),
    ],
    hooks: { drawClear: [(u) => shadeSections(u, spec.sections)], drawAxes: [(u) => markSections(u, spec.sections)] },
  };
  const u = new uPlot(opts, [spec.x, spec.ratio, spec.excess], el);
  u.over.style.cursor = 'pointer';
  // a click (not the end of a drag zoom) opens the joint under the cursor
  let down = null;
  u.over.addEventListener('mousedown', (e) => (down = [e.clientX, e.clientY]));
  u.over.addEventListener('click', (e) => {
    const moved = down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4;
    if (!moved && u.cursor.idx != null && spec.onPick) spec.onPick(u.cursor.idx);
  });
  charts.set(el.id, u);
  el.uplot = u;
  el.dataset.drawn = 'true';
  return u;
}
