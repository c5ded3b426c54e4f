//! The completion cost's foot-slide term (`CompletionOptions::slide_weight`): with it the
//! search prefers paths whose database frames slide less.

use mograph_runtime::search::slide::{SLIDE_HEIGHT, SLIDE_SPEED};
use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan, SearchMode};
use mograph_runtime::{Arena, Blob};
use mograph_tests::*;

/// Metres the ankles move while low and faster than the lock holds, over the frames the
/// plan plays: the slide definition written out again, frame by frame.
fn played_slide(blob: &Blob, plan: &PathPlan) -> f32 {
    let fast = SLIDE_SPEED / blob.fps();
    let mut sum = 0.0;
    for seg in plan.segments() {
        for leg in blob.legs().iter() {
            let floor = leg.rest_height + SLIDE_HEIGHT;
            let ankle = |f: u32| {
                let (r, o) = (
                    blob.root_position(f as usize).unwrap(),
                    blob.joint_offset(f as usize, leg.ankle as usize).unwrap(),
                );
                [r[0] + o[0], r[1] + o[1], r[2] + o[2]]
            };
            for f in seg.first + 1..=seg.last {
                let (a, b) = (ankle(f - 1), ankle(f));
                let d = (b[0] - a[0]).hypot(b[2] - a[2]);
                if a[1].max(b[1]) < floor && d > fast {
                    sum += d;
                }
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
