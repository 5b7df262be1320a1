/*
 * The demo page in headless Chromium (Debian's, through playwright-core): it loads, runs an
 * example in its worker while the page stays responsive, draws a cube and the timings, reads a
 * picture through the file input, renders a random scene, detects a frame of Chromium's fake
 * camera, and saves a screenshot in the build directory. Run by tests/web/run.sh (make test).
 */
'use strict';
const assert = require('node:assert/strict');
const fs = require('node:fs');
const path = require('node:path');
const test = require('node:test');
const {openDemo, sceneWithCube} = require('./browser.js');

const ROOT = path.resolve(__dirname, '../..');
const BUILD = path.resolve(ROOT, process.env.PARTFIT_BUILD || 'build');
const WEB = path.join(BUILD, 'web');
const HAS_MODEL = fs.existsSync(path.join(WEB, 'cube.pfd'));

// Waits for the detection that starts with action() and returns what the page then shows.
async function detectionAfter(page, action) {
  const before = await page.evaluate(() => window.partfitDemo.state.detections);
  await action();
  await page.waitForFunction((n) => window.partfitDemo.state.detections > n &&
    document.body.dataset.state === 'done', before);
  return page.evaluate(() => {
    const {state} = window.partfitDemo;
    return {
      caption: document.getElementById('caption').textContent,
      cubes: Number(document.getElementById('view').dataset.cubes),
      objects: state.result.objects,
      timings: document.getElementById('timings').textContent,
      width: state.result.width,
    };
  });
}

// For each edge of the best object's wireframe, the pixel nearest its colour (#4fd18b) within
// a pixel of the edge's midpoint on the page's canvas, and how far from it that pixel is.
function wireColours(page, points) {
  return page.evaluate((pts) => {
    const g = document.getElementById('view').getContext('2d');
    const edges = [[1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 1], [0, 1], [0, 3], [0, 5]];
    return edges.map(([a, b]) => {
      const x = Math.round((pts[a][0] + pts[b][0]) / 2 + 0.5), y = Math.round((pts[a][1] + pts[b][1]) / 2 + 0.5);
      const px = g.getImageData(x - 2, y - 2, 3, 3).data;
      let best = Infinity;
      for (let i = 0; i < px.length; i += 4) {
        best = Math.min(best, Math.abs(px[i] - 0x4f) + Math.abs(px[i + 1] - 0xd1) + Math.abs(px[i + 2] - 0x8b));
      }
      return best;
    });
  }, points);
}

