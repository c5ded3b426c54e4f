//! Runs every query of [`crate::queries`] in one arena and prints the protocol lines.

use crate::config::{self, COMPLETE_K, HISTORY, PREDICT_K, SEARCH_HASHED, SEARCH_K};
use crate::protocol::{
    error_code, floats_hash, frames_hash, sampled_frames, Bits, ERR_ARENA_BUDGET, ERR_QUERY_FRAME,
    VERSION,
};
use crate::queries::{self, COMPLETIONS, PREDICTIONS, SEARCHES};
use core::fmt::Write;
use mograph_runtime::blob::{SectionKind, MAX_JOINTS};
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::rotations::{RotationRestoreJob, SourcePoseJob};
use mograph_runtime::search::{
    CompletionJob, PathPlan, PoseMatch, PoseSearchJob, PredictionJob, SearchMode,
};
use mograph_runtime::{Arena, Blob, Error};

/// A time source for the `TIME`-like fields (ticks; the firmware says what a tick is).
pub trait Clock {
    /// Ticks since some fixed point.
    fn ticks(&mut self) -> u64;
}

/// Why [`run`] stopped early; the `ERROR` line has been printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Failure {
    /// The protocol's error code.
    pub code: u32,
}

/// What a successful run measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Largest `Arena::used` of any job.
    pub arena_peak: usize,
}

pub(crate) struct Ctx<'w, W: Write, C: Clock> {
    pub(crate) out: &'w mut W,
    pub(crate) clock: &'w mut C,
    pub(crate) peak: usize,
}

impl<W: Write, C: Clock> Ctx<'_, W, C> {
    pub(crate) fn fail(&mut self, job: &str, e: Error) -> Failure {
        let code = error_code(&e);
        let _ = writeln!(self.out, "ERROR {code} {job} {e}");
        Failure { code }
    }

    pub(crate) fn job(&mut self, name: &str, q: usize, planned: usize, used: usize) {
        self.peak = self.peak.max(used);
        let _ = writeln!(self.out, "JOB {name} {q} {planned} {used}");
    }
}

/// Opens `bytes`, answers every query with `arena` as the only working memory, and prints
/// the protocol lines (but not the firmware-only `STACK`/`STATIC`/`RAM`/`END`).
pub fn run<W: Write, C: Clock>(
    bytes: &[u8],
    arena: &mut [u8],
    out: &mut W,
    clock: &mut C,
) -> Result<Summary, Failure> {
    let mut cx = Ctx {
        out,
        clock,
        peak: 0,
    };
    let blob = open(&mut cx, bytes)?;
    let needed = config::arena_needed(&blob);
    check_arena(&mut cx, needed, arena.len())?;
    searches(&mut cx, &blob, arena)?;
    completions(&mut cx, &blob, arena)?;
    predictions(&mut cx, &blob, arena)?;
    let _ = writeln!(cx.out, "ARENA peak {} {}", cx.peak, arena.len());
    Ok(Summary {
        arena_peak: cx.peak,
    })
}

/// Prints `FW`, opens and validates the blob, prints `BLOB` and `OPEN`.
pub(crate) fn open<'b, W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    bytes: &'b [u8],
) -> Result<Blob<'b>, Failure> {
    let _ = writeln!(cx.out, "FW mograph-firmware-sim {VERSION}");
    let t0 = cx.clock.ticks();
    let blob = match Blob::open(bytes) {
        Ok(b) => b,
        Err(e) => return Err(cx.fail("open", Error::Blob(e))),
    };
    let t1 = cx.clock.ticks();
    let h = blob.header();
    let has_net = h
        .sections
        .iter()
        .any(|s| s.kind == SectionKind::TRANSITION_NET);
    let _ = writeln!(
        cx.out,
        "BLOB {} {} {} {} {} {} {} {} {}",
        blob.len(),
        blob.frames(),
        blob.nodes(),
        blob.edge_count(),
        blob.joints(),
        blob.sequence_count(),
        Bits(blob.fps()),
        blob.index().is_some() as u8,
        has_net as u8
    );
    let _ = writeln!(cx.out, "OPEN {}", t1 - t0);
    Ok(blob)
}

