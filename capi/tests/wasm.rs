//! The WASM module in the wasmi interpreter, with a fixed memory: pose search, completion
//! (+ restore, + rotation restore) and prediction (+ both restores) on the golden blob, checked against the native
//! runtime (bit for bit: integers and floats alike) and against the golden file (integers
//! exact, floats within its tolerance); a corrupted blob gives an error code.
//!
//! The module is `target/wasm/mograph.wasm` (or `$MOGRAPH_WASM`), built by
//! `scripts/build-wasm` (which this test runs when the file is missing).

use mograph_golden::{
    diff_plans, diff_search, Match, Mode, PathAnswer, PlansAnswer, Query, Restored, Rotated,
    RotationSample, Sample, SearchAnswer,
};
use mograph_runtime::Blob;
use std::path::{Path, PathBuf};
use std::process::Command;
use wasmi::{
    Engine, Instance, Linker, Memory, Module, Store, StoreLimits, StoreLimitsBuilder, Val,
};

/// The module's fixed memory: 64 pages (see capi/build.rs).
const MEMORY_BYTES: usize = 4 * 1024 * 1024;
/// Bytes of a `MographPath` (16 segments of two u32, count, cost).
const PATH_BYTES: u32 = 16 * 8 + 8;
/// Status codes of blob errors (MOGRAPH_STATUS_BLOB_TOO_SHORT ..= BLOB_INVALID).
const BLOB_ERRORS: std::ops::RangeInclusive<i32> = 10..=18;

