// Validates real responses of every route of a running `facet serve` against
// proto/openapi.json (OpenAPI 3.1 schemas are JSON Schema 2020-12; ajv checks them).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import { root, startFacet } from './facet-server.mjs';

const openapi = JSON.parse(readFileSync(join(root, 'proto', 'openapi.json'), 'utf8'));
const base = 'https://facet.invalid/';

const ajv = new Ajv2020({ strict: false, allErrors: true });
addFormats(ajv);
for (const f of readdirSync(join(root, 'proto', 'schemas'))) {
  ajv.addSchema({ ...JSON.parse(readFileSync(join(root, 'proto', 'schemas', f), 'utf8')), $id: base + 'schemas/' + f });
}
ajv.addSchema({ $id: base + 'openapi.json', components: openapi.components });

function responseSchema(path, method, status, type) {
  const op = openapi.paths[path]?.[method];
  assert.ok(op, `${method} ${path} is in the contract`);
  const r = op.responses[String(status)];
  assert.ok(r, `${method} ${path} documents status ${status}`);
  if (!r.content) return null;
  const media = r.content[type.split(';')[0]];
  assert.ok(media, `${method} ${path} ${status} documents ${type}`);
  return media.schema;
}

const seen = new Set();
let checks = 0;
async function check(path, method, url, init = {}) {
  const res = await fetch(server + url, { method: method.toUpperCase(), ...init });
  const type = res.headers.get('content-type') ?? '';
  const schema = responseSchema(path, method, res.status, type);
  seen.add(`${method} ${path}`);
  const text = await res.text();
  if (schema && (type.includes('json'))) {
    const body = JSON.parse(text);
    // Resolve component refs through the registered document.
    const s = JSON.parse(JSON.stringify(schema).replaceAll('"#/components/', `"${base}openapi.json#/components/`));
    const ok = ajv.validate({ $id: base + `check/${++checks}`, ...s }, body);
    assert.ok(ok, `${method} ${url} ${res.status}: ${ajv.errorsText()}\n${text.slice(0, 400)}`);
    return { res, body };
  }
  return { res, text };
}

let facet, server;
before(async () => {
  facet = await startFacet({ name: 'facet-openapi' });
  server = facet.url;
});
after(() => facet?.stop());

test('every route answers as the contract says', async () => {
  await check('/healthz', 'get', '/healthz');
  const m = await check('/metrics', 'get', '/metrics');
  assert.match(m.text, /facet_queue_depth/);
  await check('/openapi.json', 'get', '/openapi.json');
  const types = await check('/v1/job-types', 'get', '/v1/job-types');
  assert.ok(types.body.some((t) => t.name === 'analyze'));

  const mesh = readFileSync(join(root, 'tests', 'data', 'spot_control_mesh.obj'));
  const up = await check('/v1/meshes', 'post', '/v1/meshes?name=spot.obj', { body: mesh, headers: { 'content-type': 'model/obj' } });
  assert.equal(up.res.status, 201);
  assert.equal(up.body.name, 'spot.obj');
  const id = up.body.id;
  const listed = await check('/v1/meshes', 'get', '/v1/meshes?limit=5');
  assert.equal(listed.body.meshes[0].id, id);
  await check('/v1/meshes', 'get', '/v1/meshes?source=bogus');
  await check('/v1/meshes', 'post', '/v1/meshes', { body: 'garbage\x01\x02', headers: { 'content-type': 'application/octet-stream' } });
  await check('/v1/meshes/{id}', 'get', `/v1/meshes/${id}`);
  await check('/v1/meshes/{id}', 'get', '/v1/meshes/m-missing');
  const file = await check('/v1/meshes/{id}/file', 'get', `/v1/meshes/${id}/file`);
  assert.equal(file.res.headers.get('content-type'), 'model/gltf-binary');

  const job = { type: 'analyze', input: { mesh: id }, params: { color_by: 'mean' } };
  const queued = await check('/v1/jobs', 'post', '/v1/jobs', { body: JSON.stringify(job), headers: { 'content-type': 'application/json' } });
  assert.equal(queued.res.status, 202);
  const done = await check('/v1/jobs', 'post', '/v1/jobs?wait=30', { body: JSON.stringify(job), headers: { 'content-type': 'application/json' } });
  assert.equal(done.res.status, 200);
  assert.equal(done.body.status, 'succeeded');
  await check('/v1/jobs', 'post', '/v1/jobs', { body: '{"type": "analyze", "params": {"curvature": 1}}', headers: { 'content-type': 'application/json' } });
  await check('/v1/jobs', 'post', '/v1/jobs', { body: '{nope', headers: { 'content-type': 'application/json' } });
  await check('/v1/jobs', 'get', '/v1/jobs?limit=10');
  await check('/v1/jobs', 'get', '/v1/jobs?status=bogus');
  await check('/v1/jobs/{id}', 'get', `/v1/jobs/${done.body.id}`);
  await check('/v1/jobs/{id}', 'get', '/v1/jobs/j-missing');
  const ev = await check('/v1/jobs/{id}/events', 'get', `/v1/jobs/${done.body.id}/events`);
  assert.match(ev.text, /event: status/);
  const result = await check('/v1/jobs/{id}/result', 'get', `/v1/jobs/${done.body.id}/result`);
  assert.equal(result.res.status, 200);
  await check('/v1/jobs/{id}/images/{name}', 'get', `/v1/jobs/${done.body.id}/images/slice`);  // 404: analyze makes none
  const slicer = { type: 'levelset', params: { source: { op: 'sphere', radius: 0.5 }, resolution: 32, slice: { axis: 'y' } } };
  const sliced = await check('/v1/jobs', 'post', '/v1/jobs?wait=30', { body: JSON.stringify(slicer), headers: { 'content-type': 'application/json' } });
  assert.equal(sliced.body.status, 'succeeded');
  const png = await check('/v1/jobs/{id}/images/{name}', 'get', `/v1/jobs/${sliced.body.id}/images/slice`);
  assert.equal(png.res.status, 200);
  assert.equal(png.res.headers.get('content-type'), 'image/png');
  await check('/v1/jobs/{id}', 'delete', `/v1/jobs/${done.body.id}`);  // 409: already ended
  await check('/v1/meshes/{id}', 'delete', `/v1/meshes/${id}`);
  await check('/v1/meshes/{id}', 'delete', `/v1/meshes/${id}`);  // 404 now

  for (const [path, ops] of Object.entries(openapi.paths))
    for (const method of Object.keys(ops).filter((k) => k !== 'parameters'))
      if (path !== '/') assert.ok(seen.has(`${method} ${path}`), `exercised ${method} ${path}`);
});
