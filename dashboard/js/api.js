// api.js — the few calls the dashboard makes to railimpactd, all to the page's own origin
// (relative URLs, so the page also works behind a path prefix):
//   POST v1/predict            synchronous prediction (the detail case)
//   POST v1/predictions        a job (speed sweeps): 202 + Location, then
//   GET  {Location}            {status, progress: {done, total}, result}, polled
//   DELETE {Location}          cancel
//   GET  v1/presets            track presets (and radiation choices, when listed)
//   POST v1/inventories        a network inventory (JSON, or a multipart upload of its
//                              files): 202 + Location, polled like a job ({status,
//                              cases_done, cases_total, cache_hits, summary})
//   GET  {Location}/joints     the ranked joints (?offset=&limit=, X-Total-Count)
//   GET  {Location}/joints/{id} one joint with the predict request of each of its cases
// Errors are RFC 9457 problems; ApiError carries the parsed problem (field, detail).

export class ApiError extends Error {
  constructor(status, problem) {
    const p = problem || {};
    super(p.detail || p.title || `HTTP ${status}`);
    this.status = status;
    this.problem = p;
    this.field = p.field ?? p.pointer ?? (Array.isArray(p.errors) && p.errors[0] ? p.errors[0].field : undefined);
  }
}

async function readBody(res) {
  const text = await res.text();
  if (!text) return null;
  try {
    return JSON.parse(text);
  } catch {
    return { detail: text.slice(0, 500) };
  }
}

// Bearer token for a railimpactd started with --token: kept in this tab's sessionStorage,
// never in the URL.
const TOKEN_KEY = 'railimpact.token';
let token = (typeof sessionStorage !== 'undefined' && sessionStorage.getItem(TOKEN_KEY)) || '';
export function setToken(t) {
  token = t || '';
  try {
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    /* storage disabled: the token lasts as long as the page */
  }
}
export const getToken = () => token;

// body: undefined, a FormData (sent as multipart/form-data, the browser sets the
// boundary) or a value sent as JSON. accept: the Accept header.
async function call(method, url, body, { signal, timeoutMs = 120000, accept = 'application/json' } = {}) {
  const ctl = new AbortController();
  const timer = setTimeout(() => ctl.abort(new Error(`no answer from ${url} within ${timeoutMs / 1000} s`)), timeoutMs);
  const onAbort = () => ctl.abort(signal.reason);
  if (signal) signal.addEventListener('abort', onAbort, { once: true });
  try {
    const headers = { Accept: accept };
    const form = typeof FormData !== 'undefined' && body instanceof FormData;
    if (body !== undefined && !form) headers['Content-Type'] = 'application/json';
    if (token) headers.Authorization = `Bearer ${token}`;
    const res = await fetch(url, {
      method,
      headers,
      body: body === undefined || form ? body : JSON.stringify(body),
      signal: ctl.signal,
    });
    if (res.ok && accept !== 'application/json') return { res, data: await res.blob() };
    const data = await readBody(res);
    if (!res.ok) throw new ApiError(res.status, data);
    return { res, data };
  } catch (e) {
    if (e instanceof ApiError) throw e;
    if (ctl.signal.aborted) throw ctl.signal.reason instanceof Error ? ctl.signal.reason : new Error('aborted');
    throw new Error(`cannot reach the server (${e.message})`);
  } finally {
    clearTimeout(timer);
    if (signal) signal.removeEventListener('abort', onAbort);
  }
}

export async function predict(req, opts) {
  return (await call('POST', 'v1/predict', req, opts)).data;
}

export async function presets(opts) {
  return (await call('GET', 'v1/presets', undefined, { timeoutMs: 10000, ...opts })).data;
}

const DONE = new Set(['done', 'succeeded', 'success', 'completed', 'complete', 'finished', 'ok']);
const FAILED = new Set(['failed', 'error', 'errored']);
const CANCELLED = new Set(['cancelled', 'canceled', 'cancelling', 'canceling']);

