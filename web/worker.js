/*
 * The demo's detection thread: loads the WebAssembly module and the detector bundle, then
 * answers the page's messages one at a time, so the page stays responsive while it works.
 *
 *   {id, type: 'detect', image: {data, width, height}, opts}  -> {id, result}
 *   {id, type: 'synth', seed, width, height}                  -> {id, scene}
 * Errors come back as {id, error}. Pixel buffers travel as transferables.
 */
/* global createPartfit */
'use strict';
// The threaded module where memory can be shared (the page is cross-origin isolated, as make
// serve serves it), else the single-threaded one: the same detections either way. The page's
// frame pool (workers named 'frames') runs a frame a worker on one thread: single-threaded.
const THREADED = self.name !== 'frames' && self.crossOriginIsolated === true &&
  typeof SharedArrayBuffer === 'function';
const SCRIPT = THREADED ? 'partfit-mt.js' : 'partfit.js';
importScripts(SCRIPT);

const ready = (async () => {
  const pf = await createPartfit(THREADED ? {mainScriptUrlOrBlob: SCRIPT} : {});
  let detector = null, detectorError = null;
  try {
    const res = await fetch('cube.pfd');
    if (!res.ok) throw new Error(`cube.pfd: HTTP ${res.status}`);
    detector = pf.loadDetector(new Uint8Array(await res.arrayBuffer()));
  } catch (err) {
    detectorError = err.message;
  }
  postMessage({type: 'ready', version: pf.version, threads: pf.maxThreads, detector: detector && detector.info,
    detectorError});
  return {pf, detector};
})();
ready.catch((err) => postMessage({type: 'ready', fatal: String(err && err.message || err)}));

onmessage = async (ev) => {
  const msg = ev.data;
  const {pf, detector} = await ready;
  try {
    if (msg.type === 'detect') {
      if (!detector) throw new Error('no detector loaded');
      const t0 = performance.now();
      // Every thread the module has unless the page says otherwise: the same result, sooner.
      const result = detector.detect(msg.image, {threads: pf.maxThreads, ...msg.opts});
      result.threads = Math.min(msg.opts && msg.opts.threads || pf.maxThreads, pf.maxThreads);
      result.timings.worker = performance.now() - t0;
      const transfer = result.heatmap ? [result.heatmap.rgba.buffer, result.heatmap.values.buffer] : [];
      postMessage({id: msg.id, result}, transfer);
    } else if (msg.type === 'synth') {
      const t0 = performance.now();
      const scene = pf.synth({seed: msg.seed, width: msg.width, height: msg.height});
      scene.ms = performance.now() - t0;
      postMessage({id: msg.id, scene}, [scene.data.buffer]);
    } else {
      throw new Error(`unknown request ${msg.type}`);
    }
  } catch (err) {
    postMessage({id: msg.id, error: err.message || String(err)});
  }
};
