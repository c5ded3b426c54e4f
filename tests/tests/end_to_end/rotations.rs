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
use mograph_runtime::restore::{RestoreOptions, Transition};
use mograph_runtime::rotations::SourcePoseJob;
use mograph_runtime::search::{CompletionOptions, SearchMode, Segment};
use mograph_runtime::{Blob, Error};
use mograph_tests::{
    bundled, dist, graph_with_rotations, graph_with_rotations_and_net, knee_flips,
};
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
    fk_canonical_in(blob, rot, 0, q, tr)
}

/// [`fk_canonical`] on rest-offset set `set`.
fn fk_canonical_in(
    blob: &Blob,
    rot: &RotationsView,
    set: usize,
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
                _ => sk.offset_in(set, j).unwrap(),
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

/// The runtime's [`SourcePoseJob`] on one frame of rotations and translations.
fn source_pose(
    blob: &Blob,
    q: &[[f32; 4]],
    tr: &[[f32; 3]],
    offset_set: usize,
) -> Result<Vec<[f32; 3]>, Error> {
    let mut out = vec![[0.0f32; 3]; blob.joints()];
    SourcePoseJob {
        blob,
        rotations: q,
        translations: tr,
        offset_set,
        out: &mut out,
    }
    .run()?;
    Ok(out)
}

/// One stored frame's rotations and translations.
fn stored_frame(rot: &RotationsView, f: u32) -> (Vec<[f32; 4]>, Vec<[f32; 3]>) {
    let mut q = vec![[0.0f32; 4]; rot.joints()];
    rot.frame(f as usize, &mut q).unwrap();
    let tr = (0..rot.translation_slots())
        .map(|k| rot.translation(f as usize, k).unwrap())
        .collect();
    (q, tr)
}

/// An engine knows its character's pose as local rotations and a root translation. With
/// [`SourcePoseJob`] that pose is the query: a completion between two such poses, with the
/// same rotations as the rotation restore's start and end, starts on the character's
/// positions and rotations, and FK of its first restored frame gives the start pose back.
/// Bad inputs are errors naming what is wrong.
#[test]
fn a_played_pose_of_the_source_skeleton_is_a_query_pose() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().unwrap();
    let s1 = seq_named(&blob, "131_01.bvh");
    let s3 = seq_named(&blob, "131_03.bvh");
    let (a, b) = (s1.first_frame + 60, s3.first_frame + 200);
    let (qa, ta) = stored_frame(rot, a);
    let (qb, tb) = stored_frame(rot, b);
    // The character stands where the take stood, turned a quarter and moved 3 m: its
    // root's rotation and translation say so, as an engine's would.
    let turn = [0.5f32.sqrt(), 0.0, 0.5f32.sqrt(), 0.0];
    let mut qa = qa;
    qa[0] = mograph_runtime::rotations::quat::mul(turn, qa[0]);
    let mut ta = ta;
    ta[0] = mograph_runtime::rotations::quat::rotate(turn, ta[0]);
    ta[0][0] += 3.0;
    let start = source_pose(&blob, &qa, &ta, 0).unwrap();
    let end = source_pose(&blob, &qb, &tb, 0).unwrap();
    // The turned pose is the stored one turned and moved (to the blob's quantization).
    let stored = pose(&blob, a);
    let mut worst = 0.0f32;
    for (p, s) in start.iter().zip(&stored) {
        let mut t = mograph_runtime::rotations::quat::rotate(turn, *s);
        t[0] += 3.0;
        worst = worst.max(dist(*p, t));
    }
    assert!(worst < 2e-3, "turned pose off by {worst} m");

    let results = query::complete_with(
        &blob,
        &start,
        &end,
        91,
        3,
        exact(),
        RestoreOptions::default(),
        Some(&qa),
        Some(&qb),
    )
    .unwrap();
    assert!(!results.is_empty());
    let (n, slots, j) = (rot.joints(), rot.translation_slots(), blob.joints());
    for m in &results {
        let (q, tr) = (
            m.rotations.as_ref().unwrap(),
            m.translations.as_ref().unwrap(),
        );
        // The rotations start on the character's exactly (to float rounding).
        for (x, y) in q[..n].iter().zip(&qa) {
            assert!(
                qangle(*x, *y) < 1e-4,
                "start rotation off by {}",
                qangle(*x, *y)
            );
        }
        // Positions start on the start pose; FK of the first rotations gives it back.
        let first = source_pose(&blob, &q[..n], &tr[..slots], 0).unwrap();
        for c in 0..j {
            assert!(dist(m.frames[c], start[c]) < 1e-5);
            assert!(
                dist(first[c], start[c]) < 2e-3,
                "joint {c}: {}",
                dist(first[c], start[c])
            );
        }
    }

    // Bad inputs: each a clear error.
    let err =
        |q: &[[f32; 4]], tr: &[[f32; 3]], set: usize| source_pose(&blob, q, tr, set).unwrap_err();
    let mut nan = qa.clone();
    nan[3][1] = f32::NAN;
    let mut zero = qa.clone();
    zero[5] = [0.0; 4];
    let mut far = ta.clone();
    far[0][2] = 1e9;
    // A root on the bound itself is taken, but the body around it is not: the output is
    // always a pose the searches accept.
    let mut edge = ta.clone();
    edge[0][0] = 1e6;
    for (e, what) in [
        (err(&qa[1..], &ta, 0), "rotation count"),
        (err(&nan, &ta, 0), "not finite or zero"),
        (err(&zero, &ta, 0), "not finite or zero"),
        (err(&qa, &ta[..0], 0), "translation count"),
        (
            err(&qa, &far, 0),
            "translations must be finite and within 1e6 m",
        ),
        (
            err(&qa, &edge, 0),
            "coordinates must be finite and within 1e6 m",
        ),
        (err(&qa, &ta, rot.skeleton().offset_sets()), "offset_set"),
    ] {
        assert!(e.to_string().contains(what), "{e} (wanted: {what})");
    }
    let mut short = vec![[0.0f32; 3]; j - 1];
    let e = SourcePoseJob {
        blob: &blob,
        rotations: &qa,
        translations: &ta,
        offset_set: 0,
        out: &mut short,
    }
    .run()
    .unwrap_err();
    assert!(matches!(e, Error::OutputTooSmall { .. }), "{e}");
    // A blob without rotations says how to get them.
    let opts = mograph::pipeline::BuildOptions {
        fps: Some(30.0),
        index: None,
        rotations: Some(false),
        ..Default::default()
    };
    let plain = mograph::pipeline::build(&[bundled().join("131_01.bvh")], &opts).unwrap();
    let plain = Blob::open(&plain.blob).unwrap();
    let mut out = vec![[0.0f32; 3]; plain.joints()];
    let e = SourcePoseJob {
        blob: &plain,
        rotations: &qa,
        translations: &ta,
        offset_set: 0,
        out: &mut out,
    }
    .run()
    .unwrap_err();
    assert!(e.to_string().contains("--rotations"), "{e}");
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

/// The completion between frames 100 and 190 of 131_01 that plays them with no jump, and
/// the take as read from its file at the graph's rate, on the graph's floor.
fn clip_followed_without_a_jump(blob: &Blob) -> (query::Motion, ingest::Motion) {
    let seq = seq_named(blob, "131_01.bvh");
    let (a, b) = (seq.first_frame + 100, seq.first_frame + 190);
    let motions = query::complete(
        blob,
        &pose(blob, a),
        &pose(blob, b),
        91,
        5,
        exact(),
        RestoreOptions::default(),
    )
    .unwrap();
    let m = motions
        .into_iter()
        .find(|m| m.plan.segments() == [Segment { first: a, last: b }])
        .expect("a result that plays frames 100..=190 of 131_01 with no jump");
    let mut orig = ingest::load_file(
        &bundled().join("131_01.bvh"),
        &LoadOptions {
            fps: Some(30.0),
            ..Default::default()
        },
    )
    .unwrap();
    // The blob holds the take moved onto the common floor.
    ingest::floor::to_canonical_on_floor(&mut orig).unwrap();
    (m, orig)
}

#[test]
fn bvh_round_trip_of_a_clip_followed_without_a_jump() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().expect("rotations section");
    let (m, orig) = clip_followed_without_a_jump(&blob);
    let text = write_bvh(
        &BvhSkeleton::from_blob(rot.skeleton()),
        blob.fps(),
        m.rotations.as_ref().unwrap(),
        m.translations.as_ref().unwrap(),
    );
    assert_eq!(blender_layout(&text), (31, 96, 91));
    let back = ingest::bvh::parse(Path::new("round_trip.bvh"), &text).expect("our parser reads it");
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

/// `a * b` for quaternions `[w, x, y, z]`.
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// `v` turned by the unit quaternion `q` (`[w, x, y, z]`).
fn qrot(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = qmul(
        qmul(q, [0.0, v[0], v[1], v[2]]),
        [q[0], -q[1], -q[2], -q[3]],
    );
    [r[1], r[2], r[3]]
}

/// The `.glb` of that clip, read with the `gltf` crate (which checks the document) and
/// played by forward kinematics written here from the glTF spec (node TRS, quaternions
/// `[x, y, z, w]`, parents before children): every joint lands where the original take's
/// own BVH puts it.
#[test]
fn gltf_plays_a_clip_followed_without_a_jump_like_its_take() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().expect("rotations section");
    let (m, orig) = clip_followed_without_a_jump(&blob);
    let sk = BvhSkeleton::from_blob(rot.skeleton());
    let glb = mograph::gltf_out::write_glb(
        &sk,
        blob.fps(),
        "clip",
        m.rotations.as_ref().unwrap(),
        m.translations.as_ref().unwrap(),
    )
    .unwrap();
    // For the Khronos validator, which `scripts/browser-test` runs over this folder.
    let check = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/glb-check");
    std::fs::create_dir_all(&check).unwrap();
    std::fs::write(check.join("clip.glb"), &glb).unwrap();
    let doc = gltf::Gltf::from_slice(&glb).expect("a valid glTF");
    let bin = doc.blob.as_deref().expect("the GLB's binary chunk");
    let n = orig.skeleton.len();
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    assert_eq!(nodes.len(), n);
    // Names and hierarchy are the source's.
    let mut parent = vec![None; n];
    for node in &nodes {
        assert_eq!(
            node.name(),
            Some(orig.skeleton.names[node.index()].as_str())
        );
        for c in node.children() {
            parent[c.index()] = Some(node.index());
        }
    }
    assert_eq!(parent, orig.skeleton.parents);
    assert_eq!(doc.skins().next().unwrap().joints().count(), n);
    // Each node's local translation and rotation per frame, from the one animation.
    let frames = 91;
    let mut t: Vec<Vec<[f64; 3]>> = nodes
        .iter()
        .map(|node| {
            let (tr, _, _) = node.transform().decomposed();
            vec![tr.map(|v| v as f64); frames]
        })
        .collect();
    let mut q = vec![vec![[1.0, 0.0, 0.0, 0.0]; frames]; n];
    let anim = doc.animations().next().expect("an animation");
    for ch in anim.channels() {
        let j = ch.target().node().index();
        let reader = ch.reader(|_| Some(bin));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        assert_eq!(times.len(), frames);
        assert!((times[frames - 1] - 90.0 / blob.fps()).abs() < 1e-5);
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                for (f, v) in r.into_f32().enumerate() {
                    q[j][f] = [v[3] as f64, v[0] as f64, v[1] as f64, v[2] as f64];
                }
            }
            gltf::animation::util::ReadOutputs::Translations(r) => {
                for (f, v) in r.enumerate() {
                    t[j][f] = v.map(|x| x as f64);
                }
            }
            _ => panic!("only rotations and translations are animated"),
        }
    }
    let mut worst = 0.0f64;
    for f in 0..frames {
        let mut world_q = vec![[1.0, 0.0, 0.0, 0.0]; n];
        let mut world_p = vec![[0.0f64; 3]; n];
        for j in 0..n {
            (world_q[j], world_p[j]) = match parent[j] {
                None => (q[j][f], t[j][f]),
                Some(p) => {
                    let o = qrot(world_q[p], t[j][f]);
                    let wp = world_p[p];
                    (
                        qmul(world_q[p], q[j][f]),
                        [wp[0] + o[0], wp[1] + o[1], wp[2] + o[2]],
                    )
                }
            };
            let want = orig.frame(100 + f)[j];
            let d = (0..3)
                .map(|k| (world_p[j][k] - want[k] as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            worst = worst.max(d);
        }
    }
    eprintln!("glTF: worst joint position {:.3} mm", worst * 1e3);
    assert!(worst < 1e-3, "a joint {worst} m from the take's");
}

/// Completions between database frames `pairs` (start and end rotations given, as the
/// query poses are database frames), `frames` long, 5 results each.
fn results_between(
    blob: &Blob,
    pairs: &[(u32, u32)],
    frames: u32,
    restore: RestoreOptions,
) -> Vec<query::Motion> {
    let rot = blob.rotations().unwrap();
    let mut out = Vec::new();
    for &(a, b) in pairs {
        let mut qa = vec![[0.0f32; 4]; rot.joints()];
        let mut qb = qa.clone();
        rot.frame(a as usize, &mut qa).unwrap();
        rot.frame(b as usize, &mut qb).unwrap();
        out.extend(
            query::complete_with(
                blob,
                &pose(blob, a),
                &pose(blob, b),
                frames,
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
    let results = jumping_results(&blob, RestoreOptions::default());
    check_angular_velocity("CMU 131", &blob, &results, 5, Some(1.0));
}

/// Angular speed (rad/s) of source joint `j` in the database between the frame the path
/// plays at natural index `t` and the next frame of its take (0 at a take's end).
fn source_speed(blob: &Blob, plan: &mograph_runtime::search::PathPlan, t: f64, j: usize) -> f64 {
    let rot = blob.rotations().unwrap();
    let mut k = t as u32;
    for seg in plan.segments() {
        if k < seg.len() {
            let f = seg.first + k;
            let seq = blob.sequence_of_frame(f).unwrap();
            if f + 1 >= seq.first_frame + seq.frames {
                return 0.0;
            }
            let (a, b) = (rot.rotation(f as usize, j), rot.rotation(f as usize + 1, j));
            return qangle(a.unwrap(), b.unwrap()) * blob.fps() as f64;
        }
        k -= seg.len();
    }
    0.0
}

/// The angular-velocity bound of [`angular_velocity_across_jumps_stays_within_the_data`]
/// over `results` (at least `min_jumps` jumps). Where the database clip itself turns a
/// joint faster than the percentile (a fast dance move just after a junction), the bound
/// is that clip's own speed at the retimed pace: the jump may not add speed on top of it.
/// `paced_tolerance`, when given, bounds the per-joint ratio at the database's pace
/// (the pooled bound, the issue's, always applies).
fn check_angular_velocity(
    label: &str,
    blob: &Blob,
    results: &[query::Motion],
    min_jumps: usize,
    paced_tolerance: Option<f64>,
) {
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
    let mut jumps = 0;
    let (mut worst_ratio, mut worst_joint_ratio, mut worst_paced) = (0.0f64, 0.0f64, 0.0f64);
    let mut worst_paced_joint = 0;
    for m in results {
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
                    let own = source_speed(blob, &m.plan, f as f64 * step, j) * step;
                    // A joint the data never turns (Bandai Namco's `joint_Root`) only has
                    // the pooled bound.
                    let pj = if p999[j] < 1e-3 { p999_all } else { p999[j] };
                    worst_ratio = worst_ratio.max(w / p999_all.max(own));
                    worst_joint_ratio = worst_joint_ratio.max(w / pj.max(own));
                    // At the database's own pace (retiming plays the clip `step` x faster).
                    let paced = w / step / pj.max(own / step);
                    if paced > worst_paced {
                        worst_paced_joint = j;
                    }
                    worst_paced = worst_paced.max(paced);
                }
            }
        }
    }
    eprintln!(
        "{label}: {} results, {jumps} jumps; peak angular speed across a jump: {:.2} x the \
         data's 99.9th percentile over all joints ({p999_all:.2} rad/s), {:.2} x the same \
         joint's ({:.3} x at the database's pace, undoing the retiming; joint {})",
        results.len(),
        worst_ratio,
        worst_joint_ratio,
        worst_paced,
        rot.skeleton().name(worst_paced_joint).unwrap_or("?")
    );
    assert!(jumps >= min_jumps, "too few jumps to test: {jumps}");
    assert!(worst_ratio <= 1.0, "{worst_ratio}");
    // Per joint (when asked), retiming alone may play a clip up to 20% faster
    // (speed_tolerance); at the database's pace no joint passes its own 99.9th percentile.
    if let Some(tol) = paced_tolerance {
        assert!(worst_joint_ratio <= 1.2 * tol, "{worst_joint_ratio}");
        assert!(worst_paced <= tol, "{worst_paced}");
    }
}

/// Mean, 99th percentile and max of `d`.
fn stats(d: &mut [f32]) -> (f32, f32, f32) {
    d.sort_by(f32::total_cmp);
    let mean = d.iter().sum::<f32>() / d.len() as f32;
    (mean, d[(d.len() as f64 * 0.99) as usize], d[d.len() - 1])
}

/// FK of the returned rotations on the source skeleton, mapped to the canonical joints,
/// against the returned positions, over completions with and without jumps, per blob and
/// restore options; returns (mean, 99th percentile, max) in metres.
fn fk_gap(blob: &Blob, options: RestoreOptions, label: &str) -> (f32, f32, f32) {
    let rot = blob.rotations().unwrap();
    let n = rot.joints();
    let j = blob.joints();
    let mut all = Vec::new();
    for m in jumping_results(blob, options) {
        let q = m.rotations.as_ref().unwrap();
        let slots = rot.translation_slots();
        let tr = m.translations.as_ref().unwrap();
        let frames = tr.len() / slots;
        for f in 0..frames {
            let p = fk_canonical(
                blob,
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
        "FK vs positions ({label}) over {} joint-frames: mean {:.2} mm, \
         99th percentile {:.1} mm, max {:.1} mm",
        all.len(),
        mean * 1e3,
        p99 * 1e3,
        max * 1e3
    );
    (mean, p99, max)
}

/// The rotations are not smoothed (a clip followed without a jump comes back as stored);
/// the positions are, by default (Gaussian, sigma 2 frames), which is most of the gap.
/// The rotations are not foot-locked either, so these compare with the positions' foot
/// locking off. Tolerances: mean 15 mm, 99th percentile 80 mm, max 250 mm (the largest
/// gaps are in the last frames, where positions fade to the end pose linearly and the
/// rotations by slerp); with position smoothing off, mean 2 mm, 99th percentile 30 mm.
/// With foot locking on (the default) the legs differ by the lock's correction as well:
/// mean 14 mm, 99th percentile 131 mm, max 277 mm here (rotations locked too,
/// [`locked_rotations_plant_the_feet`]: mean 11 mm, 99th percentile 100 mm, max 270 mm).
#[test]
fn forward_kinematics_of_the_rotations_matches_the_positions() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let unlocked = RestoreOptions {
        foot_lock: false,
        ..Default::default()
    };
    let unsmoothed = RestoreOptions {
        smooth_sigma: 0.0,
        ..unlocked
    };
    let (mean, p99, max) = fk_gap(&blob, unlocked, "default restore, no foot lock");
    assert!(
        mean < 0.015 && p99 < 0.08 && max < 0.25,
        "{mean} {p99} {max}"
    );
    let (mean, p99, _) = fk_gap(&blob, unsmoothed, "unsmoothed restore, no foot lock");
    assert!(mean < 0.002 && p99 < 0.03, "{mean} {p99}");
    let (mean, p99, max) = fk_gap(&blob, RestoreOptions::default(), "default restore");
    assert!(mean < 0.02 && p99 < 0.2 && max < 0.35, "{mean} {p99} {max}");
}

/// Foot skating of the eval (mean horizontal ankle speed, m/s, over the frames whose ankle
/// is within 2.5 cm of the leg's rest height) of FK of the returned rotations and of the
/// returned positions, over the completions of [`jumping_results`].
fn skating(blob: &Blob, options: RestoreOptions) -> (f64, f64) {
    let rot = blob.rotations().unwrap();
    let (n, j, slots) = (rot.joints(), blob.joints(), rot.translation_slots());
    let fps = blob.fps() as f64;
    let (mut fk_sum, mut pos_sum, mut fk_low, mut pos_low) = (0.0, 0.0, 0usize, 0usize);
    for m in jumping_results(blob, options) {
        let q = m.rotations.as_ref().unwrap();
        let tr = m.translations.as_ref().unwrap();
        let frames = tr.len() / slots;
        let set = blob.rest_offset_set(m.plan.segments()[0].first).unwrap();
        let fk: Vec<Vec<[f32; 3]>> = (0..frames)
            .map(|f| {
                let (r, t) = (&q[f * n..(f + 1) * n], &tr[f * slots..(f + 1) * slots]);
                fk_canonical_in(blob, rot, set, r, t)
            })
            .collect();
        for leg in blob.legs().iter() {
            let a = leg.ankle as usize;
            for f in 1..frames {
                let speed = |p: [f32; 3], o: [f32; 3]| {
                    ((p[0] - o[0]) as f64).hypot((p[2] - o[2]) as f64) * fps
                };
                let (p, o) = (fk[f][a], fk[f - 1][a]);
                if p[1] - leg.rest_height < 0.025 {
                    fk_sum += speed(p, o);
                    fk_low += 1;
                }
                let (p, o) = (m.frames[f * j + a], m.frames[(f - 1) * j + a]);
                if p[1] - leg.rest_height < 0.025 {
                    pos_sum += speed(p, o);
                    pos_low += 1;
                }
            }
        }
    }
    assert!(
        fk_low > 100 && pos_low > 100,
        "too few low frames: {fk_low} {pos_low}"
    );
    (fk_sum / fk_low as f64, pos_sum / pos_low as f64)
}

/// With `foot_lock_rotations` the rotations plant the feet as the positions do: FK of the
/// rotations skates far less than without it, about as little as the locked positions,
/// and lies closer to the locked positions; across the jumps the angular-speed bounds of
/// [`angular_velocity_across_jumps_stays_within_the_data`] hold here with 10% more room
/// per joint, as on CMU subjects 2 and 5 (the IK turns a knee 1.06 times faster than that
/// knee's 99.9th percentile at the database's pace; 2.3 times before the IK kept the bend
/// of a straightened knee, and 1.09 before its turn was limited to `KNEE_RATE`). The
/// default bound (1.0, unlocked) is not met, so the lock stays opt-in.
#[test]
fn locked_rotations_plant_the_feet() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    assert!(!blob.legs().is_empty());
    let positions_only = RestoreOptions::default();
    assert!(positions_only.foot_lock && !positions_only.foot_lock_rotations);
    let locked = RestoreOptions {
        foot_lock_rotations: true,
        ..Default::default()
    };
    let (fk_off, pos_off) = skating(&blob, positions_only);
    let (fk_on, pos_on) = skating(&blob, locked);
    eprintln!(
        "foot skating, m/s: rotations (FK) {fk_off:.4} unlocked, {fk_on:.4} locked; \
         positions {pos_off:.4} unlocked, {pos_on:.4} locked"
    );
    assert!(fk_on < 0.5 * fk_off, "{fk_on} {fk_off}");
    assert!(fk_on < 1.5 * pos_on + 0.005, "{fk_on} {pos_on}");
    assert_eq!(
        pos_on, pos_off,
        "the positions do not depend on the rotations' lock"
    );
    let (mean_off, p99_off, _) = fk_gap(&blob, positions_only, "rotations not locked");
    let (mean_on, p99_on, max_on) = fk_gap(&blob, locked, "rotations locked");
    assert!(mean_on < mean_off && p99_on < p99_off, "{mean_on} {p99_on}");
    assert!(max_on < 0.35, "{max_on}");
    let results = jumping_results(&blob, locked);
    check_angular_velocity("CMU 131, rotations locked", &blob, &results, 5, Some(1.1));
}

/// The positions' foot lock pulls knees that the completions have straight into a bend;
/// each must fold the way its leg folds around it, never backwards for a frame (the IK
/// once took its fallback side there: one flip in 4,800 leg-frames of these completions).
#[test]
fn the_positions_lock_never_folds_a_knee_backwards() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let j = blob.joints();
    let legs: Vec<(usize, usize, usize)> = blob
        .legs()
        .iter()
        .map(|l| (l.hip as usize, l.knee as usize, l.ankle as usize))
        .collect();
    let count = |options: RestoreOptions| -> (usize, usize) {
        let results = jumping_results(&blob, options);
        let leg_frames = results.iter().map(|m| m.frames.len() / j).sum::<usize>() * legs.len();
        (
            results
                .iter()
                .map(|m| knee_flips(&m.frames, j, &legs))
                .sum(),
            leg_frames,
        )
    };
    let (locked, leg_frames) = count(RestoreOptions::default());
    let (unlocked, _) = count(RestoreOptions {
        foot_lock: false,
        ..Default::default()
    });
    eprintln!("knee flips in {leg_frames} leg-frames: {locked} locked, {unlocked} unlocked");
    assert!(leg_frames > 4000);
    assert!(locked <= unlocked, "{locked} vs {unlocked}");
}