/// Prints `ARENA plan`; fails when the arena is smaller than the largest job needs.
pub(crate) fn check_arena<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    needed: usize,
    capacity: usize,
) -> Result<(), Failure> {
    let _ = writeln!(cx.out, "ARENA plan {needed} {capacity}");
    if needed > capacity {
        let _ = writeln!(
            cx.out,
            "ERROR {ERR_ARENA_BUDGET} plan arena needs {needed} bytes, has {capacity}"
        );
        return Err(Failure {
            code: ERR_ARENA_BUDGET,
        });
    }
    Ok(())
}

pub(crate) fn bad_frame() -> Failure {
    Failure {
        code: ERR_QUERY_FRAME,
    }
}

/// The blob's joint count, which `Blob::open` keeps within `MAX_JOINTS`, the length of
/// the fixed pose buffers below; the `min` says so to the compiler, so slicing a buffer
/// to it leaves no panic path in the firmware.
fn pose_joints(blob: &Blob) -> usize {
    blob.joints().min(MAX_JOINTS)
}

fn searches<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    blob: &Blob,
    arena: &mut [u8],
) -> Result<(), Failure> {
    let j = pose_joints(blob);
    let mut pose = [[0.0f32; 3]; MAX_JOINTS];
    for (q, sq) in SEARCHES.iter().enumerate() {
        let f = queries::frame(blob, sq.at).ok_or_else(bad_frame)?;
        queries::pose(blob, f, q as u32, &mut pose).ok_or_else(bad_frame)?;
        for (name, mode) in [("exact", SearchMode::Exact), ("hashed", SEARCH_HASHED)] {
            let mut found = [PoseMatch::default(); SEARCH_K];
            let mut a = Arena::new(arena);
            let n = PoseSearchJob {
                blob,
                pose: &pose[..j],
                mode,
                out: &mut found,
            }
            .run(&mut a)
            .map_err(|e| cx.fail(name, e))?;
            for (rank, m) in found.iter().take(n).enumerate() {
                let _ = writeln!(
                    cx.out,
                    "MATCH {q} {name} {rank} {} {}",
                    m.frame,
                    Bits(m.distance)
                );
            }
            let used = a.used();
            cx.job(name, q, PoseSearchJob::arena_bytes(mode), used);
        }
    }
    Ok(())
}

pub(crate) fn print_plan<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    kind: &str,
    q: usize,
    k: usize,
    p: &PathPlan,
) {
    let _ = write!(
        cx.out,
        "PATH {kind} {q} {k} {} {} {}",
        Bits(p.cost),
        p.jumps(),
        p.frames()
    );
    for s in p.segments() {
        let _ = write!(cx.out, " {}-{}", s.first, s.last);
    }
    let _ = writeln!(cx.out);
}

/// Restores `plan` into `frames` frames carved from `arena` and prints `FRAMES`/`POSE`.
///
/// This is where the transition network plugs in: once the blob carries a
/// `TRANSITION_NET` section and the runtime's restore can use it, the jump frames are filled
/// by the network instead of the blend (its arena need joins `config::arena_needed`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn restore<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    blob: &Blob,
    arena: &mut [u8],
    kind: &str,
    q: usize,
    k: usize,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: usize,
    options: RestoreOptions,
    samples: &[usize],
) -> Result<(), Failure> {
    let j = blob.joints();
    let mut a = Arena::new(arena);
    let out = a
        .take::<[f32; 3]>(frames * j)
        .map_err(|e| cx.fail("restore", e))?;
    let t0 = cx.clock.ticks();
    RestoreJob {
        blob,
        plan,
        start,
        end,
        options,
        out,
    }
    .run(&mut a)
    .map_err(|e| cx.fail("restore", e))?;
    let t1 = cx.clock.ticks();
    let planned = config::out_bytes(blob, frames)
        + RestoreJob::arena_bytes(blob, plan.frames() as usize, frames);
    let used = a.used();
    cx.job("restore", q, planned, used);
    let _ = writeln!(
        cx.out,
        "FRAMES {kind} {q} {k} {frames} 0x{:08x} {}",
        frames_hash(out),
        t1 - t0
    );
    for &f in samples {
        let _ = write!(cx.out, "POSE {kind} {q} {k} {f}");
        for v in out.get(f * j..(f + 1) * j).unwrap_or(&[]).iter().flatten() {
            let _ = write!(cx.out, " {}", Bits(*v));
        }
        let _ = writeln!(cx.out);
    }
    if blob.rotations().is_some() {
        let path = Path {
            kind,
            q,
            k,
            plan,
            start,
            end,
        };
        rotations(cx, blob, arena, &path, frames, options, samples)?;
    }
    Ok(())
}

