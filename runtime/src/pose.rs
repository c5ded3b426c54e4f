//! Pose math shared by the builder and the runtime.
//!
//! A pose is `J` joint positions `[x, y, z]` in metres, Y up. Poses are compared after
//! aligning one to the other with a rotation about the vertical axis plus a translation on
//! the floor plane: motion graphs (Kovar et al. 2002) use exactly this transform because
//! a character may be anywhere on the floor facing any way, but height and tilt matter.
//! The optimal yaw has a closed form, so the distance needs no trigonometry at all.

/// Largest absolute coordinate, in metres, of a query pose and of a blob's root positions
/// (and about the largest root-relative offset a blob's `pose_scale` can express). Every
/// squared sum over up to 64 joints of such coordinates stays far from `f32` overflow.
pub const MAX_COORD: f32 = 1.0e6;

/// A rotation about the vertical (Y) axis, stored as cosine and sine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Yaw {
    /// cos(theta)
    pub cos: f32,
    /// sin(theta)
    pub sin: f32,
}

impl Yaw {
    /// No rotation.
    pub const IDENTITY: Yaw = Yaw { cos: 1.0, sin: 0.0 };

    /// The rotation by `theta` radians (right-handed, about +Y).
    pub fn from_angle(theta: f32) -> Yaw {
        Yaw {
            cos: libm::cosf(theta),
            sin: libm::sinf(theta),
        }
    }

    /// The angle in radians, in (-pi, pi].
    pub fn angle(self) -> f32 {
        libm::atan2f(self.sin, self.cos)
    }

    /// Rotate a vector about +Y: x' = c x + s z, z' = -s x + c z.
    #[inline]
    pub fn apply(self, v: [f32; 3]) -> [f32; 3] {
        [
            self.cos * v[0] + self.sin * v[2],
            v[1],
            -self.sin * v[0] + self.cos * v[2],
        ]
    }

    /// The inverse rotation.
    pub fn inverse(self) -> Yaw {
        Yaw {
            cos: self.cos,
            sin: -self.sin,
        }
    }

    /// `self` after `first` (apply `first`, then `self`).
    pub fn then(self, first: Yaw) -> Yaw {
        Yaw {
            cos: self.cos * first.cos - self.sin * first.sin,
            sin: self.sin * first.cos + self.cos * first.sin,
        }
    }
}

/// A rigid floor-plane transform: `p -> yaw.apply(p) + [tx, 0, tz]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorTransform {
    /// Rotation about +Y.
    pub yaw: Yaw,
    /// Translation along X and Z.
    pub shift: [f32; 2],
}

impl FloorTransform {
    /// The identity transform.
    pub const IDENTITY: FloorTransform = FloorTransform {
        yaw: Yaw::IDENTITY,
        shift: [0.0, 0.0],
    };

    /// Transform a point.
    #[inline]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = self.yaw.apply(p);
        [r[0] + self.shift[0], r[1], r[2] + self.shift[1]]
    }
}

/// Centroid of the poses' X and Z coordinates.
fn floor_centroid(p: &[[f32; 3]]) -> [f32; 2] {
    let mut c = [0.0f32; 2];
    for q in p {
        c[0] += q[0];
        c[1] += q[2];
    }
    let n = p.len().max(1) as f32;
    [c[0] / n, c[1] / n]
}

/// Sums the closed form needs: cross terms of the floor-centred poses and the residual parts.
struct AlignSums {
    ca: [f32; 2],
    cb: [f32; 2],
    /// sum(b_x a_x + b_z a_z) over centred coordinates
    dot: f32,
    /// sum(b_x a_z - b_z a_x) over centred coordinates
    cross: f32,
    /// sum(|a_xz|^2 + |b_xz|^2) over centred coordinates
    norms: f32,
    /// sum((a_y - b_y)^2)
    vertical: f32,
}

fn align_sums(a: &[[f32; 3]], b: &[[f32; 3]]) -> AlignSums {
    let ca = floor_centroid(a);
    let cb = floor_centroid(b);
    let (mut dot, mut cross, mut norms, mut vertical) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for (p, q) in a.iter().zip(b) {
        let (ax, az) = (p[0] - ca[0], p[2] - ca[1]);
        let (bx, bz) = (q[0] - cb[0], q[2] - cb[1]);
        dot += bx * ax + bz * az;
        cross += bx * az - bz * ax;
        norms += ax * ax + az * az + bx * bx + bz * bz;
        let dy = p[1] - q[1];
        vertical += dy * dy;
    }
    AlignSums {
        ca,
        cb,
        dot,
        cross,
        norms,
        vertical,
    }
}

