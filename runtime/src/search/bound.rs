//! D(·, T): the fewest jumps from each node to the end candidates, per query.
//!
//! The paper precomputes all-pairs jump counts with Floyd-Warshall (N² memory). Here one
//! layered sweep per query gives the same bound in O(N·J + E) time and one byte per node.
//! It relies on two facts of the graph: a node's sequence predecessor is the node before
//! it (implicit), and transition edges are symmetric (validated by `Blob::open`), so the
//! reverse graph needs no storage of its own.

use crate::blob::Blob;

/// Stored for nodes from which no end candidate is reachable within the jump limit.
pub const UNREACHABLE: u8 = u8::MAX;

/// An end candidate: a database frame the motion may finish on.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Target {
    /// Global frame.
    pub frame: u32,
    /// Its sequence.
    pub seq: u32,
    /// Match cost (normalized pose distance to the requested end pose).
    pub cost: f32,
}

/// Fills `dist[n]` with the fewest jumps from "entering node `n`" to some target, or
/// [`UNREACHABLE`] beyond `max_jumps`. A path that enters a take at node `n` may leave it
/// at a later node `m` only when `frame(m) >= frame(n) + min_segment`; likewise it may end
/// on target frame `g` only when `g >= frame(n) + min_segment`.
pub fn jumps_to_targets(
    blob: &Blob,
    targets: &[Target],
    max_jumps: u8,
    min_segment: u32,
    dist: &mut [u8],
) {
    dist.fill(UNREACHABLE);
    // Level 0: every node early enough in a target's take to walk to it.
    for t in targets {
        if let Some(seq) = blob.sequence(t.seq as usize) {
            mark_before(blob, seq, t.frame.saturating_sub(min_segment), 0, dist);
        }
    }
    // Level k + 1: nodes that can walk to a transition leading to a level-k node.
    for k in 0..max_jumps {
        let mut changed = false;
        for m in 0..dist.len() {
            if dist.get(m).copied() != Some(k) {
                continue;
            }
            for target in blob.transition_targets(m as u32) {
                // Marked nodes form a prefix of their take: once `target` is marked, so is
                // everything before it, which is all this edge could add. By far the
                // commonest case after the first levels, and one byte to read.
                if dist.get(target as usize).is_some_and(|&d| d != UNREACHABLE) {
                    continue;
                }
                // By symmetry `target -> m` is a transition too.
                let Some(f) = blob.node_frame(target) else {
                    continue;
                };
                let limit = f.saturating_sub(min_segment);
                // Shortcut: when the node before `target` is in its take and early enough,
                // it is the last node at or before `limit`; marked nodes form a prefix of
                // their take, so if it is marked already there is nothing to add.
                if limit < f {
                    if let Some(prev) = target.checked_sub(1) {
                        let same =
                            blob.node_sequence_index(prev) == blob.node_sequence_index(target);
                        if same
                            && blob.node_frame(prev).is_some_and(|p| p <= limit)
                            && dist.get(prev as usize).is_some_and(|&d| d != UNREACHABLE)
                        {
                            continue;
                        }
                    }
                }
                let Some(seq) = blob.sequence_of_node(target) else {
                    continue;
                };
                changed |= mark_before(blob, seq, limit, k.saturating_add(1), dist);
            }
        }
        if !changed {
            break;
        }
    }
}

/// Marks the nodes of `seq` whose frame is at most `limit` with `level`, walking back from
/// the last such node until a node already marked: marked nodes always form a prefix of
/// their take, so this touches each node once over the whole sweep.
fn mark_before(
    blob: &Blob,
    seq: crate::blob::SequenceRef,
    limit: u32,
    level: u8,
    dist: &mut [u8],
) -> bool {
    let Some(mut n) = blob.node_at_or_before(&seq, limit) else {
        return false;
    };
    let mut changed = false;
    loop {
        match dist.get_mut(n as usize) {
            Some(d) if *d == UNREACHABLE => {
                *d = level;
                changed = true;
            }
            _ => break,
        }
        if n == seq.first_node {
            break;
        }
        // n > first_node here; saturating keeps a hostile `seq` from wrapping.
        n = n.saturating_sub(1);
    }
    changed
}

/// Stored for nodes from which no target can be reached.
pub const NO_FRAMES: u32 = u32::MAX;

/// The scratch [`frames_to_targets`] works in: one byte per take, one `u32` per node.
pub struct FrameBoundScratch<'a> {
    /// One per take.
    pub dirty: &'a mut [u8],
    /// One per node.
    pub via: &'a mut [u32],
}

