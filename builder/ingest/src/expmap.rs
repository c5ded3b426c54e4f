//! Exponential-map CSV motion (CMU 38-joint as preprocessed by Li et al. / DMGNN, and the
//! Human3.6M 32-joint release): one frame per line, `3 + 3 * joints` comma-separated floats.
//!
//! Forward kinematics follows the Martinez / DMGNN `fkl` (row vectors):
//! `xyz_j = offset_j · R_parent + xyz_parent`, `R_j = expmap(r_j) · R_parent`.
//! In column-vector terms (what [`fk_frame`] uses) the local rotation is `expmap(r_j)ᵀ`.
//! `fkl`'s final `[x, z, y]` reorder is for Z-up plotting; it would also mirror the body
//! (a swap of two axes flips handedness, so left becomes right). The source frame is
//! already Y-up (CMU root height ≈ 17 units ≈ 0.95 m), so we keep it as it is.

use super::bvh::CMU_UNIT_M;
use super::skeleton::{
    expmap_to_mat, fk_frame, mat_mul, mat_to_quat, mat_vec, parse_expmap_skeleton, parse_finite,
    transpose, ExpmapSkeleton, Mat3, IDENTITY,
};
use super::{Family, IngestError, IngestErrorKind, LoadOptions, Motion, Skeleton};
use std::path::{Path, PathBuf};

/// CMU mocap rate; the files do not say (README: inferred from root speed).
pub const CMU_FPS: f32 = 120.0;
/// Human3.6M rate.
pub const H36M_FPS: f32 = 50.0;

/// Names for the CMU 38-joint skeleton, by where each joint sits (joint j's position is the
/// end of the bone from its parent): e.g. joint 2 is the left hip joint.
pub const CMU38_NAMES: [&str; 38] = [
    "root",
    "lhipjoint",
    "lhip",
    "lknee",
    "lankle",
    "ltoe",
    "ltoe_end",
    "rhipjoint",
    "rhip",
    "rknee",
    "rankle",
    "rtoe",
    "rtoe_end",
    "lowerback",
    "upperback",
    "thorax",
    "lowerneck",
    "upperneck",
    "head",
    "head_end",
    "lclavicle",
    "lshoulder",
    "lelbow",
    "lwrist",
    "lhand",
    "lfingers",
    "lfingers_end",
    "lthumb",
    "lthumb_end",
    "rclavicle",
    "rshoulder",
    "relbow",
    "rwrist",
    "rhand",
    "rfingers",
    "rfingers_end",
    "rthumb",
    "rthumb_end",
];

/// Names for the Human3.6M 32-joint skeleton (the README's usual 17-joint subset is
/// hip 0, R-hip 1, R-knee 2, R-foot 3, L-hip 6, L-knee 7, L-foot 8, spine 12, thorax 13,
/// neck 14, head 15, L-shoulder 17, L-elbow 18, L-wrist 19, R-shoulder 25, R-elbow 26,
/// R-wrist 27).
pub const H36M32_NAMES: [&str; 32] = [
    "hip",
    "rhip",
    "rknee",
    "rfoot",
    "rtoe",
    "rtoe_end",
    "lhip",
    "lknee",
    "lfoot",
    "ltoe",
    "ltoe_end",
    "spine0",
    "spine",
    "thorax",
    "neck",
    "head",
    "lthorax",
    "lshoulder",
    "lelbow",
    "lwrist",
    "lthumb",
    "lthumb_end",
    "lhand",
    "lhand_end",
    "rthorax",
    "rshoulder",
    "relbow",
    "rwrist",
    "rthumb",
    "rthumb_end",
    "rhand",
    "rhand_end",
];

