//! Bad queries give a clear error or an empty result, never a panic or a hang.

use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseMatch, PoseSearchJob, PredictionJob,
    PredictionOptions, SearchMode, Segment,
};
use mograph_runtime::{Arena, Blob, Error};

fn setup() -> (Vec<u8>, Vec<[f32; 3]>, usize) {
    let bytes = mograph_tests::graph_without_held_out();
    let (take, j) = mograph_tests::held_out_take();
    (bytes, take, j)
}

fn complete(
    blob: &Blob,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: u32,
    options: CompletionOptions,
    k: usize,
    arena: usize,
) -> Result<usize, Error> {
    let mut buf = vec![0u8; arena];
    let mut plans = vec![PathPlan::default(); k];
    CompletionJob {
        blob,
        start,
        end,
        frames,
        options,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut buf))
}

#[test]
fn bad_completion_queries() {
    let (bytes, take, j) = setup();
    let blob = Blob::open(&bytes).unwrap();
    let start = take[..j].to_vec();
    let end = take[100 * j..101 * j].to_vec();
    let o = CompletionOptions {
        search: SearchMode::Exact,
        ..Default::default()
    };
    let big = CompletionJob::arena_bytes(&blob, &o);

    let mut nan = start.clone();
    nan[3][1] = f32::NAN;
    assert!(matches!(
        complete(&blob, &nan, &end, 100, o, 3, big),
        Err(Error::BadPose { .. })
    ));
    let mut inf = end.clone();
    inf[0][0] = f32::INFINITY;
    assert!(matches!(
        complete(&blob, &start, &inf, 100, o, 3, big),
        Err(Error::BadPose { .. })
    ));
    let mut huge = end.clone();
    huge[0][0] = 1e30;
    assert!(matches!(
        complete(&blob, &start, &huge, 100, o, 3, big),
        Err(Error::BadPose { .. })
    ));
    assert!(matches!(
        complete(&blob, &start[..5], &end, 100, o, 3, big),
        Err(Error::BadPose { .. })
    ));
    for frames in [0, 1, 10_000_000] {
        assert!(
            matches!(
                complete(&blob, &start, &end, frames, o, 3, big),
                Err(Error::BadOption { .. })
            ),
            "frames {frames}"
        );
    }
    assert!(matches!(
        complete(&blob, &start, &end, 100, o, 0, big),
        Err(Error::BadOption { .. })
    ));
    for bad in [
        CompletionOptions {
            max_jumps: 200,
            ..o
        },
        CompletionOptions { beam: 0, ..o },
        CompletionOptions {
            speed_tolerance: f32::NAN,
            ..o
        },
        CompletionOptions {
            speed_tolerance: 1.5,
            ..o
        },
        CompletionOptions {
            start_candidates: 0,
            ..o
        },
        CompletionOptions {
            candidate_pool: 1,
            ..o
        },
        CompletionOptions {
            max_overlap: -1.0,
            ..o
        },
        CompletionOptions {
            search: SearchMode::Hashed {
                probes: 0,
                rerank: 10,
            },
            ..o
        },
        CompletionOptions {
            slide_weight: -1.0,
            ..o
        },
        CompletionOptions {
            placement_weight: f32::NAN,
            ..o
        },
        CompletionOptions {
            placement_weight: -0.5,
            ..o
        },
        CompletionOptions {
            placement_weight: f32::INFINITY,
            ..o
        },
    ] {
        let r = complete(&blob, &start, &end, 100, bad, 3, 1 << 22);
        assert!(
            matches!(r, Err(Error::BadOption { .. })),
            "{bad:?} gave {r:?}"
        );
    }
    // With the placement term the job needs more arena, and says so.
    let placed = CompletionOptions {
        placement_weight: 1.0,
        ..o
    };
    let need = CompletionJob::arena_bytes(&blob, &placed);
    assert!(need > big, "{need} vs {big}");
    assert!(matches!(
        complete(&blob, &start, &end, 100, placed, 3, big),
        Err(Error::ArenaTooSmall { .. })
    ));
    assert!(complete(&blob, &start, &end, 100, placed, 3, need).is_ok());
    // Too small an arena is an error; the stated size (an upper bound that includes
    // worst-case alignment padding) is enough.
    for size in [0, 1, 100, big / 2, big * 9 / 10] {
        let r = complete(&blob, &start, &end, 100, o, 3, size);
        assert!(
            matches!(r, Err(Error::ArenaTooSmall { .. })),
            "arena {size}: {r:?}"
        );
    }
    assert!(complete(&blob, &start, &end, 100, o, 3, big).is_ok());
    // An end no path reaches: no jumps allowed and a duration far from any take's.
    let r = complete(
        &blob,
        &start,
        &end,
        71_000,
        CompletionOptions { max_jumps: 0, ..o },
        3,
        1 << 22,
    );
    assert_eq!(r, Ok(0));
}

