// The server's JSON API. A token given in the page's address (?token=...) goes with every
// request: as a header for fetch, as a parameter where the browser cannot set one (EventSource,
// images).
const token = new URLSearchParams(location.search).get('token');

export function withToken(url) {
  if (!token) return url;
  return url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
}

// Requests that change state carry the session's CSRF token (the server refuses them without).
let csrf = null;
async function csrfToken() {
  if (csrf) return csrf;
  const headers = token ? {Authorization: 'Bearer ' + token} : {};
  const response = await fetch('/api/session', {headers});
  if (!response.ok) throw new Error(`session: ${response.status} ${response.statusText}`);
  csrf = (await response.json()).csrf;
  return csrf;
}

export async function api(path, options = {}) {
  const headers = {...(options.headers || {})};
  if (token) headers.Authorization = 'Bearer ' + token;
  const method = (options.method || 'GET').toUpperCase();
  if (method !== 'GET' && method !== 'HEAD') headers['X-CSRF-Token'] = await csrfToken();
  if (options.body !== undefined) headers['Content-Type'] = 'application/json';
  const response = await fetch(path, {...options, headers,
                                      body: options.body === undefined ? undefined : JSON.stringify(options.body)});
  if (response.status === 204) return null;
  const type = response.headers.get('Content-Type') || '';
  const data = type.includes('json') ? await response.json() : await response.text();
  if (!response.ok) throw new Error(data && data.error ? data.error : `${response.status} ${response.statusText}`);
  return data;
}

// A CAD model sent as the body itself (not a form: the server reads the bytes as they are).
export async function uploadWorld(file, name, unit, up) {
  const params = new URLSearchParams({name, filename: file.name});
  if (unit) params.set('unit', unit);
  if (up) params.set('up', up);
  const headers = {'Content-Type': 'application/octet-stream', 'X-CSRF-Token': await csrfToken()};
  if (token) headers.Authorization = 'Bearer ' + token;
  const response = await fetch('/api/worlds?' + params, {method: 'POST', headers, body: file});
  const data = await response.json();
  if (!response.ok) throw new Error(data.error || `${response.status} ${response.statusText}`);
  return data;
}

export function fileUrl(runId, path) {
  return withToken(`/api/runs/${encodeURIComponent(runId)}/files/${path}`);
}

export function events(runId) {
  return new EventSource(withToken(`/api/runs/${encodeURIComponent(runId)}/events`));
}

// TUM rows "t x y z qx qy qz qw" -> [{t, p: [x, y, z]}].
export function parseTum(text) {
  const poses = [];
  for (const line of text.split('\n')) {
    if (!line || line[0] === '#') continue;
    const v = line.trim().split(/\s+/).map(Number);
    if (v.length === 8) poses.push({t: v[0], p: [v[1], v[2], v[3]]});
  }
  return poses;
}

// A round length for ticks and scale bars: 1, 2 or 5 times a power of ten, the first of them at
// least atLeast times `rough` (within the decade of `rough`; 10 times it at most).
export function niceStep(rough, atLeast = 1) {
  const decade = Math.pow(10, Math.floor(Math.log10(rough)));
  return [1, 2, 5, 10].map(m => m * decade).find(v => v >= rough * atLeast);
}
