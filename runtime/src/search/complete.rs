//! Completion: several different motions from a start pose to an end pose in a given time.

use super::beam::{self, BeamParams, Entry, Goal};
use super::bound::{frames_to_targets, jumps_to_targets, FrameBoundScratch, Target};
use super::heap::finite_cost;
use super::placement::PlacementCost;
use super::plan::PathPlan;
use super::pose_search::{check_pose, spread, PoseMatch, PoseSearchJob, SearchMode};
use super::slide::{self, SlideCost};
use crate::arena::{Arena, ArenaPlan};
use crate::blob::Blob;
use crate::error::Error;

/// Options of a completion query; [`Default`] gives the paper's values.
///
/// Serializable, so that a tool can record the options an answer was found with (the
/// CLI's JSON output does).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CompletionOptions {
    /// J: most jumps per path (0..=15).
    pub max_jumps: u8,
    /// Q: partial paths kept per jump level.
    pub beam: u16,
    /// Start candidates |S| taken from pose search.
    pub start_candidates: u16,
    /// End candidates |T| taken from pose search.
    pub end_candidates: u16,
    /// Pose-search matches S and T are picked from (spread over takes, see
    /// [`super::pose_search::spread`]).
    pub candidate_pool: u16,
    /// How S and T are searched.
    pub search: SearchMode,
    /// Largest relative change of playback speed when a path is retimed to the requested
    /// length: paths whose natural length is outside `frames * (1 ± speed_tolerance)` are
    /// not considered.
    pub speed_tolerance: f32,
    /// Fewest frames between entering a take and jumping out of it (or ending).
    pub min_segment: u16,
    /// Paths sharing more than this fraction of frames with a better result are dropped.
    pub max_overlap: f32,
    /// Weight of the relative duration mismatch in the cost.
    pub duration_weight: f32,
    /// Finished paths kept for the diversity pass.
    pub finished: u32,
    /// Cost per metre of foot slide in the frames a path plays (see [`super::slide`]):
    /// 0 ignores it.
    pub slide_weight: f32,
    /// Cost per metre that a path's last frame lands from the end pose as given (RMS over
    /// the joints, on the floor; see [`super::placement`]): paths that end where the end
    /// pose stands and facing its way are preferred, for a restore with
    /// [`place_end`](crate::restore::RestoreOptions::place_end). Each jump is also charged
    /// the same weight per metre its root strays from the straight schedule between the
    /// start and the end: a guide that steers the beam and is given back when a path
    /// finishes. 0 ignores where a path ends (the end pose is then met up to a floor
    /// transform); at most [`MAX_PLACEMENT_WEIGHT`].
    pub placement_weight: f32,
}

/// Largest [`CompletionOptions::placement_weight`] (cost per metre; the CLI's `--place-end`
/// uses 2): with coordinates bounded by 1e6 m, every charge stays far from `f32::MAX`.
pub const MAX_PLACEMENT_WEIGHT: f32 = 1e6;

impl Default for CompletionOptions {
    fn default() -> Self {
        CompletionOptions {
            max_jumps: 6,
            beam: 1000,
            start_candidates: 16,
            end_candidates: 16,
            candidate_pool: 128,
            search: SearchMode::DEFAULT_HASHED,
            speed_tolerance: 0.2,
            min_segment: 10,
            max_overlap: 0.5,
            duration_weight: 1.0,
            finished: 4096,
            slide_weight: 0.0,
            placement_weight: 0.0,
        }
    }
}

