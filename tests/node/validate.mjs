// Runs the Khronos glTF-Validator over every .glb/.gltf in a folder (default: the C++ test
// output). Any error or warning fails; INFO messages (such as UNSUPPORTED_EXTENSION for
// Draco, which the validator does not decode) are allowed. Prints TAP-like totals.
import { readFileSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import validator from 'gltf-validator';

const dir = process.argv[2] ?? '../../build/test-output';
const files = readdirSync(dir).filter((f) => /\.(glb|gltf)$/.test(f)).sort();
let failed = 0;
for (const f of files) {
  const data = new Uint8Array(readFileSync(join(dir, f)));
  const report = await validator.validateBytes(data, { uri: f, maxIssues: 50 });
  const issues = report.issues;
  const bad = issues.messages.filter((m) => m.severity <= 1);
  if (issues.numErrors > 0 || issues.numWarnings > 0) {
    failed++;
    console.log(`not ok - ${f}: ${issues.numErrors} errors, ${issues.numWarnings} warnings`);
    for (const m of bad) console.log(`  ${m.code} ${m.pointer ?? ''} ${m.message}`);
  } else {
    console.log(`ok - ${f} (${issues.numInfos} infos)`);
  }
}
if (files.length === 0) {
  console.log('not ok - no glTF files found in ' + dir);
  failed++;
}
console.log(`${files.length - failed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
