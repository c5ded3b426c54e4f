//! Where a completion arrives on the floor, for a cost that prefers paths ending where the
//! end pose stands ([`CompletionOptions::placement_weight`](super::CompletionOptions)).
//!
//! The restore places every segment of a path so that it continues from where the last
//! one left off (`restore/segments.rs`): the first on the start pose, each later one
//! floor-aligned onto the frame its predecessor's take would have shown next. The search
//! follows the same rule, one floor transform per entry of the beam (computed once, when
//! the entry is expanded, from its parent's), so it knows where each finished path's last
//! frame lands. The cost is `weight` times the RMS horizontal distance (metres) between
//! that landed pose and the end pose as given: it grows with both the distance and the
//! difference in facing, which is what the restore's
//! [`place_end`](crate::restore::RestoreOptions::place_end) bend has to make up.
//!
//! Only finished paths know where they land, and the beam keeps the cheapest partial
//! paths before that: on long completions it then rarely holds one that lands near the
//! end. So every jump is charged too, the same weight per metre that the path's root
//! strays from the straight schedule (the point as far from the start's root towards the
//! end's as the share of the time played). This steers the beam towards paths that keep
//! up; it is a guide, not a bound, and it prefers steady progress over a detour. A path
//! that finishes gets its guide back (the beam keeps it per entry beside the transform),
//! so the results are ranked by where they land, not by how they got there.
//!
//! The junction residual the restore fades in is left out: with segments of at least
//! `blend` frames it has faded before the next junction, so the two agree.

use super::beam::Entry;
use crate::blob::{Blob, MAX_JOINTS};
use crate::pose::{align, FloorTransform, Yaw};

/// An entry's floor transform and the guide its path was charged, as plain numbers for
/// arena storage: `[cos, sin, shift x, shift z, guide]`.
pub(crate) type Packed = [f32; 5];

pub(crate) fn pack(t: FloorTransform, guided: f32) -> Packed {
    [t.yaw.cos, t.yaw.sin, t.shift[0], t.shift[1], guided]
}

pub(crate) fn unpack(p: Packed) -> (FloorTransform, f32) {
    let t = FloorTransform {
        yaw: Yaw {
            cos: p[0],
            sin: p[1],
        },
        shift: [p[2], p[3]],
    };
    (t, p[4])
}

/// The placement term of a completion's cost.
#[derive(Debug)]
pub struct PlacementCost<'a> {
    /// Cost per metre of RMS horizontal distance from the end pose.
    pub weight: f32,
    /// The start pose (global): where the first segment is placed.
    pub start: &'a [[f32; 3]],
    /// The end pose (global).
    pub end: &'a [[f32; 3]],
    /// Each end candidate's database pose, `joints` points per target, in target order.
    pub target_poses: &'a [[f32; 3]],
}

impl PlacementCost<'_> {
    /// The transform that places entry `e`'s segment: onto the start for a first segment
    /// (`parent` None), else onto the frame after the parent's segment, as the parent
    /// placed it. Identity when a frame is missing (a caller-made entry).
    pub(crate) fn entry_transform(
        &self,
        blob: &Blob,
        e: &Entry,
        parent: Option<FloorTransform>,
    ) -> FloorTransform {
        let j = blob.joints();
        let mut first = [[0.0f32; 3]; MAX_JOINTS];
        if blob.pose(e.entry_frame as usize, &mut first).is_none() {
            return FloorTransform::IDENTITY;
        }
        let first = first.get(..j).unwrap_or(&[]);
        let Some(parent) = parent else {
            return align(first, self.start);
        };
        let mut next = [[0.0f32; 3]; MAX_JOINTS];
        if blob.pose(e.jump_from as usize, &mut next).is_none() {
            return FloorTransform::IDENTITY;
        }
        for p in next.iter_mut().take(j) {
            *p = parent.apply(*p);
        }
        align(first, next.get(..j).unwrap_or(&[]))
    }

    /// Cost of a jump out of database frame `frame` (its segment placed by `t`) after
    /// `played` of the `frames` frames: the weight times how far (metres, on the floor)
    /// its root is from the straight schedule, the point `played / frames` of the way
    /// from the start's root to the end's.
    pub(crate) fn on_the_way(
        &self,
        blob: &Blob,
        t: &FloorTransform,
        frame: u32,
        played: u32,
        frames: u32,
    ) -> f32 {
        let (Some(r), Some(s), Some(e)) = (
            blob.root_position(frame as usize),
            self.start.first(),
            self.end.first(),
        ) else {
            return 0.0;
        };
        let p = t.apply(r);
        let f = (played as f32 / frames.max(1) as f32).min(1.0);
        let g = [s[0] + (e[0] - s[0]) * f, s[2] + (e[2] - s[2]) * f];
        let (dx, dz) = (p[0] - g[0], p[2] - g[1]);
        self.weight * libm::sqrtf(dx * dx + dz * dz)
    }

    /// Cost of ending on target `k` with the last segment placed by `t`.
    pub(crate) fn at_target(&self, t: &FloorTransform, k: usize, joints: usize) -> f32 {
        let from = k.saturating_mul(joints);
        let Some(pose) = self.target_poses.get(from..from.saturating_add(joints)) else {
            return 0.0;
        };
        let mut sum = 0.0f32;
        for (p, e) in pose.iter().zip(self.end) {
            let a = t.apply(*p);
            let (dx, dz) = (a[0] - e[0], a[2] - e[2]);
            sum += dx * dx + dz * dz;
        }
        self.weight * libm::sqrtf(sum / joints.max(1) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_keeps_the_transform() {
        let t = FloorTransform {
            yaw: Yaw::from_angle(0.3),
            shift: [1.5, -2.0],
        };
        assert_eq!(unpack(pack(t, 0.25)), (t, 0.25));
    }

    #[test]
    fn the_cost_is_the_weighted_rms_floor_distance() {
        let end = [[0.0, 1.0, 0.0], [0.2, 0.5, 0.0]];
        // The target pose is the end pose moved 3 m along x (heights differ, which the
        // floor distance ignores).
        let target = [[3.0, 0.0, 0.0], [3.2, 0.0, 0.0]];
        let c = PlacementCost {
            weight: 2.0,
            start: &end,
            end: &end,
            target_poses: &target,
        };
        let at = c.at_target(&FloorTransform::IDENTITY, 0, 2);
        assert!((at - 6.0).abs() < 1e-5, "{at}");
        let back = FloorTransform {
            yaw: Yaw::IDENTITY,
            shift: [-3.0, 0.0],
        };
        assert!(c.at_target(&back, 0, 2).abs() < 1e-6);
        // A target index past the poses costs nothing rather than reading out of bounds.
        assert_eq!(c.at_target(&back, 5, 2), 0.0);
    }
}
