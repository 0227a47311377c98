// app.js — the dashboard controller. One "run" is two requests built from the form: the
// detail case (one speed, with history and geometry) sent synchronously to v1/predict, and,
// when the speed sweep is on, the same joint over a list of speeds (no history) sent as a
// job to v1/predictions with a progress bar and a cancel button. Pinned runs stay on every
// plot, dashed, for comparison. The whole view (form values that differ from the defaults,
// the pinned runs) lives in the URL fragment, so a link reproduces it.
import { ApiError, getToken, predict, presets, setToken, startJob } from './api.js';
import { DEFAULTS, FAMILY_FIELDS, PROFILE_EXAMPLE, TRACK_FIELDS, TRACK_PARAMETERS, assignColours, buildRequest, decodeView, describe, encodeView, fieldForPointer, impactSpan, inWords, normalise, sweepSpeeds } from './model.js';
import { contactLossTotal, historyCsv, spectraCsv, summaryCsv } from './export.js';
import { PALETTE, chart, resizeAll } from './plots.js';
import { $, download } from './dom.js';
const form = $('form');
const DASHES = [undefined, [7, 4], [2, 3], [10, 3, 2, 3], [4, 2], [12, 6]];

const app = {
  current: null, // {state, label, detail, sweep, requests}
  pins: [],
  job: null,
  token: 0,
  caps: { radiation: true, analysis: true, train: true, receptance: false }, // what this server accepts
};
window.railimpactDashboard = app; // for the end-to-end test and for curious users

// ---------- form <-> state ----------

// The track-parameter fields (model.js TRACK_FIELDS): pad, sleeper and ballast in the
// track box, the rail's in its folded box; placeholders are Table 1 once the presets load.
function buildTrackFields() {
  const box = $('track-params');
  const rail = $('rail-params');
  for (const [key, group, , label, unit] of TRACK_FIELDS) {
    const row = document.createElement('label');
    row.className = 'row';
    const input = document.createElement('input');
    Object.assign(input, { name: key, type: 'text', inputMode: 'decimal' });
    input.dataset.field = key;
    const u = document.createElement('span');
    u.className = 'unit';
    u.textContent = unit;
    row.append(`${label} `, input, u);
    if (group === 'rail') rail.append(row);
    else box.insertBefore(row, rail);
  }
}

function readForm() {
  const raw = {};
  for (const k of Object.keys(DEFAULTS)) {
    const el = form.elements[k];
    if (!el) continue;
    raw[k] = el.type === 'checkbox' ? el.checked : el.value;
  }
  return normalise(raw);
}

function writeForm(s) {
  for (const k of Object.keys(DEFAULTS)) {
    const el = form.elements[k];
    if (!el) continue;
    if (el.type === 'checkbox') el.checked = !!s[k];
    else {
      const v = typeof s[k] === 'number' && Number.isNaN(s[k]) ? '' : String(s[k]);
      if (el.tagName === 'SELECT' && ![...el.options].some((o) => o.value === v)) el.add(new Option(v, v));
      el.value = v;
    }
  }
  syncVisibility();
  showOrigin();
}

// Where the view came from (a joint opened from the inventory page), above the cards.
function showOrigin() {
  const t = form.elements.origin.value;
  $('origin-text').textContent = t;
  $('origin').hidden = t === '';
}

function syncVisibility() {
  const t = form.elements.type.value;
  form.querySelector('.only-geom').hidden = t === 'profile';
  form.querySelector('.only-dipped').hidden = t !== 'dipped';
  form.querySelector('.only-depth').hidden = form.elements.dip_by.value === 'angle';
  form.querySelector('.only-angle').hidden = form.elements.dip_by.value !== 'angle';
  form.querySelector('.only-profile').hidden = t !== 'profile';
  form.querySelector('.only-params').hidden = form.elements.preset.value !== TRACK_PARAMETERS;
  form.querySelector('.sweep').hidden = !form.elements.sweep.checked;
  form.querySelector('.only-train').hidden = !form.elements.train.checked;
  const fam = FAMILY_FIELDS[form.elements.family_field.value];
  form.elements.family_values.disabled = !fam;
  $('family-unit').textContent = fam ? fam[1] : '';
}

function clearErrors() {
  form.querySelectorAll('.field-error').forEach((e) => e.remove());
  form.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
  $('banner').hidden = true;
}

function banner(text, kind = 'error') {
  const b = $('banner');
  b.textContent = text;
  b.className = `banner ${kind}`;
  b.hidden = false;
}

// Marks the form field for state key `key` with `message`; returns false if none matches.
function markField(key, message) {
  const host = key && form.querySelector(`[data-field="${key}"]`);
  if (!host) return false;
  const row = host.closest('.row, .col, .sweep') || host;
  const inputs = row.matches('input, select, textarea') ? [row] : row.querySelectorAll('input, select, textarea');
  inputs.forEach((e) => e.setAttribute('aria-invalid', 'true'));
  const msg = document.createElement('div');
  msg.className = 'field-error';
  msg.setAttribute('role', 'alert');
  msg.textContent = message;
  row.after(msg);
  const det = row.closest('details');
  if (det) det.open = true;
  const fs = row.closest('fieldset');
  if (fs) fs.scrollIntoView({ block: 'nearest' });
  return true;
}

function showProblem(e, what) {
  if (e instanceof ApiError && e.status === 401) {
    $('access').hidden = false;
    markField('token', getToken() ? 'The server did not accept this token.' : 'Enter the token this server was started with, then Run.');
    banner(`${what}: ${e.message}`);
  } else if (e instanceof ApiError) {
    const key = fieldForPointer(e.field);
    const detail = e.problem.detail || e.message;
    if (!markField(key, inWords(detail, { atField: true }))) banner(`${what}: ${inWords(detail)}`);
    else banner(`${what}: the server did not accept a value — see the marked field.`);
  } else if (e && e.fieldKey) {
    markField(e.fieldKey, e.message);
    banner(`${what}: a value in the form could not be read — see the marked field.`);
  } else {
    banner(`${what}: ${e && e.message ? e.message : e}`);
  }
}

// ---------- requests ----------