/// Find the skeleton file for a `columns`-wide CSV: `skeleton_*.txt` in the CSV's folder or
/// any ancestor, nearest first, whose joint count matches.
pub fn find_skeleton(csv: &Path, columns: usize) -> Option<PathBuf> {
    let mut dir = csv.parent();
    while let Some(d) = dir {
        let mut candidates: Vec<PathBuf> = std::fs::read_dir(d)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .map(|n| n.to_string_lossy())
                    .is_some_and(|n| n.starts_with("skeleton_") && n.ends_with(".txt"))
            })
            .collect();
        candidates.sort();
        for c in candidates {
            let Ok(text) = std::fs::read_to_string(&c) else {
                continue;
            };
            let joints = text
                .lines()
                .filter(|l| !l.split('#').next().unwrap_or("").trim().is_empty())
                .count();
            if 3 + 3 * joints == columns {
                return Some(c);
            }
        }
        dir = d.parent();
    }
    None
}

/// Parse the CSV body into rows, checking the width and that values are finite.
fn parse_rows(path: &Path, text: &str) -> Result<(Vec<f64>, usize), IngestError> {
    let mut width = 0;
    let mut values = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let start = values.len();
        for tok in line.split(',') {
            let v = parse_finite(tok.trim())
                .map_err(|(kind, m)| IngestError::new(path, Some(line_no), kind, m))?;
            values.push(v);
        }
        let n = values.len() - start;
        if width == 0 {
            width = n;
        } else if n != width {
            return Err(IngestError::new(
                path,
                Some(line_no),
                IngestErrorKind::ChannelCount,
                format!("{n} columns, the first line has {width}"),
            ));
        }
    }
    if width == 0 {
        return Err(IngestError::new(
            path,
            None,
            IngestErrorKind::Empty,
            "no frames".into(),
        ));
    }
    Ok((values, width))
}

/// Load an exp-map CSV (text already un-gzipped) with its skeleton file.
pub fn load(path: &Path, text: &str, opts: &LoadOptions) -> Result<Motion, IngestError> {
    let (values, width) = parse_rows(path, text)?;
    let skel_path = match &opts.skeleton_override {
        Some(p) => p.clone(),
        None => find_skeleton(path, width).ok_or_else(|| {
            IngestError::new(
                path,
                Some(1),
                IngestErrorKind::UnknownSkeleton,
                format!("no skeleton_*.txt for {width} columns in this folder or its ancestors"),
            )
        })?,
    };
    let skel_text = std::fs::read_to_string(&skel_path)
        .map_err(|e| IngestError::new(&skel_path, None, IngestErrorKind::Io, e.to_string()))?;
    let skel_text = skel_text.trim_start_matches('\u{feff}');
    let skel = parse_expmap_skeleton(&skel_path, skel_text)?;
    from_values(path, &skel, &values, width)
}

