//! Jump-sensitive bounded beam search, shared by completion and prediction.
//!
//! Paths are grown one jump at a time. Level `j` holds up to Q partial paths that have
//! taken exactly `j` jumps, each "entering" a take at some frame. Expanding an entry walks
//! its take forward (no branching along a take) and, at every transition node on the way,
//! proposes a child on level `j + 1`; a child is pruned when
//! `j + 1 + D(child, T) > J` (see [`super::bound`]) or when it could no longer end in time,
//! and only the Q cheapest children survive. Along the walk an entry also checks whether it
//! can finish: on an end candidate (completion) or after exactly `horizon` frames
//! (prediction).
//!
//! Completion drops twins when a level is complete: entries that enter the same frame after
//! the same number of frames played. From there both can only grow the same paths, so the
//! dearer twin's are never better, yet paths that jump a few frames apart through the same
//! takes make twins again and again and fill the beam with them (README, *How it works*).
//! What is given up: with K > 1, a dearer twin's path could have been one of the K results
//! if its earlier segments differ enough from the cheaper twin's path to pass the overlap
//! rule; from the twins' frame on, the two would play the same frames.
//!
//! Work bound: at most `(J + 1) * Q` entries, each walking at most
//! `max_frames / stride + 2` nodes and their edges, plus `|T|` end checks per entry.

use super::bound::{Target, NO_FRAMES, UNREACHABLE};
use super::heap::{finite_cost, push_lazy, visit_ascending_by, Costed};
use super::placement::{self, PlacementCost};
use super::plan::{PathPlan, Segment, MAX_JUMPS};
use super::slide::{self, SlideCost};
use super::spread::{self, Scratch};
use crate::arena::{Arena, ArenaPlan};
use crate::blob::{Blob, MAX_JOINTS};
use crate::error::Error;
use crate::pose::{align, Yaw};

/// A partial path entering a take.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Entry {
    /// Global frame where this segment starts.
    pub entry_frame: u32,
    /// Its take.
    pub seq: u32,
    /// Frames played before this segment.
    pub frames_before: u32,
    /// Index of the parent entry on the previous level (unused on level 0).
    pub parent: u32,
    /// Frame of the node the previous segment jumped from (it ends the frame before).
    pub jump_from: u32,
    /// Cost so far.
    pub cost: f32,
}

impl Costed for Entry {
    fn cost(&self) -> f32 {
        self.cost
    }
}

/// A finished path: an entry on some level plus the frame it ends on.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Done {
    level: u32,
    index: u32,
    end_frame: u32,
    cost: f32,
}

impl Costed for Done {
    fn cost(&self) -> f32 {
        self.cost
    }
}

/// How a path may finish.
#[derive(Clone, Copy, Debug)]
pub enum Goal<'t> {
    /// On one of these frames, with a total length in `[min_frames, max_frames]`;
    /// the length's distance from `frames` costs `duration_weight * |P - frames| / frames`.
    Reach {
        /// End candidates.
        targets: &'t [Target],
        /// Jump bound per node, from [`super::bound::jumps_to_targets`].
        dist: &'t [u8],
        /// Frame bound per node, from [`super::bound::frames_to_targets`].
        min_frames_to: &'t [u32],
        /// Requested length.
        frames: u32,
        /// Shortest acceptable natural length.
        min_frames: u32,
        /// Longest acceptable natural length.
        max_frames: u32,
        /// Weight of the duration mismatch.
        duration_weight: f32,
        /// Foot-slide cost, when asked for.
        slide: Option<&'t SlideCost<'t>>,
        /// Placement cost (where the path ends on the floor), when asked for; the
        /// search then takes `(J + 1) * Q` packed transforms from the arena
        /// ([`placement_arena`]).
        placement: Option<&'t PlacementCost<'t>>,
    },
    /// After exactly this many frames, anywhere.
    Horizon(u32),
}

impl Goal<'_> {
    fn max_frames(&self) -> u32 {
        match *self {
            Goal::Reach { max_frames, .. } => max_frames,
            Goal::Horizon(h) => h,
        }
    }
}