function requestsFor(s) {
  const opts = { radiation: app.caps.radiation, train: app.caps.train };
  const detail = buildRequest(s, { ...opts, history: true, geometry: true, receptance: app.caps.receptance });
  if (!app.caps.analysis) delete detail.analysis;
  let sweep = null;
  if (s.sweep) {
    const speeds = sweepSpeeds(s);
    sweep = buildRequest(s, { ...opts, speeds: speeds.length ? speeds : [], history: false, geometry: false, family: true });
    if (!app.caps.analysis) delete sweep.analysis;
  }
  return { detail, sweep };
}

// Sends req through fn. A server that does not know an optional part of the request yet
// (the "radiation", "analysis" or "train" section, output.receptance) answers 422 "unknown
// field" at its pointer: the page stops sending it, says so where it applies, and retries.
const OPTIONAL = /^\/(radiation|analysis|train)$|^\/output\/(receptance)$/;
const WITHOUT = {
  radiation: ['noise-info', 'This server does not compute noise yet: the Noise options are not sent, and the noise plots stay empty.'],
  analysis: ['noise-info', 'This server does not compute noise yet: the Noise options are not sent, and the noise plots stay empty.'],
  train: ['train-info', 'This server does not compute pass-by levels yet: the train is not sent.'],
};
async function tolerant(fn, req) {
  for (;;) {
    try {
      return await fn(req);
    } catch (e) {
      const m = e instanceof ApiError && e.status === 422 && /^unknown field/.test(e.problem.detail || '') && OPTIONAL.exec(e.field || '');
      if (!m) throw e;
      const part = m[1] || m[2];
      app.caps[part] = false;
      if (m[1]) delete req[part];
      else delete req.output[part];
      if (WITHOUT[part]) $(WITHOUT[part][0]).textContent = WITHOUT[part][1];
    }
  }
}

function setStatus(text, status) {
  $('state').textContent = text;
  document.body.dataset.status = status;
}

function showJob(show) {
  $('job').hidden = !show;
  $('cancel').disabled = !show;
  app.cancelPending = false;
}

function onProgress(done, total) {
  const p = $('progress');
  p.max = Math.max(total, 1);
  p.value = Math.min(done, total);
  $('progress-text').textContent = `${done} / ${total} cases`;
  $('job').dataset.done = String(done);
  $('job').dataset.total = String(total);
}

async function runSweep(req, token) {
  let job;
  try {
    job = await startJob(req, onProgress);
  } catch (e) {
    if (!(e instanceof ApiError) || ![404, 405, 501].includes(e.status)) throw e;
    // no job endpoint on this server: compute synchronously
    $('progress').removeAttribute('value');
    $('progress-text').textContent = `${req.vehicle.speeds_kmh.length} speeds (synchronous)`;
    return predict(req, { timeoutMs: 600000 });
  }
  if (token !== app.token) {
    job.cancel();
    return null;
  }
  // Cancel clicked while the job was being submitted: cancel it now that it has a URL
  if (app.cancelPending) job.cancel();
  app.job = job;
  try {
    return await job.done;
  } finally {
    if (app.job === job) app.job = null;
  }
}

async function compute(s, token, { quiet = false } = {}) {
  const requests = requestsFor(s);
  const run = { state: s, label: describe(s), detail: null, sweep: null, requests };
  if (!quiet) setStatus(`Computing the detail case at ${s.speed_kmh} km/h…`, 'running');
  run.detail = await tolerant((r) => predict(r), requests.detail);
  if (token !== app.token) return null;
  if (!quiet) {
    app.current = run;
    render();
  }
  if (requests.sweep) {
    if (!quiet) {
      setStatus(`Speed sweep: ${requests.sweep.vehicle.speeds_kmh.length} speeds${requests.sweep.sweep ? ` × ${Object.values(requests.sweep.sweep)[0].length} curves` : ''}…`, 'running');
      onProgress(0, requests.sweep.vehicle.speeds_kmh.length * (requests.sweep.sweep ? Object.values(requests.sweep.sweep)[0].length : 1));
      showJob(true);
    }
    try {
      run.sweep = await tolerant((r) => runSweep(r, token), requests.sweep);
    } finally {
      if (!quiet) showJob(false);
    }
    if (token !== app.token) return null;
  }
  return run;
}

async function run({ pushUrl = true } = {}) {
  const token = ++app.token;
  if (app.job) app.job.cancel();
  clearErrors();
  if (!$('access').hidden) {
    setToken($('token').value.trim());
    if (presetsFailed) loadPresets();
  }
  const s = readForm();
  if (pushUrl) saveUrl(s);
  try {
    const r = await compute(s, token);
    if (!r) return;
    app.current = r;
    render();
    const n = r.sweep ? r.sweep.cases.length : 0;
    setStatus(`Done: ${describe(s)}${n ? `; sweep of ${n} cases` : ''}.`, 'done');
  } catch (e) {
    if (token !== app.token) return;
    if (e && e.cancelled) {
      setStatus('Speed sweep cancelled; the detail case is shown.', 'cancelled');
      render();
      return;
    }
    showProblem(e, 'Could not compute');
    setStatus(app.current ? 'Failed — see the message above the form. The plots show the last run that succeeded.' : 'Failed — see the message above the form.', 'error');
    render();
    document.body.dataset.stale = app.current ? 'true' : 'false';
  }
}

// ---------- URL ----------

function saveUrl(s = readForm()) {
  const frag = encodeView({ state: s, pins: app.pins.map((p) => p.state) });
  const url = `${location.pathname}${location.search}${frag ? `#${frag}` : ''}`;
  if (url !== `${location.pathname}${location.search}${location.hash}`) history.replaceState(null, '', url);
}

async function loadView() {
  const view = decodeView(location.hash);
  writeForm(view.state);
  const token = ++app.token;
  app.pins = [];
  for (const ps of view.pins) {
    try {
      setStatus(`Computing pinned run ${app.pins.length + 1} of ${view.pins.length}…`, 'running');
      const r = await compute(ps, token, { quiet: true });
      if (!r) return;
      app.pins.push(r);
    } catch (e) {
      showProblem(e, 'A pinned run from the link could not be computed');
    }
  }
  await run({ pushUrl: !view.empty });
}

// ---------- rendering ----------

