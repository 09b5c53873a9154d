// bench/splice-results.mjs: scripts/bench replaces its tables in bench/RESULTS.md and keeps the
// hand-written text around them.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { splice } from '../../bench/splice-results.mjs';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const tool = path.join(root, 'bench/splice-results.mjs');

const doc = [
  '# Benchmark results',
  '',
  '## Decimation',
  '',
  'How the bench works.',
  '',
  '<!-- scripts/bench: decimation -->',
  '',
  '| old | table |',
  '',
  '<!-- /scripts/bench: decimation -->',
  '',
  'Against the goals: notes that no run of the bench may lose.',
  '- tried and left out: this and that',
  '',
].join('\n');

test('a section replaces only what is between its markers', () => {
  const out = splice(doc, [['decimation', '| new | table |\n|---|---|\n']]);
  assert.ok(out.includes('| new | table |\n|---|---|'));
  assert.ok(!out.includes('| old | table |'));
  const [before, after] = doc.split('| old | table |');
  assert.ok(out.startsWith(before.replace(/\n+$/, '')));
  assert.ok(out.endsWith(after.replace(/^\n+/, '')));
  assert.equal(splice(out, [['decimation', '| new | table |\n|---|---|\n']]), out);  // twice = once
});

test('text with replacement patterns is taken literally', () => {
  const body = "| $& | $1 | $' | $$ |";
  assert.ok(splice(doc, [['decimation', body]]).includes(body));
});

test('a section without markers is added at the end, then replaced in place', () => {
  const once = splice(doc, [['fluid', 'first']]);
  assert.ok(once.startsWith(doc.replace(/\n+$/, '')));
  assert.ok(once.endsWith('<!-- scripts/bench: fluid -->\n\nfirst\n\n<!-- /scripts/bench: fluid -->\n'));
  const twice = splice(once, [['fluid', 'second']]);
  assert.equal(twice, once.replace('first', 'second'));
});

test('markers that are not one pair are an error naming the section', () => {
  const lone = doc.replace('<!-- /scripts/bench: decimation -->', '');
  assert.throws(() => splice(lone, [['decimation', 'x']]), /section 'decimation'.*found 1 and 0/);
  const swapped = doc.replace('<!-- scripts/bench: decimation -->', 'X').replace('<!-- /scripts/bench: decimation -->',
    '<!-- scripts/bench: decimation -->').replace(/^X$/m, '<!-- /scripts/bench: decimation -->');
  assert.throws(() => splice(swapped, [['decimation', 'x']]), /wrong order/);
});

test('the command leaves the file as it was on an error, exit 2', () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'splice-'));
  const file = path.join(dir, 'RESULTS.md'), sections = path.join(dir, 'sections');
  fs.mkdirSync(sections);
  const broken = doc + '<!-- scripts/bench: decimation -->\n';
  fs.writeFileSync(file, broken);
  fs.writeFileSync(path.join(sections, 'decimation.md'), '| new |');
  const r = spawnSync(process.execPath, [tool, file, sections], { encoding: 'utf8' });
  assert.equal(r.status, 2);
  assert.match(r.stderr, /section 'decimation'/);
  assert.equal(fs.readFileSync(file, 'utf8'), broken);
  fs.writeFileSync(file, doc);
  execFileSync(process.execPath, [tool, file, sections]);
  assert.ok(fs.readFileSync(file, 'utf8').includes('| new |'));
  assert.deepEqual(fs.readdirSync(dir).sort(), ['RESULTS.md', 'sections']);  // no temporary left
  // From a folder whose name has a space (the tool decides whether it was run, not imported).
  const spaced = path.join(dir, 'a clone');
  fs.mkdirSync(spaced);
  fs.copyFileSync(tool, path.join(spaced, 'splice-results.mjs'));
  fs.writeFileSync(path.join(sections, 'decimation.md'), '| newer |');
  execFileSync(process.execPath, [path.join(spaced, 'splice-results.mjs'), file, sections]);
  assert.ok(fs.readFileSync(file, 'utf8').includes('| newer |'));
  fs.rmSync(dir, { recursive: true });
});

test('every section scripts/bench writes has its pair in bench/RESULTS.md', () => {
  const script = fs.readFileSync(path.join(root, 'scripts/bench'), 'utf8');
  const names = script.match(/^all=\(([^)]*)\)$/m)?.[1].trim().split(/\s+/) ?? [];
  assert.ok(names.length >= 7, `sections listed in scripts/bench: ${names}`);
  const written = new Set([...script.matchAll(/\bsection ([A-Za-z0-9_-]+) "/g)].map((m) => m[1]));
  assert.deepEqual([...written].sort(), [...names].sort(), 'each section listed is written, and only those');
  const results = fs.readFileSync(path.join(root, 'bench/RESULTS.md'), 'utf8');
  for (const name of names) {
    const count = (marker) => results.split('\n').filter((l) => l.trim() === marker).length;
    assert.equal(count(`<!-- scripts/bench: ${name} -->`), 1, name);
    assert.equal(count(`<!-- /scripts/bench: ${name} -->`), 1, name);
  }
  // Spliced with placeholder tables, the hand-written text is all still there.
  const out = splice(results, names.map((n) => [n, `placeholder ${n}`]));
  for (const note of ['Against the goals of issue 4', 'Against the goals of issue 7', 'Against the goals of issue 8'])
    assert.ok(out.includes(note), note);
});

test('scripts/bench refuses a section it does not have, before it builds anything', () => {
  const r = spawnSync('bash', [path.join(root, 'scripts/bench'), 'decimation', 'nosuch'], { encoding: 'utf8' });
  assert.equal(r.status, 2);
  assert.match(r.stderr, /no section 'nosuch'/);
});
