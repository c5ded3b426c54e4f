// Headless-Chromium test of the demo page: serves web/ on loopback, opens it, sets the
// golden completion's start/end frames and duration, clicks Complete, then checks that
// the page's answer equals the golden (native) one — segments exact, costs and restored
// positions bit for bit (and so within the golden tolerance); then the same for Predict
// against the golden `predict_frames` query (ten database frames ending at the start
// pose); that the results row's K and J and the foot-slide weight reach the runtime;
// that unticking the foot lock changes the restored feet and not the paths; that the
// canvas shows drawn frames, and saves web/screenshot.png.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { serve } from '../serve.mjs';

const web = path.join(path.dirname(fileURLToPath(import.meta.url)), '..');
const golden = JSON.parse(fs.readFileSync(path.join(web, '../tests/golden/golden.json'), 'utf8'));
const q = golden.queries.find((x) => x.kind === 'completion' && x.start_frame !== null);
const qp = golden.queries.find((x) => x.name === 'predict_frames');
const tol = golden.tolerance;
const fail = (msg) => { console.error(`browser-test: FAIL: ${msg}`); process.exitCode = 1; };

const server = await serve(0);
const url = `http://127.0.0.1:${server.address().port}/`;
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  // Closed network: no background connections, no first-run work, no GPU. (Playwright
  // gives every launch a new empty profile directory of its own.)
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
try {
  const page = await browser.newPage({ viewport: { width: 960, height: 720 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(`${e}\n${e.stack}`));
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()}`));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`${r.status()}: ${r.url()}`); });
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(url);
  await page.waitForSelector('#status[data-ready="1"]', { timeout: 20000 });
  console.log(`browser-test: ${await page.textContent('#status')}`);

  const fps = 30;
  const set = (values) => page.evaluate((v) => {
    for (const [id, x] of Object.entries(v)) {
      const el = document.getElementById(id); el.value = x; el.dispatchEvent(new Event('input'));
    }
  }, values);
  const click = async (button) => {
    await page.click(button);
    await page.waitForSelector('#result[data-state="done"], #result[data-state="error"]', { state: 'attached', timeout: 30000 });
    const text = await page.textContent('#result');
    if ((await page.getAttribute('#result', 'data-state')) === 'error') { fail(`${button}: ${text}`); return null; }
    return JSON.parse(text);
  };
  // The page's answer against golden query `want` (its frames: `frames`).
  const check = (label, got, want, frames) => {
    if (!got) return;
    if (got.frames !== frames) fail(`${label}: frames ${got.frames}, expected ${frames}`);
    if (got.paths.length !== want.paths.length) fail(`${label}: ${got.paths.length} paths, expected ${want.paths.length}`);
    let worstCost = 0, worstPos = 0, bitExact = true;
    want.paths.forEach((w, i) => {
      const g = got.paths[i];
      if (!g) return;
      if (JSON.stringify(g.segments) !== JSON.stringify(w.segments)) fail(`${label} path ${i}: segments ${JSON.stringify(g.segments)}, expected ${JSON.stringify(w.segments)}`);
      const d = Math.abs(g.cost - Math.fround(w.cost)) / Math.max(1, Math.abs(w.cost));
      worstCost = Math.max(worstCost, d);
      if (Math.fround(w.cost) !== g.cost) bitExact = false;
      if (d > tol.cost) fail(`${label} path ${i}: cost ${g.cost}, expected ${w.cost}`);
    });
    if (want.restored) {
      want.restored.samples.forEach((s, i) => {
        const g = got.restored?.samples[i];
        if (!g || g.frame !== s.frame) { fail(`${label}: restored sample ${i} missing`); return; }
        s.pose.flat().forEach((v, c) => {
          worstPos = Math.max(worstPos, Math.abs(g.pose[c] - Math.fround(v)));
          if (Math.fround(v) !== g.pose[c]) bitExact = false;
        });
      });
      if (worstPos > tol.position) fail(`${label}: restored positions off by ${worstPos} m`);
    }
    console.log(`browser-test: ${label}: ${got.paths.length} paths, best cost ${got.paths[0]?.cost}; worst cost diff ${worstCost}, position diff ${worstPos} m; bit-exact: ${bitExact}`);
  };

  // Prediction first (the completion's drawing is the one left on the screenshot).
  await set({ start: qp.source_frame, seconds: (qp.horizon / fps).toFixed(1) });
  const gotP = await click('#predict');
  if (gotP && (gotP.kind !== 'prediction' || gotP.observed !== qp.observed || gotP.horizon !== qp.horizon)) {
    fail(`prediction ran as ${JSON.stringify({ kind: gotP.kind, observed: gotP.observed, horizon: gotP.horizon })}`);
  }
  check('predict', gotP, qp.answer, qp.horizon + 1);

  // The results row: K and J reach the runtime (at least `least` results, at most K, none
  // with more jumps than asked), then back to the golden defaults.
  const custom = async (button, k, j, least, label) => {
    await set({ k, jumps: j });
    const got = await click(button);
    if (!got) return;
    if (got.k !== k || got.max_jumps !== j) fail(`${label}: ran with k ${got.k}, max_jumps ${got.max_jumps}`);
    if (!(got.paths.length >= least && got.paths.length <= k)) fail(`${label}: ${got.paths.length} results for K = ${k}`);
    const most = Math.max(...got.paths.map((p) => p.jumps));
    if (most > j) fail(`${label}: a result with ${most} jumps for J = ${j}`);
    console.log(`browser-test: ${label}: K = ${k}, J = ${j}: ${got.paths.length} results, at most ${most} jumps`);
  };
  await custom('#predict', 6, 0, 6, 'predict, results row');
  await set({ start: q.start_frame, end: q.end_frame, seconds: ((q.frames - 1) / fps).toFixed(1) });
  // More results than the default 3 with J = 6; with J = 1 this pair has fewer paths.
  await custom('#complete', 8, 6, 4, 'complete, results row');
  await custom('#complete', 8, 1, 1, 'complete, results row');
  await set({ k: 3, jumps: '' });

  // The foot-slide weight reaches the runtime: the term only adds to a path's cost, so
  // the best path costs more than the golden one's unless it slides not at all.
  await set({ slide: '1' });
  const slid = await click('#complete');
  if (slid) {
    const base = q.answer.paths[0].cost;
    if (slid.slide_weight !== 1) fail(`slide-weighted completion ran with slide_weight ${slid.slide_weight}`);
    if (!slid.paths.length) fail('slide-weighted completion found no path');
    else if (!(slid.paths[0].cost > base + tol.cost)) fail(`slide weight 1: best cost ${slid.paths[0].cost}, golden ${base}`);
    else console.log(`browser-test: complete, slide weight 1: ${slid.paths.length} results, best cost ${slid.paths[0].cost} (golden ${base})`);
  }
  await set({ slide: '0' });

  // Ending where the end pose stands reaches the runtime: the last restored frame is the
  // end pose as given, which the golden answer (posture only) is not.
  const place = (on) => page.evaluate((v) => {
    const el = document.getElementById('place'); el.checked = v; el.dispatchEvent(new Event('input'));
  }, on);
  await place(true);
  const placed = await click('#complete');
  if (placed) {
    if (placed.restore?.place_end !== true || placed.placement_weight !== 2) fail(`placed completion ran with ${JSON.stringify({ restore: placed.restore, placement_weight: placed.placement_weight })}`);
    const lastOf = (r) => r?.samples[r.samples.length - 1];
    const end = q.end.flat();
    const off = (sample) => Math.max(...end.map((v, c) => Math.abs(sample.pose.flat()[c] - Math.fround(v))));
    const got = lastOf(placed.restored), before = lastOf(q.answer.restored);
    if (!got || got.frame !== q.frames - 1) fail('placed completion: no last frame');
    else if (!(off(got) < 1e-4)) fail(`placed completion ends ${off(got)} m from the end pose`);
    else if (!(off(before) > 0.01)) fail(`the golden answer already ends on the end pose (${off(before)} m): nothing tested`);
    else console.log(`browser-test: complete, end placed: last frame within ${off(got).toExponential(1)} m of the end pose (golden answer: ${off(before).toFixed(3)} m)`);
  }
  await place(false);

  // Feet as restored first: the lock runs after the search, so the paths are the golden
  // ones, and the restored feet are not (the golden answer is locked).
  const lock = (on) => page.evaluate((v) => {
    const el = document.getElementById('lock'); el.checked = v; el.dispatchEvent(new Event('input'));
  }, on);
  await lock(false);
  const loose = await click('#complete');
  if (loose) {
    if (loose.restore?.foot_lock !== false) fail(`unlocked completion ran with ${JSON.stringify(loose.restore)}`);
    const same = JSON.stringify(loose.paths.map((p) => p.segments)) === JSON.stringify(q.answer.paths.map((p) => p.segments));
    if (!same) fail('unlocked completion: other paths than the golden ones');
    let moved = 0;
    q.answer.restored.samples.forEach((s, i) => s.pose.flat().forEach((v, c) => {
      moved = Math.max(moved, Math.abs((loose.restored?.samples[i]?.pose[c] ?? NaN) - Math.fround(v)));
    }));
    if (!(moved > 10 * tol.position)) fail(`unlocking the feet moved nothing (${moved} m)`);
    console.log(`browser-test: complete, feet unlocked: same paths; restored samples up to ${moved.toFixed(4)} m from the locked golden answer`);
  }
  await lock(true);
  check('complete', await click('#complete'), q.answer, q.frames);

  // Let the animation run, then count drawn (non-white) pixels on the canvas.
  await page.waitForTimeout(1200);
  const inked = await page.evaluate(() => {
    const c = document.getElementById('view');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] < 240 || d[i + 1] < 240 || d[i + 2] < 240) n++;
    return n;
  });
  console.log(`browser-test: ${inked} drawn pixels on the canvas`);
  if (inked < 2000) fail(`canvas nearly blank (${inked} drawn pixels)`);
  // A module built for another C ABI is refused before any struct is read.
  const refused = await page.evaluate(async () => {
    const { Mograph } = await import('./mograph.js');
    try { new Mograph({ mograph_abi_version: () => 999 }, new Uint8Array(0), 0); return null; }
    catch (e) { return String(e.message); }
  });
  if (!refused || !refused.includes('C ABI 999')) fail(`a module of another C ABI was not refused (${refused})`);
  else console.log(`browser-test: a module of another C ABI is refused: ${refused}`);
  // The wrapper refuses what the wasm call would silently change: a frame or count past
  // 32 bits or not whole (ToInt32 keeps the low bits), a negative K (it moved the bump
  // allocator backwards), and poses shorter than the blob's (the runtime read past them).
  // The golden options, so that without the checks each call really runs.
  const wrapper = await page.evaluate(async ([co, po]) => {
    const { Mograph } = await import('./mograph.js');
    const m = await Mograph.load('mograph.wasm', 'cmu30.mgb');
    const p = m.pose(40), e = m.pose(676), short = p.subarray(0, 5);
    const cases = {
      'pose(2**32)': () => m.pose(2 ** 32),
      'complete, short poses': () => m.complete(short, short, 90, 3, co, {}),
      'complete, 90.5 frames': () => m.complete(p, e, 90.5, 3, co, {}),
      'complete, 2**32 + 90 frames': () => m.complete(p, e, 2 ** 32 + 90, 3, co, {}),
      'complete, K = -1': () => m.complete(p, e, 90, -1, co, {}),
      'predict, K = -1': () => m.predict(p, 30, -1, po, {}),
      'predict, part of a pose': () => m.predict(p.subarray(0, p.length - 3), 30, 3, po, {}),
      'complete, max_jumps 2**32 + 4': () => m.complete(p, e, 90, 3, { ...co, max_jumps: 2 ** 32 + 4 }, {}),
      'predict, 2.5 probes': () => m.predict(p, 30, 3, { ...po, search: { ...po.search, probes: 2.5 } }, {}),
    };
    const out = {};
    for (const [name, f] of Object.entries(cases)) {
      try { f(); out[name] = 'returned'; } catch (e) { out[name] = String(e.message); }
    }
    out.released = m.next === m.mark;
    return out;
  }, [q.options, qp.options]);
  for (const [name, msg] of Object.entries(wrapper)) {
    if (name === 'released') { if (msg !== true) fail('wrapper: scratch not released after refused calls'); continue; }
    if (!/must be (a whole number|poses|whole poses)/.test(msg)) fail(`wrapper: ${name}: ${msg}`);
  }
  console.log(`browser-test: the wrapper refuses ${Object.keys(wrapper).length - 1} bad calls, e.g. ${wrapper['pose(2**32)']}`);
  await page.screenshot({ path: path.join(web, 'screenshot.png') });
  if (errors.length) fail(`page errors: ${errors.join('; ')}`);
} finally {
  await browser.close();
  server.close();
}
if (!process.exitCode) console.log('browser-test: PASS');