const fixed = (v, d) => (Number.isFinite(v) ? v.toFixed(d) : '–');
const runs = () => [...(app.current ? [app.current] : []), ...app.pins];
const runName = (r, i) => (r === app.current ? `this run` : `pin ${i}`);
const dashOf = (i) => DASHES[i % DASHES.length];
const colourOf = (r) => PALETTE[r.colour ?? 0];
const ms = (a) => a.map((t) => (Number.isFinite(t) ? t * 1000 : t));
// colours of the sound-power components, apart from the runs' palette
const COMPONENTS = { wheel: '#b5651d', track: '#3d6b35', rail: '#6d4c8d', sleeper: '#8a8a2b', total: '#111' };

function detailCase(r) {
  return r && r.detail && Array.isArray(r.detail.cases) ? r.detail.cases[0] : null;
}

function sweepCases(r) {
  if (r.sweep && Array.isArray(r.sweep.cases) && r.sweep.cases.length) return r.sweep.cases;
  const c = detailCase(r);
  return c ? [c] : [];
}

function staticLoad(r) {
  const v = r.detail && r.detail.model && r.detail.model.vehicle;
  return v && Number.isFinite(v.static_load_kn) ? v.static_load_kn : r.state.static_load_kn;
}

// Palette colours for every run on the plots: pinned runs (oldest first) keep theirs.
function colourRuns(rs) {
  for (const r of rs) r.families = families(r).length;
  assignColours([...app.pins].reverse().concat(app.current ? [app.current] : []), PALETTE.length);
}

// A colour per speed of the current run's sweep (blue for the slowest to red).
function speedColour(j, n) {
  const hue = n > 1 ? 220 - (220 * j) / (n - 1) : 220;
  return `hsl(${hue.toFixed(0)}, 70%, 42%)`;
}

function card(id, text, value) {
  const el = $(id);
  el.textContent = text;
  if (value !== undefined) el.dataset.value = String(value);
}

function renderWarnings(rs) {
  const box = $('warnings');
  const items = [];
  rs.forEach((r, i) => {
    const cases = [...(detailCase(r) ? [detailCase(r)] : []), ...(r.sweep && Array.isArray(r.sweep.cases) ? r.sweep.cases : [])];
    for (const c of cases) {
      for (const w of Array.isArray(c.warnings) ? c.warnings : []) items.push(`${runName(r, i)}, ${c.speed_kmh} km/h: ${inWords(w)}`);
      if (c.status && c.status !== 'ok' && !(c.warnings || []).length) items.push(`${runName(r, i)}, ${c.speed_kmh} km/h: status ${c.status}`);
    }
  });
  const uniq = [...new Set(items)];
  box.hidden = uniq.length === 0;
  box.replaceChildren();
  if (!uniq.length) return;
  const d = document.createElement('details');
  const sm = document.createElement('summary');
  sm.textContent = `${uniq.length} warning${uniq.length > 1 ? 's' : ''} from the server`;
  const ul = document.createElement('ul');
  for (const w of uniq.slice(0, 50)) {
    const li = document.createElement('li');
    li.textContent = w;
    ul.append(li);
  }
  d.append(sm, ul);
  box.append(d);
}

function renderCards(c) {
  const has = (v) => Number.isFinite(v);
  card('v-peak', c && has(c.peak_force_kn) ? `${fixed(c.peak_force_kn, 1)} kN` : '–');
  card('v-ratio', c && has(c.peak_force_ratio) ? fixed(c.peak_force_ratio, 3) : '–', c ? c.peak_force_ratio : '');
  card('v-peak-t', c && has(c.peak_time_s) ? `${fixed(c.peak_time_s * 1000, 1)} ms` : '–');
  card('v-min', c && has(c.min_force_kn) ? `${fixed(c.min_force_kn, 1)} kN` : '–');
  const loss = c ? contactLossTotal(c) : 0;
  const n = c && Array.isArray(c.contact_loss) ? c.contact_loss.length : 0;
  card('v-loss', !c ? '–' : n === 0 ? 'none' : `${fixed(loss * 1000, 2)} ms in ${n} interval${n > 1 ? 's' : ''}`);
  const lwa = c && c.sound_power_dba ? c.sound_power_dba.total : undefined;
  card('v-lwa', has(lwa) ? `${fixed(lwa, 1)} dB(A)` : 'n/a');
  card('v-leq', c && has(c.equivalent_continuous_dba) ? `${fixed(c.equivalent_continuous_dba, 1)} dB(A)` : 'n/a');
  card('v-roll', c && has(c.rolling_noise_dba) ? `${fixed(c.rolling_noise_dba, 1)} dB(A)` : 'n/a');
  const at = (t) => (has(t) ? ` at ${fixed(t * 1000, 2)} ms` : '');
  card('v-p1', c && has(c.p1_force_kn) ? `${fixed(c.p1_force_kn, 1)} kN${at(c.p1_time_s)}` : 'n/a', c ? c.p1_force_kn : '');
  card('v-p2', c && has(c.p2_force_kn) ? `${fixed(c.p2_force_kn, 1)} kN${at(c.p2_time_s)}` : 'n/a', c ? c.p2_force_kn : '');
  card('v-jenkins', c && has(c.p2_jenkins_kn) ? `${fixed(c.p2_jenkins_kn, 1)} kN` : 'n/a', c ? c.p2_jenkins_kn : '');
  const jk = c && c.jenkins;
  card('v-jenkins-track', jk && has(jk.track_mass_kg) ? `track M_t ${fixed(jk.track_mass_kg, 0)} kg, K_t ${fixed(jk.track_stiffness_n_per_m / 1e6, 1)} MN/m, C_t ${fixed(jk.track_damping_ns_per_m / 1e3, 1)} kN s/m` : '');
  card('v-dip', c && has(c.dip_angle_mrad) ? `${fixed(c.dip_angle_mrad, 1)} mrad` : 'n/a', c ? c.dip_angle_mrad : '');
  const pb = c && c.pass_by;
  const d = pb && has(pb.distance_m) ? pb.distance_m : 7.5;
  document.querySelectorAll('.pb-at').forEach((e) => (e.textContent = `${d} m${pb && has(pb.height_m) && pb.height_m !== 1.2 ? `, ${pb.height_m} m high` : ''}`));
  card('v-laeq', pb && has(pb.laeq_tp_dba) ? `${fixed(pb.laeq_tp_dba, 1)} dB(A)` : 'n/a', pb ? pb.laeq_tp_dba : '');
  card('v-laeq-without', pb && has(pb.laeq_tp_dba_without_joint) ? `without the joint ${fixed(pb.laeq_tp_dba_without_joint, 1)} dB(A)` : '');
  card('v-lafmax', pb && has(pb.lafmax_dba) ? `${fixed(pb.lafmax_dba, 1)} dB(A)` : 'n/a', pb ? pb.lafmax_dba : '');
  card('v-lafmax-without', pb && has(pb.lafmax_dba_without_joint) ? `without the joint ${fixed(pb.lafmax_dba_without_joint, 1)} dB(A)` : '');
}