test('the demo page detects, draws and reads files', {skip: !HAS_MODEL && `no detector in ${WEB}`}, async () => {
  assert.ok(fs.existsSync(path.join(WEB, 'index.html')), `${WEB} not built (make web)`);
  const demo = await openDemo(WEB);
  const {page, errors} = demo;
  try {
    // Served cross-origin isolated (as make serve does): the threaded module, its threads.
    assert.match(await page.textContent('#status'), /Ready · WebAssembly, [2-9] threads/);
    assert.ok(await page.evaluate(() => window.crossOriginIsolated));

    // An example, while a timer on the page keeps ticking: the detection runs in the worker.
    await page.evaluate(() => {
      window.maxGap = 0;
      let last = performance.now();
      window.ticker = setInterval(() => {
        const now = performance.now();
        window.maxGap = Math.max(window.maxGap, now - last);
        last = now;
      }, 10);
    });
    const first = await detectionAfter(page, () => page.click('.examples button:first-child'));
    const maxGap = await page.evaluate(() => { clearInterval(window.ticker); return window.maxGap; });
    assert.ok(first.objects.length >= 1 && first.cubes >= 1, `no cube drawn: ${first.caption}`);
    assert.match(first.caption, /cube/);
    const ms = first.timings.match(/total([\d.]+) ms/);
    assert.ok(ms && Number(ms[1]) > 0, `no total time shown: ${first.timings}`);
    for (const stage of ['features', 'SVM', 'search']) assert.ok(first.timings.includes(stage), stage);
    assert.ok(maxGap < 400, `the page stalled for ${maxGap.toFixed(0)} ms during a detection`);

    // The wireframe is on the canvas: the best cube's colour at its edges' midpoints.
    const distances = await wireColours(page, first.objects[0].points);
    const drawn = distances.filter((d) => d < 40).length;
    assert.ok(drawn >= 7, `the wireframe's colour at only ${drawn} of 9 edges: ${distances}`);

    // "Large cubes" adds the pyramid level for cubes of 0.9 of the shorter side.
    const levelsOf = (d) => Number((d.caption.match(/on (\d+) pyramid levels?/) || [])[1]);
    const large = await detectionAfter(page, () => page.check('#large'));
    assert.equal(levelsOf(first), 3, first.caption);
    assert.equal(levelsOf(large), 4, large.caption);
    await detectionAfter(page, () => page.uncheck('#large'));

    // A picture through the file input.
    const file = path.join(WEB, 'examples', 'scene_00001.png');
    const opened = await detectionAfter(page, () => page.setInputFiles('#file', file));
    assert.match(opened.caption, /scene_00001\.png/);
    assert.equal(opened.width, 640);

    // A random scene rendered by pf_synth in the worker, with its ground truth drawn.
    const scene = await detectionAfter(page, () => page.evaluate(() => window.partfitDemo.randomScene(12345)));
    assert.match(scene.caption, /random scene, seed 12345/);
    assert.equal(scene.width, 640);

    // The webcam path on Chromium's generated camera: a 320-pixel frame detected, then stopped.
    const cam = await detectionAfter(page, () => page.click('#webcam'));
    assert.match(cam.caption, /the webcam/);
    assert.equal(cam.width, 320);
    await page.click('#webcam');
    assert.equal(await page.textContent('#webcam'), 'Webcam');

    // The webcam's frame pool: frames of one picture through every worker at once (one a core,
    // up to 4) give one result - candidates and objects - the same as frames one at a time
    // through the main worker.
    await detectionAfter(page, () => page.click('.examples button:first-child'));
    const cores = await page.evaluate(() => navigator.hardwareConcurrency || 1);
    const pooled = await page.evaluate(() => window.partfitDemo.benchmark(4, 320, 240));
    const alone = await page.evaluate(() => window.partfitDemo.benchmark(2, 320, 240, 1));
    assert.equal(pooled.slots, Math.max(1, Math.min(cores, 4)));
    assert.equal(alone.slots, 1);
    assert.equal(pooled.distinctResults, 1, 'the same frame gave different results in the pool');
    assert.equal(pooled.resultKey, alone.resultKey, 'the pool and the main worker disagree');
    assert.ok(JSON.parse(pooled.resultKey)[0].length > 0, 'no candidates in the frames');

    // "Follow the cube": after the first frame, the cube is looked for near where it was - the
    // same cube, in a window on one level - but for the refresh every 15th frame. The frames: the
    // first random scene whose cube is found at 320 x 240.
    const withCube = await sceneWithCube(page);
    assert.ok(withCube, 'no random scene with a cube found at 320 x 240');
    const full = withCube.frame;
    const followed = await page.evaluate(() => window.partfitDemo.benchmark(6, 320, 240, 1, true));
    assert.ok(followed.tracked >= 4, `only ${followed.tracked} of 6 frames tracked`);
    assert.ok(followed.objects >= 1, 'the tracked frames lost the cube');
    // Each corner of the followed cube near one of the whole frame's (a cube reads the same
    // three ways round).
    const best = (key) => JSON.parse(key)[1][0][1].map((p) => p.map(Number));
    const whole = best(full.resultKey);
    const moved = Math.max(...best(followed.resultKey).map(([x, y]) =>
      Math.min(...whole.map(([u, v]) => Math.hypot(x - u, y - v)))));
    assert.ok(moved < 3, `the followed cube's corners moved ${moved.toFixed(2)} px`);

    assert.ok(await page.isChecked('#spread'), '"One level a frame" is the webcam\'s default');
    // "One level a frame": whole looks go round the 3 pyramid levels, so in 6 frames the level
    // that finds the cube is looked at twice; following it (the webcam's defaults), the cube
    // is found by the third frame and kept after, through the refresh at the 16th (one level,
    // the cube looked for beside it).
    const spreadWhole = await page.evaluate(() => window.partfitDemo.benchmark(6, 320, 240, 1, false, 0, true));
    assert.ok(spreadWhole.found >= 2, `one level a frame found the cube in ${spreadWhole.found} of 6 frames`);
    assert.ok(spreadWhole.found < 6, 'every frame found the cube: were its levels spread?');
    const spreadFollowed = await page.evaluate(() => window.partfitDemo.benchmark(20, 320, 240, 1, true, 0, true));
    assert.ok(spreadFollowed.found >= 18, `spread and followed, the cube found in ${spreadFollowed.found} of 20 frames`);

    // The camera panning 4 px a frame (the first scene whose first such frame shows a cube):
    // the followed cube is found in every frame but at most one, nearly all by tracked looks.
    const panScene = await sceneWithCube(page, 20, 4);
    assert.ok(panScene, 'no random scene with a cube in its first panned frame');
    await page.evaluate((seed) => window.partfitDemo.randomScene(seed), panScene.seed); // afresh
    const panned = await page.evaluate(() => window.partfitDemo.benchmark(12, 320, 240, 1, true, 4));
    assert.ok(panned.found >= 11, `the panned cube found in only ${panned.found} of 12 frames`);
    assert.ok(panned.tracked >= 9, `only ${panned.tracked} of 12 panned frames tracked`);
    // Faster, up to 40 px a frame (beyond the margin's 29 px): the second looks, twice as far,
    // keep it without the whole frame.
    const fast = await page.evaluate(() => window.partfitDemo.benchmark(12, 320, 240, 1, true, 32));
    assert.ok(fast.found >= 11, `the fast-panned cube found in only ${fast.found} of 12 frames`);
    assert.ok(fast.tracked >= 9, `only ${fast.tracked} of 12 fast-panned frames tracked`);

    // Back to the first example for the screenshot, the heatmap at its default opacity.
    await detectionAfter(page, () => page.click('.examples button:first-child'));
    await page.screenshot({path: path.join(BUILD, 'web-test.png')});
    assert.deepEqual(errors, [], 'errors on the page');
    console.log(`${first.objects.length} cubes in the first example; the page's timer never waited ` +
      `more than ${maxGap.toFixed(0)} ms; screenshot ${path.relative(ROOT, path.join(BUILD, 'web-test.png'))}`);
  } finally {
    await demo.close();
  }
});

// As a plain static server serves it (no cross-origin isolation, no shared memory): the
// single-threaded module, and the same cube as with threads.
test('without isolation the page runs one thread and finds the same', {skip: !HAS_MODEL && `no detector in ${WEB}`}, async () => {
  const threaded = await openDemo(WEB);
  let withThreads;
  try {
    withThreads = await detectionAfter(threaded.page, () => threaded.page.click('.examples button:first-child'));
  } finally {
    await threaded.close();
  }
  const demo = await openDemo(WEB, {isolated: false});
  try {
    const {page, errors} = demo;
    assert.equal(await page.evaluate(() => window.crossOriginIsolated), false);
    assert.match(await page.textContent('#status'), /Ready · WebAssembly, one thread/);
    const alone = await detectionAfter(page, () => page.click('.examples button:first-child'));
    assert.deepEqual(alone.objects.map((o) => [o.score, o.points]),
      withThreads.objects.map((o) => [o.score, o.points]));
    assert.ok(alone.objects.length >= 1);
    assert.deepEqual(errors, [], 'errors on the page');
  } finally {
    await demo.close();
  }
});
