// The demo server survives any request: a burst of fuzzed request paths (traversal, bad escapes,
// very long paths, NUL bytes, raw bytes), sent over raw sockets so that nothing is cleaned up on
// the way; then the server must still answer, and must have served nothing from outside its folder
// (dist/, the static site) or its base path, served at / and under /spatial-nav/.
// Usage: node tests/serve_fuzz.mjs [requests]
import { spawn } from 'node:child_process';
import { connect } from 'node:net';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { inside } from '../scripts/inside.mjs';

const root = fileURLToPath(new URL('..', import.meta.url));
const count = Number(process.argv[2] || 400);
const port = 18000 + (process.pid % 1000);

// The containment test itself: a sibling folder sharing a prefix is outside.
if (inside('/a/web', '/a/web2/x') || !inside('/a/web', '/a/web/x') || inside('/a/web', '/a')) {
  console.error('inside() is not separator-aware'); process.exit(1);
}

function raw(path) {
  return new Promise(ok => {
    const socket = connect(port, '127.0.0.1');
    const chunks = [];
    socket.on('data', d => chunks.push(d));
    socket.on('error', () => ok({ status: 0, body: '' }));
    socket.on('close', () => {
      const text = Buffer.concat(chunks).toString('latin1');
      ok({ status: Number(text.split(' ')[1]) || 0, body: text });
    });
    socket.setTimeout(5000, () => socket.destroy());
    socket.write(Buffer.concat([Buffer.from('GET '), Buffer.from(path, 'latin1'), Buffer.from(' HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n')]));
  });
}

// Seeded so that a failure replays.
let seed = 12345;
const next = () => (seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648;
const pieces = ['..', '%2e%2e', '%2E%2E%2F', '..%2f', '..\\', '%5c', '/', '//', '%00', '\0', '%', '%E0%A4%A', '%ff', '%C0%AE',
  'pkg', 'pkg/', 'web2', 'web/../..', 'Cargo.toml', 'etc/passwd', 'index.html', '.', '~', '?', '#', '%3f', 'é', '\x7f', '\x01'];
const paths = ['/%E0%A4%A', '/%', '/%00', '/\0', '/../../etc/passwd', '/%2e%2e/%2e%2e/etc/passwd', '/pkg/../../Cargo.toml',
  '/pkg/%2e%2e/Cargo.toml', '/..%2fCargo.toml', '/../web2/x', '/' + 'a'.repeat(100000), '/' + '../'.repeat(5000) + 'etc/passwd'];
while (paths.length < count) {
  let p = '/';
  const n = 1 + Math.floor(next() * 8);
  for (let i = 0; i < n; i++) p += pieces[Math.floor(next() * pieces.length)] + (next() < 0.5 ? '/' : '');
  paths.push(p);
}
// Text from files outside the site: none of it may come back.
const secrets = [
  readFileSync(`${root}/Cargo.toml`, 'latin1').slice(0, 40),
  readFileSync(`${root}/README.md`, 'latin1').slice(0, 40),
  readFileSync(`${root}/crate/Cargo.toml`, 'latin1').slice(0, 40),
  'root:x:0:0',
];

// SERVE_SCRIPT: another server script with the same arguments (port, --base), to put it to the
// same test. Served at the root and under a base path, as a static host would; under the base
// the burst's paths are sent with it too, so traversal starts from inside it.
for (const base of ['/', '/spatial-nav/']) {
  const server = spawn(process.execPath, [process.env.SERVE_SCRIPT || 'scripts/serve.mjs', String(port), '--base', base], { cwd: root, stdio: ['ignore', 'pipe', 'inherit'] });
  await new Promise((ok, bad) => {
    server.stdout.on('data', d => { if (String(d).includes('demo:')) ok(); });
    server.on('exit', c => bad(new Error(`server exited with ${c}`)));
  });
  const statuses = {};
  let leaked = null;
  for (const p of paths) {
    for (const sent of base === '/' ? [p] : [p, base.slice(0, -1) + p]) {
      const { status, body } = await raw(sent);
      statuses[status] = (statuses[status] || 0) + 1;
      if (secrets.some(s => body.includes(s))) leaked = sent;
    }
  }
  const alive = await raw(base);
  server.kill();
  await new Promise(ok => server.on('exit', ok));
  if (leaked !== null) { console.error(`base ${base}: served a file outside the site for`, JSON.stringify(leaked.slice(0, 200))); process.exit(1); }
  if (alive.status !== 200) { console.error(`base ${base}: the server stopped answering after the burst:`, alive.status); process.exit(1); }
  console.log(`serve fuzz, base ${base}: ${Object.values(statuses).reduce((a, b) => a + b)} requests, statuses ${JSON.stringify(statuses)}; still answering; nothing outside served`);
}
