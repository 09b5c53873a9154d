// The web page in a real browser (Debian's chromium, driven by playwright-core) against a
// real `facet serve`: upload, decimate, implicit presets, subdivision with the view's camera,
// cancelling a long fluid job, fluid playback, errors next to their fields, downloads, shareable links, and no console errors or
// failed requests on the way. Screenshots go to build/test-output/page/.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import validator from 'gltf-validator';
import { root, startFacet } from './facet-server.mjs';

const outDir = join(process.env.FACET_TEST_OUTPUT_DIR ?? join(root, 'build', 'test-output'), 'page');
const browserPath = process.env.FACET_CHROMIUM ?? '/usr/bin/chromium';
const data = (name) => join(root, 'tests', 'data', name);

let facet, server, profile, context;

before(async () => {
  mkdirSync(outDir, { recursive: true });
  facet = await startFacet({ name: 'facet-page', extraArgs: ['--web', join(root, 'web')] });
  server = facet.url;
  profile = mkdtempSync(join(tmpdir(), 'facet-chromium-'));
  // The flags that give WebGL under SwiftShader on a headless machine without network.
  context = await chromium.launchPersistentContext(profile, {
    executablePath: browserPath, headless: true, viewport: { width: 1400, height: 850 }, acceptDownloads: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
});

after(async () => {
  await context?.close();
  facet?.stop();
  rmSync(profile, { recursive: true, force: true });
});

/**
 * Opens the page and records what must not happen: console errors, page errors, failed
 * requests, and HTTP errors other than the statuses a test provokes on purpose.
 */
async function openPage(path = '/') {
  const page = await context.newPage();
  const problems = [];
  const expected = new Set();
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    const status = /status of (\d{3})/.exec(m.text());
    if (status && expected.has(Number(status[1]))) return;
    problems.push(`console error: ${m.text()}`);
  });
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => {
    if (r.status() >= 400 && !expected.has(r.status())) problems.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  await page.goto(server + path);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  return {
    page,
    expect: (...statuses) => statuses.forEach((s) => expected.add(s)),
    async close() {
      await page.close();
      assert.deepEqual(problems, [], 'no console errors or failed requests');
    },
  };
}

async function upload(page, file) {
  const before = await page.textContent('#upload-status');
  await page.setInputFiles('#file', file);
  await page.waitForFunction((b) => {
    const s = document.querySelector('#upload-status').textContent;
    return s !== b && !s.startsWith('Uploading');
  }, before, { timeout: 60000 });
}

async function chooseJob(page, type) {
  await page.selectOption('#job-type', type);
  await page.waitForSelector(`.field[data-pointer^="/params/"]`);
}

/** Clicks Run and waits until the job has ended; returns its final status. */
async function runJob(page) {
  const previous = await page.getAttribute('#progress-panel', 'data-job');
  await page.click('#run');
  await page.waitForFunction((prev) => {
    const panel = document.querySelector('#progress-panel');
    return panel.dataset.job !== prev && ['succeeded', 'failed', 'cancelled'].includes(panel.dataset.status);
  }, previous, { timeout: 120000 });
  const status = await page.getAttribute('#progress-panel', 'data-status');
  // The result is on screen once the stats name this job.
  if (status === 'succeeded') {
    await page.waitForFunction(() => document.querySelector('#share').value.endsWith(`#job=${document.querySelector('#progress-panel').dataset.job}`) &&
      document.querySelector('[data-stat="job-time"]'), null, { timeout: 30000 });
  }
  return status;
}

const screenshot = (page, name) => page.screenshot({ path: join(outDir, name) });

const stat = async (page, key) => Number(await page.getAttribute(`[data-stat="${key}"]`, 'data-value'));

/** Variance of the canvas's grey levels, rendered now (a blank canvas gives ~0). */
async function canvasVariance(page) {
  return page.evaluate(async () => {
    const v = window.facet.viewer;
    v.render();
    const url = v.renderer.domElement.toDataURL('image/png');
    const img = new Image();
    img.src = url;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    let sum = 0, sum2 = 0, n = 0;
    for (let i = 0; i < px.length; i += 16) {
      const y = 0.299 * px[i] + 0.587 * px[i + 1] + 0.114 * px[i + 2];
      sum += y; sum2 += y * y; n++;
    }
    return sum2 / n - (sum / n) ** 2;
  });
}

async function download(page, format) {
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click(`#downloads a[data-format="${format}"]`)]);
  const path = join(outDir, dl.suggestedFilename());
  await dl.saveAs(path);
  return readFileSync(path);
}

