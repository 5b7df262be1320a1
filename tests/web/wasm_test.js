/*
 * The WebAssembly build under Node: detections equal the native library's on the example scenes,
 * memory stays flat over 100 detections, the synthetic scenes' truth equals the native tool's,
 * and bad calls throw the core's status. Run by tests/web/run.sh (make test) with PARTFIT_BUILD
 * naming the build directory.
 */
'use strict';
const assert = require('node:assert/strict');
const {execFileSync} = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const test = require('node:test');
const {readPng} = require('./png.js');

const ROOT = path.resolve(__dirname, '../..');
const BUILD = path.resolve(ROOT, process.env.PARTFIT_BUILD || 'build');
const TOOL = process.env.PARTFIT_TOOL ? path.resolve(process.env.PARTFIT_TOOL) : path.join(BUILD, 'partfit');
const MODEL = path.resolve(ROOT, process.env.PARTFIT_MODEL || 'models/cube.pfd');
const {createPartfit, PartfitError} = require(path.join(BUILD, 'wasm/partfit.js'));

// The demo's example scenes (make web renders the same seed) with the page's K (the search's
// time grows steeply with K), and QVGA ones with other options, passed to the tool and to
// detect() alike. The second set turns the level tests off (rigidity, edge support), so that
// there are objects to compare whatever the detector's recall; the third the part types.
const SCENES = [
  {seed: 5, n: 3, width: 640, height: 480, cli: ['-K', '18'], js: {maxCandidates: 18}},
  {seed: 23, n: 1, width: 640, height: 480, cli: ['-K', '12', '--no-types'], js: {maxCandidates: 12, partTypes: 0}},
  {seed: 21, n: 2, width: 320, height: 240,
    cli: ['-K', '12', '--max-missing', '2', '--min-size', '0.3', '--min-rigidity', '0', '--min-edge-support', '0'],
    js: {maxCandidates: 12, maxMissing: 2, minSize: 0.3, minRigidity: 0, minEdgeSupport: 0}},
];

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'partfit-wasm-'));
test.after(() => fs.rmSync(tmp, {recursive: true, force: true}));

// Each scene set's files, with the options it is detected with.
function renderScenes() {
  return SCENES.map((s) => {
    const dir = path.join(tmp, `seed${s.seed}`);
    execFileSync(TOOL, ['synth', '--n', String(s.n), '--seed', String(s.seed), '--width', String(s.width),
      '--height', String(s.height), '--out', dir], {stdio: 'ignore'});
    const files = Array.from({length: s.n}, (_, i) => path.join(dir, `scene_0000${i}.png`));
    return {...s, files};
  });
}

let pfPromise;
const partfit = () => (pfPromise ||= createPartfit());

// The status of the PartfitError fn throws (of the module whose class is given).
function statusOf(fn, errorClass = PartfitError) {
  try {
    fn();
  } catch (err) {
    assert.ok(err instanceof errorClass, `expected a PartfitError, got ${err}`);
    assert.match(err.message, /\S/);
    return err.status;
  }
  assert.fail('no error thrown');
}

// The module's objects against the native tool's (same count, model, observed corners, points
// within 0.5 px, scores to 1e-3); gives the largest point difference.
function assertSameObjects(what, got, want) {
  let worst = 0;
  assert.equal(got.length, want.length, `${what}: object count`);
  for (let i = 0; i < want.length; i++) {
    assert.equal(got[i].model, want[i].model);
    assert.equal(got[i].points.length, want[i].points.length);
    assert.deepEqual(got[i].observed, want[i].observed, `${what} object ${i}: observed corners`);
    for (let j = 0; j < got[i].points.length; j++) {
      const d = Math.hypot(got[i].points[j][0] - want[i].points[j][0], got[i].points[j][1] - want[i].points[j][1]);
      worst = Math.max(worst, d);
      assert.ok(d <= 0.5, `${what} object ${i} point ${j}: ${got[i].points[j]} vs ${want[i].points[j]}`);
    }
    assert.ok(Math.abs(got[i].score - want[i].score) <= 1e-3 * Math.max(1, Math.abs(want[i].score)),
      `${what} object ${i}: score ${got[i].score} vs ${want[i].score}`);
  }
  return worst;
}