// The pass-by's sound power bands of case c: [label, unit, {third_octave, octave}] per row,
// the impact of the joint per wheel, per vehicle and per metre and the rolling noise per
// vehicle and per metre (QUANTITIES: pass_by.sound_power).
const BAND_ROWS = [
  ['impact_per_wheel_db', 'impact, per wheel', 'dB re 1 pW'],
  ['impact_per_vehicle_db', 'impact, per vehicle', 'dB re 1 pW'],
  ['impact_per_metre_db', 'impact, per metre', 'dB re 1 pW/m'],
  ['rolling_per_vehicle_db', 'rolling, per vehicle', 'dB re 1 pW'],
  ['rolling_per_metre_db', 'rolling, per metre', 'dB re 1 pW/m'],
];

function renderBands(c) {
  const sp = c && c.pass_by && c.pass_by.sound_power;
  const box = $('bands');
  box.hidden = !(sp && Array.isArray(sp.octave_hz));
  const head = $('bands-table').tHead;
  const body = $('bands-table').tBodies[0];
  head.replaceChildren();
  body.replaceChildren();
  const curves = [];
  if (sp && Array.isArray(sp.octave_hz)) {
    const hr = head.insertRow();
    hr.insertCell().textContent = 'octave band, Hz';
    for (const f of sp.octave_hz) hr.insertCell().textContent = String(f);
    BAND_ROWS.forEach(([k, label, unit], j) => {
      const v = sp[k];
      if (!v) return;
      const tr = body.insertRow();
      tr.dataset.row = k;
      tr.insertCell().textContent = `${label}, ${unit}`;
      for (const x of v.octave || []) tr.insertCell().textContent = fixed(x, 1);
      if (Array.isArray(v.third_octave)) curves.push({ label: `${label} (${unit})`, x: sp.third_octave_hz, y: v.third_octave, color: BAND_COLOURS[j], dash: k.startsWith('rolling') ? [6, 3] : undefined, points: true });
    });
    $('bands-note').textContent = c.speed_kmh ? `(${c.speed_kmh} km/h)` : '';
  }
  chart($('plot-bands'), { x: { label: '1/3-octave band centre, Hz', unit: 'Hz', digits: 0, log: true }, y: { label: 'sound power level, dB', unit: 'dB', digits: 1 }, curves, empty: 'No pass-by levels: tick "Pass-by level" under Train, or this server does not compute them yet.' });
}
const BAND_COLOURS = ['#7a1f1f', '#c0392b', '#e67e22', '#1f4e79', '#2e86c1'];

function renderTime(rs) {
  const cur = detailCase(app.current);
  const several = rs.length > 1;
  const forceCurves = [];
  const dispCurves = [];
  const spans = [];
  // one colour per quantity for a single run; with pinned runs, the run's colour and one
  // dash per quantity
  const qty = [
    ['wheel_displacement_mm', 'wheel', PALETTE[0], undefined],
    ['rail_displacement_mm', 'rail', PALETTE[1], [7, 4]],
    ['excitation_mm', 'excitation', PALETTE[2], [2, 3]],
  ];
  rs.forEach((r, i) => {
    const c = detailCase(r);
    const h = c && c.history;
    if (!h || !Array.isArray(h.time_s)) return;
    const t = ms(h.time_s);
    const tag = `${runName(r, i)}, ${c.speed_kmh} km/h`;
    forceCurves.push({ label: `force (${tag})`, x: t, y: h.force_kn, color: colourOf(r), dash: dashOf(i) });
    for (const [k, name, col, dash] of qty) {
      if (Array.isArray(h[k])) dispCurves.push({ label: `${name} (${tag})`, x: t, y: h[k], color: several ? colourOf(r) : col, dash: several ? dash : undefined });
    }
    const span = impactSpan(h.time_s, h.force_kn, staticLoad(r));
    if (span) spans.push(span);
  });
  const range = !$('time-full').checked && spans.length ? [Math.min(...spans.map((x) => x[0])) * 1000, Math.max(...spans.map((x) => x[1])) * 1000] : null;
  const intervals = cur && Array.isArray(cur.contact_loss) ? cur.contact_loss.map((iv) => ({ start: iv.start_s * 1000, end: iv.end_s * 1000 })) : [];
  const peak = cur ? { x: cur.peak_time_s * 1000, y: cur.peak_force_kn, text: `peak ${fixed(cur.peak_force_kn, 1)} kN = ${fixed(cur.peak_force_ratio, 2)} × static` } : null;
  const points = cur && Number.isFinite(cur.p2_force_kn) ? [{ x: cur.p2_time_s * 1000, y: cur.p2_force_kn, text: `P2 ${fixed(cur.p2_force_kn, 0)} kN (low-passed)${Number.isFinite(cur.p2_jenkins_kn) ? `; Jenkins ${fixed(cur.p2_jenkins_kn, 0)} kN` : ''}` }] : [];
  const W = app.current ? staticLoad(app.current) : NaN;
  const t0 = cur ? cur.analysis_window_start_s : undefined;
  const win = Number.isFinite(t0) && Number.isFinite(cur.analysis_window_s) ? { start: t0 * 1000, end: (t0 + cur.analysis_window_s) * 1000, text: `analysis window ${fixed(cur.analysis_window_s * 1000, 0)} ms` } : null;
  const empty = 'The server sent no time history for this run.';
  const x = { label: 'time from the gap centre, ms', unit: 'ms', digits: 2, range };
  chart($('plot-force'), { x, y: { label: 'contact force, kN', unit: 'kN', digits: 1 }, curves: forceCurves, marks: { peak, points, intervals, hline: W, window: win }, sync: 'time', empty, height: 280 });
  chart($('plot-disp'), { x, y: { label: 'displacement, mm (down +)', unit: 'mm', digits: 3, invert: true }, curves: dispCurves, marks: { intervals }, sync: 'time', empty, height: 280 });
}

