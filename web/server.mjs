// The demo's static server (web/serve.sh, the browser test and the benchmarks): the files
// of web/, compressed as the browser accepts (brotli, else gzip): the built module and
// bindings from the copies web/build.sh writes beside them (`F.br`, `F.gz`, used only when
// not older than `F`), the page's own text files compressed as they are sent. Local only.
// Run: node web/server.mjs [PORT] (0: a free port; it prints "serving on port N").
import { createServer } from 'node:http';
import { createBrotliCompress, createGzip, constants } from 'node:zlib';
import { createReadStream, statSync } from 'node:fs';
import { extname, join, normalize, sep, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = dirname(fileURLToPath(import.meta.url));
const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.wasm': 'application/wasm', '.json': 'application/json', '.svg': 'image/svg+xml',
  '.png': 'image/png', '.toml': 'text/plain; charset=utf-8', '.ts': 'text/plain; charset=utf-8',
};

const isFile = (p) => { try { return statSync(p).isFile(); } catch { return false; } };

const server = createServer((req, res) => {
  let path;
  try { path = decodeURIComponent(new URL(req.url, 'http://x').pathname); } catch { res.writeHead(400).end(); return; }
  if (path.endsWith('/')) path += 'index.html';
  const file = normalize(join(root, path));
  if (!file.startsWith(root + sep) || !isFile(file)) { res.writeHead(404, { 'Content-Type': 'text/plain' }).end('not found'); return; }
  const accepts = String(req.headers['accept-encoding'] ?? '');
  const headers = { 'Content-Type': TYPES[extname(file)] ?? 'application/octet-stream', 'Cache-Control': 'no-cache', Vary: 'Accept-Encoding' };
  const enc = ['br', 'gzip'].find((e) => new RegExp(`\\b${e}\\b`).test(accepts));
  const copy = enc && file + (enc === 'br' ? '.br' : '.gz');
  if (copy && isFile(copy) && statSync(copy).mtimeMs >= statSync(file).mtimeMs) {
    headers['Content-Encoding'] = enc;
    headers['Content-Length'] = String(statSync(copy).size);
    res.writeHead(200, headers);
    if (req.method === 'HEAD') res.end(); else createReadStream(copy).pipe(res);
    return;
  }
  const text = /^(text|application\/json|image\/svg)/.test(headers['Content-Type']);
  if (enc && text) {
    headers['Content-Encoding'] = enc;
    res.writeHead(200, headers);
    if (req.method === 'HEAD') { res.end(); return; }
    createReadStream(file).pipe(enc === 'br' ? createBrotliCompress({ params: { [constants.BROTLI_PARAM_QUALITY]: 5 } }) : createGzip()).pipe(res);
    return;
  }
  headers['Content-Length'] = String(statSync(file).size);
  res.writeHead(200, headers);
  if (req.method === 'HEAD') res.end(); else createReadStream(file).pipe(res);
});

server.listen(Number(process.argv[2] ?? 8000), '127.0.0.1', () => {
  console.log(`serving on port ${server.address().port}`);
});
