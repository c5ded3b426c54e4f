//! Skinning-ready output on real data (CMU subject 131, bundled): the BVH round trip, the
//! angular velocity across jumps, and forward kinematics of the rotations against the
//! returned positions.

#![allow(clippy::needless_range_loop)] // frame and joint indices read clearer here

use mograph::bvh_out::{write_bvh, BvhSkeleton};
use mograph::ingest::skeleton::{fk_frame, quat_to_mat, Mat3};
use mograph::ingest::{self, LoadOptions};
use mograph::query;
use mograph_runtime::blob::rotations::MAX_ANGLE_ERROR;
use mograph_runtime::blob::{RotationsView, SequenceRef};
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::{CompletionOptions, SearchMode, Segment};
use mograph_runtime::Blob;
use mograph_tests::{bundled, dist, graph_with_rotations};
use std::path::Path;

/// Rotation angle between two unit quaternions (from the chord: exact for small angles).
fn qangle(a: [f32; 4], b: [f32; 4]) -> f64 {
    let chord = |s: f64| {
        a.iter()
            .zip(&b)
            .map(|(x, y)| (*x as f64 - s * *y as f64).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    4.0 * (chord(1.0).min(chord(-1.0)) / 2.0).min(1.0).asin()
}

fn seq_named(blob: &Blob, file: &str) -> SequenceRef {
    (0..blob.sequence_count())
        .map(|s| blob.sequence(s).unwrap())
        .find(|s| {
            blob.sequence_name(s.index as usize)
                .unwrap()
                .ends_with(file)
        })
        .unwrap()
}

fn pose(blob: &Blob, f: u32) -> Vec<[f32; 3]> {
    let mut p = vec![[0.0f32; 3]; blob.joints()];
    blob.pose(f as usize, &mut p).unwrap();
    p
}

fn exact() -> CompletionOptions {
    CompletionOptions {
        search: SearchMode::Exact,
        ..Default::default()
    }
}

/// Canonical joint positions from forward kinematics of one frame of source rotations.
/// `tr` is the frame's translations: the root's, then each animated joint's.
fn fk_canonical(
    blob: &Blob,
    rot: &RotationsView,
    q: &[[f32; 4]],
    tr: &[[f32; 3]],
) -> Vec<[f32; 3]> {
    let sk = rot.skeleton();
    let n = sk.joints();
    let parents: Vec<Option<usize>> = (0..n).map(|j| sk.parent(j)).collect();
    let local: Vec<Mat3> = q
        .iter()
        .map(|q| quat_to_mat([q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]))
        .collect();
    let trans: Vec<[f64; 3]> = (0..n)
        .map(|j| {
            let t = match (j, sk.animated_slot(j)) {
                (0, _) => tr[0],
                (_, Some(k)) => tr[1 + k],
                _ => sk.offset(j).unwrap(),
            };
            [t[0] as f64, t[1] as f64, t[2] as f64]
        })
        .collect();
    let (mut globals, mut pos) = (Vec::new(), Vec::new());
    fk_frame(&parents, &local, &trans, &mut globals, &mut pos);
    (0..blob.joints())
        .map(|c| {
            let (a, b) = sk.canonical_source(c).unwrap();
            let (p, r) = (pos[a], pos[b]);
            [
                (p[0] + r[0]) / 2.0,
                (p[1] + r[1]) / 2.0,
                (p[2] + r[2]) / 2.0,
            ]
        })
        .collect()
}

/// Checks the line layout Blender's BVH importer (`io_anim_bvh`, `read_bvh`) relies on: it
/// reads line by line, expecting `ROOT`/`JOINT name` followed by a `{` line, an `OFFSET x y z`
/// line and a `CHANNELS n ...` line; `End Site`, `{`, `OFFSET`, `}`; then `MOTION`, a
/// two-word `Frames: n`, a three-word `Frame Time: dt`, and one line per frame with every
/// channel's value. Returns (joints, channels, frames).
fn blender_layout(text: &str) -> (usize, usize, usize) {
    let l: Vec<Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(l[0], ["HIERARCHY"]);
    let (mut i, mut depth, mut joints, mut channels) = (1, 0, 0, 0);
    loop {
        let t = &l[i];
        if t[0] == "ROOT" || t[0] == "JOINT" {
            assert_eq!(t.len(), 2, "line {i}");
            assert_eq!(l[i + 1], ["{"]);
            assert!(l[i + 2][0] == "OFFSET" && l[i + 2].len() == 4);
            let c = &l[i + 3];
            assert!(c[0] == "CHANNELS" && c[1].parse::<usize>().unwrap() == c.len() - 2);
            channels += c.len() - 2;
            joints += 1;
            depth += 1;
            i += 4;
        } else if t[..] == ["End", "Site"] {
            assert!(l[i + 1] == ["{"] && l[i + 2][0] == "OFFSET" && l[i + 3] == ["}"]);
            i += 4;
        } else {
            assert_eq!(t[..], ["}"], "line {i}");
            depth -= 1;
            i += 1;
            if depth == 0 {
                break;
            }
        }
    }
    assert_eq!(l[i], ["MOTION"]);
    assert!(l[i + 1].len() == 2 && l[i + 1][0] == "Frames:");
    assert!(l[i + 2].len() == 3 && l[i + 2][..2] == ["Frame", "Time:"]);
    let frames: usize = l[i + 1][1].parse().unwrap();
    let rows = &l[i + 3..];
    assert_eq!(rows.len(), frames);
    for r in rows {
        assert_eq!(r.len(), channels);
        assert!(r.iter().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)));
    }
    (joints, channels, frames)
}

