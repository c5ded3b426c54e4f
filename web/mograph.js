// A small JS wrapper of the mograph WASM module (capi crate built for wasm32).
//
// The module allocates nothing: it exports a static scratch region
// (mograph_scratch_ptr / mograph_scratch_len) and a fixed 4 MiB memory that never grows.
// This wrapper does bump allocation inside that region: the blob is copied once to its
// start, everything else (handle, arenas, poses, outputs) lives above it and is released
// after each query.

export const STATUS = {
  0: 'ok', 1: 'null pointer', 2: 'misaligned', 3: 'bad length', 4: 'out of range',
  10: 'blob too short', 11: 'bad magic', 12: 'format version', 13: 'bad header',
  14: 'checksum mismatch', 15: 'schema', 16: 'sections', 17: 'count', 18: 'invalid value',
  20: 'arena too small', 21: 'output too small', 22: 'bad pose', 23: 'bad option', 24: 'no index',
};
const ABI_VERSION = 3; // MOGRAPH_ABI_VERSION in capi/include/mograph.h
const PATH_BYTES = 136; // MographPath: 16 segments of (first, last) u32, count u32, cost f32
// MographRestoreOptions (capi/include/mograph.h): 12 words; the three the page sets.
const RESTORE_BYTES = 48, FOOT_LOCK_AT = 16, KNEE_RATE_AT = 40, PLACE_END_AT = 44;

// A count or index the C ABI takes as a uint32_t. A wasm call would pass 2**32 + 90 as 90
// and 2.5 as 2, and a negative size would move the bump allocator back over live data.
function u32(v, what, min = 0) {
  if (!Number.isInteger(v) || v < min || v > 0xFFFFFFFF) {
    throw new Error(`${what} must be a whole number in ${min}..4294967295, got ${v}`);
  }
  return v;
}

// MographSearch as three u32 words: mode (0 exact, 1 hashed), probes, rerank.
function searchWords(search) {
  return [['u', 'search.kind', search.kind === 'hashed' ? 1 : 0],
    ['u', 'search.probes', search.probes || 0], ['u', 'search.rerank', search.rerank || 0]];
}

export class Mograph {
  static async load(wasmUrl, blobUrl) {
    const [wasm, blob] = await Promise.all([
      fetch(wasmUrl).then((r) => { if (!r.ok) throw new Error(`${wasmUrl}: ${r.status}`); return r.arrayBuffer(); }),
      fetch(blobUrl).then((r) => { if (!r.ok) throw new Error(`${blobUrl}: ${r.status}`); return r.arrayBuffer(); }),
    ]);
    const { instance } = await WebAssembly.instantiate(wasm, {});
    return new Mograph(instance.exports, new Uint8Array(blob), wasm.byteLength);
  }

  constructor(x, blobBytes, wasmBytes) {
    // The struct offsets below are those of this C ABI version (capi/include/mograph.h).
    if (x.mograph_abi_version() !== ABI_VERSION) {
      throw new Error(`mograph.wasm has C ABI ${x.mograph_abi_version()}, web/mograph.js was written for ${ABI_VERSION}: build both from one checkout (scripts/build-wasm)`);
    }
    this.x = x;
    this.wasmBytes = wasmBytes;
    this.base = x.mograph_scratch_ptr() >>> 0;
    this.end = this.base + (x.mograph_scratch_len() >>> 0);
    this.next = this.base;
    const bytes = this.alloc(blobBytes.length);
    this.u8().set(blobBytes, bytes);
    const size = x.mograph_blob_size() >>> 0;
    const mem = this.alloc(size);
    const out = this.alloc(4);
    this.check(x.mograph_blob_open(bytes, blobBytes.length, mem, size, out), 'mograph_blob_open');
    this.h = this.dv().getUint32(out, true);
    this.mark = this.next; // everything below stays: blob and handle
    this.joints = x.mograph_blob_joints(this.h);
    this.frames = x.mograph_blob_frames(this.h);
    this.fps = x.mograph_blob_fps(this.h);
    // The floor the takes stand on (m; NaN when they keep their recorded heights).
    this.floorHeight = x.mograph_blob_floor_height(this.h);
    this.blobBytes = blobBytes.length;
    const p = this.alloc(this.joints * 4);
    this.check(x.mograph_blob_parents(this.h, p, this.joints), 'mograph_blob_parents');
    this.parents = Array.from(new Int32Array(x.memory.buffer, p, this.joints));
    this.sequences = [];
    const s = this.alloc(16);
    for (let i = 0; i < x.mograph_blob_sequences(this.h); i++) {
      this.check(x.mograph_blob_sequence(this.h, i, s), 'mograph_blob_sequence');
      const w = new Uint32Array(x.memory.buffer, s, 4);
      this.sequences.push({ first: w[0], frames: w[1] });
    }
    this.next = this.mark;
  }

