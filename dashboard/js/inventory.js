// inventory.js — the network inventory page. Sends an inventory to railimpactd (the
// bundled example as JSON, or the user's files as a multipart upload) to
// POST v1/inventories, shows the progress (cases done of total, cache hits) with a cancel
// button, then the summary, a strip chart of the line (each joint at its line chainage:
// peak force ratio and level excess, the sections marked with their speeds) and the ranked
// table. Clicking a joint fetches its cases' predict requests
// (GET v1/inventories/{id}/joints/{joint}) and opens that case in the detail view
// (index.html, its form filled from the request). The inventory's URL lives in the
// fragment (#inventory=v1/inventories/...), so a reload or the Back button shows it again.
import { ApiError, getToken, inventoryFile, inventoryJoint, inventoryRows, setToken, startInventory, staticText, watchInventory } from './api.js';
import { caseState, detailHref, fixed, lineLayout, sectionLabel, stripSeries, worstTrain } from './inventory-model.js';
import { resizeAll, stripChart } from './plots.js';
import { $, download } from './dom.js';

const form = $('form');
const PAGE_ROWS = 1000; // joints per request for the strip chart and the table
const MAX_CHART_JOINTS = 50000; // the page holds these rows (~1 kB each): beyond, the worst ones only, said under the chart
const TABLE_STEP = 100; // table rows shown per "show more"
const EXAMPLE = 'examples/inventory/inventory.json';

const inv = {
  url: null, // absolute URL of the inventory being shown
  doc: null, // its last status document
  job: null,
  running: false, // the job is still computing
  joints: [], // rows of the JSON joints table, in rank order
  total: 0,
  shown: 0,
  token: 0, // bumps when another inventory starts: late answers of the old one are dropped
};
window.railimpactInventory = inv; // for the end-to-end test and for curious users

function setStatus(text, status) {
  $('state').textContent = text;
  document.body.dataset.status = status;
}

function banner(text, kind = 'error') {
  const b = $('banner');
  b.textContent = text;
  b.className = `banner ${kind}`;
  b.hidden = !text;
}

function clearErrors() {
  banner('');
  form.querySelectorAll('.field-error').forEach((e) => e.remove());
  form.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
}

// A problem of the server: beside the file it names (its detail starts with the file name,
// "joints.csv row 5, column gap_mm: ..."), else in the banner.
function showProblem(e, what) {
  if (e instanceof ApiError && e.status === 401) {
    $('access').hidden = false;
    banner(`${what}: this server needs its access token (below "Server access").`);
    return;
  }
  const detail = e && e.message ? e.message : String(e);
  const names = (i) => [i.files[0].name, `${i.name} `, `${i.name}.`, `${i.name}:`];
  const input = [...form.querySelectorAll('input[type=file]')].find((i) => i.files[0] && names(i).some((n) => detail.startsWith(n)));
  if (input) {
    input.setAttribute('aria-invalid', 'true');
    const p = document.createElement('p');
    p.className = 'field-error';
    p.textContent = detail;
    input.closest('label').after(p);
  }
  banner(`${what}: ${detail}`);
}

// ---------- computing ----------

async function submit(body, label) {
  clearErrors();
  if (inv.job && inv.running) await inv.job.cancel(); // the one still computing
  const token = ++inv.token;
  resetResults();
  setStatus(`Sending ${label}…`, 'running');
  try {
    inv.job = await startInventory(body, (done, total, st, doc) => token === inv.token && progress(done, total, st, doc));
    history.replaceState(null, '', `#inventory=${encodeURIComponent(relative(inv.job.url))}`);
    await follow(inv.job, token, label);
  } catch (e) {
    if (token !== inv.token) return;
    $('job').hidden = true;
    setStatus(`${label}: not computed.`, 'error');
    showProblem(e, `${label} was not accepted`);
  }
}

// url relative to the page's directory (so a link works behind a path prefix too).
function relative(url) {
  const dir = new URL('.', location.href).toString();
  return url.startsWith(dir) ? url.slice(dir.length) : url;
}