/// One restored result, as the `ROTATIONS`/`ROT` lines name it.
struct Path<'a> {
    kind: &'a str,
    q: usize,
    k: usize,
    plan: &'a PathPlan,
    start: &'a [[f32; 3]],
    end: Option<&'a [[f32; 3]]>,
}

/// Restores `path`'s source-skeleton rotations in a fresh arena (the positions have been
/// printed) and prints `ROTATIONS` (hashes of every rotation and translation) and, per
/// sampled frame, `ROT` (the root translation and every joint's rotation).
fn rotations<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    blob: &Blob,
    arena: &mut [u8],
    path: &Path,
    frames: usize,
    options: RestoreOptions,
    samples: &[usize],
) -> Result<(), Failure> {
    let Some(rot) = blob.rotations() else {
        return Ok(());
    };
    let (s, slots) = (rot.joints(), rot.translation_slots());
    let Path { kind, q, k, .. } = *path;
    let mut a = Arena::new(arena);
    let quats = a
        .take::<[f32; 4]>(frames * s)
        .map_err(|e| cx.fail("rotations", e))?;
    let trans = a
        .take::<[f32; 3]>(frames * slots)
        .map_err(|e| cx.fail("rotations", e))?;
    let t0 = cx.clock.ticks();
    RotationRestoreJob {
        blob,
        plan: path.plan,
        start: path.start,
        end: path.end,
        start_rotations: None,
        end_rotations: None,
        options,
        out_rotations: quats,
        out_translations: trans,
    }
    .run(&mut a)
    .map_err(|e| cx.fail("rotations", e))?;
    let t1 = cx.clock.ticks();
    let planned = config::rotation_restore_bytes(blob, path.plan.frames() as usize, frames);
    let used = a.used();
    cx.job("rotations", q, planned, used);
    let _ = writeln!(
        cx.out,
        "ROTATIONS {kind} {q} {k} {frames} 0x{:08x} 0x{:08x} {}",
        floats_hash(quats.iter().flatten()),
        floats_hash(trans.iter().flatten()),
        t1 - t0
    );
    for &f in samples {
        let _ = write!(cx.out, "ROT {kind} {q} {k} {f}");
        let root = trans.get(f * slots).into_iter().flatten();
        let joints = quats
            .get(f * s..(f + 1) * s)
            .unwrap_or(&[])
            .iter()
            .flatten();
        for v in root.chain(joints) {
            let _ = write!(cx.out, " {}", Bits(*v));
        }
        let _ = writeln!(cx.out);
    }
    // The same frames back into canonical poses, as an engine turns its character's pose
    // into a query (`SRC`: the pose's floats).
    let set = path
        .plan
        .segments()
        .first()
        .and_then(|seg| blob.rest_offset_set(seg.first))
        .unwrap_or(0);
    let mut pose = [[0.0f32; 3]; MAX_JOINTS];
    let j = pose_joints(blob);
    for &f in samples {
        let (Some(rotations), Some(translations)) = (
            quats.get(f * s..(f + 1) * s),
            trans.get(f * slots..(f + 1) * slots),
        ) else {
            continue;
        };
        SourcePoseJob {
            blob,
            rotations,
            translations,
            offset_set: set,
            out: &mut pose[..j],
        }
        .run()
        .map_err(|e| cx.fail("source pose", e))?;
        let _ = write!(cx.out, "SRC {kind} {q} {k} {f}");
        for v in pose[..j].iter().flatten() {
            let _ = write!(cx.out, " {}", Bits(*v));
        }
        let _ = writeln!(cx.out);
    }
    Ok(())
}