#[test]
fn bvh_round_trip_of_a_clip_followed_without_a_jump() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().expect("rotations section");
    let seq = seq_named(&blob, "131_01.bvh");
    let (a, b) = (seq.first_frame + 100, seq.first_frame + 190);
    let motions = query::complete(
        &blob,
        &pose(&blob, a),
        &pose(&blob, b),
        91,
        5,
        exact(),
        RestoreOptions::default(),
    )
    .unwrap();
    let m = motions
        .iter()
        .find(|m| m.plan.segments() == [Segment { first: a, last: b }])
        .expect("a result that plays frames 100..=190 of 131_01 with no jump");
    let text = write_bvh(
        &BvhSkeleton::from_blob(rot.skeleton()),
        blob.fps(),
        m.rotations.as_ref().unwrap(),
        m.translations.as_ref().unwrap(),
    );
    assert_eq!(blender_layout(&text), (31, 96, 91));
    let back = ingest::bvh::parse(Path::new("round_trip.bvh"), &text).expect("our parser reads it");
    let orig = ingest::load_file(
        &bundled().join("131_01.bvh"),
        &LoadOptions {
            fps: Some(30.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(back.skeleton.names, orig.skeleton.names);
    assert_eq!(back.skeleton.parents, orig.skeleton.parents);
    assert_eq!(
        back.bvh.as_ref().unwrap().channels,
        orig.bvh.as_ref().unwrap().channels
    );
    for (x, y) in back.skeleton.offsets.iter().zip(&orig.skeleton.offsets) {
        assert!(dist(*x, *y) < 1e-5);
    }
    assert_eq!(back.frames(), 91);
    let n = orig.skeleton.len();
    let (br, or) = (
        back.rotations.clone().unwrap(),
        orig.rotations.clone().unwrap(),
    );
    let (bt, ot) = (
        back.root_translation.clone().unwrap(),
        orig.root_translation.clone().unwrap(),
    );
    let (mut worst_angle, mut worst_root, mut worst_pos) = (0.0f64, 0.0f32, 0.0f32);
    for f in 0..91 {
        for j in 0..n {
            worst_angle = worst_angle.max(qangle(br[f * n + j], or[(100 + f) * n + j]));
        }
        worst_root = worst_root.max(dist(bt[f], ot[100 + f]));
        for j in 0..n {
            worst_pos = worst_pos.max(dist(back.frame(f)[j], orig.frame(100 + f)[j]));
        }
    }
    eprintln!(
        "round trip: worst joint angle {worst_angle:.3e} rad (bound {MAX_ANGLE_ERROR:.2e}), \
         root {worst_root:.2e} m, joint position {:.3} mm",
        worst_pos * 1e3
    );
    // The 48-bit bound, plus 2e-6 rad for f32 arithmetic and 6-decimal degrees in the text.
    assert!(
        worst_angle <= MAX_ANGLE_ERROR as f64 + 2e-6,
        "{worst_angle}"
    );
    assert!(worst_root < 1e-4, "{worst_root}");
    assert!(worst_pos < 1e-3, "{worst_pos}");
}

/// Completions between the three takes, with their results (most take jumps).
fn jumping_results(blob: &Blob, restore: RestoreOptions) -> Vec<query::Motion> {
    let s1 = seq_named(blob, "131_01.bvh");
    let s2 = seq_named(blob, "131_02.bvh");
    let s3 = seq_named(blob, "131_03.bvh");
    let pairs = [
        (s1.first_frame + 60, s3.first_frame + 200),
        (s3.first_frame + 40, s2.first_frame + 250),
        (s2.first_frame + 100, s1.first_frame + 200),
        (s1.first_frame + 150, s2.first_frame + 60),
    ];
    let mut out = Vec::new();
    for (a, b) in pairs {
        // The query poses are database frames, so their rotations are given too.
        let rot = blob.rotations().unwrap();
        let mut qa = vec![[0.0f32; 4]; rot.joints()];
        let mut qb = qa.clone();
        rot.frame(a as usize, &mut qa).unwrap();
        rot.frame(b as usize, &mut qb).unwrap();
        out.extend(
            query::complete_with(
                blob,
                &pose(blob, a),
                &pose(blob, b),
                121,
                5,
                exact(),
                restore,
                Some(&qa),
                Some(&qb),
            )
            .unwrap(),
        );
    }
    out
}

/// In the frames around every jump (from 3 before the junction to 3 past the 10-frame
/// blend), no joint turns faster than the 99.9th percentile of all joints' angular speeds
/// between consecutive database frames, nor, at the database's pace (the retiming's
/// speed-up divided out), faster than its own 99.9th percentile.
#[test]
fn angular_velocity_across_jumps_stays_within_the_data() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().unwrap();
    let n = rot.joints();
    let fps = blob.fps() as f64;
    // The data's per-joint angular speeds (rad/s) between consecutive frames of a take.
    let mut speeds: Vec<Vec<f64>> = vec![Vec::new(); n];
    for s in 0..blob.sequence_count() {
        let seq = blob.sequence(s).unwrap();
        for f in seq.first_frame..seq.first_frame + seq.frames - 1 {
            for (j, v) in speeds.iter_mut().enumerate() {
                let (p, q) = (rot.rotation(f as usize, j), rot.rotation(f as usize + 1, j));
                v.push(qangle(p.unwrap(), q.unwrap()) * fps);
            }
        }
    }
    let mut all: Vec<f64> = speeds.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let p999_all = all[(all.len() as f64 * 0.999) as usize];
    let p999: Vec<f64> = speeds
        .iter_mut()
        .map(|v| {
            v.sort_by(f64::total_cmp);
            v[((v.len() as f64 * 0.999) as usize).min(v.len() - 1)]
        })
        .collect();
    let results = jumping_results(&blob, RestoreOptions::default());
    let mut jumps = 0;
    let (mut worst_ratio, mut worst_joint_ratio, mut worst_paced) = (0.0f64, 0.0f64, 0.0f64);
    for m in &results {
        let q = m.rotations.as_ref().unwrap();
        let frames = q.len() / n;
        let natural = m.plan.frames() as f64;
        let step = (natural - 1.0) / (frames as f64 - 1.0);
        let mut k = 0u32;
        for seg in &m.plan.segments()[..m.plan.segments().len() - 1] {
            k += seg.len();
            jumps += 1;
            // Output frames from just before the junction to past the blend window.
            let o = (k as f64 / step) as usize;
            let lo = o.saturating_sub(3);
            let hi = (o + (12.0 / step) as usize + 3).min(frames - 1);
            for f in lo..hi {
                for j in 0..n {
                    let w = qangle(q[f * n + j], q[(f + 1) * n + j]) * fps;
                    worst_ratio = worst_ratio.max(w / p999_all);
                    worst_joint_ratio = worst_joint_ratio.max(w / p999[j].max(1e-6));
                    // At the database's own pace (retiming plays the clip `step` x faster).
                    worst_paced = worst_paced.max(w / step / p999[j].max(1e-6));
                }
            }
        }
    }
    eprintln!(
        "{} results, {jumps} jumps; peak angular speed across a jump: {:.2} x the data's \
         99.9th percentile over all joints ({p999_all:.2} rad/s), {:.2} x the same joint's \
         ({:.3} x at the database's pace, undoing the retiming)",
        results.len(),
        worst_ratio,
        worst_joint_ratio,
        worst_paced
    );
    assert!(jumps >= 5, "too few jumps to test: {jumps}");
    assert!(worst_ratio <= 1.0, "{worst_ratio}");
    // Per joint, retiming alone may play a clip up to 20% faster (speed_tolerance); at the
    // database's pace no joint passes its own 99.9th percentile.
    assert!(worst_joint_ratio <= 1.2, "{worst_joint_ratio}");
    assert!(worst_paced <= 1.0, "{worst_paced}");
}

/// Mean, 99th percentile and max of `d`.
fn stats(d: &mut [f32]) -> (f32, f32, f32) {
    d.sort_by(f32::total_cmp);
    let mean = d.iter().sum::<f32>() / d.len() as f32;
    (mean, d[(d.len() as f64 * 0.99) as usize], d[d.len() - 1])
}

/// FK of the returned rotations on the source skeleton, mapped to the canonical joints,
/// against the returned positions, over completions with and without jumps.
/// The rotations are not smoothed (a clip followed without a jump comes back as stored);
/// the positions are, by default (Gaussian, sigma 2 frames), which is most of the gap.
/// Tolerances: default options mean 15 mm, 99th percentile 80 mm, max 250 mm (the largest
/// gaps are in the last frames, where positions fade to the end pose linearly and the
/// rotations by slerp); with position smoothing off, mean 2 mm, 99th percentile 30 mm.
#[test]
fn forward_kinematics_of_the_rotations_matches_the_positions() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().unwrap();
    let n = rot.joints();
    let j = blob.joints();
    let unsmoothed = RestoreOptions {
        smooth_sigma: 0.0,
        ..Default::default()
    };
    for (label, options) in [
        ("default", RestoreOptions::default()),
        ("unsmoothed", unsmoothed),
    ] {
        let mut all = Vec::new();
        for m in jumping_results(&blob, options) {
            let q = m.rotations.as_ref().unwrap();
            let slots = rot.translation_slots();
            let tr = m.translations.as_ref().unwrap();
            let frames = tr.len() / slots;
            for f in 0..frames {
                let p = fk_canonical(
                    &blob,
                    rot,
                    &q[f * n..(f + 1) * n],
                    &tr[f * slots..(f + 1) * slots],
                );
                for c in 0..j {
                    all.push(dist(p[c], m.frames[f * j + c]));
                }
            }
        }
        let (mean, p99, max) = stats(&mut all);
        eprintln!(
            "FK vs positions ({label} restore) over {} joint-frames: mean {:.2} mm, \
             99th percentile {:.1} mm, max {:.1} mm",
            all.len(),
            mean * 1e3,
            p99 * 1e3,
            max * 1e3
        );
        if label == "default" {
            assert!(
                mean < 0.015 && p99 < 0.08 && max < 0.25,
                "{mean} {p99} {max}"
            );
        } else {
            assert!(mean < 0.002 && p99 < 0.03, "{mean} {p99}");
        }
    }
}

