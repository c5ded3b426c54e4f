//! Re-expressing a take's local rotations on another rest pose of the same hierarchy.
//!
//! Two exports of one skeleton can name the joints differently and rest in different
//! poses (cgspeed's CMU releases: the "MotionBuilder-friendly" one rests in a T-pose, the
//! "3dsMax-friendly" one with arms down), so their local rotations mean different things
//! and cannot be blended into each other. With a constant per-joint rotation `R_j` (the
//! rest-pose change at joint `j`, in the world frame of the rest pose) the take's rotations
//! and rest offsets become
//!
//! ```text
//! L'_j = R_parent(j)^T · L_j · R_j        o'_j = R_parent(j)^T · o_j        (R_root-parent = I)
//! ```
//!
//! which leaves every global joint position unchanged (the global orientation becomes
//! `G_j · R_j`, and `G_j R_j · R_j^T o_c = G_j o_c`), whatever `R_j` is. `R_j` is chosen to
//! turn the reference skeleton's rest bone directions below `j` onto the take's: the
//! shortest arc for one child, the best rotation (Kabsch, by SVD) for several, identity for
//! a joint without a usable child. The rotations then share the reference's rest frame, so a
//! jump between the two exports blends like one between two takes of one export.

use crate::ingest::skeleton::{mat_mul, mat_to_quat, mat_vec, quat_to_mat, transpose, Mat3};
use linfa_linalg::svd::SVD;
use ndarray::Array2;

const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Offsets shorter than this (metres) give no direction.
const MIN_BONE_M: f64 = 1e-6;

fn v64(v: [f32; 3]) -> [f64; 3] {
    [v[0] as f64, v[1] as f64, v[2] as f64]
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The shortest-arc rotation taking unit `a` to unit `b`.
fn shortest_arc(a: [f64; 3], b: [f64; 3]) -> Mat3 {
    let c = dot(a, b).clamp(-1.0, 1.0);
    let mut axis = cross(a, b);
    let s = norm(axis);
    if s < 1e-12 {
        if c > 0.0 {
            return IDENTITY;
        }
        // Opposite: turn half way round any axis perpendicular to `a`.
        let helper = if a[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        axis = cross(a, helper);
    }
    let n = norm(axis);
    let k = [axis[0] / n, axis[1] / n, axis[2] / n];
    let angle = s.atan2(c);
    // Rodrigues: R = I + sin θ K + (1 - cos θ) K².
    let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
    let kk = mat_mul(&kx, &kx);
    let (sn, cs) = angle.sin_cos();
    let mut r = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] += sn * kx[i][j] + (1.0 - cs) * kk[i][j];
        }
    }
    r
}

/// The rotation that best turns the unit vectors `from[i]` onto `to[i]` (weights `w`).
fn kabsch(from: &[[f64; 3]], to: &[[f64; 3]], w: &[f64]) -> Option<Mat3> {
    let mut h = Array2::<f64>::zeros((3, 3));
    for ((a, b), w) in from.iter().zip(to).zip(w) {
        for i in 0..3 {
            for j in 0..3 {
                h[[i, j]] += w * b[i] * a[j];
            }
        }
    }
    let (u, s, vt) = h.svd(true, true).ok()?;
    let (u, vt) = (u?, vt?);
    // Fewer than two independent directions: the rotation is not determined.
    if s.iter().filter(|v| **v > 1e-9).count() < 2 {
        return None;
    }
    let mut r = IDENTITY;
    let det = {
        let m = u.dot(&vt);
        m[[0, 0]] * (m[[1, 1]] * m[[2, 2]] - m[[1, 2]] * m[[2, 1]])
            - m[[0, 1]] * (m[[1, 0]] * m[[2, 2]] - m[[1, 2]] * m[[2, 0]])
            + m[[0, 2]] * (m[[1, 0]] * m[[2, 1]] - m[[1, 1]] * m[[2, 0]])
    };
    let d = [1.0, 1.0, if det < 0.0 { -1.0 } else { 1.0 }];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| u[[i, k]] * d[k] * vt[[k, j]]).sum();
        }
    }
    Some(r)
}

/// Per joint, the rest-pose change `R_j` from `reference` offsets to `take` offsets (same
/// `parents`). Only children whose offset is a bone count (`bone[c]`: a joint with position
/// channels, such as Bandai Namco's `Hips` under `joint_Root`, rests wherever the capture
/// volume put it).
pub fn rest_changes(
    parents: &[Option<usize>],
    bone: &[bool],
    reference: &[[f32; 3]],
    take: &[[f32; 3]],
) -> Vec<Mat3> {
    (0..parents.len())
        .map(|j| {
            let (mut from, mut to, mut w) = (Vec::new(), Vec::new(), Vec::new());
            let children = (0..parents.len()).filter(|&c| parents[c] == Some(j) && bone[c]);
            for c in children {
                let (a, b) = (v64(reference[c]), v64(take[c]));
                let (na, nb) = (norm(a), norm(b));
                if na > MIN_BONE_M && nb > MIN_BONE_M {
                    from.push([a[0] / na, a[1] / na, a[2] / na]);
                    to.push([b[0] / nb, b[1] / nb, b[2] / nb]);
                    w.push(na.min(nb));
                }
            }
            let longest = (0..w.len()).max_by(|&x, &y| w[x].total_cmp(&w[y]));
            match longest {
                None => IDENTITY,
                Some(i) if from.len() == 1 => shortest_arc(from[i], to[i]),
                Some(i) => kabsch(&from, &to, &w).unwrap_or_else(|| shortest_arc(from[i], to[i])),
            }
        })
        .collect()
}

/// Bones shorter than this (metres) in either rest pose are not compared: the direction of
/// a 1 cm offset says little about the rest pose.
pub const MIN_COMPARED_BONE_M: f64 = 0.05;

