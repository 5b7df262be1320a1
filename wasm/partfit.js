/*
 * partfit's JavaScript API over the WebAssembly build. make wasm appends this file to
 * Emscripten's output (--extern-post-js), so build/wasm/partfit.js is one script, with
 * build/wasm/partfit.wasm beside it, for Node (require), a page (<script>) or a worker
 * (importScripts):
 *
 *   const pf = await createPartfit();            // Node reads partfit.wasm beside this file
 *   const det = pf.loadDetector(bytes);          // a "partfit-detector 1" bundle
 *   const r = det.detect(imageData, {maxCandidates: 12, heatmap: true});
 *   // r.objects[i].points, .observed, .score; r.candidates; r.heatmap.rgba; r.timings
 *   det.free();
 *
 * Failures throw a PartfitError whose .status is the core's enum pf_status.
 */
/* global createPartfitModule */
(function (root) {
  'use strict';

  const isNode = typeof process === 'object' && process.versions && process.versions.node &&
    typeof window === 'undefined' && typeof importScripts !== 'function';

  class PartfitError extends Error {
    constructor(status, message) {
      super(message);
      this.name = 'PartfitError';
      this.status = status;
    }
  }

  // JS option names and the C glue's: the glue lists its own order (pfw_option_names).
  const OPTION_KEYS = {
    minSize: 'min_size', maxSize: 'max_size', levelRatio: 'level_ratio',
    maxCandidates: 'max_candidates', candidateThreshold: 'candidate_threshold',
    minDistance: 'min_distance', maxMissing: 'max_missing', threshold: 'threshold',
    confidenceWeight: 'confidence_weight', maxObjects: 'max_objects', step: 'step', cascade: 'cascade',
    exact: 'exact', heatmap: 'keep_heatmap', minRigidity: 'min_rigidity',
    minEdgeSupport: 'min_edge_support', extraCandidates: 'extra_candidates',
    refineRadius: 'refine_radius', searchRigidity: 'search_rigidity', seedMembers: 'seed_members',
    maxSearchFits: 'max_search_fits', threads: 'threads', partTypes: 'part_types', level: 'level',
  };

  // Synthetic scene effects, as in the header's PF_SYNTH_* bits.
  const SYNTH_EFFECTS = {
    textures: 0x001, shadows: 0x002, bevels: 0x004, edges: 0x008, clutter: 0x010,
    occluders: 0x020, blur: 0x040, noise: 0x080, jpeg: 0x100,
  };
  const SYNTH_ALL = 0x1ff;

  function toBytes(data) {
    if (typeof data === 'string') return new TextEncoder().encode(data);
    if (data instanceof ArrayBuffer) return new Uint8Array(data);
    if (ArrayBuffer.isView(data)) return new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    throw new TypeError('expected a string, an ArrayBuffer or a typed array');
  }

  function wrap(M) {
    const statusText = (st) => M.UTF8ToString(M._pf_status_str(st));
    const check = (st, what) => {
      if (st !== 0) throw new PartfitError(st, `${what}: ${statusText(st)}`);
    };
    const optionIndex = new Map(M.UTF8ToString(M._pfw_option_names()).split(',')
      .filter(Boolean).map((name, i) => [name, i]));
    for (const cName of Object.values(OPTION_KEYS)) {
      if (!optionIndex.has(cName)) throw new Error(`partfit glue lacks the option ${cName}`);
    }

    // One call's scratch: allocations freed together, whatever happens in between.
    function withScratch(fn) {
      const ptrs = [];
      const alloc = (bytes) => {
        const p = M._malloc(Math.max(1, bytes));
        if (!p) throw new PartfitError(4, 'out of memory');
        ptrs.push(p);
        return p;
      };
      try {
        return fn(alloc);
      } finally {
        for (const p of ptrs) M._free(p);
      }
    }

    // Memory may grow during any call - with threads, on another thread, which Emscripten's
    // HEAP views hear of only later - so views are made afresh from the memory itself (the
    // threaded build exports it; in the other, growth happens here and HEAPU8 follows it).
    const buffer = () => (M.wasmMemory ? M.wasmMemory.buffer : M.HEAPU8.buffer);
    const u8 = () => new Uint8Array(buffer());
    const u32 = () => new Uint32Array(buffer());

    function takeString(ptr) {
      if (!ptr) throw new PartfitError(4, 'out of memory');
      try {
        return M.UTF8ToString(ptr);
      } finally {
        M._free(ptr);
      }
    }

    class Detector {
      constructor(ptr) {
        this._ptr = ptr;
        this.info = JSON.parse(takeString(M._pfw_detector_json(ptr)));
      }

      _live() {
        if (!this._ptr) throw new PartfitError(1, 'the detector was freed');
        return this._ptr;
      }

      /*
       * image: {data, width, height} with RGBA bytes (an ImageData, or the same shape).
       * opts: minSize, maxSize, levelRatio, maxCandidates (K), extraCandidates, seedMembers, candidateThreshold, minDistance,
       * maxMissing, threshold, confidenceWeight, maxObjects, step, cascade, exact, minRigidity,
       * searchRigidity, minEdgeSupport, refineRadius, level (0: every pyramid level; i: the
       * i-th only, 1 the largest cubes'; the result's pyramidLevels says how many there are:
       * a whole look spread over frames), heatmap (and the heatmap's colour range: heatmapRange [lo, hi],
       * default [-0.8, 1]); window {x, y, width, height}: candidates only there (the core's
       * roi_*). Video: track, an object of the last frame's result or an array of them (at
       * most 8; same size frames), looks for each one's points only near where they were, on
       * its level (pf_detect_options_track;
       * trackMargin, how far a point may move, times the frame's shorter side: default the
       * library's PF_TRACK_MARGIN, 0.12), many times faster than the whole frame; when that
       * finds nothing, once more twice as far, then at the whole frame (pf_tracker's looks).
       * The caller decides when to look at the whole frame for other objects: refresh: true
       * does it in the same call, first (pf_tracker's refresh; with level, the followed objects
       * are looked for beside that one level, else only when it finds nothing). The result's
       * window is where the look that gave it looked, look which look it was ('tracked',
       * 'retried' or 'whole'), tracked whether it was one near the object.
       */
      detect(image, opts = {}) {
        const det = this._live();
        const {width, height} = image;
        const data = toBytes(image.data);
        if (!Number.isInteger(width) || !Number.isInteger(height) || width <= 0 || height <= 0 ||
            data.length < width * height * 4) {
          throw new PartfitError(3, 'detect: the image needs width * height * 4 RGBA bytes');
        }
        return withScratch((alloc) => {
          const optsPtr = alloc(8 * optionIndex.size);
          const values = new Float64Array(optionIndex.size).fill(NaN);
          for (const [jsName, cName] of Object.entries(OPTION_KEYS)) {
            const v = opts[jsName];
            if (v === undefined || v === null) continue;
            values[optionIndex.get(cName)] = Number(v);
          }
          if (opts.window) {
            const w = opts.window;
            [w.x, w.y, w.width, w.height].forEach((v, i) => {
              values[optionIndex.get(['roi_x', 'roi_y', 'roi_width', 'roi_height'][i])] = Number(v);
            });
          }
          // The objects followed: each its point count, level size and points, x then y.
          const followed = opts.track ? [].concat(opts.track) : [];
          const track = followed.flatMap((o) => [o.points.length, Number(o.levelSize),
            ...o.points.flat().map(Number)]);
          const trackPtr = alloc(8 * track.length);
          new Float64Array(buffer()).set(track, trackPtr / 8);
          const windowPtr = alloc(40);
          const pixels = alloc(width * height * 4);
          const outPtr = alloc(4);
          new Float64Array(buffer()).set(values, optsPtr / 8);
          u8().set(data.subarray(0, width * height * 4), pixels);
          check(M._pfw_detect(det, pixels, width, height, optsPtr, trackPtr, track.length,
            opts.trackMargin === undefined ? NaN : Number(opts.trackMargin), opts.refresh ? 1 : 0,
            windowPtr, outPtr), 'detect');
          const res = u32()[outPtr / 4];
          try {
            const r = readResult(res, width, height, opts.heatmapRange || [-0.8, 1], alloc);
            const [x, y, w, h, look] = new Float64Array(buffer(), windowPtr, 5);
            r.window = {x, y, width: w, height: h};
            r.look = ['whole', 'tracked', 'retried'][look];
            r.tracked = r.look !== 'whole';
            return r;
          } finally {
            M._pf_detections_free(res);
          }
        });
      }

      free() {
        if (this._ptr) M._pf_detector_free(this._ptr);
        this._ptr = 0;
      }
    }

    function readResult(res, width, height, range, alloc) {
      const r = JSON.parse(takeString(M._pfw_detections_json(res)));
      r.width = width;
      r.height = height;
      if (r.heatmap) {
        const n = r.heatmap.width * r.heatmap.height;
        const vals = alloc(4 * n);
        const rgba = alloc(4 * n);
        check(M._pfw_heatmap_values(res, vals, n), 'heatmap');
        check(M._pfw_heatmap_rgba(res, range[0], range[1], rgba, 4 * n), 'heatmap');
        r.heatmap.values = new Float32Array(buffer(), vals, n).slice();
        r.heatmap.rgba = new Uint8ClampedArray(buffer(), rgba, 4 * n).slice();
      }
      return r;
    }

    return {
      PartfitError,
      version: M.UTF8ToString(M._pf_version()),
      // Threads a detection can use ({threads: n}): 1, or with partfit-mt.js (WebAssembly
      // threads: a page served cross-origin isolated, or Node) its pool of workers and the
      // caller's. More asked for run on these, with the same result.
      maxThreads: M._pfw_max_threads() >>> 0,
      statusText,

      loadDetector(bundle) {
        const bytes = toBytes(bundle);
        return withScratch((alloc) => {
          const buf = alloc(bytes.length);
          const outPtr = alloc(4);
          u8().set(bytes, buf);
          check(M._pf_detector_load_buffer(buf, bytes.length, outPtr), 'loadDetector');
          return new Detector(u32()[outPtr / 4]);
        });
      },

      /*
       * A synthetic scene (pf_synth_render with default parameters but these):
       * {seed, width = 640, height = 480, effects = 'all' or a list like ['textures', 'noise']}.
       * Gives {width, height, data (RGBA, ready for an ImageData), kind, objects: [{isCube,
       * corners: 7 [x, y] (front vertex, then the outline counter-clockwise), visible, size}]}.
       */
      synth({seed = 0, width = 640, height = 480, effects = 'all'} = {}) {
        let bits = SYNTH_ALL;
        if (Array.isArray(effects)) {
          bits = 0;
          for (const e of effects) {
            if (!(e in SYNTH_EFFECTS)) throw new PartfitError(2, `synth: unknown effect ${e}`);
            bits |= SYNTH_EFFECTS[e];
          }
        }
        if (!Number.isInteger(width) || !Number.isInteger(height) || width <= 0 || height <= 0 ||
            width * height > 2 ** 26) {
          throw new PartfitError(3, 'synth: width and height must be whole numbers, at most 4096');
        }
        return withScratch((alloc) => {
          const pixels = alloc(width * height * 4);
          const truthPtr = alloc(4);
          check(M._pfw_synth(seed, width, height, bits, pixels, truthPtr), 'synth');
          const truth = JSON.parse(takeString(u32()[truthPtr / 4]));
          const data = new Uint8ClampedArray(buffer(), pixels, width * height * 4).slice();
          return {width, height, data, ...truth};
        });
      },

      // Ends the threaded module's workers (Node keeps a process alive while they are there);
      // the module is not to be used after. Nothing to do for the single-threaded one.
      terminate() {
        if (M.PThread) M.PThread.terminateAllThreads();
      },

      // Bytes of the module's memory, and of malloc's blocks in use (flat across detections).
      memoryBytes: () => buffer().byteLength,
      heapInUse: () => M._pfw_heap_in_use() >>> 0,

      module: M,
    };
  }

  /*
   * Loads the module. options: wasmBinary (the .wasm's bytes), or locateFile (Emscripten's:
   * name -> URL); in Node the .wasm beside this script is read (Node's fetch cannot read paths).
   * The threaded build's workers load this script again: where it cannot tell its own URL (in a
   * worker that imported it), give it as mainScriptUrlOrBlob.
   */
  async function createPartfit(options = {}) {
    const moduleArgs = {};
    if (options.wasmBinary) moduleArgs.wasmBinary = toBytes(options.wasmBinary);
    else if (isNode) {
      const path = require('path');
      moduleArgs.wasmBinary = require('fs').readFileSync(
        path.join(__dirname, `${path.basename(__filename, '.js')}.wasm`));
    }
    if (options.locateFile) moduleArgs.locateFile = options.locateFile;
    if (options.mainScriptUrlOrBlob) moduleArgs.mainScriptUrlOrBlob = options.mainScriptUrlOrBlob;
    return wrap(await createPartfitModule(moduleArgs));
  }

  if (typeof module === 'object' && module.exports) {
    module.exports = {createPartfit, createPartfitModule, PartfitError};
  } else {
    root.createPartfit = createPartfit;
    root.PartfitError = PartfitError;
  }
})(typeof globalThis !== 'undefined' ? globalThis : this);
