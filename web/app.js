/*
 * The demo page: pictures in (examples, files, drops, the webcam, random scenes from pf_synth),
 * detection in worker.js, and the picture drawn back with the heatmap, the candidate corners
 * and each cube's wireframe and score. window.partfitDemo is what the browser test and the
 * benchmark drive.
 */
'use strict';

(() => {
  const EXAMPLES = [
    {url: 'examples/scene_00000.png', label: 'synthetic scene 1'},
    {url: 'examples/scene_00001.png', label: 'synthetic scene 2'},
    {url: 'examples/scene_00002.png', label: 'synthetic scene 3'},
    {url: 'examples/blox.jpg', label: 'blox.jpg (OpenCV’s sample)'},
  ];
  // Larger pictures are scaled down first: detection time grows with the pixels.
  const MAX_SIDE = 960;
  // The library's default K (candidates a level that may seed a cube; 20 weaker ones a level
  // may complete one): the exact search's time grows with about K^4, and the bundle's part
  // types keep it to a fraction of a second.
  const PAGE_K = 18;
  // "Large cubes": the library's levels stop at cubes of about 0.7 of the shorter side
  // (max_size 0.5625); this adds the level for 0.9.
  const LARGE_CUBES = 0.9;
  const WEBCAM_WIDTH = 320;
  // "Follow the cube": frames tracked between two looks at the whole frame (for other cubes).
  const TRACK_REFRESH = 15;
  // The wireframe: the outline 1..6 and the front vertex 0 joined to 1, 3 and 5.
  const CUBE_EDGES = [[1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 1], [0, 1], [0, 3], [0, 5]];
  const COLOURS = {best: '#4fd18b', other: '#ffc83d', observed: '#ff5a4e', ring: '#54d6ff', truth: '#ffffff'};
  // Candidate rings by part type: front vertex, joined outline corner, far outline corner.
  const TYPE_COLOURS = ['#ff7ad9', '#ffe14d', '#7dff8a'];

  const $ = (id) => document.getElementById(id);
  const canvas = $('view');
  const ctx = canvas.getContext('2d');
  const controls = {
    threshold: $('threshold'), k: $('k'), missing: $('missing'), threads: $('threads'), types: $('types'),
    large: $('large'), slots: $('slots'), track: $('track'), spread: $('spread'),
    showHeat: $('show-heat'), opacity: $('opacity'), showCand: $('show-cand'), showTruth: $('show-truth'),
  };

  const state = {
    info: null,          // the detector's description from the worker
    source: null,        // {image: ImageData, label, truth}
    result: null,        // the last detection of source
    heat: null,          // the result's heatmap as a canvas
    webcam: null,        // {stream, fps} while the webcam runs
    detections: 0,
  };

  // ---- the workers --------------------------------------------------------------------------

  // A worker and its requests: request(msg) posts msg with an id and resolves with the reply.
  // name 'frames' makes a worker of the frame pool below (one thread, see worker.js).
  function startWorker(name, onReadyMessage) {
    const w = new Worker('worker.js', name ? {name} : {});
    const pending = new Map();
    let nextId = 1;
    w.onmessage = (ev) => {
      const msg = ev.data;
      if (msg.type === 'ready') {
        onReadyMessage(msg);
        return;
      }
      const p = pending.get(msg.id);
      if (!p) return;
      pending.delete(msg.id);
      if (msg.error) p.reject(new Error(msg.error));
      else p.resolve(msg);
    };
    // A worker that fails answers nothing more: what it was asked fails with it.
    w.addEventListener('error', (ev) => {
      for (const p of pending.values()) p.reject(new Error(`the worker failed: ${ev.message}`));
      pending.clear();
    });
    const request = (msg, transfer = []) => new Promise((resolve, reject) => {
      const id = nextId++;
      pending.set(id, {resolve, reject});
      w.postMessage({...msg, id}, transfer);
    });
    return {worker: w, request};
  }

  let resolveReady, rejectReady;
  const ready = new Promise((res, rej) => { resolveReady = res; rejectReady = rej; });
  const main = startWorker(null, onReady);
  main.worker.onerror = (ev) => {
    setStatus(`The worker failed: ${ev.message}`, 'error');
    rejectReady(new Error(ev.message));
  };
  const request = main.request;

  // The webcam's frames do not depend on each other, so it keeps several in flight (the
  // "frames at once" control; by default one a core, up to 4), each on one thread in a worker
  // of its own: every core stays busy, where a frame's levels on threads leave cores idle while
  // its longest level finishes. More frames a second; each comes back as late as one thread
  // makes it. The pool is the main worker and up to 3 more, made when first needed.
  const FRAME_SLOTS = Math.max(1, Math.min(navigator.hardwareConcurrency || 1, 4));
  const framePool = [ready.then(() => main)]; // promises of members, made as first needed

  function framePoolReady(n) {
    for (let i = 1; i < n; i++) {
      if (!framePool[i]) framePool[i] = startFrameWorker(i);
    }
    return Promise.all(framePool.slice(0, n));
  }

  // Member i of the pool; one that fails is dropped, to be made again when next needed.
  function startFrameWorker(i) {
    return new Promise((resolve, reject) => {
      let member = null;
      const fail = (why) => {
        member.worker.terminate();
        framePool[i] = null;
        reject(new Error(`frame worker: ${why}`));
      };
      member = startWorker('frames', (msg) => {
        if (msg.fatal || !msg.detector) fail(msg.fatal || msg.detectorError);
        else resolve(member);
      });
      member.worker.addEventListener('error', (ev) => fail(ev.message));
    });
  }

  function onReady(msg) {
    if (msg.fatal) {
      setStatus(`WebAssembly failed to load: ${msg.fatal}`, 'error');
      rejectReady(new Error(msg.fatal));
      return;
    }
    $('version').textContent = msg.version;
    state.info = msg.detector;
    if (msg.detector) {
      const m = msg.detector.models[0];
      const threads = msg.threads > 1 ? `${msg.threads} threads` : 'one thread';
      setStatus(`Ready · WebAssembly, ${threads} · detector “${m.name}” (${m.points} corners, ${m.dim}D model)`, 'ok');
      controls.missing.max = String(Math.max(0, m.points - m.dim - 1));
      controls.threads.max = String(msg.threads || 1);
      resetControls();
    } else {
      setStatus(`No detector: ${msg.detectorError}. Random scenes still work.`, 'warn');
    }
    document.body.dataset.state = 'ready';
    resolveReady(msg);
  }

  function setStatus(text, kind) {
    const el = $('status');
    el.textContent = text;
    el.className = `status ${kind || ''}`;
  }

  // ---- controls -----------------------------------------------------------------------------

  function resetControls() {
    controls.threshold.value = state.info ? String(state.info.threshold) : '0';
    controls.k.value = String(PAGE_K);
    controls.missing.value = controls.missing.max;
    controls.threads.value = controls.threads.max;
    controls.slots.value = String(FRAME_SLOTS);
    controls.types.checked = true;
    controls.large.checked = false;
    controls.track.checked = true;
    controls.spread.checked = true;
    showValues();
  }

  function showValues() {
    $('threshold-out').textContent = Number(controls.threshold.value).toFixed(1);
    $('k-out').textContent = controls.k.value;
    $('missing-out').textContent = controls.missing.value;
    $('threads-out').textContent = controls.threads.value;
    $('slots-out').textContent = controls.slots.value;
    $('opacity-out').textContent = `${Math.round(controls.opacity.value * 100)}%`;
  }

  function detectOptions() {
    return {
      threshold: Number(controls.threshold.value),
      maxCandidates: Number(controls.k.value),
      maxMissing: Number(controls.missing.value),
      threads: Number(controls.threads.value),
      partTypes: controls.types.checked ? 1 : 0,
      ...(controls.large.checked ? {maxSize: LARGE_CUBES} : {}),
      heatmap: true,
    };
  }

  controls.slots.addEventListener('input', showValues);
  for (const el of [controls.threshold, controls.k, controls.missing, controls.threads, controls.types,
    controls.large]) {
    el.addEventListener('input', showValues);
    el.addEventListener('change', () => { if (!state.webcam) detectSource(); });
  }
  for (const el of [controls.opacity, controls.showHeat, controls.showCand, controls.showTruth]) {
    el.addEventListener('input', () => { showValues(); draw(); });
  }
  $('reset').addEventListener('click', () => { resetControls(); if (!state.webcam) detectSource(); });

  // ---- pictures in --------------------------------------------------------------------------

  // ImageData of a drawable (image, bitmap, video frame), scaled so its longer side <= maxSide.
  function pixelsOf(drawable, width, height, maxSide = MAX_SIDE) {
    const s = Math.min(1, maxSide / Math.max(width, height));
    const w = Math.max(1, Math.round(width * s)), h = Math.max(1, Math.round(height * s));
    const c = new OffscreenCanvas(w, h);
    const g = c.getContext('2d', {willReadFrequently: true});
    g.drawImage(drawable, 0, 0, w, h);
    return {image: g.getImageData(0, 0, w, h), scaled: s < 1};
  }

  async function loadUrl(url, label) {
    const res = await fetch(url);
    if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
    return loadBlob(await res.blob(), label);
  }

  async function loadBlob(blob, label) {
    stopWebcam();
    let bitmap;
    try {
      bitmap = await createImageBitmap(blob);
    } catch {
      throw new Error(`${label}: not an image this browser can read`);
    }
    const {image, scaled} = pixelsOf(bitmap, bitmap.width, bitmap.height);
    const note = scaled ? ` (scaled from ${bitmap.width}×${bitmap.height})` : '';
    bitmap.close();
    setSource({image, label: label + note, truth: null});
    return detectSource();
  }

  function setSource(source) {
    state.source = source;
    state.result = null;
    state.heat = null;
    for (const b of document.querySelectorAll('.examples button')) b.classList.remove('active');
    draw();
  }

  function reportError(err) {
    $('caption').textContent = `Error: ${err.message}`;
    $('busy').hidden = true;
  }

  function buildExamples() {
    const box = $('examples');
    for (const ex of EXAMPLES) {
      const b = document.createElement('button');
      b.type = 'button';
      b.title = ex.label;
      b.setAttribute('aria-label', `example: ${ex.label}`);
      const img = document.createElement('img');
      img.src = ex.url;
      img.alt = '';
      img.onerror = () => b.remove(); // e.g. blox.jpg when OpenCV's samples were not installed
      b.append(img);
      b.addEventListener('click', () => {
        loadUrl(ex.url, ex.label).catch(reportError);
        b.classList.add('active');
      });
      box.append(b);
    }
  }

  $('file').addEventListener('change', (ev) => {
    const f = ev.target.files[0];
    if (f) loadBlob(f, f.name).catch(reportError);
    ev.target.value = '';
  });

  const drop = $('drop');
  document.addEventListener('dragover', (ev) => { ev.preventDefault(); drop.classList.add('dragging'); });
  document.addEventListener('dragleave', (ev) => { if (!ev.relatedTarget) drop.classList.remove('dragging'); });
  document.addEventListener('drop', (ev) => {
    ev.preventDefault();
    drop.classList.remove('dragging');
    const f = [...ev.dataTransfer.files].find((file) => file.type.startsWith('image/')) || ev.dataTransfer.files[0];
    if (f) loadBlob(f, f.name).catch(reportError);
  });

  async function randomScene(seed = Math.floor(Math.random() * 2 ** 32)) {
    stopWebcam();
    $('busy').hidden = false;
    const {scene} = await request({type: 'synth', seed, width: 640, height: 480});
    const image = new ImageData(scene.data, scene.width, scene.height);
    const cubes = scene.objects.filter((o) => o.isCube).length;
    const what = scene.kind === 'cube' ? `${cubes} box${cubes === 1 ? '' : 'es'}` : scene.kind;
    setSource({image, label: `random scene, seed ${seed} (${what}; rendered by pf_synth in ${scene.ms.toFixed(0)} ms)`,
      truth: scene.objects});
    return detectSource();
  }
  $('random').addEventListener('click', () => randomScene().catch(reportError));

  // ---- detection ----------------------------------------------------------------------------

  // One detection at a time; a request made meanwhile replaces any waiting one.
  let running = null, again = false;

  async function detectSource() {
    if (!state.source || !state.info) {
      $('busy').hidden = true;
      if (state.source) $('caption').textContent = `${state.source.label}: no detector loaded, so no detection.`;
      return null;
    }
    if (running) {
      again = true;
      return running;
    }
    $('busy').hidden = false;
    document.body.dataset.state = 'busy';
    running = (async () => {
      try {
        do {
          again = false;
          const src = state.source;
          const copy = new Uint8ClampedArray(src.image.data);
          const t0 = performance.now();
          const {result} = await request({type: 'detect', image: {data: copy, width: src.image.width,
            height: src.image.height}, opts: detectOptions()}, [copy.buffer]);
          result.timings.roundTrip = performance.now() - t0;
          if (src === state.source) showResult(result);
        } while (again);
      } finally {
        running = null;
        $('busy').hidden = true;
        document.body.dataset.state = 'done';
      }
      return state.result;
    })();
    return running;
  }

  function showResult(result) {
    state.result = result;
    state.detections++;
    state.heat = null;
    if (result.heatmap) {
      const h = result.heatmap;
      const c = new OffscreenCanvas(h.width, h.height);
      c.getContext('2d').putImageData(new ImageData(h.rgba, h.width, h.height), 0, 0);
      state.heat = c;
    }
    draw();
    listObjects(result);
    showTimings(result.timings, result.threads || 1);
    const n = result.objects.length;
    $('caption').innerHTML = '';
    const strong = document.createElement('strong');
    strong.textContent = n === 0 ? 'No cube' : `${n} cube${n === 1 ? '' : 's'}`;
    const where = result.tracked ? `, followed in a ${result.window.width}×${result.window.height} window` : '';
    $('caption').append(strong, ` in ${state.source.label}: ${result.width}×${result.height}${where}, ` +
      `${result.candidates.length} candidate corners on ${result.levels} pyramid level${result.levels === 1 ? '' : 's'}` +
      (!result.tracked && result.levels < result.pyramidLevels ? ` of ${result.pyramidLevels}.` : '.'));
  }

  // ---- drawing ------------------------------------------------------------------------------

  function draw() {
    const src = state.source;
    if (!src) return;
    const {width, height} = src.image;
    if (canvas.width !== width || canvas.height !== height) {
      canvas.width = width;
      canvas.height = height;
    }
    ctx.putImageData(src.image, 0, 0);
    // Image pixels a screen pixel: lines and labels keep their size on screen however the
    // picture is scaled to fit.
    const shown = canvas.getBoundingClientRect().width;
    const unit = Math.min(8, Math.max(0.25, shown > 0 ? width / shown : 1));
    const r = state.result;
    let cubes = 0;
    if (r && state.heat && controls.showHeat.checked) {
      ctx.save();
      ctx.globalAlpha = Number(controls.opacity.value);
      ctx.imageSmoothingEnabled = true;
      // Heatmap pixel i holds the margin at image pixel (k (i + x0) + 0.5) / s - 0.5, the centre
      // of a cell k / s image pixels wide (canvas coordinates are image coordinates + 0.5); x0,
      // y0 are 0 but for a window's heatmap, which holds its cells only.
      const {scale: s, step: k, x0, y0} = r.heatmap;
      const edge = (first) => (k * first + 0.5 - k / 2) / s;
      ctx.drawImage(state.heat, edge(x0), edge(y0), (r.heatmap.width * k) / s, (r.heatmap.height * k) / s);
      ctx.restore();
    }
    if (r && r.tracked) {
      ctx.save();
      ctx.lineWidth = 1.5 * unit;
      ctx.strokeStyle = COLOURS.ring;
      ctx.setLineDash([5 * unit, 4 * unit]);
      ctx.strokeRect(r.window.x, r.window.y, r.window.width, r.window.height);
      ctx.restore();
    }
    if (src.truth && controls.showTruth.checked) {
      for (const o of src.truth) drawWireframe(o.corners, COLOURS.truth, 1.5 * unit, [6 * unit, 5 * unit]);
    }
    if (r && controls.showCand.checked) {
      ctx.lineWidth = 1.5 * unit;
      for (const c of r.candidates) {
        ctx.strokeStyle = c.type >= 0 && c.type < TYPE_COLOURS.length ? TYPE_COLOURS[c.type] : COLOURS.ring;
        ctx.beginPath();
        ctx.arc(c.x + 0.5, c.y + 0.5, 5 * unit, 0, 2 * Math.PI);
        ctx.stroke();
      }
    }
    if (r) {
      r.objects.forEach((o, i) => {
        const colour = i === 0 ? COLOURS.best : COLOURS.other;
        if (o.points.length === 7) {
          drawWireframe(o.points, colour, 3.5 * unit);
          cubes++;
        }
        for (let j = 0; j < o.points.length; j++) {
          const [x, y] = o.points[j];
          ctx.beginPath();
          ctx.arc(x + 0.5, y + 0.5, 4.5 * unit, 0, 2 * Math.PI);
          if (o.observed[j]) {
            ctx.fillStyle = COLOURS.observed;
            ctx.fill();
          } else {
            ctx.lineWidth = 2 * unit;
            ctx.strokeStyle = '#ffffff';
            ctx.stroke();
          }
        }
        label(o, i, colour, unit);
      });
    }
    canvas.dataset.cubes = String(cubes);
  }

  function drawWireframe(points, colour, width, dash = []) {
    ctx.save();
    ctx.lineWidth = width;
    ctx.strokeStyle = colour;
    ctx.lineJoin = 'round';
    ctx.setLineDash(dash);
    ctx.shadowColor = 'rgba(0, 0, 0, 0.6)';
    ctx.shadowBlur = dash.length ? 0 : 3;
    ctx.beginPath();
    for (const [a, b] of CUBE_EDGES) {
      ctx.moveTo(points[a][0] + 0.5, points[a][1] + 0.5);
      ctx.lineTo(points[b][0] + 0.5, points[b][1] + 0.5);
    }
    ctx.stroke();
    ctx.restore();
  }

  function label(o, i, colour, unit) {
    const xs = o.points.map((p) => p[0]), ys = o.points.map((p) => p[1]);
    const text = `#${i + 1} ${o.model} ${o.score.toFixed(1)}`;
    ctx.save();
    ctx.font = `600 ${(14 * unit).toFixed(1)}px system-ui, sans-serif`;
    const w = ctx.measureText(text).width + 10 * unit, h = 22 * unit;
    const x = Math.min(Math.max(0, Math.min(...xs)), canvas.width - w);
    const y = Math.min(Math.max(0, Math.min(...ys) - h - 4 * unit), canvas.height - h);
    ctx.fillStyle = 'rgba(18, 21, 27, 0.8)';
    ctx.fillRect(x, y, w, h);
    ctx.fillStyle = colour;
    ctx.textBaseline = 'middle';
    ctx.fillText(text, x + 5 * unit, y + h / 2);
    ctx.restore();
  }

  function listObjects(r) {
    const list = $('objects');
    list.innerHTML = '';
    if (r.objects.length === 0) {
      const li = document.createElement('li');
      li.className = 'muted';
      li.textContent = 'No cube above the threshold. Try a lower one, or more candidates.';
      list.append(li);
      return;
    }
    for (const o of r.objects) {
      const li = document.createElement('li');
      const seen = o.observed.filter(Boolean).length;
      li.innerHTML = `<span class="score"></span> <span class="name"></span><div class="detail"></div>`;
      li.querySelector('.score').textContent = o.score.toFixed(2);
      li.querySelector('.name').textContent = o.model;
      li.querySelector('.detail').textContent = `corners ${o.confidence.toFixed(2)} + shape ${o.shapeScore.toFixed(2)} · ` +
        `${seen} of ${o.points.length} corners found` +
        (o.rigidity === null ? '' : ` · rigidity ${o.rigidity.toFixed(2)}`) +
        ` · level ×${o.levelScale.toFixed(2)}`;
      list.append(li);
    }
  }

  function showTimings(t, threads) {
    const stages = [['intensity', 'intensity'], ['features', 'features'], ['SVM', 'svm'],
      ['candidates', 'candidates'], ['search', 'search']];
    const box = $('timings');
    box.innerHTML = '';
    const longest = Math.max(...stages.map(([, k]) => t[k]), 1e-9);
    const row = (name, ms, frac, cls = '') => {
      const n = document.createElement('div');
      n.textContent = name;
      n.className = cls;
      const bar = document.createElement('div');
      bar.className = 'bar';
      const fill = document.createElement('span');
      fill.style.width = `${Math.max(0, Math.min(1, frac)) * 100}%`;
      bar.append(fill);
      const v = document.createElement('div');
      v.className = `ms ${cls}`;
      v.textContent = `${ms.toFixed(ms < 10 ? 1 : 0)} ms`;
      box.append(n, bar, v);
    };
    for (const [name, k] of stages) row(name, t[k], t[k] / longest);
    row('total', t.total, 1, 'total');
    const note = document.createElement('p');
    note.className = 'note';
    const on = threads > 1 ? ` on ${threads} threads (the stages add up each level's time)` : '';
    note.textContent = `In the worker: ${t.worker.toFixed(0)} ms${on}; round trip from the page ` +
      `${(t.roundTrip || t.worker).toFixed(0)} ms${state.webcam && state.webcam.fps ? ` · webcam ${state.webcam.fps.toFixed(1)} frames/s` : ''}.`;
    box.append(note);
  }

  // ---- webcam -------------------------------------------------------------------------------

  const video = $('video');

  async function startWebcam() {
    if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
      throw new Error('this browser offers no camera here (it needs https or localhost)');
    }
    const stream = await navigator.mediaDevices.getUserMedia({video: {width: 640, height: 480}, audio: false});
    video.srcObject = stream;
    await video.play();
    state.webcam = {stream, fps: 0};
    $('webcam').classList.add('on');
    $('webcam').textContent = 'Stop webcam';
    webcamLoop(state.webcam);
  }

  function stopWebcam() {
    if (!state.webcam) return;
    for (const t of state.webcam.stream.getTracks()) t.stop();
    state.webcam = null;
    video.srcObject = null;
    $('webcam').classList.remove('on');
    $('webcam').textContent = 'Webcam';
  }

  // One frame through a worker of the pool: alone, on the page's threads, else on one thread;
  // with `extra` options (a cube to track).
  async function detectFrame(member, slots, image, extra = {}) {
    const copy = new Uint8ClampedArray(image.data);
    const opts = {...detectOptions(), ...(slots > 1 ? {threads: 1} : {}), ...extra};
    const t0 = performance.now();
    const {result} = await member.request({type: 'detect', image: {data: copy, width: image.width,
      height: image.height}, opts}, [copy.buffer]);
    result.timings.roundTrip = performance.now() - t0;
    return result;
  }

  // A video's frames: after a frame with cubes, the next looks for each only near where it
  // was, on its level, then twice as far; at the whole frame when none is found (the
  // library's pf_tracker, one frame at a time, as the frames go to a pool of workers); the
  // whole frame every TRACK_REFRESH frames for others. With spread, a whole look takes one
  // pyramid level, the next in turn (pf_tracker_options' spread; a lost cube's own level,
  // which the library picks), the followed cubes looked for beside a refresh. The turn is
  // kept here, as the frames are in flight in several workers at once.
  function tracker(enabled, spread) {
    let last = null, since = 0, level = 1, levels = Infinity; // until a result says
    return {
      options() {
        const whole = !enabled || !last || since >= TRACK_REFRESH;
        // A tracked frame passes its level too: spread's rules for a look at a lost cube's.
        const opts = spread ? {level} : {};
        if (spread && whole) level = level < levels ? level + 1 : 1;
        if (whole) since = 0;
        else since++;
        if (enabled && last) {
          opts.track = last;
          if (whole) opts.refresh = true; // for others: a whole look as well, in the same call
        }
        return opts;
      },
      heard(result, opts) {
        // Every cube of the frame (the library follows up to 8), best first. One level that
        // finds nothing says nothing of the others: a cube another frame in flight found
        // meanwhile stays followed.
        const oneLevel = !opts.track && result.levels < result.pyramidLevels;
        if (result.objects.length > 0 || !oneLevel) {
          last = enabled && result.objects.length > 0 ? result.objects.slice(0, 8) : null;
        }
        if (result.pyramidLevels > 1 || result.look === 'whole') levels = Math.max(1, result.pyramidLevels);
      },
    };
  }

  // Frames through `slots` workers of the pool at once, each worker taking the next frame as
  // soon as it is done with one, while more() holds; grab() gives a frame, done(result) (if
  // given) hears of every result; with track, cubes are followed from frame to frame. Frames
  // can finish out of order: one is drawn (then shown(result), if given, hears of it) if
  // wanted() still holds and no later frame has been drawn.
  async function runFrames(slots, label, {grab, more, wanted, shown, done, track = false, spread = false}) {
    const pool = await framePoolReady(slots);
    const follow = tracker(track, spread);
    let started = 0, drawn = 0;
    await Promise.all(pool.map(async (member) => {
      while (more()) {
        const k = ++started, image = grab();
        // Followed, a frame whose looks near the cube find nothing is looked at whole in the
        // same call (pf_tracker's looks).
        const opts = follow.options();
        const result = await detectFrame(member, pool.length, image, opts);
        follow.heard(result, opts);
        if (done) done(result);
        if (wanted() && k > drawn) {
          drawn = k;
          state.source = {image, label, truth: null};
          showResult(result);
          if (shown) shown(result);
        }
      }
    }));
  }

  async function webcamLoop(cam) {
    let last = performance.now();
    const live = () => state.webcam === cam;
    try {
      await runFrames(Number(controls.slots.value), 'the webcam', {
        grab: () => pixelsOf(video, video.videoWidth, video.videoHeight, WEBCAM_WIDTH).image,
        more: live,
        wanted: live,
        track: controls.track.checked,
        spread: controls.spread.checked,
        shown: () => {
          const now = performance.now();
          cam.fps = cam.fps ? 0.8 * cam.fps + 0.2 * (1000 / (now - last)) : 1000 / (now - last);
          last = now;
        },
      });
    } catch (err) {
      reportError(err);
      stopWebcam();
    }
  }

  $('webcam').addEventListener('click', () => {
    if (state.webcam) stopWebcam();
    else startWebcam().catch((err) => { stopWebcam(); reportError(new Error(`webcam: ${err.message}`)); });
  });

  // ---- for tests and benchmarks -------------------------------------------------------------

  /* Frames per second of the webcam's path on the current picture scaled to width x height: a
   * frame's pixels taken from a canvas, detected in the pool (`slots` frames at once; the
   * webcam's by default), the result drawn. Each worker detects one frame first,
   * untimed (a new worker's first call also compiles). Also: the mean round trip of a frame,
   * and how many different results (candidates and objects) the frames gave (the same
   * picture: 1), how many frames were tracked and how many found a cube. With track, cubes
   * are followed from frame to frame as the webcam's are ("Follow the cube"); else every frame
   * is detected whole. With pan > 0 a camera pans over the picture: each frame is a crop of
   * 7/8 of it, moved pan frame pixels right (and 3/4 of that down) from the last, back and
   * forth. With spread, each whole look takes one pyramid level, the next in turn (the
   * webcam's "One level a frame"). */
  async function benchmark(frames = 20, width = 320, height = 240, slots = Number(controls.slots.value),
    track = false, pan = 0, spread = false) {
    await ready;
    if (!state.source) throw new Error('no picture');
    const bitmap = await createImageBitmap(state.source.image);
    const g = new OffscreenCanvas(width, height).getContext('2d', {willReadFrequently: true});
    const crop = pan > 0 ? 0.875 : 1, cw = bitmap.width * crop, ch = bitmap.height * crop;
    const slack = bitmap.width - cw, step = (pan * cw) / width;
    const grabAt = (k) => {
      let x = slack > 0 ? (k * step) % (2 * slack) : 0;
      if (x > slack) x = 2 * slack - x;
      g.drawImage(bitmap, x, (x * (bitmap.height - ch)) / (slack || 1), cw, ch, 0, 0, width, height);
      return g.getImageData(0, 0, width, height);
    };
    const pool = await framePoolReady(slots);
    await Promise.all(pool.map((member) => detectFrame(member, pool.length, grabAt(0))));
    let started = 0, roundTrips = 0, last = null, key = null, tracked = 0, found = 0;
    const results = new Set();
    const t0 = performance.now();
    await runFrames(pool.length, 'benchmark frames', {
      grab: () => grabAt(started++),
      more: () => started < frames,
      wanted: () => true,
      track,
      spread,
      done: (result) => {
        roundTrips += result.timings.roundTrip;
        tracked += result.tracked ? 1 : 0;
        found += result.objects.length > 0 ? 1 : 0;
        key = JSON.stringify([result.candidates,
          result.objects.map((o) => [o.score.toFixed(3), o.points.map((p) => p.map((v) => v.toFixed(3)))])]);
        results.add(key);
        last = result;
      },
    });
    const ms = performance.now() - t0;
    bitmap.close();
    return {fps: (1000 * frames) / ms, frames, slots: pool.length, msPerFrame: ms / frames,
      latencyMs: roundTrips / frames, distinctResults: results.size, resultKey: key,
      objects: last.objects.length, tracked, found};
  }

  window.partfitDemo = {ready, state, benchmark, randomScene, loadUrl, detectSource};

  window.addEventListener('resize', draw);
  buildExamples();
  showValues();
})();
