// The page: uploads, the mesh and job lists, the job form, progress, the result's stats and
// report, downloads and shareable links. The Viewer draws; the Api talks to the server.
import GUI from 'lil-gui';
import { Api, ApiError, INPUT_FORMATS } from './api.js';
import { Viewer } from './viewer.js';
import { JobForm } from './form.js';
import { PRESETS } from './presets.js';

const $ = (sel, root = document) => root.querySelector(sel);

function fmtBytes(n) {
  if (!Number.isFinite(n)) return '–';
  const u = ['B', 'KB', 'MB', 'GB'];
  let i = 0;
  while (n >= 1024 && i < u.length - 1) { n /= 1024; i++; }
  return `${n.toFixed(i ? 1 : 0)} ${u[i]}`;
}
function fmtNumber(v) {
  if (typeof v !== 'number') return String(v);
  if (Number.isInteger(v)) return v.toLocaleString('en-US');
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(3) : v.toPrecision(5).replace(/\.?0+$/, '');
}
function fmtValue(v) {
  if (v === null || v === undefined) return '–';
  if (Array.isArray(v)) return v.length > 6 ? `[${v.length} items]` : `[${v.map(fmtValue).join(', ')}]`;
  if (typeof v === 'object') return Object.entries(v).map(([k, x]) => `${k}: ${fmtValue(x)}`).join('; ');
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  return fmtNumber(v);
}
function fmtTime(seconds) {
  if (seconds < 60) return `${seconds.toFixed(1)} s`;
  return `${Math.floor(seconds / 60)} min ${Math.round(seconds % 60)} s`;
}
function shortTime(iso) {
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? '' : d.toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit' });
}
function dl(entries) {
  const d = document.createElement('dl');
  for (const [k, v, key, raw] of entries) {
    const dt = document.createElement('dt');
    dt.textContent = k;
    const dd = document.createElement('dd');
    dd.textContent = v;
    if (key) dd.dataset.stat = key;
    if (raw !== undefined) dd.dataset.value = String(raw);
    d.append(dt, dd);
  }
  return d;
}

/** A list entry: a button with a name line and a meta line, appended to `list`. */
function listButton(list, name, meta, onClick) {
  const li = document.createElement('li');
  const b = document.createElement('button');
  b.type = 'button';
  b.className = 'item';
  b.innerHTML = '<span class="name"></span><span class="meta"></span>';
  $('.name', b).textContent = name;
  $('.meta', b).textContent = meta;
  b.addEventListener('click', onClick);
  li.append(b);
  list.append(li);
  return b;
}

export class App {
  constructor(root = document) {
    this.root = root;
    this.api = new Api('');
    this.api.token = localStorage.getItem('facet.token') || '';
    this.viewer = new Viewer($('#viewport'));
    this.types = [];
    this.form = null;
    this.input = null;         // the mesh record jobs take as input
    this.running = null;       // {id, started}
    this.shown = null;         // {kind: 'job'|'mesh', id, record, bytes}
  }

  async start() {
    this.bindUpload();
    this.bindJobForm();
    this.bindProgress();
    this.bindViewerControls();
    $('#token-form').addEventListener('submit', (e) => {
      e.preventDefault();
      this.api.token = $('#token').value.trim();
      localStorage.setItem('facet.token', this.api.token);
      $('#token-dialog').close();
      this.refreshAll();
    });
    $('#token-button').addEventListener('click', () => { $('#token').value = this.api.token; $('#token-dialog').showModal(); });
    window.addEventListener('hashchange', () => this.openFromHash());
    await this.refreshAll();
    await this.openFromHash();
    document.body.dataset.ready = 'true';
  }