/// The same on a blob with a transition network: both restores place every segment by
/// one walk, so the root goes where the positions go; inside the network's gaps the
/// positions are the network's and the rotations a blend, so the gap there is the
/// network's correction. Tolerances: mean 20 mm, 99th percentile 120 mm, max 300 mm
/// (positions without foot locking, which the rotations do not have).
#[test]
fn forward_kinematics_matches_the_positions_where_the_network_bridges() {
    let bytes = graph_with_rotations_and_net();
    let blob = Blob::open(&bytes).unwrap();
    assert!(blob.transition_net().is_some());
    // The network does bridge some of these jumps: the positions differ from the blend's.
    let blend = RestoreOptions {
        transition: Transition::Blend,
        ..Default::default()
    };
    let by_net = jumping_results(&blob, RestoreOptions::default());
    let by_blend = jumping_results(&blob, blend);
    assert_eq!(by_net.len(), by_blend.len());
    let moved = by_net
        .iter()
        .zip(&by_blend)
        .filter(|(a, b)| a.frames != b.frames)
        .count();
    assert!(moved > 0, "no result was bridged by the network");
    let unlocked = RestoreOptions {
        foot_lock: false,
        ..Default::default()
    };
    let (mean, p99, max) = fk_gap(&blob, unlocked, "network transitions, no foot lock");
    assert!(
        mean < 0.020 && p99 < 0.12 && max < 0.30,
        "{mean} {p99} {max}"
    );
}