test('detections match the native library on the example scenes', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const sets = renderScenes();
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  let objects = 0, worst = 0;
  let scenes = 0;
  try {
    for (const set of sets) {
      const native = execFileSync(TOOL, ['detect', '--model', MODEL, '--json', '--quiet', ...set.cli, ...set.files],
        {encoding: 'utf8'}).trim().split('\n').map((line) => JSON.parse(line));
      assert.equal(native.length, set.files.length);
      set.files.forEach((file, f) => {
        const r = det.detect(readPng(file), set.js);
        worst = Math.max(worst, assertSameObjects(file, r.objects, native[f].detections));
        objects += r.objects.length;
        scenes++;
      });
    }
  } finally {
    det.free();
  }
  assert.ok(objects > 0, 'the example scenes should hold some cubes');
  console.log(`${objects} objects in ${scenes} scenes as natively; largest point difference ${worst.toFixed(3)} px`);
});

// A window, and a video's frames tracked (the last frame's best cube looked for near where it
// was): as the tool's --window and --track give them.
test('windows and tracking match the native tool', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const [set] = renderScenes().filter((s) => s.seed === 23);
  const file = set.files[0];
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  const native = (...args) => execFileSync(TOOL, ['detect', '--model', MODEL, '--json', '--quiet', ...args],
    {encoding: 'utf8'}).trim().split('\n').map((line) => JSON.parse(line).detections);
  try {
    const pixels = readPng(file);
    const first = det.detect(pixels);
    assert.ok(first.objects.length > 0, 'the demo scene holds a cube');
    assert.equal(first.tracked, false);
    assert.deepEqual(first.window, {x: 0, y: 0, width: 640, height: 480});
    // Followed as the tool's --track follows them: up to 4 of the frame's objects.
    const next = det.detect(pixels, {track: first.objects.slice(0, 4), heatmap: true});
    const [wantFirst, wantNext] = native('--track', file, file);
    assertSameObjects('first frame', first.objects, wantFirst);
    assertSameObjects('tracked frame', next.objects, wantNext);
    assert.equal(next.tracked, true);
    assert.equal(next.look, 'tracked');
    assert.equal(next.levels, 1);
    const w = next.window;
    assert.ok(w.width < 640 && w.height < 480 && w.x + w.width <= 640 && w.y + w.height <= 480);
    // The heatmap holds the window's cells: its first at the window's corner (within a cell).
    const {scale: s, step: k, x0, y0} = next.heatmap;
    for (const [first, at] of [[x0, w.x], [y0, w.y]]) {
      const centre = (k * first + 0.5) / s - 0.5;
      assert.ok(centre >= at - 0.5 && centre < at + k / s, `heatmap cell ${first} at ${centre} for ${at}`);
    }
    for (const [x, y] of first.objects[0].points.filter(([x, y]) => x >= 0 && y >= 0 && x < 640 && y < 480)) {
      assert.ok(x >= w.x && x < w.x + w.width && y >= w.y && y < w.y + w.height, `${x}, ${y} in the window`);
    }
    // The cube looked for 70 px from where it is (beyond the margin, 0.12 x 480 = 58 px): the
    // look near there finds nothing, the second, twice as far, finds it.
    const far = {...first.objects[0], points: first.objects[0].points.map(([x, y]) => [x + 70, y])};
    const again = det.detect(pixels, {track: far});
    assert.equal(again.look, 'retried');
    assert.ok(again.objects.length > 0, 'the second look lost the cube');
    const gap = Math.max(...again.objects[0].points.map(([x, y]) =>
      Math.min(...first.objects[0].points.map(([u, v]) => Math.hypot(x - u, y - v)))));
    assert.ok(gap < 3, `the cube found again ${gap.toFixed(2)} px away`);
    // An array of objects is followed as a set, each looked for near where it was: here the
    // frame's own objects, each found again (none twice), best first.
    const all = det.detect(pixels, {track: first.objects});
    assert.equal(all.look, 'tracked');
    assert.ok(all.objects.length >= 1 && all.objects.length <= first.objects.length);
    for (const o of all.objects) {
      const off = Math.min(...first.objects.map((f) => Math.max(...o.points.map(([x, y], j) =>
        Math.hypot(x - f.points[j][0], y - f.points[j][1])))));
      assert.ok(off < 3, `a followed object ${off.toFixed(2)} px from the frame's`);
    }
    for (let i = 1; i < all.objects.length; i++) assert.ok(all.objects[i - 1].score >= all.objects[i].score);
    assert.equal(statusOf(() => det.detect(pixels, {track: new Array(9).fill(first.objects[0])})), 2);
    assert.equal(statusOf(() => det.detect(pixels, {track: [first.objects[0], {points: [], levelSize: 80}]})), 2);
    // One pyramid level at a time (a whole look spread over frames), as the tool's --level.
    assert.equal(first.pyramidLevels, 3);
    const byLevel = [1, 2, 3, 4].map((level) => det.detect(pixels, {level}));
    byLevel.forEach((r, i) => {
      assert.equal(r.pyramidLevels, 3);
      assert.equal(r.levels, i < 3 ? 1 : 0);
      assertSameObjects(`level ${i + 1}`, r.objects, native('--level', String(i + 1), file)[0]);
    });
    assert.deepEqual(byLevel.flatMap((r) => r.candidates), first.candidates);
    assert.equal(statusOf(() => det.detect(pixels, {level: -1})), 2);
    // A refresh (a whole look in the same call) gives the whole frame's objects; of one level
    // that does not find the cube (spread), the cube is looked for beside it and kept.
    const refreshed = det.detect(pixels, {track: first.objects[0], refresh: true});
    assert.equal(refreshed.look, 'whole');
    assertSameObjects('refresh', refreshed.objects, native(file)[0]);
    assert.equal(byLevel[0].objects.length, 0, 'the first level finds nothing in this scene');
    const oneLevel = det.detect(pixels, {track: first.objects[0], refresh: true, level: 1});
    assert.equal(oneLevel.look, 'tracked');
    assert.equal(oneLevel.pyramidLevels, 3);
    assert.ok(oneLevel.objects.some((o) => Math.max(...o.points.map(([x, y], j) =>
      Math.hypot(x - first.objects[0].points[j][0], y - first.objects[0].points[j][1]))) < 3), 'the cube lost');
    const inWindow = det.detect(pixels, {window: {x: 300, y: 0, width: 340, height: 240}});
    assertSameObjects('window', inWindow.objects, native('--window', '300,0,340,240', file)[0]);
    assert.ok(inWindow.objects.length > 0);
    assert.equal(statusOf(() => det.detect(pixels, {window: {x: 300, y: 0, width: 341, height: 240}})), 2);
    assert.equal(statusOf(() => det.detect(pixels, {track: {points: [[1e9, 0]], levelSize: 80}})), 2);
    assert.equal(statusOf(() => det.detect(pixels, {track: first.objects[0], trackMargin: -1})), 2);
    console.log(`tracked: ${next.objects.length} object(s) in a ${w.width} x ${w.height} window, ` +
      `${next.timings.total.toFixed(0)} ms against ${first.timings.total.toFixed(0)} ms for the frame`);
  } finally {
    det.free();
  }
});

