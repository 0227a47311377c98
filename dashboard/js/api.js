// api.js — the few calls the dashboard makes to railimpactd, all to the page's own origin
// (relative URLs, so the page also works behind a path prefix):
//   POST v1/predict            synchronous prediction (the detail case)
//   POST v1/predictions        a job (speed sweeps): 202 + Location, then
//   GET  {Location}            {status, progress: {done, total}, result}, polled
//   DELETE {Location}          cancel
//   GET  v1/presets            track presets (and radiation choices, when listed)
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

async function call(method, url, body, { signal, timeoutMs = 120000 } = {}) {
  const ctl = new AbortController();
  const timer = setTimeout(() => ctl.abort(new Error(`no answer from ${url} within ${timeoutMs / 1000} s`)), timeoutMs);
  const onAbort = () => ctl.abort(signal.reason);
  if (signal) signal.addEventListener('abort', onAbort, { once: true });
  try {
    const headers = { Accept: 'application/json' };
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    if (token) headers.Authorization = `Bearer ${token}`;
    const res = await fetch(url, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
      signal: ctl.signal,
    });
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
export async function startJob(req, onProgress, { pollMs = 250, maxWaitMs = 30 * 60 * 1000 } = {}) {
  const { res, data } = await call('POST', 'v1/predictions', req, { timeoutMs: 30000 });
  const loc = res.headers.get('Location') || (data && (data.location || data.href || (data.id && `v1/predictions/${data.id}`)));
  if (!loc) throw new Error('the server accepted the job but gave no Location');
  const url = new URL(loc, res.url).toString();
  let cancelled = false;
  const done = (async () => {
    const t0 = Date.now();
    let last = data;
    for (;;) {
      const st = String((last && last.status) || '').toLowerCase();
      const pr = (last && last.progress) || {};
      if (Number.isFinite(pr.total)) onProgress(pr.done ?? 0, pr.total, st);
      if (last && (DONE.has(st) || (!st && Array.isArray(last.cases)))) {
        return last.result ?? last;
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