// Waits for the job, then loads and draws the results.
async function follow(job, token, label) {
  inv.url = job.url;
  $('job').hidden = false;
  inv.running = true;
  try {
    inv.doc = await job.done;
  } catch (e) {
    inv.running = false;
    if (token !== inv.token) return;
    $('job').hidden = true;
    if (e.cancelled) setStatus(`${label}: cancelled.`, 'cancelled');
    else {
      setStatus(`${label}: failed.`, 'error');
      showProblem(e, 'The inventory failed');
    }
    return;
  }
  inv.running = false;
  if (token !== inv.token) return;
  $('job').hidden = true;
  setStatus(`${label}: loading the ranked joints…`, 'running');
  try {
    await loadJoints(token, label);
  } catch (e) {
    if (token !== inv.token) return;
    setStatus(`${label}: computed, but the joints could not be read.`, 'error');
    showProblem(e, 'Reading the ranked joints');
    return;
  }
  if (token !== inv.token) return;
  render();
  setStatus(`${label}: done.`, 'done');
}

function progress(done, total, st, doc) {
  inv.doc = doc;
  const p = $('progress');
  p.max = Math.max(1, total);
  p.value = done;
  const hits = Number.isFinite(doc?.cache_hits) ? `, ${doc.cache_hits} from the cache` : '';
  $('progress-text').textContent = `${done} / ${total} cases${hits}`;
  if (st === 'queued') setStatus('Queued…', 'running');
  else if (st === 'running') setStatus('Computing the cases (every joint × the train types of its section)…', 'running');
}

// The joints table in pages of PAGE_ROWS, worst first, up to MAX_CHART_JOINTS.
async function loadJoints(token, label) {
  inv.joints = [];
  inv.total = 0;
  for (let offset = 0; offset < MAX_CHART_JOINTS; ) {
    const { rows, total } = await inventoryRows(inv.url, 'joints', offset, Math.min(PAGE_ROWS, MAX_CHART_JOINTS - offset));
    if (token !== inv.token) return;
    inv.joints.push(...rows);
    inv.total = total ?? inv.joints.length;
    offset += rows.length;
    if (rows.length === 0 || offset >= inv.total) break;
    setStatus(`${label}: loading the ranked joints (${offset} of ${inv.total})…`, 'running');
  }
}

// ---------- rendering ----------

function resetResults() {
  inv.url = null;
  inv.doc = null;
  inv.joints = [];
  inv.shown = 0;
  for (const id of ['cards', 'line-panel', 'ranked', 'downloads']) $(id).hidden = true;
  $('ranked-table').tBodies[0].replaceChildren();
}

const METRIC_WORDS = {
  peak_force_ratio: 'peak force ratio',
  excess_over_rolling_dba: 'level excess',
  lden_contribution_dba_per_m: 'L_den contribution',
};

function render() {
  const s = inv.doc.summary || {};
  $('cards').hidden = false;
  $('v-joints').textContent = String(s.joints ?? inv.total);
  $('v-sections').textContent = String(s.sections ?? '–');
  $('v-cases').textContent = String(s.cases ?? inv.doc.cases_total ?? '–');
  $('v-cache').textContent = `${s.cases_computed ?? inv.doc.cases_computed ?? '–'} / ${s.cache_hits ?? inv.doc.cache_hits ?? '–'}`;
  const rk = s.ranking || {};
  $('v-metric').textContent = `${METRIC_WORDS[rk.metric] || rk.metric || '–'}${rk.top_n ? `, top ${rk.top_n}` : ''}`;
  $('v-elapsed').textContent = Number.isFinite(s.elapsed_s) ? `${s.elapsed_s.toFixed(1)} s` : '–';
  renderLine(s);
  $('ranked').hidden = false;
  inv.shown = 0;
  $('ranked-table').tBodies[0].replaceChildren();
  showMoreRows();
  $('downloads').hidden = false;
}

