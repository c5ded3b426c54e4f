// The demo page: pick a start and an end pose among the database frames and a duration,
// run a completion in the WASM runtime, animate the results as stick figures. Or predict:
// K futures after the ten database frames ending at the start pose.
import { Mograph } from './mograph.js';

// The golden file's completion options (tests/golden/src/lib.rs, COMPLETION_OPTS), so the
// page's answer for the golden frames can be checked against the native one.
const OPTIONS = {
  max_jumps: 4, beam: 200, start_candidates: 8, end_candidates: 8, candidate_pool: 64,
  search: { kind: 'hashed', probes: 3, rerank: 256 }, speed_tolerance: 0.2, min_segment: 10,
  max_overlap: 0.5, duration_weight: 1.0, finished: 1024, slide_weight: 0.0,
};
// The golden file's prediction options (PREDICTION_OPTS), likewise.
const PREDICTION = {
  max_jumps: 3, beam: 200, start_candidates: 16, start_pool: 128,
  search: { kind: 'hashed', probes: 4, rerank: 256 }, alpha: 0.7, min_segment: 10,
  max_overlap: 0.5, finished: 256, spread_pool: 8,
};
const OBSERVED = 10;
// K results by default (the golden file's); the page offers 1 to MAX_K, and J from 0 to
// MAX_J jumps in place of the options' own max_jumps.
const K = 3, MAX_K = 8, MAX_J = 8;
const $ = (id) => document.getElementById(id);
const canvas = $('view');
const ctx = canvas.getContext('2d');
let mg = null;
let result = null;
let startedAt = 0;

function frameLabel(f) {
  const s = mg.sequenceOf(f);
  return `frame ${f} (take ${s.take}, frame ${s.frame})`;
}

function framesFor(seconds) { return Math.max(2, Math.round(seconds * mg.fps) + 1); }

// The results row: K, and the jump limit J ('' = the options' own, so the defaults
// reproduce the golden answers).
function chosenK() { return +$('k').value; }
function withJumps(options) {
  const j = $('jumps').value;
  return j === '' ? options : { ...options, max_jumps: +j };
}
// The completion's foot-slide weight (0, the default, reproduces the golden answers).
function withSlide(options) { return { ...options, slide_weight: +$('slide').value }; }
// Ending where the end pose stands: the search's placement cost (the CLI's weight, 2) and
// the restore's bend; off, the default, reproduces the golden answers.
const PLACEMENT_WEIGHT = 2;
function withPlacement(options) { return { ...options, placement_weight: $('place').checked ? PLACEMENT_WEIGHT : 0 }; }

function updateLabels() {
  $('start-label').textContent = frameLabel(+$('start').value);
  $('end-label').textContent = frameLabel(+$('end').value);
  $('seconds-label').textContent = `${(+$('seconds').value).toFixed(1)} s = ${framesFor(+$('seconds').value)} frames`;
  $('knee').disabled = !$('lock').checked;
  $('lock-label').textContent = $('lock').checked ? 'foot lock on (default)' : 'feet as restored';
  $('place-label').textContent = $('place').checked ? 'motion bent onto the end pose (completion)' : 'posture met where the motion arrives (default)';
  const golden = chosenK() === K && $('jumps').value === '' && +$('slide').value === 0 && !$('place').checked;
  const slide = +$('slide').value ? `, slide ${$('slide').value} per metre (completion)` : '';
  const place = $('place').checked ? ', end placed (completion)' : '';
  $('k-label').textContent = golden ? 'as the golden queries' : `K = ${chosenK()}, J = ${$('jumps').value || '4 / 3'}${slide}${place}`;
  if (!result) draw();
}

// A fixed oblique orthographic view: turn about Y, tilt a little, fit to the bounds.
const YAW = 0.6, PITCH = 0.25;
function project(x, y, z) {
  const c = Math.cos(YAW), s = Math.sin(YAW);
  const rx = c * x + s * z, rz = -s * x + c * z;
  return [rx, y * Math.cos(PITCH) - rz * Math.sin(PITCH)];
}

function bounds(poses) {
  let b = [Infinity, Infinity, -Infinity, -Infinity];
  for (const p of poses) for (let j = 0; j < p.length; j += 3) {
    const [u, v] = project(p[j], p[j + 1], p[j + 2]);
    b = [Math.min(b[0], u), Math.min(b[1], v), Math.max(b[2], u), Math.max(b[3], v)];
  }
  return b;
}

