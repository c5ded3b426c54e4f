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
    /// The first of these source joints the skeleton has (rigs differ in how many spine
    /// and neck joints they carry).
    Any(&'static [&'static str]),
}
use Src::{Any, Mid, J};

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
        // MotionBuilder / HumanIK names: LAFAN1, Mixamo (after its `mixamorig:` prefix),
        // Rokoko and most BVH exports. The thorax is the highest spine joint there is.
        Family::HumanIk => [
            J("Hips"),
            J("RightUpLeg"),
            J("RightLeg"),
            J("RightFoot"),
            J("LeftUpLeg"),
            J("LeftLeg"),
            J("LeftFoot"),
            J("Spine"),
            Any(&["Spine3", "Spine2", "Spine1", "Chest"]),
            Any(&["Neck", "Neck1"]),
            J("Head"),
            J("LeftArm"),
            J("LeftForeArm"),
            J("LeftHand"),
            J("RightArm"),
            J("RightForeArm"),
            J("RightHand"),
        ],
        // Unreal Engine's mannequin (UE4: spine_01..03, UE5: spine_01..05).
        Family::UnrealMannequin => [
            J("pelvis"),
            J("thigh_r"),
            J("calf_r"),
            J("foot_r"),
            J("thigh_l"),
            J("calf_l"),
            J("foot_l"),
            J("spine_01"),
            Any(&["spine_05", "spine_03", "spine_02"]),
            J("neck_01"),
            J("head"),
            J("upperarm_l"),
            J("lowerarm_l"),
            J("hand_l"),
            J("upperarm_r"),
            J("lowerarm_r"),
            J("hand_r"),
        ],
        Family::Canonical => JOINTS.map(J),
        Family::Unknown => return None,
    })
}

/// A joint name without a namespace or path prefix (`mixamorig:Hips`, `Armature|Hips`).
pub(crate) fn bare(name: &str) -> &str {
    name.rsplit([':', '|']).next().unwrap_or(name)
}

/// Index of the joint called `name`, exactly or after its prefix (see [`bare`]).
fn find(skel: &Skeleton, name: &str) -> Option<usize> {
    let names = &skel.names;
    names
        .iter()
        .position(|x| x == name)
        .or_else(|| names.iter().position(|x| bare(x) == name))
}

/// A user's mapping onto the canonical joints, for rigs no built-in table knows: for each
/// canonical joint (in [`JOINTS`] order) the source joint, or two whose midpoint it is.
///
/// Text form (`mograph build --joint-map FILE`), one canonical joint a line, `#` comments:
///
/// ```text
/// Hips = pelvis
/// Thorax = spine_03            # or the point between two joints:
/// Thorax = clavicle_l + clavicle_r
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JointMap {
    /// Per canonical joint: the source joint name, and a second one to average with.
    pub sources: Vec<(String, Option<String>)>,
}

