//! Rotations (blobs built with the rotations section): the source skeleton, its frames,
//! a character's pose as a query, and a path into joint rotations.

use crate::blob::{blob, MographBlob};
use crate::memory::{aligned, arena_mem, done, out_slice, points, points_mut, read};
use crate::path::{plan_of, MographPath};
use crate::restore::MographRestoreOptions;
use crate::status::MographStatus;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::Arena;

// Named in doc comments only.
#[cfg(doc)]
use crate::restore::mograph_restore;

/// Source-skeleton joints of the blob's rotations section (0 when it has none, or `h` is
/// NULL).
///
/// # Safety
/// `h` is NULL or a handle.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_source_joints(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }
        .ok()
        .and_then(|b| b.rotations())
        .map_or(0, |r| r.joints() as u32)
}

/// Translations per frame of [`mograph_restore_rotations`]' output: the root's, then one
/// per animated joint (0 when the blob has no rotations).
///
/// # Safety
/// `h` is NULL or a handle.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_translation_slots(h: *const MographBlob) -> u32 {
    unsafe { blob(h) }
        .ok()
        .and_then(|b| b.rotations())
        .map_or(0, |r| r.translation_slots() as u32)
}

/// Writes the source skeleton: `parents[0..source_joints]` (-1 for the root) and
/// `offsets[0..3 * source_joints]` (rest offset from the parent, metres, of the first
/// take; see [`mograph_blob_rest_offsets`] for the others). Either output
/// may be NULL to skip it.
///
/// # Safety
/// `h` is NULL or a handle; `parents` is NULL or `parents_cap` writable `int32_t`;
/// `offsets` is NULL or `offsets_cap` writable floats.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_source_skeleton(
    h: *const MographBlob,
    parents: *mut i32,
    parents_cap: usize,
    offsets: *mut f32,
    offsets_cap: usize,
) -> MographStatus {
    done((|| {
        let b = unsafe { blob(h) }?;
        let r = b.rotations().ok_or(MographStatus::BadOption)?;
        let sk = r.skeleton();
        let n = sk.joints();
        if !parents.is_null() {
            let out = unsafe { out_slice(parents, parents_cap) }?;
            let out = out.get_mut(..n).ok_or(MographStatus::OutputTooSmall)?;
            for (j, o) in out.iter_mut().enumerate() {
                *o = sk.parent(j).map_or(-1, |p| p as i32);
            }
        }
        if !offsets.is_null() {
            let out = unsafe { points_mut(offsets, offsets_cap) }?;
            let out = out.get_mut(..n).ok_or(MographStatus::OutputTooSmall)?;
            for (j, o) in out.iter_mut().enumerate() {
                *o = sk.offset(j).ok_or(MographStatus::OutOfRange)?;
            }
        }
        Ok(())
    })())
}

/// Writes database frame `frame` as the source skeleton plays it: `rotations[0..4 *
/// source_joints]` (local `w, x, y, z`, the root's in the world) and `translations[0..3 *
/// translation_slots]` (the root's, then each animated joint's local one; metres). Either
/// output may be NULL to skip it. [`mograph_source_pose`] of the two gives the frame's pose
/// back (to the blob's quantization).
///
/// # Safety
/// `h` is NULL or a handle; `rotations` is NULL or `rotations_cap` writable floats,
/// `translations` NULL or `translations_cap`.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_frame_rotations(
    h: *const MographBlob,
    frame: u32,
    rotations: *mut f32,
    rotations_cap: usize,
    translations: *mut f32,
    translations_cap: usize,
) -> MographStatus {
    done((|| {
        let b = unsafe { blob(h) }?;
        let r = b.rotations().ok_or(MographStatus::BadOption)?;
        let f = frame as usize;
        if f >= b.frames() {
            return Err(MographStatus::OutOfRange);
        }
        if !rotations.is_null() {
            let out = unsafe { out_slice(rotations, rotations_cap) }?;
            let n = r.joints();
            let out = out
                .get_mut(..n.saturating_mul(4))
                .ok_or(MographStatus::OutputTooSmall)?;
            for (j, o) in out.chunks_exact_mut(4).enumerate() {
                let q = r.rotation(f, j).ok_or(MographStatus::OutOfRange)?;
                // Not `copy_from_slice`, whose length check would be a panic path.
                if let Ok(o) = <&mut [f32; 4]>::try_from(o) {
                    *o = q;
                }
            }
        }
        if !translations.is_null() {
            let out = unsafe { points_mut(translations, translations_cap) }?;
            let out = out
                .get_mut(..r.translation_slots())
                .ok_or(MographStatus::OutputTooSmall)?;
            for (k, o) in out.iter_mut().enumerate() {
                *o = r.translation(f, k).ok_or(MographStatus::OutOfRange)?;
            }
        }
        Ok(())
    })())
}

