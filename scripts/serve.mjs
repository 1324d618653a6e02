// A static server for the demo: one folder (default dist/, written by scripts/build_site.sh)
// under a base path (default /).
// Usage: node scripts/serve.mjs [port] [host] [--root DIR] [--base /path/]
// A malformed request path (bad escape, NUL byte) gets 400, anything outside the folder or the
// base path 404; no request stops the server (tests/serve_fuzz.mjs). Every file carries an ETag
// and `cache-control: no-cache`, so a reload revalidates and gets 304 instead of the bytes again.
import { createServer } from 'node:http';
import { existsSync } from 'node:fs';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { inside } from './inside.mjs';

const repo = resolve(fileURLToPath(new URL('..', import.meta.url)));
const positional = [];
const options = { root: 'dist', base: '/' };
for (let i = 2; i < process.argv.length; i++) {
  const a = process.argv[i];
  if (a === '--root' || a === '--base') options[a.slice(2)] = process.argv[++i];
  else positional.push(a);
}
const port = Number(positional[0] || 8000);
const host = positional[1] || '127.0.0.1';
const root = resolve(repo, options.root);
if (!existsSync(root)) {
  console.error(`${root} does not exist: build the site first (scripts/build_site.sh)`);
  process.exit(1);
}
const base = `/${options.base.replace(/^\/+|\/+$/g, '')}/`.replace('//', '/');
const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8',
  '.json': 'application/json', '.wasm': 'application/wasm', '.png': 'image/png',
  '.svg': 'image/svg+xml', '.bpk': 'application/octet-stream', '.ico': 'image/x-icon',
};

// What a request URL names: { file }, { redirect } (the base path without its slash) or
// { status } (400 malformed, 404 outside).
function resolvePath(url) {
  let path;
  try {
    path = decodeURIComponent(new URL(url, 'http://x').pathname);
  } catch {
    return { status: 400 };
  }
  if (path.includes('\0')) return { status: 400 };
  if (`${path}/` === base) return { redirect: base };
  if (!path.startsWith(base)) return { status: 404 };
  const file = resolve(root, path.slice(base.length) || 'index.html');
  return inside(root, file) ? { file } : { status: 404 };
}

function reply(res, status, text, headers = {}) {
  res.writeHead(status, { 'content-type': 'text/plain; charset=utf-8', ...headers });
  res.end(text);
}

const server = createServer(async (req, res) => {
  try {
    const { file, redirect, status } = resolvePath(req.url);
    if (redirect) return reply(res, 301, 'moved\n', { location: redirect });
    if (!file) return reply(res, status, status === 400 ? 'bad request\n' : 'not found\n');
    let target = file;
    let info = await stat(target);
    if (info.isDirectory()) {
      target = join(target, 'index.html');
      info = await stat(target);
    }
    const etag = `"${info.size.toString(16)}-${Math.floor(info.mtimeMs).toString(16)}"`;
    const headers = { 'content-type': types[extname(target)] || 'application/octet-stream', 'cache-control': 'no-cache', etag };
    if (req.headers['if-none-match'] === etag) {
      res.writeHead(304, headers);
      return res.end();
    }
    const body = await readFile(target);
    res.writeHead(200, { ...headers, 'content-length': body.length });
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
server.listen(port, host, () => console.log(`spatial-nav demo: http://${host}:${port}${base} (serving ${root})`));
