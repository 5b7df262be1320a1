/*
 * WebAssembly benchmark figures for make bench, one "name value" a line: the demo's first
 * example scene detected natively (partfit detect), by the module under Node and in the page's
 * worker in headless Chromium, in one run and with the page's options (K = BENCH_K, default
 * 18, the library's, else the defaults); and frames per second of 320x240 frames through the page's webcam
 * path (grab, worker, draw): a frame at a time on one thread, then on threads (the threaded
 * module, which the page runs when served cross-origin isolated), then as the webcam sends them,
 * a frame a worker at once, one worker a core (wasm.browser_qvga_fps: the page's default);
 * last, on a rendered scene with a cube, the same with the cube followed from frame to frame
 * (wasm.browser_qvga_tracking_fps, the page's "Follow the cube") and without, on a still
 * frame and with the camera panning (wasm.browser_qvga_pan_*: the frames with a cube found).
 *   node tests/web/bench.js BUILD_DIR      (BUILD_DIR/web built; BENCH_RUNS, BENCH_FRAMES)
 */
'use strict';
const {execFileSync} = require('node:child_process');
const fs = require('node:fs');
const path = require('node:path');
const {readPng} = require('./png.js');
const {openDemo, sceneWithCube} = require('./browser.js');

const build = path.resolve(process.argv[2] || 'build');
const web = path.join(build, 'web');
const runs = Number(process.env.BENCH_RUNS || 5);
const frames = Number(process.env.BENCH_FRAMES || 10);
const K = Number(process.env.BENCH_K || 18);
const PAN = 4; // px a frame, the panning video's
const FAST_PAN = 32; // px a frame (up to 40 diagonally), beyond the tracker's margin of 29
const image = path.join(web, 'examples', 'scene_00000.png');
const model = path.join(web, 'cube.pfd');

const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const line = (name, value) => console.log(`${name} ${Number(value.toPrecision(4))}`);

