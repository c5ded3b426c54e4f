//! Rotation math, forward kinematics, and exp-map skeleton files (`skeleton_*.txt`).
//!
//! Conventions: 3x3 matrices are row-major `m[row][col]` and act on **column vectors**
//! (`v' = M v`). Quaternions are `[w, x, y, z]` (Hamilton). Internal math is `f64`; the
//! results are stored as `f32` in [`Motion`](super::Motion).

use super::{IngestError, IngestErrorKind};
use std::path::Path;

/// 3x3 rotation matrix, row-major, column-vector convention.
pub type Mat3 = [[f64; 3]; 3];

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Matrix product `a · b`.
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    out
}

/// `m · v` for a column vector `v`.
pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Transpose (= inverse for rotations).
pub fn transpose(m: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for (r, row) in m.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            t[c][r] = *v;
        }
    }
    t
}

/// Rotation by `angle` radians about coordinate axis `axis` (0 = X, 1 = Y, 2 = Z).
pub fn axis_rotation(axis: usize, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// Rotation by `angle` radians about an arbitrary (not necessarily unit) axis; Rodrigues.
pub fn axis_angle(axis: [f64; 3], angle: f64) -> Mat3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    if n < 1e-12 || angle.abs() < 1e-15 {
        return IDENTITY;
    }
    let k = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = angle.sin_cos();
    let skew = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
    let skew2 = mat_mul(&skew, &skew);
    let mut out = IDENTITY;
    for r in 0..3 {
        for col in 0..3 {
            out[r][col] += s * skew[r][col] + (1.0 - c) * skew2[r][col];
        }
    }
    out
}

/// Exponential map (axis × angle, radians) to rotation matrix, as `expmap2rotmat` in the
/// Martinez / DMGNN code (standard Rodrigues formula).
pub fn expmap_to_mat(r: [f64; 3]) -> Mat3 {
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    axis_angle(r, theta)
}

/// Unit quaternion `[w, x, y, z]` to rotation matrix. Normalizes first, so slightly
/// denormalized file values are fine; a zero quaternion gives the identity.
pub fn quat_to_mat(q: [f64; 4]) -> Mat3 {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n < 1e-12 {
        return IDENTITY;
    }
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Rotation matrix to unit quaternion `[w, x, y, z]` with `w >= 0` (Shepperd's method).
pub fn mat_to_quat(m: &Mat3) -> [f64; 4] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][2] - m[2][0]) / s,
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[1][0] - m[0][1]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
        ]
    };
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    [
        sign * q[0] / n,
        sign * q[1] / n,
        sign * q[2] / n,
        sign * q[3] / n,
    ]
}

/// Spherical linear interpolation between unit quaternions (shortest arc).
pub fn slerp(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    let mut dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    let mut b = b;
    if dot < 0.0 {
        dot = -dot;
        b = [-b[0], -b[1], -b[2], -b[3]];
    }
    let (wa, wb) = if dot > 0.9995 {
        // Nearly parallel: lerp is accurate and avoids dividing by sin(~0).
        (1.0 - t, t)
    } else {
        let theta = dot.clamp(-1.0, 1.0).acos();
        let s = theta.sin();
        (((1.0 - t) * theta).sin() / s, (t * theta).sin() / s)
    };
    let q = [
        wa * a[0] + wb * b[0],
        wa * a[1] + wb * b[1],
        wa * a[2] + wb * b[2],
        wa * a[3] + wb * b[3],
    ];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n < 1e-12 {
        a
    } else {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    }
}