// Candidates carry the part types of the bundle's type SVM, unless the option turns them off.
test('candidates are typed unless partTypes is 0', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  try {
    const scene = pf.synth({seed: 23});
    const typed = det.detect(scene), any = det.detect(scene, {partTypes: 0});
    assert.equal(any.candidates.length, typed.candidates.length);
    assert.ok(any.candidates.every((c) => c.type === -1));
    assert.ok(typed.candidates.every((c) => [-1, 0, 1, 2].includes(c.type)));
    const n = typed.candidates.filter((c) => c.type >= 0).length;
    assert.ok(n > typed.candidates.length / 2, `${n} of ${typed.candidates.length} typed`);
    typed.candidates.forEach((c, i) => assert.ok(c.x === any.candidates[i].x && c.y === any.candidates[i].y));
  } finally {
    det.free();
  }
});

// The threaded build (partfit-mt.js, WebAssembly threads: Node, or a page served cross-origin
// isolated) gives what the single-threaded one gives, on any number of threads.
test('the threaded module detects the same on any number of threads', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const threaded = require(path.join(BUILD, 'wasm/partfit-mt.js'));
  const createThreaded = threaded.createPartfit;
  const mt = await createThreaded();
  const st = await partfit();
  assert.equal(st.maxThreads, 1);
  assert.ok(mt.maxThreads >= 2, `the threaded module has ${mt.maxThreads} threads`);
  const bytes = fs.readFileSync(MODEL);
  const dm = mt.loadDetector(bytes), ds = st.loadDetector(bytes);
  const same = (r) => ({objects: r.objects, candidates: r.candidates});
  let objects = 0;
  try {
    // The demo's scene (partfit synth --seed 23) and two more, with the page's K.
    for (const seed of [23 * 2 ** 32, 5 * 2 ** 32, 700]) {
      const scene = st.synth({seed, width: 640, height: 480});
      const alone = ds.detect(scene, {maxCandidates: 12});
      for (const threads of [1, 2, mt.maxThreads, 64]) {
        assert.deepEqual(same(dm.detect(scene, {maxCandidates: 12, threads})), same(alone), `seed ${seed}, ${threads} threads`);
      }
      // More threads asked of the single-threaded module: the same too.
      assert.deepEqual(same(ds.detect(scene, {maxCandidates: 12, threads: 4})), same(alone));
      objects += alone.objects.length;
    }
    assert.ok(objects > 0, 'the scenes should hold some cubes');
    const small = st.synth({seed: 5, width: 160, height: 120});
    for (const threads of [0, 65, 1.5, -1]) {
      assert.equal(statusOf(() => dm.detect(small, {threads}), threaded.PartfitError), 2, `threads ${threads}`); // PF_ERR_ARG
    }
    // Memory stays flat on threads as well.
    const opts = {heatmap: true, maxCandidates: 8, maxMissing: 1, minSize: 0.45, threads: mt.maxThreads};
    dm.detect(small, opts);
    const inUse = mt.heapInUse();
    for (let i = 0; i < 20; i++) {
      dm.detect(small, opts);
      assert.equal(mt.heapInUse(), inUse, `malloc'd bytes after threaded detection ${i + 1}`);
    }
  } finally {
    dm.free();
    ds.free();
    mt.terminate(); // else its workers keep the test's process alive
  }
  console.log(`${objects} objects on 1 to ${mt.maxThreads} threads as on one`);
});