/// Forward kinematics over parsed rows (`width` values per frame) on `skel`.
pub fn from_values(
    path: &Path,
    skel: &ExpmapSkeleton,
    values: &[f64],
    width: usize,
) -> Result<Motion, IngestError> {
    let nj = skel.len();
    if width != skel.data_columns() {
        return Err(IngestError::new(
            path,
            Some(1),
            IngestErrorKind::ChannelCount,
            format!(
                "{width} columns, the skeleton needs {}",
                skel.data_columns()
            ),
        ));
    }
    // Family by joint count; units and rate come with it.
    let (family, names, scale, fps): (Family, Vec<String>, f64, f32) = match nj {
        38 => (Family::CmuExpmap38, own(&CMU38_NAMES), CMU_UNIT_M, CMU_FPS),
        32 => (Family::H36mExpmap32, own(&H36M32_NAMES), 0.001, H36M_FPS),
        // Unknown skeleton: assume CMU-style global root, metres and 120 Hz.
        _ => (
            Family::Unknown,
            (0..nj).map(|j| format!("j{j}")).collect(),
            1.0,
            CMU_FPS,
        ),
    };
    // H3.6M stores the root as per-frame deltas in the previous root frame (README).
    let root_deltas = family == Family::H36mExpmap32;
    let frames = values.len() / width;
    let mut positions = Vec::with_capacity(frames * nj);
    let mut rotations = Vec::with_capacity(frames * nj);
    let mut root_translation = Vec::with_capacity(frames);
    let mut local_rot = vec![IDENTITY; nj];
    let mut local_trans = vec![[0.0f64; 3]; nj];
    let mut globals = Vec::with_capacity(nj);
    // Accumulated root for the delta encoding: row-vector rotation and translation.
    let mut r_prev: Mat3 = IDENTITY;
    let mut t_prev = [0.0f64; 3];
    for row in values.chunks_exact(width) {
        for j in 0..nj {
            let c = skel.columns[j];
            let e = expmap_to_mat([row[c[0]], row[c[1]], row[c[2]]]);
            let o = skel.offsets[j];
            local_rot[j] = transpose(&e);
            local_trans[j] = [o[0] * scale, o[1] * scale, o[2] * scale];
        }
        let d = [row[0], row[1], row[2]];
        let root_t = if root_deltas {
            let c = skel.columns[0];
            let r = mat_mul(&expmap_to_mat([row[c[0]], row[c[1]], row[c[2]]]), &r_prev);
            let step = mat_vec(&transpose(&r_prev), d);
            let t = [
                t_prev[0] + step[0],
                t_prev[1] + step[1],
                t_prev[2] + step[2],
            ];
            local_rot[0] = transpose(&r);
            r_prev = r;
            t_prev = t;
            t
        } else {
            d
        };
        let o = skel.offsets[0];
        local_trans[0] = [
            (o[0] + root_t[0]) * scale,
            (o[1] + root_t[1]) * scale,
            (o[2] + root_t[2]) * scale,
        ];
        for r in &local_rot {
            let q = mat_to_quat(r);
            rotations.push([q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]);
        }
        fk_frame(
            &skel.parents,
            &local_rot,
            &local_trans,
            &mut globals,
            &mut positions,
        );
        root_translation.push(positions[positions.len() - nj]);
    }
    Ok(Motion {
        source: path.to_path_buf(),
        fps,
        skeleton: Skeleton {
            names,
            parents: skel.parents.clone(),
            offsets: skel
                .offsets
                .iter()
                .map(|o| {
                    [
                        (o[0] * scale) as f32,
                        (o[1] * scale) as f32,
                        (o[2] * scale) as f32,
                    ]
                })
                .collect(),
        },
        family,
        positions,
        rotations: Some(rotations),
        root_translation: Some(root_translation),
        bvh: None,
        joint_map: None,
    })
}

