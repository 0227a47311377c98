// dashboard.e2e.mjs — end-to-end test of the dashboard in headless Debian Chromium.
//
// Starts railimpactd on port 0 with --static-dir dashboard/, drives /usr/bin/chromium with
// playwright-core (from dashboard/node_modules, installed by `npm ci`), and checks what a
// user sees: the default view draws every plot, the Fig. 7 case shows the peak ratio that
// the API itself returns for the same request, a rejected value is marked at its field with
// the server's own message, a link reproduces the view, a speed sweep runs as a job whose
// progress bar reaches the end, and cancel stops a job. No request may leave the server's
// origin. Screenshots go to $RI_E2E_ARTIFACTS (default: ./e2e-artifacts), and also to
// docs/screenshots/ when RI_UPDATE_SCREENSHOTS=1.
//
// Usage: node tests/e2e/dashboard.e2e.mjs --railimpactd PATH [--dashboard DIR]
// Every wait is bounded; the whole run is bounded by RI_E2E_TIMEOUT_S (default 420 s).
import { readFileSync } from 'node:fs';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { colouredPixels as pixelsOf, launchBrowser, shot as shotOf, startServer, waitStatus as waitStatusOf } from './harness.mjs';

let server;
let base;
let browser;
let page;
let offsite;
let origins; // the railimpactd servers this test started
let pageErrors;

