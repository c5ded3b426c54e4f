//! Where each segment of a path goes: the walk both restores share.
//!
//! The position restore ([`RestoreJob`](super::RestoreJob)) and the rotation restore
//! ([`RotationRestoreJob`](crate::rotations::RotationRestoreJob)) must place every database
//! segment identically, or the joint positions and the joint rotations of one result would
//! tell different stories. This walk is the one place that decides:
//!
//! - which junctions the transition network bridges ([`bridged_junctions`]);
//! - each segment's floor transform: it continues from the pose the previous take would
//!   have shown next, so root and heading carry over every jump;
//! - the residual offset at a blended junction, which fades out over `blend` frames (and
//!   whose unfaded part a short segment hands on to the next junction).

use crate::blob::{Blob, MAX_JOINTS};
use crate::error::Error;
use crate::pose::{align, FloorTransform};
use crate::search::plan::{PathPlan, Segment, MAX_SEGMENTS};
use crate::transition::TransitionNet;

use super::Transition;

/// The smoothstep ease `3x² - 2x³` on `[0, 1]`.
pub(crate) fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The network that bridges jumps under `transition`, if any.
pub(crate) fn bridging_net<'a>(
    blob: &'a Blob<'a>,
    transition: Transition,
) -> Option<&'a TransitionNet<'a>> {
    match transition {
        Transition::Blend => None,
        Transition::Auto | Transition::Network => blob.transition_net(),
    }
}

/// Which junctions (by the index of the segment after them) the network bridges: its
/// window must fit, and its gap must not reach into the previous network gap (earlier
/// gaps are filled first, so a context window may read a previous transition clip).
pub(crate) fn bridged_junctions(
    plan: &PathPlan,
    net: Option<&TransitionNet<'_>>,
) -> [bool; MAX_SEGMENTS] {
    let mut by_net = [false; MAX_SEGMENTS];
    let Some(net) = net else { return by_net };
    let (c, m) = (net.context(), net.missing());
    let (half, rest) = (m / 2, m.saturating_sub(m / 2));
    let mut k = 0usize;
    let mut gap_end = 0usize;
    for (i, seg) in plan.segments().iter().enumerate() {
        let len = seg.len() as usize;
        if i > 0
            && k >= half.saturating_add(c)
            && k.saturating_sub(half) >= gap_end
            && len >= rest.saturating_add(c)
        {
            if let Some(b) = by_net.get_mut(i) {
                *b = true;
            }
            gap_end = k.saturating_add(rest);
        }
        k = k.saturating_add(len);
    }
    by_net
}

/// One segment's placement.
pub(crate) struct Placement {
    /// Turns and shifts the segment's database poses on the floor.
    pub transform: FloorTransform,
    /// Per joint, where the motion was heading minus the placed first pose, at the
    /// junction into this segment (zero for the first segment).
    pub residual: [[f32; 3]; MAX_JOINTS],
    /// The network fills the frames around this junction: positions carry no residual.
    pub bridged: bool,
    /// Index of the segment in the path.
    index: usize,
    blend: usize,
}

impl Placement {
    /// How much of the residual is left `m` frames into the segment (1 at the junction).
    pub fn fade(&self, m: usize) -> f32 {
        if self.index == 0 {
            0.0
        } else {
            1.0 - smoothstep(m as f32 / self.blend as f32)
        }
    }

    /// The residual the position restore adds (none where the network bridges).
    pub fn position_offset(&self, q: usize) -> [f32; 3] {
        if self.bridged {
            [0.0; 3]
        } else {
            self.residual.get(q).copied().unwrap_or([0.0; 3])
        }
    }

    /// Database pose `p` of joint `q`, placed, with the position residual left `m`
    /// frames into the segment.
    pub fn place(&self, p: [f32; 3], q: usize, m: usize) -> [f32; 3] {
        let a = self.transform.apply(p);
        let o = self.position_offset(q);
        let w = self.fade(m);
        [a[0] + o[0] * w, a[1] + o[1] * w, a[2] + o[2] * w]
    }
}

/// Walks a path's segments in order, placing each one after the previous.
pub(crate) struct SegmentWalk<'b, 's> {
    blob: &'b Blob<'b>,
    start: &'s [[f32; 3]],
    blend: usize,
    by_net: [bool; MAX_SEGMENTS],
    /// Where the previous take was heading (placed): where the next segment starts.
    next: [[f32; 3]; MAX_JOINTS],
}

impl<'b, 's> SegmentWalk<'b, 's> {
    /// A walk that starts at `start` and bridges with `net` where it fits.
    pub fn new(
        blob: &'b Blob<'b>,
        plan: &PathPlan,
        start: &'s [[f32; 3]],
        blend: usize,
        net: Option<&TransitionNet<'_>>,
    ) -> Self {
        SegmentWalk {
            blob,
            start,
            blend: blend.max(1),
            by_net: bridged_junctions(plan, net),
            next: [[0.0; 3]; MAX_JOINTS],
        }
    }

    /// Whether the network bridges the junction into segment `i`.
    pub fn bridged(&self, i: usize) -> bool {
        self.by_net.get(i).copied().unwrap_or(false)
    }

    /// Places segment `i` (call in order, each followed by [`SegmentWalk::advance`]).
    pub fn place(&self, i: usize, seg: &Segment) -> Result<Placement, Error> {
        let j = self.blob.joints();
        let mut pose = [[0.0f32; 3]; MAX_JOINTS];
        self.blob
            .pose(seg.first as usize, &mut pose)
            .ok_or(Error::BadOption { what: "frame" })?;
        let first = pose.get(..j).unwrap_or(&[]);
        let mut residual = [[0.0f32; 3]; MAX_JOINTS];
        let transform = if i == 0 {
            align(first, self.start)
        } else {
            let target = self.next.get(..j).unwrap_or(&[]);
            let t = align(first, target);
            for ((o, tg), f) in residual.iter_mut().zip(target).zip(first) {
                let a = t.apply(*f);
                *o = [tg[0] - a[0], tg[1] - a[1], tg[2] - a[2]];
            }
            t
        };
        Ok(Placement {
            transform,
            residual,
            bridged: self.bridged(i),
            index: i,
            blend: self.blend,
        })
    }

    /// Records where the motion heads after segment `seg` placed by `p`: the pose its
    /// take would show next, with what is left of the segment's own fade, so that a
    /// short segment hands its residual on instead of dropping it at the next junction.
    pub fn advance(&mut self, seg: &Segment, p: &Placement) -> Result<(), Error> {
        let mut pose = [[0.0f32; 3]; MAX_JOINTS];
        let src = next_frame(self.blob, seg);
        self.blob
            .pose(src, &mut pose)
            .ok_or(Error::BadOption { what: "frame" })?;
        let m = seg.len() as usize;
        for (q, (n, f)) in self.next.iter_mut().zip(&pose).enumerate() {
            *n = p.place(*f, q, m);
        }
        Ok(())
    }
}

/// The frame the take would show after `seg` (its last frame at the end of a take).
pub(crate) fn next_frame(blob: &Blob, seg: &Segment) -> usize {
    let after = (seg.last as usize).saturating_add(1);
    let in_take = blob
        .sequence_of_frame(seg.last)
        .is_some_and(|s| (after as u32) < s.first_frame.saturating_add(s.frames));
    if in_take {
        after
    } else {
        seg.last as usize
    }
}