// A fresh threaded module's first detection of a large picture grows its memory on the level
// threads; what JS then reads of it (objects, heatmap) is what the single-threaded module gives.
test('memory grown on threads is read whole', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const threaded = require(path.join(BUILD, 'wasm/partfit-mt.js'));
  const mt = await threaded.createPartfit();
  const st = await partfit();
  const bytes = fs.readFileSync(MODEL);
  const dm = mt.loadDetector(bytes), ds = st.loadDetector(bytes);
  try {
    const scene = st.synth({seed: 31, width: 1280, height: 960});
    const before = mt.memoryBytes();
    const opts = {heatmap: true, maxCandidates: 8, threads: mt.maxThreads};
    const got = dm.detect(scene, opts), want = ds.detect(scene, opts);
    assert.ok(mt.memoryBytes() > before, 'the detection should have grown the memory');
    assert.deepEqual(got.objects, want.objects);
    assert.deepEqual(got.candidates, want.candidates);
    assert.equal(got.heatmap.values.length, want.heatmap.values.length);
    assert.deepEqual(got.heatmap.values, want.heatmap.values);
    assert.deepEqual(got.heatmap.rgba, want.heatmap.rgba);
  } finally {
    dm.free();
    ds.free();
    mt.terminate();
  }
});

test('det.info gives the threshold detection uses by default', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  try {
    // The shipped bundle names its own (make bundle), so a page can start from it.
    assert.equal(det.info.thresholdFromBundle, true);
    assert.ok(Number.isFinite(det.info.threshold) && det.info.threshold > 0);
    const scene = pf.synth({seed: 21, width: 320, height: 240});
    const opts = {maxCandidates: 12, maxMissing: 2, minSize: 0.3, minRigidity: 0, minEdgeSupport: 0};
    const byDefault = det.detect(scene, opts);
    const named = det.detect(scene, {...opts, threshold: det.info.threshold});
    const below = det.detect(scene, {...opts, threshold: det.info.threshold - 10});
    assert.deepEqual(named.objects.map((o) => o.score), byDefault.objects.map((o) => o.score));
    assert.ok(below.objects.length >= byDefault.objects.length);
  } finally {
    det.free();
  }
});