impl JointMap {
    /// Parses the text form; every canonical joint must be given once.
    pub fn parse(text: &str) -> Result<JointMap, String> {
        let mut sources: Vec<Option<(String, Option<String>)>> = vec![None; JOINTS.len()];
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = |m: String| format!("line {}: {m}", n + 1);
            let (canon, src) = line
                .split_once('=')
                .ok_or_else(|| at(format!("expected `Canonical = SourceJoint`, got {line:?}")))?;
            let canon = canon.trim();
            let j = JOINTS.iter().position(|c| *c == canon).ok_or_else(|| {
                at(format!(
                    "{canon:?} is not a canonical joint (they are: {})",
                    JOINTS.join(", ")
                ))
            })?;
            let mut parts = src.split('+').map(str::trim);
            let a = parts.next().unwrap_or("");
            let b = parts.next();
            if a == "?" || b == Some("?") {
                return Err(at(format!(
                    "{canon}: name the source joint (the draft had no guess for it)"
                )));
            }
            if a.is_empty() || b == Some("") || parts.next().is_some() {
                return Err(at(format!(
                    "{canon}: expected one source joint or two joined by `+`, got {:?}",
                    src.trim()
                )));
            }
            if sources[j].is_some() {
                return Err(at(format!("{canon} is given twice")));
            }
            sources[j] = Some((a.to_string(), b.map(str::to_string)));
        }
        let missing: Vec<&str> = JOINTS
            .iter()
            .zip(&sources)
            .filter(|(_, s)| s.is_none())
            .map(|(c, _)| *c)
            .collect();
        if !missing.is_empty() {
            return Err(format!("no source joint for {}", missing.join(", ")));
        }
        Ok(JointMap {
            sources: sources.into_iter().flatten().collect(),
        })
    }

    /// Reads and parses a map file.
    pub fn read(path: &std::path::Path) -> anyhow::Result<JointMap> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        // A byte order mark (Windows editors) is not part of the first line.
        let text = text.trim_start_matches('\u{feff}');
        JointMap::parse(text).map_err(|e| anyhow::anyhow!("joint map {}: {e}", path.display()))
    }

    /// Source joint indices on `skel`, or the first name it lacks.
    fn resolve(&self, skel: &Skeleton) -> Result<Vec<(usize, usize)>, String> {
        self.sources
            .iter()
            .map(|(a, b)| {
                let ia = find(skel, a).ok_or_else(|| a.clone())?;
                let ib = match b {
                    Some(b) => find(skel, b).ok_or_else(|| b.clone())?,
                    None => ia,
                };
                Ok((ia, ib))
            })
            .collect()
    }
}

/// Source joint indices (one, or two to average) for each canonical joint, or `None` when a
/// name is missing.
fn resolve(skel: &Skeleton, family: Family) -> Option<Vec<(usize, usize)>> {
    let find = |n: &str| find(skel, n);
    table(family)?
        .iter()
        .map(|s| match *s {
            J(a) => find(a).map(|i| (i, i)),
            Mid(a, b) => Some((find(a)?, find(b)?)),
            Any(names) => names.iter().find_map(|n| find(n)).map(|i| (i, i)),
        })
        .collect()
}

/// Families in the order they are tried: the specific tables before the general ones.
const ALL: [Family; 9] = [
    Family::CmuBvhMax,
    Family::CmuBvhMb,
    Family::BandaiNamco,
    Family::DeepMimic,
    Family::CmuExpmap38,
    Family::H36mExpmap32,
    Family::Canonical,
    Family::HumanIk,
    Family::UnrealMannequin,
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
    if let Some(map) = &m.joint_map {
        return map.resolve(&m.skeleton).ok();
    }
    let family = family_of(&m.skeleton, Some(m.family))?;
    resolve(&m.skeleton, family)
}

/// Which table maps `m` onto the canonical joints, in words (for the build's summary), or
/// `None` when none does.
pub fn mapping_name(m: &Motion) -> Option<&'static str> {
    if m.joint_map.is_some() {
        return canonical_sources(m).map(|_| "the --joint-map file");
    }
    Some(match family_of(&m.skeleton, Some(m.family))? {
        Family::CmuBvhMax => "CMU BVH (3dsMax names)",
        Family::CmuBvhMb => "CMU BVH (MotionBuilder names)",
        Family::BandaiNamco => "Bandai Namco",
        Family::DeepMimic => "DeepMimic humanoid",
        Family::CmuExpmap38 => "CMU exp-map (38 joints)",
        Family::H36mExpmap32 => "Human3.6M exp-map (32 joints)",
        Family::Canonical => "already canonical",
        Family::HumanIk => "HumanIK names (LAFAN1, Mixamo, ...)",
        Family::UnrealMannequin => "Unreal mannequin names",
        Family::Unknown => return None,
    })
}