  async refreshAll() {
    try {
      const h = await this.api.health();
      $('#server').textContent = `Facet ${h.version || ''}`;
      this.types = await this.api.jobTypes();
      this.fillJobTypes();
      await Promise.all([this.refreshMeshes(), this.refreshJobs()]);
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) {
        this.notice('This server needs an API key (FACET_API_KEYS). Enter one under “API key”.', true);
        $('#token-dialog').showModal();
      } else this.notice(`Cannot reach the server: ${e.message}`, true);
    }
  }

  notice(text, isError = false) {
    const n = $('#notice');
    n.textContent = text;
    n.classList.toggle('error', isError);
    n.hidden = !text;
  }

  // ---------- uploads ----------
  bindUpload() {
    const drop = $('#drop');
    const input = $('#file');
    drop.addEventListener('click', () => input.click());
    input.accept = Object.keys(INPUT_FORMATS).map((e) => `.${e}`).join(',');
    input.addEventListener('change', () => { if (input.files.length) this.uploadFiles([...input.files]); input.value = ''; });
    for (const ev of ['dragenter', 'dragover']) drop.addEventListener(ev, (e) => { e.preventDefault(); drop.classList.add('over'); });
    for (const ev of ['dragleave', 'drop']) drop.addEventListener(ev, () => drop.classList.remove('over'));
    drop.addEventListener('drop', (e) => {
      e.preventDefault();
      if (e.dataTransfer.files.length) this.uploadFiles([...e.dataTransfer.files]);
    });
    // Files dropped anywhere on the page are uploads too, not navigations.
    document.addEventListener('dragover', (e) => e.preventDefault());
    document.addEventListener('drop', (e) => { e.preventDefault(); if (e.target.closest && !e.target.closest('#drop') && e.dataTransfer.files.length) this.uploadFiles([...e.dataTransfer.files]); });
  }

  async uploadFiles(files) {
    const bar = $('#upload-progress');
    const status = $('#upload-status');
    for (const file of files) {
      bar.hidden = false;
      bar.value = 0;
      status.className = 'status';
      status.textContent = `Uploading ${file.name} (${fmtBytes(file.size)})…`;
      try {
        const rec = await this.api.upload(file, (f) => { bar.value = f; });
        status.textContent = `${rec.name || file.name}: ${fmtNumber(rec.stats.vertices)} vertices, ${fmtNumber(rec.stats.faces)} faces`;
        await this.refreshMeshes();
        await this.useMesh(rec);
      } catch (e) {
        status.className = 'status error';
        status.textContent = `${file.name}: ${e.message}`;
        status.setAttribute('role', 'alert');
      }
    }
  }

  async refreshMeshes() {
    const list = $('#meshes');
    const meshes = await this.api.meshes(30);
    list.replaceChildren();
    for (const m of meshes) {
      const b = listButton(list, m.name || m.id, `${fmtNumber(m.stats.faces)} faces · ${fmtBytes(m.bytes)}`, () => this.useMesh(m));
      b.dataset.mesh = m.id;
      b.setAttribute('aria-pressed', String(this.input?.id === m.id));
    }
    $('#meshes-empty').hidden = meshes.length > 0;
  }

  /** Makes `rec` the jobs' input and shows it. */
  async useMesh(rec) {
    this.input = rec;
    $('#input-name').textContent = rec.name || rec.id;
    for (const b of document.querySelectorAll('#meshes button')) b.setAttribute('aria-pressed', String(b.dataset.mesh === rec.id));
    this.updateRunState();
    await this.showMesh(rec);
  }

  async showMesh(rec) {
    try {
      const bytes = await this.api.bytes(this.api.meshFileUrl(rec.id));
      await this.viewer.load(bytes);
      this.shown = { kind: 'mesh', id: rec.id, record: rec, bytes: bytes.byteLength };
      this.setHash(`mesh=${rec.id}`);
      this.showInfo();
    } catch (e) {
      this.notice(`Cannot show ${rec.name || rec.id}: ${e.message}`, true);
    }
  }

  // ---------- job form ----------
  fillJobTypes() {
    const sel = $('#job-type');
    const current = sel.value;
    sel.replaceChildren();
    for (const t of this.types) {
      const o = document.createElement('option');
      o.value = t.name;
      o.textContent = `${t.name}: ${t.summary}`;
      sel.append(o);
    }
    if (this.types.some((t) => t.name === current)) sel.value = current;
    else if (this.types.some((t) => t.name === 'decimate')) sel.value = 'decimate';
    this.buildForm();
  }

  get jobType() { return this.types.find((t) => t.name === $('#job-type').value); }

  bindJobForm() {
    $('#job-type').addEventListener('change', () => this.buildForm());
    $('#preset').addEventListener('change', () => {
      const p = (PRESETS[this.jobType?.name] || [])[Number($('#preset').value)];
      if (!p) return;
      this.formError('');
      if (typeof p.params !== 'function') this.form.setValues(p.params);
      else if (this.input?.stats?.bbox) this.form.setValues(p.params(this.input));
      else this.formError('Upload or pick a mesh first: this preset uses it.');
    });
    $('#job').addEventListener('submit', (e) => { e.preventDefault(); this.run(); });
  }

  buildForm() {
    const t = this.jobType;
    if (!t) return;
    $('#job-desc').textContent = t.schema.description || '';
    this.form = new JobForm($('#params'), t.schema);
    const presets = PRESETS[t.name] || [];
    const psel = $('#preset');
    psel.replaceChildren(new Option(presets.length ? 'Choose a preset…' : 'No presets', ''));
    presets.forEach((p, i) => psel.append(new Option(p.name, String(i))));
    $('#preset-row').hidden = presets.length === 0;
    if (presets.length && !t.needs_mesh) this.form.setValues(presets[0].params);
    $('#camera-row').hidden = this.form.cameraFields.length === 0;
    $('#form-error').hidden = true;
    this.updateRunState();
  }

  updateRunState() {
    const t = this.jobType;
    const needs = !!t?.needs_mesh;
    const optional = !needs && !!t?.accepts_mesh;  // e.g. levelset: a scene or the input's distance
    $('#input-row').hidden = !needs && !optional;
    $('#use-input-row').hidden = !optional;
    $('#run').disabled = !!this.running;
    $('#run-hint').textContent = needs && !this.input ? 'Upload or pick a mesh first: this job takes one.' : '';
  }

  formError(text) {
    const e = $('#form-error');
    e.textContent = text;
    e.hidden = !text;
  }

  async run() {
    const t = this.jobType;
    if (!t || this.running) return;
    this.formError('');
    this.form.clearErrors();
    let params;
    try {
      params = this.form.values();
    } catch (e) {
      if (e.pointer) this.form.setErrors([{ pointer: e.pointer, message: e.message }]);
      else this.formError(e.message);
      return;
    }
    if ($('#use-camera').checked && this.form.cameraFields.length) {
      const cam = this.viewer.cameraParams();
      for (const name of this.form.cameraFields) {
        if (name === 'camera') params.camera = { ...(params.camera || {}), ...cam.camera };
        else if (name === 'viewport') params.viewport = cam.viewport;
        else if (name === 'eye') params.eye = cam.camera.eye;
      }
    }
    const useInput = t.needs_mesh || (t.accepts_mesh && $('#use-input').checked);
    if (useInput && !this.input) { this.formError('Upload or pick a mesh first: this job takes one.'); return; }
    const job = { type: t.name, params };
    if (useInput) job.input = { mesh: this.input.id };
    let rec;
    try {
      rec = await this.api.submit(job);
    } catch (e) {
      if (e instanceof ApiError) {
        const rest = this.form.setErrors(e.errors.map((x) => ({ ...x, pointer: x.pointer || '' })));
        const other = rest.map((x) => `${x.pointer ? `${x.pointer}: ` : ''}${x.message}`).join('; ');
        if (!e.errors.length || rest.length) this.formError(`${e.problem.title || 'Error'}: ${other || e.message}`);
      } else this.formError(e.message);
      return;
    }
    await this.follow(rec);
  }

  // ---------- progress ----------
  bindProgress() {
    $('#cancel').addEventListener('click', async () => {
      if (!this.running) return;
      $('#cancel').disabled = true;
      try { await this.api.cancel(this.running.id); } catch (e) { if (!(e instanceof ApiError && e.status === 409)) this.notice(e.message, true); }
    });
  }

  async follow(rec) {
    const panel = $('#progress-panel');
    const bar = $('#progress');
    const label = $('#progress-label');
    const msg = $('#progress-message');
    panel.hidden = false;
    panel.dataset.status = 'running';
    panel.dataset.job = rec.id;
    msg.hidden = true;
    msg.textContent = '';
    $('#cancel').disabled = false;
    $('#cancel').hidden = false;
    bar.value = 0;
    bar.setAttribute('aria-valuenow', '0');
    this.running = { id: rec.id, started: performance.now() };
    this.updateRunState();
    $('#progress-title').textContent = `${rec.type} ${rec.id}`;
    const tick = () => {
      if (!this.running) return;
      $('#elapsed').textContent = fmtTime((performance.now() - this.running.started) / 1000);
    };
    const timer = setInterval(tick, 200);
    tick();
    let last = rec;
    try {
      last = await this.api.follow(rec.id, (ev) => {
        if (typeof ev.progress === 'number') {
          bar.value = ev.progress;
          bar.setAttribute('aria-valuenow', String(Math.round(ev.progress * 100)));
          label.textContent = `${Math.round(ev.progress * 100)}%${ev.stage ? ` · ${ev.stage}` : ''}`;
        }
      });
    } catch (e) {
      last = { ...rec, status: 'failed', error: e.message };
    } finally {
      clearInterval(timer);
      tick();
      this.running = null;
      this.updateRunState();
    }
    panel.dataset.status = last.status;
    $('#cancel').hidden = true;
    if (last.status === 'succeeded') {
      bar.value = 1;
      label.textContent = `100% · done in ${fmtTime(last.seconds || 0)}`;
      await this.openJob(last);
    } else {
      msg.hidden = false;
      msg.textContent = last.status === 'cancelled' ? 'The job was cancelled.' : `The job failed: ${last.error || 'no reason given'}`;
      label.textContent = last.status;
    }
    this.refreshJobs();
    return last;
  }

  // ---------- jobs ----------
  async refreshJobs() {
    const list = $('#jobs');
    let jobs = [];
    try { jobs = await this.api.jobs(20); } catch { return; }
    list.replaceChildren();
    for (const j of jobs) {
      const faces = j.result?.stats?.faces;
      const meta = `${shortTime(j.created_at)}${faces !== undefined ? ` · ${fmtNumber(faces)} faces` : ''}${j.seconds ? ` · ${fmtTime(j.seconds)}` : ''}`;
      const b = listButton(list, `${j.type} · ${j.status}`, meta, () => this.openJob(j));
      b.classList.add('job', j.status);
      b.dataset.job = j.id;
    }
    $('#jobs-empty').hidden = jobs.length > 0;
  }

  /** Shows a job's result (beside its input, for comparison) and its report. */
  async openJob(rec) {
    if (!rec.result || !rec.result.mesh) {
      if (['queued', 'running'].includes(rec.status) && !this.running) { await this.follow(rec); return; }
      this.shown = { kind: 'job', id: rec.id, record: rec, bytes: NaN };
      this.viewer.clear();
      this.showInfo();
      this.setHash(`job=${rec.id}`);
      return;
    }
    try {
      const [bytes, before] = await Promise.all([
        this.api.bytes(this.api.resultUrl(rec.id)),
        rec.input?.mesh ? this.api.bytes(this.api.meshFileUrl(rec.input.mesh)).catch(() => null) : null,
      ]);
      await this.viewer.load(bytes, before);
      this.shown = { kind: 'job', id: rec.id, record: rec, bytes: bytes.byteLength };
      this.setHash(`job=${rec.id}`);
      this.showInfo();
      this.notice('');
    } catch (e) {
      this.notice(`Cannot show the result of ${rec.id}: ${e.message}`, true);
    }
  }

  setHash(h) {
    if (location.hash.slice(1) !== h) history.replaceState(null, '', `#${h}`);
    $('#share').value = location.href;
  }

  async openFromHash() {
    const h = new URLSearchParams(location.hash.slice(1));
    try {
      if (h.get('job')) {
        if (this.shown?.id !== h.get('job')) await this.openJob(await this.api.job(h.get('job')));
      } else if (h.get('mesh')) {
        if (this.shown?.id !== h.get('mesh')) await this.useMesh(await this.api.mesh(h.get('mesh')));
      }
    } catch (e) {
      this.notice(`The link names something this server does not have: ${e.message}`, true);
    }
  }

  // ---------- info panel: stats, report, downloads ----------
  showInfo() {
    const s = this.viewer.stats();
    const shown = this.shown;
    const info = $('#info-body');
    info.replaceChildren();
    if (!shown) return;
    const rec = shown.record;
    const head = document.createElement('h3');
    head.textContent = shown.kind === 'job' ? `${rec.type} · ${rec.status}` : (rec.name || rec.id);
    info.append(head);
    const rows = [
      ['vertices', fmtNumber(s.vertices), 'vertices', s.vertices],
      ['triangles', fmtNumber(s.triangles), 'triangles', s.triangles],
    ];
    if (s.segments) rows.push(['line segments', fmtNumber(s.segments), 'segments', s.segments]);
    rows.push(['file (GLB)', fmtBytes(shown.bytes), 'bytes', shown.bytes]);
    rows.push(['uncompressed', fmtBytes(s.rawBytes), 'raw-bytes', s.rawBytes]);
    if (shown.bytes > 0 && s.triangles > 0) rows.push(['Draco ratio', `${(s.rawBytes / shown.bytes).toFixed(1)} : 1`, 'draco-ratio']);
    if (shown.kind === 'job') rows.push(['job time', fmtTime(rec.seconds || 0), 'job-time', rec.seconds || 0]);
    info.append(dl(rows));
    if (shown.kind === 'job' && rec.error) {
      const p = document.createElement('p');
      p.className = 'status error';
      p.textContent = rec.error;
      info.append(p);
    }
    const report = shown.kind === 'job' ? rec.result?.report : null;
    if (report && typeof report === 'object') {
      const h = document.createElement('h3');
      h.textContent = 'Report';
      info.append(h, dl(Object.entries(report).map(([k, v]) => [k.replace(/_/g, ' '), fmtValue(v), `report-${k}`, typeof v === 'number' ? v : undefined])));
    }
    const links = $('#downloads');
    links.replaceChildren();
    const base = shown.kind === 'job' ? (f) => this.api.resultUrl(rec.id, f) : (f) => this.api.meshFileUrl(rec.id, f);
    const stem = shown.kind === 'job' ? `${rec.type}-${rec.id}` : (rec.name || rec.id).replace(/\.[^.]+$/, '');
    if (shown.kind === 'mesh' || rec.result?.mesh) {
      for (const f of ['glb', 'obj', 'ply']) {
        const a = document.createElement('a');
        a.href = base(f);
        a.download = `${stem}.${f}`;
        a.textContent = f.toUpperCase();
        a.className = 'button';
        a.dataset.format = f;
        a.addEventListener('click', (e) => this.download(e, a));
        links.append(a);
      }
    }
    $('#downloads-row').hidden = links.children.length === 0;
    this.updateViewerControls();
  }

  // A plain link unless the server needs a token, which a link cannot send.
  async download(event, a) {
    if (!this.api.token) return;
    event.preventDefault();
    const bytes = await this.api.bytes(a.href);
    const url = URL.createObjectURL(new Blob([bytes]));
    const tmp = Object.assign(document.createElement('a'), { href: url, download: a.download });
    tmp.click();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  // ---------- viewer controls (lil-gui) and animation ----------
  bindViewerControls() {
    const d = this.viewer.display;
    const gui = new GUI({ container: $('#display'), title: 'Display' });
    this.gui = gui;
    gui.add(d, 'wireframe').name('wireframe').onChange(() => this.viewer.applyDisplay());
    gui.add(d, 'flat').name('flat shading').onChange(() => this.viewer.applyDisplay());
    this.colorsCtl = gui.add(d, 'vertexColors').name('vertex colours').onChange(() => this.viewer.applyDisplay());
    this.overlayCtl = gui.add(d, 'overlays').name('error ellipsoids').onChange(() => this.viewer.applyDisplay());
    this.compareCtl = gui.add(d, 'compare', { 'result only': 'off', 'toggle before/after': 'toggle', 'side by side': 'split' })
      .name('compare').onChange(() => { this.viewer.applyDisplay(); this.viewer.frame(); this.updateViewerControls(); });
    this.showingCtl = gui.add(d, 'showing', { after: 'after', before: 'before' }).name('showing').onChange(() => this.viewer.applyDisplay());
    gui.add({ frame: () => this.viewer.frame() }, 'frame').name('frame the view (F)');

    $('#viewport').addEventListener('keydown', (e) => {
      if (e.key === 'f' || e.key === 'F') this.viewer.frame();
      else if (e.key === 'w' || e.key === 'W') { d.wireframe = !d.wireframe; gui.controllersRecursive().forEach((c) => c.updateDisplay()); this.viewer.applyDisplay(); }
      else if ((e.key === 't' || e.key === 'T') && d.compare === 'toggle') { d.showing = d.showing === 'after' ? 'before' : 'after'; this.showingCtl.updateDisplay(); this.viewer.applyDisplay(); }
      else if (e.key === '+' || e.key === '=') { this.zoom(0.8); }
      else if (e.key === '-') { this.zoom(1.25); }
    });

    const play = $('#play');
    const scrub = $('#scrub');
    play.addEventListener('click', () => {
      if (this.viewer.playing) this.viewer.pause(); else this.viewer.play();
      play.textContent = this.viewer.playing ? 'Pause' : 'Play';
      play.setAttribute('aria-pressed', String(this.viewer.playing));
    });
    scrub.addEventListener('input', () => { this.viewer.pause(); play.textContent = 'Play'; this.viewer.seek(Number(scrub.value) * this.viewer.duration); });
    this.viewer.onChange((what) => {
      if (what === 'time' && this.viewer.duration > 0) {
        scrub.value = String(this.viewer.time / this.viewer.duration);
        $('#anim-time').textContent = `${this.viewer.time.toFixed(2)} / ${this.viewer.duration.toFixed(2)} s`;
      }
    });
  }

  zoom(f) {
    const v = this.viewer;
    v.camera.position.sub(v.controls.target).multiplyScalar(f).add(v.controls.target);
    v.controls.update();
  }

  updateViewerControls() {
    const v = this.viewer;
    this.colorsCtl.show(v.hasVertexColors);
    this.overlayCtl.show(v.hasOverlays);
    this.compareCtl.show(v.hasBefore);
    this.showingCtl.show(v.hasBefore && v.display.compare === 'toggle');
    const anim = $('#animation');
    anim.hidden = !(v.duration > 0);
    if (!anim.hidden) {
      $('#play').textContent = 'Play';
      $('#scrub').value = '0';
      $('#anim-time').textContent = `0.00 / ${v.duration.toFixed(2)} s`;
    }
  }
}