test('memory stays flat over 100 detections', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  const scene = pf.synth({seed: 5, width: 160, height: 120});
  const opts = {heatmap: true, maxCandidates: 8, maxMissing: 1, minSize: 0.45}; // quick: memory is the point
  det.detect(scene, opts); // the first call may grow memory once
  const memory = pf.memoryBytes(), inUse = pf.heapInUse();
  for (let i = 0; i < 100; i++) {
    const r = det.detect(scene, opts);
    assert.ok(r.heatmap && r.heatmap.rgba.length === 4 * r.heatmap.width * r.heatmap.height);
    assert.equal(pf.heapInUse(), inUse, `malloc'd bytes after detection ${i + 1}`);
  }
  assert.equal(pf.memoryBytes(), memory, 'the module memory grew');
  det.free();
  assert.ok(pf.heapInUse() < inUse, 'freeing the detector returns its memory');
});

test('the heatmap comes as margins and as RGBA bytes for an ImageData', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  const scene = pf.synth({seed: 9, width: 320, height: 240});
  const lo = -0.5, hi = 1;
  const r = det.detect(scene, {heatmap: true, heatmapRange: [lo, hi], maxCandidates: 8, maxMissing: 1});
  const h = r.heatmap;
  // The heatmap samples its level (the image scaled by h.scale) every h.step pixels.
  assert.ok(h.scale > 0 && h.step >= 1);
  assert.ok(Math.abs(h.width - Math.ceil((320 * h.scale) / h.step)) <= 1, `heatmap width ${h.width}`);
  assert.ok(Math.abs(h.height - Math.ceil((240 * h.scale) / h.step)) <= 1, `heatmap height ${h.height}`);
  assert.equal(h.values.length, h.width * h.height);
  assert.equal(h.rgba.length, 4 * h.width * h.height);
  let transparent = 0, opaque = 0;
  for (let i = 0; i < h.values.length; i++) {
    const a = h.rgba[4 * i + 3];
    if (h.values[i] <= lo) {
      assert.equal(a, 0, `pixel ${i}: margin ${h.values[i]} below the range should be transparent`);
      transparent++;
    } else if (h.values[i] >= hi) {
      assert.equal(a, 255);
      opaque++;
    }
  }
  // Stronger margins are never fainter.
  const order = [...h.values.keys()].sort((a, b) => h.values[a] - h.values[b]);
  for (let i = 1; i < order.length; i++) {
    assert.ok(h.rgba[4 * order[i] + 3] >= h.rgba[4 * order[i - 1] + 3], 'alpha rises with the margin');
  }
  assert.ok(transparent > 0, 'some pixels are not corners');
  assert.equal(det.detect(scene, {maxCandidates: 8, maxMissing: 1}).heatmap, null, 'no heatmap unless asked for');
  det.free();
  console.log(`heatmap ${h.width}x${h.height}: ${transparent} transparent, ${opaque} opaque pixels`);
});