/// Why `m` has no canonical mapping: its joints, and what to do about it.
fn unmapped(m: &Motion) -> IngestError {
    const SHOWN: usize = 40;
    let mut names: Vec<&str> = m
        .skeleton
        .names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect();
    if m.skeleton.len() > SHOWN {
        names.push("...");
    }
    let why = match m.joint_map.as_ref().map(|map| map.resolve(&m.skeleton)) {
        Some(Err(missing)) => format!("the joint map names {missing:?}, which this skeleton lacks"),
        _ => format!(
            "no built-in table knows this {}-joint skeleton; pass --joint-map FILE (`mograph \
             joint-map {}` drafts one; README, \"Your own rig\")",
            m.skeleton.len(),
            m.source.display()
        ),
    };
    IngestError::new(
        &m.source,
        None,
        IngestErrorKind::UnknownSkeleton,
        format!("{why}; its joints: {}", names.join(", ")),
    )
}

/// Map a motion onto the canonical 17 joints (global positions gathered from the source;
/// rotations are dropped). Offsets are the mean bone vectors over all frames, in the
/// global frame (a summary of bone lengths, not a rest pose).
pub fn to_canonical(m: &Motion) -> Result<Motion, IngestError> {
    let picks = canonical_sources(m).ok_or_else(|| unmapped(m))?;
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
        joint_map: None,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{load_file, test_data, LoadOptions};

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

    /// A standing rig in BVH (centimetres, facing +z, zero rotations, two frames) with
    /// `names` for the joints of [`RIG`].
    pub(crate) fn rig_bvh(names: &[&str]) -> String {
        let mut out = String::from("HIERARCHY\n");
        let mut depth = Vec::new();
        for (j, (_, parent, off)) in RIG.iter().enumerate() {
            while depth.last().is_some_and(|d| Some(*d) != *parent) {
                depth.pop();
                out += &format!("{}}}\n", "\t".repeat(depth.len()));
            }
            let tab = "\t".repeat(depth.len());
            let kind = if j == 0 { "ROOT" } else { "JOINT" };
            out += &format!("{tab}{kind} {}\n{tab}{{\n", names[j]);
            out += &format!("{tab}\tOFFSET {} {} {}\n", off[0], off[1], off[2]);
            let ch = if j == 0 {
                "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            } else {
                "3 Zrotation Xrotation Yrotation"
            };
            out += &format!("{tab}\tCHANNELS {ch}\n");
            depth.push(j);
        }
        while depth.pop().is_some() {
            out += &format!("{}}}\n", "\t".repeat(depth.len()));
        }
        let row = |x: f32| {
            let mut r = format!("{x} 95 0 0 0 0");
            r += &" 0 0 0".repeat(RIG.len() - 1);
            r + "\n"
        };
        out + "MOTION\nFrames: 2\nFrame Time: 0.0333333\n" + &row(0.0) + &row(1.0)
    }

    /// (HumanIK name, parent, offset in cm): a LAFAN1-like rig. Left is +x (facing +z).
    pub(crate) const RIG: [(&str, Option<usize>, [f32; 3]); 22] = [
        ("Hips", None, [0.0, 0.0, 0.0]),
        ("LeftUpLeg", Some(0), [9.0, -5.0, 0.0]),
        ("LeftLeg", Some(1), [0.0, -42.0, 0.0]),
        ("LeftFoot", Some(2), [0.0, -40.0, 0.0]),
        ("LeftToe", Some(3), [0.0, -6.0, 12.0]),
        ("RightUpLeg", Some(0), [-9.0, -5.0, 0.0]),
        ("RightLeg", Some(5), [0.0, -42.0, 0.0]),
        ("RightFoot", Some(6), [0.0, -40.0, 0.0]),
        ("RightToe", Some(7), [0.0, -6.0, 12.0]),
        ("Spine", Some(0), [0.0, 10.0, 0.0]),
        ("Spine1", Some(9), [0.0, 12.0, 0.0]),
        ("Spine2", Some(10), [0.0, 12.0, 0.0]),
        ("Neck", Some(11), [0.0, 14.0, 0.0]),
        ("Head", Some(12), [0.0, 10.0, 0.0]),
        ("LeftShoulder", Some(11), [4.0, 11.0, 0.0]),
        ("LeftArm", Some(14), [13.0, 0.0, 0.0]),
        ("LeftForeArm", Some(15), [27.0, 0.0, 0.0]),
        ("LeftHand", Some(16), [25.0, 0.0, 0.0]),
        ("RightShoulder", Some(11), [-4.0, 11.0, 0.0]),
        ("RightArm", Some(18), [-13.0, 0.0, 0.0]),
        ("RightForeArm", Some(19), [-27.0, 0.0, 0.0]),
        ("RightHand", Some(20), [-25.0, 0.0, 0.0]),
    ];

    /// The same rig under Unreal mannequin names (UE4).
    pub(crate) const UNREAL: [&str; 22] = [
        "pelvis",
        "thigh_l",
        "calf_l",
        "foot_l",
        "ball_l",
        "thigh_r",
        "calf_r",
        "foot_r",
        "ball_r",
        "spine_01",
        "spine_02",
        "spine_03",
        "neck_01",
        "head",
        "clavicle_l",
        "upperarm_l",
        "lowerarm_l",
        "hand_l",
        "clavicle_r",
        "upperarm_r",
        "lowerarm_r",
        "hand_r",
    ];

    pub(crate) fn load_rig(
        text: &str,
        map: Option<JointMap>,
    ) -> Result<Motion, crate::IngestError> {
        let opts = LoadOptions {
            joint_map: map.map(std::sync::Arc::new),
            ..Default::default()
        };
        crate::load_bytes(std::path::Path::new("rig.bvh"), text.as_bytes(), &opts)
    }

    /// The canonical pose of the standing rig: every joint where its source joint stands.
    pub(crate) fn check_standing_rig(c: &Motion) {
        let f = c.frame(0);
        let at = |j: &str| f[JOINTS.iter().position(|n| *n == j).unwrap()];
        let close = |a: [f32; 3], b: [f32; 3]| dist(a, b) < 1e-4;
        // Hips 95 cm up, the left hip 9 cm to the left (+x) and 5 cm down.
        assert!(close(at("Hips"), [0.0, 0.95, 0.0]), "{:?}", at("Hips"));
        assert!(close(at("LeftUpLeg"), [0.09, 0.90, 0.0]));
        assert!(close(at("RightFoot"), [-0.09, 0.08, 0.0]));
        // The thorax is the highest spine joint (Spine2 / spine_03), 34 cm above the hips.
        assert!(close(at("Thorax"), [0.0, 1.29, 0.0]), "{:?}", at("Thorax"));
        assert!(close(at("Neck"), [0.0, 1.43, 0.0]));
        assert!(close(at("LeftArm"), [0.17, 1.40, 0.0]));
        assert!(close(at("RightHand"), [-0.69, 1.40, 0.0]));
    }

    #[test]
    fn humanik_and_unreal_rigs_map_without_a_table_file() {
        let names: Vec<&str> = RIG.iter().map(|r| r.0).collect();
        let m = load_rig(&rig_bvh(&names), None).unwrap();
        assert_eq!(
            family_of(&m.skeleton, Some(m.family)),
            Some(Family::HumanIk)
        );
        check_standing_rig(&to_canonical(&m).unwrap());
        // Mixamo: the same names behind a namespace.
        let mixamo: Vec<String> = names.iter().map(|n| format!("mixamorig:{n}")).collect();
        let mixamo: Vec<&str> = mixamo.iter().map(String::as_str).collect();
        let m = load_rig(&rig_bvh(&mixamo), None).unwrap();
        check_standing_rig(&to_canonical(&m).unwrap());
        let m = load_rig(&rig_bvh(&UNREAL), None).unwrap();
        assert_eq!(
            family_of(&m.skeleton, Some(m.family)),
            Some(Family::UnrealMannequin)
        );
        assert_eq!(mapping_name(&m), Some("Unreal mannequin names"));
        check_standing_rig(&to_canonical(&m).unwrap());
    }

    #[test]
    fn a_joint_map_maps_any_rig() {
        // The Unreal names renamed beyond recognition: no table knows them.
        let odd: Vec<String> = UNREAL.iter().map(|n| format!("Bone_{n}")).collect();
        let odd: Vec<&str> = odd.iter().map(String::as_str).collect();
        let text = rig_bvh(&odd);
        let e = to_canonical(&load_rig(&text, None).unwrap()).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::UnknownSkeleton);
        let msg = e.to_string();
        assert!(
            msg.contains("--joint-map") && msg.contains("Bone_pelvis"),
            "{msg}"
        );
        let map = "\
            # canonical = source\n\
            Hips = Bone_pelvis\n RightUpLeg = Bone_thigh_r\n RightLeg = Bone_calf_r\n\
            RightFoot = Bone_foot_r\n LeftUpLeg = Bone_thigh_l\n LeftLeg = Bone_calf_l\n\
            LeftFoot = Bone_foot_l\n Spine = Bone_spine_01\n\
            Thorax = Bone_clavicle_l + Bone_clavicle_r   # the midpoint, 1 cm below spine_03's end\n\
            Neck = Bone_neck_01\n Head = Bone_head\n LeftArm = Bone_upperarm_l\n\
            LeftForeArm = Bone_lowerarm_l\n LeftHand = Bone_hand_l\n RightArm = Bone_upperarm_r\n\
            RightForeArm = Bone_lowerarm_r\n RightHand = Bone_hand_r\n";
        let parsed = JointMap::parse(map).unwrap();
        let c = to_canonical(&load_rig(&text, Some(parsed.clone())).unwrap()).unwrap();
        let thorax = c.frame(0)[8];
        assert!(dist(thorax, [0.0, 1.40, 0.0]) < 1e-4, "{thorax:?}");
        // The map wins over a built-in table (its thorax is the clavicles' midpoint).
        let m = load_rig(
            &rig_bvh(&UNREAL),
            Some(JointMap::parse(&map.replace("Bone_", "")).unwrap()),
        )
        .unwrap();
        assert!(dist(to_canonical(&m).unwrap().frame(0)[8], [0.0, 1.40, 0.0]) < 1e-4);
        // A map naming a joint the file lacks says which.
        let e = to_canonical(&load_rig(&rig_bvh(&UNREAL), Some(parsed)).unwrap()).unwrap_err();
        assert!(e.to_string().contains("\"Bone_pelvis\""), "{e}");
    }

    #[test]
    fn joint_map_errors_name_the_line() {
        let full: String = JOINTS.iter().map(|j| format!("{j} = src_{j}\n")).collect();
        assert_eq!(JointMap::parse(&full).unwrap().sources.len(), 17);
        // A map file saved with a byte order mark reads the same.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("rig.map");
        std::fs::write(&file, format!("\u{feff}{full}")).unwrap();
        assert_eq!(
            JointMap::read(&file).unwrap(),
            JointMap::parse(&full).unwrap()
        );
        let cases = [
            (
                full.replace("Hips = src_Hips", "Pelvis = src_Hips"),
                "line 1: \"Pelvis\" is not",
            ),
            (
                full.replace("Hips = src_Hips", "Hips src_Hips"),
                "line 1: expected",
            ),
            (
                full.replace("= src_Head", "= a + b + c"),
                "line 11: Head: expected",
            ),
            (
                full.replace("= src_Head", "= a +"),
                "line 11: Head: expected",
            ),
            (
                format!("{full}Head = again\n"),
                "line 18: Head is given twice",
            ),
            (
                full.replace("Neck = src_Neck\n", ""),
                "no source joint for Neck",
            ),
            (
                full.replace("= src_Neck", "= ?"),
                "line 10: Neck: name the source joint",
            ),
        ];
        for (text, want) in cases {
            let e = JointMap::parse(&text).unwrap_err();
            assert!(
                e.starts_with(want) || e.contains(want),
                "{e} (wanted {want})"
            );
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
            joint_map: None,
        };
        assert_eq!(
            to_canonical(&m).unwrap_err().kind,
            IngestErrorKind::UnknownSkeleton
        );
        assert_eq!(family_of(&m.skeleton, None), None);
    }
}
