//! Completion: paths from a start pose to an end pose in a given number of frames.

use crate::blob::{blob, MographBlob};
use crate::memory::{arena_mem, done, narrow, out_slice, points, read, write};
use crate::path::MographPath;
use crate::pose_search::MographSearch;
use crate::status::MographStatus;
use core::mem::size_of;
use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan};
use mograph_runtime::Arena;

// Named in doc comments only.
#[cfg(doc)]
use crate::restore::mograph_restore;

/// Options of a completion. Every field is 4 bytes (60 bytes in all, no padding); start
/// from [`mograph_completion_options_default`], so fields added at the end get their
/// defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MographCompletionOptions {
    /// J: most jumps per path (0..=15).
    pub max_jumps: u32,
    /// Q: partial paths kept per jump level (1..=65535).
    pub beam: u32,
    /// Start candidates |S| from pose search.
    pub start_candidates: u32,
    /// End candidates |T| from pose search.
    pub end_candidates: u32,
    /// Pose-search matches S and T are picked from (>= both).
    pub candidate_pool: u32,
    /// How S and T are searched.
    pub search: MographSearch,
    /// Largest relative change of playback speed, [0, 1).
    pub speed_tolerance: f32,
    /// Fewest frames between entering a take and leaving it.
    pub min_segment: u32,
    /// Paths sharing more than this fraction of frames with a better one are dropped.
    pub max_overlap: f32,
    /// Weight of the relative duration mismatch in the cost.
    pub duration_weight: f32,
    /// Finished paths kept for the diversity pass (1..=2^20).
    pub finished: u32,
    /// Cost per metre of foot slide in the frames a path plays (finite, >= 0; 0 ignores
    /// it).
    pub slide_weight: f32,
    /// Cost per metre that a path's last frame lands from the end pose as given (0 to
    /// 1e6; 0 ignores where a path ends). Pair it with
    /// `MographRestoreOptions::place_end = 1`.
    pub placement_weight: f32,
}

// The size the doc comment states (15 four-byte words; `search` is three of them).
const _: () = assert!(size_of::<MographCompletionOptions>() == 60);

impl MographCompletionOptions {
    fn from_runtime(o: &CompletionOptions) -> Self {
        MographCompletionOptions {
            max_jumps: o.max_jumps as u32,
            beam: o.beam as u32,
            start_candidates: o.start_candidates as u32,
            end_candidates: o.end_candidates as u32,
            candidate_pool: o.candidate_pool as u32,
            search: MographSearch::from_runtime(o.search),
            speed_tolerance: o.speed_tolerance,
            min_segment: o.min_segment as u32,
            max_overlap: o.max_overlap,
            duration_weight: o.duration_weight,
            finished: o.finished,
            slide_weight: o.slide_weight,
            placement_weight: o.placement_weight,
        }
    }
    fn to_runtime(self) -> Result<CompletionOptions, MographStatus> {
        let bad = MographStatus::BadOption;
        Ok(CompletionOptions {
            max_jumps: narrow(self.max_jumps, bad)?,
            beam: narrow(self.beam, bad)?,
            start_candidates: narrow(self.start_candidates, bad)?,
            end_candidates: narrow(self.end_candidates, bad)?,
            candidate_pool: narrow(self.candidate_pool, bad)?,
            search: self.search.to_runtime()?,
            speed_tolerance: self.speed_tolerance,
            min_segment: narrow(self.min_segment, bad)?,
            max_overlap: self.max_overlap,
            duration_weight: self.duration_weight,
            finished: self.finished,
            slide_weight: self.slide_weight,
            placement_weight: self.placement_weight,
        })
    }
}

/// Writes the runtime's default completion options (the paper's values) into `*out`.
///
/// # Safety
/// `out` is NULL or points to a writable [`MographCompletionOptions`].
#[no_mangle]
pub unsafe extern "C" fn mograph_completion_options_default(
    out: *mut MographCompletionOptions,
) -> MographStatus {
    let o = MographCompletionOptions::from_runtime(&CompletionOptions::default());
    done(unsafe { write(out, o) })
}

/// Arena bytes [`mograph_complete`] needs with these options on this blob (0 when a
/// pointer is NULL or an option does not fit its type).
///
/// # Safety
/// `h` is NULL or a handle; `options` is NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn mograph_completion_arena_bytes(
    h: *const MographBlob,
    options: *const MographCompletionOptions,
) -> usize {
    let r = (|| {
        let b = unsafe { blob(h) }?;
        let o = unsafe { read(options) }?.to_runtime()?;
        Ok::<_, MographStatus>(CompletionJob::arena_bytes(b, &o))
    })();
    r.unwrap_or(0)
}

/// Completion: up to `out_cap` different paths from pose `start` to pose `end`
/// (`pose_len` floats each) lasting `frames` frames (first and last included), best
/// first, into `out`; `*found` gets how many (0 when no path connects the poses).
/// Turn a path into frames with [`mograph_restore`] (`end` given).
///
/// # Safety
/// Every pointer is NULL or valid for its length: `start` and `end` for `pose_len`
/// floats, `arena` for `arena_len` bytes, `out` for `out_cap` paths.
#[no_mangle]
pub unsafe extern "C" fn mograph_complete(
    h: *const MographBlob,
    start: *const f32,
    end: *const f32,
    pose_len: usize,
    frames: u32,
    options: *const MographCompletionOptions,
    arena: *mut u8,
    arena_len: usize,
    out: *mut MographPath,
    out_cap: usize,
    found: *mut usize,
) -> MographStatus {
    done((|| {
        let blob = unsafe { blob(h) }?;
        let start = unsafe { points(start, pose_len) }?;
        let end = unsafe { points(end, pose_len) }?;
        let options = unsafe { read(options) }?.to_runtime()?;
        let arena = unsafe { arena_mem(arena, arena_len) }?;
        unsafe { write(found, 0) }?;
        let out = unsafe { out_slice(out.cast::<PathPlan>(), out_cap) }?;
        let n = CompletionJob {
            blob,
            start,
            end,
            frames,
            options,
            out,
        }
        .run(&mut Arena::new(arena))?;
        unsafe { write(found, n) }
    })())
}
