#!/usr/bin/env node
/*
 * A static file server for the demo page (make serve), loopback only:
 *   node web/serve.js DIR [PORT]        PORT 0 picks a free one; the URL goes to stdout.
 * The tests and benchmarks start it the same way.
 */
'use strict';
const fs = require('fs');
const http = require('http');
const path = require('path');

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.json': 'application/json', '.wasm': 'application/wasm',
  '.png': 'image/png', '.jpg': 'image/jpeg', '.jpeg': 'image/jpeg', '.svg': 'image/svg+xml',
  '.pfd': 'text/plain; charset=utf-8', '.ico': 'image/x-icon',
};

// isolated: send the cross-origin isolation headers (the default; the tests also try without).
function serve(root, port, host = '127.0.0.1', {isolated = true} = {}) {
  root = path.resolve(root);
  const server = http.createServer((req, res) => {
    let rel;
    try {
      rel = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    } catch {
      res.writeHead(400).end('bad request');
      return;
    }
    if (rel.endsWith('/')) rel += 'index.html';
    const file = path.join(root, path.normalize(rel));
    // Only files under root: a normalised path that leaves it is refused.
    if (file !== root && !file.startsWith(root + path.sep)) {
      res.writeHead(403).end('forbidden');
      return;
    }
    fs.readFile(file, (err, body) => {
      if (err) {
        res.writeHead(404, {'Content-Type': 'text/plain'}).end('not found');
        return;
      }
      res.writeHead(200, {
        'Content-Type': TYPES[path.extname(file).toLowerCase()] || 'application/octet-stream',
        'Cache-Control': 'no-cache',
        // Cross-origin isolation, so that the page may share memory with its workers: the
        // threaded module (partfit-mt.js) runs only then. Every resource here is same-origin.
        ...(isolated ? {'Cross-Origin-Opener-Policy': 'same-origin',
          'Cross-Origin-Embedder-Policy': 'require-corp'} : {}),
      });
      res.end(req.method === 'HEAD' ? undefined : body);
    });
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(port, host, () => resolve(server));
  });
}

module.exports = {serve};

if (require.main === module) {
  const [dir, port = '8080'] = process.argv.slice(2);
  if (!dir || !fs.existsSync(path.join(dir, 'index.html'))) {
    console.error('usage: node web/serve.js DIR [PORT]   (DIR holds index.html; make web builds it)');
    process.exit(2);
  }
  serve(dir, Number(port)).then((server) => {
    console.log(`partfit demo: http://127.0.0.1:${server.address().port}/  (Ctrl-C stops)`);
  }, (err) => {
    console.error(`serve: ${err.message}`);
    process.exit(1);
  });
}