/// Forward kinematics for one frame, column-vector convention:
/// `G_j = G_parent · L_j`, `p_j = p_parent + G_parent · t_j`; the root uses `t_0` as its
/// global position. `parents` must list parents before children.
/// Returns global positions; `globals` receives the global rotations.
pub fn fk_frame(
    parents: &[Option<usize>],
    local_rot: &[Mat3],
    local_trans: &[[f64; 3]],
    globals: &mut Vec<Mat3>,
    out_pos: &mut Vec<[f32; 3]>,
) {
    globals.clear();
    let start = out_pos.len();
    for (j, parent) in parents.iter().enumerate() {
        match parent {
            Some(p) if *p < j => {
                let gp = globals[*p];
                let pp = out_pos[start + *p];
                let d = mat_vec(&gp, local_trans[j]);
                globals.push(mat_mul(&gp, &local_rot[j]));
                out_pos.push([
                    (pp[0] as f64 + d[0]) as f32,
                    (pp[1] as f64 + d[1]) as f32,
                    (pp[2] as f64 + d[2]) as f32,
                ]);
            }
            // Root (or a parent that does not precede: validated away earlier, treat as root).
            _ => {
                globals.push(local_rot[j]);
                let t = local_trans[j];
                out_pos.push([t[0] as f32, t[1] as f32, t[2] as f32]);
            }
        }
    }
}

/// Check a parent list: exactly one root at index 0, every parent in range, no cycles,
/// and parents listed before their children. Returns a message on failure.
pub fn check_parents(parents: &[Option<usize>]) -> Result<(), (usize, String)> {
    let n = parents.len();
    for (j, p) in parents.iter().enumerate() {
        match p {
            None if j != 0 => {
                return Err((j, format!("joint {j} has no parent but is not joint 0")))
            }
            Some(_) if j == 0 => return Err((0, "joint 0 must be the root (parent -1)".into())),
            Some(p) if *p >= n => return Err((j, format!("joint {j}: parent {p} out of range"))),
            _ => {}
        }
    }
    for start in 0..n {
        // Walk up; more than n steps means a cycle.
        let mut cur = start;
        let mut steps = 0;
        while let Some(p) = parents[cur] {
            cur = p;
            steps += 1;
            if steps > n {
                return Err((start, format!("joint {start}: cyclic parents")));
            }
        }
    }
    for (j, p) in parents.iter().enumerate() {
        if let Some(p) = p {
            if *p >= j {
                return Err((
                    j,
                    format!("joint {j}: parent {p} is listed after its child"),
                ));
            }
        }
    }
    Ok(())
}

/// An exp-map skeleton file (`skeleton_cmu38.txt`, `skeleton_h36m32.txt`).
#[derive(Clone, Debug)]
pub struct ExpmapSkeleton {
    /// Parent of each joint (`None` = root).
    pub parents: Vec<Option<usize>>,
    /// Bone offset from the parent, in file units.
    pub offsets: Vec<[f64; 3]>,
    /// The 3 exp-map column indices of each joint in a data line.
    pub columns: Vec<[usize; 3]>,
}

impl ExpmapSkeleton {
    /// Number of joints.
    pub fn len(&self) -> usize {
        self.parents.len()
    }
    /// True when there are no joints.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }
    /// Number of columns a data line must have: 3 root translation + 3 per joint.
    pub fn data_columns(&self) -> usize {
        3 + 3 * self.len()
    }
}

