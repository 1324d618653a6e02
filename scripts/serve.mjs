// A static server for the demo: web/ at /, the wasm-pack output pkg/ at /pkg/.
// Usage: node scripts/serve.mjs [port] [host]
import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = resolve(fileURLToPath(new URL('..', import.meta.url)));
const port = Number(process.argv[2] || 8000);
const host = process.argv[3] || '127.0.0.1';
const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8',
  '.json': 'application/json', '.wasm': 'application/wasm', '.png': 'image/png',
  '.svg': 'image/svg+xml', '.bpk': 'application/octet-stream', '.ico': 'image/x-icon',
};

function resolvePath(url) {
  const path = decodeURIComponent(new URL(url, 'http://x').pathname);
  const [base, rest] = path.startsWith('/pkg/') ? ['pkg', path.slice(5)] : ['web', path.slice(1)];
  const dir = join(root, base);
  const file = normalize(join(dir, rest || 'index.html'));
  return file.startsWith(dir) ? file : null;
}

createServer(async (req, res) => {
  const file = resolvePath(req.url);
  try {
    if (!file) throw new Error('outside');
    let target = file;
    if ((await stat(target)).isDirectory()) target = join(target, 'index.html');
    const body = await readFile(target);
    res.writeHead(200, { 'content-type': types[extname(target)] || 'application/octet-stream', 'cache-control': 'no-cache' });
    res.end(body);
  } catch {
    res.writeHead(404, { 'content-type': 'text/plain' });
    res.end(`not found: ${req.url}\n`);
  }
}).listen(port, host, () => {
  console.log(`spatial-nav demo: http://${host}:${port}/`);
});