/// Bandai Namco dataset-1 (../shared/data), when present.
fn bandai_dir() -> Option<std::path::PathBuf> {
    ["../../shared/data", "/work/shared/data"]
        .iter()
        .map(|p| {
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(p)
                .join("bandai-namco-research/dataset-1")
        })
        .find(|p| p.exists())
}

/// The `.bvh.gz` files in `dir`, sorted.
fn bvh_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".bvh.gz"))
        .collect();
    files.sort();
    files
}

/// Bandai Namco takes (../shared/data, when present): the source root `joint_Root` is not
/// the canonical root, and `Hips` moves by position channels. Ten takes of one performer's
/// skeleton: the round trip of a clip and FK against the positions.
#[test]
fn bandai_namco_round_trip_and_fk() {
    let Some(dir) = bandai_dir() else {
        eprintln!("note: Bandai Namco data absent, skipping");
        return;
    };
    let files = bvh_files(&dir);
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
    let mut orig = ingest::load_file(&same[0], &opts).unwrap();
    ingest::floor::to_canonical_on_floor(&mut orig).unwrap();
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

/// The bundled CMU folder mixes cgspeed's two releases of one skeleton: the same parents
/// and channels, but other joint names and another rest pose (T-pose against arms down).
/// Subject 131's takes are re-expressed on the first take's rest pose: every take's stored
/// rotations, played on its own stored bones, still give its positions; its bones point the
/// first take's way; and completions between the releases blend without a swing (angular
/// velocity within the data's) and play as BVH.
#[test]
fn two_releases_of_one_skeleton_are_retargeted_onto_one_rest_pose() {
    let opts = mograph::pipeline::BuildOptions {
        fps: Some(30.0),
        index: None,
        ..Default::default()
    };
    let bytes = mograph::pipeline::build(&[bundled()], &opts).unwrap().blob;
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob
        .rotations()
        .expect("one skeleton in two exports: retargeted");
    let sk = rot.skeleton();
    let n = sk.joints();
    assert_eq!(n, 31);
    // The first take's (02_01, MotionBuilder release) names.
    assert_eq!(sk.name(2), Some("LeftUpLeg"));
    let s2 = seq_named(&blob, "02_01.bvh");
    let s131 = seq_named(&blob, "131_01.bvh");
    let set2 = sk.take_offset_set(s2.index as usize).unwrap();
    let set131 = sk.take_offset_set(s131.index as usize).unwrap();
    assert_ne!(set2, set131);
    // Bones point the same way in both sets (the arms differ by 90 degrees in the files).
    let mut worst_dir = 0.0f64;
    for j in 1..n {
        let (a, b) = (
            sk.offset_in(set2, j).unwrap(),
            sk.offset_in(set131, j).unwrap(),
        );
        let (na, nb) = (dist(a, [0.0; 3]), dist(b, [0.0; 3]));
        if na > 0.01 && nb > 0.01 {
            let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb);
            worst_dir = worst_dir.max((c.clamp(-1.0, 1.0) as f64).acos().to_degrees());
        }
    }
    // Every take: FK of its stored rotations on its own set gives its stored positions.
    let (mut worst, mut worst_job) = (0.0f32, 0.0f32);
    for t in 0..blob.sequence_count() {
        let s = blob.sequence(t).unwrap();
        let set = sk.take_offset_set(t).unwrap();
        let slots = rot.translation_slots();
        for f in (s.first_frame..s.first_frame + s.frames).step_by(7) {
            let mut q = vec![[0.0f32; 4]; n];
            rot.frame(f as usize, &mut q).unwrap();
            let tr: Vec<[f32; 3]> = (0..slots)
                .map(|k| rot.translation(f as usize, k).unwrap())
                .collect();
            let p = fk_canonical_in(&blob, rot, set, &q, &tr);
            for (a, b) in p.iter().zip(pose(&blob, f)) {
                worst = worst.max(dist(*a, b));
            }
            // The runtime's own FK (what an engine calls with its character's pose) agrees
            // with the f64 reference on every set.
            for (a, b) in p.iter().zip(source_pose(&blob, &q, &tr, set).unwrap()) {
                worst_job = worst_job.max(dist(*a, b));
            }
        }
    }
    eprintln!(
        "retargeted CMU: {} offset sets, worst bone direction between the releases' sets \
         {worst_dir:.1} deg, worst FK vs stored positions {:.3} mm, SourcePoseJob vs f64 FK \
         {:.4} mm",
        sk.offset_sets(),
        worst * 1e3,
        worst_job * 1e3
    );
    assert!(worst_dir < 30.0, "{worst_dir}");
    assert!(worst < 2e-3, "{worst}");
    assert!(worst_job < 1e-4, "{worst_job}");
    // Completions from one release to the other.
    let s5 = seq_named(&blob, "05_06.bvh");
    let s3 = seq_named(&blob, "131_03.bvh");
    let pairs = [
        (s2.first_frame + 20, s131.first_frame + 150),
        (s131.first_frame + 30, s5.first_frame + 60),
        (s5.first_frame + 50, s3.first_frame + 100),
        (s3.first_frame + 120, s2.first_frame + 30),
    ];
    let results = results_between(&blob, &pairs, 121, RestoreOptions::default());
    let release = |f: u32| take_of(&blob, f).to_string_lossy().contains("131_");
    let across: Vec<&query::Motion> = results
        .iter()
        .filter(|m| {
            let segs = m.plan.segments();
            release(segs[0].first) != release(segs[segs.len() - 1].last)
        })
        .collect();
    assert!(across.len() >= 4, "{} results cross releases", across.len());
    // Starting on the first release, the BVH has that file's names and bones.
    for m in across
        .iter()
        .filter(|m| !release(m.plan.segments()[0].first))
    {
        let src = take_of(&blob, m.plan.segments()[0].first);
        bvh_reads_back(&blob, m, &src);
    }
    check_angular_velocity("CMU two releases", &blob, &results, 4, None);
}