impl CompletionOptions {
    /// The beam parameters these options ask for.
    pub fn beam_params(&self) -> BeamParams {
        BeamParams {
            max_jumps: self.max_jumps,
            beam: self.beam,
            min_segment: self.min_segment as u32,
            finished: self.finished,
            max_overlap: self.max_overlap,
            spread_pool: 0,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        self.beam_params().validate()?;
        if self.start_candidates == 0
            || self.end_candidates == 0
            || self.candidate_pool < self.start_candidates.max(self.end_candidates)
        {
            return Err(Error::BadOption {
                what: "need 1 <= start/end candidates <= candidate_pool",
            });
        }
        if !(self.speed_tolerance.is_finite() && (0.0..1.0).contains(&self.speed_tolerance)) {
            return Err(Error::BadOption {
                what: "speed_tolerance must be in [0, 1)",
            });
        }
        if !(self.duration_weight.is_finite() && self.duration_weight >= 0.0) {
            return Err(Error::BadOption {
                what: "duration_weight must be finite and >= 0",
            });
        }
        if !(self.slide_weight.is_finite() && self.slide_weight >= 0.0) {
            return Err(Error::BadOption {
                what: "slide_weight must be finite and >= 0",
            });
        }
        // The guide charged on the way is given back when a path finishes: a weight so large
        // that the charges saturate would give back infinity (a cost of minus infinity).
        if !(self.placement_weight.is_finite()
            && (0.0..=MAX_PLACEMENT_WEIGHT).contains(&self.placement_weight))
        {
            return Err(Error::BadOption {
                what: "placement_weight must be in [0, 1e6]",
            });
        }
        Ok(())
    }
}

/// Longest completion, in frames (10 minutes at 120 fps).
pub const MAX_FRAMES: u32 = 72_000;

/// A completion search job: finds paths; [`crate::restore`] turns them into frames.
pub struct CompletionJob<'b, 'q, 'o> {
    /// The database.
    pub blob: &'b Blob<'b>,
    /// Start pose (global, metres).
    pub start: &'q [[f32; 3]],
    /// End pose (matched up to a floor transform; with
    /// [`CompletionOptions::placement_weight`] where it lands counts too).
    pub end: &'q [[f32; 3]],
    /// Requested length in frames, first and last included (at least 2).
    pub frames: u32,
    /// Options.
    pub options: CompletionOptions,
    /// The paths found, best first; its length is K.
    pub out: &'o mut [PathPlan],
}