/// The part of [`align_sums`] the transform needs (centroids, `dot`, `cross`), each summed
/// exactly as there, so `align` gives the same transform to the bit; the placement cost
/// aligns two poses per expanded beam entry (3.5% fewer instructions per `--place-end`
/// search without them).
fn rotation_sums(a: &[[f32; 3]], b: &[[f32; 3]]) -> AlignSums {
    let ca = floor_centroid(a);
    let cb = floor_centroid(b);
    let (mut dot, mut cross) = (0.0f32, 0.0f32);
    for (p, q) in a.iter().zip(b) {
        let (ax, az) = (p[0] - ca[0], p[2] - ca[1]);
        let (bx, bz) = (q[0] - cb[0], q[2] - cb[1]);
        dot += bx * ax + bz * az;
        cross += bx * az - bz * ax;
    }
    AlignSums {
        ca,
        cb,
        dot,
        cross,
        norms: 0.0,
        vertical: 0.0,
    }
}

/// The floor transform that best maps pose `a` onto pose `b` (least squares over joints).
///
/// Both slices must have the same length; extra joints of the longer one are ignored.
pub fn align(a: &[[f32; 3]], b: &[[f32; 3]]) -> FloorTransform {
    let s = rotation_sums(a, b);
    let r = libm::sqrtf(s.dot * s.dot + s.cross * s.cross);
    let yaw = if r > 1e-12 {
        Yaw {
            cos: s.dot / r,
            sin: s.cross / r,
        }
    } else {
        Yaw::IDENTITY
    };
    // b_centroid = yaw(a_centroid) + shift
    let rc = yaw.apply([s.ca[0], 0.0, s.ca[1]]);
    FloorTransform {
        yaw,
        shift: [s.cb[0] - rc[0], s.cb[1] - rc[2]],
    }
}

/// Sum over joints of squared distance between `b` and `a` aligned onto it.
pub fn aligned_sq_sum(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    let s = align_sums(a, b);
    let r = libm::sqrtf(s.dot * s.dot + s.cross * s.cross);
    // |R a - b|^2 = |a|^2 + |b|^2 - 2 max_theta(...) = norms - 2 r; clamp float noise.
    (s.norms - 2.0 * r).max(0.0) + s.vertical
}

/// A query pose centred once for many [`aligned_sq_sum`]s against it: pose search compares
/// one query with hundreds (brute force: every) database poses, and the query's half of
/// the sums is the same every time.
#[derive(Clone, Copy, Debug)]
pub struct PreparedPose {
    /// Floor-centred `[x, z]` per joint.
    xz: [[f32; 2]; crate::blob::MAX_JOINTS],
    /// Height per joint.
    y: [f32; crate::blob::MAX_JOINTS],
    /// Sum of the centred `x^2 + z^2`.
    norm: f32,
    joints: usize,
}

impl PreparedPose {
    /// Prepares `a` (extra joints past [`crate::blob::MAX_JOINTS`] are ignored).
    pub fn new(a: &[[f32; 3]]) -> PreparedPose {
        let mut p = PreparedPose {
            xz: [[0.0; 2]; crate::blob::MAX_JOINTS],
            y: [0.0; crate::blob::MAX_JOINTS],
            norm: 0.0,
            joints: a.len().min(crate::blob::MAX_JOINTS),
        };
        let a = a.get(..p.joints).unwrap_or(&[]);
        let c = floor_centroid(a);
        for ((xz, y), q) in p.xz.iter_mut().zip(p.y.iter_mut()).zip(a) {
            *xz = [q[0] - c[0], q[2] - c[1]];
            *y = q[1];
            p.norm += xz[0] * xz[0] + xz[1] * xz[1];
        }
        p
    }