/// Rotations need one hierarchy: `data` holds the CMU BVH takes and the CMU exp-map takes,
/// whose skeletons differ (31 against 38 joints), so by default there are none (with the
/// reason), and `--rotations` is an error.
#[test]
fn different_hierarchies_have_no_rotations() {
    let data = bundled().join("..");
    let mut opts = mograph::pipeline::BuildOptions {
        fps: Some(30.0),
        ..Default::default()
    };
    let db = mograph::pipeline::load(std::slice::from_ref(&data), &opts).unwrap();
    assert!(db.rotations.is_none());
    let why = db.rotations_note.unwrap();
    assert!(why.contains("different hierarchies"), "{why}");
    opts.rotations = Some(true);
    let err = mograph::pipeline::load(&[data], &opts)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.starts_with("--rotations: ") && err.contains("different hierarchies"),
        "{err}"
    );
    opts.rotations = Some(false);
    let db = mograph::pipeline::load(&[bundled().join("131_01.bvh")], &opts).unwrap();
    assert!(db.rotations.is_none() && db.rotations_note.is_none());
}

/// Writes result `m` as BVH on its first segment's take's skeleton, reads it back with the
/// project's parser and checks it is that skeleton playing the result's rotations and
/// root translation. Returns the BVH skeleton used.
fn bvh_reads_back(blob: &Blob, m: &query::Motion, source_of_first: &Path) -> BvhSkeleton {
    let rot = blob.rotations().unwrap();
    let first = m.plan.segments()[0].first;
    let sk = BvhSkeleton::for_frame(blob, first).unwrap();
    let q = m.rotations.as_ref().unwrap();
    let tr = m.translations.as_ref().unwrap();
    let text = write_bvh(&sk, blob.fps(), q, tr);
    let (n, slots) = (rot.joints(), rot.translation_slots());
    let frames = tr.len() / slots;
    assert_eq!(blender_layout(&text).0, n);
    assert_eq!(blender_layout(&text).2, frames);
    let back = ingest::bvh::parse(Path::new("mixed.bvh"), &text).expect("our parser reads it");
    let orig = ingest::load_file(source_of_first, &LoadOptions::default()).unwrap();
    assert_eq!(back.skeleton.names, orig.skeleton.names);
    assert_eq!(back.skeleton.parents, orig.skeleton.parents);
    // The first segment's performer's bones.
    for (x, y) in back.skeleton.offsets.iter().zip(&orig.skeleton.offsets) {
        assert!(dist(*x, *y) < 1e-4, "{x:?} {y:?}");
    }
    assert_eq!(back.frames(), frames);
    let (br, bt) = (
        back.rotations.as_ref().unwrap(),
        back.root_translation.as_ref().unwrap(),
    );
    let (mut worst_angle, mut worst_root) = (0.0f64, 0.0f32);
    for f in 0..frames {
        for j in 0..n {
            worst_angle = worst_angle.max(qangle(br[f * n + j], q[f * n + j]));
        }
        worst_root = worst_root.max(dist(bt[f], tr[f * slots]));
    }
    // Euler angles printed to 6 decimals of a degree, f32 arithmetic.
    assert!(worst_angle < 2e-5, "{worst_angle}");
    assert!(worst_root < 1e-4, "{worst_root}");
    sk
}