function renderGeometry(rs) {
  const curves = [];
  const several = rs.length > 1;
  rs.forEach((r, i) => {
    const c = detailCase(r);
    const g = c && c.geometry;
    if (!g || !Array.isArray(g.x_m)) return;
    const tag = runName(r, i);
    curves.push({ label: `rail surface (${tag})`, x: g.x_m, y: g.rail_surface_mm, color: several ? colourOf(r) : '#555', dash: dashOf(i) });
    curves.push({ label: `wheel centre (${tag})`, x: g.x_m, y: g.wheel_centre_mm, color: several ? colourOf(r) : PALETTE[3], dash: several ? [2, 3] : undefined, width: 2 });
  });
  chart($('plot-geom'), { x: { label: 'distance from joint centre, m', unit: 'm', digits: 4 }, y: { label: 'dip, mm (down +)', unit: 'mm', digits: 3, invert: true }, curves, empty: 'The server sent no rail surface for this run.' });
}

function bandsCurves(rs, pick, allSpeeds) {
  const curves = [];
  rs.forEach((r, i) => {
    const cases = allSpeeds && r === app.current ? sweepCases(r) : [detailCase(r)].filter(Boolean);
    cases.forEach((c, j) => {
      const y = pick(c);
      if (!Array.isArray(c.bands_hz) || !Array.isArray(y)) return;
      const color = allSpeeds && r === app.current && cases.length > 1 ? speedColour(j, cases.length) : colourOf(r);
      const fam = familyText(r, familyValue(r, c));
      curves.push({ label: `${runName(r, i)}, ${c.speed_kmh} km/h${fam ? `, ${fam}` : ''}`, x: c.bands_hz, y, color, dash: dashOf(i), points: true });
    });
  });
  return curves;
}

const NO_NOISE = 'this server computes no noise';

function renderSpectra(rs) {
  const all = $('all-speeds').checked;
  const fx = { label: '1/3-octave band centre, Hz', unit: 'Hz', digits: 0, log: true };
  chart($('plot-force-spec'), { x: fx, y: { label: 'force level, dB re 1 N', unit: 'dB', digits: 1 }, curves: bandsCurves(rs, (c) => c.force_level_db, all), empty: `No force spectrum: ${NO_NOISE}.` });
  chart($('plot-rough'), { x: fx, y: { label: 'roughness, dB re 1 µm', unit: 'dB', digits: 1 }, curves: bandsCurves(rs, (c) => c.equivalent_roughness_db, all), empty: `No equivalent roughness: ${NO_NOISE}.` });

  const curves = [];
  const cur = detailCase(app.current);
  if (cur && cur.sound_power_db && Array.isArray(cur.bands_hz)) {
    for (const k of Object.keys(cur.sound_power_db)) {
      curves.push({ label: `${k} (this run)`, x: cur.bands_hz, y: cur.sound_power_db[k], color: COMPONENTS[k] || '#777', width: k === 'total' ? 2.4 : 1.6, points: true });
    }
  }
  rs.forEach((r, i) => {
    if (r === app.current) return;
    const c = detailCase(r);
    if (c && c.sound_power_db && Array.isArray(c.sound_power_db.total)) curves.push({ label: `total (${runName(r, i)})`, x: c.bands_hz, y: c.sound_power_db.total, color: colourOf(r), dash: dashOf(i), points: true });
  });
  const imp = [];
  rs.forEach((r, i) => {
    const c = detailCase(r);
    const g = c && c.cnossos_impact_roughness_db;
    if (g && Array.isArray(g.wavelength_mm)) imp.push({ label: `${runName(r, i)}, ${c.speed_kmh} km/h`, x: g.wavelength_mm, y: g.level_db, color: colourOf(r), dash: dashOf(i), points: true });
  });
  chart($('plot-impact'), { x: { label: 'wavelength, mm', unit: 'mm', digits: 1, log: true }, y: { label: 'L_R,IMPACT, dB re 1 µm', unit: 'dB', digits: 1 }, curves: imp, empty: `No CNOSSOS-EU impact roughness: ${NO_NOISE}.` });

  chart($('plot-power'), { x: fx, y: { label: 'L_W, dB re 1 pW', unit: 'dB', digits: 1 }, curves, empty: `No sound power: ${NO_NOISE}.` });

  const tb = $('dba-table').tBodies[0];
  tb.replaceChildren();
  rs.forEach((r, i) => {
    const c = detailCase(r);
    const d = c && c.sound_power_dba;
    if (!d) return;
    for (const [k, v] of Object.entries(d)) {
      if (r !== app.current && k !== 'total') continue;
      const tr = tb.insertRow();
      tr.insertCell().textContent = r === app.current ? k : `${k}, ${runName(r, i)}`;
      tr.insertCell().textContent = `${fixed(v, 1)} dB(A)`;
    }
  });
  if (!tb.rows.length) tb.insertRow().insertCell().textContent = 'n/a';
}

// The track receptance of run r (Fig. 6): the response's model.track.receptance.
const receptanceOf = (r) => {
  const rc = r.detail && r.detail.model && r.detail.model.track && r.detail.model.track.receptance;
  return rc && Array.isArray(rc.frequency_hz) ? rc : null;
};

