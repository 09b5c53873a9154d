// A real `facet serve` for the node tests: on a free loopback port, with a fresh data
// directory, proto/ (and optionally web/) from this checkout.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

export const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const exe = process.env.FACET_EXE ?? join(root, 'build', 'facet');

async function freePort() {
  return new Promise((resolve) => {
    const s = createServer().listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
  });
}

/** Starts the server and waits for /healthz; resolves to {url, stop()}. */
export async function startFacet({ name = 'facet', extraArgs = [] } = {}) {
  const port = await freePort();
  const data = mkdtempSync(join(tmpdir(), `${name}-`));
  const proc = spawn(exe, ['serve', '--port', String(port), '--data', data, '--quiet-log', '--workers', '2',
    '--proto', join(root, 'proto'), ...extraArgs], { stdio: 'ignore' });
  const url = `http://127.0.0.1:${port}`;
  const stop = () => { proc.kill('SIGTERM'); rmSync(data, { recursive: true, force: true }); };
  for (let i = 0; i < 300; i++) {
    try { if ((await fetch(`${url}/healthz`)).ok) return { url, stop }; } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 20));
  }
  stop();
  throw new Error('facet serve did not start');
}
