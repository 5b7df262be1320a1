/*
 * WebAssembly benchmark figures for make bench, one "name value" a line: the demo's first
 * example scene detected natively (partfit detect), by the module under Node and in the page's
 * worker in headless Chromium, in one run and with the page's options (K = BENCH_K, default
 * 12, else the defaults); and frames per second of 320x240 frames through the page's webcam
 * path (grab, worker, draw).
 *   node tests/web/bench.js BUILD_DIR      (BUILD_DIR/web built; BENCH_RUNS, BENCH_FRAMES)
 */
'use strict';
const {execFileSync} = require('node:child_process');
const fs = require('node:fs');
const path = require('node:path');
const {readPng} = require('./png.js');
const {openDemo} = require('./browser.js');

const build = path.resolve(process.argv[2] || 'build');
const web = path.join(build, 'web');
const runs = Number(process.env.BENCH_RUNS || 3);
const frames = Number(process.env.BENCH_FRAMES || 10);
const K = Number(process.env.BENCH_K || 12);
const image = path.join(web, 'examples', 'scene_00000.png');
const model = path.join(web, 'cube.pfd');

const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const line = (name, value) => console.log(`${name} ${Number(value.toPrecision(4))}`);

async function main() {
  if (!fs.existsSync(model)) {
    console.error(`bench: no detector in ${web} (models/cube.pfd), WebAssembly figures skipped`);
    return;
  }
  // Natively: pf_detect's own total, once a run, all in one process.
  const native = execFileSync(path.join(build, 'partfit'), ['detect', '--model', model, '--json', '--quiet',
    '-K', String(K), ...Array(runs).fill(image)], {encoding: 'utf8'}).trim().split('\n')
    .map((l) => JSON.parse(l).timing_ms.total);

  // Node: the whole JS call (copy in, detection, results out), after one warm-up call.
  const {createPartfit} = require(path.join(build, 'wasm', 'partfit.js'));
  const pf = await createPartfit();
  const det = pf.loadDetector(fs.readFileSync(model));
  const pixels = readPng(image);
  det.detect(pixels, {maxCandidates: K});
  const node = [];
  for (let i = 0; i < runs; i++) {
    const t0 = performance.now();
    det.detect(pixels, {maxCandidates: K});
    node.push(performance.now() - t0);
  }
  det.free();

  // Chromium: the same picture in the page's worker, then QVGA frames through the webcam path.
  const demo = await openDemo(web);
  let browser, fps;
  try {
    await demo.page.evaluate((k) => { document.getElementById('k').value = String(k); }, K);
    await demo.page.evaluate(() => window.partfitDemo.loadUrl('examples/scene_00000.png', 'bench'));
    const inPage = [];
    for (let i = 0; i < runs; i++) {
      inPage.push(await demo.page.evaluate(async () => (await window.partfitDemo.detectSource()).timings.worker));
    }
    browser = median(inPage);
    fps = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240), frames);
  } finally {
    await demo.close();
  }
  const nativeMs = median(native), nodeMs = median(node);
  line('wasm.native_ms', nativeMs);
  line('wasm.node_ms', nodeMs);
  line('wasm.chromium_ms', browser);
  line('wasm.slowdown_vs_native', nodeMs / nativeMs);
  line('wasm.chromium_slowdown_vs_native', browser / nativeMs);
  line('wasm.browser_qvga_ms', fps.meanMs);
  line('wasm.browser_qvga_fps', fps.fps);
  line('wasm.module_kb', fs.statSync(path.join(build, 'wasm', 'partfit.wasm')).size / 1024);
}

main().catch((err) => {
  console.error(`bench: ${err.stack || err}`);
  process.exit(1);
});