test('the page loads with every job type of the server and labelled controls', async () => {
  const { page, close } = await openPage();
  const types = await (await fetch(`${server}/v1/job-types`)).json();
  const offered = await page.$$eval('#job-type option', (os) => os.map((o) => o.value));
  assert.deepEqual(offered, types.map((t) => t.name));
  // Every job type's form: one control per top-level parameter, each with an accessible name.
  for (const t of types) {
    await chooseJob(page, t.name);
    const pointers = await page.$$eval('#params [data-pointer]', (fs) => fs.map((f) => f.dataset.pointer));
    for (const name of Object.keys(t.schema.properties)) assert.ok(pointers.includes(`/params/${name}`), `${t.name}: a field for ${name}`);
  }
  const unnamed = await page.evaluate(() => [...document.querySelectorAll('input, select, textarea, button')]
    .filter((e) => e.type !== 'hidden' && !e.hidden && e.id !== 'file')
    .filter((e) => !(e.labels?.length || e.getAttribute('aria-label') || e.getAttribute('aria-labelledby') || e.textContent.trim()))
    .map((e) => e.outerHTML.slice(0, 80)));
  assert.deepEqual(unnamed, [], 'every control has a label');
  // The keyboard reaches the upload button and the job form.
  const focused = [];
  for (let i = 0; i < 8; i++) {
    await page.keyboard.press('Tab');
    focused.push(await page.evaluate(() => document.activeElement.id || document.activeElement.tagName));
  }
  assert.ok(focused.includes('drop'), `Tab reaches the upload button (${focused.join(', ')})`);
  await close();
});

test('upload the bunny, decimate to 10%, compare, download and share', async () => {
  const { page, close } = await openPage();
  await upload(page, data('bun_zipper.ply'));
  assert.match(await page.textContent('#upload-status'), /35,947 vertices, 69,451 faces/);
  assert.equal(await page.$eval('#upload-progress', (p) => p.value), 1);
  assert.equal(await stat(page, 'triangles'), 69451);
  await page.waitForSelector('#meshes button[aria-pressed="true"]');

  await chooseJob(page, 'decimate');
  await page.fill('[name="/params/target_ratio"]', '0.1');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await page.$eval('#progress', (p) => p.value), 1, 'the progress bar reached the end');
  const triangles = await stat(page, 'triangles');
  assert.ok(Math.abs(triangles - 6945) <= 69, `triangles ${triangles} within 1% of 6945`);
  assert.equal(await stat(page, 'report-faces_out'), triangles, 'the report agrees with what is drawn');
  assert.ok(await stat(page, 'bytes') > 0);
  const variance = await canvasVariance(page);
  assert.ok(variance > 50, `the canvas is not blank (grey-level variance ${variance.toFixed(1)})`);
  await screenshot(page, 'decimate.png');

  // Before/after side by side, one camera: still drawn.
  await page.evaluate(() => window.facet.viewer.setDisplay({ compare: 'split' }));
  assert.ok(await canvasVariance(page) > 50);
  await screenshot(page, 'decimate-split.png');
  await page.evaluate(() => window.facet.viewer.setDisplay({ compare: 'off' }));

  // Downloads decode: the GLB passes the Khronos validator, the OBJ has the faces drawn.
  // (They are of the 10% result, which is still shown.)
  const glb = await download(page, 'glb');
  const report = await validator.validateBytes(new Uint8Array(glb));
  assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages.slice(0, 3)));
  const obj = (await download(page, 'obj')).toString('utf8');
  assert.equal(obj.split('\n').filter((l) => l.startsWith('f ')).length, triangles);

  // The shareable link reopens the same result in a fresh page.
  const link = await page.inputValue('#share');
  assert.match(link, /#job=j-/);
  const other = await openPage(link.slice(server.length));
  await other.page.waitForSelector('[data-stat="job-time"]', { timeout: 30000 });
  assert.equal(await stat(other.page, 'triangles'), triangles);
  await other.close();

  // The error-quadric ellipsoids come as a second node, with a switch of their own.
  await page.click('#meshes button[aria-pressed="true"]');
  await page.fill('[name="/params/target_ratio"]', '0.2');
  await page.fill('[name="/params/quadric_ellipsoids"]', '25');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await page.evaluate(() => window.facet.viewer.hasOverlays), true);
  assert.equal(await page.isVisible('text=error ellipsoids'), true);

  // Curvature colours from analyze are drawn as vertex colours.
  await chooseJob(page, 'analyze');
  await page.selectOption('[name="/params/color_by"]', 'mean');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await page.evaluate(() => window.facet.viewer.hasVertexColors), true);
  assert.equal(await page.isVisible('text=vertex colours'), true);
  await close();
});

