//! `--joint-map`: a rig no built-in table knows (the bundled CMU takes with every joint
//! renamed) is refused with its joint names and a pointer to the flag, and builds with a
//! map file into the same poses as the original takes; `mograph joint-map` drafts a map
//! that builds; queries read the rig's files with the same map.

use mograph_runtime::Blob;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mograph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args(args)
        .output()
        .expect("run mograph")
}

fn ok(args: &[&str]) -> String {
    let out = mograph(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "mograph {args:?}: {err}");
    err
}

fn fails(args: &[&str]) -> String {
    let out = mograph(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "mograph {args:?} succeeded");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    err
}

const TAKES: [&str; 2] = ["02_01.bvh", "05_06.bvh"];

/// The canonical joints as the CMU MotionBuilder table picks them, under new names.
const MAP: &str = "\
# canonical = source joint
Hips = Bone_Hips
RightUpLeg = Bone_RightUpLeg
RightLeg = Bone_RightLeg
RightFoot = Bone_RightFoot
LeftUpLeg = Bone_LeftUpLeg
LeftLeg = Bone_LeftLeg
LeftFoot = Bone_LeftFoot
Spine = Bone_Spine
Thorax = Bone_Spine1
Neck = Bone_Neck1
Head = Bone_Head
LeftArm = Bone_LeftArm
LeftForeArm = Bone_LeftForeArm
LeftHand = Bone_LeftHand
RightArm = Bone_RightArm
RightForeArm = Bone_RightForeArm
RightHand = Bone_RightHand
";

/// Copies of the bundled takes with every joint renamed `Bone_<name>`.
fn renamed(dir: &Path) -> PathBuf {
    let out = dir.join("renamed");
    std::fs::create_dir(&out).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu");
    for t in TAKES {
        let text = std::fs::read_to_string(data.join(t)).unwrap();
        let (head, motion) = text.split_once("MOTION").unwrap();
        let head: String = head
            .lines()
            .map(|l| {
                let t = l.trim_start();
                let indent = &l[..l.len() - t.len()];
                match t.split_once(' ') {
                    Some((kind @ ("ROOT" | "JOINT"), name)) => {
                        format!("{indent}{kind} Bone_{}\n", name.trim())
                    }
                    _ => format!("{l}\n"),
                }
            })
            .collect();
        std::fs::write(out.join(t), format!("{head}MOTION{motion}")).unwrap();
    }
    out
}

fn poses(blob: &[u8]) -> Vec<[f32; 3]> {
    let b = Blob::open(blob).unwrap();
    let mut all = vec![[0.0; 3]; b.frames() * b.joints()];
    for (f, pose) in all.chunks_exact_mut(b.joints()).enumerate() {
        b.pose(f, pose).unwrap();
    }
    all
}

#[test]
fn a_rig_no_table_knows_builds_with_a_joint_map() {
    let dir = tempfile::tempdir().unwrap();
    let rig = renamed(dir.path());
    let map = dir.path().join("rig.map");
    std::fs::write(&map, MAP).unwrap();
    let (g, orig) = (dir.path().join("rig.mgb"), dir.path().join("orig.mgb"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let flags = ["--fps", "30", "--no-transition-net", "--no-index"];

    let err = fails(&[&["build", &s(&rig), "--out", &s(&g)][..], &flags].concat());
    assert!(
        err.contains("--joint-map") && err.contains("Bone_LeftUpLeg"),
        "the error names the flag and the joints: {err}"
    );
    let bad = dir.path().join("bad.map");
    std::fs::write(&bad, MAP.replace("Thorax", "Chest")).unwrap();
    let err = fails(&[&["build", &s(&rig), "--joint-map", &s(&bad)][..], &flags].concat());
    assert!(
        err.contains("line 10") && err.contains("\"Chest\" is not a canonical joint"),
        "{err}"
    );

    let (rig_s, map_s, g_s) = (s(&rig), s(&map), s(&g));
    let build = [
        &["build", &rig_s, "--joint-map", &map_s, "--out", &g_s][..],
        &flags,
    ]
    .concat();
    let out = mograph(&build);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("canonical joints from: the --joint-map file (2 takes)"),
        "the build says which table it used: {said}"
    );
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu");
    let originals: Vec<String> = TAKES.iter().map(|t| s(&data.join(t))).collect();
    let orig_args: Vec<&str> = originals.iter().map(String::as_str).collect();
    ok(&[&["build"][..], &orig_args, &["--out", &s(&orig)], &flags].concat());
    let (rig_poses, orig_poses) = (
        poses(&std::fs::read(&g).unwrap()),
        poses(&std::fs::read(&orig).unwrap()),
    );
    assert!(!rig_poses.is_empty());
    assert_eq!(
        rig_poses, orig_poses,
        "the map gives the built-in table's poses"
    );

    // `mograph joint-map` drafts a map from the names; this rig's draft is complete and
    // builds (it picks CMU's lower back and lower neck where the table above does not).
    let draft = dir.path().join("draft.map");
    let said = ok(&["joint-map", &s(&rig.join("02_01.bvh")), "--out", &s(&draft)]);
    assert!(said.contains("17 of 17 canonical joints guessed"), "{said}");
    let text = std::fs::read_to_string(&draft).unwrap();
    assert!(text.contains("LeftLeg = Bone_LeftLeg\n"), "{text}");
    let drafted = dir.path().join("drafted.mgb");
    ok(&[
        &[
            "build",
            &rig_s,
            "--joint-map",
            &s(&draft),
            "--out",
            &s(&drafted),
        ][..],
        &flags,
    ]
    .concat());

    // Queries read the rig's files with the same map, and say what is missing without it.
    let from = format!("{}@10", s(&rig.join("02_01.bvh")));
    let to = format!("{}@60", s(&rig.join("05_06.bvh")));
    let q = [
        "complete",
        "--graph",
        &s(&g),
        "--from",
        &from,
        "--to",
        &to,
        "--seconds",
        "2",
    ];
    let err = fails(&q);
    assert!(err.contains("--joint-map"), "{err}");
    ok(&[&q[..], &["--joint-map", &s(&map)]].concat());
}