async function api(path, body, method = 'POST') {
  const res = await fetch(new URL(path, base), {
    method,
    headers: { 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
    signal: AbortSignal.timeout(120000),
  });
  return { status: res.status, type: res.headers.get('content-type') || '', json: await res.json() };
}

const shot = (name) => shotOf(page, name);
const waitStatus = (want, timeout) => waitStatusOf(page, want, timeout);
const colouredPixels = (id) => pixelsOf(page, id);

// The x range a time plot shows, in its unit (ms).
const xRange = (id) => page.evaluate((pid) => {
  const u = document.getElementById(pid).uplot;
  return [u.scales.x.min, u.scales.x.max];
}, id);

// Every select of the form whose chosen option's text does not fit its box: [name, text].
const cutSelects = () =>
  page.evaluate(() => {
    const ctx = document.createElement('canvas').getContext('2d');
    const out = [];
    for (const sel of document.querySelectorAll('#form select, figcaption select')) {
      if (!sel.offsetParent) continue; // hidden
      const cs = getComputedStyle(sel);
      ctx.font = `${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
      const room = sel.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - 16; // the arrow
      for (const o of sel.options) if (ctx.measureText(o.text).width > room) out.push([sel.name || sel.id, o.text]);
    }
    return out;
  });

// The problem's detail as the page says it beside the field: the leading pointer, or the
// pointer it quotes, replaced by the field's label (written here, not taken from the page).
const besideField = (detail, pointer, label) => {
  const t = detail.startsWith(`${pointer}: `) ? detail.slice(pointer.length + 2) : detail.split(pointer).join(label);
  return t.charAt(0).toUpperCase() + t.slice(1);
};

// The cards, the band table and the plots of issue 11's new outputs show what the API
// returned for the detail case cur (and the sweep plots are drawn).
async function checkQuantities(cur) {
  const text = (id) => page.locator(`#${id}`).textContent();
  for (const k of ['p1_force_kn', 'p1_time_s', 'p2_force_kn', 'p2_time_s', 'p2_jenkins_kn', 'dip_angle_mrad']) assert.ok(Number.isFinite(cur[k]), `the API returns no ${k}`);
  assert.equal(await text('v-p1'), `${cur.p1_force_kn.toFixed(1)} kN at ${(cur.p1_time_s * 1000).toFixed(2)} ms`);
  assert.equal(await text('v-p2'), `${cur.p2_force_kn.toFixed(1)} kN at ${(cur.p2_time_s * 1000).toFixed(2)} ms`);
  assert.equal(await text('v-jenkins'), `${cur.p2_jenkins_kn.toFixed(1)} kN`);
  assert.match(await text('v-jenkins-track'), new RegExp(`M_t ${cur.jenkins.track_mass_kg.toFixed(0)} kg`));
  assert.equal(await text('v-dip'), `${cur.dip_angle_mrad.toFixed(1)} mrad`);
  const sweep = await page.evaluate(() => window.railimpactDashboard.current.sweep.cases.map((c) => [c.speed_kmh, c.p2_force_kn, c.p2_jenkins_kn]));
  assert.ok(sweep.every(([, p2, j]) => Number.isFinite(p2) && Number.isFinite(j)), 'sweep cases without P2');
  const labels = await page.evaluate(() => document.getElementById('plot-p12').uplot.series.slice(1).map((x) => x.label));
  assert.deepEqual(labels, ['P1, this run', 'P2, this run', 'P2 Jenkins, this run']);
  assert.ok((await colouredPixels('plot-p12')) > 50, 'P1/P2 vs speed not drawn');
  assert.ok(cur.pass_by, 'no pass_by in the detail case (the page sends a train)');
  {
    assert.equal(await text('v-laeq'), `${cur.pass_by.laeq_tp_dba.toFixed(1)} dB(A)`);
    assert.equal(await text('v-laeq-without'), `without the joint ${cur.pass_by.laeq_tp_dba_without_joint.toFixed(1)} dB(A)`);
    assert.equal(await text('v-lafmax'), `${cur.pass_by.lafmax_dba.toFixed(1)} dB(A)`);
    const sp = cur.pass_by.sound_power;
    const rows = await page.evaluate(() => [...document.querySelectorAll('#bands-table tbody tr')].map((tr) => [tr.dataset.row, [...tr.cells].slice(1).map((td) => td.textContent)]));
    const want = ['impact_per_wheel_db', 'impact_per_vehicle_db', 'impact_per_metre_db', 'rolling_per_vehicle_db', 'rolling_per_metre_db'];
    assert.deepEqual(rows.map((r) => r[0]), want);
    for (const [k, cells] of rows) assert.deepEqual(cells, sp[k].octave.map((v) => (v === null ? '–' : v.toFixed(1))), k);
    assert.match(await page.locator('#bands-table tbody tr').first().locator('td').first().textContent(), /per wheel, dB re 1 pW$/);
    assert.match(await page.locator('#bands-table tbody tr').nth(2).locator('td').first().textContent(), /per metre, dB re 1 pW\/m$/);
    for (const id of ['plot-bands', 'plot-passby']) assert.ok((await colouredPixels(id)) > 50, `${id} not drawn`);
  }
}

async function setForm(values) {
  for (const [name, v] of Object.entries(values)) {
    const el = page.locator(`#form [name="${name}"]`);
    const kind = await el.evaluate((e) => (e.tagName === 'SELECT' ? 'select' : e.type));
    if (kind === 'checkbox') await el.setChecked(!!v, { timeout: 5000 });
    else if (kind === 'select') await el.selectOption(String(v), { timeout: 5000 });
    else await el.fill(String(v), { timeout: 5000 });
  }
}

// The Fig. 7 case at 80 km/h, written here independently of the page's request builder.
const FIG7 = {
  joint: { type: 'dipped', gap_mm: 7, height_difference_mm: 1, dip_depth_mm: 10, dip_length_m: 0.5 },
  vehicle: { speed_kmh: 80, static_load_kn: 100 },
  track: { preset: 'wu-thompson-2003' },
  output: { history: false },
};
let fig7Ratio = NaN; // the API's peak ratio of FIG7, once fetched
let exampleRatio = NaN; // the page's peak ratio of the example profile
const FIG7_FORM = { type: 'dipped', gap_mm: 7, h_mm: 1, step: 'up', dip_depth_mm: 10, dip_length_m: 0.5, speed_kmh: 80, static_load_kn: 100, sweep: false };

before(async () => {
  ({ proc: server, url: base } = await startServer());
  browser = await launchBrowser();
  ({ page, offsite, origins, pageErrors } = browser);
  origins.add(new URL(base).origin);
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill('SIGTERM');
});

test('first load runs the default Fig. 7 case and a speed sweep, and draws every plot', { timeout: 240000 }, async () => {
  await page.goto(base, { waitUntil: 'load', timeout: 30000 });
  await waitStatus(['done']);
  const cur = await page.evaluate(() => window.railimpactDashboard.current.detail.cases[0]);
  assert.equal(cur.speed_kmh, 80);
  for (const id of ['plot-force', 'plot-disp', 'plot-geom', 'plot-ratio']) {
    assert.ok((await colouredPixels(id)) > 50, `${id} has no curve drawn`);
  }
  // the spectra and noise plots are required as soon as the API returns their fields
  const noise = [
    ['plot-force-spec', cur.force_level_db],
    ['plot-rough', cur.equivalent_roughness_db],
    ['plot-power', cur.sound_power_db],
    ['plot-lwa', cur.sound_power_dba],
    ['plot-leq', cur.equivalent_continuous_dba],
    ['plot-impact', cur.cnossos_impact_roughness_db],
  ];
  for (const [id, field] of noise) {
    if (field !== undefined) assert.ok((await colouredPixels(id)) > 50, `${id} has no curve drawn`);
    else console.log(`# note: the API returns no field for ${id} yet; not checked`);
  }
  const n = await page.evaluate(() => window.railimpactDashboard.current.sweep.cases.length);
  assert.ok(n >= 5, `default sweep has ${n} cases`);
  // the default view is quiet: no warning from any case of the detail run or the sweep
  const warned = await page.evaluate(() => window.railimpactDashboard.current.sweep.cases.concat(window.railimpactDashboard.current.detail.cases).flatMap((c) => c.warnings || []));
  assert.deepEqual(warned, []);
  assert.equal(await page.locator('#warnings').isHidden(), true);
  // the time plots open on the impact, in ms: the peak and every loss of contact inside,
  // far less than the whole record
  const rec = [cur.history.time_s[0] * 1000, cur.history.time_s[cur.history.time_s.length - 1] * 1000];
  for (const id of ['plot-force', 'plot-disp']) {
    const [a, b] = await xRange(id);
    assert.ok(a <= cur.peak_time_s * 1000 && cur.peak_time_s * 1000 <= b, `${id} opens on [${a}, ${b}] ms, the peak is at ${cur.peak_time_s * 1000} ms`);
    for (const iv of cur.contact_loss) assert.ok(a <= iv.start_s * 1000 && iv.end_s * 1000 <= b, `${id}: loss of contact ${iv.start_s}-${iv.end_s} s outside [${a}, ${b}] ms`);
    assert.ok(b - a < 0.3 * (rec[1] - rec[0]), `${id} opens on [${a}, ${b}] ms of a ${rec[0]}-${rec[1]} ms record`);
  }
  assert.match(await page.locator('#plot-force .u-legend .u-series').nth(0).locator('.u-label').textContent(), /ms/);
  await page.locator('#time-full').check();
  const whole = await xRange('plot-force');
  assert.ok(Math.abs(whole[0] - rec[0]) < 1e-6 && Math.abs(whole[1] - rec[1]) < 1e-6, `whole run ${whole} vs ${rec}`);
  await page.locator('#time-full').uncheck();
  // the receptance of the track (Fig. 6) and the joint corrections and contact filter
  // (Fig. 11), which the page asks for (output.receptance)
  const rc = await page.evaluate(() => window.railimpactDashboard.current.detail.model.track.receptance);
  assert.ok(rc && Array.isArray(rc.frequency_hz), 'no model.track.receptance in the response');
  for (const id of ['plot-rec-mag', 'plot-rec-phase', 'plot-rec-error']) assert.ok((await colouredPixels(id)) > 50, `${id} has no curve drawn`);
  const recSeries = await page.evaluate(() => document.getElementById('plot-rec-mag').uplot.series.slice(1).map((x) => x.label));
  assert.deepEqual(recSeries, ['full track model', 'eq. (5) fit', 'wheel (eq. 6)']);
  // the plot's error report is the fit's (receptance_fit), as the API says
  const fitRep = await page.evaluate(() => window.railimpactDashboard.current.detail.model.track.receptance_fit);
  assert.equal(rc.max_error_db, fitRep.max_error_db);
  assert.match(await page.locator('[data-testid=rec-info]').textContent(), new RegExp(`at most ${rc.max_error_db.toFixed(1)} dB off \\(at ${rc.max_error_at_hz.toFixed(0)} Hz\\), ${rc.rms_error_db.toFixed(1)} dB rms`));
  assert.ok(cur.joint_corrections && cur.contact_filter_db, 'no joint corrections or contact filter in the detail case');
  for (const id of ['plot-c12', 'plot-contact-filter']) assert.ok((await colouredPixels(id)) > 50, `${id} has no curve drawn`);
  // P1, P2 beside Jenkins' P2, the dip angle, and the pass-by with its band levels
  await checkQuantities(cur);
  // no select label is cut off
  assert.deepEqual(await cutSelects(), []);
  await shot('dashboard-default');
});

test('the Fig. 7 case shows the peak ratio the API returns for the same request', { timeout: 120000 }, async () => {
  await setForm(FIG7_FORM);
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done');
  const shown = await page.locator('[data-testid=peak-ratio]').textContent();
  const exact = Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'));
  const r = await api('v1/predict', FIG7);
  assert.equal(r.status, 200, JSON.stringify(r.json));
  const want = r.json.cases[0].peak_force_ratio;
  fig7Ratio = want;
  assert.ok(Number.isFinite(want) && want > 1, `API peak ratio ${want}`);
  assert.ok(Math.abs(Number(shown) - want) <= 0.0005 + 1e-12, `page shows ${shown}, API says ${want}`);
  assert.ok(Math.abs(exact - want) <= 1e-9 * want, `page holds ${exact}, API says ${want}`);
  // P2 beside Jenkins and the dip angle, as the API gives them for the same request with the
  // acoustic analysis (P2 is taken from the force at the analysis rate, as the page's); the
  // Fig. 7 joint's 10 mm over 0.5 m is 2α = 4 d / L = 80 mrad
  const ra = await api('v1/predict', { ...FIG7, analysis: {}, train: { vehicles: 8, axles_per_vehicle: 4, length_m: 26.4, axle_positions_m: [3, 5.5, 20.9, 23.4] } });
  assert.equal(ra.status, 200, JSON.stringify(ra.json));
  const c0 = ra.json.cases[0];
  assert.equal(await page.locator('[data-testid=p2]').getAttribute('data-value'), String(c0.p2_force_kn));
  assert.equal(await page.locator('[data-testid=p2-jenkins]').getAttribute('data-value'), String(c0.p2_jenkins_kn));
  assert.ok(Math.abs(c0.dip_angle_mrad - 80) < 1e-9, `dip angle ${c0.dip_angle_mrad}`);
  assert.equal(await page.locator('[data-testid=dip-angle]').textContent(), '80.0 mrad');
  // the default train's pass-by at 7.5 m, as the API gives it for that train
  assert.equal(await page.locator('[data-testid=laeq-tp]').getAttribute('data-value'), String(c0.pass_by.laeq_tp_dba));
  assert.equal(await page.locator('[data-testid=lafmax]').getAttribute('data-value'), String(c0.pass_by.lafmax_dba));
  assert.ok(c0.pass_by.laeq_tp_dba > c0.pass_by.laeq_tp_dba_without_joint, 'the joint adds nothing to the pass-by');
  const peakTxt = await page.locator('#v-peak').textContent();
  assert.ok(Math.abs(parseFloat(peakTxt) - r.json.cases[0].peak_force_kn) <= 0.05 + 1e-9, `peak ${peakTxt} vs ${r.json.cases[0].peak_force_kn}`);
  for (const id of ['plot-force', 'plot-disp', 'plot-geom']) assert.ok((await colouredPixels(id)) > 50, `${id} not drawn`);
  console.log(`# Fig. 7 at 80 km/h: page ${shown}, API ${want}`);
  await shot('dashboard-fig7');
});

test('hovering a plot reads values out; dragging zooms; double-click resets', { timeout: 60000 }, async () => {
  const over = page.locator('#plot-force .u-over');
  const box = await over.boundingBox();
  assert.ok(box && box.width > 100, 'no plot area');
  const before = await page.evaluate(() => {
    const u = document.getElementById('plot-force').uplot;
    return [u.scales.x.min, u.scales.x.max];
  });
  await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
  const value = page.locator('#plot-force .u-legend .u-series').nth(1).locator('.u-value');
  await page.waitForFunction((el) => /kN$/.test(el.textContent), await value.elementHandle(), { timeout: 5000 });
  const xs = page.locator('#plot-force .u-legend .u-series').nth(0).locator('.u-value');
  assert.match(await xs.textContent(), /s$/);
  await page.mouse.move(box.x + box.width * 0.3, box.y + box.height * 0.5);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.45, box.y + box.height * 0.5, { steps: 5 });
  await page.mouse.up();
  const zoomed = await page.evaluate(() => {
    const u = document.getElementById('plot-force').uplot;
    return [u.scales.x.min, u.scales.x.max];
  });
  assert.ok(zoomed[0] > before[0] && zoomed[1] < before[1], `zoom ${before} -> ${zoomed}`);
  // the displacement plot shares the time cursor but keeps its own zoom
  await over.dblclick({ position: { x: box.width * 0.5, y: box.height * 0.5 } });
  const reset = await page.evaluate(() => {
    const u = document.getElementById('plot-force').uplot;
    return [u.scales.x.min, u.scales.x.max];
  });
  assert.deepEqual(reset, before);
});

test('the CSV summary download holds the case the page shows', { timeout: 60000 }, async () => {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 15000 }), page.click('#dl-csv-summary')]);
  const text = readFileSync(await dl.path(), 'utf8');
  const [head, row] = text.trim().split('\n');
  const cols = head.split(',');
  const cells = row.split(/,(?=(?:[^"]*"[^"]*")*[^"]*$)/);
  const ratio = Number(cells[cols.indexOf('peak_force_ratio')]);
  const exact = Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'));
  assert.equal(Number(cells[cols.indexOf('speed_kmh')]), 80);
  assert.equal(ratio, exact);
  const [jdl] = await Promise.all([page.waitForEvent('download', { timeout: 15000 }), page.click('#dl-json')]);
  const j = JSON.parse(readFileSync(await jdl.path(), 'utf8'));
  assert.equal(j.runs[0].detail.cases[0].peak_force_ratio, exact);
});

// A plot whose data did not change is left as it was (plots.js signature()): the same uPlot,
// its zoom kept; the plots the new speed changes are drawn anew with the new case.
test('a run at another speed redraws the time plots and leaves the speed-independent ones as they were', { timeout: 120000 }, async () => {
  const keep = ['plot-geom', 'plot-rec-mag'];
  await page.evaluate((ids) => {
    window.__before = Object.fromEntries([...ids, 'plot-force'].map((id) => [id, document.getElementById(id).uplot]));
    const u = document.getElementById('plot-geom').uplot;
    u.setScale('x', { min: u.scales.x.min / 2, max: u.scales.x.max / 2 }); // a zoom, to be kept
  }, keep);
  await page.evaluate(() => {
    const u = document.getElementById('plot-geom').uplot; // uPlot commits the new scale in a microtask
    window.__zoom = [u.scales.x.min, u.scales.x.max];
  });
  await setForm({ speed_kmh: 100 });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  try {
    const r = await page.evaluate((ids) => {
      const now = (id) => document.getElementById(id).uplot;
      const u = now('plot-geom');
      return { kept: ids.map((id) => now(id) === window.__before[id]), force: now('plot-force') !== window.__before['plot-force'], zoom: [u.scales.x.min, u.scales.x.max], was: window.__zoom };
    }, keep);
    assert.deepEqual(r.kept, keep.map(() => true), `${keep} drawn anew though their data did not change`);
    assert.ok(r.force, 'the force plot was not drawn anew for the new speed');
    assert.deepEqual(r.zoom, r.was, 'the zoom of an unchanged plot was lost');
    assert.match(await page.locator('#plot-force .u-legend .u-series').nth(1).locator('.u-label').textContent(), /100 km\/h/);
  } finally {
    // the tests after this one run the Fig. 7 case at 80 km/h
    await setForm({ speed_kmh: 80 });
    await page.click('#run');
    await waitStatus(['done', 'error']);
  }
  assert.match(await page.locator('#plot-force .u-legend .u-series').nth(1).locator('.u-label').textContent(), /80 km\/h/);
});

test('a dip given by its angle 2α gives the run of the equivalent depth', { timeout: 120000 }, async () => {
  const depthRatio = await page.locator('[data-testid=peak-ratio]').getAttribute('data-value');
  await setForm({ dip_by: 'angle' });
  assert.equal(await page.locator('#form [name=dip_depth_mm]').isVisible(), false);
  await setForm({ dip_angle_mrad: 80 }); // 4 x 10 mm / 0.5 m
  const sent = [];
  const onReq = (q) => q.method() === 'POST' && sent.push(q.postDataJSON());
  page.on('request', onReq);
  await page.click('#run');
  await waitStatus(['done', 'error']);
  page.off('request', onReq);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  assert.equal(sent[0].joint.dip_angle_mrad, 80);
  assert.equal(sent[0].joint.dip_depth_mm, undefined);
  assert.equal(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'), depthRatio);
  const echo = await page.evaluate(() => window.railimpactDashboard.current.detail.model.joint);
  assert.ok(Math.abs(echo.dip_depth_mm - 10) < 1e-9, `model.joint echoes ${JSON.stringify(echo)}`);
  await setForm({ dip_by: 'depth' });
  await page.click('#run');
  await waitStatus(['done', 'error']);
});

test('a link reproduces the view', { timeout: 120000 }, async () => {
  const url = page.url();
  assert.match(url, /#/, 'the view is not in the URL');
  const p2 = await browser.ctx.newPage();
  try {
    await p2.goto(url, { waitUntil: 'load', timeout: 30000 });
    await p2.waitForFunction(() => document.body.dataset.status === 'done', null, { timeout: 120000, polling: 100 });
    const a = await page.locator('[data-testid=peak-ratio]').getAttribute('data-value');
    const b = await p2.locator('[data-testid=peak-ratio]').getAttribute('data-value');
    assert.equal(b, a);
    assert.equal(await p2.locator('#form [name=sweep]').isChecked(), false);
  } finally {
    await p2.close();
  }
});

test('a pinned run stays on the plots and travels with the link', { timeout: 180000 }, async () => {
  const firstColour = await page.evaluate(() => {
    const u = document.getElementById('plot-force').uplot;
    return typeof u.series[1].stroke === 'function' ? u.series[1].stroke(u, 1) : u.series[1].stroke;
  });
  await page.click('#pin');
  await setForm({ speed_kmh: 120 });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done');
  const labels = () => page.evaluate(() => document.getElementById('plot-force').uplot.series.slice(1).map((x) => x.label));
  assert.deepEqual(await labels(), ['force (this run, 120 km/h)', 'force (pin 1, 80 km/h)']);
  // the pinned run keeps the colour it had, the new run gets another one (every plot)
  const strokes = (id) => page.evaluate((pid) => {
    const u = document.getElementById(pid).uplot;
    return u.series.slice(1).map((x, i) => (typeof x.stroke === 'function' ? x.stroke(u, i + 1) : x.stroke));
  }, id);
  const [now, pinned] = await strokes('plot-force');
  assert.notEqual(now, pinned);
  assert.equal(pinned, firstColour);
  const ratio = await strokes('plot-ratio');
  assert.equal(new Set(ratio).size, ratio.length, `ratio-vs-speed colours ${ratio}`);
  assert.equal(await page.locator('#runs-table tbody tr').count(), 2);
  const p2 = await browser.ctx.newPage();
  try {
    await p2.goto(page.url(), { waitUntil: 'load', timeout: 30000 });
    await p2.waitForFunction(() => document.body.dataset.status === 'done', null, { timeout: 120000, polling: 100 });
    assert.equal(await p2.locator('#runs-table tbody tr').count(), 2);
    const l2 = await p2.evaluate(() => document.getElementById('plot-force').uplot.series.slice(1).map((x) => x.label));
    assert.deepEqual(l2, await labels());
  } finally {
    await p2.close();
  }
  await page.click('#clear-pins');
  await setForm({ speed_kmh: 80 });
  assert.equal(await page.locator('#runs-table tbody tr').count(), 1);
  assert.doesNotMatch(page.url(), /pin=/);
});

test('a measured profile loaded from a CSV file runs and draws its geometry', { timeout: 120000 }, async () => {
  // the Fig. 7 dip sampled every 10 mm, as a measured file would give it (x_m, dip_mm)
  const lines = ['x_m,dip_mm'];
  for (let i = -60; i <= 60; i++) {
    const x = i / 100;
    if (Math.abs(x) < 0.0035) continue;
    const u = Math.max(0, 1 - Math.abs(x) / 0.5);
    lines.push(`${x.toFixed(2)},${(10 * u * u - (x > 0 ? 1 : 0)).toFixed(4)}`);
  }
  await setForm({ type: 'profile' });
  await page.setInputFiles('#profile-file', { name: 'joint.csv', mimeType: 'text/csv', buffer: Buffer.from(lines.join('\n')) });
  await page.waitForFunction(() => document.querySelector('[name=profile_csv]').value.startsWith('x_m,dip_mm'), null, { timeout: 5000 });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const model = await page.evaluate(() => window.railimpactDashboard.current.detail.model.joint);
  assert.equal(model.type, 'profile');
  assert.equal(model.profile.x_m.length, lines.length - 1);
  assert.ok((await colouredPixels('plot-geom')) > 50, 'geometry not drawn');
  const ratio = Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'));
  assert.ok(ratio > 1, `peak ratio ${ratio}`);
  console.log(`# measured-profile copy of the Fig. 7 joint: peak ratio ${ratio} (analytic joint: ${fig7Ratio})`);
  // the same joint, sampled every 10 mm, must behave like the analytic one (a flipped dip
  // sign or a mangled column would not)
  assert.ok(Math.abs(ratio / fig7Ratio - 1) < 0.05, `profile ${ratio} vs analytic ${fig7Ratio}`);
  await setForm({ type: 'dipped' });
});

test('the measured-profile box holds a working example', { timeout: 120000 }, async () => {
  await setForm({ type: 'profile' });
  await page.click('#profile-example');
  const text = await page.locator('#form [name=profile_csv]').inputValue();
  const points = text.split('\n').filter((l) => /^-?\d/.test(l)).map((l) => l.split(',').map(Number));
  assert.ok(points.length >= 8, `example has ${points.length} points`);
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const model = await page.evaluate(() => window.railimpactDashboard.current.detail.model.joint);
  assert.deepEqual(model.profile.x_m, points.map((p) => p[0]));
  assert.deepEqual(model.profile.dip_mm, points.map((p) => p[1]));
  exampleRatio = Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'));
  // the example is the Fig. 7 joint sampled every 50 mm: it must behave like it
  assert.ok(Math.abs(exampleRatio / fig7Ratio - 1) < 0.02, `example ${exampleRatio} vs analytic ${fig7Ratio}`);
  await shot('dashboard-profile');
});

test('a profile with decimal commas gives the same run; an ambiguous one is refused at the box', { timeout: 120000 }, async () => {
  const text = await page.locator('#form [name=profile_csv]').inputValue();
  // as a spreadsheet in a decimal-comma locale saves it: ';' between columns
  const semicolon = text.replace(/,/g, ';').replace(/(\d)\.(\d)/g, '$1,$2');
  assert.match(semicolon, /-0,500;0,00/);
  await setForm({ profile_csv: semicolon });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  assert.equal(Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value')), exampleRatio);
  // decimal commas with commas between the columns cannot be read: refused before sending
  const posts = [];
  const onReq = (r) => r.method() === 'POST' && posts.push(r.url());
  page.on('request', onReq);
  await setForm({ profile_csv: '-0,50,0,0\n-0,25,2,5\n0,25,2,2\n0,50,0,0\n' });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  page.off('request', onReq);
  assert.deepEqual(posts, []);
  const msg = await page.locator('label.col:has([name=profile_csv]) + .field-error').textContent({ timeout: 5000 });
  assert.match(msg, /^line 1 .*decimal commas.*";"/);
  await page.click('#profile-example');
  await setForm({ type: 'dipped' });
});

test('the track form sends pad, sleeper, ballast and rail parameters and shows the fit', { timeout: 120000 }, async () => {
  await setForm({ preset: 'parameters' });
  assert.equal(await page.locator('#form [name=pad_stiffness_n_per_m2]').isVisible(), true);
  assert.equal(await page.locator('#form [name=pad_stiffness_n_per_m2]').getAttribute('placeholder'), '5.83e8'); // Table 1, from v1/presets
  const track = { pad: { stiffness_n_per_m2: 1.2e9 }, sleeper: { mass_kg_per_m: 150 }, ballast: { loss_factor: 0.5 }, rail: { area_moment_m4: 2.5e-5 } };
  await page.locator('#rail-params summary').click();
  await setForm({ pad_stiffness_n_per_m2: '1.2e9', sleeper_mass_kg_per_m: '150', ballast_loss_factor: '0.5', rail_area_moment_m4: '2.5e-5' });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const r = await api('v1/predict', { ...FIG7, track });
  assert.equal(r.status, 200, JSON.stringify(r.json));
  const mt = await page.evaluate(() => window.railimpactDashboard.current.detail.model.track);
  assert.deepEqual(mt.parameters, r.json.model.track.parameters);
  assert.equal(mt.source, 'parameters');
  const shown = Number(await page.locator('[data-testid=peak-ratio]').getAttribute('data-value'));
  const want = r.json.cases[0].peak_force_ratio;
  assert.ok(Math.abs(shown - want) <= 1e-9 * want, `page ${shown}, API ${want} for the same track`);
  assert.ok(Math.abs(want / fig7Ratio - 1) > 0.01, `a stiffer pad and a lighter sleeper leave the peak ratio at ${want} (Table 1: ${fig7Ratio})`);
  // the fit quality, as the API reports it
  const fit = r.json.model.track.receptance_fit;
  const info = await page.locator('[data-testid=fit-info]').textContent();
  assert.ok(info.includes(`at most ${fit.max_error_db.toFixed(1)} dB`) && info.includes(`${fit.rms_error_db.toFixed(1)} dB rms`), info);
  // the receptance plot shows this track's fit, with its report
  assert.ok((await colouredPixels('plot-rec-mag')) > 50, 'receptance not drawn');
  assert.equal(mt.receptance.max_error_db, fit.max_error_db);
  assert.ok((await page.locator('[data-testid=rec-info]').textContent()).includes(`at most ${fit.max_error_db.toFixed(1)} dB`));
  assert.deepEqual(await cutSelects(), []);
  await shot('dashboard-track');
  // a value out of range is marked at its field, in words
  await setForm({ pad_stiffness_n_per_m2: '1' });
  await page.click('#run');
  await waitStatus(['done', 'error']);
  const bad = await api('v1/predict', { ...FIG7, track: { pad: { stiffness_n_per_m2: 1 } } });
  assert.equal(bad.json.field, '/track/pad/stiffness_n_per_m2');
  const msg = await page.locator('label.row:has([name=pad_stiffness_n_per_m2]) + .field-error').textContent({ timeout: 5000 });
  assert.equal(msg, besideField(bad.json.detail, bad.json.field, 'Pad stiffness'));
  for (const k of ['pad_stiffness_n_per_m2', 'sleeper_mass_kg_per_m', 'ballast_loss_factor', 'rail_area_moment_m4']) await setForm({ [k]: '' });
  await setForm({ preset: 'wu-thompson-2003' });
});

test('a rejected value is marked at its field with the server message', { timeout: 60000 }, async () => {
  await setForm({ gap_mm: -5 });
  await page.click('#run');
  await waitStatus(['error', 'done']);
  const r = await api('v1/predict', { ...FIG7, joint: { ...FIG7.joint, gap_mm: -5 } });
  assert.equal(r.status, 422);
  assert.match(r.type, /problem\+json/);
  assert.equal(r.json.field, '/joint/gap_mm');
  const msg = await page.locator('label.row:has([name=gap_mm]) + .field-error').textContent({ timeout: 5000 });
  // the server's message, in the form's words: its pointer becomes the field's label
  assert.equal(msg, besideField(r.json.detail, r.json.field, 'Gap width'));
  assert.doesNotMatch(await page.locator('#banner').textContent(), /\/joint|gap_mm/);
  assert.equal(await page.locator('#form [name=gap_mm]').getAttribute('aria-invalid'), 'true');
  await shot('dashboard-field-error');
  await setForm({ gap_mm: 7 });
});

test('a speed sweep runs as a job and its progress bar reaches the end', { timeout: 300000 }, async () => {
  await page.evaluate(() => {
    window.__progress = [];
    const p = document.getElementById('progress');
    new MutationObserver(() => window.__progress.push([Number(p.value), Number(p.max), !document.getElementById('job').hidden])).observe(p, { attributes: true });
  });
  const jobPosts = [];
  const onReq = (r) => {
    if (r.method() === 'POST' && /\/v1\/predictions$/.test(r.url())) jobPosts.push(r.url());
  };
  page.on('request', onReq);
  await setForm({ sweep: true, sweep_from: 20, sweep_to: 200, sweep_step: 10 });
  await page.click('#run');
  await page.locator('#job').waitFor({ state: 'visible', timeout: 60000 });
  await shot('dashboard-sweep-running');
  await waitStatus(['done', 'error'], 240000);
  page.off('request', onReq);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done');
  assert.equal(jobPosts.length, 1, 'the sweep was not sent as a job');
  const prog = await page.evaluate(() => window.__progress);
  const last = prog[prog.length - 1];
  assert.ok(last, 'the progress bar never moved');
  assert.equal(last[1], 19, 'progress total');
  assert.equal(last[0], last[1], `progress ended at ${last[0]} / ${last[1]}`);
  for (let i = 1; i < prog.length; i++) assert.ok(prog[i][0] >= prog[i - 1][0], 'progress went backwards');
  assert.equal(await page.locator('#job').isHidden(), true);
  const cases = await page.evaluate(() => window.railimpactDashboard.current.sweep.cases.map((c) => [c.speed_kmh, c.peak_force_ratio]));
  assert.equal(cases.length, 19);
  assert.ok((await colouredPixels('plot-ratio')) > 50, 'ratio vs speed not drawn');
  await shot('dashboard-sweep');
});

// Runs a 901-case sweep at 0.5-5 km/h with the default train's pass-by (the slowest cases
// there are: a minute of work on two workers under ASan), clicks Cancel as soon as the job's
// box shows, and checks that exactly one DELETE went out and that the job ends cancelled
// within a bounded time.
async function cancelledSweep() {
  const deletes = [];
  const onReq = (r) => {
    if (r.method() === 'DELETE' && /\/v1\/predictions\//.test(r.url())) deletes.push(r.url());
  };
  page.on('request', onReq);
  await setForm({ sweep: true, sweep_from: 0.5, sweep_to: 5, sweep_step: 0.005 });
  await page.click('#run');
  await page.locator('#job').waitFor({ state: 'visible', timeout: 60000 });
  await page.click('#cancel');
  await waitStatus(['cancelled', 'done', 'error'], 240000);
  page.off('request', onReq);
  assert.equal(deletes.length, 1, 'no DELETE sent');
  const st = await page.evaluate(() => document.body.dataset.status);
  assert.equal(st, 'cancelled', `status after cancel: ${st}`);
  // the server ends the job when its worker sees the request (cancel_requested until then),
  // within a bounded time
  let job;
  for (const t0 = Date.now(); Date.now() - t0 < 60000; await new Promise((r) => setTimeout(r, 200))) {
    job = await api(new URL(deletes[0]).pathname.slice(1), undefined, 'GET');
    if (job.status === 404 || /cancel/.test(String(job.json.status))) break;
    assert.equal(job.json.cancel_requested, true, `job after DELETE: ${JSON.stringify(job.json).slice(0, 200)}`);
  }
  assert.ok(job.status === 404 || /cancel/.test(String(job.json.status)), `job 60 s after cancel: ${job.status} ${JSON.stringify(job.json).slice(0, 200)}`);
  await setForm({ sweep: false });
}

test('cancel stops a sweep job, clicked even before the page knows the job', { timeout: 300000 }, async () => {
  // The job's POST is held for 1.5 s, so the click lands before the page knows the job's URL
  // (the page cancels it as soon as it does) or, if the page is slow to take the click, just
  // after: either way long before the minute of work can end. Without the hold the test
  // depended on the job outlasting the page's redraw after Run, which takes the browser
  // tens of seconds under load.
  let held = 0;
  const hold = async (route) => {
    if (route.request().method() !== 'POST') return route.continue();
    held++;
    await new Promise((r) => setTimeout(r, 1500));
    return route.continue();
  };
  await page.route('**/v1/predictions', hold);
  try {
    await cancelledSweep();
  } finally {
    await page.unroute('**/v1/predictions', hold);
  }
  assert.equal(held, 1, 'the job POST was not held');
});

test('a second sweep axis draws one curve per value (Fig. 8 style)', { timeout: 240000 }, async () => {
  await setForm({ sweep: true, sweep_from: 40, sweep_to: 200, sweep_step: 40, family_field: 'height_difference_mm', family_values: '0, 2' });
  await page.click('#run');
  await waitStatus(['done', 'error', 'cancelled'], 200000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const series = await page.evaluate(() => document.getElementById('plot-ratio').uplot.series.slice(1).map((s) => s.label));
  assert.deepEqual(series, ['this run, height difference 0 mm', 'this run, height difference 2 mm']);
  const cases = await page.evaluate(() => window.railimpactDashboard.current.sweep.cases.map((c) => c.parameters));
  assert.equal(cases.length, 10);
  await shot('dashboard-family');
  await setForm({ family_values: '', family_field: '', sweep: false });
});

test('a server started with --token asks for the token and then works', { timeout: 120000 }, async () => {
  const secret = 'e2e-secret-token';
  const { proc, url } = await startServer(['--token', secret]);
  origins.add(new URL(url).origin);
  const p2 = await browser.ctx.newPage();
  try {
    await p2.goto(`${url}#sweep=false`, { waitUntil: 'load', timeout: 30000 });
    await p2.waitForFunction(() => document.body.dataset.status === 'error', null, { timeout: 60000, polling: 100 });
    assert.equal(await p2.locator('#access').isVisible(), true);
    assert.match(await p2.locator('label.row:has(#token) + .field-error').textContent(), /token/);
    await p2.fill('#token', secret);
    await p2.click('#run');
    await p2.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.status), null, { timeout: 60000, polling: 100 });
    assert.equal(await p2.evaluate(() => document.body.dataset.status), 'done');
    assert.doesNotMatch(p2.url(), new RegExp(secret), 'the token leaked into the URL');
  } finally {
    await p2.close();
    proc.kill('SIGTERM');
  }
});

test('no request left the server origin and the page logged no error', () => {
  assert.deepEqual(offsite, []);
  assert.deepEqual(pageErrors, []);
});
