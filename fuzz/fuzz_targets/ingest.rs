//! (d) The builder's mocap readers on arbitrary bytes: BVH, DeepMimic JSON (with the bundled
//! humanoid URDF beside it) and exp-map CSV (with the bundled CMU 38-joint skeleton), each
//! at the source rate or resampled, then the canonical skeleton and the floor, as
//! `mograph build` runs them. Every input must give a motion or an `IngestError`, never a
//! panic or a hang; a motion that loads must have frames, a positive rate and only finite
//! positions, rotations and translations, before and after the canonical step.
//!
//! Input: byte 0 picks the format, byte 1 the rate, the rest is the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mograph::ingest::{self, LoadOptions, Motion};
use std::path::{Path, PathBuf};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data");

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
    let (path, skeleton_override) = match kind % 3 {
        0 => (PathBuf::from(DATA).join("cmu/fuzz.bvh"), None),
        1 => (PathBuf::from(DATA).join("deepmimic/fuzz.txt"), None),
        _ => (
            PathBuf::from(DATA).join("cmu-expmap/fuzz.txt"),
            Some(Path::new(DATA).join("cmu-expmap/skeleton_cmu38.txt")),
        ),
    };
    let opts = LoadOptions {
        fps,
        skeleton_override,
    };
    let Ok(mut m) = ingest::load_bytes(&path, body, &opts) else {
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
