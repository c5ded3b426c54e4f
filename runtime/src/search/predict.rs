//! Prediction: K different futures for observed frames.
//!
//! Start candidates come from pose search on the last observed pose, re-ranked with the
//! motion term over the last frames so that the direction of travel counts. A forward
//! beam with up to J jumps then finds paths of exactly `horizon` further frames, and the
//! diversity pass of [`super::spread`] returns K of them that differ from each other and
//! spread far apart (K whenever the search found K distinct futures). Restoring one of them (from the
//! last observed pose, with no end pose) is the completion towards its end node that the
//! paper describes, without a second search.

use super::beam::{self, BeamParams, Entry, Goal};
use super::heap::finite_cost;
use super::plan::PathPlan;
use super::pose_search::{
    check_pose, insert_top, spread, PoseMatch, PoseSearchJob, SearchMode, MAX_SPREAD,
};
use crate::arena::{Arena, ArenaPlan};
use crate::blob::{Blob, MAX_JOINTS};
use crate::error::Error;
use crate::pose::{align, motion_distance};

/// Frames of history the motion term compares (9 differences, as for graph nodes).
pub const MOTION_WINDOW: usize = 10;

/// Options of a prediction query; [`Default`] gives the tuned values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PredictionOptions {
    /// J: most jumps per future.
    pub max_jumps: u8,
    /// Q: partial paths kept per jump level.
    pub beam: u16,
    /// Start candidates kept after the motion re-rank.
    pub start_candidates: u16,
    /// Pose-search matches re-ranked with the motion term.
    pub start_pool: u16,
    /// How the pool is searched.
    pub search: SearchMode,
    /// Weight of the pose term (the rest goes to the motion term), as for graph edges.
    pub alpha: f32,
    /// Fewest frames between entering a take and jumping out of it.
    pub min_segment: u16,
    /// Futures sharing more than this fraction of frames with a picked one are passed over
    /// while others are left; frames two futures play before they part (a common
    /// beginning) do not count. When too few are left to fill K, the bound is relaxed step
    /// by step up to 1 (distinct futures; see [`super::spread`]).
    pub max_overlap: f32,
    /// Finished paths kept per jump level (with `spread_pool > 0`; else overall).
    pub finished: u32,
    /// The diversity pass ([`super::spread`]) pools the `spread_pool * K` cheapest futures
    /// of each jump level and picks, level by level, the K farthest apart (poses sampled
    /// along each future, root-relative and turned as the restore turns them): greedily,
    /// then by swaps, so that the picks of J jumps spread at least as far as those of
    /// J - 1. 0: simply the K cheapest that do not overlap.
    pub spread_pool: u16,
}

impl Default for PredictionOptions {
    fn default() -> Self {
        PredictionOptions {
            max_jumps: 4,
            beam: 1000,
            start_candidates: 64,
            start_pool: 512,
            search: SearchMode::Hashed {
                probes: 4,
                rerank: 1024,
            },
            alpha: 0.7,
            min_segment: 10,
            max_overlap: 0.5,
            finished: 1024,
            spread_pool: 8,
        }
    }
}

impl PredictionOptions {
    fn beam_params(&self) -> BeamParams {
        BeamParams {
            max_jumps: self.max_jumps,
            beam: self.beam,
            min_segment: self.min_segment as u32,
            finished: self.finished,
            max_overlap: self.max_overlap,
            spread_pool: self.spread_pool,
        }
    }
}

/// Longest horizon, in frames.
pub const MAX_HORIZON: u32 = 72_000;

/// A prediction job.
pub struct PredictionJob<'b, 'q, 'o> {
    /// The database.
    pub blob: &'b Blob<'b>,
    /// Observed poses, oldest first, frame-major (`joints` per frame, at least one frame).
    pub history: &'q [[f32; 3]],
    /// Future frames wanted after the last observed one.
    pub horizon: u32,
    /// Options.
    pub options: PredictionOptions,
    /// The futures found, best first; its length is K. Each plan starts on the database
    /// frame matched to the last observed pose and has `horizon + 1` frames.
    pub out: &'o mut [PathPlan],
}