/// The largest angle (degrees) between a bone's rest direction in `a` and in `b`, over bones
/// (`bone[j]`) of at least [`MIN_COMPARED_BONE_M`].
pub fn largest_rest_angle_deg(bone: &[bool], a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .zip(bone)
        .filter(|(_, is_bone)| **is_bone)
        .filter_map(|((x, y), _)| {
            let (x, y) = (v64(*x), v64(*y));
            let (nx, ny) = (norm(x), norm(y));
            (nx >= MIN_COMPARED_BONE_M && ny >= MIN_COMPARED_BONE_M)
                .then(|| (dot(x, y) / (nx * ny)).clamp(-1.0, 1.0).acos().to_degrees())
        })
        .fold(0.0, f64::max)
}

/// `rotations` (frame-major, `[w, x, y, z]`) and `offsets` of a take re-expressed on the
/// rest frame of `reference` offsets.
pub fn retarget(
    parents: &[Option<usize>],
    bone: &[bool],
    reference: &[[f32; 3]],
    offsets: &[[f32; 3]],
    rotations: &[[f32; 4]],
) -> (Vec<[f32; 4]>, Vec<[f32; 3]>) {
    let r = rest_changes(parents, bone, reference, offsets);
    let parent_t = |j: usize| parents[j].map_or(IDENTITY, |p| transpose(&r[p]));
    let new_offsets = (0..parents.len())
        .map(|j| {
            let o = mat_vec(&parent_t(j), v64(offsets[j]));
            [o[0] as f32, o[1] as f32, o[2] as f32]
        })
        .collect();
    let n = parents.len().max(1);
    let new_rotations = rotations
        .chunks(n)
        .flat_map(|frame| {
            frame
                .iter()
                .enumerate()
                .map(|(j, q)| {
                    let l = quat_to_mat([q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]);
                    let m = mat_mul(&mat_mul(&parent_t(j), &l), &r[j]);
                    let q = mat_to_quat(&m);
                    [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]
                })
                .collect::<Vec<_>>()
        })
        .collect();
    (new_rotations, new_offsets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::skeleton::axis_rotation;

    /// Global joint positions of one frame (root at the origin).
    fn fk(parents: &[Option<usize>], offsets: &[[f32; 3]], rot: &[[f32; 4]]) -> Vec<[f64; 3]> {
        let mut g: Vec<Mat3> = Vec::new();
        let mut p: Vec<[f64; 3]> = Vec::new();
        for j in 0..parents.len() {
            let q = rot[j];
            let l = quat_to_mat([q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]);
            match parents[j] {
                None => {
                    g.push(l);
                    p.push([0.0; 3]);
                }
                Some(k) => {
                    let o = mat_vec(&g[k], v64(offsets[j]));
                    p.push([p[k][0] + o[0], p[k][1] + o[1], p[k][2] + o[2]]);
                    g.push(mat_mul(&g[k], &l));
                }
            }
        }
        p
    }

    fn quat(m: &Mat3) -> [f32; 4] {
        let q = mat_to_quat(m);
        [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]
    }

    #[test]
    fn retargeting_keeps_every_joint_position_and_takes_the_reference_rest_directions() {
        // Root, spine, collars, upper arms and a forearm: a T-pose in the reference, arms
        // down in the take (as cgspeed's two CMU releases), spine slightly bent.
        let parents = [None, Some(0), Some(1), Some(2), Some(3), Some(1), Some(5)];
        let reference = [
            [0.0, 0.0, 0.0],
            [0.0, 0.5, 0.0],
            [0.1, 0.1, 0.0],
            [0.3, 0.0, 0.0],
            [0.25, 0.0, 0.0],
            [-0.1, 0.1, 0.0],
            [-0.3, 0.0, 0.0],
        ];
        let take = [
            [0.0, 0.0, 0.0],
            [0.0, 0.52, 0.03],
            [0.1, 0.12, 0.0],
            [0.0, -0.28, 0.0],
            [0.0, -0.26, 0.01],
            [-0.1, 0.12, 0.0],
            [0.0, -0.3, 0.0],
        ];
        let rot: Vec<[f32; 4]> = (0..7)
            .map(|j| {
                quat(&mat_mul(
                    &axis_rotation(0, 0.3 * j as f64),
                    &axis_rotation(1, 0.2),
                ))
            })
            .collect();
        let bone = [true; 7];
        let (r2, o2) = retarget(&parents, &bone, &reference, &take, &rot);
        let a = fk(&parents, &take, &rot);
        let b = fk(&parents, &o2, &r2);
        for (x, y) in a.iter().zip(&b) {
            for k in 0..3 {
                assert!((x[k] - y[k]).abs() < 1e-5, "{a:?} vs {b:?}");
            }
        }
        // The retargeted rest pose points the bones the reference's way (up to what one
        // rotation per joint can do: the collars' proportions differ by 5 degrees), with
        // the take's lengths.
        assert!(largest_rest_angle_deg(&bone, &reference, &take) > 80.0);
        assert!(
            largest_rest_angle_deg(&bone, &reference, &o2) < 6.0,
            "{o2:?}"
        );
        for (x, y) in take.iter().zip(&o2) {
            assert!((norm(v64(*x)) - norm(v64(*y))).abs() < 1e-6);
        }
    }

    #[test]
    fn shortest_arc_turns_a_onto_b_including_opposite_vectors() {
        for (a, b) in [
            ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0]),
            ([0.6, 0.8, 0.0], [0.6, 0.8, 0.0]),
        ] {
            let r = shortest_arc(a, b);
            let got = mat_vec(&r, a);
            for k in 0..3 {
                assert!((got[k] - b[k]).abs() < 1e-12, "{got:?}");
            }
        }
    }
}
