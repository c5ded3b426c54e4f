//! The completion cost's foot-slide term (`CompletionOptions::slide_weight`): with it the
//! search prefers paths whose database frames slide less.

use mograph_runtime::blob::SectionKind;
use mograph_runtime::search::slide::{SLIDE_HEIGHT, SLIDE_SPEED};
use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan, SearchMode};
use mograph_runtime::BlobError;
use mograph_runtime::{Arena, Blob};
use mograph_tests::*;

/// Metres the ankles move while low and faster than the lock holds, over the frames the
/// plan plays: the slide definition written out again, frame by frame.
fn played_slide(blob: &Blob, plan: &PathPlan) -> f32 {
    plan.segments()
        .iter()
        .map(|seg| frames_slide(blob, seg.first, seg.last))
        .sum()
}

/// [`played_slide`] of the steps from frame `first` to frame `last` of one take.
fn frames_slide(blob: &Blob, first: u32, last: u32) -> f32 {
    let fast = SLIDE_SPEED / blob.fps();
    let mut sum = 0.0;
    for leg in blob.legs().iter() {
        let floor = leg.rest_height + SLIDE_HEIGHT;
        let ankle = |f: u32| {
            let (r, o) = (
                blob.root_position(f as usize).unwrap(),
                blob.joint_offset(f as usize, leg.ankle as usize).unwrap(),
            );
            [r[0] + o[0], r[1] + o[1], r[2] + o[2]]
        };
        for f in first + 1..=last {
            let (a, b) = (ankle(f - 1), ankle(f));
            let d = (b[0] - a[0]).hypot(b[2] - a[2]);
            if a[1].max(b[1]) < floor && d > fast {
                sum += d;
            }
        }
    }
    sum
}

fn best(blob: &Blob, start: &[[f32; 3]], end: &[[f32; 3]], weight: f32) -> Option<PathPlan> {
    let options = CompletionOptions {
        max_jumps: 6,
        search: SearchMode::Exact,
        slide_weight: weight,
        ..Default::default()
    };
    let mut arena_buf = vec![0u8; CompletionJob::arena_bytes(blob, &options)];
    let mut plans = [PathPlan::default(); 1];
    let n = CompletionJob {
        blob,
        start,
        end,
        frames: (8.0 * blob.fps()) as u32,
        options,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena_buf))
    .unwrap();
    (n == 1).then_some(plans[0])
}

#[test]
fn slide_weight_trades_match_cost_for_less_slide() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    assert!(!blob.legs().is_empty());
    let (take, j) = held_out_take();
    let frames = take.len() / j;
    let (mut compared, mut changed) = (0, 0);
    for k in 0..6 {
        let (a, b) = (k * frames / 8, (k + 2) * frames / 8);
        let (start, end) = (&take[a * j..(a + 1) * j], &take[b * j..(b + 1) * j]);
        let (Some(p0), Some(p1)) = (best(&blob, start, end, 0.0), best(&blob, start, end, 2.0))
        else {
            continue;
        };
        compared += 1;
        let (s0, s1) = (played_slide(&blob, &p0), played_slide(&blob, &p1));
        // Each search found the cheapest path by its own cost, so the weighted one slides
        // no more, and costs no less once its slide term is taken out.
        assert!(
            s1 <= s0 + 1e-3,
            "pair {k}: slide {s1} with the weight, {s0} without"
        );
        assert!(
            p1.cost - 2.0 * s1 >= p0.cost - 1e-3,
            "pair {k}: base cost {} with the weight, {} without",
            p1.cost - 2.0 * s1,
            p0.cost
        );
        if s1 < s0 - 1e-3 {
            changed += 1;
        }
        eprintln!(
            "pair {k}: slide {s0:.3} -> {s1:.3} m, cost {:.3} -> {:.3}",
            p0.cost, p1.cost
        );
    }
    assert!(compared >= 4, "only {compared} pairs found paths");
    assert!(changed >= 1, "the weight changed no path");
}