    /// [`aligned_sq_sum`]`(a, b)` for the prepared `a`, equal up to float rounding, in one
    /// pass over `b` and without centring it: the centred query sums to zero, so `b`'s
    /// centroid drops out of the cross terms. A shift of `b` on the floor changes nothing,
    /// so callers pass `x` and `z` relative to the root to keep the sums small (exact
    /// enough: the centred `b` norm is a difference of two sums of that size).
    pub fn sq_sum(&self, b: &[[f32; 3]]) -> f32 {
        self.sq_sum_of(b.iter().copied())
    }

    /// [`sq_sum`](Self::sq_sum) over joints as they are decoded (pose search reads
    /// database poses straight from the blob's quantized section, with no copy between).
    #[inline]
    pub fn sq_sum_of(&self, b: impl Iterator<Item = [f32; 3]>) -> f32 {
        let (mut sx, mut sz, mut bb) = (0.0f32, 0.0f32, 0.0f32);
        let (mut dot, mut cross, mut vertical) = (0.0f32, 0.0f32, 0.0f32);
        let mut n = 0usize;
        let xz = self.xz.get(..self.joints).unwrap_or(&[]);
        for ((a, ay), q) in xz.iter().zip(&self.y).zip(b) {
            let (bx, bz) = (q[0], q[2]);
            sx += bx;
            sz += bz;
            bb += bx * bx + bz * bz;
            dot += bx * a[0] + bz * a[1];
            cross += bx * a[1] - bz * a[0];
            let dy = ay - q[1];
            vertical += dy * dy;
            n = n.saturating_add(1);
        }
        let norm_b = (bb - (sx * sx + sz * sz) / n.max(1) as f32).max(0.0);
        let r = libm::sqrtf(dot * dot + cross * cross);
        (self.norm + norm_b - 2.0 * r).max(0.0) + vertical
    }
}

/// Aligned pose distance: root-mean-square joint distance in metres after [`align`].
pub fn pose_distance(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    let n = a.len().min(b.len()).max(1) as f32;
    libm::sqrtf(aligned_sq_sum(a, b) / n)
}

