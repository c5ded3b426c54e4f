//! Every runtime query path makes zero heap allocations: a counting global allocator
//! watches open, pose search, completion, restore and prediction.

use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::rotations::{RotationRestoreJob, SourcePoseJob};
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseMatch, PoseSearchJob, PredictionJob,
    PredictionOptions, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The counter is global: tests that measure take turns.
static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCS.load(Ordering::SeqCst);
    let r = f();
    (r, ALLOCS.load(Ordering::SeqCst) - before)
}

#[test]
fn queries_do_not_allocate() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    // Everything the queries need is prepared up front, outside the measured calls.
    let bytes = mograph_tests::graph_without_held_out();
    let (take, j) = mograph_tests::held_out_take();
    let start = take[100 * j..101 * j].to_vec();
    let end = take[250 * j..251 * j].to_vec();
    let history = take[290 * j..300 * j].to_vec();
    let mut arena = vec![0u8; 4 << 20];
    let mut matches = [PoseMatch::default(); 10];
    let mut plans = [PathPlan::default(); 4];
    let mut frames = vec![[0.0f32; 3]; 150 * j];

    let (blob, n) = allocations(|| Blob::open(&bytes));
    assert_eq!(n, 0, "Blob::open allocated");
    let blob = blob.unwrap();

    let (r, n) = allocations(|| {
        PoseSearchJob {
            blob: &blob,
            pose: &start,
            mode: SearchMode::Exact,
            out: &mut matches,
        }
        .run(&mut Arena::new(&mut arena))
    });
    assert_eq!(n, 0, "pose search allocated");
    assert_eq!(r.unwrap(), 10);

    let complete = |(slide_weight, placement_weight), plans: &mut [PathPlan], arena: &mut [u8]| {
        CompletionJob {
            blob: &blob,
            start: &start,
            end: &end,
            frames: 150,
            options: CompletionOptions {
                search: SearchMode::Exact,
                slide_weight,
                placement_weight,
                ..Default::default()
            },
            out: plans,
        }
        .run(&mut Arena::new(arena))
    };
    // Plain, with the foot-slide term and with the placement term, whose per-target and
    // per-entry data come from the arena too.
    for weights in [(0.0, 0.0), (0.5, 0.0), (0.0, 1.0)] {
        let (r, n) = allocations(|| complete(weights, &mut plans, &mut arena));
        assert_eq!(
            n, 0,
            "completion (slide, placement weights {weights:?}) allocated"
        );
        assert!(r.unwrap() > 0);
    }

    // The default restore, and one that bends the motion onto the end pose.
    for place_end in [false, true] {
        let (r, n) = allocations(|| {
            RestoreJob {
                blob: &blob,
                plan: &plans[0],
                start: &start,
                end: Some(&end),
                options: RestoreOptions {
                    place_end,
                    ..Default::default()
                },
                out: &mut frames,
            }
            .run(&mut Arena::new(&mut arena))
        });
        assert_eq!(n, 0, "restore allocated (end placed: {place_end})");
        r.unwrap();
    }

    let options = PredictionOptions {
        search: SearchMode::Exact,
        ..Default::default()
    };
    let (r, n) = allocations(|| {
        PredictionJob {
            blob: &blob,
            history: &history,
            horizon: 60,
            options,
            out: &mut plans,
        }
        .run(&mut Arena::new(&mut arena))
    });
    assert_eq!(n, 0, "prediction allocated");
    assert!(r.unwrap() > 0);

    // A too-small arena is an error, not a panic, and still allocates nothing.
    let mut tiny = [0u8; 64];
    let (r, n) = allocations(|| complete((0.0, 0.0), &mut plans, &mut tiny));
    assert_eq!(n, 0);
    assert!(matches!(
        r,
        Err(mograph_runtime::Error::ArenaTooSmall { .. })
    ));
}

#[test]
fn rotation_restore_does_not_allocate() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let bytes = mograph_tests::graph_with_rotations();
    let blob = Blob::open(&bytes).unwrap();
    let j = blob.joints();
    let mut start = vec![[0.0f32; 3]; j];
    let mut end = start.clone();
    blob.pose(100, &mut start).unwrap();
    blob.pose(600, &mut end).unwrap();
    let mut plans = [PathPlan::default(); 4];
    let mut arena = vec![0u8; 4 << 20];
    let n = CompletionJob {
        blob: &blob,
        start: &start,
        end: &end,
        frames: 121,
        options: CompletionOptions {
            search: SearchMode::Exact,
            ..Default::default()
        },
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena))
    .unwrap();
    assert!(n > 0);
    let s = blob.rotations().unwrap().joints();
    let mut rot = vec![[0.0f32; 4]; 121 * s];
    let mut root = vec![[0.0f32; 3]; 121];
    let mut start_rot = vec![[0.0f32; 4]; s];
    blob.rotations()
        .unwrap()
        .frame(100, &mut start_rot)
        .unwrap();
    // A character's pose (the source skeleton's rotations) into a query pose: no arena,
    // no allocation.
    let rv = blob.rotations().unwrap();
    let tr: Vec<[f32; 3]> = (0..rv.translation_slots())
        .map(|k| rv.translation(100, k).unwrap())
        .collect();
    let mut canonical = vec![[0.0f32; 3]; j];
    let (r, n) = allocations(|| {
        SourcePoseJob {
            blob: &blob,
            rotations: &start_rot,
            translations: &tr,
            offset_set: 0,
            out: &mut canonical,
        }
        .run()
    });
    assert_eq!(n, 0, "source pose allocated");
    r.unwrap();
    let need = RotationRestoreJob::arena_bytes(&blob, plans[0].frames() as usize, 121);
    let mut exact_arena = vec![0u8; need];
    // Without and with the rotations' foot lock (which takes its scratch from the arena),
    // and with the end placed.
    for (lock, place_end) in [(false, false), (true, false), (false, true)] {
        let (r, n) = allocations(|| {
            RotationRestoreJob {
                blob: &blob,
                plan: &plans[0],
                start: &start,
                end: Some(&end),
                start_rotations: Some(&start_rot),
                end_rotations: None,
                options: RestoreOptions {
                    foot_lock_rotations: lock,
                    place_end,
                    ..Default::default()
                },
                out_rotations: &mut rot,
                out_translations: &mut root,
            }
            .run(&mut Arena::new(&mut exact_arena))
        });
        assert_eq!(
            n, 0,
            "rotation restore allocated (rotations locked: {lock}, end placed: {place_end})"
        );
        r.unwrap();
    }
    // An arena smaller than the clip needs is an error, not a panic (the stated size is an
    // upper bound including alignment padding, so a byte short may still fit).
    let mut short = vec![0u8; need / 2];
    let r = RotationRestoreJob {
        blob: &blob,
        plan: &plans[0],
        start: &start,
        end: Some(&end),
        start_rotations: None,
        end_rotations: None,
        options: RestoreOptions::default(),
        out_rotations: &mut rot,
        out_translations: &mut root,
    }
    .run(&mut Arena::new(&mut short));
    assert!(matches!(
        r,
        Err(mograph_runtime::Error::ArenaTooSmall { .. })
    ));
}
