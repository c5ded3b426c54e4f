//! The canonical 17-joint layout (Human3.6M-like), so graphs from different sources compare.
//!
//! Each family has a table saying which source joint's global position becomes each
//! canonical joint. A BVH joint's position is where its bone starts, so e.g. CMU
//! `LeftUpLeg` (mb) / `LeftHip` (max) is the hip joint, `LeftFoot` / `LeftAnkle` the ankle.

use super::{Family, IngestError, IngestErrorKind, Motion, Skeleton};

/// Canonical joint names.
pub const JOINTS: [&str; 17] = [
    "Hips",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "Spine",
    "Thorax",
    "Neck",
    "Head",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightArm",
    "RightForeArm",
    "RightHand",
];

/// Canonical parents: legs and spine from the hips, neck and shoulders from the thorax.
pub const PARENTS: [Option<usize>; 17] = [
    None,
    Some(0),
    Some(1),
    Some(2),
    Some(0),
    Some(4),
    Some(5),
    Some(0),
    Some(7),
    Some(8),
    Some(9),
    Some(8),
    Some(11),
    Some(12),
    Some(8),
    Some(14),
    Some(15),
];

/// Where a canonical joint comes from.
#[derive(Clone, Copy, Debug)]
enum Src {
    /// A source joint, by name.
    J(&'static str),
    /// The midpoint of two source joints.
    Mid(&'static str, &'static str),
}
use Src::{Mid, J};

/// Source joints per family, in [`JOINTS`] order.
fn table(family: Family) -> Option<[Src; 17]> {
    Some(match family {
        Family::CmuBvhMax => [
            J("Hips"),
            J("RightHip"),
            J("RightKnee"),
            J("RightAnkle"),
            J("LeftHip"),
            J("LeftKnee"),
            J("LeftAnkle"),
            J("Chest"),
            J("Chest2"),
            J("Neck"),
            J("Head"),
            J("LeftShoulder"),
            J("LeftElbow"),
            J("LeftWrist"),
            J("RightShoulder"),
            J("RightElbow"),
            J("RightWrist"),
        ],
        Family::CmuBvhMb => [
            J("Hips"),
            J("RightUpLeg"),
            J("RightLeg"),
            J("RightFoot"),
            J("LeftUpLeg"),
            J("LeftLeg"),
            J("LeftFoot"),
            J("Spine"),
            J("Spine1"),
            J("Neck1"),
            J("Head"),
            J("LeftArm"),
            J("LeftForeArm"),
            J("LeftHand"),
            J("RightArm"),
            J("RightForeArm"),
            J("RightHand"),
        ],
        Family::BandaiNamco => [
            J("Hips"),
            J("UpperLeg_R"),
            J("LowerLeg_R"),
            J("Foot_R"),
            J("UpperLeg_L"),
            J("LowerLeg_L"),
            J("Foot_L"),
            J("Spine"),
            J("Chest"),
            J("Neck"),
            J("Head"),
            J("UpperArm_L"),
            J("LowerArm_L"),
            J("Hand_L"),
            J("UpperArm_R"),
            J("LowerArm_R"),
            J("Hand_R"),
        ],
        // The humanoid has no thorax joint: use the point between the shoulders.
        Family::DeepMimic => [
            J("root"),
            J("right_hip"),
            J("right_knee"),
            J("right_ankle"),
            J("left_hip"),
            J("left_knee"),
            J("left_ankle"),
            J("chest"),
            Mid("left_shoulder", "right_shoulder"),
            J("neck"),
            J("head"),
            J("left_shoulder"),
            J("left_elbow"),
            J("left_wrist"),
            J("right_shoulder"),
            J("right_elbow"),
            J("right_wrist"),
        ],
        Family::CmuExpmap38 => [
            J("root"),
            J("rhip"),
            J("rknee"),
            J("rankle"),
            J("lhip"),
            J("lknee"),
            J("lankle"),
            J("upperback"),
            J("thorax"),
            J("upperneck"),
            J("head"),
            J("lshoulder"),
            J("lelbow"),
            J("lwrist"),
            J("rshoulder"),
            J("relbow"),
            J("rwrist"),
        ],
        // The README's 17-joint subset [0,1,2,3,6,7,8,12,13,14,15,17,18,19,25,26,27].
        Family::H36mExpmap32 => [
            J("hip"),
            J("rhip"),
            J("rknee"),
            J("rfoot"),
            J("lhip"),
            J("lknee"),
            J("lfoot"),
            J("spine"),
            J("thorax"),
            J("neck"),
            J("head"),
            J("lshoulder"),
            J("lelbow"),
            J("lwrist"),
            J("rshoulder"),
            J("relbow"),
            J("rwrist"),
        ],
        Family::Canonical => JOINTS.map(J),
        Family::Unknown => return None,
    })
}

/// Source joint indices (one, or two to average) for each canonical joint, or `None` when a
/// name is missing.
fn resolve(skel: &Skeleton, family: Family) -> Option<Vec<(usize, usize)>> {
    let find = |n: &str| skel.names.iter().position(|x| x == n);
    table(family)?
        .iter()
        .map(|s| match *s {
            J(a) => find(a).map(|i| (i, i)),
            Mid(a, b) => Some((find(a)?, find(b)?)),
        })
        .collect()
}

const ALL: [Family; 7] = [
    Family::CmuBvhMax,
    Family::CmuBvhMb,
    Family::BandaiNamco,
    Family::DeepMimic,
    Family::CmuExpmap38,
    Family::H36mExpmap32,
    Family::Canonical,
];

/// Which family's canonical table fits `skel`: `hint` first (e.g. the family the loader
/// recognized), then every known family by joint names.
pub fn family_of(skel: &Skeleton, hint: Option<Family>) -> Option<Family> {
    hint.into_iter()
        .chain(ALL)
        .find(|f| resolve(skel, *f).is_some())
}

/// For each canonical joint, the two source joints whose midpoint it is (the same joint
/// twice for a plain pick), as [`to_canonical`] maps `m`.
pub fn canonical_sources(m: &Motion) -> Option<Vec<(usize, usize)>> {
    let family = family_of(&m.skeleton, Some(m.family))?;
    resolve(&m.skeleton, family)
}

/// Map a motion onto the canonical 17 joints (global positions gathered from the source;
/// rotations are dropped). Offsets are the mean bone vectors over all frames, in the
/// global frame (a summary of bone lengths, not a rest pose).
pub fn to_canonical(m: &Motion) -> Result<Motion, IngestError> {
    let unknown = || {
        IngestError::new(
            &m.source,
            None,
            IngestErrorKind::UnknownSkeleton,
            format!(
                "no canonical mapping for this {}-joint skeleton (root {:?})",
                m.skeleton.len(),
                m.skeleton.names.first()
            ),
        )
    };
    let family = family_of(&m.skeleton, Some(m.family)).ok_or_else(unknown)?;
    let picks = resolve(&m.skeleton, family).ok_or_else(unknown)?;
    let frames = m.frames();
    let mut positions = Vec::with_capacity(frames * JOINTS.len());
    for f in 0..frames {
        let src = m.frame(f);
        positions.extend(picks.iter().map(|&(a, b)| {
            let (p, q) = (src[a], src[b]);
            [
                (p[0] + q[0]) * 0.5,
                (p[1] + q[1]) * 0.5,
                (p[2] + q[2]) * 0.5,
            ]
        }));
    }
    let mut offsets = vec![[0.0f32; 3]; JOINTS.len()];
    for f in 0..frames {
        let fr = &positions[f * JOINTS.len()..(f + 1) * JOINTS.len()];
        for (j, p) in PARENTS.iter().enumerate() {
            if let Some(p) = p {
                for k in 0..3 {
                    offsets[j][k] += (fr[j][k] - fr[*p][k]) / frames as f32;
                }
            }
        }
    }
    Ok(Motion {
        source: m.source.clone(),
        fps: m.fps,
        skeleton: Skeleton {
            names: JOINTS.iter().map(|s| s.to_string()).collect(),
            parents: PARENTS.to_vec(),
            offsets,
        },
        family: Family::Canonical,
        positions,
        rotations: None,
        root_translation: None,
        bvh: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::{load_file, test_data, LoadOptions};

    fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    /// Checks on a canonical walk: 17 joints, Y-up plausible pose, legs symmetric, and the
    /// left hip on the walker's left (left = up × forward, with forward = hips travel).
    fn check_walk(c: &Motion) {
        assert_eq!(c.skeleton.names, JOINTS);
        assert_eq!(c.family, Family::Canonical);
        let n = c.frames();
        let (f0, f1) = (c.frame(0), c.frame(n - 1));
        let fwd = [f1[0][0] - f0[0][0], f1[0][2] - f0[0][2]]; // (x, z)
        assert!(
            fwd[0].hypot(fwd[1]) > 0.3,
            "{}: the walk travels",
            c.source.display()
        );
        // up × forward with up = +Y: (x, z) -> (fz, -fx).
        let left = [fwd[1], -fwd[0]];
        let mut side = 0.0;
        for f in 0..n {
            let fr = c.frame(f);
            side += (fr[4][0] - fr[1][0]) * left[0] + (fr[4][2] - fr[1][2]) * left[1];
            side += (fr[11][0] - fr[14][0]) * left[0] + (fr[11][2] - fr[14][2]) * left[1];
        }
        assert!(side > 0.0, "{}: left and right swapped", c.source.display());
        let leg = |hip: usize| dist(f0[hip], f0[hip + 1]) + dist(f0[hip + 1], f0[hip + 2]);
        let (r, l) = (leg(1), leg(4));
        assert!(
            r > 0.6 && (r - l).abs() < 0.03 * r,
            "leg lengths r {r} l {l}"
        );
        assert!(f0[10][1] > f0[0][1] + 0.4, "head above hips");
        assert!(f0[3][1].min(f0[6][1]) < 0.2, "a foot near the floor");
        assert!(dist(f0[1], f0[4]) > 0.1, "hips distinct");
    }

    #[test]
    fn canonical_walks_from_every_family() {
        let cases = [
            ("cmu-bvh-cgspeed", "02_01.bvh"),
            ("cmu-bvh-cgspeed", "131_01.bvh"),
            (
                "bandai-namco-research/dataset-1",
                "dataset-1_walk_normal_001.bvh.gz",
            ),
            ("deepmimic-pybullet", "humanoid3d_walk.txt"),
            ("cmu-expmap-dmgnn/train/walking", "walking_1.txt.gz"),
        ];
        for (dir, file) in cases {
            let Some(d) = test_data(dir) else { continue };
            let m = load_file(&d.join(file), &LoadOptions::default()).unwrap();
            let c = to_canonical(&m).unwrap();
            assert_eq!(c.frames(), m.frames());
            check_walk(&c);
        }
    }

    #[test]
    fn unknown_skeleton_is_an_error() {
        let m = Motion {
            source: "x.bvh".into(),
            fps: 30.0,
            skeleton: Skeleton {
                names: vec!["Pelvis".into()],
                parents: vec![None],
                offsets: vec![[0.0; 3]],
            },
            family: Family::Unknown,
            positions: vec![[0.0; 3]],
            rotations: None,
            root_translation: None,
            bvh: None,
        };
        assert_eq!(
            to_canonical(&m).unwrap_err().kind,
            IngestErrorKind::UnknownSkeleton
        );
        assert_eq!(family_of(&m.skeleton, None), None);
    }
}
