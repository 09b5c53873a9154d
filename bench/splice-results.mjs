// Puts freshly measured tables into bench/RESULTS.md without touching the rest of it.
//
//   node bench/splice-results.mjs RESULTS.md SECTIONS_DIR
//
// Each file NAME.md in SECTIONS_DIR replaces what lies between the lines
//   <!-- scripts/bench: NAME -->   and   <!-- /scripts/bench: NAME -->
// in RESULTS.md; everything outside those pairs (the headings, how each bench works, the notes
// on what the figures mean and what was tried) stays as it was written. A section with no pair
// yet is added at the end. The file is written whole or not at all: a marker without its
// partner, or twice, leaves it unchanged and exits with status 2.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const begin = (name) => `<!-- scripts/bench: ${name} -->`;
const end = (name) => `<!-- /scripts/bench: ${name} -->`;

// Returns the new text; throws an Error naming the section when its markers are not one pair.
export function splice(text, sections) {
  let lines = text.split('\n');
  for (const [name, body] of sections) {
    if (!/^[A-Za-z0-9_-]+$/.test(name)) throw new Error(`section name '${name}': letters, digits, '-' and '_' only`);
    const at = (marker) => lines.flatMap((l, i) => (l.trim() === marker ? [i] : []));
    const b = at(begin(name)), e = at(end(name));
    const content = ['', ...body.replace(/\n+$/, '').split('\n'), ''];
    if (b.length === 0 && e.length === 0) {
      while (lines.length && lines[lines.length - 1] === '') lines.pop();
      lines.push('', begin(name), ...content, end(name), '');
      continue;
    }
    if (b.length !== 1 || e.length !== 1 || e[0] < b[0])
      throw new Error(`section '${name}': expected one '${begin(name)}' line followed by one '${end(name)}' line, ` +
                      `found ${b.length} and ${e.length}${b.length === 1 && e.length === 1 ? ' in the wrong order' : ''}`);
    lines = [...lines.slice(0, b[0] + 1), ...content, ...lines.slice(e[0])];
  }
  return lines.join('\n');
}

function main(argv) {
  if (argv.length !== 2) {
    console.error('usage: node bench/splice-results.mjs RESULTS.md SECTIONS_DIR');
    return 2;
  }
  const [file, dir] = argv;
  try {
    const sections = fs.readdirSync(dir).filter((f) => f.endsWith('.md')).sort()
      .map((f) => [f.slice(0, -3), fs.readFileSync(path.join(dir, f), 'utf8')]);
    const text = fs.existsSync(file) ? fs.readFileSync(file, 'utf8') : '# Benchmark results\n';
    const out = splice(text, sections);
    const tmp = `${file}.tmp-${process.pid}`;
    fs.writeFileSync(tmp, out);
    fs.renameSync(tmp, file);
  } catch (err) {
    console.error(`splice-results: ${file}: ${err.message}`);
    return 2;
  }
  return 0;
}

if (fileURLToPath(import.meta.url) === path.resolve(process.argv[1] ?? '')) process.exitCode = main(process.argv.slice(2));
