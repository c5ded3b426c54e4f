//! (c) The valid seed blob with arbitrary queries: every query kind (pose search,
//! completion, prediction, restore of any plan), every option at and past its bounds,
//! poses with NaN, infinities, huge, tiny and subnormal values or the wrong joint count,
//! output lengths from 0 past the limits, arenas from 0 bytes up and at any alignment.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use mograph_fuzz::*;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseSearchJob, PredictionJob, PredictionOptions,
    Segment,
};
use mograph_runtime::{Arena, Blob};
use std::sync::OnceLock;

#[derive(Arbitrary, Debug)]
struct CompletionSpec {
    max_jumps: N,
    beam: N,
    start_candidates: N,
    end_candidates: N,
    candidate_pool: N,
    search: ModeSpec,
    speed_tolerance: F,
    min_segment: N,
    max_overlap: F,
    duration_weight: F,
    finished: N,
    slide_weight: F,
    placement_weight: F,
    /// Use the defaults for everything but the search mode (most queries then run deep).
    default: bool,
}

impl CompletionSpec {
    fn options(&self) -> CompletionOptions {
        let d = CompletionOptions::default();
        if self.default {
            return CompletionOptions {
                search: self.search.mode(),
                beam: 64,
                ..d
            };
        }
        let pool = [0, 1, 16, 128, 1024, 1025, 65535];
        CompletionOptions {
            max_jumps: self.max_jumps.u8(&[0, 1, 6, 15, 16, 255]),
            beam: self.beam.u16(&[0, 1, 64, 1000, 65535]),
            start_candidates: self.start_candidates.u16(&pool),
            end_candidates: self.end_candidates.u16(&pool),
            candidate_pool: self.candidate_pool.u16(&pool),
            search: self.search.mode(),
            speed_tolerance: self.speed_tolerance.get(),
            min_segment: self.min_segment.u16(&[0, 1, 10, 573, 65535]),
            max_overlap: self.max_overlap.get(),
            duration_weight: self.duration_weight.get(),
            finished: self.finished.u32(&[0, 1, 4096, 1 << 20, (1 << 20) + 1]),
            slide_weight: self.slide_weight.get(),
            placement_weight: self.placement_weight.get(),
        }
    }
}

#[derive(Arbitrary, Debug)]
struct PredictionSpec {
    max_jumps: N,
    beam: N,
    start_candidates: N,
    start_pool: N,
    search: ModeSpec,
    alpha: F,
    min_segment: N,
    max_overlap: F,
    finished: N,
    spread_pool: N,
    default: bool,
}