// Fig. 6: |H| and phase of the jointed track (Appendix A) and of the eq. (5) fit in use,
// the fit's error in dB, per run; the wheel's receptance (eq. 6) of this run for scale.
function renderReceptance(rs) {
  const mag = [];
  const phase = [];
  const err = [];
  const several = rs.length > 1;
  rs.forEach((r, i) => {
    const rc = receptanceOf(r);
    if (!rc) return;
    const f = rc.frequency_hz;
    const tag = several ? ` (${runName(r, i)})` : '';
    const full = several ? colourOf(r) : '#111';
    const fit = several ? colourOf(r) : PALETTE[1];
    if (rc.full) {
      mag.push({ label: `full track model${tag}`, x: f, y: rc.full.magnitude_m_per_n, color: full, width: 2 });
      phase.push({ label: `full track model${tag}`, x: f, y: rc.full.phase_deg, color: full, width: 2 });
    }
    if (rc.fit) {
      mag.push({ label: `eq. (5) fit${tag}`, x: f, y: rc.fit.magnitude_m_per_n, color: fit, dash: [6, 3] });
      phase.push({ label: `eq. (5) fit${tag}`, x: f, y: rc.fit.phase_deg, color: fit, dash: [6, 3] });
    }
    if (Array.isArray(rc.error_db)) err.push({ label: `fit − full${tag}`, x: f, y: rc.error_db, color: several ? colourOf(r) : PALETTE[1] });
    if (r === app.current && rc.wheel) mag.push({ label: 'wheel (eq. 6)', x: f, y: rc.wheel.magnitude_m_per_n, color: '#999', dash: [2, 3] });
  });
  const fx = { label: 'frequency, Hz', unit: 'Hz', digits: 0, log: true };
  const empty = 'No receptance: this server does not send the track receptance yet.';
  chart($('plot-rec-mag'), { x: fx, y: { label: 'receptance |H|, m/N', unit: 'm/N', digits: 3, log: true }, curves: mag, empty, height: 230 });
  chart($('plot-rec-phase'), { x: fx, y: { label: 'phase, °', unit: '°', digits: 1 }, curves: phase, empty: '', height: 190 });
  chart($('plot-rec-error'), { x: fx, y: { label: 'fit error, dB', unit: 'dB', digits: 2 }, curves: err, empty: '', height: 190 });
  const rc = app.current && receptanceOf(app.current);
  $('rec-info').textContent = rc ? fitText({ ...app.current.detail.model.track.receptance_fit, ...rc }) : '';
}

// Fig. 11: the joint corrections C1 and C1·C2 per band and the contact filter vs
// wavelength of each run's detail case.
function renderContactFilter(rs) {
  const c12 = [];
  const cf = [];
  rs.forEach((r, i) => {
    const c = detailCase(r);
    if (!c) return;
    const tag = `${runName(r, i)}, ${c.speed_kmh} km/h`;
    const jc = c.joint_corrections;
    if (jc && Array.isArray(c.bands_hz)) {
      c12.push({ label: `C1 (${tag})`, x: c.bands_hz, y: jc.c1_db, color: colourOf(r), dash: dashOf(i), points: true });
      c12.push({ label: `C1·C2 (${tag})`, x: c.bands_hz, y: jc.c1c2_db, color: colourOf(r), dash: [2, 3], points: true });
    }
    const f = c.contact_filter_db;
    if (f && Array.isArray(f.wavelength_mm)) cf.push({ label: `contact filter${f.column ? ` ${f.column}` : ''} (${tag})`, x: f.wavelength_mm, y: f.level_db, color: colourOf(r), dash: dashOf(i), points: true });
  });
  const empty = 'No contact filter: this server does not send it yet.';
  chart($('plot-c12'), { x: { label: '1/3-octave band centre, Hz', unit: 'Hz', digits: 0, log: true }, y: { label: 'joint correction, dB', unit: 'dB', digits: 1 }, curves: c12, empty, height: 220 });
  chart($('plot-contact-filter'), { x: { label: 'wavelength, mm', unit: 'mm', digits: 1, log: true }, y: { label: 'contact filter, dB', unit: 'dB', digits: 1 }, curves: cf, empty: '', height: 200 });
}

// The value of the run's second sweep axis in case c, or undefined.
function familyValue(r, c) {
  const f = r.state.family_field;
  return f && r.sweep && c.parameters ? c.parameters[f] : undefined;
}

function familyText(r, v) {
  const f = FAMILY_FIELDS[r.state.family_field];
  return f && v !== undefined ? `${f[0]} ${v} ${f[1]}` : '';
}

// Cases of run r grouped by the second sweep axis (one group without one), in order.
function families(r) {
  const groups = new Map();
  for (const c of sweepCases(r)) {
    const v = familyValue(r, c);
    if (!groups.has(v)) groups.set(v, []);
    groups.get(v).push(c);
  }
  return [...groups.entries()];
}

function renderSweep(rs) {
  const fs = { label: 'train speed, km/h', unit: 'km/h', digits: 0 };
  const by = (pick, name) =>
    rs.flatMap((r, i) =>
      families(r).map(([v, group], j) => {
        const cs = group.filter((c) => Number.isFinite(pick(c)));
        const fam = familyText(r, v);
        return { label: `${name}${runName(r, i)}${fam ? `, ${fam}` : ''}`, x: cs.map((c) => c.speed_kmh), y: cs.map(pick), color: PALETTE[r.familyColours[j]], dash: dashOf(i), points: true };
      }),
    ).filter((c) => c.x.length);
  const rolling = () => {
    const cs = app.current ? sweepCases(app.current).filter((c) => Number.isFinite(c.rolling_noise_dba)) : [];
    return cs.length ? [{ label: 'rolling noise (this run)', x: cs.map((c) => c.speed_kmh), y: cs.map((c) => c.rolling_noise_dba), color: '#888', dash: [3, 3], points: true }] : [];
  };
  const hint = 'Tick "Speed sweep" and run to fill this plot.';
  chart($('plot-ratio'), { x: fs, y: { label: 'peak force / static load', unit: '', digits: 3 }, curves: by((c) => c.peak_force_ratio, ''), empty: hint });
  const dashed = (curves, dash) => curves.map((c) => ({ ...c, dash }));
  chart($('plot-p12'), { x: fs, y: { label: 'force, kN', unit: 'kN', digits: 1 }, curves: [...by((c) => c.p1_force_kn, 'P1, '), ...dashed(by((c) => c.p2_force_kn, 'P2, '), [7, 4]), ...dashed(by((c) => c.p2_jenkins_kn, 'P2 Jenkins, '), [2, 3])], empty: 'No P1/P2 forces: this server does not compute them yet.' });
  const pb = (k) => (c) => c.pass_by && c.pass_by[k];
  chart($('plot-passby'), { x: fs, y: { label: 'level at 7.5 m, dB(A)', unit: 'dB(A)', digits: 1 }, curves: [...by(pb('laeq_tp_dba'), 'L_pAeq,Tp, '), ...dashed(by(pb('laeq_tp_dba_without_joint'), 'L_pAeq,Tp without joint, '), [7, 4]), ...dashed(by(pb('lafmax_dba'), 'L_pAFmax, '), [2, 3])], empty: 'No pass-by levels: tick "Pass-by level" under Train, or this server does not compute them yet.' });
  chart($('plot-lwa'), { x: fs, y: { label: 'L_WA, dB(A) re 1 pW', unit: 'dB(A)', digits: 1 }, curves: [...by((c) => c.sound_power_dba && c.sound_power_dba.total, 'impact, '), ...rolling()], empty: `No A-weighted levels: ${NO_NOISE}.` });
  chart($('plot-leq'), { x: fs, y: { label: 'L_WA,eq, dB(A)', unit: 'dB(A)', digits: 1 }, curves: [...by((c) => c.equivalent_continuous_dba, 'impact, '), ...rolling()], empty: `No equivalent continuous levels: ${NO_NOISE}.` });
}