// A job handle: {url, cancel(), done: Promise<result>}. onProgress(done, total, status).
export async function startJob(req, onProgress, opts) {
  const { res, data } = await call('POST', 'v1/predictions', req, { timeoutMs: 30000 });
  const loc = res.headers.get('Location') || (data && (data.location || data.href || (data.id && `v1/predictions/${data.id}`)));
  const progress = (d) => [d.progress?.done ?? 0, d.progress?.total];
  return watch(res, loc, data, progress, (d) => d.result ?? d, onProgress, opts);
}

// The same for a network inventory: body is the inventory JSON or a FormData of its files
// (parts joints, sections, traffic, options). The result is the final status document
// (summary, links); onProgress(done, total, status, doc) also gets the cache hits in doc.
export async function startInventory(body, onProgress, opts) {
  const { res, data } = await call('POST', 'v1/inventories', body, { timeoutMs: 120000 });
  const loc = res.headers.get('Location') || (data && data.id && `v1/inventories/${encodeURIComponent(data.id)}`);
  return watch(res, loc, data, inventoryProgress, (d) => d, onProgress, opts);
}

// An inventory already submitted (a reloaded page): the same handle from its URL.
export async function watchInventory(url, onProgress, opts) {
  const { res, data } = await call('GET', url, undefined, { timeoutMs: 30000 });
  return watch(res, url, data, inventoryProgress, (d) => d, onProgress, opts);
}

const inventoryProgress = (d) => [d.cases_done ?? 0, d.cases_total];

// Polls the job at loc (first answer: data) until it ends. progressOf(doc) → [done,
// total]; resultOf(doc) → what `done` resolves to.
function watch(res, loc, data, progressOf, resultOf, onProgress, { pollMs = 250, maxWaitMs = 30 * 60 * 1000 } = {}) {
  if (!loc) throw new Error('the server accepted the job but gave no Location');
  const url = new URL(loc, res.url).toString();
  let cancelled = false;
  const done = (async () => {
    const t0 = Date.now();
    let last = data;
    for (;;) {
      const st = String((last && last.status) || '').toLowerCase();
      const [n, total] = last ? progressOf(last) : [0, undefined];
      if (Number.isFinite(total)) onProgress(n, total, st, last);
      if (last && (DONE.has(st) || (!st && Array.isArray(last.cases)))) {
        return resultOf(last);
      }
      if (FAILED.has(st)) {
        const pb = last.error || last.problem || last;
        throw new ApiError(pb.status || 500, pb);
      }
      if (CANCELLED.has(st) || cancelled) {
        const e = new Error('cancelled');
        e.cancelled = true;
        throw e;
      }
      if (Date.now() - t0 > maxWaitMs) throw new Error('the job did not finish in time');
      await new Promise((r) => setTimeout(r, pollMs));
      if (cancelled) continue;
      last = (await call('GET', url, undefined, { timeoutMs: 30000 })).data;
    }
  })();
  return {
    url,
    done,
    async cancel() {
      cancelled = true;
      try {
        await call('DELETE', url, undefined, { timeoutMs: 10000 });
      } catch {
        /* already finished or gone: the poll loop reports it */
      }
    },
  };
}

// Rows [offset, offset + limit) of an inventory table as JSON, and the table's row count
// (X-Total-Count).
export async function inventoryRows(url, table, offset, limit, opts) {
  const { res, data } = await call('GET', `${url}/${table}?offset=${offset}&limit=${limit}`, undefined, { timeoutMs: 60000, ...opts });
  const total = Number(res.headers.get('X-Total-Count'));
  return { rows: Array.isArray(data) ? data : [], total: Number.isFinite(total) ? total : null };
}

// One joint of an inventory with its cases' predict requests.
export async function inventoryJoint(url, jointId, opts) {
  return (await call('GET', `${url}/joints/${encodeURIComponent(jointId)}`, undefined, { timeoutMs: 30000, ...opts })).data;
}

// A table as a file (a Blob) in format fmt: 'csv' or 'geojson'.
export async function inventoryFile(url, table, fmt, opts) {
  const accept = fmt === 'csv' ? 'text/csv' : 'application/geo+json';
  return (await call('GET', `${url}/${table}`, undefined, { timeoutMs: 120000, accept, ...opts })).data;
}

// A file the page's origin serves (the bundled example network), as text.
export async function staticText(path, opts) {
  return (await call('GET', path, undefined, { timeoutMs: 10000, accept: '*/*', ...opts })).data.text();
}