function renderLine(summary) {
  const layout = lineLayout(summary.section_levels);
  const strip = stripSeries(inv.joints, layout);
  $('line-panel').hidden = false;
  const notes = [];
  if (inv.total > inv.joints.length) notes.push(`The chart shows the ${inv.joints.length} highest-ranked of ${inv.total} joints.`);
  if (strip.missing.length) notes.push(`${strip.missing.length} joints have no section in the summary and are not drawn.`);
  if (!layout.length) notes.push('The server sent no section lengths (summary.section_levels): no line to draw.');
  $('line-note').textContent = notes.join(' ');
  const el = $('plot-line');
  el.dataset.points = String(strip.x.length);
  const sections = layout.map((sec) => ({ ...sec, label: sectionLabel(sec) }));
  el.dataset.sections = JSON.stringify(sections.map((sec) => [sec.id, sec.start_m, sec.end_m, sec.label])); // for the test
  stripChart(el, {
    x: strip.x,
    ratio: strip.ratio,
    excess: strip.excess,
    names: strip.joints.map((j) => `${j.joint_id} (rank ${j.rank}, ${j.section_id} at ${fixed(j.chainage_m, 1)} m)`),
    sections,
    onPick: (i) => openJoint(strip.joints[i], worstTrain(strip.joints[i])),
    height: 320,
  });
}

// The joint's flags in words, with the ranking's top N and thresholds.
function flagsOf(j) {
  const rk = (inv.doc && inv.doc.summary && inv.doc.summary.ranking) || {};
  const thr = rk.thresholds || {};
  const at = (k, unit) => (Number.isFinite(thr[k]) ? ` ≥ ${thr[k]}${unit}` : ' ≥ threshold');
  const f = [];
  if (j.top_n) f.push(`top ${rk.top_n ?? 'N'}`);
  if (j.flag_peak_force_ratio) f.push(`ratio${at('peak_force_ratio', '')}`);
  if (j.flag_excess_over_rolling_dba) f.push(`excess${at('excess_over_rolling_dba', ' dB(A)')}`);
  if (j.flag_lden_contribution_dba_per_m) f.push(`L_den${at('lden_contribution_dba_per_m', ' dB(A)/m')}`);
  return f.join(', ');
}

function cell(tr, text, cls) {
  const td = tr.insertCell();
  td.textContent = text;
  if (cls) td.className = cls;
  return td;
}

function tableRow(j) {
  const tr = document.createElement('tr');
  tr.dataset.joint = j.joint_id;
  cell(tr, String(j.rank), 'num');
  cell(tr, j.joint_id);
  cell(tr, j.section_id);
  cell(tr, fixed(j.chainage_m, 1), 'num');
  cell(tr, fixed(j.peak_force_ratio_max, 3), 'num');
  cell(tr, fixed(j.excess_over_rolling_dba_max, 1), 'num');
  cell(tr, fixed(j.lden_contribution_dba_per_m, 1), 'num');
  cell(tr, flagsOf(j));
  const box = document.createElement('div');
  box.className = 'trains';
  cell(tr, '').append(box);
  (j.trains || []).forEach((t, i) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'case';
    b.dataset.train = t.train;
    b.title = `Open joint ${j.joint_id} with train ${t.train} in the detail view`;
    b.textContent = `${t.train} ${fixed(t.speed_kmh, 0)} km/h: ${fixed(t.peak_force_kn, 1)} kN, ${fixed(t.peak_force_ratio, 3)}, ${fixed(t.contact_loss_ms, 2)} ms`;
    b.addEventListener('click', () => openJoint(j, i));
    box.append(b);
  });
  if (j.top_n) tr.className = 'top-n';
  return tr;
}

function showMoreRows() {
  const body = $('ranked-table').tBodies[0];
  const next = inv.joints.slice(inv.shown, inv.shown + TABLE_STEP);
  body.append(...next.map(tableRow));
  inv.shown += next.length;
  $('more').hidden = inv.shown >= inv.joints.length;
  const beyond = inv.total > inv.joints.length ? ` (the page holds the first ${inv.joints.length} of ${inv.total}; joints.csv has them all)` : '';
  $('ranked-note').textContent = `${inv.shown} of ${inv.total} joints, worst first${beyond}`;
}