function figure(pose, view, style, width) {
  const [sx, sy, ox, oy] = view;
  ctx.strokeStyle = style; ctx.lineWidth = width; ctx.lineCap = 'round';
  ctx.beginPath();
  for (let j = 1; j < mg.joints; j++) {
    const p = mg.parents[j];
    if (p < 0) continue;
    const [a, b] = project(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
    const [c, d] = project(pose[3 * p], pose[3 * p + 1], pose[3 * p + 2]);
    ctx.moveTo(ox + a * sx, oy - b * sy);
    ctx.lineTo(ox + c * sx, oy - d * sy);
  }
  ctx.stroke();
  const [hx, hy] = project(pose[0], pose[1], pose[2]);
  ctx.fillStyle = style; ctx.beginPath(); ctx.arc(ox + hx * sx, oy - hy * sy, width + 1, 0, 7); ctx.fill();
}

function viewFor(poses) {
  const [u0, v0, u1, v1] = bounds(poses);
  const pad = 30;
  const scale = Math.min((canvas.width - 2 * pad) / Math.max(u1 - u0, 1e-3), (canvas.height - 2 * pad) / Math.max(v1 - v0, 1e-3));
  const ox = pad + ((canvas.width - 2 * pad) - (u1 - u0) * scale) / 2 - u0 * scale;
  const oy = canvas.height - pad - ((canvas.height - 2 * pad) - (v1 - v0) * scale) / 2 + v0 * scale;
  return [scale, scale, ox, oy];
}

function frameOf(motion, f) { const n = mg.joints * 3; return motion.subarray(f * n, (f + 1) * n); }

function draw(now) {
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  const start = mg.pose(+$('start').value);
  const end = mg.pose(+$('end').value);
  if (!result || !result.paths.length) {
    // Before a completion: the two chosen poses side by side.
    const shifted = end.slice();
    for (let j = 0; j < shifted.length; j += 3) { shifted[j] += 1.2; }
    const view = viewFor([start, shifted]);
    figure(start, view, '#1b8a3a', 3);
    figure(shifted, view, '#c0392b', 3);
    return;
  }
  const path = result.paths[+$('which').value || 0];
  const frames = result.frames;
  const all = Array.from({ length: frames }, (_, f) => frameOf(path.motion, f));
  const view = viewFor(all);
  // Onion skin of the whole motion, then the start and end poses, then the current frame.
  for (let f = 0; f < frames; f += 6) figure(all[f], view, 'rgba(40,80,200,0.13)', 1.5);
  figure(all[0], view, '#1b8a3a', 2);
  figure(all[frames - 1], view, '#c0392b', 2);
  const t = now === undefined ? 0 : Math.max(0, now - startedAt);
  const f = Math.floor((t / 1000) * mg.fps) % frames;
  figure(all[f], view, '#1f3fbf', 3.5);
  ctx.fillStyle = '#333'; ctx.font = '12px sans-serif';
  const what = result.kind === 'prediction' ? 'future' : 'result';
  ctx.fillText(`${what} ${+$('which').value + 1}: frame ${f + 1}/${frames}, cost ${path.cost.toFixed(4)}, ${path.jumps} jump(s)`, 10, 16);
}

function animate(now) { if (result) draw(now); requestAnimationFrame(animate); }

// Output frames the golden file samples (tests/golden/src/lib.rs, sample_frames).
function sampleFrames(n) {
  const last = n - 1;
  return [...new Set([0, Math.floor(last / 4), Math.floor(last / 2), Math.floor((3 * last) / 4), last])];
}

// Runs `query` (returning { paths, arenaBytes, ms, ... } and the summary's own fields) and
// shows its answer; the summary JSON is what the browser test reads.
function run(kind, frames, query) {
  const out = $('result');
  out.dataset.state = 'running';
  try {
    const { r, fields } = query();
    result = { ...r, frames, kind };
    $('which').innerHTML = r.paths.map((p, i) => `<option value="${i}">${i + 1} (cost ${p.cost.toFixed(3)})</option>`).join('');
    const cache = r.cacheBytes ? ` + cache ${r.cacheBytes} B` : '';
    $('timing').textContent = `${r.paths.length} ${kind === 'prediction' ? 'futures' : 'paths'} in ${r.ms.toFixed(1)} ms, arena ${r.arenaBytes} B${cache}`;
    const best = r.paths[0];
    const summary = {
      kind, ...fields, frames, k: chosenK(), arena_bytes: r.arenaBytes,
      paths: r.paths.map((p) => ({ segments: p.segments, jumps: p.jumps, cost: p.cost })),
      restored: best ? { frames, samples: sampleFrames(frames).map((f) => ({ frame: f, pose: Array.from(frameOf(best.motion, f)) })) } : null,
    };
    out.textContent = JSON.stringify(summary);
    out.dataset.state = 'done';
    startedAt = performance.now();
  } catch (err) {
    out.textContent = String(err);
    out.dataset.state = 'error';
  }
}

// The feet controls as restore options (the runtime's defaults: locked, 2 rad/s).
function restoreOptions() {
  return { foot_lock: $('lock').checked, knee_rate: Number($('knee').value) };
}
// The same for the summary JSON, which has no Infinity (it would print as null).
function restoreSummary() {
  const r = restoreOptions();
  return { ...r, knee_rate: Number.isFinite(r.knee_rate) ? r.knee_rate : 'inf' };
}

function runCompletion() {
  const s = +$('start').value, e = +$('end').value;
  const frames = framesFor(+$('seconds').value);
  const options = withPlacement(withSlide(withJumps(OPTIONS)));
  const restore = { ...restoreOptions(), place_end: $('place').checked };
  run('completion', frames, () => ({
    r: mg.complete(mg.pose(s), mg.pose(e), frames, chosenK(), options, restore),
    fields: {
      start_frame: s, end_frame: e, max_jumps: options.max_jumps, slide_weight: options.slide_weight,
      placement_weight: options.placement_weight, restore: { ...restoreSummary(), place_end: restore.place_end },
    },
  }));
}

// The observed frames: up to OBSERVED database frames ending at the start pose, in its take.
function runPrediction() {
  const s = +$('start').value;
  const take = mg.sequences[mg.sequenceOf(s).take];
  const first = Math.max(take.first, s - OBSERVED + 1);
  const n = mg.joints * 3;
  const history = new Float32Array((s - first + 1) * n);
  for (let f = first; f <= s; f++) history.set(mg.pose(f), (f - first) * n);
  const frames = framesFor(+$('seconds').value);
  const options = withJumps(PREDICTION);
  run('prediction', frames, () => ({
    r: mg.predict(history, frames - 1, chosenK(), options, restoreOptions()),
    fields: { source_frame: s, observed: s - first + 1, horizon: frames - 1, max_jumps: options.max_jumps, restore: restoreSummary() },
  }));
}

async function main() {
  try {
    mg = await Mograph.load('mograph.wasm', 'cmu30.mgb');
  } catch (err) {
    $('status').textContent = `failed to load: ${err}`;
    return;
  }
  for (const id of ['start', 'end']) $(id).max = mg.frames - 1;
  // Defaults: the golden file's completion between two takes.
  $('start').value = mg.sequences[0].first + 40;
  $('end').value = mg.sequences[3].first + 120;
  $('k').innerHTML = Array.from({ length: MAX_K }, (_, i) => `<option${i + 1 === K ? ' selected' : ''}>${i + 1}</option>`).join('');
  $('jumps').innerHTML += Array.from({ length: MAX_J + 1 }, (_, j) => `<option value="${j}">${j}</option>`).join('');
  for (const id of ['start', 'end', 'seconds', 'lock', 'knee', 'slide', 'place', 'k', 'jumps']) $(id).addEventListener('input', () => { result = null; updateLabels(); });
  $('which').addEventListener('change', () => { startedAt = performance.now(); });
  $('complete').addEventListener('click', runCompletion);
  $('predict').addEventListener('click', runPrediction);
  $('complete').disabled = false;
  $('predict').disabled = false;
  $('status').textContent = `mograph.wasm ${mg.wasmBytes} bytes; blob ${mg.blobBytes} bytes: ${mg.frames} frames at ${mg.fps} fps, ${mg.joints} joints, ${mg.sequences.length} takes`;
  $('status').dataset.ready = '1';
  updateLabels();
  requestAnimationFrame(animate);
}

main();
