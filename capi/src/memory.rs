//! Caller pointers to slices, zeroed first so no uninitialized memory is ever seen through
//! a Rust reference; every export checks its pointers through these.

use crate::status::MographStatus;
use core::mem::align_of;

/// Whether `p` is aligned for `T`.
pub(crate) fn aligned<T>(p: *const T) -> bool {
    (p as usize) % align_of::<T>() == 0
}

/// # Safety
/// `p` is NULL or points to `n` readable floats.
pub(crate) unsafe fn points<'a>(p: *const f32, n: usize) -> Result<&'a [[f32; 3]], MographStatus> {
    if p.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(p) {
        return Err(MographStatus::Misaligned);
    }
    if n % 3 != 0 {
        return Err(MographStatus::BadLength);
    }
    // SAFETY: `[f32; 3]` has the alignment of f32; the caller guarantees `n` floats.
    Ok(unsafe { core::slice::from_raw_parts(p.cast::<[f32; 3]>(), n / 3) })
}

/// # Safety
/// `p` is NULL or points to `n` writable floats.
pub(crate) unsafe fn points_mut<'a>(
    p: *mut f32,
    n: usize,
) -> Result<&'a mut [[f32; 3]], MographStatus> {
    let out = unsafe { out_slice(p, n) }?;
    // SAFETY: the first `3 * (n / 3)` floats of `out`, as arrays of the same alignment.
    Ok(unsafe { core::slice::from_raw_parts_mut(out.as_mut_ptr().cast::<[f32; 3]>(), n / 3) })
}

/// A zeroed `&mut [T]` over caller memory (T: plain data whose all-zero bytes are valid).
///
/// # Safety
/// `p` is NULL or points to `n` writable `T`.
pub(crate) unsafe fn out_slice<'a, T: Copy>(
    p: *mut T,
    n: usize,
) -> Result<&'a mut [T], MographStatus> {
    if p.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(p.cast_const()) {
        return Err(MographStatus::Misaligned);
    }
    // SAFETY: the caller guarantees `n` writable T; zero bytes are a valid T for every
    // type this is used with (integers, floats and structs of them).
    unsafe {
        core::ptr::write_bytes(p, 0, n);
        Ok(core::slice::from_raw_parts_mut(p, n))
    }
}

/// # Safety
/// `p` is NULL or points to `n` writable bytes.
pub(crate) unsafe fn arena_mem<'a>(p: *mut u8, n: usize) -> Result<&'a mut [u8], MographStatus> {
    unsafe { out_slice(p, n) }
}

/// # Safety
/// `p` is NULL or points to a readable `T`.
pub(crate) unsafe fn read<T: Copy>(p: *const T) -> Result<T, MographStatus> {
    if p.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(p) {
        return Err(MographStatus::Misaligned);
    }
    // SAFETY: non-null, aligned, readable by the caller's guarantee.
    Ok(unsafe { p.read() })
}

/// # Safety
/// `p` is NULL or points to a writable `T`.
pub(crate) unsafe fn write<T>(p: *mut T, v: T) -> Result<(), MographStatus> {
    if p.is_null() {
        return Err(MographStatus::NullPointer);
    }
    if !aligned(p.cast_const()) {
        return Err(MographStatus::Misaligned);
    }
    // SAFETY: non-null, aligned, writable by the caller's guarantee.
    unsafe { p.write(v) };
    Ok(())
}

pub(crate) fn narrow<T: TryFrom<u32>>(v: u32, what: MographStatus) -> Result<T, MographStatus> {
    T::try_from(v).map_err(|_| what)
}

pub(crate) fn done(r: Result<(), MographStatus>) -> MographStatus {
    match r {
        Ok(()) => MographStatus::Ok,
        Err(s) => s,
    }
}