/// Motion distance `1 - cos` between two windows of frame-to-frame joint displacements.
///
/// `a` and `b` hold `W` consecutive poses each (frame-major, `joints` per pose); the
/// `W - 1` displacements of `a` are turned by `yaw` (the pose alignment of `a` onto `b`)
/// so that the direction of travel is compared in the same frame. Two windows that both
/// stand still are identical (0); one still and one moving are orthogonal (1).
pub fn motion_distance(a: &[[f32; 3]], b: &[[f32; 3]], joints: usize, yaw: Yaw) -> f32 {
    if joints == 0 || a.len() != b.len() || a.len() < joints.saturating_mul(2) {
        return 1.0;
    }
    let (Some(a_next), Some(b_next)) = (a.get(joints..), b.get(joints..)) else {
        return 1.0;
    };
    let (mut dot, mut na, mut nb) = (0.0f32, 0.0f32, 0.0f32);
    // Pairs (frame f, frame f + 1) of the same joint: `joints` elements apart.
    for (((a0, a1), b0), b1) in a.iter().zip(a_next).zip(b).zip(b_next) {
        let da = yaw.apply([a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2]]);
        let db = [b1[0] - b0[0], b1[1] - b0[1], b1[2] - b0[2]];
        dot += da[0] * db[0] + da[1] * db[1] + da[2] * db[2];
        na += da[0] * da[0] + da[1] * da[1] + da[2] * da[2];
        nb += db[0] * db[0] + db[1] * db[1] + db[2] * db[2];
    }
    const STILL: f32 = 1e-10;
    match (na < STILL, nb < STILL) {
        (true, true) => 0.0,
        (true, false) | (false, true) => 1.0,
        _ => (1.0 - dot / libm::sqrtf(na * nb)).clamp(0.0, 2.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> [[f32; 3]; 4] {
        [
            [0.0, 1.0, 0.0],
            [0.2, 0.5, 0.1],
            [-0.2, 0.5, -0.1],
            [0.0, 1.6, 0.3],
        ]
    }

    #[test]
    fn aligned_distance_ignores_yaw_and_floor_shift() {
        let a = pose();
        let t = FloorTransform {
            yaw: Yaw::from_angle(1.1),
            shift: [3.0, -2.0],
        };
        let b = a.map(|p| t.apply(p));
        assert!(pose_distance(&a, &b) < 1e-5);
        let found = align(&a, &b);
        assert!((found.yaw.angle() - 1.1).abs() < 1e-4);
        assert!((found.shift[0] - 3.0).abs() < 1e-4 && (found.shift[1] + 2.0).abs() < 1e-4);
    }

    #[test]
    fn prepared_pose_gives_the_same_sum_and_ignores_a_floor_shift_of_b() {
        let a = pose();
        let mut b = a.map(|p| {
            FloorTransform {
                yaw: Yaw::from_angle(0.7),
                shift: [0.4, -0.3],
            }
            .apply(p)
        });
        b[1][1] += 0.05;
        b[3][0] -= 0.08;
        let want = aligned_sq_sum(&a, &b);
        let prepared = PreparedPose::new(&a);
        assert!(want > 1e-3);
        assert!((prepared.sq_sum(&b) - want).abs() < 1e-6 * want.max(1.0));
        let shifted = b.map(|p| [p[0] + 2.5, p[1], p[2] - 1.5]);
        assert!((prepared.sq_sum(&shifted) - want).abs() < 1e-5);
        assert!(prepared.sq_sum(&a) < 1e-6);
    }

    #[test]
    fn aligned_distance_sees_height_and_shape() {
        let a = pose();
        let mut b = a;
        b[3][1] += 0.4; // head raised 40 cm: one joint, RMS over 4 joints = 0.2 m
        assert!((pose_distance(&a, &b) - 0.2).abs() < 1e-4);
        let lifted = a.map(|p| [p[0], p[1] + 0.1, p[2]]);
        assert!((pose_distance(&a, &lifted) - 0.1).abs() < 1e-5);
    }

    #[test]
    fn closed_form_matches_explicit_alignment() {
        let a = pose();
        let b = [
            [0.5, 1.0, 0.2],
            [0.6, 0.4, 0.3],
            [0.3, 0.6, 0.0],
            [0.4, 1.5, 0.6],
        ];
        let t = align(&a, &b);
        let explicit: f32 = a
            .iter()
            .zip(&b)
            .map(|(p, q)| {
                let r = t.apply(*p);
                (0..3).map(|k| (r[k] - q[k]) * (r[k] - q[k])).sum::<f32>()
            })
            .sum();
        assert!((explicit - aligned_sq_sum(&a, &b)).abs() < 1e-5);
        // and no other yaw does better
        for k in 0..64 {
            let y = Yaw::from_angle(k as f32 * 0.1);
            let ca = floor_centroid(&a);
            let cb = floor_centroid(&b);
            let rc = y.apply([ca[0], 0.0, ca[1]]);
            let tt = FloorTransform {
                yaw: y,
                shift: [cb[0] - rc[0], cb[1] - rc[2]],
            };
            let e: f32 = a
                .iter()
                .zip(&b)
                .map(|(p, q)| {
                    let r = tt.apply(*p);
                    (0..3).map(|k| (r[k] - q[k]) * (r[k] - q[k])).sum::<f32>()
                })
                .sum();
            assert!(e >= explicit - 1e-5);
        }
    }

    #[test]
    fn motion_distance_compares_direction_of_travel() {
        // two joints walking along +x, and a copy turned 90 degrees walking along -z
        let walk = |dir: [f32; 3]| {
            let mut w = [[0.0f32; 3]; 6];
            for f in 0..3 {
                for j in 0..2 {
                    w[f * 2 + j] = [dir[0] * f as f32, j as f32, dir[2] * f as f32];
                }
            }
            w
        };
        let a = walk([1.0, 0.0, 0.0]);
        let b = walk([0.0, 0.0, -1.0]);
        assert!(motion_distance(&a, &a, 2, Yaw::IDENTITY) < 1e-6);
        assert!((motion_distance(&a, &b, 2, Yaw::IDENTITY) - 1.0).abs() < 1e-6);
        // turning a by +90 degrees maps +x onto -z
        let turn = Yaw::from_angle(core::f32::consts::FRAC_PI_2);
        assert!(motion_distance(&a, &b, 2, turn) < 1e-5);
        let still = [[0.0f32; 3]; 6];
        assert_eq!(motion_distance(&still, &still, 2, Yaw::IDENTITY), 0.0);
        assert_eq!(motion_distance(&still, &a, 2, Yaw::IDENTITY), 1.0);
    }
}