// Opens case t (index into joint.trains) of a joint in the detail view.
async function openJoint(joint, t) {
  if (!joint || t < 0) return;
  clearErrors();
  setStatus(`Opening joint ${joint.joint_id}…`, 'opening');
  try {
    const j = await inventoryJoint(inv.url, joint.joint_id);
    const c = (j.cases || [])[t];
    if (!c) throw new Error(`the server sent no case ${t + 1} for joint ${joint.joint_id}`);
    const { state } = caseState(c, (j.trains || [])[t], j.joint_id, j.section_id);
    location.assign(detailHref(state));
  } catch (e) {
    setStatus(`Joint ${joint.joint_id} could not be opened.`, 'done');
    showProblem(e, `Opening joint ${joint.joint_id}`);
  }
}

// ---------- input ----------

async function computeExample() {
  let body;
  clearErrors();
  setStatus('Reading the example…', 'running');
  try {
    body = JSON.parse(await staticText(EXAMPLE));
  } catch (e) {
    setStatus('The example could not be read.', 'error');
    showProblem(e, `The example (${EXAMPLE}) could not be read`);
    return;
  }
  await submit(body, 'The example network');
}

// The user's files: one inventory JSON, or joints + sections (+ traffic, + options) as a
// multipart upload whose parts keep the file names (the server's messages name them).
async function computeUpload() {
  clearErrors();
  const f = (name) => form.elements[name].files[0];
  if (f('inventory')) {
    let body;
    try {
      body = JSON.parse(await f('inventory').text());
    } catch (e) {
      showProblem(new Error(`${f('inventory').name}: not JSON (${e.message})`), 'The inventory');
      return;
    }
    await submit(body, f('inventory').name);
    return;
  }
  if (!f('joints') || !f('sections')) {
    banner('Choose an inventory JSON file, or at least the joints and the sections files.');
    return;
  }
  const data = new FormData();
  const parts = ['joints', 'sections', 'traffic', 'options'].filter(f);
  for (const part of parts) data.append(part, f(part), f(part).name);
  await submit(data, `The files ${parts.map((p) => f(p).name).join(', ')}`);
}

// A table as a file: fetched with the token (a plain link could not send it).
async function saveTable(b) {
  try {
    download(b.dataset.name, '', await inventoryFile(inv.url, b.dataset.table, b.dataset.format));
  } catch (e) {
    showProblem(e, `${b.dataset.name} could not be downloaded`);
  }
}

function init() {
  $('token').value = getToken();
  $('token').addEventListener('change', () => setToken($('token').value.trim()));
  $('example').addEventListener('click', computeExample);
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    computeUpload();
  });
  $('cancel').addEventListener('click', () => inv.job && inv.job.cancel());
  $('more').addEventListener('click', showMoreRows);
  for (const b of $('downloads').querySelectorAll('button')) b.addEventListener('click', () => saveTable(b));
  window.addEventListener('resize', resizeAll);
  const m = /(?:^#|&)inventory=([^&]+)/.exec(location.hash);
  if (m) reopen(decodeURIComponent(m[1]));
  else document.body.dataset.status = 'idle';
}

// The inventory named in the fragment (a reload, or Back from the detail view).
async function reopen(path) {
  const token = ++inv.token;
  setStatus('Loading the inventory…', 'running');
  try {
    const url = new URL(path, location.href).toString();
    inv.job = await watchInventory(url, (done, total, st, doc) => token === inv.token && progress(done, total, st, doc));
    await follow(inv.job, token, 'The inventory');
  } catch (e) {
    if (token !== inv.token) return;
    setStatus('The inventory of this link is gone (the server keeps results for a limited time).', 'error');
    showProblem(e, 'Loading the inventory');
  }
}

init();
