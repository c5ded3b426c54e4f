//! Zero-copy little-endian array views over borrowed bytes.
//!
//! Sections are read in place. Elements are decoded with `from_le_bytes` on access, so a
//! blob works at any address (an `include_bytes!` array has alignment 1) and on any host
//! endianness; out-of-range access returns `None`, never panics.

use core::marker::PhantomData;

/// A fixed-size scalar stored little-endian.
pub trait LeScalar: Copy + 'static {
    /// Bytes per element.
    const SIZE: usize;
    /// Decode from exactly `SIZE` bytes.
    fn read(bytes: &[u8]) -> Self;
}

macro_rules! le_scalar {
    ($($t:ty),*) => {$(
        impl LeScalar for $t {
            const SIZE: usize = core::mem::size_of::<$t>();
            #[inline]
            fn read(bytes: &[u8]) -> Self {
                // Callers hand in exactly SIZE bytes; anything else reads as 0 rather
                // than through `copy_from_slice`'s length check, a panic path.
                match <[u8; core::mem::size_of::<$t>()]>::try_from(bytes) {
                    Ok(b) => <$t>::from_le_bytes(b),
                    Err(_) => 0 as $t,
                }
            }
        }
    )*};
}
le_scalar!(u8, u16, i16, u32, u64, i32, f32);

/// A borrowed array of `T` stored little-endian.
#[derive(Clone, Copy)]
pub struct LeSlice<'a, T> {
    bytes: &'a [u8],
    _t: PhantomData<T>,
}

impl<'a, T: LeScalar> LeSlice<'a, T> {
    /// View `bytes` as an array; a trailing partial element is ignored (validation
    /// checks section lengths exactly before views are made).
    pub fn new(bytes: &'a [u8]) -> Self {
        LeSlice {
            bytes,
            _t: PhantomData,
        }
    }

    /// An empty view.
    pub fn empty() -> Self {
        Self::new(&[])
    }

    /// Number of elements.
    #[inline]
    pub fn len(&self) -> usize {
        // Every `LeScalar` has a non-zero size.
        self.bytes.len().checked_div(T::SIZE).unwrap_or(0)
    }

    /// True when there are no elements.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Element `i`, or `None` past the end.
    #[inline]
    pub fn get(&self, i: usize) -> Option<T> {
        let start = i.checked_mul(T::SIZE)?;
        let end = start.checked_add(T::SIZE)?;
        self.bytes.get(start..end).map(T::read)
    }

    /// Elements `[start, end)` as a sub-view, or `None` when out of range.
    pub fn slice(&self, start: usize, end: usize) -> Option<LeSlice<'a, T>> {
        let a = start.checked_mul(T::SIZE)?;
        let b = end.checked_mul(T::SIZE)?;
        self.bytes.get(a..b).map(LeSlice::new)
    }

    /// The underlying little-endian bytes.
    pub(crate) fn as_bytes(&self) -> &'a [u8] {
        self.bytes
    }

    /// Iterate over all elements.
    pub fn iter(&self) -> impl Iterator<Item = T> + 'a {
        self.bytes.chunks_exact(T::SIZE).map(T::read)
    }
}