test('synthetic scenes: the same truth as the native tool', async () => {
  const pf = await partfit();
  const dir = path.join(tmp, 'truth');
  execFileSync(TOOL, ['synth', '--n', '4', '--seed', '3', '--width', '200', '--height', '150', '--out', dir], {stdio: 'ignore'});
  const xml = fs.readFileSync(path.join(dir, 'annotations.xml'), 'utf8');
  const images = xml.split('<image ').slice(1);
  assert.equal(images.length, 4);
  let corners = 0;
  images.forEach((text, i) => {
    // Scene i of --seed S is pf_synth_render's seed S * 2^32 + i.
    const scene = pf.synth({seed: 3 * 2 ** 32 + i, width: 200, height: 150});
    assert.equal(scene.data.length, 200 * 150 * 4);
    const boxes = text.split('<box ').slice(1);
    assert.equal(boxes.length, scene.objects.length, `scene ${i}: objects`);
    boxes.forEach((box, k) => {
      const parts = new Map([...box.matchAll(/<part name='(\d+)' x='([^']+)' y='([^']+)'\/>/g)]
        .map((m) => [Number(m[1]), [Number(m[2]), Number(m[3])]]));
      const o = scene.objects[k];
      for (let j = 0; j < 7; j++) {
        assert.equal(parts.has(j), o.visible[j], `scene ${i} object ${k} corner ${j}: visibility`);
        if (parts.has(j)) {
          assert.deepEqual(parts.get(j), o.corners[j], `scene ${i} object ${k} corner ${j}`);
          corners++;
        }
      }
    });
  });
  assert.ok(corners > 10);
  let alpha = true;
  const s = pf.synth({seed: 1, width: 64, height: 48, effects: ['textures']});
  for (let i = 3; i < s.data.length; i += 4) alpha &&= s.data[i] === 255;
  assert.ok(alpha, 'RGBA with alpha 255');
});

test('bad input gives the core\'s status', async () => {
  const pf = await partfit();
  assert.equal(statusOf(() => pf.loadDetector('partfit-detector 1\nfeatures 51\n')), 6); // PF_ERR_PARSE
  assert.equal(statusOf(() => pf.loadDetector(new Uint8Array(0))), statusOf(() => pf.loadDetector('')));
  assert.equal(statusOf(() => pf.synth({seed: 1, width: 8, height: 8})), 3); // PF_ERR_SIZE: < 16
  assert.equal(statusOf(() => pf.synth({seed: -1, width: 64, height: 64})), 2);
  assert.equal(statusOf(() => pf.synth({seed: 1.5, width: 64, height: 64})), 2);
  assert.throws(() => pf.synth({effects: ['sparkles']}), PartfitError);
  assert.match(pf.statusText(9), /degenerate|collinear|few/i);
  if (!fs.existsSync(MODEL)) return;
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  const image = {data: new Uint8ClampedArray(64 * 64 * 4), width: 64, height: 64};
  assert.equal(statusOf(() => det.detect({...image, data: new Uint8ClampedArray(10)})), 3); // PF_ERR_SIZE
  assert.equal(statusOf(() => det.detect({...image, width: 0})), 3);
  assert.equal(statusOf(() => det.detect(image, {maxCandidates: 0})), 2);
  assert.equal(statusOf(() => det.detect(image, {maxCandidates: 2.5})), 2);
  assert.equal(statusOf(() => det.detect(image, {extraCandidates: -1})), 2);
  assert.equal(statusOf(() => det.detect(image, {refineRadius: 0.5})), 2);
  assert.equal(statusOf(() => det.detect(image, {searchRigidity: 2})), 2);
  assert.equal(statusOf(() => det.detect(image, {seedMembers: 5})), 2);
  assert.equal(statusOf(() => det.detect(image, {maxSearchFits: -1})), 2);
  assert.equal(statusOf(() => det.detect(image, {maxMissing: 99})), 2);
  assert.equal(statusOf(() => det.detect(image, {minSize: -1})), 2);
  assert.equal(det.detect(image, {threshold: NaN}).objects.length, 0, 'a blank picture holds no cube');
  const inUse = pf.heapInUse();
  statusOf(() => det.detect(image, {levelRatio: 1}));
  assert.equal(pf.heapInUse(), inUse, 'a failed call leaks nothing');
  det.free();
  det.free(); // twice is harmless
  assert.equal(statusOf(() => det.detect(image)), 1); // PF_ERR_NULL: freed
});