/// The source file of a take name (names drop a `.gz` suffix).
fn source_file(name: &str) -> std::path::PathBuf {
    let p = std::path::PathBuf::from(name);
    if p.exists() {
        p
    } else {
        std::path::PathBuf::from(format!("{name}.gz"))
    }
}

/// The source file of the take of `blob` a frame belongs to.
fn take_of(blob: &Blob, f: u32) -> std::path::PathBuf {
    let s = blob.sequence_of_frame(f).unwrap();
    source_file(blob.sequence_name(s.index as usize).unwrap())
}

/// The bundled CMU takes of two subjects on one release's skeleton (subject 2 walking,
/// subject 5 dancing): completions from one subject to the other carry rotations across
/// the jumps, write BVH that the project's parser reads back, and keep the angular
/// velocity within the data's.
#[test]
fn cmu_mixed_subjects_bvh_and_angular_velocity() {
    let inputs = [bundled().join("02_01.bvh"), bundled().join("05_06.bvh")];
    let opts = mograph::pipeline::BuildOptions {
        fps: Some(30.0),
        index: None,
        ..Default::default()
    };
    let bytes = mograph::pipeline::build(&inputs, &opts).unwrap().blob;
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().expect("on by default: one hierarchy");
    assert_eq!(rot.joints(), 31);
    // cgspeed's MotionBuilder-friendly release puts both subjects on the same bones.
    assert_eq!(rot.skeleton().offset_sets(), 1);
    let s2 = seq_named(&blob, "02_01.bvh");
    let s5 = seq_named(&blob, "05_06.bvh");
    let pairs = [
        (s2.first_frame + 20, s5.first_frame + 150),
        (s5.first_frame + 30, s2.first_frame + 60),
        (s2.first_frame + 50, s5.first_frame + 60),
        (s5.first_frame + 120, s2.first_frame + 30),
    ];
    let opts = if std::env::var("KDIAG").is_ok() {
        RestoreOptions {
            foot_lock_rotations: true,
            ..Default::default()
        }
    } else {
        RestoreOptions::default()
    };
    let results = results_between(&blob, &pairs, 121, opts);
    let across: Vec<&query::Motion> = results
        .iter()
        .filter(|m| {
            let segs = m.plan.segments();
            take_of(&blob, segs[0].first) != take_of(&blob, segs[segs.len() - 1].last)
        })
        .collect();
    assert!(across.len() >= 4, "{} results cross subjects", across.len());
    for m in &across {
        let src = take_of(&blob, m.plan.segments()[0].first);
        bvh_reads_back(&blob, m, &src);
    }
    // Per joint: 1.078 x on `Neck1` at the database's pace (one junction; the residual
    // fading over 10 frames adds to a joint that turns slowly in the data).
    check_angular_velocity("CMU subjects 2 and 5", &blob, &results, 4, Some(1.1));
    // With the rotations' foot lock too: its IK turns no knee faster than the clip does
    // plus `KNEE_RATE` (1 rad/s). Without that limit `RightLeg` reached 2.3 times its own
    // 99.9th percentile here (a touch-down whose lock the leg could only just reach).
    let locked = RestoreOptions {
        foot_lock_rotations: true,
        ..Default::default()
    };
    let results = results_between(&blob, &pairs, 121, locked);
    check_angular_velocity(
        "CMU subjects 2 and 5, rotations locked",
        &blob,
        &results,
        4,
        Some(1.1),
    );
}