impl CompletionJob<'_, '_, '_> {
    /// Checks every input without running.
    pub fn validate(&self) -> Result<(), Error> {
        check_pose(self.blob, self.start)?;
        check_pose(self.blob, self.end)?;
        self.options.validate()?;
        if self.frames < 2 || self.frames > MAX_FRAMES {
            return Err(Error::BadOption {
                what: "frames must be 2..=72000",
            });
        }
        if self.out.is_empty() {
            return Err(Error::BadOption {
                what: "K (results) must be at least 1",
            });
        }
        Ok(())
    }

    /// Arena bytes a completion with these options needs on `blob`.
    pub fn arena_bytes(blob: &Blob, options: &CompletionOptions) -> usize {
        let mut p = ArenaPlan::default();
        p.take::<PoseMatch>(options.candidate_pool as usize);
        p.take::<PoseMatch>(options.candidate_pool as usize);
        p.take::<Target>(options.end_candidates as usize);
        p.take::<Entry>(options.start_candidates as usize);
        p.take::<u8>(blob.nodes());
        p.take::<u32>(blob.nodes());
        p.take::<u8>(blob.sequence_count());
        p.take::<u32>(blob.nodes());
        if options.slide_weight > 0.0 {
            p.take::<f32>(options.end_candidates as usize);
        }
        if options.placement_weight > 0.0 {
            p.take::<[f32; 3]>((options.end_candidates as usize).saturating_mul(blob.joints()));
        }
        let search = PoseSearchJob::arena_bytes(options.search);
        let mut total = p;
        options.beam_params().arena(&mut total);
        if options.placement_weight > 0.0 {
            beam::placement_arena(&options.beam_params(), &mut total);
        }
        total.bytes().saturating_add(search.saturating_mul(2))
    }

    /// Runs the search. Returns how many paths were found (0 when no path of an acceptable
    /// length connects the two poses within `max_jumps`).
    pub fn run(self, arena: &mut Arena) -> Result<usize, Error> {
        self.validate()?;
        let o = self.options;
        let blob = self.blob;
        let norm = blob.header().pose_norm;
        // S and T by pose search.
        let gap = (o.min_segment as u32).saturating_mul(2);
        let s = arena.take::<PoseMatch>(o.candidate_pool as usize)?;
        let ns = PoseSearchJob {
            blob,
            pose: self.start,
            mode: o.search,
            out: s,
        }
        .run(arena)?;
        let ns = spread(blob, s, ns, gap, o.start_candidates as usize);
        let t = arena.take::<PoseMatch>(o.candidate_pool as usize)?;
        let nt = PoseSearchJob {
            blob,
            pose: self.end,
            mode: o.search,
            out: t,
        }
        .run(arena)?;
        let nt = spread(blob, t, nt, gap, o.end_candidates as usize);

        let targets = arena.take::<Target>(nt)?;
        let mut n_targets = 0;
        for m in t.iter().take(nt) {
            let Some(seq) = blob.sequence_of_frame(m.frame) else {
                continue;
            };
            if let Some(slot) = targets.get_mut(n_targets) {
                *slot = Target {
                    frame: m.frame,
                    seq: seq.index,
                    cost: finite_cost(m.distance / norm),
                };
                n_targets = n_targets.saturating_add(1);
            }
        }
        let targets = targets.get(..n_targets).unwrap_or(&[]);
        let starts = arena.take::<Entry>(ns)?;
        let mut n_starts = 0;
        for m in s.iter().take(ns) {
            let Some(seq) = blob.sequence_of_frame(m.frame) else {
                continue;
            };
            if let Some(slot) = starts.get_mut(n_starts) {
                *slot = Entry {
                    entry_frame: m.frame,
                    seq: seq.index,
                    frames_before: 0,
                    parent: u32::MAX,
                    jump_from: m.frame,
                    cost: finite_cost(m.distance / norm),
                };
                n_starts = n_starts.saturating_add(1);
            }
        }
        // Both bounds are only read for a jump's target, after which at most J - 1 jumps
        // remain: they need no more than J - 1 layers (or sweeps).
        let after_jump = o.max_jumps.saturating_sub(1);
        let dist = arena.take::<u8>(blob.nodes())?;
        jumps_to_targets(blob, targets, after_jump, o.min_segment as u32, dist);
        let tol = o.speed_tolerance;
        let f = self.frames as f32;
        let max_frames = libm::floorf(f * (1.0 + tol)) as u32;
        let min_frames_to = arena.take::<u32>(blob.nodes())?;
        let dirty = arena.take::<u8>(blob.sequence_count())?;
        let via = arena.take::<u32>(blob.nodes())?;
        frames_to_targets(
            blob,
            targets,
            after_jump,
            o.min_segment as u32,
            max_frames,
            min_frames_to,
            FrameBoundScratch { dirty, via },
        );
        let slide = if o.slide_weight > 0.0 {
            let at = arena.take::<f32>(targets.len())?;
            for (a, t) in at.iter_mut().zip(targets) {
                *a = blob
                    .sequence(t.seq as usize)
                    .map_or(0.0, |seq| slide::to_frame(blob, &seq, t.frame));
            }
            Some(SlideCost {
                weight: o.slide_weight,
                at_targets: at,
            })
        } else {
            None
        };
        let placement = if o.placement_weight > 0.0 {
            let j = blob.joints();
            let poses = arena.take::<[f32; 3]>(targets.len().saturating_mul(j))?;
            for (chunk, t) in poses.chunks_exact_mut(j.max(1)).zip(targets) {
                blob.pose(t.frame as usize, chunk)
                    .ok_or(Error::BadOption { what: "frame" })?;
            }
            Some(PlacementCost {
                weight: o.placement_weight,
                start: self.start,
                end: self.end,
                target_poses: poses,
            })
        } else {
            None
        };
        let goal = Goal::Reach {
            targets,
            dist,
            min_frames_to,
            frames: self.frames,
            min_frames: libm::ceilf(f * (1.0 - tol)).max(2.0) as u32,
            max_frames,
            duration_weight: o.duration_weight,
            slide: slide.as_ref(),
            placement: placement.as_ref(),
        };
        beam::search(
            blob,
            starts.get(..n_starts).unwrap_or(&[]),
            goal,
            &o.beam_params(),
            self.out,
            arena,
        )
    }
}