#[test]
fn slide_weight_must_be_finite_and_not_negative() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    for w in [-1.0, f32::NAN, f32::INFINITY] {
        let options = CompletionOptions {
            slide_weight: w,
            ..Default::default()
        };
        let mut plans = [PathPlan::default(); 1];
        let job = CompletionJob {
            blob: &blob,
            start: &take[..j],
            end: &take[j * 40..j * 41],
            frames: 60,
            options,
            out: &mut plans,
        };
        assert!(job.validate().is_err(), "slide_weight {w} accepted");
    }
}

/// The builder stores, per node, the slide from its take's first frame to the node's frame:
/// each stored prefix matches the frame-by-frame definition above.
#[test]
fn the_blob_stores_each_nodes_slide_from_its_take_start() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (mut checked, mut sliding) = (0, 0);
    for s in 0..blob.sequence_count() {
        let seq = blob.sequence(s).unwrap();
        for k in 0..seq.nodes {
            let n = seq.first_node + k;
            let want = frames_slide(&blob, seq.first_frame, blob.node_frame(n).unwrap());
            let got = blob.node_slide(n).unwrap();
            assert!(
                (got - want).abs() <= 1e-4 * want.max(1.0),
                "node {n}: stored {got}, frames say {want}"
            );
            checked += 1;
            sliding += usize::from(want > 0.0);
        }
    }
    assert_eq!(checked, blob.nodes());
    assert!(
        sliding > checked / 4,
        "only {sliding} of {checked} nodes slide at all"
    );
    assert_eq!(blob.node_slide(blob.nodes() as u32), None);
}

/// A stored prefix that is not a running sum from 0 is an error naming the section, as are a
/// wrong length, a blob with legs but no prefixes, and prefixes without legs.
#[test]
fn corrupt_node_slide_is_an_error() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let seq = blob.sequence(0).unwrap();
    assert!(seq.nodes >= 3);
    let (h, start) = split(&bytes);
    let at = section(&h, SectionKind::NODE_SLIDE).offset as usize;
    let node = |n: u32| at + 4 * n as usize;
    let second = blob.node_slide(seq.first_node + 1).unwrap();
    assert!(second > 0.0, "the first take's second node should slide");
    let edits = [
        (seq.first_node, 0.5),               // a take that does not start at 0
        (seq.first_node + 1, f32::NAN),      // not finite
        (seq.first_node + 1, f32::INFINITY), // not finite
        (seq.first_node + 1, -1.0),          // falls below the previous node
        (seq.first_node + 2, second * 0.5),  // falls
    ];
    for (n, v) in edits {
        let mut b = bytes.clone();
        b[node(n)..node(n) + 4].copy_from_slice(&v.to_le_bytes());
        let err = Blob::open(&reassemble(&b, h.clone(), start).unwrap()).err();
        assert!(
            matches!(
                err,
                Some(BlobError::Invalid {
                    kind: SectionKind::NODE_SLIDE,
                    ..
                })
            ),
            "node {n} = {v}: {err:?}"
        );
    }
    let mut short = h.clone();
    section_mut(&mut short, SectionKind::NODE_SLIDE).len -= 4;
    let err = Blob::open(&reassemble(&bytes, short, start).unwrap()).err();
    assert!(
        matches!(err, Some(BlobError::SectionLength { .. })),
        "{err:?}"
    );
    // Listed under a kind nobody reads: the legs are there, their prefixes are not.
    let rename = |from: SectionKind| {
        let mut h2 = h.clone();
        section_mut(&mut h2, from).kind = SectionKind(99);
        Blob::open(&reassemble(&bytes, h2, start).unwrap()).err()
    };
    assert!(matches!(
        rename(SectionKind::NODE_SLIDE),
        Some(BlobError::MissingSection {
            kind: SectionKind::NODE_SLIDE
        })
    ));
    assert!(matches!(
        rename(SectionKind::LEG_CHAINS),
        Some(BlobError::Invalid {
            kind: SectionKind::NODE_SLIDE,
            ..
        })
    ));
}