impl PredictionSpec {
    fn options(&self) -> PredictionOptions {
        let d = PredictionOptions::default();
        if self.default {
            return PredictionOptions {
                search: self.search.mode(),
                beam: 64,
                ..d
            };
        }
        let pool = [0, 1, 64, 512, 1024, 1025, 65535];
        PredictionOptions {
            max_jumps: self.max_jumps.u8(&[0, 1, 4, 15, 16, 255]),
            beam: self.beam.u16(&[0, 1, 64, 1000, 65535]),
            start_candidates: self.start_candidates.u16(&pool),
            start_pool: self.start_pool.u16(&pool),
            search: self.search.mode(),
            alpha: self.alpha.get(),
            min_segment: self.min_segment.u16(&[0, 1, 10, 573, 65535]),
            max_overlap: self.max_overlap.get(),
            finished: self.finished.u32(&[0, 1, 4096, 1 << 20, (1 << 20) + 1]),
            spread_pool: self.spread_pool.u16(&[0, 1, 8, 65535]),
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Query {
    Search {
        pose: PoseSpec,
        mode: ModeSpec,
        k: N,
    },
    Complete {
        start: PoseSpec,
        end: PoseSpec,
        frames: N,
        options: CompletionSpec,
        k: N,
        restore: RestoreSpec,
        restore_frames: N,
    },
    Predict {
        history: Vec<PoseSpec>,
        horizon: N,
        options: PredictionSpec,
        k: N,
        restore: RestoreSpec,
    },
    /// Restore of any plan, including ones no search would make.
    Restore {
        segments: Vec<(N, N)>,
        count: N,
        start: PoseSpec,
        end: Option<PoseSpec>,
        frames: N,
        restore: RestoreSpec,
    },
    /// A character's pose into a query pose: a database frame's rotations and
    /// translations with edits (joint, component 0..=3 of its rotation or 4..=6 of a
    /// translation slot, value), or any values at all.
    SourcePose {
        frame: N,
        edits: Vec<(u8, u8, F)>,
        raw: Option<(Vec<[F; 4]>, Vec<[F; 3]>)>,
        set: N,
        out_len: N,
    },
}

#[derive(Arbitrary, Debug)]
struct Input {
    query: Query,
    arena: ArenaSpec,
    misalign: u8,
}

fn blob() -> &'static Blob<'static> {
    static BLOB: OnceLock<Blob<'static>> = OnceLock::new();
    BLOB.get_or_init(|| Blob::open(SEED_BLOB).expect("seed blob opens"))
}

fn finite(p: &[[f32; 3]]) -> bool {
    p.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e6)
}

fuzz_target!(|input: Input| {
    let blob = blob();
    let j = blob.joints();
    let frames = blob.frames() as u64;
    with_scratch(|s| match &input.query {
        Query::Search { pose, mode, k } => {
            let pose = pose.pose(blob);
            let mode = mode.mode();
            let k = k.get(&[0, 1, 10, 1024, 1025], MAX_MATCHES as u64) as usize;
            let need = PoseSearchJob::arena_bytes(mode);
            let buf = arena_slice(&mut s.arena, input.misalign, input.arena.bytes(need));
            let out = &mut s.matches[..k];
            let r = no_alloc("pose search", || {
                PoseSearchJob {
                    blob,
                    pose: &pose,
                    mode,
                    out,
                }
                .run(&mut Arena::new(buf))
            });
            if let Ok(n) = r {
                check_matches(blob, &s.matches[..k], n);
                assert!(
                    n == k.min(blob.frames())
                        || matches!(mode, mograph_runtime::search::SearchMode::Hashed { .. }),
                    "exact search found {n} of {k}"
                );
            }
        }
        Query::Complete {
            start,
            end,
            frames: f,
            options,
            k,
            restore,
            restore_frames,
        } => {
            let (start, end) = (start.pose(blob), end.pose(blob));
            let o = options.options();
            let f = f.u32(&[0, 1, 2, 30, 72_000, 72_001]);
            let k = k.get(&[0, 1, 5, MAX_PLANS as u64], MAX_PLANS as u64) as usize;
            let need = CompletionJob::arena_bytes(blob, &o);
            let buf = arena_slice(&mut s.arena, input.misalign, input.arena.bytes(need));
            let out = &mut s.plans[..k];
            let r = no_alloc("completion", || {
                CompletionJob {
                    blob,
                    start: &start,
                    end: &end,
                    frames: f,
                    options: o,
                    out,
                }
                .run(&mut Arena::new(buf))
            });
            if let Ok(n) = r {
                assert!(n <= k, "{n} plans into {k}");
                let plans: Vec<PathPlan> = s.plans[..n].to_vec();
                let tol = o.speed_tolerance;
                for p in &plans {
                    check_plan(blob, p);
                    assert!(
                        p.jumps() <= o.max_jumps as u32,
                        "{} jumps > {}",
                        p.jumps(),
                        o.max_jumps
                    );
                    let len = p.frames() as f32;
                    assert!(
                        len >= (f as f32 * (1.0 - tol)).ceil().max(2.0) - 0.5
                            && len <= (f as f32 * (1.0 + tol)).floor() + 0.5,
                        "natural length {len} for {f} frames at tolerance {tol}"
                    );
                }
                if let Some(p) = plans.first() {
                    let rf = restore_frames.get(&[0, 1, 2, f as u64], MAX_RESTORE_FRAMES as u64)
                        as usize;
                    if finite(&start) && finite(&end) {
                        restore_and_check(
                            blob,
                            p,
                            &start,
                            Some(&end),
                            restore.options(),
                            rf,
                            input.arena,
                            input.misalign,
                            s,
                        );
                    }
                }
            }
        }
        Query::Predict {
            history,
            horizon,
            options,
            k,
            restore,
        } => {
            let mut h: Vec<[f32; 3]> = Vec::new();
            for p in history.iter().take(12) {
                h.extend(p.pose(blob));
            }
            let o = options.options();
            let horizon = horizon.u32(&[0, 1, 20, 72_000, 72_001]);
            let k = k.get(&[0, 1, 5, MAX_PLANS as u64], MAX_PLANS as u64) as usize;
            let need = PredictionJob::arena_bytes(&o);
            let buf = arena_slice(&mut s.arena, input.misalign, input.arena.bytes(need));
            let out = &mut s.plans[..k];
            let r = no_alloc("prediction", || {
                PredictionJob {
                    blob,
                    history: &h,
                    horizon,
                    options: o,
                    out,
                }
                .run(&mut Arena::new(buf))
            });
            if let Ok(n) = r {
                assert!(n <= k, "{n} plans into {k}");
                let plans: Vec<PathPlan> = s.plans[..n].to_vec();
                for p in &plans {
                    check_plan(blob, p);
                    assert!(p.jumps() <= o.max_jumps as u32);
                    assert_eq!(p.frames(), horizon + 1, "prediction length");
                }
                let last = h.len().saturating_sub(j);
                let start = h[last..].to_vec();
                if let Some(p) = plans.first() {
                    if finite(&start) {
                        let rf = (horizon as usize + 1).min(MAX_RESTORE_FRAMES);
                        restore_and_check(
                            blob,
                            p,
                            &start,
                            None,
                            restore.options(),
                            rf,
                            input.arena,
                            input.misalign,
                            s,
                        );
                    }
                }
            }
        }
        Query::Restore {
            segments,
            count,
            start,
            end,
            frames: f,
            restore,
        } => {
            let mut plan = PathPlan::default();
            for (slot, (a, b)) in plan.segments.iter_mut().zip(segments.iter()) {
                let bounds = [0, 1, frames - 1, frames, u32::MAX as u64];
                *slot = Segment {
                    first: a.u32(&bounds),
                    last: b.u32(&bounds),
                };
            }
            plan.count = count.u32(&[0, 1, segments.len() as u64, 16, 17]);
            let start = start.pose(blob);
            let end = end.as_ref().map(|e| e.pose(blob));
            let f = f.get(&[0, 1, 2, 3, 100], MAX_RESTORE_FRAMES as u64) as usize;
            restore_and_check(
                blob,
                &plan,
                &start,
                end.as_deref(),
                restore.options(),
                f,
                input.arena,
                input.misalign,
                s,
            );
        }
        Query::SourcePose {
            frame,
            edits,
            raw,
            set,
            out_len,
        } => {
            let (mut q, mut t) = (vec![[1.0f32, 0.0, 0.0, 0.0]; 31], vec![[0.0f32; 3]; 1]);
            let sets = blob
                .rotations()
                .map_or(1, |r| r.skeleton().offset_sets() as u64);
            if let Some(rot) = blob.rotations() {
                let f = frame.get(&[0, frames - 1], frames - 1) as usize;
                q = vec![[0.0; 4]; rot.joints()];
                rot.frame(f, &mut q).unwrap();
                t = (0..rot.translation_slots())
                    .map(|k| rot.translation(f, k).unwrap())
                    .collect();
            }
            for (joint, c, v) in edits.iter().take(8) {
                let c = *c as usize % 7;
                if c < 4 {
                    let k = *joint as usize % q.len();
                    q[k][c] = v.get();
                } else {
                    let k = *joint as usize % t.len();
                    t[k][c - 4] = v.get();
                }
            }
            if let Some((rq, rt)) = raw {
                q = rq.iter().take(70).map(|r| r.map(|x| x.get())).collect();
                t = rt.iter().take(70).map(|r| r.map(|x| x.get())).collect();
            }
            let n = out_len.get(&[0, j as u64 - 1, j as u64, j as u64 + 1], 64) as usize;
            let out = &mut s.frames[..n];
            let r = no_alloc("source pose", || {
                mograph_runtime::rotations::SourcePoseJob {
                    blob,
                    rotations: &q,
                    translations: &t,
                    offset_set: set.get(&[0, 1, sets], u32::MAX as u64) as usize,
                    out,
                }
                .run()
            });
            if r.is_ok() {
                assert!(n == j && blob.rotations().is_some(), "accepted {n} joints");
                assert!(
                    finite(&s.frames[..n]),
                    "source pose not finite or past 1e6 m"
                );
            }
        }
    });
});