/// Writes `offsets[0..3 * source_joints]`: the rest offsets (metres) of the take that
/// holds database frame `frame`. Takes of different performers share one hierarchy but
/// may have their own bone lengths; a result is drawn on its first segment's take's
/// (`path.segments[0].first`). [`mograph_blob_source_skeleton`] gives the first take's.
///
/// # Safety
/// `h` is NULL or a handle; `offsets` is NULL or `offsets_cap` writable floats.
#[no_mangle]
pub unsafe extern "C" fn mograph_blob_rest_offsets(
    h: *const MographBlob,
    frame: u32,
    offsets: *mut f32,
    offsets_cap: usize,
) -> MographStatus {
    done((|| {
        let b = unsafe { blob(h) }?;
        let r = b.rotations().ok_or(MographStatus::BadOption)?;
        let set = b.rest_offset_set(frame).ok_or(MographStatus::OutOfRange)?;
        let sk = r.skeleton();
        let out = unsafe { points_mut(offsets, offsets_cap) }?;
        let out = out
            .get_mut(..sk.joints())
            .ok_or(MographStatus::OutputTooSmall)?;
        for (j, o) in out.iter_mut().enumerate() {
            *o = sk.offset_in(set, j).ok_or(MographStatus::OutOfRange)?;
        }
        Ok(())
    })())
}

/// A character's pose into the canonical query pose the searches take: forward
/// kinematics of the source skeleton from `rotations` (`4 * source_joints` floats: each
/// joint's local rotation `w, x, y, z`, the root's in the world) and `translations`
/// (`3 * translation_slots` floats: the root's translation, then each animated joint's
/// local one; metres, Y up, on the blob's floor), on the bone lengths of the take that
/// holds database frame `frame` (0: the first take's), then each canonical joint as the
/// builder picked it. Writes `blob_joints` points (`3 * blob_joints` floats) to `out`;
/// pass the same rotations to [`mograph_restore_rotations`] as `start_rotations`. No arena.
///
/// # Safety
/// Every pointer is NULL or valid for its length.
#[no_mangle]
pub unsafe extern "C" fn mograph_source_pose(
    h: *const MographBlob,
    rotations: *const f32,
    rotations_len: usize,
    translations: *const f32,
    translations_len: usize,
    frame: u32,
    out: *mut f32,
    out_len: usize,
) -> MographStatus {
    done((|| {
        let blob = unsafe { blob(h) }?;
        let rotations = unsafe { quats(rotations, rotations_len) }?;
        let translations = unsafe { points(translations, translations_len) }?;
        blob.rotations().ok_or(MographStatus::BadOption)?;
        let offset_set = blob
            .rest_offset_set(frame)
            .ok_or(MographStatus::OutOfRange)?;
        if out_len % 3 != 0 {
            return Err(MographStatus::BadLength);
        }
        let out = unsafe { points_mut(out, out_len) }?;
        mograph_runtime::rotations::SourcePoseJob {
            blob,
            rotations,
            translations,
            offset_set,
            out,
        }
        .run()?;
        Ok(())
    })())
}

