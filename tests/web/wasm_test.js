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

// The demo's example scenes (make web renders the same seed) and a QVGA one.
const SCENES = [
  {seed: 8, n: 3, width: 480, height: 360},
  {seed: 21, n: 1, width: 320, height: 240},
];

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'partfit-wasm-'));
test.after(() => fs.rmSync(tmp, {recursive: true, force: true}));

function renderScenes() {
  const files = [];
  for (const s of SCENES) {
    const dir = path.join(tmp, `seed${s.seed}`);
    execFileSync(TOOL, ['synth', '--n', String(s.n), '--seed', String(s.seed), '--width', String(s.width),
      '--height', String(s.height), '--out', dir], {stdio: 'ignore'});
    for (let i = 0; i < s.n; i++) files.push(path.join(dir, `scene_0000${i}.png`));
  }
  return files;
}

let pfPromise;
const partfit = () => (pfPromise ||= createPartfit());

function statusOf(fn) {
  try {
    fn();
  } catch (err) {
    assert.ok(err instanceof PartfitError, `expected a PartfitError, got ${err}`);
    assert.match(err.message, /\S/);
    return err.status;
  }
  assert.fail('no error thrown');
}

test('detections match the native library on the example scenes', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const files = renderScenes();
  const native = execFileSync(TOOL, ['detect', '--model', MODEL, '--json', '--quiet', ...files], {encoding: 'utf8'})
    .trim().split('\n').map((line) => JSON.parse(line));
  assert.equal(native.length, files.length);
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  let objects = 0, worst = 0;
  try {
    for (let f = 0; f < files.length; f++) {
      const image = readPng(files[f]);
      const r = det.detect(image);
      const want = native[f].detections;
      assert.equal(r.objects.length, want.length, `${files[f]}: object count`);
      for (let i = 0; i < want.length; i++) {
        const got = r.objects[i];
        assert.equal(got.model, want[i].model);
        assert.equal(got.points.length, want[i].points.length);
        assert.deepEqual(got.observed, want[i].observed, `${files[f]} object ${i}: observed corners`);
        for (let j = 0; j < got.points.length; j++) {
          const d = Math.hypot(got.points[j][0] - want[i].points[j][0], got.points[j][1] - want[i].points[j][1]);
          worst = Math.max(worst, d);
          assert.ok(d <= 0.5, `${files[f]} object ${i} point ${j}: ${got.points[j]} vs ${want[i].points[j]}`);
        }
        assert.ok(Math.abs(got.score - want[i].score) <= 1e-3 * Math.max(1, Math.abs(want[i].score)),
          `${files[f]} object ${i}: score ${got.score} vs ${want[i].score}`);
        objects++;
      }
    }
  } finally {
    det.free();
  }
  assert.ok(objects > 0, 'the example scenes should hold some cubes');
  console.log(`${objects} objects in ${files.length} scenes as natively; largest point difference ${worst.toFixed(3)} px`);
});

test('memory stays flat over 100 detections', {skip: !fs.existsSync(MODEL) && `no ${MODEL}`}, async () => {
  const pf = await partfit();
  const det = pf.loadDetector(fs.readFileSync(MODEL));
  const scene = pf.synth({seed: 5, width: 160, height: 120});
  const opts = {heatmap: true, maxCandidates: 12};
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
  const lo = -0.5, hi = 1.5;
  const r = det.detect(scene, {heatmap: true, heatmapRange: [lo, hi]});
  const h = r.heatmap;
  assert.ok(h.scale > 0 && Math.abs(h.width - Math.round(320 * h.scale)) <= 1);
  assert.equal(h.values.length, h.width * h.height);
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
  assert.ok(transparent > 0, 'some pixels are not corners');
  assert.equal(det.detect(scene).heatmap, null, 'no heatmap unless asked for');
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
