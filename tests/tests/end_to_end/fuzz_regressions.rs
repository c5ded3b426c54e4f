//! Every crash the fuzz targets (`fuzz/`) found, as a test. Each case reproduces the input
//! the fuzzer minimized, on the fuzz seed blob (`fuzz/seeds/blob/cmu15.mgb`).

use mograph_runtime::blob::{Header, SECTION_ALIGN};
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::search::complete::MAX_PLACEMENT_WEIGHT;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PredictionJob, PredictionOptions, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use mograph_tests::split;

static SEED: &[u8] = include_bytes!("../../../fuzz/seeds/blob/cmu15.mgb");

/// The seed blob with its header edited by `header` and its payload by `payload` (offsets
/// relative to the payload start, the header given for section lookups), both checksums
/// fixed up. When the edited header needs more room (a new payload CRC or count can take
/// a byte more), the payload moves one alignment step on.
fn seed_edited(
    header: impl FnOnce(&mut Header),
    payload: impl FnOnce(&Header, usize, &mut Vec<u8>),
) -> Vec<u8> {
    let (mut h, start) = split(SEED);
    header(&mut h);
    let mut bytes = SEED[start..].to_vec();
    payload(&h, start, &mut bytes);
    for shift in [0, SECTION_ALIGN] {
        let mut moved = h.clone();
        for s in moved.sections.iter_mut() {
            s.offset += shift as u32;
        }
        let mut out = SEED[..start].to_vec();
        out.resize(start + shift, 0);
        out.extend_from_slice(&bytes);
        if let Some(b) = mograph_tests::reassemble(&out, moved, start + shift) {
            return b;
        }
    }
    panic!("the edited header does not fit")
}

/// The seed blob with its header edited by `edit`.
fn seed_with(edit: impl FnOnce(&mut Header)) -> Vec<u8> {
    seed_edited(edit, |_, _, _| {})
}

fn pose(blob: &Blob, f: usize) -> Vec<[f32; 3]> {
    let mut p = vec![[0.0; 3]; blob.joints()];
    blob.pose(f, &mut p).unwrap();
    p
}

fn predict(blob: &Blob, history: &[[f32; 3]], o: PredictionOptions) -> Vec<PathPlan> {
    let mut arena = vec![0u8; PredictionJob::arena_bytes(&o)];
    let mut plans = vec![PathPlan::default(); 3];
    let n = PredictionJob {
        blob,
        history,
        horizon: 20,
        options: o,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena))
    .unwrap();
    plans.truncate(n);
    plans
}

fn complete(blob: &Blob, a: &[[f32; 3]], b: &[[f32; 3]], o: CompletionOptions) -> Vec<PathPlan> {
    let mut arena = vec![0u8; CompletionJob::arena_bytes(blob, &o)];
    let mut plans = vec![PathPlan::default(); 3];
    let n = CompletionJob {
        blob,
        start: a,
        end: b,
        frames: 30,
        options: o,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena))
    .unwrap();
    plans.truncate(n);
    plans
}

/// mutated_blob crash-dbc6a625: a subnormal `motion_norm` (2.3e-43) divided the motion
/// term into an infinite prediction cost. Costs now saturate at `f32::MAX`.
#[test]
fn subnormal_motion_norm_gives_finite_prediction_costs() {
    let bytes = seed_with(|h| h.motion_norm = f32::from_bits(165));
    let blob = Blob::open(&bytes).unwrap();
    let (a, b) = (pose(&blob, 0), pose(&blob, blob.frames() / 2));
    let history: Vec<[f32; 3]> = a.iter().chain(&b).copied().collect();
    let o = PredictionOptions {
        max_jumps: 2,
        beam: 32,
        start_candidates: 4,
        start_pool: 16,
        search: SearchMode::Exact,
        finished: 64,
        ..Default::default()
    };
    let plans = predict(&blob, &history, o);
    assert!(!plans.is_empty());
    for p in &plans {
        assert!(p.cost.is_finite(), "cost {}", p.cost);
        assert_eq!(p.frames(), 21);
    }
}

/// The same overflow from the query side: `duration_weight = f32::MAX` and a subnormal
/// `pose_norm` made completion costs infinite.
#[test]
fn huge_duration_weight_and_tiny_pose_norm_give_finite_completion_costs() {
    let seed = Blob::open(SEED).unwrap();
    let (a, b) = (pose(&seed, 0), pose(&seed, seed.frames() / 2));
    let o = CompletionOptions {
        max_jumps: 3,
        beam: 32,
        start_candidates: 4,
        end_candidates: 4,
        candidate_pool: 16,
        search: SearchMode::Exact,
        finished: 64,
        duration_weight: f32::MAX,
        ..Default::default()
    };
    for p in complete(&seed, &a, &b, o) {
        assert!(p.cost.is_finite(), "cost {}", p.cost);
    }
    let bytes = seed_with(|h| h.pose_norm = 1.0e-45);
    let blob = Blob::open(&bytes).unwrap();
    for p in complete(
        &blob,
        &a,
        &b,
        CompletionOptions {
            duration_weight: 1.0,
            ..o
        },
    ) {
        assert!(p.cost.is_finite(), "cost {}", p.cost);
    }
}