fn own(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{load_bytes, load_file, test_data};

    #[test]
    fn cmu_walking() {
        let Some(dir) = test_data("cmu-expmap-dmgnn") else {
            return;
        };
        let m = load_file(
            &dir.join("train/walking/walking_1.txt.gz"),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.family, Family::CmuExpmap38);
        assert_eq!(m.skeleton.len(), 38);
        assert_eq!(m.fps, 120.0);
        assert!(m.frames() > 100);
        let f = m.frame(m.frames() / 2);
        let (hips, head, lank, rank) = (f[0][1], f[18][1], f[4][1], f[10][1]);
        assert!((0.8..1.1).contains(&hips), "hips {hips}");
        assert!(head > hips + 0.4, "head {head} hips {hips}");
        assert!(lank.min(rank) < 0.2, "ankles {lank} {rank}");
        assert!(crate::bvh::tests::bone_length_drift(&m, &[]) < 1e-3);
    }

    #[test]
    fn walking_frame_counts_sum_to_readme() {
        // README: walking has 5 files, 2,085 frames.
        let Some(dir) = test_data("cmu-expmap-dmgnn/train/walking") else {
            return;
        };
        let total: usize = (1..=5)
            .map(|i| {
                let p = dir.join(format!("walking_{i}.txt.gz"));
                load_file(&p, &LoadOptions::default()).unwrap().frames()
            })
            .sum();
        assert_eq!(total, 2085);
    }

    #[test]
    fn h36m_skeleton_with_synthetic_frames() {
        // No H3.6M motion is shipped; check the skeleton and delta-root path on zero poses.
        let Some(dir) = test_data("h36m-expmap-format") else {
            return;
        };
        let skel_path = dir.join("skeleton_h36m32.txt");
        let skel = parse_expmap_skeleton(&skel_path, &std::fs::read_to_string(&skel_path).unwrap())
            .unwrap();
        // Root moves 10 mm along x per frame (deltas), no rotation.
        let mut values = Vec::new();
        for _ in 0..3 {
            let mut row = vec![0.0; 99];
            row[0] = 10.0;
            values.extend(row);
        }
        let m = from_values(Path::new("S1/walking_1.txt"), &skel, &values, 99).unwrap();
        assert_eq!(m.family, Family::H36mExpmap32);
        assert_eq!(m.fps, 50.0);
        assert!((m.frame(2)[0][0] - 0.03).abs() < 1e-6);
        let f = m.frame(0);
        assert!(f[15][1] > f[0][1] + 0.4, "head above hip");
        assert!(f[3][1] < f[0][1] - 0.8, "foot below hip");
    }

    #[test]
    fn broken_csv() {
        let Some(dir) = test_data("cmu-expmap-dmgnn") else {
            return;
        };
        let p = dir.join("train/walking/walking_1.txt"); // not read; names the skeleton search
        let real = crate::read_bytes(&dir.join("train/walking/walking_1.txt.gz")).unwrap();
        let text = String::from_utf8_lossy(&real);
        let lines: Vec<&str> = text.lines().take(3).collect();
        let opts = LoadOptions::default();
        let load = |t: String| load_bytes(&p, t.as_bytes(), &opts).unwrap_err();
        // Third line loses its last column.
        let short = lines[2].rsplit_once(',').unwrap().0;
        let e = load(format!("{}\n{}\n{short}\n", lines[0], lines[1]));
        assert_eq!((e.kind, e.line), (IngestErrorKind::ChannelCount, Some(3)));
        // A nan token on line 2.
        let mut fields: Vec<&str> = lines[1].split(',').collect();
        fields[5] = "nan";
        let nan = fields.join(",");
        let e = load(format!("{}\n{nan}\n", lines[0]));
        assert_eq!((e.kind, e.line), (IngestErrorKind::NonFinite, Some(2)));
        // A width no skeleton file matches.
        let e = load("1,2,3,4,5,6,7,8,9\n".into());
        assert_eq!(e.kind, IngestErrorKind::UnknownSkeleton);
        // Empty body.
        let e = load_bytes(&p, b"", &opts).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::Empty);
    }

    #[test]
    fn skeleton_found_in_an_ancestor_folder() {
        let Some(dir) = test_data("h36m-expmap-format") else {
            return;
        };
        let tmp = tempfile::tempdir().unwrap();
        std::fs::copy(
            dir.join("skeleton_h36m32.txt"),
            tmp.path().join("skeleton_h36m32.txt"),
        )
        .unwrap();
        std::fs::create_dir(tmp.path().join("S1")).unwrap();
        let csv = tmp.path().join("S1/walking_1.txt");
        let row = vec!["0"; 99].join(",");
        std::fs::write(&csv, format!("{row}\n{row}\n")).unwrap();
        let m = load_file(&csv, &LoadOptions::default()).unwrap();
        assert_eq!(
            (m.family, m.frames(), m.skeleton.len()),
            (Family::H36mExpmap32, 2, 32)
        );
    }

    #[test]
    fn bad_parents_in_override_skeleton() {
        let dir = tempfile::tempdir().unwrap();
        let skel = dir.path().join("skeleton_bad.txt");
        std::fs::write(&skel, "0 -1 0 0 0 3,4,5\n1 3 0 1 0 6,7,8\n").unwrap();
        let opts = LoadOptions {
            fps: None,
            skeleton_override: Some(skel),
            joint_map: None,
        };
        let e = load_bytes(Path::new("x.txt"), b"0,0,0,0,0,0,0,0,0\n", &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::BadParents, Some(2)));
    }
}