/// Parse a skeleton file: lines `joint parent ox oy oz c1,c2,c3`; `#` starts a comment.
pub fn parse_expmap_skeleton(path: &Path, text: &str) -> Result<ExpmapSkeleton, IngestError> {
    let err = |line: usize, kind, msg: String| IngestError::new(path, Some(line), kind, msg);
    let mut parents = Vec::new();
    let mut offsets = Vec::new();
    let mut columns = Vec::new();
    let mut joint_lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.len() != 6 {
            return Err(err(
                line_no,
                IngestErrorKind::Syntax,
                format!("expected 6 fields, found {}", toks.len()),
            ));
        }
        let index: usize = toks[0].parse().map_err(|_| {
            err(
                line_no,
                IngestErrorKind::Syntax,
                format!("bad joint index {:?}", toks[0]),
            )
        })?;
        if index != parents.len() {
            return Err(err(
                line_no,
                IngestErrorKind::BadParents,
                format!("joint {index} out of order (expected {})", parents.len()),
            ));
        }
        let parent: i64 = toks[1].parse().map_err(|_| {
            err(
                line_no,
                IngestErrorKind::BadParents,
                format!("bad parent {:?}", toks[1]),
            )
        })?;
        let parent = match parent {
            -1 => None,
            p if p >= 0 => Some(p as usize),
            p => {
                return Err(err(
                    line_no,
                    IngestErrorKind::BadParents,
                    format!("parent {p} out of range"),
                ))
            }
        };
        let mut off = [0.0; 3];
        for (k, o) in off.iter_mut().enumerate() {
            *o = parse_finite(toks[2 + k]).map_err(|(kind, m)| err(line_no, kind, m))?;
        }
        let cols: Vec<usize> = toks[5]
            .split(',')
            .map(|c| c.trim().parse::<usize>())
            .collect::<Result<_, _>>()
            .map_err(|_| err(line_no, IngestErrorKind::Syntax, "bad column list".into()))?;
        let cols: [usize; 3] = cols.try_into().map_err(|_| {
            err(
                line_no,
                IngestErrorKind::Syntax,
                "expected 3 exp-map columns".into(),
            )
        })?;
        parents.push(parent);
        offsets.push(off);
        columns.push(cols);
        joint_lines.push(line_no);
    }
    if parents.is_empty() {
        return Err(IngestError::new(
            path,
            None,
            IngestErrorKind::Empty,
            "skeleton file lists no joints".into(),
        ));
    }
    // A bad parent is reported on the line of the joint that has it.
    let last_line = joint_lines.last().copied().unwrap_or(0);
    check_parents(&parents).map_err(|(j, m)| {
        let line = joint_lines.get(j).copied().unwrap_or(last_line);
        err(line, IngestErrorKind::BadParents, m)
    })?;
    let width = 3 + 3 * parents.len();
    if let Some(bad) = columns.iter().flatten().find(|c| **c >= width) {
        return Err(err(
            last_line,
            IngestErrorKind::Syntax,
            format!("exp-map column {bad} beyond a {width}-column line"),
        ));
    }
    Ok(ExpmapSkeleton {
        parents,
        offsets,
        columns,
    })
}

/// Parse a float and insist it is finite (`nan`, `inf` and overflowing values are errors).
pub fn parse_finite(tok: &str) -> Result<f64, (IngestErrorKind, String)> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err((
            IngestErrorKind::NonFinite,
            format!("non-finite value {tok:?}"),
        )),
        Err(_) => Err((IngestErrorKind::Syntax, format!("not a number: {tok:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3, b: &Mat3) -> bool {
        (0..3).all(|r| (0..3).all(|c| (a[r][c] - b[r][c]).abs() < 1e-9))
    }

    #[test]
    fn quaternion_round_trip() {
        let m = mat_mul(&axis_rotation(2, 0.3), &axis_rotation(0, -2.0));
        let m = mat_mul(&m, &axis_rotation(1, 2.9));
        assert!(close(&quat_to_mat(mat_to_quat(&m)), &m));
    }

    #[test]
    fn expmap_matches_axis_rotation() {
        assert!(close(
            &expmap_to_mat([0.0, 0.0, 0.7]),
            &axis_rotation(2, 0.7)
        ));
        assert!(close(&expmap_to_mat([0.0, 0.0, 0.0]), &IDENTITY));
    }

    #[test]
    fn bad_parents_are_rejected() {
        let p = Path::new("skel.txt");
        let cyclic = "0 -1 0 0 0 3,4,5\n1 2 0 1 0 6,7,8\n2 1 0 1 0 9,10,11\n";
        let e = parse_expmap_skeleton(p, cyclic).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::BadParents);
        let out_of_range = "0 -1 0 0 0 3,4,5\n1 7 0 1 0 6,7,8\n";
        let e = parse_expmap_skeleton(p, out_of_range).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::BadParents);
        let missing = "0 -1 0 0 0 3,4,5\n1 x 0 1 0 6,7,8\n";
        let e = parse_expmap_skeleton(p, missing).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::BadParents, Some(2)));
        let two_roots = "0 -1 0 0 0 3,4,5\n1 -1 0 1 0 6,7,8\n";
        let e = parse_expmap_skeleton(p, two_roots).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::BadParents);
    }
}
