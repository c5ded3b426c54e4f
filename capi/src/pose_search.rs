//! Pose search: the database frames nearest a query pose.

use crate::blob::{blob, MographBlob};
use crate::memory::{arena_mem, done, narrow, out_slice, points, read, write};
use crate::status::MographStatus;
use core::mem::{align_of, offset_of, size_of};
use mograph_runtime::search::{PoseMatch, PoseSearchJob, SearchMode};
use mograph_runtime::Arena;

/// How candidates are searched. Every field is 4 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MographSearch {
    /// 0: exact (every frame); 1: hashed (cluster centres, ITQ codes, exact re-rank).
    pub mode: u32,
    /// Hashed: clusters probed, 1..=16.
    pub probes: u32,
    /// Hashed: candidates re-ranked exactly (at least the results asked for), <= 65535.
    pub rerank: u32,
}

impl MographSearch {
    pub(crate) fn to_runtime(self) -> Result<SearchMode, MographStatus> {
        match self.mode {
            0 => Ok(SearchMode::Exact),
            1 => Ok(SearchMode::Hashed {
                probes: narrow(self.probes, MographStatus::BadOption)?,
                rerank: narrow(self.rerank, MographStatus::BadOption)?,
            }),
            _ => Err(MographStatus::BadOption),
        }
    }
    pub(crate) fn from_runtime(m: SearchMode) -> Self {
        match m {
            SearchMode::Exact => MographSearch {
                mode: 0,
                probes: 0,
                rerank: 0,
            },
            SearchMode::Hashed { probes, rerank } => MographSearch {
                mode: 1,
                probes: probes as u32,
                rerank: rerank as u32,
            },
        }
    }
}

/// One pose-search match.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MographMatch {
    /// Global database frame.
    pub frame: u32,
    /// Aligned root-mean-square joint distance, metres.
    pub distance: f32,
}

const _: () = assert!(size_of::<MographMatch>() == size_of::<PoseMatch>());
const _: () = assert!(align_of::<MographMatch>() == align_of::<PoseMatch>());
const _: () = assert!(offset_of!(MographMatch, frame) == offset_of!(PoseMatch, frame));
const _: () = assert!(offset_of!(MographMatch, distance) == offset_of!(PoseMatch, distance));

/// Writes the default hashed search (3 clusters probed, 512 re-ranked) into `*out`.
///
/// # Safety
/// `out` is NULL or points to a writable [`MographSearch`].
#[no_mangle]
pub unsafe extern "C" fn mograph_search_default(out: *mut MographSearch) -> MographStatus {
    done(unsafe { write(out, MographSearch::from_runtime(SearchMode::DEFAULT_HASHED)) })
}

/// Arena bytes [`mograph_pose_search`] needs with `search` (0 for exact search, and for
/// a NULL or invalid `search`).
///
/// # Safety
/// `search` is NULL or points to a readable [`MographSearch`].
#[no_mangle]
pub unsafe extern "C" fn mograph_pose_search_arena_bytes(search: *const MographSearch) -> usize {
    match unsafe { read(search) }.and_then(MographSearch::to_runtime) {
        Ok(m) => PoseSearchJob::arena_bytes(m),
        Err(_) => 0,
    }
}

/// The `out_cap` database frames most like `pose` (`pose_len` floats: x, y, z per joint),
/// best first, into `out`; `*out_count` gets how many were written.
///
/// # Safety
/// Every pointer is NULL or valid for its length: `pose` for `pose_len` floats, `arena`
/// for `arena_len` bytes, `out` for `out_cap` matches, `out_count` for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn mograph_pose_search(
    h: *const MographBlob,
    pose: *const f32,
    pose_len: usize,
    search: *const MographSearch,
    arena: *mut u8,
    arena_len: usize,
    out: *mut MographMatch,
    out_cap: usize,
    out_count: *mut usize,
) -> MographStatus {
    done((|| {
        let blob = unsafe { blob(h) }?;
        let pose = unsafe { points(pose, pose_len) }?;
        let mode = unsafe { read(search) }?.to_runtime()?;
        let arena = unsafe { arena_mem(arena, arena_len) }?;
        unsafe { write(out_count, 0) }?;
        let out = unsafe { out_slice(out.cast::<PoseMatch>(), out_cap) }?;
        let n = PoseSearchJob {
            blob,
            pose,
            mode,
            out,
        }
        .run(&mut Arena::new(arena))?;
        unsafe { write(out_count, n) }
    })())
}