test('an implicit preset and subdivisions, adaptive with the view\'s camera', async () => {
  const { page, close } = await openPage();
  await chooseJob(page, 'implicit');
  const presets = await page.$$eval('#preset option', (os) => os.map((o) => o.textContent));
  assert.ok(presets.length > 2, 'implicit presets offered');
  await page.selectOption('#preset', '1');
  assert.match(await page.inputValue('[name="/params/scene"]'), /"difference"/);
  assert.equal(await runJob(page), 'succeeded');
  assert.ok(await stat(page, 'triangles') > 1000);
  assert.equal(await page.textContent('[data-stat="report-watertight"]'), 'yes');
  assert.ok(await canvasVariance(page) > 50);
  await screenshot(page, 'implicit.png');

  // A level-set preset: the closing fills the slab's hole.
  await chooseJob(page, 'levelset');
  await page.selectOption('#preset', { label: 'Close the hole in a drilled slab' });
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await stat(page, 'report-genus'), 0);
  assert.ok(await stat(page, 'triangles') > 1000);

  // A level set of the input mesh instead of a scene: the torus keeps its genus.
  await upload(page, data('TinyTorus.obj'));
  await chooseJob(page, 'levelset');
  assert.equal(await page.isVisible('#use-input'), true);
  await page.fill('[name="/params/source"]', '');
  await page.check('#use-input');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await stat(page, 'report-genus'), 1);
  assert.equal(await page.textContent('[data-stat="report-watertight"]'), 'yes');

  // A scene with the input mesh in it: the torus's distance, a ball blended on its side.
  await chooseJob(page, 'implicit');
  await page.selectOption('#preset', { label: 'The input mesh blended with a ball' });
  assert.match(await page.inputValue('[name="/params/scene"]'), /"op": ?"mesh"/);
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await stat(page, 'report-genus'), 1);
  assert.equal(await page.textContent('[data-stat="report-watertight"]'), 'yes');

  // A curve without a tube is a polyline.
  await chooseJob(page, 'curve');
  await page.selectOption('#preset', { label: 'Cubic Bézier by subdivision' });
  assert.equal(await runJob(page), 'succeeded');
  assert.ok(await stat(page, 'segments') > 30, 'line segments drawn');
  assert.equal(await stat(page, 'triangles'), 0);

  // Dropped on the upload area (a File made in the page, as a drag from the desktop gives).
  const cube = readFileSync(data('catmark_cube.obj'), 'utf8');
  await page.evaluate((text) => {
    const dt = new DataTransfer();
    dt.items.add(new File([text], 'catmark_cube.obj', { type: 'model/obj' }));
    document.querySelector('#drop').dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, cube);
  await page.waitForFunction(() => /catmark_cube\.obj: 8 vertices, 6 faces/.test(document.querySelector('#upload-status').textContent), null, { timeout: 30000 });
  await page.waitForSelector('#meshes button[aria-pressed="true"]:has-text("catmark_cube.obj")');
  await chooseJob(page, 'subdivide');
  await page.selectOption('[name="/params/scheme"]', 'catmull_clark');
  await page.fill('[name="/params/levels"]', '2');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await stat(page, 'triangles'), 6 * 16 * 2, 'a cube at level 2: 96 quads');

  // A job that fails shows the server's reason.
  await page.click('#meshes button[aria-pressed="true"]');
  await page.selectOption('[name="/params/scheme"]', 'loop');
  assert.equal(await runJob(page), 'failed');
  assert.match(await page.textContent('#progress-message'), /failed: Loop subdivision needs a triangle mesh; face 0 has 4 corners/);

  // Adaptive: the camera comes from the viewer when the box is ticked.
  const upload2 = await page.$eval('#meshes button[aria-pressed="true"]', (b) => b.dataset.mesh);
  assert.ok(upload2);
  await page.click('#meshes button[aria-pressed="true"]');
  await page.waitForFunction(() => location.hash.startsWith('#mesh='));
  await page.selectOption('[name="/params/scheme"]', 'adaptive');
  await page.fill('[name="/params/levels"]', '3');
  const camera = await page.evaluate(() => window.facet.viewer.cameraParams());
  assert.equal(await runJob(page), 'succeeded');
  const job = await (await fetch(`${server}/v1/jobs/${(await page.inputValue('#share')).split('#job=')[1]}`)).json();
  assert.deepEqual(job.params.camera.eye, camera.camera.eye);
  assert.deepEqual(job.params.viewport, camera.viewport);
  await close();
});

test('a long fluid job is cancelled from the page', async () => {
  const { page, close } = await openPage();
  await chooseJob(page, 'fluid');
  await page.selectOption('#preset', { label: 'A drop into a pool' });
  await page.fill('[name="/params/domain/resolution"]', '64');
  await page.fill('[name="/params/frames"]', '5000');
  await page.click('#run');
  await page.waitForFunction(() => document.querySelector('#progress').value > 0, null, { timeout: 60000 });
  const t0 = Date.now();
  await page.click('#cancel');
  await page.waitForFunction(() => document.querySelector('#progress-panel').dataset.status === 'cancelled', null, { timeout: 10000 });
  assert.ok(Date.now() - t0 < 5000, 'cancelled promptly');
  assert.match(await page.textContent('#progress-message'), /cancelled/);
  assert.equal(await page.isEnabled('#run'), true, 'the form can run again');
  await close();
});