  u8() { return new Uint8Array(this.x.memory.buffer); }
  dv() { return new DataView(this.x.memory.buffer); }
  alloc(n) {
    u32(n, 'an allocation');
    const at = Math.ceil(this.next / 16) * 16;
    if (at + n > this.end) throw new Error('mograph scratch exhausted');
    this.next = at + n;
    return at;
  }
  check(status, what) {
    if (status !== 0) throw new Error(`${what}: status ${status} (${STATUS[status] || 'unknown'})`);
  }
  putWords(words) { // [[kind, name, value]]: 'u' u32, 'f' f32; a struct of 4-byte fields
    // A u32 field is checked first: setUint32 would keep the low bits of 2**32 + 4.
    words.forEach(([k, name, v]) => { if (k === 'u') u32(v, `option ${name}`); });
    const at = this.alloc(words.length * 4);
    const dv = this.dv();
    words.forEach(([k, , v], i) => (k === 'f' ? dv.setFloat32(at + 4 * i, v, true) : dv.setUint32(at + 4 * i, v, true)));
    return at;
  }
  putFloats(f32) {
    const at = this.alloc(f32.length * 4);
    new Float32Array(this.x.memory.buffer, at, f32.length).set(f32);
    return at;
  }

  /** Database frame `f` as a Float32Array of joints * 3 (x, y, z; metres, Y up). */
  pose(f) {
    u32(f, 'pose: frame');
    const n = this.joints * 3;
    const out = this.alloc(n * 4);
    try {
      this.check(this.x.mograph_blob_pose(this.h, f, out, n), 'mograph_blob_pose');
      return new Float32Array(this.x.memory.buffer.slice(out, out + n * 4));
    } finally { this.next = this.mark; }
  }

  sequenceOf(f) {
    const i = this.sequences.findIndex((s) => f >= s.first && f < s.first + s.frames);
    return { take: i, frame: f - this.sequences[i].first };
  }

  /** Reads `count` MographPath structs at `out` (segments, cost, jumps). */
  readPaths(out, count) {
    const paths = [];
    for (let i = 0; i < count; i++) {
      const p = out + i * PATH_BYTES;
      const w = new Uint32Array(this.x.memory.buffer, p, 34);
      const segments = [];
      for (let s = 0; s < w[32]; s++) segments.push([w[2 * s], w[2 * s + 1]]);
      const cost = new Float32Array(this.x.memory.buffer, p + 132, 1)[0];
      paths.push({ at: p, segments, cost, jumps: segments.length - 1 });
    }
    return paths;
  }

  /**
   * Writes restore options: the runtime's defaults (mograph_restore_options_default), with
   * `r.foot_lock` (bool), `r.knee_rate` (rad/s, Infinity for no limit) and `r.place_end`
   * (bool: end where the end pose stands) when given.
   */
  putRestore(r = {}) {
    const at = this.alloc(RESTORE_BYTES);
    this.check(this.x.mograph_restore_options_default(at), 'mograph_restore_options_default');
    const dv = this.dv();
    // The defaults are 1 and 2 rad/s: anything else there means the layout moved.
    if (dv.getUint32(at + FOOT_LOCK_AT, true) !== 1 || dv.getFloat32(at + KNEE_RATE_AT, true) !== 2) {
      throw new Error('MographRestoreOptions layout is not the one this page was written for');
    }
    if (r.foot_lock !== undefined) dv.setUint32(at + FOOT_LOCK_AT, r.foot_lock ? 1 : 0, true);
    if (r.knee_rate !== undefined) dv.setFloat32(at + KNEE_RATE_AT, r.knee_rate, true);
    if (r.place_end !== undefined) dv.setUint32(at + PLACE_END_AT, r.place_end ? 1 : 0, true);
    return at;
  }

  /**
   * Restores the path at `p` into `frames` frames from pose `sp` (and to `ep`, or 0), with
   * restore options at `ro` (from putRestore).
   */
  restore(p, sp, ep, frames, ro) {
    const x = this.x;
    const n = this.joints * 3;
    const rb = x.mograph_restore_arena_bytes(this.h, p, frames) >>> 0;
    const mark = this.next;
    try {
      const ra = this.alloc(rb);
      const pos = this.alloc(frames * n * 4);
      this.check(x.mograph_restore(this.h, p, sp, ep, n, ro, ra, rb, pos, frames * n), 'mograph_restore');
      return new Float32Array(x.memory.buffer.slice(pos, pos + frames * n * 4));
    } finally { this.next = mark; }
  }