impl PredictionJob<'_, '_, '_> {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), Error> {
        let j = self.blob.joints();
        if self.history.is_empty() || self.history.len().checked_rem(j) != Some(0) {
            return Err(Error::BadPose {
                what: "history must hold whole frames of the blob's joints",
            });
        }
        for f in self.history.chunks(j) {
            check_pose(self.blob, f)?;
        }
        self.options.beam_params().validate()?;
        let o = &self.options;
        if o.start_candidates == 0 || o.start_pool < o.start_candidates {
            return Err(Error::BadOption {
                what: "need 1 <= start_candidates <= start_pool",
            });
        }
        if !(o.alpha.is_finite() && (0.0..=1.0).contains(&o.alpha)) {
            return Err(Error::BadOption {
                what: "alpha must be in [0, 1]",
            });
        }
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(Error::BadOption {
                what: "horizon must be 1..=72000 frames",
            });
        }
        if self.out.is_empty() {
            return Err(Error::BadOption {
                what: "K (results) must be at least 1",
            });
        }
        Ok(())
    }

    /// Arena bytes a prediction with these options needs.
    pub fn arena_bytes(options: &PredictionOptions) -> usize {
        let mut p = ArenaPlan::default();
        p.take::<PoseMatch>(options.start_pool as usize);
        p.take::<PoseMatch>(options.start_pool as usize);
        p.take::<PoseMatch>(options.start_candidates as usize);
        p.take::<Entry>(options.start_candidates as usize);
        options.beam_params().arena(&mut p);
        p.bytes()
            .saturating_add(PoseSearchJob::arena_bytes(options.search))
    }

    /// Arena bytes beyond [`Self::arena_bytes`] with which the diversity pass keeps the
    /// sampled poses of every future it pools instead of rebuilding them for each
    /// distance, for `k` futures of poses of `joints` joints (the blob's). It only makes
    /// the query faster (most of a prediction's time is that pass): the answers are the
    /// same with all, part or none of it, so a caller short of memory can leave it out.
    pub fn cache_bytes(options: &PredictionOptions, k: usize, joints: usize) -> usize {
        beam::spread_cache_bytes(&options.beam_params(), k, joints)
    }

    /// Runs the search; returns how many futures were found.
    pub fn run(self, arena: &mut Arena) -> Result<usize, Error> {
        self.validate()?;
        let blob = self.blob;
        let o = self.options;
        let j = blob.joints();
        let h = blob.header();
        // validate: j >= 1 and the history holds at least one whole frame.
        let observed = self.history.len().checked_div(j).unwrap_or(0);
        let last = self
            .history
            .get(observed.saturating_sub(1).saturating_mul(j)..)
            .unwrap_or(&[]);
        let pool = arena.take::<PoseMatch>(o.start_pool as usize)?;
        let n = PoseSearchJob {
            blob,
            pose: last,
            mode: o.search,
            out: pool,
        }
        .run(arena)?;
        // Keep only matches a future can leave from (see `can_go_on`), in order.
        let mut kept = 0usize;
        for i in 0..n.min(pool.len()) {
            let Some(m) = pool.get(i).copied() else { break };
            if can_go_on(blob, m.frame, self.horizon, o.max_jumps > 0) {
                if let Some(slot) = pool.get_mut(kept) {
                    *slot = m;
                }
                kept = kept.saturating_add(1);
            }
        }
        // Starts of one take closer than `(1 - max_overlap)` of the future would give
        // jump-free futures that the diversity rule passes over as repeats of each other:
        // keep them that far apart (and at least two segments, as for completion). If that
        // leaves fewer than `start_candidates`, the rest are topped up with matches only two
        // segments apart (in order): their futures overlap the others', but they are
        // distinct futures the diversity pass can fill K with once it relaxes the rule.
        let frames = self.horizon.saturating_add(1) as f32;
        let overlap_gap = libm::ceilf((1.0 - o.max_overlap) * frames) as u32;
        let segment_gap = (o.min_segment as u32).saturating_mul(2);
        let close = arena.take::<PoseMatch>(o.start_pool as usize)?;
        for (c, m) in close.iter_mut().zip(pool.iter()).take(kept) {
            *c = *m;
        }
        let n_close = spread(blob, close, kept, segment_gap, MAX_SPREAD);
        let mut n = spread(blob, pool, kept, segment_gap.max(overlap_gap), MAX_SPREAD);
        let strict = n;
        let room = (o.start_candidates as usize)
            .min(MAX_SPREAD)
            .min(pool.len());
        for c in close.iter().take(n_close) {
            if n >= room {
                break;
            }
            let known = pool.iter().take(strict).any(|m| m.frame == c.frame);
            if known {
                continue;
            }
            if let Some(slot) = pool.get_mut(n) {
                *slot = *c;
                n = n.saturating_add(1);
            }
        }

        // Re-rank with the motion term over the last MOTION_WINDOW frames.
        let w = observed.min(MOTION_WINDOW);
        let hist = self
            .history
            .get(observed.saturating_sub(w).saturating_mul(j)..)
            .unwrap_or(&[]);
        let best = arena.take::<PoseMatch>(o.start_candidates as usize)?;
        let mut n_best = 0usize;
        let mut window = [[0.0f32; 3]; MAX_JOINTS * MOTION_WINDOW];
        let mut pose = [[0.0f32; 3]; MAX_JOINTS];
        for m in pool.iter().take(n) {
            let Some(seq) = blob.sequence_of_frame(m.frame) else {
                continue;
            };
            let mut cost = o.alpha * m.distance / h.pose_norm;
            if w >= 2 {
                // The database window ending at the candidate, clamped at its take's start.
                for k in 0..w {
                    // k < w <= MOTION_WINDOW: the window's k-th frame, oldest first.
                    let back = w.saturating_sub(1).saturating_sub(k) as i64;
                    let f = (m.frame as i64)
                        .saturating_sub(back)
                        .max(seq.first_frame as i64) as usize;
                    if blob.pose(f, &mut pose).is_none() {
                        continue;
                    }
                    for q in 0..j {
                        let at = k.saturating_mul(j).saturating_add(q);
                        if let (Some(d), Some(p)) = (window.get_mut(at), pose.get(q)) {
                            *d = *p;
                        }
                    }
                }
                let db = window.get(..w.saturating_mul(j)).unwrap_or(&[]);
                let db_last = db
                    .get(w.saturating_sub(1).saturating_mul(j)..)
                    .unwrap_or(&[]);
                let yaw = align(last, db_last).yaw;
                let d_mot = motion_distance(hist, db, j, yaw);
                cost += (1.0 - o.alpha) * d_mot / h.motion_norm;
            }
            let cand = PoseMatch {
                frame: m.frame,
                distance: finite_cost(cost),
            };
            insert_top(best, &mut n_best, cand);
        }
        let starts = arena.take::<Entry>(n_best)?;
        for (s, m) in starts.iter_mut().zip(best.iter()) {
            let seq = blob
                .sequence_of_frame(m.frame)
                .map(|s| s.index)
                .unwrap_or(0);
            *s = Entry {
                entry_frame: m.frame,
                seq,
                frames_before: 0,
                parent: u32::MAX,
                jump_from: m.frame,
                cost: m.distance,
            };
        }
        beam::search(
            blob,
            starts,
            Goal::Horizon(self.horizon.saturating_add(1)),
            &o.beam_params(),
            self.out,
            arena,
        )
    }
}