fn wasm_path() -> PathBuf {
    if let Some(p) = std::env::var_os("MOGRAPH_WASM") {
        return PathBuf::from(p);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let p = root.join("target/wasm/mograph.wasm");
    if !p.exists() {
        let st = Command::new(root.join("scripts/build-wasm"))
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_ENCODED_RUSTFLAGS")
            .env_remove("CARGO_TARGET_DIR")
            .status()
            .expect("run scripts/build-wasm");
        assert!(st.success(), "scripts/build-wasm failed");
    }
    p
}

/// One instance with a bump allocator over the module's scratch region.
struct Wasm {
    store: Store<StoreLimits>,
    instance: Instance,
    memory: Memory,
    scratch: (u32, u32),
    next: u32,
}

impl Wasm {
    fn new(bytes: &[u8]) -> Wasm {
        let engine = Engine::default();
        let module = Module::new(&engine, bytes).expect("valid module");
        assert_eq!(module.imports().count(), 0, "the module imports nothing");
        let limits = StoreLimitsBuilder::new()
            .memory_size(MEMORY_BYTES)
            .memories(1)
            .build();
        let mut store = Store::new(&engine, limits);
        store.limiter(|l| l);
        let linker = <Linker<StoreLimits>>::new(&engine);
        let instance = linker
            .instantiate(&mut store, &module)
            .expect("instantiate")
            .start(&mut store)
            .expect("start");
        let memory = instance.get_memory(&store, "memory").expect("memory");
        let mut w = Wasm {
            store,
            instance,
            memory,
            scratch: (0, 0),
            next: 0,
        };
        let ptr = w.call("mograph_scratch_ptr", &[]).i32().unwrap() as u32;
        let len = w.call("mograph_scratch_len", &[]).i32().unwrap() as u32;
        w.scratch = (ptr, len);
        w.next = ptr;
        w
    }

    fn call(&mut self, name: &str, args: &[i64]) -> Val {
        let f = self
            .instance
            .get_func(&self.store, name)
            .unwrap_or_else(|| panic!("export {name}"));
        let ty = f.ty(&self.store);
        let inputs: Vec<Val> = args
            .iter()
            .zip(ty.params())
            .map(|(a, t)| match t {
                wasmi::core::ValType::I32 => Val::I32(*a as i32),
                wasmi::core::ValType::I64 => Val::I64(*a),
                other => panic!("{name}: parameter type {other:?}"),
            })
            .collect();
        assert_eq!(inputs.len(), ty.params().len(), "{name}: arity");
        let mut out = vec![Val::I32(0); ty.results().len()];
        f.call(&mut self.store, &inputs, &mut out)
            .unwrap_or_else(|e| panic!("{name} trapped: {e}"));
        out.into_iter().next().unwrap_or(Val::I32(0))
    }

    fn status(&mut self, name: &str, args: &[i64]) -> i32 {
        self.call(name, args).i32().expect("status")
    }

    fn ok(&mut self, name: &str, args: &[i64]) {
        let s = self.status(name, args);
        assert_eq!(s, 0, "{name} returned status {s}");
    }

    /// Reserves `len` bytes in scratch (16-byte aligned).
    fn alloc(&mut self, len: usize) -> u32 {
        let at = self.next.div_ceil(16) * 16;
        let end = at as u64 + len as u64;
        assert!(
            end <= (self.scratch.0 + self.scratch.1) as u64,
            "scratch exhausted"
        );
        self.next = end as u32;
        at
    }

    fn reset(&mut self, to: u32) {
        self.next = to;
    }

    fn write(&mut self, at: u32, bytes: &[u8]) {
        self.memory
            .write(&mut self.store, at as usize, bytes)
            .expect("write");
    }

    fn read(&self, at: u32, len: usize) -> Vec<u8> {
        let mut b = vec![0u8; len];
        self.memory
            .read(&self.store, at as usize, &mut b)
            .expect("read");
        b
    }

    fn put_words(&mut self, words: &[u32]) -> u32 {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let at = self.alloc(bytes.len());
        self.write(at, &bytes);
        at
    }

    fn put_points(&mut self, p: &[[f32; 3]]) -> u32 {
        let w: Vec<u32> = p.iter().flatten().map(|v| v.to_bits()).collect();
        self.put_words(&w)
    }

    fn words(&self, at: u32, n: usize) -> Vec<u32> {
        self.read(at, n * 4)
            .chunks(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    fn u32_at(&self, at: u32) -> u32 {
        self.words(at, 1)[0]
    }

    /// Copies a blob into scratch and opens it; returns the handle or the status.
    fn open(&mut self, blob: &[u8]) -> Result<u32, i32> {
        let size = self.call("mograph_blob_size", &[]).i32().unwrap() as usize;
        let bytes = self.alloc(blob.len());
        self.write(bytes, blob);
        let mem = self.alloc(size);
        let out = self.alloc(4);
        match self.status(
            "mograph_blob_open",
            &[
                bytes as i64,
                blob.len() as i64,
                mem as i64,
                size as i64,
                out as i64,
            ],
        ) {
            0 => Ok(self.u32_at(out)),
            s => Err(s),
        }
    }
}

fn mode_words(m: Mode) -> [u32; 3] {
    match m {
        Mode::Exact => [0, 0, 0],
        Mode::Hashed { probes, rerank } => [1, probes as u32, rerank as u32],
    }
}

fn f(v: f32) -> u32 {
    v.to_bits()
}

/// Reads `n` paths at `at`.
fn read_paths(w: &Wasm, at: u32, n: usize) -> Vec<PathAnswer> {
    (0..n)
        .map(|i| {
            let v = w.words(at + i as u32 * PATH_BYTES, PATH_BYTES as usize / 4);
            let count = v[32] as usize;
            let segments: Vec<[u32; 2]> = (0..count).map(|s| [v[2 * s], v[2 * s + 1]]).collect();
            PathAnswer {
                natural_frames: segments.iter().map(|[a, b]| b - a + 1).sum(),
                jumps: count as u32 - 1,
                segments,
                cost: f32::from_bits(v[33]),
            }
        })
        .collect()
}

/// `r` as a `MographRestoreOptions` in the module's memory.
fn restore_options(w: &mut Wasm, r: mograph_golden::RestoreOpts) -> u32 {
    w.put_words(&[
        r.blend as u32,
        f(r.smooth_sigma),
        r.smooth_radius as u32,
        r.transition.code(),
        r.foot_lock as u32,
        f(r.contact_height),
        f(r.contact_speed),
        r.lock_blend as u32,
        f(r.lock_radius),
        r.foot_lock_rotations as u32,
        f(r.knee_rate),
        r.place_end as u32,
    ])
}

/// Restores path 0 at `paths` in the module as the source skeleton's rotations and samples
/// it like the golden file does (`None` for a blob without rotations).
#[allow(clippy::too_many_arguments)]
fn rotate(
    w: &mut Wasm,
    blob: u32,
    paths: u32,
    start: u32,
    end: Option<u32>,
    joints: usize,
    frames: u32,
    r: mograph_golden::RestoreOpts,
) -> Option<Rotated> {
    let b = blob as i64;
    let sources = w.call("mograph_blob_source_joints", &[b]).i32().unwrap() as usize;
    let slots = w
        .call("mograph_blob_translation_slots", &[b])
        .i32()
        .unwrap() as usize;
    if sources == 0 {
        return None;
    }
    let mark = w.next;
    let arena_bytes = w
        .call(
            "mograph_rotation_restore_arena_bytes",
            &[b, paths as i64, frames as i64],
        )
        .i32()
        .unwrap() as usize;
    let arena = w.alloc(arena_bytes);
    let opts = restore_options(w, r);
    let (nq, nt) = (frames as usize * sources * 4, frames as usize * slots * 3);
    let (q, t) = (w.alloc(nq * 4), w.alloc(nt * 4));
    w.ok(
        "mograph_restore_rotations",
        &[
            b,
            paths as i64,
            start as i64,
            end.map_or(0, |e| e as i64),
            (joints * 3) as i64,
            0, // no start rotations
            0, // no end rotations
            0,
            opts as i64,
            arena as i64,
            arena_bytes as i64,
            q as i64,
            nq as i64,
            t as i64,
            nt as i64,
        ],
    );
    let (qv, tv) = (w.words(q, nq), w.words(t, nt));
    w.reset(mark);
    let floats = |v: &[u32], at: usize, n: usize| -> Vec<f32> {
        v[at..at + n].iter().map(|x| f32::from_bits(*x)).collect()
    };
    Some(Rotated {
        frames,
        arena_bytes,
        joints: sources,
        slots,
        samples: mograph_golden::sample_frames(frames)
            .into_iter()
            .map(|fr| {
                let fr_ = fr as usize;
                RotationSample {
                    frame: fr,
                    rotations: floats(&qv, fr_ * sources * 4, sources * 4)
                        .chunks(4)
                        .map(|c| [c[0], c[1], c[2], c[3]])
                        .collect(),
                    translations: floats(&tv, fr_ * slots * 3, slots * 3)
                        .chunks(3)
                        .map(|c| [c[0], c[1], c[2]])
                        .collect(),
                }
            })
            .collect(),
    })
}

/// Restores path 0 at `paths` in the module and samples it like the golden file does.
#[allow(clippy::too_many_arguments)]
fn restore(
    w: &mut Wasm,
    blob: u32,
    paths: u32,
    start: u32,
    end: Option<u32>,
    joints: usize,
    frames: u32,
    r: mograph_golden::RestoreOpts,
) -> Restored {
    let mark = w.next;
    let arena_bytes = w
        .call(
            "mograph_restore_arena_bytes",
            &[blob as i64, paths as i64, frames as i64],
        )
        .i32()
        .unwrap() as usize;
    let arena = w.alloc(arena_bytes);
    let opts = restore_options(w, r);
    let n = frames as usize * joints * 3;
    let out = w.alloc(n * 4);
    w.ok(
        "mograph_restore",
        &[
            blob as i64,
            paths as i64,
            start as i64,
            end.map_or(0, |e| e as i64),
            (joints * 3) as i64,
            opts as i64,
            arena as i64,
            arena_bytes as i64,
            out as i64,
            n as i64,
        ],
    );
    let v = w.words(out, n);
    w.reset(mark);
    Restored {
        frames,
        arena_bytes,
        samples: mograph_golden::sample_frames(frames)
            .into_iter()
            .map(|fr| Sample {
                frame: fr,
                pose: (0..joints)
                    .map(|j| {
                        let b = (fr as usize * joints + j) * 3;
                        [
                            f32::from_bits(v[b]),
                            f32::from_bits(v[b + 1]),
                            f32::from_bits(v[b + 2]),
                        ]
                    })
                    .collect(),
            })
            .collect(),
    }
}

/// Runs one golden query in the module; returns it with the module's answer filled in.
fn run_in_wasm(w: &mut Wasm, blob: u32, joints: usize, q: &Query) -> Query {
    let mark = w.next;
    let mut q = q.clone();
    let pose_len = (joints * 3) as i64;
    match &mut q {
        Query::PoseSearch {
            pose,
            mode,
            results,
            arena_bytes,
            answer,
            ..
        } => {
            let p = w.put_points(pose);
            let s = w.put_words(&mode_words(*mode));
            *arena_bytes = w
                .call("mograph_pose_search_arena_bytes", &[s as i64])
                .i32()
                .unwrap() as usize;
            let arena = w.alloc(*arena_bytes);
            let out = w.alloc(*results * 8);
            let count = w.alloc(4);
            w.ok(
                "mograph_pose_search",
                &[
                    blob as i64,
                    p as i64,
                    pose_len,
                    s as i64,
                    arena as i64,
                    *arena_bytes as i64,
                    out as i64,
                    *results as i64,
                    count as i64,
                ],
            );
            let n = w.u32_at(count) as usize;
            let v = w.words(out, 2 * n);
            *answer = SearchAnswer {
                matches: (0..n)
                    .map(|i| Match {
                        frame: v[2 * i],
                        distance: f32::from_bits(v[2 * i + 1]),
                    })
                    .collect(),
            };
        }
        Query::Completion {
            start,
            end,
            frames,
            k,
            options: o,
            restore: r,
            arena_bytes,
            answer,
            ..
        } => {
            let sp = w.put_points(start);
            let ep = w.put_points(end);
            let m = mode_words(o.search);
            let opts = w.put_words(&[
                o.max_jumps as u32,
                o.beam as u32,
                o.start_candidates as u32,
                o.end_candidates as u32,
                o.candidate_pool as u32,
                m[0],
                m[1],
                m[2],
                f(o.speed_tolerance),
                o.min_segment as u32,
                f(o.max_overlap),
                f(o.duration_weight),
                o.finished,
                f(o.slide_weight),
                f(o.placement_weight),
            ]);
            *arena_bytes = w
                .call(
                    "mograph_completion_arena_bytes",
                    &[blob as i64, opts as i64],
                )
                .i32()
                .unwrap() as usize;
            let arena = w.alloc(*arena_bytes);
            let out = w.alloc(*k * PATH_BYTES as usize);
            let found = w.alloc(4);
            let args = |arena_len: usize| {
                [
                    blob as i64,
                    sp as i64,
                    ep as i64,
                    pose_len,
                    *frames as i64,
                    opts as i64,
                    arena as i64,
                    arena_len as i64,
                    out as i64,
                    *k as i64,
                    found as i64,
                ]
            };
            // Too small an arena is an error code, not a trap.
            assert_eq!(
                w.status("mograph_complete", &args(*arena_bytes / 2)),
                20,
                "half arena"
            );
            w.ok("mograph_complete", &args(*arena_bytes));
            let n = w.u32_at(found) as usize;
            answer.paths = read_paths(w, out, n);
            answer.restored =
                (n > 0).then(|| restore(w, blob, out, sp, Some(ep), joints, *frames, *r));
            answer.rotated = if n > 0 {
                rotate(w, blob, out, sp, Some(ep), joints, *frames, *r)
            } else {
                None
            };
        }
        Query::Prediction {
            history,
            horizon,
            k,
            options: o,
            restore: r,
            arena_bytes,
            answer,
            ..
        } => {
            let hp = w.put_points(history);
            let m = mode_words(o.search);
            let opts = w.put_words(&[
                o.max_jumps as u32,
                o.beam as u32,
                o.start_candidates as u32,
                o.start_pool as u32,
                m[0],
                m[1],
                m[2],
                f(o.alpha),
                o.min_segment as u32,
                f(o.max_overlap),
                o.finished,
                o.spread_pool as u32,
            ]);
            *arena_bytes = w
                .call("mograph_prediction_arena_bytes", &[opts as i64])
                .i32()
                .unwrap() as usize;
            let arena = w.alloc(*arena_bytes);
            let out = w.alloc(*k * PATH_BYTES as usize);
            let found = w.alloc(4);
            w.ok(
                "mograph_predict",
                &[
                    blob as i64,
                    hp as i64,
                    (history.len() * 3) as i64,
                    *horizon as i64,
                    opts as i64,
                    arena as i64,
                    *arena_bytes as i64,
                    out as i64,
                    *k as i64,
                    found as i64,
                ],
            );
            let n = w.u32_at(found) as usize;
            answer.paths = read_paths(w, out, n);
            let last = hp + ((history.len() - joints) * 12) as u32;
            answer.restored =
                (n > 0).then(|| restore(w, blob, out, last, None, joints, *horizon + 1, *r));
            answer.rotated = if n > 0 {
                rotate(w, blob, out, last, None, joints, *horizon + 1, *r)
            } else {
                None
            };
        }
    }
    w.reset(mark);
    q
}

/// Bitwise equality of everything a query holds (floats by bits).
fn bits_equal(a: &Query, b: &Query) -> bool {
    serde_json::to_string(a).unwrap() == serde_json::to_string(b).unwrap()
}

#[test]
fn wasm_module_answers_the_golden_queries_like_the_native_runtime() {
    let module = std::fs::read(wasm_path()).expect("the .wasm (scripts/build-wasm)");
    println!("mograph.wasm: {} bytes", module.len());
    let mut w = Wasm::new(&module);

    // Fixed memory: min = max, and growing fails.
    let ty = w.memory.ty(&w.store);
    assert_eq!(u32::from(ty.initial_pages()) as usize * 65536, MEMORY_BYTES);
    assert_eq!(
        ty.maximum_pages().map(u32::from),
        Some(ty.initial_pages().into())
    );
    assert!(w.memory.grow(&mut w.store, 1).is_err(), "memory grew");

    let g = mograph_golden::load();
    let bytes = mograph_golden::blob_bytes(&g);
    let native_blob = Blob::open(&bytes).unwrap();
    let blob = w.open(&bytes).expect("golden blob opens in wasm");
    let joints = w.call("mograph_blob_joints", &[blob as i64]).i32().unwrap() as usize;
    assert_eq!(joints, g.joints);
    let frames = w.call("mograph_blob_frames", &[blob as i64]).i32().unwrap() as usize;
    assert_eq!(frames, g.frames);

    // A database pose read through the module equals the native one bit for bit.
    let out = w.alloc(joints * 12);
    w.ok(
        "mograph_blob_pose",
        &[blob as i64, 500, out as i64, (joints * 3) as i64],
    );
    let mut native = vec![[0.0f32; 3]; joints];
    native_blob.pose(500, &mut native).unwrap();
    let got = w.words(out, joints * 3);
    assert!(native
        .iter()
        .flatten()
        .zip(&got)
        .all(|(a, b)| a.to_bits() == *b));

    // A character's pose (stored rotations, turned and moved as an engine's would be) into
    // a query pose: the module's forward kinematics equals the native job's bit for bit.
    let rot = native_blob
        .rotations()
        .expect("the golden blob keeps rotations");
    let turn = [0.8f32, 0.0, 0.6, 0.0];
    for f in [0usize, 333, 777, frames - 1] {
        let mut q = vec![[0.0f32; 4]; rot.joints()];
        rot.frame(f, &mut q).unwrap();
        q[0] = mograph_runtime::rotations::quat::mul(turn, q[0]);
        let mut tr: Vec<[f32; 3]> = (0..rot.translation_slots())
            .map(|k| rot.translation(f, k).unwrap())
            .collect();
        tr[0][0] += 2.5;
        let mut native = vec![[0.0f32; 3]; joints];
        mograph_runtime::rotations::SourcePoseJob {
            blob: &native_blob,
            rotations: &q,
            translations: &tr,
            offset_set: native_blob.rest_offset_set(f as u32).unwrap(),
            out: &mut native,
        }
        .run()
        .unwrap();
        let mark = w.next;
        let qw: Vec<u32> = q.iter().flatten().map(|v| v.to_bits()).collect();
        let q_at = w.put_words(&qw);
        let t_at = w.put_points(&tr);
        let out = w.alloc(joints * 12);
        w.ok(
            "mograph_source_pose",
            &[
                blob as i64,
                q_at as i64,
                qw.len() as i64,
                t_at as i64,
                (tr.len() * 3) as i64,
                f as i64,
                out as i64,
                (joints * 3) as i64,
            ],
        );
        let got = w.words(out, joints * 3);
        w.reset(mark);
        assert!(
            native
                .iter()
                .flatten()
                .zip(&got)
                .all(|(a, b)| a.to_bits() == *b),
            "source pose of frame {f}: wasm and native differ in some bit"
        );
    }

    let mut failures = Vec::new();
    for q in &g.queries {
        let wasm = run_in_wasm(&mut w, blob, joints, q);
        let mut native = q.clone();
        mograph_golden::answer(&native_blob, &mut native);
        if !bits_equal(&wasm, &native) {
            failures.push(format!(
                "{}: wasm and native answers differ in some bit",
                q.name()
            ));
        }
        let d = match (q, &wasm) {
            (Query::PoseSearch { answer: e, .. }, Query::PoseSearch { answer: a, .. }) => {
                diff_search(q.name(), e, a, g.tolerance)
            }
            (Query::Completion { answer: e, .. }, Query::Completion { answer: a, .. })
            | (Query::Prediction { answer: e, .. }, Query::Prediction { answer: a, .. }) => {
                diff_plans(q.name(), e, a, g.tolerance)
            }
            _ => unreachable!(),
        };
        failures.extend(d);
        let summary = match &wasm {
            Query::PoseSearch { answer, .. } => format!("best frame {}", answer.matches[0].frame),
            Query::Completion { answer, .. } | Query::Prediction { answer, .. } => {
                let PlansAnswer { paths, rotated, .. } = answer;
                let joints = rotated.as_ref().map_or(0, |r| r.joints);
                format!(
                    "{} paths, best cost {}, its rotations of {joints} source joints",
                    paths.len(),
                    paths[0].cost
                )
            }
        };
        println!("{}: {summary}", q.name());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn wasm_module_refuses_corrupted_blobs_with_an_error_code() {
    let module = std::fs::read(wasm_path()).expect("the .wasm (scripts/build-wasm)");
    let g = mograph_golden::load();
    let bytes = mograph_golden::blob_bytes(&g);
    let mut w = Wasm::new(&module);
    let mark = w.next;
    let n = bytes.len();
    for at in [0, 9, 14, 18, 25, 100, n / 3, n / 2, n - 1] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5a;
        let s = w.open(&bad).expect_err("corrupted blob opened");
        assert!(BLOB_ERRORS.contains(&s), "byte {at}: status {s}");
        w.reset(mark);
    }
    let s = w.open(&bytes[..n / 2]).expect_err("truncated blob opened");
    assert!(BLOB_ERRORS.contains(&s), "truncated: status {s}");
    w.reset(mark);
    // Every status has a message in the module's memory.
    for code in [0, 1, 14, 20, 24, 99] {
        let p = w.call("mograph_error_message", &[code]).i32().unwrap() as u32;
        let text = w.read(p, 80);
        let len = text.iter().position(|&b| b == 0).expect("NUL-terminated");
        assert!(len > 1, "empty message for {code}");
    }
    // The handle of a valid blob still works after all that.
    let blob = w.open(&bytes).expect("opens");
    assert_eq!(
        w.call("mograph_blob_joints", &[blob as i64]).i32(),
        Some(17)
    );
}

/// Every Rust panic site the optimizer keeps stores its `Location` (file, line, column) in
/// the module's data, so a file name of this project in the module is a panic path in its
/// code that the compiler could not prove unreachable (a `copy_from_slice` length check, a
/// `chunks_exact` zero-size check, ...). The module is stripped (no names or debug info),
/// so nothing else puts file names there. What remains comes from dependencies: core's sort
/// and slice iterators, crc32fast, libm and postcard (BENCHMARKS.md, *Panic sites in the
/// WASM module*).
#[test]
fn wasm_module_holds_no_panic_location_in_the_projects_code() {
    let module = std::fs::read(wasm_path()).expect("the .wasm (scripts/build-wasm)");
    let mut found = Vec::new();
    for dir in ["runtime/src/", "capi/src/"] {
        let pat = dir.as_bytes();
        for at in
            (0..module.len().saturating_sub(pat.len())).filter(|&i| module[i..].starts_with(pat))
        {
            let name: Vec<u8> = module[at..]
                .iter()
                .take_while(|b| b.is_ascii_alphanumeric() || b"/_.".contains(b))
                .copied()
                .collect();
            found.push(String::from_utf8_lossy(&name).into_owned());
        }
    }
    assert!(
        found.is_empty(),
        "panic locations in the module (find them with the line and column that follow each \
         name in the data section; replace the check with one the compiler can remove): {found:?}"
    );
}
