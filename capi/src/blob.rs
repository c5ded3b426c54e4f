//! The blob handle: opening caller bytes and reading what the blob holds.

use crate::memory::{aligned, out_slice, points_mut};
use crate::status::MographStatus;
use crate::MOGRAPH_BLOB_STORAGE_WORDS;
use core::mem::{align_of, size_of};
use mograph_runtime::Blob;

/// An open blob: a validated view of caller bytes. Opaque; lives in caller memory of
/// [`mograph_blob_size`] bytes aligned to [`mograph_blob_align`] (a
/// [`MographBlobStorage`] always fits). Needs no closing; it is valid while the blob
/// bytes and the handle memory are.
pub struct MographBlob {
    blob: Blob<'static>,
}

/// Caller-side storage that always fits a [`MographBlob`] (checked at compile time).
#[repr(C)]
pub struct MographBlobStorage {
    /// Opaque.
    pub opaque: [u64; MOGRAPH_BLOB_STORAGE_WORDS],
}

const _: () = assert!(size_of::<MographBlob>() <= size_of::<MographBlobStorage>());
const _: () = assert!(align_of::<MographBlob>() <= align_of::<MographBlobStorage>());

/// Bytes a [`MographBlob`] handle needs.
#[no_mangle]
pub extern "C" fn mograph_blob_size() -> usize {
    size_of::<MographBlob>()
}

/// Alignment a [`MographBlob`] handle needs.
#[no_mangle]
pub extern "C" fn mograph_blob_align() -> usize {
    align_of::<MographBlob>()
}

/// Validates `len` bytes at `bytes` as a blob and writes a handle into `mem`
/// (`mem_len` bytes, at least [`mograph_blob_size`], aligned to [`mograph_blob_align`]).
/// On success `*out` points at the handle (it equals `mem`). The bytes are borrowed, not
/// copied. A corrupted or hostile blob gives a `MOGRAPH_STATUS_BLOB_*` code.
///
/// # Safety
/// `bytes` must point to `len` readable bytes and `mem` to `mem_len` writable bytes, and
/// both must stay valid and unchanged for as long as the handle is used.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_open(
    bytes: *const u8,
    len: usize,
    mem: *mut core::ffi::c_void,
    mem_len: usize,
    out: *mut *const MographBlob,
) -> MographStatus {
    if bytes.is_null() || mem.is_null() || out.is_null() {
        return MographStatus::NullPointer;
    }
    let handle = mem.cast::<MographBlob>();
    if !aligned(handle.cast_const()) || !aligned(out.cast_const()) {
        return MographStatus::Misaligned;
    }
    if mem_len < size_of::<MographBlob>() {
        return MographStatus::BadLength;
    }
    // SAFETY: the caller guarantees `len` readable bytes that outlive the handle.
    let data: &'static [u8] = unsafe { core::slice::from_raw_parts(bytes, len) };
    match Blob::open(data) {
        Ok(blob) => {
            // SAFETY: `handle` is non-null, aligned and has room (checked above).
            unsafe {
                handle.write(MographBlob { blob });
                out.write(handle);
            }
            MographStatus::Ok
        }
        Err(e) => e.into(),
    }
}

/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
pub(crate) unsafe fn blob<'a>(h: *const MographBlob) -> Result<&'a Blob<'static>, MographStatus> {
    if h.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(h) {
        return Err(MographStatus::Misaligned);
    }
    // SAFETY: the caller passes a handle that mograph_blob_open wrote.
    Ok(unsafe { &(*h).blob })
}

/// Joints per pose (0 for a NULL handle).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_joints(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }.map_or(0, |b| b.joints() as u32)
}

/// Frames in the database (0 for a NULL handle).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_frames(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }.map_or(0, |b| b.frames() as u32)
}

/// Graph nodes (0 for a NULL handle).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_nodes(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }.map_or(0, |b| b.nodes() as u32)
}

/// Frames per second (0 for a NULL handle).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_fps(h: *const MographBlob) -> f32 {
    unsafe { blob(h) }.map_or(0.0, |b| b.fps())
}

/// The height (metres, Y up) the builder moved every take's standing ankles to, so that
/// all takes share one floor; NaN when the takes kept their recorded heights (built with
/// `--keep-heights`) or for a NULL handle. Poses a host passes in belong on this floor.
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_floor_height(h: *const MographBlob) -> f32 {
    unsafe { blob(h) }
        .ok()
        .and_then(|b| b.floor_height())
        .unwrap_or(f32::NAN)
}

/// Sequences (takes) in the database (0 for a NULL handle).
///
/// # Safety
/// `h` is NULL or a handle from [`mograph_blob_open`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_sequences(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }.map_or(0, |b| b.sequence_count() as u32)
}

/// One sequence (take) of the database.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MographSequence {
    /// First global frame.
    pub first_frame: u32,
    /// Frames.
    pub frames: u32,
    /// First graph node.
    pub first_node: u32,
    /// Graph nodes.
    pub nodes: u32,
}

/// Writes sequence `index` into `*out`.
///
/// # Safety
/// `h` is NULL or a handle; `out` is NULL or points to a writable [`MographSequence`].
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_sequence(
    h: *const MographBlob,
    index: u32,
    out: *mut MographSequence,
) -> MographStatus {
    let b = match unsafe { blob(h) } {
        Ok(b) => b,
        Err(s) => return s,
    };
    if out.is_null() {
        return MographStatus::NullPointer;
    }
    if !aligned(out.cast_const()) {
        return MographStatus::Misaligned;
    }
    let Some(s) = b.sequence(index as usize) else {
        return MographStatus::OutOfRange;
    };
    // SAFETY: checked non-null and aligned; the caller guarantees it is writable.
    unsafe {
        out.write(MographSequence {
            first_frame: s.first_frame,
            frames: s.frames,
            first_node: s.first_node,
            nodes: s.nodes,
        })
    };
    MographStatus::Ok
}

/// Writes each joint's parent index into `out[0..joints]` (-1 for the root).
///
/// # Safety
/// `h` is NULL or a handle; `out` is NULL or points to `cap` writable `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_parents(
    h: *const MographBlob,
    out: *mut i32,
    cap: usize,
) -> MographStatus {
    let b = match unsafe { blob(h) } {
        Ok(b) => b,
        Err(s) => return s,
    };
    let out = match unsafe { out_slice(out, cap) } {
        Ok(o) => o,
        Err(s) => return s,
    };
    let Some(out) = out.get_mut(..b.joints()) else {
        return MographStatus::OutputTooSmall;
    };
    for (j, o) in out.iter_mut().enumerate() {
        *o = b.parent(j).map_or(-1, |p| p as i32);
    }
    MographStatus::Ok
}

/// Writes database frame `frame`'s global joint positions (x, y, z per joint, metres,
/// Y up) into `out` (`out_len` floats, at least `3 * joints`).
///
/// # Safety
/// `h` is NULL or a handle; `out` is NULL or points to `out_len` writable floats.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_pose(
    h: *const MographBlob,
    frame: u32,
    out: *mut f32,
    out_len: usize,
) -> MographStatus {
    let b = match unsafe { blob(h) } {
        Ok(b) => b,
        Err(s) => return s,
    };
    let out = match unsafe { points_mut(out, out_len) } {
        Ok(o) => o,
        Err(s) => return s,
    };
    if (frame as usize) >= b.frames() {
        return MographStatus::OutOfRange;
    }
    if out.len() < b.joints() {
        return MographStatus::OutputTooSmall;
    }
    match b.pose(frame as usize, out) {
        Some(()) => MographStatus::Ok,
        None => MographStatus::OutOfRange,
    }
}