/// Whether a future of `horizon` frames can start on database frame `frame`: its take
/// still plays them, or (when jumps are allowed) a transition node follows it in the take
/// with a transition into a take that plays the rest. Matches on a take's last frames (a
/// pose many takes end on, say) are otherwise dead ends that fill the start slots and give
/// no future at all; their transitions often lead to other takes' ends too, hence the one
/// step of look-ahead. Work: the nodes of one take and their edges.
fn can_go_on(blob: &Blob, frame: u32, horizon: u32, jumps: bool) -> bool {
    let plays = |f: u32, frames: u32| {
        blob.sequence_of_frame(f).is_some_and(|s| {
            let last = s.first_frame.saturating_add(s.frames).saturating_sub(1);
            last.saturating_sub(f) >= frames
        })
    };
    if plays(frame, horizon) {
        return true;
    }
    let Some(seq) = blob.sequence_of_frame(frame) else {
        return false;
    };
    if !jumps {
        return false;
    }
    let seq_last = seq.first_frame.saturating_add(seq.frames).saturating_sub(1);
    let Some(mut n) = blob.node_at_or_after(&seq, frame.saturating_add(1)) else {
        return false;
    };
    let last_node = seq.first_node.saturating_add(seq.nodes.saturating_sub(1));
    while n <= last_node {
        let Some(nf) = blob.node_frame(n) else { break };
        if nf > seq_last {
            break;
        }
        // The last node may lie before `frame` (node_at_or_after clamps): no way on there.
        if nf > frame {
            // Frames still to play after jumping from `nf` (its own frame is not played).
            let rest = horizon.saturating_sub(nf.saturating_sub(frame));
            let on = blob.edges(n).any(|e| {
                e.kind == crate::blob::edge_kind::TRANSITION
                    && blob.node_frame(e.target).is_some_and(|t| plays(t, rest))
            });
            if on {
                return true;
            }
        }
        let Some(after) = n.checked_add(1) else { break };
        n = after;
    }
    false
}
