// inventory.e2e.mjs — end-to-end test of the network inventory page (dashboard/
// inventory.html) in headless Debian Chromium, against railimpactd's /v1/inventories.
//
// The bundled example network computed from the page: the progress ends at the API's case
// count, the ranked table is the API's joints table in its order, the strip chart has one
// point per joint at its line chainage (the sections end to end, computed here from
// examples/inventory/inventory.json) and the section boundaries with their speeds; a click
// on a joint of the chart, and a train button of the table, open that case in the detail
// view with the joint's, the train's and the section's parameters in the form and the
// inventory's own peak force ratio on the card; Back shows the inventory again. The CSV
// files uploaded from the page give the same ranked joints; a bad CSV is named beside its
// file. An inventory JSON file runs with rising progress and Cancel stops it. The
// compiled-in copy serves the page and the example files. No request leaves the
// server's origin and the page logs no error.
//
// Usage: node tests/e2e/inventory.e2e.mjs --railimpactd PATH [--dashboard DIR]
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { colouredPixels, launchBrowser, repo, shot, startServer, waitStatus } from './harness.mjs';

const EXAMPLE_DIR = join(repo, 'examples', 'inventory');
const example = JSON.parse(readFileSync(join(EXAMPLE_DIR, 'inventory.json'), 'utf8'));

let server;
let base;
let browser;
let page;
let tmp;
let exampleJoints; // the API's JSON joints table of the example, as the page computed it

async function getJson(url) {
  const res = await fetch(url, { headers: { Accept: 'application/json' }, signal: AbortSignal.timeout(60000) });
  assert.equal(res.status, 200, `GET ${url}: ${res.status}`);
  return { json: await res.json(), res };
}

// The inventory the page shows, as the API answers it: its status and its joints table.
async function apiOfPage() {
  const url = await page.evaluate(() => window.railimpactInventory.url);
  assert.ok(url, 'the page names no inventory');
  const { json: status } = await getJson(url);
  const { json: joints, res } = await getJson(`${url}/joints`);
  assert.equal(Number(res.headers.get('x-total-count')), joints.length);
  return { url, status, joints };
}

const tableJoints = () => page.evaluate(() => [...document.querySelectorAll('#ranked-table tbody tr')].map((tr) => [tr.dataset.joint, ...[...tr.cells].slice(0, 5).map((td) => td.textContent)]));

// The line chainage of every joint of the example: its section's start (the sections end
// to end in input order) + its chainage.
function exampleLine() {
  const start = {};
  let at = 0;
  const sections = example.sections.map((s) => {
    start[s.id] = at;
    at += s.length_m;
    return [s.id, start[s.id], at];
  });
  return { sections, x: Object.fromEntries(example.joints.map((j) => [j.id, start[j.section] + j.chainage_m])) };
}

before(async () => {
  ({ proc: server, url: base } = await startServer());
  browser = await launchBrowser();
  page = browser.page;
  browser.origins.add(new URL(base).origin);
  tmp = mkdtempSync(join(tmpdir(), 'ri-e2e-inventory-'));
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill('SIGTERM');
  if (tmp) rmSync(tmp, { recursive: true, force: true });
});

