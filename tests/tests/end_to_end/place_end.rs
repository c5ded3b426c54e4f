//! Ending where the end pose stands: the search's placement cost
//! (`CompletionOptions::placement_weight`) and the restore's bend
//! (`RestoreOptions::place_end`), on the bundled data with poses from the held-out take.

use mograph::eval::metrics::floor_offset;
use mograph::query;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::CompletionOptions;
use mograph_runtime::Blob;
use mograph_tests::{dist, graph_without_held_out, held_out_take};

/// Start and end poses 4 s apart in the held-out take, the end moved 1.5 m aside and
/// turned, so no path lands on it by chance.
type Pose = Vec<[f32; 3]>;

fn pairs() -> Vec<(Pose, Pose)> {
    let (pos, j) = held_out_take();
    let frames = pos.len() / j;
    let (c, s) = (0.8f32.cos(), 0.8f32.sin());
    (0..frames.saturating_sub(121))
        .step_by(25)
        .map(|a| {
            let b = a + 120;
            let end = pos[b * j..(b + 1) * j]
                .iter()
                .map(|p| [c * p[0] + s * p[2] + 1.5, p[1], -s * p[0] + c * p[2]])
                .collect();
            (pos[a * j..(a + 1) * j].to_vec(), end)
        })
        .collect()
}

fn best(
    blob: &Blob,
    a: &[[f32; 3]],
    b: &[[f32; 3]],
    weight: f32,
    place: bool,
) -> Option<query::Motion> {
    let options = CompletionOptions {
        placement_weight: weight,
        ..Default::default()
    };
    let restore = RestoreOptions {
        place_end: place,
        ..Default::default()
    };
    query::complete(blob, a, b, 121, 1, options, restore)
        .unwrap()
        .into_iter()
        .next()
}

#[test]
fn the_placement_cost_picks_paths_that_land_nearer_the_end_pose() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let j = blob.joints();
    let (mut free, mut placed, mut n) = (0.0f64, 0.0f64, 0);
    for (a, b) in pairs() {
        let (Some(f), Some(p)) = (
            best(&blob, &a, &b, 0.0, false),
            best(&blob, &a, &b, 1.0, false),
        ) else {
            continue;
        };
        free += floor_offset(&f.frames[120 * j..], &b);
        placed += floor_offset(&p.frames[120 * j..], &b);
        n += 1;
    }
    assert!(n >= 4, "only {n} pairs found");
    let (free, placed) = (free / n as f64, placed / n as f64);
    eprintln!("mean landing offset over {n} pairs: {free:.3} m free, {placed:.3} m with the placement cost");
    assert!(placed < 0.8 * free, "{placed} against {free}");
}

#[test]
fn place_end_ends_on_the_end_pose_as_given() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let j = blob.joints();
    let mut checked = 0;
    for (a, b) in pairs() {
        let Some(m) = best(&blob, &a, &b, 1.0, true) else {
            continue;
        };
        for (p, e) in m.frames[120 * j..].iter().zip(&b) {
            assert!(dist(*p, *e) < 1e-4, "ends at {p:?}, not {e:?}");
        }
        for (p, s) in m.frames[..j].iter().zip(&a) {
            assert!(dist(*p, *s) < 1e-4, "starts at {p:?}, not {s:?}");
        }
        assert!(m.frames.iter().flatten().all(|v| v.is_finite()));
        // Without the bend the same path ends on the end pose's posture only, elsewhere.
        if let Some(free) = best(&blob, &a, &b, 1.0, false) {
            assert!(floor_offset(&free.frames[120 * j..], &b) > 1e-3);
        }
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} pairs found");
}