function renderRunsTable(rs) {
  const tb = $('runs-table').tBodies[0];
  tb.replaceChildren();
  rs.forEach((r, i) => {
    const tr = tb.insertRow();
    const sw = tr.insertCell();
    sw.innerHTML = `<svg width="28" height="8"><line x1="0" y1="4" x2="28" y2="4" stroke="${colourOf(r)}" stroke-width="2" stroke-dasharray="${(dashOf(i) || []).join(',')}"/></svg>`;
    tr.insertCell().textContent = `${runName(r, i)}: ${r.label}`;
    const cs = sweepCases(r);
    const sp = cs.map((c) => c.speed_kmh).filter(Number.isFinite);
    const nf = families(r).length;
    tr.insertCell().textContent = cs.length > 1 ? `${Math.min(...sp)}–${Math.max(...sp)} km/h (${cs.length} cases${nf > 1 ? `, ${nf} curves` : ''})` : `${r.state.speed_kmh} km/h`;
    const c = detailCase(r);
    tr.insertCell().textContent = c ? fixed(c.peak_force_ratio, 3) : '–';
  });
}

function renderCaseSelect() {
  const sel = $('case-select');
  sel.replaceChildren();
  const r = app.current;
  const speeds = new Set(r ? sweepCases(r).map((c) => c.speed_kmh) : []);
  if (r) speeds.add(r.state.speed_kmh);
  [...speeds].filter(Number.isFinite).sort((a, b) => a - b).forEach((v) => sel.add(new Option(`${v} km/h`, String(v))));
  if (r) sel.value = String(r.state.speed_kmh);
}

// The eq. (5) fit against the full track model, in words, under the track preset.
function fitText(fit) {
  if (!fit || !Number.isFinite(fit.max_error_db)) return '';
  const how = { published: 'the published coefficients', fitted: 'fitted to these parameters', user: 'your coefficients' }[fit.origin] || fit.origin;
  const band = Array.isArray(fit.band_hz) ? ` over ${fit.band_hz[0]}–${fit.band_hz[1]} Hz` : '';
  return `Eq. (5) receptance (${how}) against the full track model${band}: at most ${fixed(fit.max_error_db, 1)} dB off (at ${fixed(fit.max_error_at_hz, 0)} Hz), ${fixed(fit.rms_error_db, 1)} dB rms, phase within ${fixed(fit.max_phase_error_deg, 0)}°.`;
}

function renderModel() {
  const m = app.current && app.current.detail && app.current.detail.model;
  $('model-json').textContent = m ? JSON.stringify(m, null, 1) : '';
  $('fit-info').textContent = fitText(m && m.track && m.track.receptance_fit);
  showPresetInfo();
}

function render() {
  document.body.dataset.stale = 'false';
  const rs = runs();
  colourRuns(rs);
  renderModel();
  renderCards(detailCase(app.current));
  renderBands(detailCase(app.current));
  renderWarnings(rs);
  renderTime(rs);
  renderGeometry(rs);
  renderReceptance(rs);
  renderContactFilter(rs);
  renderSpectra(rs);
  renderSweep(rs);
  renderRunsTable(rs);
  renderCaseSelect();
  const has = !!(app.current && app.current.detail);
  for (const id of ['pin', 'dl-json', 'dl-csv-summary', 'dl-csv-history', 'dl-csv-spectra']) $(id).disabled = !has;
  $('clear-pins').disabled = app.pins.length === 0;
}

// ---------- downloads ----------

function exportRuns() {
  return runs().map((r, i) => ({ label: `${runName(r, i)}: ${r.label}`, cases: [...(detailCase(r) ? [detailCase(r)] : []), ...(r.sweep ? r.sweep.cases : [])] }));
}

// ---------- presets ----------

function listOf(v) {
  if (Array.isArray(v)) return v;
  if (v && typeof v === 'object') return Object.entries(v).map(([name, o]) => (o && typeof o === 'object' ? { name, ...o } : { name, description: String(o) }));
  return [];
}

let presetDescriptions = {};

// The Table 1 values of the track fields, grey in the blank fields, from a preset's
// parameters (GET v1/presets).
function trackPlaceholders(preset) {
  const p = preset && preset.parameters;
  if (!p) return;
  for (const [key, group, field] of TRACK_FIELDS) {
    const v = p[group] && p[group][field];
    if (Number.isFinite(v)) form.elements[key].placeholder = Math.abs(v) >= 1e5 || Math.abs(v) < 1e-2 ? v.toExponential().replace('e+', 'e') : String(v);
  }
}
function showPresetInfo() {
  $('preset-info').textContent = presetDescriptions[form.elements.preset.value] || '';
}

// Options of a select from a list of names (or {id|name, description}); the first option
// ("server default", value "") and the current value are kept.
function fillSelect(name, items) {
  const sel = form.elements[name];
  const keep = sel.value;
  const first = sel.options[0];
  const opts = items.map((it) => {
    const v = typeof it === 'string' ? it : it.id || it.name;
    const o = new Option(v, v);
    if (it.description) o.title = it.description;
    return o;
  });
  sel.replaceChildren(first, ...opts);
  if (keep && ![...sel.options].some((o) => o.value === keep)) sel.add(new Option(keep, keep));
  sel.value = keep;
}