  /**
   * Prediction: up to k futures of `horizon` frames after the observed poses `history`
   * (Float32Array of whole poses, oldest first), each restored from the last observed pose
   * into horizon + 1 frames. Options: the golden file's (tests/golden/src/lib.rs); restore
   * options `r` as for putRestore. The arena gets the optional pose cache too when the
   * scratch has room (same answers, faster).
   */
  predict(history, horizon, k, o, r) {
    const x = this.x;
    const n = this.joints * 3;
    u32(horizon, 'predict: horizon');
    u32(k, 'predict: k', 1);
    if (!history || history.length === 0 || history.length % n !== 0) {
      throw new Error(`predict: history must be whole poses of ${n} floats (${this.joints} joints, x, y, z), got ${history?.length}`);
    }
    try {
      const hp = this.putFloats(history);
      const last = hp + (history.length - n) * 4;
      const ro = this.putRestore(r);
      const opts = this.putWords([
        ['u', 'max_jumps', o.max_jumps], ['u', 'beam', o.beam], ['u', 'start_candidates', o.start_candidates],
        ['u', 'start_pool', o.start_pool], ...searchWords(o.search), ['f', 'alpha', o.alpha],
        ['u', 'min_segment', o.min_segment], ['f', 'max_overlap', o.max_overlap], ['u', 'finished', o.finished],
        ['u', 'spread_pool', o.spread_pool],
      ]);
      const need = x.mograph_prediction_arena_bytes(opts) >>> 0;
      const out = this.alloc(k * PATH_BYTES);
      const found = this.alloc(4);
      const room = this.end - Math.ceil(this.next / 16) * 16;
      const cacheBytes = Math.max(0, Math.min(x.mograph_prediction_cache_bytes(this.h, opts, k) >>> 0, room - need));
      const arenaBytes = need + cacheBytes;
      const arena = this.alloc(arenaBytes);
      const t0 = performance.now();
      this.check(x.mograph_predict(this.h, hp, history.length, horizon, opts, arena, arenaBytes, out, k, found), 'mograph_predict');
      const ms = performance.now() - t0;
      const paths = this.readPaths(out, this.dv().getUint32(found, true));
      for (const p of paths) p.motion = this.restore(p.at, last, 0, horizon + 1, ro);
      return { paths, arenaBytes: need, cacheBytes, ms };
    } finally { this.next = this.mark; }
  }

  /**
   * Completion from `start` to `end` (Float32Array poses) in `frames` frames: up to k paths,
   * each restored to frames. Options: the golden file's (tests/golden/src/lib.rs); restore
   * options `r` as for putRestore.
   */
  complete(start, end, frames, k, o, r) {
    const x = this.x;
    const n = this.joints * 3;
    u32(frames, 'complete: frames');
    u32(k, 'complete: k', 1);
    // The runtime reads n floats at each pose: a shorter array would have it read past it.
    if (start?.length !== n || end?.length !== n) {
      throw new Error(`complete: start and end must be poses of ${n} floats (${this.joints} joints, x, y, z), got ${start?.length} and ${end?.length}`);
    }
    try {
      const sp = this.putFloats(start);
      const ep = this.putFloats(end);
      const ro = this.putRestore(r);
      const opts = this.putWords([
        ['u', 'max_jumps', o.max_jumps], ['u', 'beam', o.beam], ['u', 'start_candidates', o.start_candidates],
        ['u', 'end_candidates', o.end_candidates], ['u', 'candidate_pool', o.candidate_pool],
        ...searchWords(o.search), ['f', 'speed_tolerance', o.speed_tolerance],
        ['u', 'min_segment', o.min_segment], ['f', 'max_overlap', o.max_overlap],
        ['f', 'duration_weight', o.duration_weight], ['u', 'finished', o.finished],
        ['f', 'slide_weight', o.slide_weight || 0], ['f', 'placement_weight', o.placement_weight || 0],
      ]);
      const arenaBytes = x.mograph_completion_arena_bytes(this.h, opts) >>> 0;
      const arena = this.alloc(arenaBytes);
      const out = this.alloc(k * PATH_BYTES);
      const found = this.alloc(4);
      const t0 = performance.now();
      this.check(x.mograph_complete(this.h, sp, ep, n, frames, opts, arena, arenaBytes, out, k, found), 'mograph_complete');
      const ms = performance.now() - t0;
      const paths = this.readPaths(out, this.dv().getUint32(found, true));
      for (const p of paths) p.motion = this.restore(p.at, sp, ep, frames, ro);
      return { paths, arenaBytes, ms };
    } finally { this.next = this.mark; }
  }
}