/// Arena bytes [`mograph_restore_rotations`] needs to turn `path` into `frames` frames (0
/// for NULL or a blob without rotations).
///
/// # Safety
/// `h` is NULL or a handle; `path` is NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn mograph_rotation_restore_arena_bytes(
    h: *const MographBlob,
    path: *const MographPath,
    frames: u32,
) -> usize {
    let r = (|| {
        let b = unsafe { blob(h) }?;
        b.rotations().ok_or(MographStatus::BadOption)?;
        let p = plan_of(&unsafe { read(path) }?);
        Ok::<_, MographStatus>(mograph_runtime::rotations::RotationRestoreJob::arena_bytes(
            b,
            p.frames() as usize,
            frames as usize,
        ))
    })();
    r.unwrap_or(0)
}

/// Quaternions `[w, x, y, z]` from caller floats (`n` a multiple of 4).
///
/// # Safety
/// `p` is NULL or points to `n` readable floats.
unsafe fn quats<'a>(p: *const f32, n: usize) -> Result<&'a [[f32; 4]], MographStatus> {
    if p.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(p) {
        return Err(MographStatus::Misaligned);
    }
    if n % 4 != 0 {
        return Err(MographStatus::BadLength);
    }
    // SAFETY: `[f32; 4]` has the alignment of f32; the caller guarantees `n` floats.
    Ok(unsafe { core::slice::from_raw_parts(p.cast::<[f32; 4]>(), n / 4) })
}

/// Turns `path` into the source skeleton's local rotations: `out_rotations` receives
/// `frames * source_joints` quaternions `w, x, y, z` (`4 * source_joints` floats per
/// frame) and `out_translations` `frames * translation_slots` points (the root's
/// translation, then each animated joint's local one, metres), where `frames =
/// out_translations_len / (3 * translation_slots)` (at least 2). `start` and `end` are
/// the same canonical poses given to [`mograph_restore`] (`end` NULL for a prediction);
/// `start_rotations` / `end_rotations` (`4 * source_joints` floats each, or NULL) are
/// met when given. `options` may be NULL for the defaults.
///
/// # Safety
/// Every pointer is NULL or valid for its length.
#[no_mangle]
pub unsafe extern "C" fn mograph_restore_rotations(
    h: *const MographBlob,
    path: *const MographPath,
    start: *const f32,
    end: *const f32,
    pose_len: usize,
    start_rotations: *const f32,
    end_rotations: *const f32,
    rotations_len: usize,
    options: *const MographRestoreOptions,
    arena: *mut u8,
    arena_len: usize,
    out_rotations: *mut f32,
    out_rotations_len: usize,
    out_translations: *mut f32,
    out_translations_len: usize,
) -> MographStatus {
    done((|| {
        let blob = unsafe { blob(h) }?;
        let plan = plan_of(&unsafe { read(path) }?);
        let start = unsafe { points(start, pose_len) }?;
        let end = if end.is_null() {
            None
        } else {
            Some(unsafe { points(end, pose_len) }?)
        };
        let start_rotations = if start_rotations.is_null() {
            None
        } else {
            Some(unsafe { quats(start_rotations, rotations_len) }?)
        };
        let end_rotations = if end_rotations.is_null() {
            None
        } else {
            Some(unsafe { quats(end_rotations, rotations_len) }?)
        };
        let options = if options.is_null() {
            RestoreOptions::default()
        } else {
            unsafe { read(options) }?.to_runtime()?
        };
        let arena = unsafe { arena_mem(arena, arena_len) }?;
        if out_rotations_len % 4 != 0 || out_translations_len % 3 != 0 {
            return Err(MographStatus::BadLength);
        }
        let rot = unsafe { out_slice(out_rotations, out_rotations_len) }?;
        // SAFETY: the floats of `rot` as arrays of four, same alignment.
        let rot = unsafe {
            core::slice::from_raw_parts_mut(rot.as_mut_ptr().cast::<[f32; 4]>(), rot.len() / 4)
        };
        let tr = unsafe { points_mut(out_translations, out_translations_len) }?;
        mograph_runtime::rotations::RotationRestoreJob {
            blob,
            plan: &plan,
            start,
            end,
            start_rotations,
            end_rotations,
            options,
            out_rotations: rot,
            out_translations: tr,
        }
        .run(&mut Arena::new(arena))?;
        Ok(())
    })())
}
