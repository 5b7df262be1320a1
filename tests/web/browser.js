/*
 * Shared by the browser test and the benchmark: the demo page served from a build's web/
 * directory on a free loopback port, and Debian's Chromium driven headless by playwright-core
 * (never a downloaded browser).
 */
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');
const {serve} = require('../../web/serve.js');

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

function chromiumPath() {
  // Debian's /usr/bin/chromium is a shell wrapper; the binary beside its libraries is the one
  // playwright can talk to directly.
  for (const p of [CHROMIUM, '/usr/lib/chromium/chromium']) {
    if (p && fs.existsSync(p)) return p;
  }
  return null;
}

// isolated: served cross-origin isolated, as make serve does (the threaded module); false: as a
// plain static server would (the single-threaded one).
async function openDemo(webDir, {timeout = 120000, isolated = true} = {}) {
  let chromium;
  try {
    ({chromium} = require('playwright-core'));
  } catch {
    throw new Error('playwright-core is not installed (npm ci --prefix tests/web)');
  }
  const exe = chromiumPath();
  if (!exe) throw new Error('no Chromium at /usr/bin/chromium (make deps installs it)');
  const server = await serve(webDir, 0, '127.0.0.1', {isolated});
  const url = `http://127.0.0.1:${server.address().port}/`;
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'partfit-chromium-'));
  let browser;
  try {
    browser = await chromium.launchPersistentContext(profile, {
      executablePath: exe,
      headless: true,
      viewport: {width: 1280, height: 860},
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
        '--disable-component-update', '--disable-sync', '--no-first-run',
        '--disable-dev-shm-usage',
        // A generated camera picture for getUserMedia, and no permission prompt.
        '--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream'],
      timeout,
    });
  } catch (err) {
    server.close();
    fs.rmSync(profile, {recursive: true, force: true});
    throw err;
  }
  const page = browser.pages()[0] || await browser.newPage();
  page.setDefaultTimeout(timeout);
  const errors = [];
  page.on('pageerror', (err) => errors.push(err.message));
  page.on('console', (msg) => { if (msg.type() === 'error') errors.push(msg.text()); });
  await page.goto(url);
  await page.waitForFunction(() => document.body.dataset.state !== 'loading');
  const close = async () => {
    await browser.close();
    server.close();
    fs.rmSync(profile, {recursive: true, force: true});
  };
  return {page, url, errors, close};
}

// The first random scene (seeds 1 to last) whose cube the page finds in a 320 x 240 frame of
// it (with pan, the first frame of that pan, benchmark's): {seed, frame} with that frame's
// benchmark result, or null. The page's picture is then that frame; randomScene(seed) brings
// the scene back.
async function sceneWithCube(page, last = 20, pan = 0) {
  for (let seed = 1; seed <= last; seed++) {
    await page.evaluate((s) => window.partfitDemo.randomScene(s), seed);
    const frame = await page.evaluate((p) => window.partfitDemo.benchmark(1, 320, 240, 1, false, p), pan);
    if (frame.objects > 0) return {seed, frame};
  }
  return null;
}

module.exports = {openDemo, chromiumPath, sceneWithCube};