/// queries crash-a06c3528 (session 25): `placement_weight = f32::MAX`. Each jump's guide
/// charge saturated to infinity, and giving it back when the path finished (`at_target -
/// guided`) made the plan cost minus infinity. The weight is now at most 1e6; at that bound
/// the same query's costs are finite and not negative.
#[test]
fn huge_placement_weight_is_refused_and_the_largest_gives_finite_costs() {
    let seed = Blob::open(SEED).unwrap();
    // The fuzzer's start and end poses (database frames turned and moved).
    let start: [[f32; 3]; 17] = [
        [1.4990234, 1.0612836, -0.7298167],
        [0.5664514, 0.95859015, -0.7544732],
        [0.46389493, 0.579183, -0.85983],
        [0.36472327, 0.2122261, -0.9617132],
        [0.68164736, 0.9632129, -0.68009835],
        [0.7651298, 0.7120804, -0.365003],
        [1.0369883, 0.60972726, -0.6263206],
        [0.60368454, 1.1644592, -0.69191056],
        [0.5874772, 1.2685423, -0.6529124],
        [0.5867381, 1.3563465, -0.6286379],
        [0.5793987, 1.4445478, -0.61084515],
        [0.7442336, 1.3475264, -0.5767503],
        [0.97728235, 1.290465, -0.5788466],
        [0.9980359, 1.1955991, -0.42150554],
        [0.4317335, 1.3433573, -0.6912364],
        [0.29084206, 1.1613679, -0.5891551],
        [0.30171338, 1.215735, -0.4028303],
    ];
    let end: [[f32; 3]; 17] = [
        [0.3175208, 0.94047797, -0.38957584],
        [0.28491277, 0.8566159, -0.3083567],
        [0.33377784, 0.47482646, -0.17637712],
        [0.22788537, 0.10784125, -0.271127],
        [0.38625455, 0.8385786, -0.39910674],
        [0.6523075, 0.5503222, -0.27489895],
        [0.4396071, 0.23007512, -0.34474713],
        [0.32797152, 1.0520483, -0.38523465],
        [0.34137446, 1.16325, -0.37649524],
        [0.35296386, 1.2532378, -0.3684134],
        [0.36106178, 1.3416376, -0.35199308],
        [0.46835542, 1.2361932, -0.49964023],
        [0.36811438, 1.03126, -0.57404804],
        [0.4035902, 0.8643867, -0.5027802],
        [0.23660618, 1.2469418, -0.26096088],
        [0.1736852, 1.0037787, -0.27864915],
        [0.33412665, 0.92351836, -0.20377833],
    ];
    let o = CompletionOptions {
        max_jumps: 12,
        beam: 12,
        start_candidates: 17,
        end_candidates: 17,
        candidate_pool: 17,
        search: SearchMode::Exact,
        speed_tolerance: 0.5566406,
        min_segment: 1,
        max_overlap: 0.5,
        duration_weight: 0.0,
        finished: 44,
        slide_weight: 1.0,
        placement_weight: f32::MAX,
    };
    let run = |o: CompletionOptions| {
        let mut arena = vec![0u8; CompletionJob::arena_bytes(&seed, &o)];
        let mut plans = vec![PathPlan::default(); 40];
        CompletionJob {
            blob: &seed,
            start: &start,
            end: &end,
            frames: 32,
            options: o,
            out: &mut plans,
        }
        .run(&mut Arena::new(&mut arena))
        .map(|n| plans[..n].to_vec())
    };
    let e = run(o).unwrap_err();
    assert!(
        e.to_string()
            .contains("placement_weight must be in [0, 1e6]"),
        "{e}"
    );
    let plans = run(CompletionOptions {
        placement_weight: MAX_PLACEMENT_WEIGHT,
        ..o
    })
    .unwrap();
    assert!(
        plans.iter().any(|p| p.jumps() > 0),
        "the query jumps (charges a guide)"
    );
    for p in &plans {
        assert!(p.cost.is_finite() && p.cost >= 0.0, "cost {}", p.cost);
    }
}

/// A smoothing sigma whose square underflows (1e-30) made the kernel 0/0 = NaN and every
/// restored frame NaN (found while adding the runtime lints, kept here with the fuzz finds).
#[test]
fn tiny_smoothing_sigma_restores_finite_frames() {
    let blob = Blob::open(SEED).unwrap();
    let (a, b) = (pose(&blob, 0), pose(&blob, blob.frames() / 2));
    let o = CompletionOptions {
        search: SearchMode::Exact,
        beam: 64,
        ..Default::default()
    };
    let plans = complete(&blob, &a, &b, o);
    let p = plans.first().expect("a path");
    for sigma in [1.0e-30f32, 1.0e-45, f32::MIN_POSITIVE] {
        let j = blob.joints();
        let mut out = vec![[0.0f32; 3]; 30 * j];
        let mut arena = vec![0u8; RestoreJob::arena_bytes(&blob, p.frames() as usize, 30)];
        RestoreJob {
            blob: &blob,
            plan: p,
            start: &a,
            end: Some(&b),
            options: RestoreOptions {
                smooth_sigma: sigma,
                ..Default::default()
            },
            out: &mut out,
        }
        .run(&mut Arena::new(&mut arena))
        .unwrap();
        assert!(out.iter().flatten().all(|v| v.is_finite()), "sigma {sigma}");
    }
}

