//! The foundation on real data: the bundled CMU takes built into a blob and read back.

use mograph::cli::inspect::summary;
use mograph::pipeline::{self, BuildOptions};
use mograph_runtime::Blob;

#[test]
fn poses_read_back_within_the_quantization_step() {
    let opts = BuildOptions {
        fps: Some(30.0),
        ..Default::default()
    };
    let db = pipeline::load(&[mograph_tests::bundled()], &opts).unwrap();
    let positions = db.positions.clone();
    let j = db.joints;
    let report = pipeline::build_from(db, &opts).unwrap();
    let blob = Blob::open(&report.blob).unwrap();
    assert_eq!(blob.frames() * j, positions.len());
    // Root-relative coordinates are rounded to the nearest step: error at most step / 2,
    // plus f32 rounding of the root-relative subtraction and the re-addition.
    let step = blob.header().pose_scale;
    let bound = step / 2.0 + 1e-6;
    println!(
        "quantization step {:.4} mm, bound {:.4} mm",
        step * 1e3,
        bound * 1e3
    );
    assert!(step * 1e3 < 0.1, "step {} mm", step * 1e3);
    let mut pose = [[0.0f32; 3]; 17];
    let mut worst = 0.0f32;
    for f in 0..blob.frames() {
        blob.pose(f, &mut pose).unwrap();
        for q in 0..j {
            for c in 0..3 {
                worst = worst.max((pose[q][c] - positions[f * j + q][c]).abs());
            }
        }
    }
    println!("worst coordinate error {:.5} mm", worst * 1e3);
    assert!(worst <= bound, "worst {worst} > {bound}");

    // The summary `inspect --json` prints has what scripts rely on.
    let s = serde_json::to_value(summary(&blob)).unwrap();
    for key in [
        "frames",
        "nodes",
        "sequences",
        "transition_nodes",
        "transition_edges",
        "largest_scc_nodes",
        "bytes",
        "bytes_by_section",
    ] {
        assert!(s.get(key).is_some(), "inspect --json lacks {key}");
    }
    assert_eq!(s["frames"], blob.frames());
    assert!(s["largest_scc_nodes"].as_u64().unwrap() as f64 >= 0.9 * blob.nodes() as f64);
    let sections: u64 = s["bytes_by_section"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert!(sections <= s["bytes"].as_u64().unwrap());
}

/// Every bundled take stands on one floor in the database, and `keep_heights` keeps the
/// heights the files recorded (which differ by several centimetres between takes).
#[test]
fn takes_are_moved_onto_one_floor_unless_heights_are_kept() {
    use mograph::ingest::floor::{floor_level, ANKLE_FLOOR_HEIGHT};
    let levels = |keep_heights: bool| -> Vec<f32> {
        let opts = BuildOptions {
            fps: Some(30.0),
            keep_heights,
            ..Default::default()
        };
        let db = pipeline::load(&[mograph_tests::bundled()], &opts).unwrap();
        (0..db.sequences.len())
            .map(|t| floor_level(db.take(t), db.joints).unwrap())
            .collect()
    };
    let recorded = levels(true);
    let spread = |v: &[f32]| {
        v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min)
    };
    assert!(spread(&recorded) > 0.01, "recorded floors {recorded:?}");
    for l in levels(false) {
        assert!((l - ANKLE_FLOOR_HEIGHT).abs() < 1e-5, "{l}");
    }
}

/// The query commands read pose files onto the floor the blob's takes stand on: a
/// database frame read back from its file is the pose the blob holds, whether the build
/// moved the takes onto one floor or kept their heights (`--keep-heights`; the blob says
/// which in its `floor_height`).
#[test]
fn pose_files_are_read_onto_the_blobs_floor() {
    use mograph::ingest::floor::ANKLE_FLOOR_HEIGHT;
    let file = mograph_tests::bundled().join("131_03.bvh");
    for keep_heights in [false, true] {
        let opts = BuildOptions {
            fps: Some(30.0),
            keep_heights,
            ..Default::default()
        };
        let db = pipeline::load(std::slice::from_ref(&file), &opts).unwrap();
        let bytes = pipeline::build_from(db, &opts).unwrap().blob;
        let blob = Blob::open(&bytes).unwrap();
        let expected = (!keep_heights).then_some(ANKLE_FLOOR_HEIGHT);
        assert_eq!(blob.floor_height(), expected);
        let read = mograph::query::load_canonical(&file, &blob, None).unwrap();
        let j = blob.joints();
        let step = blob.header().pose_scale;
        let mut pose = [[0.0f32; 3]; 17];
        for f in [0, blob.frames() / 2, blob.frames() - 1] {
            blob.pose(f, &mut pose).unwrap();
            for (q, p) in pose.iter().enumerate().take(j) {
                let dy = (p[1] - read[f * j + q][1]).abs();
                assert!(
                    dy <= step,
                    "keep_heights {keep_heights}, frame {f}: {dy} m apart"
                );
            }
        }
    }
}