async function main() {
  if (!fs.existsSync(model)) {
    console.error(`bench: no detector in ${web} (models/cube.pfd), WebAssembly figures skipped`);
    return;
  }
  // Natively (pf_detect's own total) and under Node (the whole JS call: copy in, detection,
  // results out), in turns: each round a native process that detects twice, the second timed,
  // then one call of the module (warmed up by one untimed call). So both see the shared
  // machine in the same phase; its speed moves by a third from one minute to the next.
  const nativeRuns = (extra, n) => execFileSync(path.join(build, 'partfit'), ['detect', '--model', model, '--json',
    '--quiet', '-K', String(K), ...extra, ...Array(n).fill(image)], {encoding: 'utf8'}).trim().split('\n')
    .map((l) => JSON.parse(l).timing_ms.total);
  const pixels = readPng(image);
  async function openModule(script, opts) {
    const {createPartfit} = require(path.join(build, 'wasm', script));
    const pf = await createPartfit();
    const det = pf.loadDetector(fs.readFileSync(model));
    const time = () => {
      const t0 = performance.now();
      det.detect(pixels, {maxCandidates: K, ...opts});
      return performance.now() - t0;
    };
    time();
    const close = () => {
      det.free();
      pf.terminate(); // the threaded module's workers would keep Node running
    };
    return {time, close, threads: pf.maxThreads};
  }
  const single = await openModule('partfit.js', {});
  const native = [], node = [];
  for (let i = 0; i < runs; i++) {
    native.push(nativeRuns([], 2)[1]);
    node.push(single.time());
  }
  single.close();
  // Threads: the threaded module on all its threads, native code on two.
  const native2 = nativeRuns(['--threads', '2'], runs);
  const multi = await openModule('partfit-mt.js', {threads: 64});
  const nodeMt = {ms: Array.from({length: runs}, multi.time), threads: multi.threads};
  multi.close();

  // Chromium: the same picture in the page's worker, then QVGA frames through the webcam path;
  // with the page's threads control at 1, then at its default (every thread the module has).
  const demo = await openDemo(web);
  let browser, browserMt, fps, fpsMt, fpsPool, pageThreads, fpsCube, fpsTrack, cubeScene;
  let panScene, panWhole, panTrack, fastTrack, fpsSpread, cubeSpread;
  try {
    const setThreads = (n) => demo.page.evaluate((v) => {
      const el = document.getElementById('threads');
      el.value = v === 'max' ? el.max : String(v);
      return Number(el.value);
    }, n);
    await demo.page.evaluate((k) => { document.getElementById('k').value = String(k); }, K);
    await demo.page.evaluate(() => window.partfitDemo.loadUrl('examples/scene_00000.png', 'bench'));
    const inPage = async () => {
      const ms = [];
      for (let i = 0; i < runs; i++) {
        ms.push(await demo.page.evaluate(async () => (await window.partfitDemo.detectSource()).timings.worker));
      }
      return median(ms);
    };
    await setThreads(1);
    browser = await inPage();
    fps = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240, 1), frames);
    pageThreads = await setThreads('max');
    browserMt = await inPage();
    fpsMt = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240, 1), frames);
    // The webcam's own path: a frame a worker at once, one a core (the page's default).
    fpsPool = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240), 2 * frames);
    // The same, a whole look one pyramid level at a time (the page's "One level a frame"):
    // the webcam's rate with no cube in view (none passes in the demo scene's frames).
    const spreadRun = (n, track = false) =>
      demo.page.evaluate(([k, t]) => window.partfitDemo.benchmark(k, 320, 240, undefined, t, 0, true), [n, track]);
    fpsSpread = await spreadRun(2 * frames);
    // A video with a cube in view (the demo scene has none at 320 x 240 that the detector
    // finds): the first random scene with one, every frame detected whole, then followed from
    // frame to frame as the page's "Follow the cube" does.
    cubeScene = await sceneWithCube(demo.page);
    if (cubeScene) {
      fpsCube = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240), 2 * frames);
      fpsTrack = await demo.page.evaluate((n) => window.partfitDemo.benchmark(n, 320, 240, undefined, true), 2 * frames);
      cubeSpread = await spreadRun(2 * frames, true); // the webcam's defaults: followed, spread
    }
    // The camera panning, PAN px a frame: the first scene whose cube its first frame shows, each
    // run from that scene afresh (a run leaves its last frame as the page's picture).
    panScene = await sceneWithCube(demo.page, 20, PAN);
    const panned = async (track, pan = PAN) => {
      await demo.page.evaluate((s) => window.partfitDemo.randomScene(s), panScene.seed);
      return demo.page.evaluate(([n, t, p]) => window.partfitDemo.benchmark(n, 320, 240, undefined, t, p),
        [2 * frames, track, pan]);
    };
    if (panScene) {
      panWhole = await panned(false);
      panTrack = await panned(true);
      fastTrack = await panned(true, FAST_PAN);
    }
  } finally {
    await demo.close();
  }
  const nativeMs = median(native), nodeMs = median(node);
  line('wasm.native_ms', nativeMs);
  line('wasm.node_ms', nodeMs);
  line('wasm.chromium_ms', browser);
  line('wasm.slowdown_vs_native', nodeMs / nativeMs);
  line('wasm.chromium_slowdown_vs_native', browser / nativeMs);
  line('wasm.browser_qvga_ms', fps.msPerFrame);
  line('wasm.browser_qvga_fps_1thread', fps.fps);
  // Threads: the page's default. Native on two threads beside them (the machine's cores).
  line('wasm.native_2threads_ms', median(native2));
  line('wasm.node_threads', nodeMt.threads);
  line('wasm.node_threads_ms', median(nodeMt.ms));
  line('wasm.chromium_threads', pageThreads);
  line('wasm.chromium_threads_ms', browserMt);
  line('wasm.chromium_threads_speedup', browser / browserMt);
  line('wasm.browser_qvga_threads_ms', fpsMt.msPerFrame);
  line('wasm.browser_qvga_fps_threads', fpsMt.fps);
  line('wasm.browser_qvga_frame_workers', fpsPool.slots);
  line('wasm.browser_qvga_pool_latency_ms', fpsPool.latencyMs);
  line('wasm.browser_qvga_fps', fpsPool.fps);
  line('wasm.browser_qvga_pool_speedup', fpsPool.fps / fpsMt.fps);
  line('wasm.browser_qvga_spread_fps', fpsSpread.fps);
  line('wasm.spread_speedup', fpsSpread.fps / fpsPool.fps);
  if (fpsTrack) {
    line('wasm.browser_qvga_cube_seed', cubeScene.seed);
    line('wasm.browser_qvga_cube_fps', fpsCube.fps);
    line('wasm.browser_qvga_tracking_fps', fpsTrack.fps);
    line('wasm.browser_qvga_tracked_frames', fpsTrack.tracked / fpsTrack.frames);
    line('wasm.browser_qvga_tracking_latency_ms', fpsTrack.latencyMs);
    line('wasm.tracking_speedup', fpsTrack.fps / fpsCube.fps);
    line('wasm.browser_qvga_cube_whole_found', fpsCube.found / fpsCube.frames);
    line('wasm.browser_qvga_spread_tracking_fps', cubeSpread.fps);
    line('wasm.browser_qvga_spread_tracking_found', cubeSpread.found / cubeSpread.frames);
  }
  if (panTrack) {
    line('wasm.browser_qvga_pan_px', PAN);
    line('wasm.browser_qvga_pan_seed', panScene.seed);
    line('wasm.browser_qvga_pan_whole_found', panWhole.found / panWhole.frames);
    line('wasm.browser_qvga_pan_whole_fps', panWhole.fps);
    line('wasm.browser_qvga_pan_tracked_found', panTrack.found / panTrack.frames);
    line('wasm.browser_qvga_pan_tracked_frames', panTrack.tracked / panTrack.frames);
    line('wasm.browser_qvga_pan_tracking_fps', panTrack.fps);
    line('wasm.browser_qvga_fastpan_px', FAST_PAN);
    line('wasm.browser_qvga_fastpan_tracked_found', fastTrack.found / fastTrack.frames);
    line('wasm.browser_qvga_fastpan_tracked_frames', fastTrack.tracked / fastTrack.frames);
    line('wasm.browser_qvga_fastpan_tracking_fps', fastTrack.fps);
  }
  line('wasm.module_kb', fs.statSync(path.join(build, 'wasm', 'partfit.wasm')).size / 1024);
  line('wasm.module_mt_kb', fs.statSync(path.join(build, 'wasm', 'partfit-mt.wasm')).size / 1024);
}

main().catch((err) => {
  console.error(`bench: ${err.stack || err}`);
  process.exit(1);
});
