//! Meeting the end pose where it stands ([`RestoreOptions::place_end`](super::RestoreOptions::place_end)).
//!
//! A path of database clips arrives wherever its clips carry it: by default the restore
//! meets the end pose's posture, but on the floor where the motion arrives and facing the
//! way it arrives. With `place_end` the motion is bent instead, so that its last frame is
//! the end pose as given. `θ` and the landing point come from floor-plane Procrustes of
//! the arrived last frame onto the end pose, as everywhere. Then, frame by frame:
//!
//! - the heading turns by `w θ`, `w` a smoothstep from 0 on the first frame to 1 on the
//!   last, about the frame's own root;
//! - the root's path is walked again with each step turned the same way, so the
//!   direction of travel turns with the heading (no crabbing), and what is still missing
//!   at the end is added as `w` times a shift.
//!
//! A planted foot then moves only by its distance from the root times the change of
//! `w θ` in a frame, plus the shift's share of that frame: the bend adds foot slide in
//! proportion to how far the path lands from the end pose, which is what the search's
//! [`placement_weight`](crate::search::CompletionOptions::placement_weight) keeps small,
//! and the foot lock (step 7) holds the planted feet against the rest. Turning the whole
//! path about its start instead would swing a long path's end by metres for a few
//! degrees of heading.

use super::segments::smoothstep;
use crate::pose::{align, Yaw};

/// The bend of one motion: how far it turns, and the shift still owed at the end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct EndBend {
    theta: f32,
    last: usize,
    /// Added at the last frame (scaled by `w` before it), on the floor.
    shift: [f32; 2],
}

/// Where one frame goes: `x -> to + yaw (x - from)` on the floor, heights unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FrameMap {
    /// The frame's turn.
    pub yaw: Yaw,
    from: [f32; 2],
    to: [f32; 2],
}

impl FrameMap {
    /// A point of the frame, moved.
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = self
            .yaw
            .apply([p[0] - self.from[0], 0.0, p[2] - self.from[1]]);
        [r[0] + self.to[0], p[1], r[2] + self.to[1]]
    }
}

/// Walks a motion's roots in frame order and says where each frame goes.
pub(crate) struct BendWalk {
    bend: EndBend,
    /// The previous frame's root as it was, and where the walk put it (before the shift).
    prev: Option<([f32; 2], [f32; 2])>,
}

impl EndBend {
    /// The bend that takes a motion of `frames` frames, whose root is `root(i)` on frame
    /// `i` and whose last frame is `arrived` (with root `arrived_root`), onto `end`
    /// (`arrived` and `end` are whole poses, compared by floor-plane Procrustes).
    pub fn new(
        frames: usize,
        root: impl Fn(usize) -> [f32; 3],
        arrived: &[[f32; 3]],
        end: &[[f32; 3]],
        arrived_root: [f32; 3],
    ) -> EndBend {
        let t = align(arrived, end);
        let target = t.apply(arrived_root);
        let mut bend = EndBend {
            theta: t.yaw.angle(),
            last: frames.saturating_sub(1),
            shift: [0.0; 2],
        };
        // Walk once without the shift to see where the turned steps land.
        let mut walk = bend.walk();
        let mut landed = [arrived_root[0], arrived_root[2]];
        for i in 0..frames {
            landed = walk.step(i, root(i)).to;
        }
        bend.shift = [target[0] - landed[0], target[2] - landed[1]];
        bend
    }

    /// The bend's weight on frame `i`: 0 on the first, 1 on the last.
    fn weight(&self, i: usize) -> f32 {
        smoothstep(i as f32 / self.last.max(1) as f32)
    }

    /// The turn of frame `i`, radians.
    pub fn turn(&self, i: usize) -> f32 {
        self.theta * self.weight(i)
    }

    /// A walk over the frames, from the first.
    pub fn walk(&self) -> BendWalk {
        BendWalk {
            bend: *self,
            prev: None,
        }
    }
}

impl BendWalk {
    /// Where frame `i` goes, given its root as it was; call for `i = 0, 1, ...` in order.
    pub fn step(&mut self, i: usize, root: [f32; 3]) -> FrameMap {
        let b = &self.bend;
        let w = b.weight(i);
        let yaw = Yaw::from_angle(b.theta * w);
        let here = [root[0], root[2]];
        let walked = match self.prev {
            None => here,
            Some((was, put)) => {
                let d = yaw.apply([here[0] - was[0], 0.0, here[1] - was[1]]);
                [put[0] + d[0], put[1] + d[2]]
            }
        };
        self.prev = Some((here, walked));
        FrameMap {
            yaw,
            from: here,
            to: [walked[0] + w * b.shift[0], walked[1] + w * b.shift[1]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(at: [f32; 2], yaw: f32) -> [[f32; 3]; 3] {
        let y = Yaw::from_angle(yaw);
        let p = [[0.0, 1.0, 0.0], [0.3, 0.5, 0.1], [-0.2, 1.5, 0.2]];
        p.map(|q| {
            let r = y.apply(q);
            [r[0] + at[0], r[1], r[2] + at[1]]
        })
    }

    /// A walk along x at 1 m per frame: frame `i`'s root (that of `pose([i, 0], 0)`).
    fn straight(i: usize) -> [f32; 3] {
        [i as f32, 1.0, 0.0]
    }

    #[test]
    fn the_last_frame_lands_on_the_end_pose_and_the_first_stays() {
        let n = 11;
        let arrived = pose([10.0, 0.0], 0.0);
        let end = pose([9.0, 2.5], 0.6);
        let b = EndBend::new(n, straight, &arrived, &end, arrived[0]);
        let mut walk = b.walk();
        let first_map = walk.step(0, straight(0));
        let mut last_map = first_map;
        for i in 1..n {
            last_map = walk.step(i, straight(i));
        }
        for (a, e) in arrived.iter().zip(&end) {
            let p = last_map.apply(*a);
            for k in 0..3 {
                assert!((p[k] - e[k]).abs() < 1e-4, "{p:?} vs {e:?}");
            }
        }
        let first = pose([0.0, 0.0], 0.0);
        for q in first {
            assert_eq!(first_map.apply(q), q);
        }
        assert!((b.turn(n - 1) - 0.6).abs() < 1e-5 && b.turn(0) == 0.0);
    }

    #[test]
    fn a_pure_turn_bends_the_path_without_a_shift_to_spare() {
        // The end is where a path that turns its steps smoothly by 90 degrees lands: the
        // walk itself gets there, so the shift is (nearly) zero.
        let n = 41;
        let theta = core::f32::consts::FRAC_PI_2;
        let b0 = EndBend {
            theta,
            last: n - 1,
            shift: [0.0; 2],
        };
        let mut walk = b0.walk();
        let mut landed = [0.0; 2];
        for i in 0..n {
            landed = walk.step(i, straight(i)).to;
        }
        let arrived = pose([(n - 1) as f32, 0.0], 0.0);
        let end = pose(landed, theta);
        let b = EndBend::new(n, straight, &arrived, &end, arrived[0]);
        assert!(
            b.shift[0].abs() < 1e-3 && b.shift[1].abs() < 1e-3,
            "{:?}",
            b.shift
        );
        // Every step keeps its length: the path bends, it does not stretch.
        let mut walk = b.walk();
        let mut prev: Option<[f32; 2]> = None;
        for i in 0..n {
            let to = walk.step(i, straight(i)).to;
            if let Some(p) = prev {
                let len = libm::hypotf(to[0] - p[0], to[1] - p[1]);
                assert!((len - 1.0).abs() < 1e-3, "step {i}: {len}");
            }
            prev = Some(to);
        }
    }
}
