//! (d) The builder's mocap readers on arbitrary bytes: BVH, DeepMimic JSON (with the bundled
//! humanoid URDF beside it) and exp-map CSV (with the bundled CMU 38-joint skeleton), or the
//! companion files themselves (an arbitrary exp-map skeleton file under a bundled take, an
//! arbitrary URDF beside a bundled clip, an arbitrary joint map), each at the source rate or resampled, then the
//! canonical skeleton and the floor, as `mograph build` runs them. Every input must give a
//! motion or an `IngestError`, never a panic or a hang; a motion that loads must have
//! frames, a positive rate and only finite positions, rotations and translations, before
//! and after the canonical step.
//!
//! Input: byte 0 picks what the rest is (0 BVH, 1 DeepMimic, 2 exp-map, 3 exp-map skeleton
//! file, 4 URDF, 5 a `--joint-map` file applied to a bundled CMU take), byte 1 the rate.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mograph_ingest::{self as ingest, JointMap, LoadOptions, Motion};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data");

/// A folder for the fuzzed companion files, one per process.
fn companion_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("mograph-fuzz-ingest-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("create the companion folder");
        d
    })
}

/// What the companion files and joint maps are read with: four lines of a bundled exp-map
/// take, a bundled DeepMimic clip, and a bundled CMU BVH take cut to ten frames.
fn bundled() -> &'static (Vec<u8>, Vec<u8>, Vec<u8>) {
    static FILES: OnceLock<(Vec<u8>, Vec<u8>, Vec<u8>)> = OnceLock::new();
    FILES.get_or_init(|| {
        let take = ingest::read_bytes(&Path::new(DATA).join("cmu-expmap/running/running_1.txt.gz"))
            .expect("bundled exp-map take");
        let lines: Vec<&[u8]> = take.split(|b| *b == b'\n').take(4).collect();
        let clip = std::fs::read(Path::new(DATA).join("deepmimic/humanoid3d_walk.txt"))
            .expect("bundled DeepMimic clip");
        let bvh = std::fs::read_to_string(Path::new(DATA).join("cmu/02_01.bvh"))
            .expect("bundled BVH take");
        let (head, motion) = bvh.split_once("MOTION").expect("a BVH take");
        let frames: Vec<&str> = motion
            .lines()
            .filter(|l| !l.contains(':'))
            .skip(1)
            .take(10)
            .collect();
        let bvh = format!(
            "{head}MOTION\nFrames: 10\nFrame Time: 0.0083333\n{}\n",
            frames.join("\n")
        );
        (lines.join(&b'\n'), clip, bvh.into_bytes())
    })
}

fn all_finite(m: &Motion) -> bool {
    m.positions.iter().flatten().all(|v| v.is_finite())
        && m.rotations
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.is_finite())
        && m.root_translation
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.is_finite())
}

fuzz_target!(|data: &[u8]| {
    let [kind, rate, body @ ..] = data else {
        return;
    };
    let fps = [None, Some(30.0), Some(7.0), Some(120.0)][usize::from(rate % 4)];
    // Only the folder of the path matters: it is where companion files are looked up.
    // Companion files are read from disk: fuzzed ones go to a folder of this process's.
    let companions = companion_dir();
    let mut joint_map = None;
    let (path, skeleton_override, file) = match kind % 6 {
        0 => (PathBuf::from(DATA).join("cmu/fuzz.bvh"), None, body),
        1 => (PathBuf::from(DATA).join("deepmimic/fuzz.txt"), None, body),
        2 => (
            PathBuf::from(DATA).join("cmu-expmap/fuzz.txt"),
            Some(Path::new(DATA).join("cmu-expmap/skeleton_cmu38.txt")),
            body,
        ),
        3 => {
            let skeleton = companions.join("skeleton_fuzz.txt");
            std::fs::write(&skeleton, body).expect("write the fuzzed skeleton file");
            let take = &bundled().0;
            (companions.join("take.txt"), Some(skeleton), &take[..])
        }
        4 => {
            std::fs::write(companions.join("humanoid.urdf"), body).expect("write the fuzzed URDF");
            let clip = &bundled().1;
            (companions.join("clip.txt"), None, &clip[..])
        }
        _ => {
            // A `--joint-map` file, applied to a cut of a bundled CMU take.
            let Ok(map) = JointMap::parse(&String::from_utf8_lossy(body)) else {
                return;
            };
            joint_map = Some(Arc::new(map));
            let take = &bundled().2;
            (PathBuf::from(DATA).join("cmu/fuzz.bvh"), None, &take[..])
        }
    };
    let opts = LoadOptions {
        fps,
        skeleton_override,
        joint_map,
    };
    let Ok(mut m) = ingest::load_bytes(&path, file, &opts) else {
        return;
    };
    assert!(m.frames() > 0, "a motion without frames");
    assert!(m.fps.is_finite() && m.fps > 0.0, "rate {}", m.fps);
    assert_eq!(m.positions.len(), m.frames() * m.skeleton.len());
    assert!(all_finite(&m), "a non-finite value loaded");
    if let Ok(c) = ingest::to_canonical(&m) {
        assert!(all_finite(&c), "a non-finite canonical value");
    }
    if let Ok(c) = ingest::floor::to_canonical_on_floor(&mut m) {
        assert!(
            all_finite(&c) && all_finite(&m),
            "a non-finite value on the floor"
        );
    }
});
