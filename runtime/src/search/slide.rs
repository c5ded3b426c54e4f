//! Foot slide of the database's own frames, for a completion cost that prefers clean
//! contacts.
//!
//! The foot lock in [`crate::restore`] holds a foot that is down and slow, but a foot that
//! shuffles along the floor (low, and faster than the lock's contact speed) is played as
//! recorded. Which takes a path plays decides how much of that it has, so the search can
//! charge for it: [`CompletionOptions::slide_weight`](super::CompletionOptions) per metre
//! that a leg's ankle moves horizontally while within [`SLIDE_HEIGHT`] of its rest height
//! and faster than [`SLIDE_SPEED`], over the frames each segment plays.
//!
//! The builder stores a prefix per node in the blob (`node_slide`: the slide from its
//! take's first frame to the node's frame, filled by [`node_prefixes`]); a segment's slide
//! is then two lookups plus at most a stride of frames at either end.

use crate::blob::{Blob, SequenceRef, MAX_LEGS};

/// Height above a leg's rest height (metres) below which an ankle counts as on the floor;
/// the restore's default contact height.
pub const SLIDE_HEIGHT: f32 = 0.025;

/// Horizontal ankle speed (m/s) above which a low foot slides: the restore's default
/// contact speed, below which its lock holds the foot instead.
pub const SLIDE_SPEED: f32 = 0.5;

/// Fills `prefix` (one per node of `blob`) with what the blob's `node_slide` section
/// holds: per take, the running sum of the slide from its first frame to each node's
/// frame. The builder's; a blob without legs slides 0.
pub fn node_prefixes(blob: &Blob, prefix: &mut [f32]) {
    prefix.fill(0.0);
    if blob.legs().is_empty() {
        return;
    }
    for s in 0..blob.sequence_count() {
        let Some(seq) = blob.sequence(s) else {
            continue;
        };
        let mut acc = 0.0f32;
        let mut at = seq.first_frame;
        for k in 0..seq.nodes {
            let Some(n) = seq.first_node.checked_add(k) else {
                break;
            };
            let Some(f) = blob.node_frame(n) else { break };
            acc += frames_slide(blob, at, f);
            at = at.max(f);
            if let Some(p) = prefix.get_mut(n as usize) {
                *p = acc;
            }
        }
    }
}

/// Slide from the first frame of `seq` to `frame` (0 outside the take or without legs).
pub fn to_frame(blob: &Blob, seq: &SequenceRef, frame: u32) -> f32 {
    let Some(n) = blob.node_at_or_before(seq, frame) else {
        return 0.0;
    };
    let Some(base) = blob.node_slide(n) else {
        return 0.0;
    };
    let from = blob.node_frame(n).unwrap_or(frame);
    base + frames_slide(blob, from, frame)
}

/// Slide from the first frame of its take to node `n`'s frame (0 without legs).
pub fn to_node(blob: &Blob, n: u32) -> f32 {
    blob.node_slide(n).unwrap_or(0.0)
}

/// The foot-slide term of a completion's cost: `weight` per metre the played frames
/// slide (see the module docs).
#[derive(Debug)]
pub struct SlideCost<'a> {
    /// Cost per metre.
    pub weight: f32,
    /// Slide from each target's take start to the target (same order as the targets).
    pub at_targets: &'a [f32],
}

impl SlideCost<'_> {
    /// Cost of the frames from `entry` (its slide prefix) to a point of prefix `to`.
    pub(super) fn between(&self, entry: f32, to: f32) -> f32 {
        self.weight * (to - entry).max(0.0)
    }
}

/// Slide over the steps `from -> from + 1 -> ... -> to` (frames of one take). Frames
/// outer and legs inner, so each frame's root is read once.
fn frames_slide(blob: &Blob, from: u32, to: u32) -> f32 {
    let legs = blob.legs();
    let fast = SLIDE_SPEED / blob.fps().max(1.0);
    let fast_sq = fast * fast;
    let mut prev = [None::<[f32; 3]>; MAX_LEGS];
    let mut sum = 0.0f32;
    for f in from..=to {
        let root = blob.root_position(f as usize);
        for (leg, p) in legs.iter().zip(prev.iter_mut()) {
            let cur = root.and_then(|r| {
                let o = blob.joint_offset(f as usize, leg.ankle as usize)?;
                Some([r[0] + o[0], r[1] + o[1], r[2] + o[2]])
            });
            if let (Some(a), Some(b)) = (*p, cur) {
                if a[1].max(b[1]) < leg.rest_height + SLIDE_HEIGHT {
                    let (dx, dz) = (b[0] - a[0], b[2] - a[2]);
                    let d_sq = dx * dx + dz * dz;
                    // Most low steps are slow: no square root for them.
                    if d_sq > fast_sq {
                        sum += libm::sqrtf(d_sq);
                    }
                }
            }
            *p = cur;
        }
    }
    sum
}