/// Beam parameters.
#[derive(Clone, Copy, Debug)]
pub struct BeamParams {
    /// J: most jumps.
    pub max_jumps: u8,
    /// Q: entries kept per jump level.
    pub beam: u16,
    /// Fewest frames between entering a take and leaving it (or ending); a segment that
    /// is left through a transition plays at least one frame even when this is 0.
    pub min_segment: u32,
    /// Finished paths kept: the cheapest overall, or with a diversity pass
    /// (`spread_pool > 0`) the cheapest of each jump level, so that the paths of J - 1
    /// jumps or fewer are the same for every J.
    pub finished: u32,
    /// Paths sharing more than this fraction of frames with a better one are dropped.
    pub max_overlap: f32,
    /// 0: results are the cheapest paths that do not repeat a better one (completion).
    /// `m > 0`: the diversity pass of [`super::spread`] (prediction, a horizon goal: K
    /// futures that move differently, not K variations of the best one), with the `m * K`
    /// cheapest of each jump level in its pool.
    pub spread_pool: u16,
}

impl BeamParams {
    /// Arena bytes [`search`] takes.
    pub fn arena(&self, plan: &mut ArenaPlan) {
        plan.take::<Entry>(
            (self.max_jumps as usize)
                .saturating_add(1)
                .saturating_mul(self.beam as usize),
        );
        let levels = (self.max_jumps as usize).saturating_add(1);
        let finished = self.finished as usize;
        if self.spread_pool > 0 {
            let ids = levels.saturating_mul(finished);
            plan.take::<Done>(ids);
            plan.take::<f32>(ids);
            plan.take::<[[f32; 2]; SAMPLES]>(ids);
            plan.take::<u32>(ids);
            plan.take::<u8>(ids);
            plan.take::<u32>(ids);
        } else {
            plan.take::<Done>(finished);
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), Error> {
        if self.max_jumps as usize > MAX_JUMPS {
            return Err(Error::BadOption {
                what: "max_jumps must be at most 15",
            });
        }
        if self.beam == 0 {
            return Err(Error::BadOption {
                what: "beam must be at least 1",
            });
        }
        if self.finished == 0 || self.finished > 1 << 20 {
            return Err(Error::BadOption {
                what: "finished must be 1..=2^20",
            });
        }
        if !(0.0..=1.0).contains(&self.max_overlap) {
            return Err(Error::BadOption {
                what: "max_overlap must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// Arena bytes [`search`] takes on top of [`BeamParams::arena`] when its goal has a
/// placement cost: one packed floor transform (and the guide charged so far) per entry.
pub fn placement_arena(p: &BeamParams, plan: &mut ArenaPlan) {
    plan.take::<placement::Packed>(
        (p.max_jumps as usize)
            .saturating_add(1)
            .saturating_mul(p.beam as usize),
    );
}

/// Runs the beam from `starts` (level 0) and writes the best diverse paths into `out`.
/// Returns how many were written.
pub fn search(
    blob: &Blob,
    starts: &[Entry],
    goal: Goal,
    p: &BeamParams,
    out: &mut [PathPlan],
    arena: &mut Arena,
) -> Result<usize, Error> {
    p.validate()?;
    let q = p.beam as usize;
    // levels <= MAX_JUMPS + 1 and q <= u16::MAX (validated), so level * q never overflows;
    // the saturating forms below only make that explicit.
    let levels = (p.max_jumps as usize).saturating_add(1);
    let entries = arena.take::<Entry>(levels.saturating_mul(q))?;
    // With a diversity pass every level keeps its own `finished` cheapest finished paths,
    // so what a level holds does not depend on J (the levels below J are grown the same
    // way for every J); otherwise one heap keeps the cheapest overall.
    let per_level = p.spread_pool > 0;
    let heaps = if per_level { levels } else { 1 };
    let cap = p.finished as usize;
    let done = arena.take::<Done>(heaps.saturating_mul(cap))?;
    let mut level_len = [0usize; MAX_JUMPS + 1];
    let mut done_len = [0usize; MAX_JUMPS + 1];
    let place_cost = match goal {
        Goal::Reach { placement, .. } => placement,
        Goal::Horizon(_) => None,
    };
    // Where each entry's segment is placed, by the entry's slot (see `placement`).
    let placed: &mut [placement::Packed] = match place_cost {
        Some(_) => arena.take::<placement::Packed>(levels.saturating_mul(q))?,
        None => &mut [],
    };
    let joints = blob.joints();

    // Level 0: the start candidates (the Q cheapest).
    if let Some(l0) = entries.get_mut(..q) {
        let mut len = 0;
        for s in starts {
            push_lazy(l0, &mut len, *s);
        }
        level_len[0] = len;
    }

    for j in 0..levels {
        let split = j.saturating_add(1).saturating_mul(q).min(entries.len());
        let (cur, rest) = entries.split_at_mut(split);
        let cur = cur.get(j.saturating_mul(q)..).unwrap_or(&[]);
        let next = rest.get_mut(..q).unwrap_or(&mut []);
        let mut next_len = 0usize;
        for (i, e) in cur
            .iter()
            .take(level_len.get(j).copied().unwrap_or(0))
            .enumerate()
        {
            let Some(seq) = blob.sequence(e.seq as usize) else {
                continue;
            };
            // A caller-made entry outside its take finds nothing instead of wrapping.
            if e.entry_frame < seq.first_frame {
                continue;
            }
            let seq_last = seq.first_frame.saturating_add(seq.frames).saturating_sub(1);
            if e.entry_frame > seq_last {
                continue;
            }
            let budget = goal.max_frames().saturating_sub(e.frames_before);
            if budget == 0 {
                continue;
            }
            let slide_cost = match goal {
                Goal::Reach { slide, .. } => slide,
                Goal::Horizon(_) => None,
            };
            let at_entry = match slide_cost {
                Some(_) => slide::to_frame(blob, &seq, e.entry_frame),
                None => 0.0,
            };
            // Where this entry's segment is placed, and the guide its path has been
            // charged so far (in `e.cost`, steering the beam; taken out again when a path
            // finishes, so that it does not rank the results).
            let placement = place_cost.map(|c| {
                let parent = match j {
                    0 => None,
                    _ => placed
                        .get(
                            j.saturating_sub(1)
                                .saturating_mul(q)
                                .saturating_add(e.parent as usize),
                        )
                        .map(|p| placement::unpack(*p)),
                };
                // The same call, on the same values, as when the jump into this entry was
                // charged below.
                let guided = match (parent, goal) {
                    (Some((t, g)), Goal::Reach { frames, .. }) => {
                        g + c.on_the_way(blob, &t, e.jump_from, e.frames_before, frames)
                    }
                    _ => 0.0,
                };
                let t = c.entry_transform(blob, e, parent.map(|p| p.0));
                if let Some(slot) = placed.get_mut(j.saturating_mul(q).saturating_add(i)) {
                    *slot = placement::pack(t, guided);
                }
                (t, guided)
            });
            // Finishing in this take.
            match goal {
                Goal::Reach {
                    targets,
                    frames,
                    min_frames,
                    max_frames,
                    duration_weight,
                    ..
                } => {
                    let earliest = e
                        .entry_frame
                        .saturating_add(p.min_segment.min(seq_last.saturating_sub(e.entry_frame)));
                    for (k, t) in targets.iter().enumerate() {
                        if t.seq != e.seq || t.frame < earliest {
                            continue;
                        }
                        let total = e
                            .frames_before
                            .saturating_add(t.frame.saturating_sub(e.entry_frame))
                            .saturating_add(1);
                        if total < min_frames || total > max_frames {
                            continue;
                        }
                        let miss = (total as f32 - frames as f32).abs() / frames.max(1) as f32;
                        let d = Done {
                            level: j as u32,
                            index: i as u32,
                            end_frame: t.frame,
                            cost: finite_cost(
                                e.cost
                                    + t.cost
                                    + duration_weight * miss
                                    + slide_cost.map_or(0.0, |c| {
                                        c.between(
                                            at_entry,
                                            c.at_targets.get(k).copied().unwrap_or(at_entry),
                                        )
                                    })
                                    + match (place_cost, &placement) {
                                        (Some(c), Some((t, guided))) => {
                                            c.at_target(t, k, joints) - guided
                                        }
                                        _ => 0.0,
                                    },
                            ),
                        };
                        push_done(done, &mut done_len, cap, if per_level { j } else { 0 }, d);
                    }
                }
                Goal::Horizon(h) => {
                    // budget > 0, so frames_before < h and the length is at least 1.
                    let end = e
                        .entry_frame
                        .saturating_add(h.saturating_sub(e.frames_before))
                        .saturating_sub(1);
                    if end <= seq_last {
                        let d = Done {
                            level: j as u32,
                            index: i as u32,
                            end_frame: end,
                            cost: finite_cost(e.cost),
                        };
                        push_done(done, &mut done_len, cap, if per_level { j } else { 0 }, d);
                    }
                }
            }
            if j.saturating_add(1) >= levels {
                continue;
            }
            // Leaving this take through a transition.
            // The first segment may leave at once: the restore fades the start pose in
            // anyway, and a start near a take's end would otherwise be stuck.
            // Every segment plays at least one frame, also with `min_segment = 0`: leaving
            // on the entry frame itself would make an empty segment (fuzz find, see
            // tests/tests/end_to_end/fuzz_regressions.rs).
            let gap = if j == 0 { 1 } else { p.min_segment.max(1) };
            let first_exit = e.entry_frame.saturating_add(gap);
            let last_exit = e
                .entry_frame
                .saturating_add(budget.saturating_sub(p.min_segment))
                .min(seq_last);
            let Some(mut n) = blob.node_at_or_after(&seq, first_exit) else {
                continue;
            };
            let last_node = seq.first_node.saturating_add(seq.nodes.saturating_sub(1));
            while n <= last_node {
                let Some(nf) = blob.node_frame(n) else { break };
                if nf > last_exit {
                    break;
                }
                let played = e
                    .frames_before
                    .saturating_add(nf.saturating_sub(e.entry_frame));
                let slid = slide_cost.map_or(0.0, |c| c.between(at_entry, slide::to_node(blob, n)));
                let guide = match (place_cost, &placement, goal) {
                    (Some(c), Some((t, _)), Goal::Reach { frames, .. }) => {
                        c.on_the_way(blob, t, nf, played, frames)
                    }
                    _ => 0.0,
                };
                for (edge, target) in blob.transitions(n) {
                    // The bounds first: they drop most children before anything else is read.
                    if let Goal::Reach {
                        dist,
                        min_frames_to,
                        max_frames,
                        ..
                    } = goal
                    {
                        let d = dist.get(target as usize).copied().unwrap_or(UNREACHABLE);
                        let jumps = j.saturating_add(1).saturating_add(d as usize);
                        if d == UNREACHABLE || jumps > p.max_jumps as usize {
                            continue;
                        }
                        // Too late to finish in time even on the shortest way on.
                        let f = min_frames_to
                            .get(target as usize)
                            .copied()
                            .unwrap_or(NO_FRAMES);
                        if f == NO_FRAMES
                            || (played as u64).saturating_add(f as u64) > max_frames as u64
                        {
                            continue;
                        }
                    }
                    let (Some(tseq), Some(tf), Some(cost)) = (
                        blob.node_sequence_index(target),
                        blob.node_frame(target),
                        blob.edge_cost(edge),
                    ) else {
                        continue;
                    };
                    let child = Entry {
                        entry_frame: tf,
                        seq: tseq,
                        frames_before: played,
                        parent: i as u32,
                        jump_from: nf,
                        cost: finite_cost(e.cost + cost + slid + guide),
                    };
                    push_lazy(next, &mut next_len, child);
                }
                // n <= last_node < u32::MAX here, unless the take ends on the last
                // possible node: stop rather than wrap.
                let Some(after) = n.checked_add(1) else { break };
                n = after;
            }
        }
        if matches!(goal, Goal::Reach { .. }) {
            next_len = drop_twins(next.get_mut(..next_len).unwrap_or(&mut []));
        }
        if let Some(l) = level_len.get_mut(j.saturating_add(1)) {
            *l = next_len;
        }
    }

    if per_level {
        // Prediction: each level's finished paths, cheapest first, then the diversity
        // pass over the levels in order (see `super::spread`).
        for (h, len) in done_len.iter().enumerate().take(heaps) {
            let from = h.saturating_mul(cap);
            if let Some(d) = done.get_mut(from..from.saturating_add(cap)) {
                if let Some(d) = d.get_mut(..*len) {
                    d.sort_unstable_by(cheaper);
                }
            }
        }
        let ids = heaps.saturating_mul(cap);
        let far = arena.take::<f32>(ids)?;
        let turn = arena.take::<[[f32; 2]; SAMPLES]>(ids)?;
        let slot = arena.take::<u32>(ids)?;
        let step = arena.take::<u8>(ids)?;
        let seen = arena.take::<u32>(ids)?;
        turn.fill([[0.0; 2]; SAMPLES]);
        let quota = out.len().saturating_mul(p.spread_pool as usize);
        let stride = cache_stride(blob.joints());
        let cache = arena.take_up_to::<[f32; 3]>(cache_points(heaps, quota.min(cap), stride));
        let mut futures = PlanFutures {
            blob,
            entries,
            q,
            level_len: &level_len,
            done,
            done_len: &done_len,
            cap,
            levels: heaps,
            turn,
            reference: [[0.0; 3]; MAX_JOINTS],
            have_reference: false,
            cache,
            stride,
            // Pool paths of a level are its first min(quota, cap).
            quota: quota.min(cap),
        };
        return Ok(spread::select(
            &mut futures,
            quota,
            p.max_overlap,
            out,
            Scratch {
                far,
                slot,
                step,
                seen,
            },
            || [[[0.0; 3]; MAX_JOINTS]; SAMPLES],
        ));
    }

    // Cheapest first, skipping paths that mostly repeat a better one. Futures (a horizon
    // goal) all branch from the present, so for them only frames shared after two paths
    // part count (see `PathPlan::overlap_after_branch`).
    let branching = matches!(goal, Goal::Horizon(_));
    let repeats = move |a: &PathPlan, b: &PathPlan| {
        let shared = if branching {
            a.overlap_after_branch(b)
        } else {
            a.overlap(b)
        };
        shared > p.max_overlap
    };
    let n_done = done_len.first().copied().unwrap_or(0).min(done.len());
    let done = done.get_mut(..n_done).unwrap_or(&mut []);
    // Usually the first few dozen cheapest fill all K slots: visit them cheapest first
    // from a heap instead of sorting all `finished` paths.
    let mut written = 0usize;
    visit_ascending_by(done, cheaper, |d| {
        if let Some(plan) = rebuild(entries, q, &level_len, d) {
            let dup = out.iter().take(written).any(|o| repeats(&plan, o));
            if !dup {
                if let Some(slot) = out.get_mut(written) {
                    *slot = plan;
                    written = written.saturating_add(1);
                }
            }
        }
        written < out.len()
    });
    Ok(written)
}

/// Sorts a level's entries by their state (frame entered, frames played before it), cheapest
/// first within a state, and keeps the cheapest of each state; equally cheap twins are told
/// apart by parent, so which one stays never depends on the sort. Returns how many are kept.
///
/// The order compares every field that tells two entries apart (`seq` follows from
/// `entry_frame`), so core's in-place unstable sort gives the one order any sort would; it
/// took a hand-written heapsort's place, whose twice as many comparisons of these five keys
/// were a fifth of a completion's instructions (BENCHMARKS.md, session 23).
fn drop_twins(level: &mut [Entry]) -> usize {
    level.sort_unstable_by(|a, b| {
        a.entry_frame
            .cmp(&b.entry_frame)
            .then(a.frames_before.cmp(&b.frames_before))
            .then(a.cost.total_cmp(&b.cost))
            .then(a.parent.cmp(&b.parent))
            .then(a.jump_from.cmp(&b.jump_from))
    });
    let mut kept = 0usize;
    for i in 0..level.len() {
        let Some(e) = level.get(i).copied() else {
            break;
        };
        let last_kept = kept.checked_sub(1).and_then(|k| level.get(k));
        if last_kept
            .is_some_and(|k| (k.entry_frame, k.frames_before) == (e.entry_frame, e.frames_before))
        {
            continue;
        }
        if let Some(slot) = level.get_mut(kept) {
            *slot = e;
        }
        kept = kept.saturating_add(1);
    }
    kept
}

/// Cheapest first; ties broken by where the path ends in the beam, so the order (and the
/// results) never depend on the sort's internals or the platform.
fn cheaper(a: &Done, b: &Done) -> core::cmp::Ordering {
    a.cost
        .total_cmp(&b.cost)
        .then(a.level.cmp(&b.level))
        .then(a.index.cmp(&b.index))
        .then(a.end_frame.cmp(&b.end_frame))
}

/// Adds `d` to heap `h` (of `cap` each) of `done`.
fn push_done(done: &mut [Done], done_len: &mut [usize], cap: usize, h: usize, d: Done) {
    let from = h.saturating_mul(cap);
    if let (Some(heap), Some(len)) = (
        done.get_mut(from..from.saturating_add(cap)),
        done_len.get_mut(h),
    ) {
        push_lazy(heap, len, d);
    }
}

/// Poses per future that the diversity pass compares, evenly spaced, the last one last.
const SAMPLES: usize = 4;

/// Points one cached future takes: its sampled poses (`joints` each), then a flag (`[1, 1,
/// 1]`: kept).
fn cache_stride(joints: usize) -> usize {
    SAMPLES.saturating_mul(joints).saturating_add(1)
}

/// Points a cache of every pool future takes: `levels` levels of `pool` futures.
fn cache_points(levels: usize, pool: usize, stride: usize) -> usize {
    levels.saturating_mul(pool).saturating_mul(stride)
}

/// Extra arena bytes (beyond [`BeamParams::arena`]) with which the diversity pass keeps
/// the sampled poses of every pool future instead of rebuilding them for each distance:
/// faster, with the same answers. Any part of it helps; none is needed.
pub fn spread_cache_bytes(p: &BeamParams, k: usize, joints: usize) -> usize {
    if p.spread_pool == 0 {
        return 0;
    }
    let levels = (p.max_jumps as usize).saturating_add(1);
    let pool = k
        .saturating_mul(p.spread_pool as usize)
        .min(p.finished as usize);
    let mut plan = ArenaPlan::default();
    plan.take::<[f32; 3]>(cache_points(
        levels,
        pool,
        cache_stride(joints.min(MAX_JOINTS)),
    ));
    plan.bytes()
}

/// The finished paths of a horizon search, for [`spread::select`]: path `level * cap + i`
/// is `done[level * cap + i]`.
///
/// Two futures are compared on [`SAMPLES`] poses along them, root-relative and turned as
/// the restore turns them: every start aligned onto the first prepared path's start (the
/// cheapest jump-free one), every jump's target onto the frame it leaves (rotations about
/// the vertical commute, so only the summed yaw matters); the distance is the sum over the
/// samples of the per-joint RMS distance. Comparing only floor-aligned end poses made a
/// future that turns round equal to one that walks on.
struct PlanFutures<'a, 'b> {
    blob: &'a Blob<'b>,
    entries: &'a [Entry],
    q: usize,
    level_len: &'a [usize],
    done: &'a [Done],
    done_len: &'a [usize],
    cap: usize,
    levels: usize,
    /// Summed yaw (`[cos, sin]`) at each sample; `[0, 0]`: not prepared.
    turn: &'a mut [[[f32; 2]; SAMPLES]],
    reference: [[f32; 3]; MAX_JOINTS],
    have_reference: bool,
    /// The sampled poses of pool futures, [`cache_stride`] points each: path `level * cap +
    /// i` (`i < quota`) in slot `level * quota + i`, when the arena had room for it.
    cache: &'a mut [[f32; 3]],
    stride: usize,
    quota: usize,
}

impl PlanFutures<'_, '_> {
    /// Where in `cache` the slot of path `id` lies, if it has one.
    fn slot_range(&self, id: usize) -> Option<core::ops::Range<usize>> {
        let (level, i) = (id.checked_div(self.cap)?, id.checked_rem(self.cap)?);
        if i >= self.quota {
            return None;
        }
        let at = level
            .checked_mul(self.quota)?
            .checked_add(i)?
            .checked_mul(self.stride)?;
        let end = at.checked_add(self.stride)?;
        (end <= self.cache.len()).then_some(at..end)
    }

    fn slot(&self, id: usize) -> Option<&[[f32; 3]]> {
        self.cache.get(self.slot_range(id)?)
    }

    fn slot_mut(&mut self, id: usize) -> Option<&mut [[f32; 3]]> {
        let r = self.slot_range(id)?;
        self.cache.get_mut(r)
    }
}

impl spread::Futures for PlanFutures<'_, '_> {
    type Point = [[[f32; 3]; MAX_JOINTS]; SAMPLES];

    fn levels(&self) -> usize {
        self.levels
    }

    fn cap(&self) -> usize {
        self.cap
    }

    fn len(&self, level: usize) -> usize {
        self.done_len.get(level).copied().unwrap_or(0).min(self.cap)
    }

    fn plan(&self, id: usize) -> Option<PathPlan> {
        rebuild(self.entries, self.q, self.level_len, self.done.get(id)?)
    }

    fn prepare(&mut self, id: usize) {
        let Some(plan) = self.plan(id) else {
            return;
        };
        let blob = self.blob;
        let j = blob.joints();
        let mut a = [[0.0f32; 3]; MAX_JOINTS];
        let mut b = [[0.0f32; 3]; MAX_JOINTS];
        let mut t = [[1.0f32, 0.0]; SAMPLES];
        // The summed yaw up to each segment, written to the samples that fall in it.
        let mut yaw = Yaw::IDENTITY;
        let mut prev_last = 0u32;
        let mut played = 0u32;
        let total = plan.frames();
        for (k, seg) in plan.segments().iter().enumerate() {
            if blob.pose(seg.first as usize, &mut a).is_none() {
                break;
            }
            let onto = if k == 0 {
                if !self.have_reference {
                    self.reference = a;
                    self.have_reference = true;
                }
                Some(&self.reference)
            } else if blob
                .pose(prev_last.saturating_add(1) as usize, &mut b)
                .is_some()
            {
                Some(&b)
            } else {
                None
            };
            if let Some(onto) = onto {
                let r = align(a.get(..j).unwrap_or(&[]), onto.get(..j).unwrap_or(&[])).yaw;
                yaw = r.then(yaw);
            }
            let next = played.saturating_add(seg.len());
            for (i, slot) in t.iter_mut().enumerate() {
                let at = sample_offset(total, i);
                if at >= played && at < next {
                    *slot = [yaw.cos, yaw.sin];
                }
            }
            played = next;
            prev_last = seg.last;
        }
        if let Some(slot) = self.turn.get_mut(id) {
            *slot = t;
        }
        // Keep the sampled poses (what `point` would build) when the cache has a slot for
        // this path.
        let Some((flag, poses)) = self.slot_mut(id).and_then(|s| s.split_last_mut()) else {
            return;
        };
        let mut kept = !t.iter().any(|y| y[0] == 0.0 && y[1] == 0.0);
        for (i, (dst, yaw)) in poses.chunks_exact_mut(j.max(1)).zip(t.iter()).enumerate() {
            kept &= turned_pose(blob, &plan, i, *yaw, &mut a);
            for (d, p) in dst.iter_mut().zip(a.iter()) {
                *d = *p;
            }
        }
        *flag = if kept { [1.0; 3] } else { [0.0; 3] };
    }

    fn point(&self, id: usize, out: &mut Self::Point) -> bool {
        let Some(t) = self.turn.get(id).copied() else {
            return false;
        };
        if t.iter().any(|y| y[0] == 0.0 && y[1] == 0.0) {
            return false;
        }
        let Some(plan) = self.plan(id) else {
            return false;
        };
        let mut ok = true;
        for (i, (pose, yaw)) in out.iter_mut().zip(t.iter()).enumerate() {
            ok &= turned_pose(self.blob, &plan, i, *yaw, pose);
        }
        ok
    }

    fn dist(&self, a: &Self::Point, b: &Self::Point) -> f32 {
        let j = self.blob.joints();
        let mut dist = 0.0f32;
        for (pa, pb) in a.iter().zip(b.iter()) {
            let sq = sum_sq_diff(pa.get(..j).unwrap_or(&[]), pb.get(..j).unwrap_or(&[]));
            dist += libm::sqrtf(sq / j.max(1) as f32);
        }
        dist
    }

    fn cached_dist(&self, id: usize, p: &Self::Point) -> Option<f32> {
        let slot = self.slot(id)?;
        let (flag, poses) = slot.split_last()?;
        if *flag != [1.0; 3] {
            return None;
        }
        // The same sums in the same order as `dist`, so the same value to the last bit.
        let j = self.blob.joints();
        let mut dist = 0.0f32;
        for (pa, pb) in poses.chunks_exact(j.max(1)).zip(p.iter()) {
            let sq = sum_sq_diff(pa, pb.get(..j).unwrap_or(&[]));
            dist += libm::sqrtf(sq / j.max(1) as f32);
        }
        Some(dist)
    }
}

/// Sum of squared differences of two poses' coordinates (as many joints as the shorter
/// has). Eight running sums over the flat coordinates, added up in a fixed order: the
/// compiler turns the loop into vector code, and the result is the same on every target.
fn sum_sq_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    let n = a.len().min(b.len());
    let a: &[f32] = bytemuck::cast_slice(a.get(..n).unwrap_or(&[]));
    let b: &[f32] = bytemuck::cast_slice(b.get(..n).unwrap_or(&[]));
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (xa, xb) in ca.zip(cb) {
        for ((s, x), y) in acc.iter_mut().zip(xa).zip(xb) {
            let d = x - y;
            *s += d * d;
        }
    }
    for ((s, x), y) in acc.iter_mut().zip(ra).zip(rb) {
        let d = x - y;
        *s += d * d;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// Frame offset along a path of `total` frames of sample `i` (the last sample is the
/// last frame).
fn sample_offset(total: u32, i: usize) -> u32 {
    let n = SAMPLES as u64;
    let at = (total.saturating_sub(1) as u64)
        .saturating_mul((i as u64).saturating_add(1))
        .checked_div(n)
        .unwrap_or(0);
    u32::try_from(at).unwrap_or(u32::MAX)
}

/// The database frame at offset `at` along `plan`.
fn frame_at(plan: &PathPlan, at: u32) -> Option<u32> {
    let mut left = at;
    for seg in plan.segments() {
        if left < seg.len() {
            return seg.first.checked_add(left);
        }
        left = left.saturating_sub(seg.len());
    }
    plan.segments().last().map(|s| s.last)
}

/// Sample `i` of `plan` relative to its root (joint 0), turned by `yaw` (`[cos, sin]`).
fn turned_pose(
    blob: &Blob,
    plan: &PathPlan,
    i: usize,
    yaw: [f32; 2],
    out: &mut [[f32; 3]; MAX_JOINTS],
) -> bool {
    let Some(frame) = frame_at(plan, sample_offset(plan.frames(), i)) else {
        return false;
    };
    if blob.pose(frame as usize, out).is_none() {
        return false;
    }
    let y = Yaw {
        cos: yaw[0],
        sin: yaw[1],
    };
    let Some(root) = out.first().copied() else {
        return false;
    };
    for p in out.iter_mut().take(blob.joints()) {
        *p = y.apply([p[0] - root[0], p[1] - root[1], p[2] - root[2]]);
    }
    true
}

/// Follows parent links from a finished entry back to level 0.
fn rebuild(entries: &[Entry], q: usize, level_len: &[usize], d: &Done) -> Option<PathPlan> {
    let mut plan = PathPlan::default();
    let levels = (d.level as usize).saturating_add(1);
    let mut idx = d.index as usize;
    let mut end = d.end_frame;
    for level in (0..levels).rev() {
        if idx >= *level_len.get(level)? {
            return None;
        }
        let e = entries.get(level.checked_mul(q)?.checked_add(idx)?)?;
        *plan.segments.get_mut(level)? = Segment {
            first: e.entry_frame,
            last: end,
        };
        end = e.jump_from.checked_sub(1)?;
        idx = e.parent as usize;
    }
    plan.count = levels as u32;
    plan.cost = d.cost;
    Some(plan)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(entry_frame: u32, frames_before: u32, cost: f32, parent: u32) -> Entry {
        Entry {
            entry_frame,
            seq: 0,
            frames_before,
            parent,
            jump_from: 0,
            cost,
        }
    }

    #[test]
    fn drop_twins_keeps_the_cheapest_of_each_state() {
        let mut level = [
            entry(40, 10, 0.9, 0),
            entry(40, 12, 0.5, 1), // same frame, other timing: not a twin
            entry(40, 10, 0.3, 2), // the cheaper twin of the first
            entry(80, 10, 0.7, 3),
            entry(40, 10, 0.6, 4),
        ];
        assert_eq!(drop_twins(&mut level), 3);
        let state = |e: &Entry| (e.entry_frame, e.frames_before, e.cost, e.parent);
        assert_eq!(state(&level[0]), (40, 10, 0.3, 2));
        assert_eq!(state(&level[1]), (40, 12, 0.5, 1));
        assert_eq!(state(&level[2]), (80, 10, 0.7, 3));
    }

    #[test]
    fn drop_twins_matches_a_brute_force_on_random_levels() {
        let mut seed = 7u32;
        let mut next = |m: u32| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) % m
        };
        for _ in 0..200 {
            let n = next(40) as usize;
            let mut level = [Entry::default(); 40];
            for (i, e) in level.iter_mut().enumerate().take(n) {
                *e = entry(next(5), next(3), next(4) as f32 * 0.25, i as u32);
            }
            let original = level;
            let kept = drop_twins(&mut level[..n]);
            // Every state of the original appears once, with its cheapest cost.
            for e in &original[..n] {
                let same = |k: &&Entry| {
                    (k.entry_frame, k.frames_before) == (e.entry_frame, e.frames_before)
                };
                let cheapest = original[..n]
                    .iter()
                    .filter(same)
                    .map(|k| k.cost)
                    .fold(f32::INFINITY, f32::min);
                let mut found = level[..kept].iter().filter(same);
                assert_eq!(found.next().map(|k| k.cost), Some(cheapest));
                assert!(found.next().is_none(), "a state kept twice");
            }
            assert!(kept <= n);
        }
    }

    #[test]
    fn drop_twins_on_no_twins_and_on_nothing() {
        let mut level = [entry(1, 0, 0.2, 0), entry(2, 0, 0.1, 1)];
        assert_eq!(drop_twins(&mut level), 2);
        assert_eq!(drop_twins(&mut []), 0);
    }
}