/// Bandai Namco takes (../shared/data, when present): the source root `joint_Root` is not
/// the canonical root, and `Hips` moves by position channels. Ten takes of one performer's
/// skeleton: the round trip of a clip and FK against the positions.
#[test]
fn bandai_namco_round_trip_and_fk() {
    let root = ["../../shared/data", "/work/shared/data"]
        .iter()
        .map(|p| {
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(p)
                .join("bandai-namco-research/dataset-1")
        })
        .find(|p| p.exists());
    let Some(dir) = root else {
        eprintln!("note: Bandai Namco data absent, skipping");
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".bvh.gz"))
        .collect();
    files.sort();
    let opts = LoadOptions::default();
    let first = ingest::load_file(&files[0], &opts).unwrap();
    let same: Vec<_> = files
        .iter()
        .filter(|p| {
            let m = ingest::load_file(p, &opts).unwrap();
            m.skeleton == first.skeleton
        })
        .take(10)
        .cloned()
        .collect();
    assert!(same.len() >= 3);
    let build = mograph::pipeline::BuildOptions {
        index: None,
        rotations: Some(true),
        ..Default::default()
    };
    let bytes = mograph::pipeline::build(&same, &build).unwrap().blob;
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().unwrap();
    assert!(
        rot.skeleton().animated_joints() >= 1,
        "Hips moves by position channels"
    );
    let seq = blob.sequence(0).unwrap();
    let (a, b) = (seq.first_frame + 10, seq.first_frame + 70);
    let motions = query::complete(
        &blob,
        &pose(&blob, a),
        &pose(&blob, b),
        61,
        3,
        exact(),
        RestoreOptions::default(),
    )
    .unwrap();
    let m = motions
        .iter()
        .find(|m| m.plan.segments() == [Segment { first: a, last: b }])
        .expect("the clip followed with no jump");
    let tr = m.translations.as_ref().unwrap();
    let q = m.rotations.as_ref().unwrap();
    let text = write_bvh(&BvhSkeleton::from_blob(rot.skeleton()), blob.fps(), q, tr);
    assert_eq!(blender_layout(&text), (22, 132, 61));
    let back = ingest::bvh::parse(Path::new("bn.bvh"), &text).unwrap();
    let orig = ingest::load_file(&same[0], &opts).unwrap();
    let n = orig.skeleton.len();
    let (mut worst_angle, mut worst_pos) = (0.0f64, 0.0f32);
    for f in 0..61 {
        for j in 0..n {
            let (x, y) = (
                back.rotations.as_ref().unwrap()[f * n + j],
                orig.rotations.as_ref().unwrap()[(10 + f) * n + j],
            );
            worst_angle = worst_angle.max(qangle(x, y));
            worst_pos = worst_pos.max(dist(back.frame(f)[j], orig.frame(10 + f)[j]));
        }
    }
    let slots = rot.translation_slots();
    let (n, j) = (rot.joints(), blob.joints());
    let mut d = Vec::new();
    for f in 0..61 {
        let p = fk_canonical(
            &blob,
            rot,
            &q[f * n..(f + 1) * n],
            &tr[f * slots..(f + 1) * slots],
        );
        for c in 0..j {
            d.push(dist(p[c], m.frames[f * j + c]));
        }
    }
    let (mean, _, max) = stats(&mut d);
    eprintln!(
        "Bandai Namco round trip: worst angle {worst_angle:.3e} rad, joint position {:.3} mm; \
         FK vs positions on the clip: mean {:.2} mm, max {:.1} mm",
        worst_pos * 1e3,
        mean * 1e3,
        max * 1e3
    );
    assert!(
        worst_angle <= MAX_ANGLE_ERROR as f64 + 2e-6,
        "{worst_angle}"
    );
    assert!(worst_pos < 1e-3, "{worst_pos}");
    assert!(mean < 0.015 && max < 0.1, "{mean} {max}");
}

/// Rotations are kept only on one shared skeleton: the bundled CMU folder mixes two
/// releases, so by default there are none (with the reason), and `--rotations` is an error.
#[test]
fn mixed_skeletons_have_no_rotations() {
    let mut opts = mograph::pipeline::BuildOptions {
        fps: Some(30.0),
        ..Default::default()
    };
    let db = mograph::pipeline::load(&[bundled()], &opts).unwrap();
    assert!(db.rotations.is_none());
    let why = db.rotations_note.unwrap();
    assert!(why.contains("different skeletons"), "{why}");
    opts.rotations = Some(true);
    let err = mograph::pipeline::load(&[bundled()], &opts)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.starts_with("--rotations: ") && err.contains("different skeletons"),
        "{err}"
    );
    opts.rotations = Some(false);
    let db = mograph::pipeline::load(&[bundled().join("131_01.bvh")], &opts).unwrap();
    assert!(db.rotations.is_none() && db.rotations_note.is_none());
}
