// The firmware's query options and sizes. `include!`d by `build.rs` (to size the static arena
// from the jobs' own `arena_bytes` on the blob being embedded) and by the library (which runs
// the queries), so both always agree. Uses only `mograph_runtime`.

use mograph_runtime::restore::RestoreJob;
use mograph_runtime::rotations::RotationRestoreJob;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PoseSearchJob, PredictionJob, PredictionOptions, SearchMode,
};
use mograph_runtime::Blob;

/// Matches asked of each pose search.
pub const SEARCH_K: usize = 5;
/// The hashed mode the pose-search queries use.
pub const SEARCH_HASHED: SearchMode = SearchMode::Hashed {
    probes: 3,
    rerank: 256,
};
/// Completion results K.
pub const COMPLETE_K: usize = 3;
/// Prediction results K.
pub const PREDICT_K: usize = 3;
/// Longest completion the firmware is sized for, in frames.
pub const MAX_COMPLETE_FRAMES: u32 = 120;
/// Longest prediction horizon the firmware is sized for, in frames.
pub const MAX_HORIZON: u32 = 60;
/// Observed frames a prediction query passes.
pub const HISTORY: usize = 10;

/// Completion options small enough for 256 KiB of RAM (the defaults keep Q = 1000 paths per
/// level and 4096 finished paths: 230 KiB of arena on their own).
pub const fn completion_options() -> CompletionOptions {
    CompletionOptions {
        max_jumps: 4,
        beam: 256,
        start_candidates: 16,
        end_candidates: 16,
        candidate_pool: 64,
        search: SearchMode::Hashed {
            probes: 3,
            rerank: 256,
        },
        speed_tolerance: 0.2,
        min_segment: 10,
        max_overlap: 0.5,
        duration_weight: 1.0,
        finished: 1024,
        slide_weight: 0.0,
        placement_weight: 0.0,
    }
}

/// Prediction options small enough for 256 KiB of RAM.
pub const fn prediction_options() -> PredictionOptions {
    PredictionOptions {
        max_jumps: 3,
        beam: 256,
        start_candidates: 32,
        start_pool: 128,
        search: SearchMode::Hashed {
            probes: 3,
            rerank: 256,
        },
        alpha: 0.7,
        min_segment: 10,
        max_overlap: 0.5,
        finished: 256,
        spread_pool: 8,
    }
}

/// Longest natural path a completion of `frames` may return (see `speed_tolerance`).
pub fn max_natural(frames: u32, options: &CompletionOptions) -> usize {
    libm::floorf(frames as f32 * (1.0 + options.speed_tolerance)) as usize
}

/// Arena bytes of restoring a completion (`out` frames carved from the same arena).
pub fn restore_complete_bytes(blob: &Blob, frames: u32) -> usize {
    let natural = max_natural(frames, &completion_options());
    out_bytes(blob, frames as usize) + RestoreJob::arena_bytes(blob, natural, frames as usize)
}

/// Arena bytes of restoring a prediction (`horizon + 1` frames, natural length the same).
pub fn restore_predict_bytes(blob: &Blob, horizon: u32) -> usize {
    let n = horizon as usize + 1;
    out_bytes(blob, n) + RestoreJob::arena_bytes(blob, n, n)
}

/// Arena bytes of restoring a path's rotations (`natural` frames into `frames`), outputs
/// included; 0 when the blob has no rotations section.
pub fn rotation_restore_bytes(blob: &Blob, natural: usize, frames: usize) -> usize {
    let Some(rot) = blob.rotations() else {
        return 0;
    };
    let quats = frames * rot.joints() * core::mem::size_of::<[f32; 4]>();
    let translations = frames * rot.translation_slots() * core::mem::size_of::<[f32; 3]>();
    quats + translations + 2 * (core::mem::align_of::<f32>() - 1)
        + RotationRestoreJob::arena_bytes(blob, natural, frames)
}

/// Arena bytes of `frames` output poses (with worst-case alignment padding).
pub fn out_bytes(blob: &Blob, frames: usize) -> usize {
    frames * blob.joints() * core::mem::size_of::<[f32; 3]>() + core::mem::align_of::<f32>() - 1
}

/// Arena bytes of a completion query with `options` whose best path is then restored into
/// `frames` frames in the same arena (jobs run one after the other).
pub fn complete_query_bytes(blob: &Blob, frames: u32, options: &CompletionOptions) -> usize {
    let natural = max_natural(frames, options);
    let restore = out_bytes(blob, frames as usize)
        + RestoreJob::arena_bytes(blob, natural, frames as usize);
    CompletionJob::arena_bytes(blob, options).max(restore)
}

/// Arena bytes of a prediction query whose futures are then restored in the same arena.
pub fn predict_query_bytes(blob: &Blob, horizon: u32, options: &PredictionOptions) -> usize {
    let n = horizon as usize + 1;
    let restore = out_bytes(blob, n) + RestoreJob::arena_bytes(blob, n, n);
    PredictionJob::arena_bytes(options).max(restore)
}

/// Arena bytes of a prediction's observed frames (kept in the arena ahead of the job).
pub fn history_bytes(blob: &Blob) -> usize {
    out_bytes(blob, HISTORY)
}

/// The most arena any firmware job needs on `blob`: jobs run one after another in one arena.
pub fn arena_needed(blob: &Blob) -> usize {
    let jobs = [
        PoseSearchJob::arena_bytes(SearchMode::Exact),
        PoseSearchJob::arena_bytes(SEARCH_HASHED),
        CompletionJob::arena_bytes(blob, &completion_options()),
        history_bytes(blob) + PredictionJob::arena_bytes(&prediction_options()),
        restore_complete_bytes(blob, MAX_COMPLETE_FRAMES),
        restore_predict_bytes(blob, MAX_HORIZON),
        rotation_restore_bytes(
            blob,
            max_natural(MAX_COMPLETE_FRAMES, &completion_options()),
            MAX_COMPLETE_FRAMES as usize,
        ),
        rotation_restore_bytes(blob, MAX_HORIZON as usize + 1, MAX_HORIZON as usize + 1),
    ];
    let mut most = 0;
    for b in jobs {
        if b > most {
            most = b;
        }
    }
    most
}
