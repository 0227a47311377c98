// harness.mjs — what the browser tests share: railimpactd started on port 0 (stopped on
// the way out, however the run ends), Debian's Chromium through playwright-core (from
// dashboard/node_modules) with a fresh profile, the record of requests that left the
// servers' origins and of the page's errors, screenshots, the canvas pixel count of a
// plot, and a hard stop for the whole run.
//
// Command line of a test using it: --railimpactd PATH [--dashboard DIR]. Environment:
// RI_CHROMIUM (default /usr/bin/chromium), RI_E2E_ARTIFACTS (screenshots, default
// ./e2e-artifacts), RI_UPDATE_SCREENSHOTS=1 (also copy them to docs/screenshots/),
// RI_E2E_TIMEOUT_S (the whole run, default 420 s).
import { spawn } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
export const repo = resolve(here, '..', '..');
const arg = (name, def) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 && process.argv[i + 1] ? process.argv[i + 1] : def;
};
export const DASHBOARD = resolve(arg('dashboard', join(repo, 'dashboard')));
const RAILIMPACTD = arg('railimpactd', process.env.RAILIMPACTD || join(repo, 'build', 'server', 'railimpactd'));
const CHROMIUM = process.env.RI_CHROMIUM || '/usr/bin/chromium';
const ARTIFACTS = resolve(process.env.RI_E2E_ARTIFACTS || 'e2e-artifacts');
const UPDATE_SHOTS = process.env.RI_UPDATE_SCREENSHOTS === '1';
const TOTAL_S = Number(process.env.RI_E2E_TIMEOUT_S || 420);

const { chromium } = createRequire(join(DASHBOARD, 'package.json'))('playwright-core');

// Every railimpactd started here; stopped on the way out.
const servers = new Set();
const stopServers = () => servers.forEach((p) => p.exitCode === null && p.kill('SIGKILL'));
process.on('exit', stopServers);

// Hard stop for the whole run, whatever hangs.
const killer = setTimeout(() => {
  console.error(`e2e: still running after ${TOTAL_S} s; giving up`);
  process.exit(1);
}, TOTAL_S * 1000);
killer.unref();

const NICE = ['/usr/bin/nice', '/bin/nice'].find((f) => existsSync(f));

// railimpactd on 127.0.0.1, port 0, serving DASHBOARD (--static-dir) unless
// opts.embedded (the copy compiled into the binary). Resolves {proc, url} once it prints
// "listening on". It runs at nice 10 (nice execs it: the PID is railimpactd's): its workers
// busy on both cores of a 2-core machine would otherwise leave the browser that drives the
// page a fraction of a core, and its clicks and polls seconds apart.
export function startServer(extra = [], { embedded = false } = {}) {
  return new Promise((ok, fail) => {
    const statics = embedded ? [] : ['--static-dir', DASHBOARD];
    const argv = [RAILIMPACTD, '--listen', '127.0.0.1', '--port', '0', ...statics, ...extra];
    const p = spawn(NICE ? NICE : argv[0], NICE ? ['-n', '10', ...argv] : argv.slice(1), { stdio: ['ignore', 'pipe', 'pipe'] });
    servers.add(p);
    let out = '';
    const timer = setTimeout(() => fail(new Error(`railimpactd printed no "listening on" within 20 s:\n${out}`)), 20000);
    const onData = (d) => {
      out += d;
      const m = /listening on (\S+):(\d+)/.exec(out);
      if (m) {
        clearTimeout(timer);
        ok({ proc: p, url: `http://${m[1]}:${m[2]}/` });
      }
    };
    p.stdout.on('data', onData);
    p.stderr.on('data', onData);
    p.on('error', (e) => {
      clearTimeout(timer);
      fail(e);
    });
    p.on('exit', (code) => {
      clearTimeout(timer);
      fail(new Error(`railimpactd exited with ${code} before listening:\n${out}`));
    });
  });
}

// The browser: {ctx, page, origins (add every server's origin), offsite (requests to any
// other origin), pageErrors, close()}.
export async function launchBrowser() {
  mkdirSync(ARTIFACTS, { recursive: true });
  const profileDir = mkdtempSync(join(tmpdir(), 'ri-e2e-chromium-'));
  const ctx = await chromium.launchPersistentContext(profileDir, {
    executablePath: CHROMIUM,
    headless: true,
    // no throttling of a page Chromium thinks is in the background: its timers (the job
    // polls) and frames would otherwise run seconds apart after a few minutes of the suite
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--disable-background-timer-throttling', '--disable-renderer-backgrounding', '--disable-backgrounding-occluded-windows', '--disable-features=IntensiveWakeUpThrottling'],
    viewport: { width: 1400, height: 1000 },
    timeout: 60000,
    acceptDownloads: true,
  });
  ctx.setDefaultTimeout(30000);
  const b = { ctx, origins: new Set(), offsite: [], pageErrors: [] };
  ctx.on('request', (r) => {
    const u = r.url();
    if (!/^(data|blob|about):/.test(u) && !b.origins.has(new URL(u).origin)) b.offsite.push(u);
  });
  b.page = ctx.pages()[0] || (await ctx.newPage());
  b.page.on('pageerror', (e) => b.pageErrors.push(String(e)));
  b.page.on('console', (m) => {
    // the browser's own report of a non-2xx answer (a 422 a test provokes) is not a page error
    if (m.type() === 'error' && !/^Failed to load resource/.test(m.text())) b.pageErrors.push(m.text());
  });
  b.close = async () => {
    await ctx.close().catch(() => {});
    rmSync(profileDir, { recursive: true, force: true });
  };
  return b;
}

// A screenshot named name, of the full page or of the window (also into
// docs/screenshots/ when asked).
export async function shot(page, name, { fullPage = true } = {}) {
  const file = join(ARTIFACTS, `${name}.png`);
  await page.evaluate(() => window.scrollTo(0, 0)); // the header and the form are sticky
  await page.screenshot({ path: file, fullPage, timeout: 30000 });
  if (UPDATE_SHOTS) {
    const dir = join(repo, 'docs', 'screenshots');
    mkdirSync(dir, { recursive: true });
    copyFileSync(file, join(dir, `${name}.png`));
  }
}

// Pixels of a plot's canvas that are clearly coloured (series, markers), not the grey of
// axes and grid lines: > 0 means a curve was drawn.
export const colouredPixels = (page, id) =>
  page.evaluate((pid) => {
    const c = document.querySelector(`#${pid} canvas`);
    if (!c || !c.width || !c.height) return 0;
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i + 3] > 128 && Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 60) n++;
    }
    return n;
  }, id);

// Waits until document.body.dataset.status is one of want.
export const waitStatus = (page, want, timeout = 180000) =>
  page.waitForFunction((w) => w.includes(document.body.dataset.status), want, { timeout, polling: 100 });