let presetsFailed = false;
async function loadPresets() {
  try {
    const p = await presets();
    presetsFailed = false;
    $('preset-info').textContent = '';
    const tracks = listOf(p && (p.tracks || p.track_presets || p.presets || p));
    const sel = form.elements.preset;
    const keep = sel.value;
    const nameOf = (t) => (typeof t === 'string' ? t : t.id || t.name);
    const names = tracks.map(nameOf).filter(Boolean);
    if (names.length) {
      const custom = [...sel.options].find((o) => o.value === TRACK_PARAMETERS);
      sel.replaceChildren(...tracks.filter(nameOf).map((t) => {
        const o = new Option(nameOf(t), nameOf(t));
        if (t.description) o.title = t.description;
        return o;
      }), custom);
      sel.value = names.includes(keep) || keep === TRACK_PARAMETERS ? keep : names[0];
      presetDescriptions = Object.fromEntries(tracks.filter(nameOf).map((t) => [nameOf(t), t.description || '']));
      showPresetInfo();
      trackPlaceholders(tracks.find((t) => nameOf(t) === 'table1') || tracks[0]);
      app.caps.receptance = tracks.some((t) => t && typeof t === 'object' && t.receptance);
    }
    const rad = (p && (p.radiation || p.cnossos)) || {};
    // the CNOSSOS-EU G-3a track columns are the request's track_type values; the roughness
    // choices are the request's own short names, fixed in index.html
    fillSelect('track_type', listOf(rad.track_types || rad.track_type));
    if (Array.isArray(rad.models)) {
      const m = form.elements.rad_model;
      const v = m.value;
      m.replaceChildren(...rad.models.map((x) => {
        const o = typeof x === 'string' ? new Option(x, x) : new Option(x.name, x.name);
        if (x.description) o.title = x.description;
        return o;
      }));
      m.value = v;
    }
  } catch (e) {
    presetsFailed = true;
    $('preset-info').textContent = `Presets could not be listed (${e.message}); the default preset is used.`;
  }
}

// ---------- wiring ----------

function wire() {
  form.addEventListener('submit', (ev) => {
    ev.preventDefault();
    run();
  });
  form.addEventListener('keydown', (ev) => {
    if (ev.key === 'Enter' && (ev.ctrlKey || ev.metaKey)) run();
  });
  // a field's error goes while it is being edited (on input, not on change: a change fires
  // on blur, and removing the message then would move the control the user is clicking)
  form.addEventListener('input', (ev) => {
    const f = ev.target.closest('.row, .col, .sweep');
    if (!f) return;
    f.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
    const n = f.nextElementSibling;
    if (n && n.classList.contains('field-error')) n.remove();
  });
  form.addEventListener('change', () => {
    syncVisibility();
    showPresetInfo();
    saveUrl();
  });
  $('profile-file').addEventListener('change', async (ev) => {
    const f = ev.target.files && ev.target.files[0];
    if (!f) return;
    form.elements.profile_csv.value = await f.text();
    saveUrl();
  });
  $('cancel').addEventListener('click', () => {
    if (app.job) {
      app.job.cancel();
    } else if ($('job').hidden) {
      return;
    } else {
      app.cancelPending = true; // the job is being submitted: runSweep cancels it
    }
    $('progress-text').textContent = 'cancelling…';
  });
  $('case-select').addEventListener('change', (ev) => {
    form.elements.speed_kmh.value = ev.target.value;
    const s = readForm();
    s.sweep = false; // only the detail case changes; keep the sweep results shown
    const keepSweep = app.current && app.current.sweep;
    const token = ++app.token;
    setStatus(`Computing the detail case at ${s.speed_kmh} km/h…`, 'running');
    compute(s, token, { quiet: true })
      .then((r) => {
        if (!r) return;
        r.state = { ...r.state, sweep: readForm().sweep };
        r.sweep = keepSweep;
        if (keepSweep && app.current) r.requests = { ...r.requests, sweep: app.current.requests.sweep };
        app.current = r;
        saveUrl();
        render();
        setStatus(`Done: ${describe(s)}.`, 'done');
      })
      .catch((e) => {
        showProblem(e, 'Could not compute');
        setStatus('Failed — see the message above the form.', 'error');
      });
  });
  $('all-speeds').addEventListener('change', () => renderSpectra(runs()));
  $('time-full').addEventListener('change', () => renderTime(runs()));
  $('profile-example').addEventListener('click', () => {
    form.elements.profile_csv.value = PROFILE_EXAMPLE;
    form.elements.profile_csv.dispatchEvent(new Event('input', { bubbles: true }));
    saveUrl();
  });
  $('origin-clear').addEventListener('click', () => {
    form.elements.origin.value = '';
    showOrigin();
    saveUrl();
  });
  $('pin').addEventListener('click', () => {
    if (!app.current) return;
    app.pins.unshift(app.current);
    app.current = { ...app.current };
    saveUrl();
    render();
  });
  $('clear-pins').addEventListener('click', () => {
    app.pins = [];
    saveUrl();
    render();
  });
  $('dl-json').addEventListener('click', () => {
    const out = runs().map((r, i) => ({ label: `${runName(r, i)}: ${r.label}`, requests: r.requests, detail: r.detail, sweep: r.sweep }));
    download('railimpact-runs.json', 'application/json', JSON.stringify({ runs: out }, null, 1));
  });
  $('dl-csv-summary').addEventListener('click', () => download('railimpact-summary.csv', 'text/csv', summaryCsv(exportRuns())));
  $('dl-csv-history').addEventListener('click', () => download('railimpact-history.csv', 'text/csv', historyCsv(exportRuns())));
  $('dl-csv-spectra').addEventListener('click', () => download('railimpact-spectra.csv', 'text/csv', spectraCsv(exportRuns())));
  $('share').addEventListener('click', async () => {
    saveUrl();
    try {
      await navigator.clipboard.writeText(location.href);
      setStatus('Link to this view copied.', document.body.dataset.status);
    } catch {
      window.prompt('Link to this view:', location.href);
    }
  });
  window.addEventListener('hashchange', () => {
    const frag = encodeView({ state: readForm(), pins: app.pins.map((p) => p.state) });
    if (location.hash.replace(/^#/, '') !== frag) loadView();
  });
  let t;
  window.addEventListener('resize', () => {
    clearTimeout(t);
    t = setTimeout(resizeAll, 100);
  });
}

buildTrackFields();
wire();
loadPresets().finally(loadView);
