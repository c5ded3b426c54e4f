//! The transition network inside restore, on real data: it bridges each jump with the
//! network's clip and leaves the rest of the path alone; `Transition::Blend` stays the
//! baseline; a blob without a network refuses `Transition::Network`.

use mograph_runtime::restore::{RestoreJob, RestoreOptions, Transition};
use mograph_runtime::search::PathPlan;
use mograph_runtime::{Arena, Blob, Error};
use mograph_tests::*;

/// The exact-search completions the tests restore (see [`exact_completions`]).
fn plans(blob: &Blob, start: &[[f32; 3]], end: &[[f32; 3]], frames: u32) -> Vec<PathPlan> {
    exact_completions(blob, start, end, frames, 8)
}

fn restore(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: usize,
    options: RestoreOptions,
) -> Result<Vec<[f32; 3]>, Error> {
    let j = blob.joints();
    let mut out = vec![[0.0f32; 3]; frames * j];
    let mut buf = vec![0u8; RestoreJob::arena_bytes(blob, plan.frames() as usize, frames)];
    RestoreJob {
        blob,
        plan,
        start,
        end,
        options,
        out: &mut out,
    }
    .run(&mut Arena::new(&mut buf))?;
    Ok(out)
}

fn frame_diff(a: &[[f32; 3]], b: &[[f32; 3]], f: usize, j: usize) -> f32 {
    (0..j)
        .map(|q| dist(a[f * j + q], b[f * j + q]))
        .fold(0.0, f32::max)
}

#[test]
fn the_network_fills_the_frames_around_each_jump_and_nothing_else() {
    let bytes = graph_without_held_out_with_net();
    let blob = Blob::open(&bytes).unwrap();
    let net = *blob.transition_net().expect("the blob carries the network");
    let (c, m) = (net.context(), net.missing());
    let (take, j) = held_out_take();
    let (start, end) = (&take[100 * j..101 * j], &take[250 * j..251 * j]);
    let found = plans(&blob, start, end, 150);
    // Without smoothing or retiming, the output frames are the path's frames one to one.
    // (No foot locking either: it moves feet anywhere in the motion, not only in gaps.)
    let raw = |t| RestoreOptions {
        smooth_sigma: 0.0,
        transition: t,
        foot_lock: false,
        ..RestoreOptions::default()
    };
    let mut checked = 0;
    for plan in &found {
        let segs = plan.segments();
        // One jump with room for the network's window on both sides.
        if segs.len() != 2
            || (segs[0].len() as usize) < c + m
            || (segs[1].len() as usize) < c + m + 10
        {
            continue;
        }
        let natural = plan.frames() as usize;
        let k = segs[0].len() as usize; // first frame after the jump
        let net_out = restore(&blob, plan, start, None, natural, raw(Transition::Network)).unwrap();
        let blend_out = restore(&blob, plan, start, None, natural, raw(Transition::Blend)).unwrap();
        let auto_out = restore(&blob, plan, start, None, natural, raw(Transition::Auto)).unwrap();
        assert_eq!(net_out, auto_out, "Auto uses the blob's network");
        assert!(net_out.iter().flatten().all(|v| v.is_finite()));
        let gap = k - m / 2..k - m / 2 + m;
        // Before the gap both are the same database frames.
        for f in 1..gap.start {
            assert!(
                frame_diff(&net_out, &blend_out, f, j) < 1e-5,
                "frame {f} before the gap"
            );
        }
        // The gap is the network's clip, not the blend.
        let changed = gap
            .clone()
            .filter(|&f| frame_diff(&net_out, &blend_out, f, j) > 1e-3)
            .count();
        assert!(
            changed >= m / 2,
            "only {changed} of {m} gap frames differ from the blend"
        );
        // Once the blend's offset has faded (10 frames), the take plays unchanged in both.
        for f in k + 10..natural - 1 {
            assert!(
                frame_diff(&net_out, &blend_out, f, j) < 1e-4,
                "frame {f} after the blend"
            );
        }
        checked += 1;
    }
    assert!(
        checked > 0,
        "no one-jump path with room for the window among {} paths",
        found.len()
    );
}

#[test]
fn network_transitions_keep_the_pose_contract_and_the_speed_of_real_motion() {
    let bytes = graph_without_held_out_with_net();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    let (start, end) = (&take[100 * j..101 * j], &take[250 * j..251 * j]);
    let frames = 150usize;
    // The data's own joint speeds, for the 99.9th percentile bound.
    let mut speeds: Vec<f32> = Vec::new();
    let (mut a, mut b) = ([[0.0f32; 3]; 17], [[0.0f32; 3]; 17]);
    for f in 1..blob.frames() {
        let (sa, sb) = (
            blob.sequence_of_frame(f as u32 - 1),
            blob.sequence_of_frame(f as u32),
        );
        if sa.map(|s| s.index) != sb.map(|s| s.index) {
            continue;
        }
        blob.pose(f - 1, &mut a).unwrap();
        blob.pose(f, &mut b).unwrap();
        speeds.extend((0..j).map(|q| dist(a[q], b[q])));
    }
    speeds.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let p999 = speeds[(speeds.len() as f64 * 0.999) as usize];
    let found = plans(&blob, start, end, frames as u32);
    assert!(found.iter().any(|p| p.jumps() > 0), "a path with a jump");
    // Foot locking holds a planted ankle and lets the swing catch up afterwards, so with
    // it on (the default) an ankle may move a little faster than the data's p99.9: it is
    // held to 1.1 times that; without it, to the p99.9 itself.
    let runs = [
        (RestoreOptions::default(), 1.1f32),
        (
            RestoreOptions {
                foot_lock: false,
                ..RestoreOptions::default()
            },
            1.0,
        ),
    ];
    for (r, (plan, (options, slack))) in found
        .iter()
        .flat_map(|p| runs.iter().map(move |o| (p, *o)))
        .enumerate()
    {
        let p999 = p999 * slack;
        let out = restore(&blob, plan, start, Some(end), frames, options).unwrap();
        for q in 0..j {
            assert!(dist(out[q], start[q]) < 1e-3, "result {r}: start joint {q}");
        }
        let last = &out[(frames - 1) * j..];
        assert!(
            mograph_runtime::pose::pose_distance(last, end) < 1e-3,
            "result {r}: end pose"
        );
        for f in 1..frames {
            for q in 0..j {
                let v = dist(out[f * j + q], out[(f - 1) * j + q]);
                assert!(
                    v <= p999,
                    "result {r}: joint {q} moves {v} m > p99.9 {p999} at frame {f}"
                );
            }
        }
    }
}

#[test]
fn a_blob_without_a_network_refuses_network_and_blends_on_auto() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    assert!(blob.transition_net().is_none());
    let (take, j) = held_out_take();
    let (start, end) = (&take[100 * j..101 * j], &take[250 * j..251 * j]);
    let plan = plans(&blob, start, end, 150)[0];
    let with = |t| RestoreOptions {
        transition: t,
        ..RestoreOptions::default()
    };
    let err = restore(
        &blob,
        &plan,
        start,
        Some(end),
        150,
        with(Transition::Network),
    )
    .unwrap_err();
    assert!(matches!(err, Error::BadOption { .. }), "{err:?}");
    let auto = restore(&blob, &plan, start, Some(end), 150, with(Transition::Auto)).unwrap();
    let blend = restore(&blob, &plan, start, Some(end), 150, with(Transition::Blend)).unwrap();
    assert_eq!(auto, blend);
}
