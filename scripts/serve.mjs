// A static server for the demo: web/ at /, the wasm-pack output pkg/ at /pkg/.
// Usage: node scripts/serve.mjs [port] [host]
// A malformed request path (bad escape, NUL byte) gets 400, anything outside the two folders 404;
// no request stops the server (tests/serve_fuzz.mjs).
import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { inside } from './inside.mjs';

const root = resolve(fileURLToPath(new URL('..', import.meta.url)));
const port = Number(process.argv[2] || 8000);
const host = process.argv[3] || '127.0.0.1';
const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8',
  '.json': 'application/json', '.wasm': 'application/wasm', '.png': 'image/png',
  '.svg': 'image/svg+xml', '.bpk': 'application/octet-stream', '.ico': 'image/x-icon',
};

// The file a request URL names: { file } or { status } (400 malformed, 404 outside).
function resolvePath(url) {
  let path;
  try {
    path = decodeURIComponent(new URL(url, 'http://x').pathname);
  } catch {
    return { status: 400 };
  }
  if (path.includes('\0')) return { status: 400 };
  const [base, rest] = path.startsWith('/pkg/') ? ['pkg', path.slice(5)] : ['web', path.slice(1)];
  const dir = join(root, base);
  const file = resolve(dir, rest || 'index.html');
  return inside(dir, file) ? { file } : { status: 404 };
}

function reply(res, status, text) {
  res.writeHead(status, { 'content-type': 'text/plain; charset=utf-8' });
  res.end(text);
}

const server = createServer(async (req, res) => {
  try {
    const { file, status } = resolvePath(req.url);
    if (!file) return reply(res, status, status === 400 ? 'bad request\n' : 'not found\n');
    let target = file;
    if ((await stat(target)).isDirectory()) target = join(target, 'index.html');
    const body = await readFile(target);
    res.writeHead(200, { 'content-type': types[extname(target)] || 'application/octet-stream', 'cache-control': 'no-cache' });
    res.end(body);
  } catch {
    if (!res.headersSent) reply(res, 404, 'not found\n');
    else res.destroy();
  }
});
// A request node's parser refuses (bad request line, oversized header) gets 400, not a crash.
server.on('clientError', (_err, socket) => {
  if (socket.writable) socket.end('HTTP/1.1 400 Bad Request\r\nconnection: close\r\n\r\n');
  else socket.destroy();
});
server.listen(port, host, () => console.log(`spatial-nav demo: http://${host}:${port}/`));
