// The Facet HTTP API as the page uses it (SPEC §3). No DOM here: every call returns data or
// throws an ApiError that carries the server's problem+json (status, title, detail, errors).

export class ApiError extends Error {
  constructor(problem, status) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.name = 'ApiError';
    this.status = status;
    this.problem = problem;
    /** [{pointer, message}] for bad parameters, else empty. */
    this.errors = Array.isArray(problem.errors) ? problem.errors : [];
  }
}

async function problemOf(res) {
  const text = await res.text();
  try {
    const body = JSON.parse(text);
    if (body && typeof body === 'object') return body;
  } catch { /* not JSON: fall through */ }
  return { title: res.statusText || 'Error', status: res.status, detail: text.slice(0, 500) || `HTTP ${res.status}` };
}

const TERMINAL = ['succeeded', 'failed', 'cancelled'];

/** The formats the server reads, by file extension (SPEC §2). */
export const INPUT_FORMATS = { obj: 'obj', ply: 'ply', stl: 'stl', off: 'off', gltf: 'gltf', glb: 'glb' };

export class Api {
  constructor(base = '') {
    this.base = base;
    /** Bearer token for servers started with FACET_API_KEYS; kept by the page in localStorage. */
    this.token = '';
  }

  headers(extra = {}) {
    return this.token ? { ...extra, Authorization: `Bearer ${this.token}` } : extra;
  }

  async request(method, path, { body, json, signal } = {}) {
    const init = { method, headers: this.headers(), signal };
    if (json !== undefined) {
      init.body = JSON.stringify(json);
      init.headers['Content-Type'] = 'application/json';
    } else if (body !== undefined) {
      init.body = body;
    }
    const res = await fetch(this.base + path, init);
    if (!res.ok) throw new ApiError(await problemOf(res), res.status);
    if (res.status === 204) return null;
    return res.json();
  }

  health() { return this.request('GET', '/healthz'); }
  jobTypes() { return this.request('GET', '/v1/job-types'); }
  meshes(limit = 50) { return this.request('GET', `/v1/meshes?limit=${limit}`).then((r) => r.meshes); }
  mesh(id) { return this.request('GET', `/v1/meshes/${encodeURIComponent(id)}`); }
  jobs(limit = 20) { return this.request('GET', `/v1/jobs?limit=${limit}`).then((r) => r.jobs); }
  job(id) { return this.request('GET', `/v1/jobs/${encodeURIComponent(id)}`); }
  submit(job) { return this.request('POST', '/v1/jobs', { json: job }); }
  cancel(id) { return this.request('DELETE', `/v1/jobs/${encodeURIComponent(id)}`); }

  meshFileUrl(id, format = 'glb') { return `${this.base}/v1/meshes/${encodeURIComponent(id)}/file?format=${format}`; }
  resultUrl(jobId, format = 'glb') { return `${this.base}/v1/jobs/${encodeURIComponent(jobId)}/result?format=${format}`; }

  /** Fetches a file as bytes (with the token, which a plain link cannot carry). */
  async bytes(url, signal) {
    const res = await fetch(url, { headers: this.headers(), signal });
    if (!res.ok) throw new ApiError(await problemOf(res), res.status);
    return new Uint8Array(await res.arrayBuffer());
  }

  /**
   * Uploads a File with progress (XMLHttpRequest: fetch has no upload progress).
   * onProgress(fraction) is called as bytes leave; resolves to the mesh record.
   */
  upload(file, onProgress = () => {}) {
    const ext = (file.name.split('.').pop() || '').toLowerCase();
    const params = new URLSearchParams({ name: file.name });
    if (INPUT_FORMATS[ext]) params.set('format', INPUT_FORMATS[ext]);
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open('POST', `${this.base}/v1/meshes?${params}`);
      xhr.setRequestHeader('Content-Type', 'application/octet-stream');
      if (this.token) xhr.setRequestHeader('Authorization', `Bearer ${this.token}`);
      xhr.upload.onprogress = (e) => { if (e.lengthComputable) onProgress(e.loaded / e.total); };
      xhr.onload = () => {
        let body = {};
        try { body = JSON.parse(xhr.responseText); } catch { body = { detail: xhr.responseText }; }
        if (xhr.status >= 200 && xhr.status < 300) { onProgress(1); resolve(body); }
        else reject(new ApiError(body, xhr.status));
      };
      xhr.onerror = () => reject(new ApiError({ title: 'Network error', detail: 'the upload did not reach the server' }, 0));
      xhr.send(file);
    });
  }

  /**
   * Follows a job over its Server-Sent Events (read with fetch, so a bearer token goes along)
   * until it ends: onProgress gets each progress event ({progress, stage}) and status record;
   * the promise's value is the final job record. A broken stream falls back to polling.
   */
  async follow(id, onProgress = () => {}) {
    let last = null;
    try {
      const res = await fetch(`${this.base}/v1/jobs/${encodeURIComponent(id)}/events`, { headers: this.headers({ Accept: 'text/event-stream' }) });
      if (!res.ok) throw new ApiError(await problemOf(res), res.status);
      const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
      let buf = '';
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buf += value;
        let cut;
        while ((cut = buf.indexOf('\n\n')) >= 0) {
          const block = buf.slice(0, cut);
          buf = buf.slice(cut + 2);
          let event = 'message';
          let data = '';
          for (const line of block.split('\n')) {
            if (line.startsWith('event:')) event = line.slice(6).trim();
            else if (line.startsWith('data:')) data += line.slice(5).trimStart();
          }
          if (!data) continue;
          const msg = JSON.parse(data);
          onProgress(msg);
          if (event === 'status') last = msg;
        }
      }
    } catch (e) {
      if (e instanceof ApiError && e.status !== 0 && e.status < 500) throw e;
    }
    if (last && TERMINAL.includes(last.status)) return last;
    return this.poll(id, onProgress);
  }

  async poll(id, onProgress) {
    for (;;) {
      const rec = await this.job(id);
      onProgress(rec);
      if (TERMINAL.includes(rec.status)) return rec;
      await new Promise((r) => setTimeout(r, 300));
    }
  }
}
