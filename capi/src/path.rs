//! Paths: what completion and prediction find and restore plays.

use crate::memory::read;
use crate::MOGRAPH_MAX_SEGMENTS;
use core::mem::{align_of, offset_of, size_of};
use mograph_runtime::search::{PathPlan, Segment};

// Named in doc comments only.
#[cfg(doc)]
use crate::restore::mograph_restore;

/// A run of consecutive database frames `[first, last]` of one take.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MographSegment {
    /// First global frame.
    pub first: u32,
    /// Last global frame (inclusive).
    pub last: u32,
}

/// A path found by completion or prediction: `segments[0..count]` played one after
/// another, a jump between each (`count - 1` jumps). Pass it to [`mograph_restore`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MographPath {
    /// The segments; `segments[0..count]` are used.
    pub segments: [MographSegment; MOGRAPH_MAX_SEGMENTS],
    /// Segments used (jumps + 1).
    pub count: u32,
    /// Total cost: match costs at both ends, transition costs, duration mismatch.
    pub cost: f32,
}

// The runtime writes paths straight into caller memory: the layouts must be identical.
const _: () = assert!(size_of::<MographPath>() == size_of::<PathPlan>());
const _: () = assert!(align_of::<MographPath>() == align_of::<PathPlan>());
const _: () = assert!(offset_of!(MographPath, segments) == offset_of!(PathPlan, segments));
const _: () = assert!(offset_of!(MographPath, count) == offset_of!(PathPlan, count));
const _: () = assert!(offset_of!(MographPath, cost) == offset_of!(PathPlan, cost));
const _: () = assert!(size_of::<MographSegment>() == size_of::<Segment>());
const _: () = assert!(offset_of!(MographSegment, first) == offset_of!(Segment, first));
const _: () = assert!(offset_of!(MographSegment, last) == offset_of!(Segment, last));

pub(crate) fn plan_of(p: &MographPath) -> PathPlan {
    let mut plan = PathPlan {
        count: p.count,
        cost: p.cost,
        ..PathPlan::default()
    };
    for (d, s) in plan.segments.iter_mut().zip(p.segments.iter()) {
        *d = Segment {
            first: s.first,
            last: s.last,
        };
    }
    plan
}

/// Jumps a path takes (`count - 1`; 0 for NULL).
///
/// # Safety
/// `p` is NULL or points to a readable [`MographPath`].
#[no_mangle]
pub unsafe extern "C" fn mograph_path_jumps(p: *const MographPath) -> u32 {
    unsafe { read(p) }.map_or(0, |p| plan_of(&p).jumps())
}

/// Database frames a path plays before retiming (0 for NULL).
///
/// # Safety
/// `p` is NULL or points to a readable [`MographPath`].
#[no_mangle]
pub unsafe extern "C" fn mograph_path_frames(p: *const MographPath) -> u32 {
    unsafe { read(p) }.map_or(0, |p| plan_of(&p).frames())
}
