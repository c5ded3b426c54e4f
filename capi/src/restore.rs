//! Restore: a path into joint positions, frame by frame.

use crate::blob::{blob, MographBlob};
use crate::memory::{arena_mem, done, narrow, points, points_mut, read, write};
use crate::path::{plan_of, MographPath};
use crate::status::MographStatus;
use mograph_runtime::restore::{RestoreJob, RestoreOptions, Transition};
use mograph_runtime::Arena;

// Named in doc comments only.
#[cfg(doc)]
use crate::rotations::mograph_restore_rotations;

/// Options of a restore (every field 4 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MographRestoreOptions {
    /// Frames over which a jump's (and the start/end) offset fades out (<= 65535).
    pub blend: u32,
    /// Gaussian smoothing sigma in frames (0 disables smoothing).
    pub smooth_sigma: f32,
    /// Smoothing kernel radius in frames (at most 16).
    pub smooth_radius: u32,
    /// How jumps are bridged: 0 the blob's transition network when it has one (else the
    /// blend), 1 the network (an error without one), 2 the blend.
    pub transition: u32,
    /// Foot locking: 1 holds planted feet still and fixes the legs by two-bone IK (the
    /// default; needs the blob's leg chains), 0 leaves the feet as restored.
    pub foot_lock: u32,
    /// A foot is down while its ankle is less than this many metres above its rest height.
    pub contact_height: f32,
    /// A down foot is planted while its ankle moves slower than this (m/s, horizontal).
    pub contact_speed: f32,
    /// Frames over which a lock blends in and out (<= 65535).
    pub lock_blend: u32,
    /// Contacts needing a larger correction than this (metres) are left as restored.
    pub lock_radius: f32,
    /// With `foot_lock`, 1 also locks the feet of [`mograph_restore_rotations`] (its hip,
    /// knee and ankle rotations follow the lock); 0 (the default) leaves the rotations as
    /// restored.
    pub foot_lock_rotations: u32,
    /// Fastest (rad/s) the lock may turn a knee away from its animated bend (default 2;
    /// the rotation lock turns at most 1). INFINITY for no limit; must be above 0.
    pub knee_rate: f32,
    /// 1 meets a completion's end pose where it stands and the way it faces, bending the
    /// whole motion towards it; 0 (the default) meets its posture where the motion
    /// arrives. Both restores take it; prediction has no end pose.
    pub place_end: u32,
}

impl MographRestoreOptions {
    pub(crate) fn from_runtime(o: &RestoreOptions) -> Self {
        MographRestoreOptions {
            blend: o.blend as u32,
            smooth_sigma: o.smooth_sigma,
            smooth_radius: o.smooth_radius as u32,
            transition: match o.transition {
                Transition::Auto => 0,
                Transition::Network => 1,
                Transition::Blend => 2,
            },
            foot_lock: o.foot_lock as u32,
            contact_height: o.contact_height,
            contact_speed: o.contact_speed,
            lock_blend: o.lock_blend as u32,
            lock_radius: o.lock_radius,
            foot_lock_rotations: o.foot_lock_rotations as u32,
            knee_rate: o.knee_rate,
            place_end: o.place_end as u32,
        }
    }
    pub(crate) fn to_runtime(self) -> Result<RestoreOptions, MographStatus> {
        let bad = MographStatus::BadOption;
        Ok(RestoreOptions {
            blend: narrow(self.blend, bad)?,
            smooth_sigma: self.smooth_sigma,
            smooth_radius: narrow(self.smooth_radius, bad)?,
            transition: match self.transition {
                0 => Transition::Auto,
                1 => Transition::Network,
                2 => Transition::Blend,
                _ => return Err(bad),
            },
            foot_lock: match self.foot_lock {
                0 => false,
                1 => true,
                _ => return Err(bad),
            },
            contact_height: self.contact_height,
            contact_speed: self.contact_speed,
            lock_blend: narrow(self.lock_blend, bad)?,
            lock_radius: self.lock_radius,
            foot_lock_rotations: match self.foot_lock_rotations {
                0 => false,
                1 => true,
                _ => return Err(bad),
            },
            knee_rate: self.knee_rate,
            place_end: match self.place_end {
                0 => false,
                1 => true,
                _ => return Err(bad),
            },
        })
    }
}

/// Writes the default restore options into `*out`.
///
/// # Safety
/// `out` is NULL or points to a writable [`MographRestoreOptions`].
#[no_mangle]
pub unsafe extern "C" fn mograph_restore_options_default(
    out: *mut MographRestoreOptions,
) -> MographStatus {
    let o = MographRestoreOptions::from_runtime(&RestoreOptions::default());
    done(unsafe { write(out, o) })
}

/// Arena bytes [`mograph_restore`] needs to turn `path` into `frames` frames (0 for NULL).
///
/// # Safety
/// `h` is NULL or a handle; `path` is NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn mograph_restore_arena_bytes(
    h: *const MographBlob,
    path: *const MographPath,
    frames: u32,
) -> usize {
    let r = (|| {
        let b = unsafe { blob(h) }?;
        let p = plan_of(&unsafe { read(path) }?);
        Ok::<_, MographStatus>(RestoreJob::arena_bytes(
            b,
            p.frames() as usize,
            frames as usize,
        ))
    })();
    r.unwrap_or(0)
}

/// Turns `path` into frames of joint positions: `out_len / (3 * joints)` frames (at
/// least 2), frame-major, x, y, z per joint. The motion starts exactly on `start` and,
/// when `end` is not NULL, ends on `end` up to a floor transform (completion); pass
/// `end` = NULL for a prediction. `options` may be NULL for the defaults.
///
/// # Safety
/// Every pointer is NULL or valid for its length (`start`/`end`: `pose_len` floats;
/// `out`: `out_len` floats).
#[no_mangle]
pub unsafe extern "C" fn mograph_restore(
    h: *const MographBlob,
    path: *const MographPath,
    start: *const f32,
    end: *const f32,
    pose_len: usize,
    options: *const MographRestoreOptions,
    arena: *mut u8,
    arena_len: usize,
    out: *mut f32,
    out_len: usize,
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
        let options = if options.is_null() {
            RestoreOptions::default()
        } else {
            unsafe { read(options) }?.to_runtime()?
        };
        let arena = unsafe { arena_mem(arena, arena_len) }?;
        let j3 = blob.joints() * 3;
        if j3 == 0 || out_len % j3 != 0 {
            return Err(MographStatus::BadLength);
        }
        let out = unsafe { points_mut(out, out_len) }?;
        RestoreJob {
            blob,
            plan: &plan,
            start,
            end,
            options,
            out,
        }
        .run(&mut Arena::new(arena))?;
        Ok(())
    })())
}