/// Fills `frames[n]` with a lower bound on the frames a path needs from entering node `n`
/// to finishing on a target (first frame of the entry included, the target frame too), or
/// [`NO_FRAMES`] when it needs more than `cap` frames (the longest acceptable path).
///
/// F(m) = min( g - e + 1 over targets g in m's take with g >= e + min_segment,
///             frame(x) - e + F(m') over exits x of m's take with frame(x) >= e + min_segment
///             and transitions x -> m' ), where e = frame(m).
/// Up to `rounds` relaxation sweeps are made in place, each a backward pass (a running
/// suffix minimum) over only the takes next to one that changed in the sweep before, so
/// the work follows the frontier instead of the whole graph; `cap` stops the frontier at
/// the longest useful length. Values only ever come down to lengths of real paths, and
/// any count of sweeps leaves a valid lower bound on the paths with at most `rounds`
/// jumps, which is what the beam prunes with. `dirty` is scratch, one byte per take;
/// `via` is scratch, one per node: the best F over the node's transitions, kept up to date
/// as F comes down, so a sweep reads it instead of walking every exit's transitions again.
pub fn frames_to_targets(
    blob: &Blob,
    targets: &[Target],
    rounds: u8,
    min_segment: u32,
    cap: u32,
    frames: &mut [u32],
    scratch: FrameBoundScratch<'_>,
) {
    let FrameBoundScratch { dirty, via } = scratch;
    frames.fill(NO_FRAMES);
    dirty.fill(0);
    via.fill(NO_FRAMES);
    for t in targets {
        let Some(seq) = blob.sequence(t.seq as usize) else {
            continue;
        };
        let Some(last) = blob.node_at_or_before(&seq, t.frame.saturating_sub(min_segment)) else {
            continue;
        };
        for n in seq.first_node..=last {
            let (Some(e), Some(slot)) = (blob.node_frame(n), frames.get_mut(n as usize)) else {
                continue;
            };
            if t.frame >= e && t.frame.saturating_sub(e) < cap {
                *slot = (*slot).min(t.frame.saturating_sub(e).saturating_add(1));
                mark_neighbours(blob, n, *slot, dirty, via);
            }
        }
    }
    // dirty: 1 = sweep in this round, 2 = sweep in the next round. The targets' neighbours
    // were flagged for the next round: that is the first one.
    for d in dirty.iter_mut() {
        *d = u8::from(*d == 2);
    }
    for _ in 0..rounds {
        let mut any = false;
        for s in 0..blob.sequence_count() {
            if dirty.get(s).copied() != Some(1) {
                continue;
            }
            if let Some(d) = dirty.get_mut(s) {
                *d = 0;
            }
            let Some(seq) = blob.sequence(s) else {
                continue;
            };
            if sweep_take(blob, &seq, min_segment, cap, frames, dirty, via) {
                any = true;
            }
        }
        if !any {
            break;
        }
        for d in dirty.iter_mut() {
            *d = u8::from(*d == 2);
        }
    }
}

/// Flags for the next sweep every take with a transition into node `n`, whose bound just
/// came down to `f` (transitions are symmetric, so these are the takes `n` links to), and
/// lowers those nodes' `via` to `f`. Only the changed nodes' neighbours can improve, so
/// nothing else is swept again.
fn mark_neighbours(blob: &Blob, n: u32, f: u32, dirty: &mut [u8], via: &mut [u32]) {
    for target in blob.transition_targets(n) {
        if let Some(v) = via.get_mut(target as usize) {
            *v = (*v).min(f);
        }
        if let Some(t) = blob.node_sequence_index(target) {
            if let Some(d) = dirty.get_mut(t as usize) {
                // Not yet swept this round (1) stays 1; otherwise sweep next round.
                if *d == 0 {
                    *d = 2;
                }
            }
        }
    }
}

/// One backward pass over a take: F(m) <- min(F(m), min over exits x at least
/// `min_segment` after m of frame(x) - frame(m) + via(x)), where via(x), the best F over
/// x's transitions, is read when x is first admitted, as it stands then.
fn sweep_take(
    blob: &Blob,
    seq: &crate::blob::SequenceRef,
    min_segment: u32,
    cap: u32,
    frames: &mut [u32],
    dirty: &mut [u8],
    via: &mut [u32],
) -> bool {
    let mut changed = false;
    let first = seq.first_node;
    let last = first.saturating_add(seq.nodes.saturating_sub(1));
    // best = min over exits x >= pointer of frame(x) + X(x), as u64 to avoid overflow.
    let mut best = u64::MAX;
    let mut x = last as i64;
    let mut m = last as i64;
    while m >= first as i64 {
        let Some(e) = blob.node_frame(m as u32) else {
            break;
        };
        // Admit every exit at least min_segment frames after m.
        while x >= first as i64 {
            let Some(fx) = blob.node_frame(x as u32) else {
                break;
            };
            if (fx as u64) < (e as u64).saturating_add(min_segment as u64) {
                break;
            }
            let v = via.get(x as usize).copied().unwrap_or(NO_FRAMES);
            if v != NO_FRAMES {
                best = best.min((fx as u64).saturating_add(v as u64));
            }
            x = x.saturating_sub(1);
        }
        if best != u64::MAX {
            let cand = best.saturating_sub(e as u64);
            if cand > cap as u64 {
                m = m.saturating_sub(1);
                continue;
            }
            if let Some(slot) = frames.get_mut(m as usize) {
                if cand < *slot as u64 {
                    *slot = cand as u32;
                    changed = true;
                    mark_neighbours(blob, m as u32, cand as u32, dirty, via);
                }
            }
        }
        m = m.saturating_sub(1);
    }
    changed
}
