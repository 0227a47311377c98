// bench_dashboard.mjs — what a click on Run costs the page: the default view (Fig. 7 joint,
// detail case with its history, 40–200 km/h sweep) re-run at a new detail speed, ROUNDS
// times, in headless Chromium. Prints per round the time from the click to "Done", the
// page's long tasks (main thread busy > 50 ms: the page does not answer meanwhile) and how
// many canvases were cleared (a plot drawn anew clears its canvas once, a plot left as it
// was clears none).
//
//   node tests/bench/bench_dashboard.mjs --railimpactd build-rel/server/railimpactd \
//        [--dashboard DIR] [--old-dashboard DIR] [--rounds N]
//
// With --old-dashboard (e.g. the dashboard/ of an older checkout, its node_modules
// installed), the two pages are measured alternately in the same browser, each from its
// own railimpactd, and printed side by side. Timings depend on the machine's load: compare
// only figures of one run. It prints figures; it asserts nothing.
import { DASHBOARD, launchBrowser, startServer, waitStatus } from '../e2e/harness.mjs';

const arg = (name, def) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 && process.argv[i + 1] ? process.argv[i + 1] : def;
};
const ROUNDS = Number(arg('rounds', 5));
const OLD = arg('old-dashboard', '');

// Counts clearRect calls (canvases being drawn) and long tasks, from the page's start.
function instrument() {
  const clear = CanvasRenderingContext2D.prototype.clearRect;
  window.__bench = { clears: 0, long: [] };
  CanvasRenderingContext2D.prototype.clearRect = function (...a) {
    window.__bench.clears++;
    return clear.apply(this, a);
  };
  new PerformanceObserver((l) => l.getEntries().forEach((e) => window.__bench.long.push(e.duration))).observe({ type: 'longtask' });
}

async function openPage(browser, url) {
  const page = await browser.ctx.newPage();
  await page.addInitScript(instrument);
  await page.goto(url);
  await waitStatus(page, ['done']);
  return page;
}

// One Run at speed kmh: {ms, longSum, longMax, clears}.
async function round(page, kmh) {
  await page.bringToFront(); // a background tab's timers (the job polls) are throttled
  await page.evaluate(() => {
    window.__bench.clears = 0;
    window.__bench.long = [];
  });
  await page.fill('input[name=speed_kmh]', String(kmh));
  const t0 = Date.now();
  await page.click('#run');
  await page.waitForFunction(() => document.body.dataset.status === 'done' && document.getElementById('state').textContent.startsWith('Done'), null, { timeout: 120000, polling: 20 });
  const ms = Date.now() - t0;
  await new Promise((r) => setTimeout(r, 300)); // long tasks are reported after they end
  const b = await page.evaluate(() => window.__bench);
  return { ms, longSum: b.long.reduce((s, d) => s + d, 0), longMax: Math.max(0, ...b.long), clears: b.clears };
}

const pages = [];
const browser = await launchBrowser();
try {
  const cur = await startServer();
  pages.push(['new', await openPage(browser, cur.url)]);
  if (OLD) {
    const old = await startServer(['--static-dir', OLD]);
    pages.unshift(['old', await openPage(browser, old.url)]);
  }
  console.log(`bench_dashboard: Run at a new detail speed (default view), ${ROUNDS} rounds; dashboard ${DASHBOARD}${OLD ? `, old ${OLD}` : ''}`);
  console.log('round page  click->Done ms  long tasks sum / max ms  canvases cleared');
  const rows = new Map(pages.map(([n]) => [n, []]));
  for (let i = 0; i < ROUNDS; i++) {
    for (const [name, page] of pages) {
      const r = await round(page, 60 + 10 * (i % 8));
      rows.get(name).push(r);
      console.log(`${String(i + 1).padStart(5)} ${name.padEnd(4)} ${String(r.ms).padStart(13)} ${r.longSum.toFixed(0).padStart(14)} / ${r.longMax.toFixed(0).padEnd(8)} ${String(r.clears).padStart(8)}`);
    }
  }
  for (const [name, rs] of rows) {
    const range = (k) => `${Math.min(...rs.map((r) => r[k])).toFixed(0)}–${Math.max(...rs.map((r) => r[k])).toFixed(0)}`;
    console.log(`${name}: click->Done ${range('ms')} ms, long tasks ${range('longSum')} ms (longest ${range('longMax')}), canvases cleared ${range('clears')}`);
  }
} catch (e) {
  console.error(`bench_dashboard: ${e.stack || e}`);
  process.exitCode = 1;
} finally {
  await browser.close();
  process.exit();
}