/// queries crash-320d7a25: with `min_segment = 0` a path could enter a take and jump out of
/// it on the same frame, leaving an empty segment (`first: 42, last: 41`) in the plan.
/// Every segment now plays at least one frame.
#[test]
fn zero_min_segment_never_gives_empty_segments() {
    let blob = Blob::open(SEED).unwrap();
    let o = CompletionOptions {
        max_jumps: 11,
        beam: 11,
        start_candidates: 11,
        end_candidates: 11,
        candidate_pool: 11,
        search: SearchMode::Exact,
        speed_tolerance: 0.76,
        min_segment: 0,
        max_overlap: 0.76,
        duration_weight: 0.76,
        finished: 11,
        slide_weight: 0.0,
        placement_weight: 0.0,
    };
    let mut arena = vec![0u8; CompletionJob::arena_bytes(&blob, &o)];
    let mut plans = vec![PathPlan::default(); 11];
    let mut found = 0;
    for a in (0..blob.frames()).step_by(29) {
        for b in (0..blob.frames()).step_by(31) {
            let (start, end) = (pose(&blob, a), pose(&blob, b));
            let n = CompletionJob {
                blob: &blob,
                start: &start,
                end: &end,
                frames: 11,
                options: o,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut arena))
            .unwrap();
            for p in &plans[..n] {
                found += 1;
                for s in p.segments() {
                    assert!(!s.is_empty(), "empty segment {s:?} in {p:?} ({a} -> {b})");
                }
            }
        }
    }
    assert!(found > 0);
}

/// The seed blob with its payload edited by `edit` (see [`seed_edited`]).
fn payload_with(edit: impl FnOnce(&Header, usize, &mut Vec<u8>)) -> Vec<u8> {
    seed_edited(|_| {}, edit)
}

/// mutated_blob crash-b9dbe700: one u16 written into the root section made a root
/// coordinate about 1e38 m: finite, so the blob opened, but aligning any pose to it gave
/// inf - inf = NaN and restored frames of NaN. Roots beyond 1e6 m (the bound query poses
/// have) and pose scales that reach past it are now refused by `Blob::open`.
#[test]
fn huge_root_positions_are_refused() {
    // The fuzzer's two edits: a flipped payload byte and a u16 at element 2103 of the
    // section at table index 38 % sections, which was the root section when it ran (the
    // seed has gained sections since, so the section is named here).
    let bytes = payload_with(|h, start, p| {
        let n = p.len();
        p[4278241535usize % n] ^= 51 | 1;
        let s = *h.sections.iter().find(|s| s.kind.name() == "root").unwrap();
        let o = s.offset as usize - start + 2103 * 2;
        p[o..o + 2].copy_from_slice(&65398u16.to_le_bytes());
    });
    if let Ok(blob) = Blob::open(&bytes) {
        // Whatever still opens must restore to finite frames.
        let (a, b) = (pose(&blob, 0), pose(&blob, blob.frames() / 2));
        let o = CompletionOptions {
            max_jumps: 3,
            beam: 32,
            start_candidates: 4,
            end_candidates: 4,
            candidate_pool: 16,
            search: SearchMode::Exact,
            finished: 64,
            ..Default::default()
        };
        let ok = |p: &[[f32; 3]]| p.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e6);
        for p in complete(&blob, &a, &b, o) {
            if !(ok(&a) && ok(&b)) {
                continue;
            }
            let j = blob.joints();
            let mut out = vec![[0.0f32; 3]; 30 * j];
            let mut arena = vec![0u8; RestoreJob::arena_bytes(&blob, p.frames() as usize, 30)];
            RestoreJob {
                blob: &blob,
                plan: &p,
                start: &a,
                end: Some(&b),
                options: RestoreOptions::default(),
                out: &mut out,
            }
            .run(&mut Arena::new(&mut arena))
            .unwrap();
            assert!(out.iter().flatten().all(|v| v.is_finite()), "NaN frames");
        }
    }
    // Directly: a root 1e38 m out, and a pose scale whose i16 range reaches past 1e6 m.
    let far = payload_with(|h, start, p| {
        let s = h.sections.iter().find(|s| s.kind.name() == "root").unwrap();
        let o = s.offset as usize - start;
        p[o..o + 4].copy_from_slice(&1.0e38f32.to_le_bytes());
    });
    assert!(Blob::open(&far).is_err());
    assert!(Blob::open(&seed_with(|h| h.pose_scale = 100.0)).is_err());
}