#[test]
fn bad_prediction_and_search_and_restore_queries() {
    let (bytes, take, j) = setup();
    let blob = Blob::open(&bytes).unwrap();
    let o = PredictionOptions {
        search: SearchMode::Exact,
        ..Default::default()
    };
    let mut buf = vec![0u8; PredictionJob::arena_bytes(&o)];
    let history = take[..10 * j].to_vec();
    let mut run = |h: &[[f32; 3]], horizon: u32, o: PredictionOptions, k: usize| {
        let mut out = vec![PathPlan::default(); k];
        PredictionJob {
            blob: &blob,
            history: h,
            horizon,
            options: o,
            out: &mut out,
        }
        .run(&mut Arena::new(&mut buf))
    };
    assert!(matches!(run(&[], 30, o, 4), Err(Error::BadPose { .. })));
    assert!(matches!(
        run(&history[..j + 3], 30, o, 4),
        Err(Error::BadPose { .. })
    ));
    let mut nan = history.clone();
    nan[15][2] = f32::NAN;
    assert!(matches!(run(&nan, 30, o, 4), Err(Error::BadPose { .. })));
    assert!(matches!(
        run(&history, 0, o, 4),
        Err(Error::BadOption { .. })
    ));
    assert!(matches!(
        run(&history, u32::MAX, o, 4),
        Err(Error::BadOption { .. })
    ));
    assert!(matches!(
        run(&history, 30, o, 0),
        Err(Error::BadOption { .. })
    ));
    assert!(matches!(
        run(&history, 30, PredictionOptions { alpha: 2.0, ..o }, 4),
        Err(Error::BadOption { .. })
    ));
    // A horizon longer than anything in this small graph: an empty answer, not a hang.
    assert!(run(&history, 70_000, PredictionOptions { max_jumps: 1, ..o }, 4).is_ok());

    let mut m = [PoseMatch::default(); 4];
    let pose = &take[..j];
    let mut a = vec![0u8; 1 << 16];
    assert!(matches!(
        PoseSearchJob {
            blob: &blob,
            pose,
            mode: SearchMode::Exact,
            out: &mut []
        }
        .run(&mut Arena::new(&mut a)),
        Err(Error::BadOption { .. })
    ));
    assert!(matches!(
        PoseSearchJob {
            blob: &blob,
            pose,
            mode: SearchMode::Hashed {
                probes: 3,
                rerank: 2
            },
            out: &mut m
        }
        .run(&mut Arena::new(&mut a)),
        Err(Error::BadOption { .. })
    ));
    assert!(matches!(
        PoseSearchJob {
            blob: &blob,
            pose,
            mode: SearchMode::Hashed {
                probes: 3,
                rerank: 512
            },
            out: &mut m
        }
        .run(&mut Arena::new(&mut [0u8; 8])),
        Err(Error::ArenaTooSmall { .. })
    ));

    // A plan that points outside the database.
    let mut plan = PathPlan::default();
    plan.segments[0] = Segment {
        first: 5,
        last: u32::MAX - 1,
    };
    plan.count = 1;
    let mut out = vec![[0.0f32; 3]; 30 * j];
    let r = RestoreJob {
        blob: &blob,
        plan: &plan,
        start: pose,
        end: None,
        options: RestoreOptions::default(),
        out: &mut out,
    }
    .run(&mut Arena::new(&mut a));
    assert!(matches!(r, Err(Error::BadOption { .. })));
    plan.count = 99;
    let r = RestoreJob {
        blob: &blob,
        plan: &plan,
        start: pose,
        end: None,
        options: RestoreOptions::default(),
        out: &mut out,
    }
    .run(&mut Arena::new(&mut a));
    assert!(matches!(r, Err(Error::BadOption { .. })));

    // The knee-rate limit must be above 0; infinity (no limit) is allowed.
    plan.segments[0] = Segment { first: 5, last: 40 };
    plan.count = 1;
    let restore_with = |knee_rate: f32, out: &mut [[f32; 3]], a: &mut [u8]| {
        RestoreJob {
            blob: &blob,
            plan: &plan,
            start: pose,
            end: None,
            options: RestoreOptions {
                knee_rate,
                ..RestoreOptions::default()
            },
            out,
        }
        .run(&mut Arena::new(a))
    };
    let mut big_arena = vec![0u8; 1 << 22];
    for bad in [0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
        let r = restore_with(bad, &mut out, &mut big_arena);
        assert!(
            matches!(r, Err(Error::BadOption { .. })),
            "knee rate {bad}: {r:?}"
        );
    }
    for good in [0.5, 2.0, f32::INFINITY] {
        let r = restore_with(good, &mut out, &mut big_arena);
        assert!(r.is_ok(), "knee rate {good}: {r:?}");
    }
}