fn completions<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    blob: &Blob,
    arena: &mut [u8],
) -> Result<(), Failure> {
    let j = pose_joints(blob);
    let options = config::completion_options();
    // Restore runs with the default `Transition::Auto`: the blob's network when it has one.
    let how = if blob.transition_net().is_some() {
        "network"
    } else {
        "blend"
    };
    let _ = writeln!(cx.out, "TRANSITIONS {how}");
    let mut start = [[0.0f32; 3]; MAX_JOINTS];
    let mut end = [[0.0f32; 3]; MAX_JOINTS];
    for (q, cq) in COMPLETIONS.iter().enumerate() {
        let fs = queries::frame(blob, cq.start).ok_or_else(bad_frame)?;
        let fe = queries::frame(blob, cq.end).ok_or_else(bad_frame)?;
        let v = 10 + 2 * q as u32;
        queries::pose(blob, fs, v, &mut start).ok_or_else(bad_frame)?;
        queries::pose(blob, fe, v + 1, &mut end).ok_or_else(bad_frame)?;
        let frames = cq.frames.min(config::MAX_COMPLETE_FRAMES);
        let mut plans = [PathPlan::default(); COMPLETE_K];
        let mut a = Arena::new(arena);
        let t0 = cx.clock.ticks();
        let n = CompletionJob {
            blob,
            start: &start[..j],
            end: &end[..j],
            frames,
            options,
            out: &mut plans,
        }
        .run(&mut a)
        .map_err(|e| cx.fail("complete", e))?;
        let t1 = cx.clock.ticks();
        let used = a.used();
        cx.job(
            "complete",
            q,
            CompletionJob::arena_bytes(blob, &options),
            used,
        );
        let _ = writeln!(cx.out, "COMPLETE {q} {n} {frames} {}", t1 - t0);
        for (k, p) in plans.iter().take(n).enumerate() {
            print_plan(cx, "complete", q, k, p);
        }
        for (k, p) in plans.iter().take(n).enumerate() {
            restore(
                cx,
                blob,
                arena,
                "complete",
                q,
                k,
                p,
                &start[..j],
                Some(&end[..j]),
                frames as usize,
                RestoreOptions::default(),
                &sampled_frames(frames as usize),
            )?;
        }
    }
    Ok(())
}

fn predictions<W: Write, C: Clock>(
    cx: &mut Ctx<W, C>,
    blob: &Blob,
    arena: &mut [u8],
) -> Result<(), Failure> {
    let j = pose_joints(blob);
    let options = config::prediction_options();
    let mut last = [[0.0f32; 3]; MAX_JOINTS];
    for (q, pq) in PREDICTIONS.iter().enumerate() {
        let fl = queries::frame(blob, pq.last).ok_or_else(bad_frame)?;
        let horizon = pq.horizon.min(config::MAX_HORIZON);
        let v = 20 + q as u32;
        let mut plans = [PathPlan::default(); PREDICT_K];
        let mut a = Arena::new(arena);
        // The observed frames live in the arena too, ahead of the job's own scratch.
        let hist = a
            .take::<[f32; 3]>(HISTORY * j)
            .map_err(|e| cx.fail("predict", e))?;
        queries::history(blob, fl, v, hist).ok_or_else(bad_frame)?;
        for (d, s) in last.iter_mut().zip(hist.iter().skip((HISTORY - 1) * j)) {
            *d = *s;
        }
        let t0 = cx.clock.ticks();
        let n = PredictionJob {
            blob,
            history: hist,
            horizon,
            options,
            out: &mut plans,
        }
        .run(&mut a)
        .map_err(|e| cx.fail("predict", e))?;
        let t1 = cx.clock.ticks();
        let used = a.used();
        cx.job(
            "predict",
            q,
            // The job may also fill spare arena with its optional cache (same answers).
            config::history_bytes(blob)
                + PredictionJob::arena_bytes(&options)
                + PredictionJob::cache_bytes(&options, PREDICT_K, j),
            used,
        );
        let _ = writeln!(cx.out, "PREDICT {q} {n} {horizon} {}", t1 - t0);
        for (k, p) in plans.iter().take(n).enumerate() {
            print_plan(cx, "predict", q, k, p);
        }
        for (k, p) in plans.iter().take(n).enumerate() {
            restore(
                cx,
                blob,
                arena,
                "predict",
                q,
                k,
                p,
                &last[..j],
                None,
                horizon as usize + 1,
                RestoreOptions::default(),
                &sampled_frames(horizon as usize + 1),
            )?;
        }
    }
    Ok(())
}