test('bad input shows the server\'s error where it belongs', async () => {
  const { page, expect, close } = await openPage();
  expect(400, 422);
  // A file that is no mesh: the upload's error, in words.
  await page.setInputFiles('#file', { name: 'notes.bin', mimeType: 'application/octet-stream', buffer: Buffer.from('this is not a mesh\n'.repeat(20)) });
  await page.waitForSelector('#upload-status.error', { timeout: 30000 });
  assert.match(await page.textContent('#upload-status'), /notes\.bin: .*not a mesh file/);

  // An invalid parameter: the message next to its field, and the field marked.
  await upload(page, data('TinyTorus.obj'));
  await chooseJob(page, 'decimate');
  await page.fill('[name="/params/target_ratio"]', '-1');
  await page.click('#run');
  const err = '.field[data-pointer="/params/target_ratio"] .field-error';
  await page.waitForSelector(`${err}:not([hidden])`, { timeout: 10000 });
  assert.match(await page.textContent(err), /greater than/);
  assert.equal(await page.getAttribute('[name="/params/target_ratio"]', 'aria-invalid'), 'true');
  assert.equal(await page.isHidden('#progress-panel'), true, 'no job started');

  // A scene error deep in the tree lands on the scene field, with the rest of its pointer.
  await chooseJob(page, 'implicit');
  await page.fill('[name="/params/scene"]', JSON.stringify({ op: 'union', children: [{ op: 'sphere', radius: -1 }] }));
  await page.click('#run');
  const serr = '.field[data-pointer="/params/scene"] .field-error';
  await page.waitForSelector(`${serr}:not([hidden])`, { timeout: 10000 });
  assert.match(await page.textContent(serr), /children\/0: sphere: .*radius/);
  // JSON that does not parse is caught before it is sent.
  await page.fill('[name="/params/scene"]', '{"op": ');
  await page.click('#run');
  await page.waitForFunction((s) => /not valid JSON/.test(document.querySelector(s).textContent), serr, { timeout: 10000 });
  await close();
});

test('a fluid preset plays its frames in turn', async () => {
  // The result is one node per frame, each shown during its 1/fps slot by a STEP animation.
  const { page, close } = await openPage();
  await chooseJob(page, 'fluid');
  await page.selectOption('#preset', { label: 'Dam break in a tank' });
  await page.fill('[name="/params/domain/resolution"]', '32');
  await page.fill('[name="/params/frames"]', '15');
  assert.equal(await runJob(page), 'succeeded');
  assert.equal(await page.isVisible('#animation'), true);
  assert.ok(Math.abs(await page.evaluate(() => window.facet.viewer.duration) - 0.5) < 1e-3, '15 frames at 30 fps');
  // The counts are those of the frame on screen (the first), not of all frames.
  const first = await page.evaluate(() => window.facet.shown.record.result.report.per_frame[0].triangles);
  assert.equal(await stat(page, 'triangles'), first);
  const shown = () => page.evaluate(() => {
    const frames = [];  // the nodes' extras.facet.frame, in three's userData
    window.facet.viewer.gltf.scene.traverse((o) => { if (o.userData.facet && o.scale.x > 0) frames.push(o.userData.facet.frame); });
    return frames;
  });
  await page.fill('#scrub', '0.5');  // a fraction of the clip: 0.25 s
  await page.dispatchEvent('#scrub', 'input');
  assert.deepEqual(await shown(), [7], 'one frame at a time, the one of 0.25 s');
  assert.ok(await canvasVariance(page) > 50);
  await screenshot(page, 'fluid.png');
  await page.click('#play');
  assert.equal(await page.textContent('#play'), 'Pause');
  await page.waitForFunction(() => Math.abs(window.facet.viewer.time - 0.25) > 0.1, null, { timeout: 10000 });
  await page.click('#play');
  assert.equal(await page.textContent('#play'), 'Play');
  await close();
});

test('the page is served with the local three.js and Draco decoder', async () => {
  for (const p of ['/', '/node_modules/three/build/three.module.js', '/node_modules/three/examples/jsm/libs/draco/gltf/draco_decoder.wasm',
    '/node_modules/lil-gui/dist/lil-gui.esm.js']) {
    const r = await fetch(server + p);
    assert.equal(r.status, 200, p);
  }
  assert.ok(existsSync(join(root, 'web', 'package-lock.json')));
});