test('the example network: progress, the ranked table and the strip chart of the line', { timeout: 180000 }, async () => {
  await page.goto(new URL('inventory.html', base).toString(), { waitUntil: 'load', timeout: 30000 });
  await waitStatus(page, ['idle'], 20000);
  // every progress text the page shows, from the first answer on
  await page.evaluate(() => {
    window.seenProgress = [];
    new MutationObserver(() => window.seenProgress.push(document.getElementById('progress-text').textContent)).observe(document.getElementById('progress-text'), { childList: true, characterData: true, subtree: true });
  });
  await page.click('#example');
  await waitStatus(page, ['done', 'error', 'cancelled'], 150000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const { url, status, joints } = await apiOfPage();
  exampleJoints = joints;
  assert.equal(status.status, 'done');
  assert.match(page.url(), /#inventory=v1%2Finventories%2F/);
  assert.equal(joints.length, example.joints.length);
  const cases = example.joints.reduce((n, j) => n + example.sections.find((s) => s.id === j.section).traffic.length, 0);
  assert.equal(status.cases_total, cases);
  const seen = await page.evaluate(() => window.seenProgress);
  assert.equal(seen[seen.length - 1], `${cases} / ${cases} cases, ${status.cache_hits} from the cache`);
  assert.equal(await page.locator('#v-cases').textContent(), String(cases));
  assert.equal(await page.locator('#v-cache').textContent(), `${status.summary.cases_computed} / ${status.summary.cache_hits}`);

  // the ranked table: the API's joints in the API's order, with its numbers
  const rows = await tableJoints();
  assert.deepEqual(rows.map((r) => r[0]), joints.map((j) => j.joint_id));
  for (const [k, r] of rows.entries()) {
    const j = joints[k];
    assert.deepEqual(r.slice(1), [String(j.rank), j.joint_id, j.section_id, j.chainage_m.toFixed(1), j.peak_force_ratio_max.toFixed(3)]);
  }
  assert.deepEqual(joints.map((j) => j.rank), joints.map((_, i) => i + 1));
  for (let k = 1; k < joints.length; k++) assert.ok(joints[k - 1].peak_force_ratio_max >= joints[k].peak_force_ratio_max, 'the API ranks by peak force ratio');

  // the strip chart: one point per joint at its line chainage, the sections and their speeds
  const line = exampleLine();
  const chart = await page.evaluate(() => {
    const el = document.getElementById('plot-line');
    const u = el.uplot;
    return { points: Number(el.dataset.points), sections: JSON.parse(el.dataset.sections), data: u.data.map((d) => [...d]), axes: u.axes.map((a) => a.label), x: [u.scales.x.min, u.scales.x.max] };
  });
  assert.equal(chart.points, example.joints.length);
  assert.equal(chart.data[0].length, example.joints.length);
  const byX = [...joints].sort((a, b) => line.x[a.joint_id] - line.x[b.joint_id]);
  assert.deepEqual(chart.data[0], byX.map((j) => line.x[j.joint_id]));
  assert.deepEqual(chart.data[1], byX.map((j) => j.peak_force_ratio_max));
  assert.deepEqual(chart.data[2], byX.map((j) => j.excess_over_rolling_dba_max));
  assert.deepEqual(chart.sections.map((s) => s.slice(0, 3)), line.sections);
  for (const [k, s] of example.sections.entries()) {
    const label = chart.sections[k][3];
    assert.ok(label.startsWith(`${s.id} · ${s.speed_kmh} km/h`), label);
    for (const t of s.traffic) if (t.speed_kmh && t.speed_kmh !== s.speed_kmh) assert.ok(label.includes(`${t.train} ${t.speed_kmh} km/h`), label);
  }
  assert.deepEqual(chart.x, [0, line.sections[line.sections.length - 1][2]], 'the chart opens on the whole line');
  assert.match(chart.axes[0], /chainage \(m\)/);
  assert.match(chart.axes[1], /peak force \/ static wheel load \(–\)/);
  assert.match(chart.axes[2], /dB\(A\)/);
  assert.ok((await colouredPixels(page, 'plot-line')) > 50, 'no joint drawn on the strip chart');
  await shot(page, 'inventory-example');
  assert.ok(url);
});

test('a click on a joint of the strip chart opens its worst case in the detail view', { timeout: 180000 }, async () => {
  const top = exampleJoints[0]; // rank 1
  const worst = top.trains.reduce((a, t) => (t.peak_force_ratio > a.peak_force_ratio ? t : a));
  const input = example.joints.find((j) => j.id === top.joint_id);
  const section = example.sections.find((s) => s.id === input.section);
  const entry = section.traffic.find((t) => t.train === worst.train);
  const train = example.trains[worst.train];
  // the point of that joint, in the page's pixels
  const at = await page.evaluate((id) => {
    const u = document.getElementById('plot-line').uplot;
    const i = u.data[0].findIndex((_, k) => u.series[0].value(u, u.data[0][k], 0, k).startsWith(`${id} `));
    const r = u.over.getBoundingClientRect();
    return { i, x: r.left + u.valToPos(u.data[0][i], 'x'), y: r.top + u.valToPos(u.data[1][i], 'ratio') };
  }, top.joint_id);
  assert.ok(at.i >= 0, `joint ${top.joint_id} is not on the chart`);
  await page.mouse.move(at.x, at.y);
  await Promise.all([page.waitForURL(/\/index\.html#/, { timeout: 30000 }), page.mouse.click(at.x, at.y)]);
  await waitStatus(page, ['done', 'error'], 150000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const field = (name) => page.locator(`#form [name="${name}"]`).inputValue();
  const j = input.joint;
  assert.equal(await field('type'), j.type);
  assert.equal(Number(await field('gap_mm')), j.gap_mm);
  assert.equal(Number(await field('h_mm')), Math.abs(j.height_difference_mm));
  assert.equal(await field('step'), j.height_difference_mm < 0 ? 'down' : 'up');
  assert.equal(Number(await field('speed_kmh')), entry.speed_kmh ?? section.speed_kmh);
  assert.equal(Number(await field('static_load_kn')), train.vehicle.static_load_kn);
  assert.equal(Number(await field('unsprung_mass_kg')), train.vehicle.unsprung_mass_kg);
  assert.equal(Number(await field('wheel_radius_m')), train.vehicle.wheel_radius_m);
  assert.equal(await field('wheel_roughness'), train.vehicle.wheel_roughness ?? '');
  assert.equal(Number(await field('train_vehicles')), train.vehicles);
  assert.equal(Number(await field('train_axles_per_vehicle')), train.axles_per_vehicle);
  // the detail view computes the inventory's case: the same peak force ratio
  const ratio = await page.evaluate(() => window.railimpactDashboard.current.detail.cases[0].peak_force_ratio);
  assert.ok(Math.abs(ratio / worst.peak_force_ratio - 1) < 1e-9, `detail ${ratio} vs inventory ${worst.peak_force_ratio}`);
  assert.equal(await page.locator('#v-ratio').textContent(), worst.peak_force_ratio.toFixed(3));
  assert.match(await page.locator('#origin-text').textContent(), new RegExp(`^Joint ${top.joint_id} of an inventory \\(section ${section.id}, train ${worst.train} at ${entry.speed_kmh ?? section.speed_kmh} km/h; the inventory's peak / static load ${worst.peak_force_ratio.toFixed(3)}\\)\\.$`));
  await shot(page, 'inventory-detail', { fullPage: false });
  // Back: the inventory again, from the link
  await page.goBack({ waitUntil: 'load' });
  await waitStatus(page, ['done', 'error'], 60000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  assert.deepEqual((await tableJoints()).map((r) => r[0]), exampleJoints.map((x) => x.joint_id));
});

test("a train button of the table opens that train's case of a dipped joint", { timeout: 180000 }, async () => {
  const row = exampleJoints.find((x) => example.joints.find((j) => j.id === x.joint_id).joint.type === 'dipped');
  const input = example.joints.find((j) => j.id === row.joint_id);
  const t = row.trains[row.trains.length - 1];
  await Promise.all([page.waitForURL(/\/index\.html#/, { timeout: 30000 }), page.click(`#ranked-table tr[data-joint="${row.joint_id}"] button[data-train="${t.train}"]`)]);
  await waitStatus(page, ['done', 'error'], 150000);
  const field = (name) => page.locator(`#form [name="${name}"]`).inputValue();
  assert.equal(await field('type'), 'dipped');
  assert.equal(await field('dip_by'), 'depth');
  assert.equal(Number(await field('dip_depth_mm')), input.joint.dip_depth_mm);
  assert.equal(Number(await field('dip_length_m')), input.joint.dip_length_m);
  assert.equal(Number(await field('speed_kmh')), t.speed_kmh);
  const ratio = await page.evaluate(() => window.railimpactDashboard.current.detail.cases[0].peak_force_ratio);
  assert.ok(Math.abs(ratio / t.peak_force_ratio - 1) < 1e-9, `detail ${ratio} vs inventory ${t.peak_force_ratio}`);
});

test('the CSV files uploaded from the page give the same ranked joints', { timeout: 180000 }, async () => {
  await page.goto(new URL('inventory.html', base).toString(), { waitUntil: 'load', timeout: 30000 });
  await waitStatus(page, ['idle'], 20000);
  for (const part of ['joints', 'sections', 'traffic']) await page.setInputFiles(`#form [name="${part}"]`, join(EXAMPLE_DIR, `${part}.csv`));
  await page.setInputFiles('#form [name="options"]', join(EXAMPLE_DIR, 'options.json'));
  await page.click('#upload');
  await waitStatus(page, ['done', 'error', 'cancelled'], 150000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const { joints } = await apiOfPage();
  assert.deepEqual(joints, exampleJoints);
  assert.deepEqual((await tableJoints()).map((r) => r[0]), exampleJoints.map((x) => x.joint_id));
  assert.equal(await page.locator('#plot-line').getAttribute('data-points'), String(example.joints.length));
});

test('a bad CSV is refused beside its file, naming the row and column, and nothing runs', { timeout: 60000 }, async () => {
  await page.goto(new URL('inventory.html', base).toString(), { waitUntil: 'load', timeout: 30000 });
  await waitStatus(page, ['idle'], 20000);
  const bad = readFileSync(join(EXAMPLE_DIR, 'joints.csv'), 'utf8').replace('J2,S1,400,400,0,dipped,7,', 'J2,S1,400,400,0,dipped,"7,5",');
  assert.notEqual(bad, readFileSync(join(EXAMPLE_DIR, 'joints.csv'), 'utf8'));
  writeFileSync(join(tmp, 'joints.csv'), bad);
  await page.setInputFiles('#form [name="joints"]', join(tmp, 'joints.csv'));
  await page.setInputFiles('#form [name="sections"]', join(EXAMPLE_DIR, 'sections.csv'));
  await page.setInputFiles('#form [name="traffic"]', join(EXAMPLE_DIR, 'traffic.csv'));
  await page.click('#upload');
  await waitStatus(page, ['error', 'done'], 60000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'error');
  const msg = await page.locator('label.row:has([name="joints"]) + .field-error').textContent();
  assert.match(msg, /^joints\.csv row 3, column gap_mm: .*decimal comma/);
  assert.equal(await page.locator('[name="joints"]').getAttribute('aria-invalid'), 'true');
  assert.doesNotMatch(page.url(), /#inventory=/);
  await shot(page, 'inventory-bad-csv');
});

test('1200 identical joints: one case simulated, the rest from the cache, read in pages', { timeout: 180000 }, async () => {
  const n = 1200;
  const net = {
    trains: { ic: example.trains.ic },
    sections: [{ id: 'L1', length_m: 10 * n, speed_kmh: 100, traffic: [{ train: 'ic', day: 4, evening: 2, night: 1 }] }],
    joints: Array.from({ length: n }, (_, k) => ({ id: `C${k + 1}`, section: 'L1', chainage_m: 10 * k + 5, joint: { type: 'flat', gap_mm: 6, height_difference_mm: 1 } })),
  };
  writeFileSync(join(tmp, 'catalogue.json'), JSON.stringify(net));
  const pages = [];
  const onRequest = (r) => /\/joints\?/.test(r.url()) && pages.push(new URL(r.url()).searchParams.get('offset'));
  page.on('request', onRequest);
  await page.goto(new URL('inventory.html', base).toString(), { waitUntil: 'load', timeout: 30000 });
  await waitStatus(page, ['idle'], 20000);
  await page.setInputFiles('#form [name="inventory"]', join(tmp, 'catalogue.json'));
  await page.click('#upload');
  await waitStatus(page, ['done', 'error', 'cancelled'], 150000);
  page.off('request', onRequest);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.locator('#banner').textContent());
  const { status, joints } = await apiOfPage();
  assert.equal(status.summary.cases_computed, 1);
  assert.equal(status.summary.cache_hits, n - 1);
  assert.equal(await page.locator('#v-cache').textContent(), `1 / ${n - 1}`);
  assert.deepEqual(pages, ['0', '1000'], 'the joints are read in pages of 1000');
  assert.equal(await page.locator('#plot-line').getAttribute('data-points'), String(n));
  assert.equal(await page.locator('#ranked-table tbody tr').count(), 100);
  await page.click('#more');
  assert.equal(await page.locator('#ranked-table tbody tr').count(), 200);
  assert.match(await page.locator('#ranked-note').textContent(), new RegExp(`^200 of ${n} joints`));
  assert.deepEqual((await tableJoints()).map((r) => r[0]), joints.slice(0, 200).map((j) => j.joint_id));
});

test('an inventory JSON file runs with rising progress, and Cancel stops it', { timeout: 180000 }, async () => {
  // 3000 distinct dipped joints on one section at 1 km/h, both trains of the example: the
  // wheel is in the dip for 1.8 s, all of it steps in contact whatever the integrator (about
  // 25 ms a case under ASan, over a minute of work on two workers for the 6000 cases), so the
  // click lands while it runs however slowly the page, busy redrawing, takes it. Flat joints
  // at walking pace no longer do: past the step, the settling tail is one linear solution.
  const nJoints = 3000;
  const nCases = 2 * nJoints;
  const net = {
    trains: example.trains,
    sections: [{ id: 'L1', length_m: 7000, speed_kmh: 1, traffic: [{ train: 'ic', day: 4, evening: 2, night: 1 }, { train: 'reg', day: 2, evening: 1, night: 1 }] }],
    joints: Array.from({ length: nJoints }, (_, k) => ({
      id: `K${k + 1}`, section: 'L1', chainage_m: 2 * k + 5,
      joint: { type: 'dipped', gap_mm: 5 + k / 1000, height_difference_mm: 1, dip_depth_mm: 10, dip_length_m: 0.5 },
    })),
  };
  writeFileSync(join(tmp, 'long-line.json'), JSON.stringify(net));
  await page.goto(new URL('inventory.html', base).toString(), { waitUntil: 'load', timeout: 30000 });
  await waitStatus(page, ['idle'], 20000);
  await page.setInputFiles('#form [name="inventory"]', join(tmp, 'long-line.json'));
  await page.evaluate(() => {
    window.seenDone = [];
    const p = document.getElementById('progress');
    new MutationObserver(() => window.seenDone.push([p.value, p.max])).observe(p, { attributes: true });
  });
  await page.click('#upload');
  await page.waitForFunction(() => window.seenDone.some(([v]) => v >= 2), null, { timeout: 120000, polling: 100 });
  await page.click('#cancel');
  await waitStatus(page, ['cancelled', 'done', 'error'], 60000);
  assert.equal(await page.evaluate(() => document.body.dataset.status), 'cancelled', await page.locator('#banner').textContent());
  const seen = await page.evaluate(() => window.seenDone);
  assert.ok(seen.every(([, max]) => max === 1 || max === nCases), JSON.stringify(seen.slice(0, 5)));
  for (let k = 1; k < seen.length; k++) assert.ok(seen[k][0] >= seen[k - 1][0], 'the progress went back');
  // the server stops the run when its workers see the request (cancel_requested until then)
  const url = await page.evaluate(() => window.railimpactInventory.url);
  let json;
  for (const t0 = Date.now(); Date.now() - t0 < 60000; await new Promise((r) => setTimeout(r, 200))) {
    ({ json } = await getJson(url));
    if (json.status === 'cancelled') break;
    assert.equal(json.cancel_requested, true, `after DELETE: ${JSON.stringify(json).slice(0, 300)}`);
  }
  assert.equal(json.status, 'cancelled');
  assert.ok(json.cases_done < nCases, `cancelled after all ${json.cases_done} cases`);
});

test('the compiled-in copy serves the page and the example network', { timeout: 60000 }, async () => {
  const { proc, url } = await startServer([], { embedded: true });
  try {
    for (const [path, type] of [['inventory.html', /^text\/html/], ['js/inventory.js', /^text\/javascript/], ['examples/inventory/inventory.json', /^application\/json/], ['examples/inventory/joints.csv', /^text\/csv/]]) {
      const res = await fetch(new URL(path, url), { signal: AbortSignal.timeout(10000) });
      assert.equal(res.status, 200, path);
      assert.match(res.headers.get('content-type'), type, path);
      const want = path.startsWith('examples/') ? join(repo, path) : join(repo, 'dashboard', path);
      assert.equal(await res.text(), readFileSync(want, 'utf8'), path);
    }
  } finally {
    proc.kill('SIGTERM');
  }
  // with --static-dir the example network is the compiled-in copy too
  const res = await fetch(new URL('examples/inventory/traffic.csv', base), { signal: AbortSignal.timeout(10000) });
  assert.equal(await res.text(), readFileSync(join(EXAMPLE_DIR, 'traffic.csv'), 'utf8'));
});

test('a server started with --token asks for the token on the inventory page, then computes', { timeout: 180000 }, async () => {
  const secret = 'e2e-inventory-token';
  const { proc, url } = await startServer(['--token', secret]);
  browser.origins.add(new URL(url).origin);
  const p2 = await browser.ctx.newPage();
  try {
    await p2.goto(new URL('inventory.html', url).toString(), { waitUntil: 'load', timeout: 30000 });
    await p2.click('#example');
    await waitStatus(p2, ['error', 'done'], 60000);
    assert.equal(await p2.evaluate(() => document.body.dataset.status), 'error');
    assert.equal(await p2.locator('#access').isVisible(), true);
    await p2.fill('#token', secret);
    await p2.locator('#token').dispatchEvent('change');
    await p2.evaluate(() => (document.body.dataset.status = 'clicked')); // not the last error
    await p2.click('#example');
    await waitStatus(p2, ['error', 'done'], 150000);
    assert.equal(await p2.evaluate(() => document.body.dataset.status), 'done', await p2.locator('#banner').textContent());
    assert.equal(await p2.locator('#ranked-table tbody tr').count(), example.joints.length);
    assert.doesNotMatch(p2.url(), new RegExp(secret), 'the token leaked into the URL');
  } finally {
    await p2.close();
    proc.kill('SIGTERM');
  }
});

test('no request left the server origin and the page logged no error', () => {
  assert.deepEqual(browser.offsite, []);
  assert.deepEqual(browser.pageErrors, []);
});