/// Bandai Namco (../shared/data, when present): takes of several performers on one
/// hierarchy. Each performer's rest offsets are stored once, and a completion from one
/// performer's take to another's is drawn on the first performer's bones.
#[test]
fn bandai_namco_performers_keep_their_rest_offsets() {
    let Some(dir) = bandai_dir() else {
        eprintln!("note: Bandai Namco data absent, skipping");
        return;
    };
    let files = bvh_files(&dir);
    let opts = LoadOptions::default();
    // Four takes from each of the first three skeletons met, in file order.
    let mut skeletons: Vec<Vec<[f32; 3]>> = Vec::new();
    let mut count = Vec::new();
    let mut picked = Vec::new();
    for p in &files {
        let m = ingest::load_file(p, &opts).unwrap();
        let k = match skeletons.iter().position(|o| *o == m.skeleton.offsets) {
            Some(k) => k,
            None if skeletons.len() < 3 => {
                skeletons.push(m.skeleton.offsets.clone());
                count.push(0);
                skeletons.len() - 1
            }
            None => continue,
        };
        if count[k] < 4 {
            count[k] += 1;
            picked.push(p.clone());
        }
    }
    assert!(skeletons.len() >= 2, "one performer only");
    let build = mograph::pipeline::BuildOptions {
        index: None,
        ..Default::default()
    };
    let bytes = mograph::pipeline::build(&picked, &build).unwrap().blob;
    let blob = Blob::open(&bytes).unwrap();
    let rot = blob.rotations().expect("on by default: one hierarchy");
    let sk = rot.skeleton();
    assert_eq!(sk.offset_sets(), skeletons.len());
    // Every take names the set of its own file's offsets.
    for t in 0..blob.sequence_count() {
        let name = blob.sequence_name(t).unwrap();
        let m = ingest::load_file(&source_file(name), &opts).unwrap();
        let set = sk.take_offset_set(t).unwrap();
        for (j, o) in m.skeleton.offsets.iter().enumerate() {
            assert!(dist(*o, sk.offset_in(set, j).unwrap()) < 1e-4);
        }
    }
    // Completions from a take of one performer to a take of another.
    let seq = |t: usize| blob.sequence(t).unwrap();
    let other = (0..blob.sequence_count())
        .find(|&t| sk.take_offset_set(t) != sk.take_offset_set(0))
        .unwrap();
    let (a, b) = (seq(0), seq(other));
    let pairs = [
        (a.first_frame + 10, b.first_frame + b.frames / 2),
        (b.first_frame + 5, a.first_frame + a.frames / 2),
    ];
    let results = results_between(&blob, &pairs, 91, RestoreOptions::default());
    let mut crossed = 0;
    for m in &results {
        let segs = m.plan.segments();
        let (f, l) = (segs[0].first, segs[segs.len() - 1].last);
        if blob.rest_offset_set(f) == blob.rest_offset_set(l) {
            continue;
        }
        crossed += 1;
        let used = bvh_reads_back(&blob, m, &take_of(&blob, f));
        let set = blob.rest_offset_set(f).unwrap();
        assert_eq!(used, BvhSkeleton::with_offset_set(sk, set));
        assert_ne!(
            used.offsets,
            BvhSkeleton::for_frame(&blob, l).unwrap().offsets
        );
    }
    eprintln!(
        "Bandai Namco: {} takes, {} rest-offset sets, {crossed} of {} results cross performers",
        blob.sequence_count(),
        sk.offset_sets(),
        results.len()
    );
    assert!(crossed >= 2, "{crossed}");
    check_angular_velocity("Bandai Namco performers", &blob, &results, 2, None);
}

