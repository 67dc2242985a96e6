// The only code that talks to granulard: fetch() against this origin's /v1 API with the bearer
// token from sessionStorage. A 401 raises AuthRequired, which app.js turns into the token form.

const kTokenKey = 'granular.token';

/** Thrown when the API answers 401: the page must ask for the token. */
export class AuthRequired extends Error {}

/** An API error: HTTP status, the API's error code, message and field (if any). */
export class ApiError extends Error {
  constructor(status, error) {
    super(error?.message ?? `HTTP ${status}`);
    this.status = status;
    this.code = error?.code ?? '';
    this.field = error?.field ?? null;
  }
}

/** The stored token, or ''. */
export function token() {
  return sessionStorage.getItem(kTokenKey) ?? '';
}

/** Stores (or, with '', forgets) the token. */
export function setToken(value) {
  if (value) sessionStorage.setItem(kTokenKey, value);
  else sessionStorage.removeItem(kTokenKey);
}

/** fetch() with the Authorization header; throws AuthRequired on 401. */
export async function request(path, options = {}) {
  const headers = new Headers(options.headers ?? {});
  const t = token();
  if (t) headers.set('Authorization', `Bearer ${t}`);
  const response = await fetch(path, { ...options, headers, cache: 'no-store' });
  if (response.status === 401) throw new AuthRequired('token required');
  return response;
}

async function failure(response) {
  let body = null;
  try { body = await response.json(); } catch { /* not JSON */ }
  return new ApiError(response.status, body?.error);
}

/** GET (or another method) of a JSON endpoint; throws ApiError unless 2xx. */
export async function json(path, options = {}) {
  const response = await request(path, options);
  if (!response.ok) throw await failure(response);
  return response.json();
}

/** GET of a text endpoint; null on 404, ApiError for other failures. */
export async function text(path) {
  const response = await request(path);
  if (response.status === 404) return null;
  if (!response.ok) throw await failure(response);
  return response.text();
}

/** GET of a binary endpoint as an object URL (for <img> and downloads). */
export async function objectUrl(path) {
  const response = await request(path);
  if (!response.ok) throw await failure(response);
  return URL.createObjectURL(await response.blob());
}

/** Downloads `path` (fetched with the token) as a file named `name`. */
export async function download(path, name) {
  const url = await objectUrl(path);
  saveUrl(url, name);
}

/** Saves an object URL under a file name, then revokes it. */
export function saveUrl(url, name) {
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

/** Runs `work(item)` over `items` with at most `limit` in flight; results in order. */
export async function mapLimited(items, limit, work) {
  const out = new Array(items.length);
  let next = 0;
  const runners = Array.from({ length: Math.min(limit, items.length) }, async () => {
    while (next < items.length) {
      const k = next++;
      out[k] = await work(items[k], k);
    }
  });
  await Promise.all(runners);
  return out;
}

const resultCache = new Map();

/** A succeeded job's results (cached: they never change), or null if it has none. */
export async function jobResults(id) {
  if (resultCache.has(id)) return resultCache.get(id);
  try {
    const r = await json(`/v1/jobs/${encodeURIComponent(id)}/results`);
    resultCache.set(id, r);
    return r;
  } catch (e) {
    if (e instanceof ApiError && (e.status === 409 || e.status === 404)) return null;
    throw e;
  }
}
