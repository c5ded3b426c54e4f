//! Prediction: K different futures after an observed history.

use crate::blob::{blob, MographBlob};
use crate::memory::{arena_mem, done, narrow, out_slice, points, read, write};
use crate::path::MographPath;
use crate::pose_search::MographSearch;
use crate::status::MographStatus;
use core::mem::size_of;
use mograph_runtime::search::{PathPlan, PredictionJob, PredictionOptions};
use mograph_runtime::Arena;

// Named in doc comments only.
#[cfg(doc)]
use crate::blob::mograph_blob_open;
#[cfg(doc)]
use crate::restore::mograph_restore;

/// Options of a prediction. Every field is 4 bytes (48 bytes in all, no padding); start
/// from [`mograph_prediction_options_default`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MographPredictionOptions {
    /// J: most jumps per future (0..=15).
    pub max_jumps: u32,
    /// Q: partial paths kept per jump level.
    pub beam: u32,
    /// Start candidates kept after the motion re-rank.
    pub start_candidates: u32,
    /// Pose-search matches re-ranked with the motion term (>= start_candidates).
    pub start_pool: u32,
    /// How the pool is searched.
    pub search: MographSearch,
    /// Weight of the pose term against the motion term, [0, 1].
    pub alpha: f32,
    /// Fewest frames between entering a take and leaving it.
    pub min_segment: u32,
    /// Futures sharing more than this fraction of frames with a picked one are passed over
    /// while others are left; to fill K the bound is relaxed step by step up to 1.
    pub max_overlap: f32,
    /// Finished paths kept per jump level for the diversity pass.
    pub finished: u32,
    /// The diversity pass pools the `spread_pool * K` cheapest futures of each jump level
    /// and picks the K farthest apart, level by level (0: the K cheapest that do not
    /// overlap; <= 65535).
    pub spread_pool: u32,
}

// The size the doc comment states.
const _: () = assert!(size_of::<MographPredictionOptions>() == 48);

impl MographPredictionOptions {
    fn from_runtime(o: &PredictionOptions) -> Self {
        MographPredictionOptions {
            max_jumps: o.max_jumps as u32,
            beam: o.beam as u32,
            start_candidates: o.start_candidates as u32,
            start_pool: o.start_pool as u32,
            search: MographSearch::from_runtime(o.search),
            alpha: o.alpha,
            min_segment: o.min_segment as u32,
            max_overlap: o.max_overlap,
            finished: o.finished,
            spread_pool: o.spread_pool as u32,
        }
    }
    fn to_runtime(self) -> Result<PredictionOptions, MographStatus> {
        let bad = MographStatus::BadOption;
        Ok(PredictionOptions {
            max_jumps: narrow(self.max_jumps, bad)?,
            beam: narrow(self.beam, bad)?,
            start_candidates: narrow(self.start_candidates, bad)?,
            start_pool: narrow(self.start_pool, bad)?,
            search: self.search.to_runtime()?,
            alpha: self.alpha,
            min_segment: narrow(self.min_segment, bad)?,
            max_overlap: self.max_overlap,
            finished: self.finished,
            spread_pool: narrow(self.spread_pool, bad)?,
        })
    }
}

/// Writes the runtime's default prediction options into `*out`.
///
/// # Safety
/// `out` is NULL or points to a writable [`MographPredictionOptions`].
#[no_mangle]
pub unsafe extern "C" fn mograph_prediction_options_default(
    out: *mut MographPredictionOptions,
) -> MographStatus {
    let o = MographPredictionOptions::from_runtime(&PredictionOptions::default());
    done(unsafe { write(out, o) })
}

/// Arena bytes [`mograph_predict`] needs with these options (0 for NULL or invalid).
///
/// # Safety
/// `options` is NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn mograph_prediction_arena_bytes(
    options: *const MographPredictionOptions,
) -> usize {
    match unsafe { read(options) }.and_then(|o| o.to_runtime()) {
        Ok(o) => PredictionJob::arena_bytes(&o),
        Err(_) => 0,
    }
}

/// Extra arena bytes (beyond [`mograph_prediction_arena_bytes`]) with which
/// [`mograph_predict`] for `k` futures on blob `h` keeps the sampled poses of the futures
/// its diversity pass compares instead of rebuilding them: several times faster, with the
/// same answers with all, part or none of it (0 for NULL or invalid arguments).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`]; `options` is NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn mograph_prediction_cache_bytes(
    h: *const MographBlob,
    options: *const MographPredictionOptions,
    k: usize,
) -> usize {
    let Ok(blob) = (unsafe { blob(h) }) else {
        return 0;
    };
    match unsafe { read(options) }.and_then(|o| o.to_runtime()) {
        Ok(o) => PredictionJob::cache_bytes(&o, k, blob.joints()),
        Err(_) => 0,
    }
}

/// Prediction: up to `out_cap` different futures of `horizon` frames after the observed
/// frames `history` (`history_len` floats: whole poses, oldest first), best first, into
/// `out`; `*found` gets how many. Each path starts on the database frame matched to the
/// last observed pose; restore it with [`mograph_restore`] from the last observed pose,
/// `end` NULL, into `horizon + 1` frames.
///
/// # Safety
/// Every pointer is NULL or valid for its length.
#[no_mangle]
pub unsafe extern "C" fn mograph_predict(
    h: *const MographBlob,
    history: *const f32,
    history_len: usize,
    horizon: u32,
    options: *const MographPredictionOptions,
    arena: *mut u8,
    arena_len: usize,
    out: *mut MographPath,
    out_cap: usize,
    found: *mut usize,
) -> MographStatus {
    done((|| {
        let blob = unsafe { blob(h) }?;
        let history = unsafe { points(history, history_len) }?;
        let options = unsafe { read(options) }?.to_runtime()?;
        let arena = unsafe { arena_mem(arena, arena_len) }?;
        unsafe { write(found, 0) }?;
        let out = unsafe { out_slice(out.cast::<PathPlan>(), out_cap) }?;
        let n = PredictionJob {
            blob,
            history,
            horizon,
            options,
            out,
        }
        .run(&mut Arena::new(arena))?;
        unsafe { write(found, n) }
    })())
}