/// With the end pose met where it stands (`place_end`), both restores bend the motion onto
/// it, each on its own representation (the positions' canonical root, the rotations' root
/// translation and rotation): FK of the rotations still tracks the positions, and the
/// rotations' root ends on the end pose's.
#[test]
fn forward_kinematics_matches_the_positions_with_the_end_placed() {
    let bytes = graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let placed = RestoreOptions {
        foot_lock: false,
        place_end: true,
        ..Default::default()
    };
    let (mean, p99, max) = fk_gap(&blob, placed, "end placed, no foot lock");
    assert!(mean < 0.02 && p99 < 0.1 && max < 0.3, "{mean} {p99} {max}");
    let rot = blob.rotations().unwrap();
    let slots = rot.translation_slots();
    let s3 = seq_named(&blob, "131_03.bvh");
    let s1 = seq_named(&blob, "131_01.bvh");
    let (a, b) = (s1.first_frame + 60, s3.first_frame + 200);
    let end = pose(&blob, b);
    for m in results_between(&blob, &[(a, b)], 121, placed) {
        let j = blob.joints();
        let last = &m.frames[120 * j..121 * j];
        for (p, e) in last.iter().zip(&end) {
            assert!(dist(*p, *e) < 1e-4, "positions end {p:?}, not {e:?}");
        }
        let tr = m.translations.as_ref().unwrap();
        let root = tr[120 * slots];
        assert!(
            dist(root, end[0]) < 1e-3,
            "rotations' root ends {root:?}, not {:?}",
            end[0]
        );
    }
}
