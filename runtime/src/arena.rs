//! The query arena: typed scratch slices carved out of one caller-owned `&mut [u8]`.
//!
//! Every query takes its working memory from here; nothing is allocated. [`ArenaPlan`]
//! adds up the same requests without memory, so the runtime can tell a caller how many
//! bytes a query needs before it runs (the figure includes worst-case alignment padding).

use crate::error::Error;
use bytemuck::{Pod, Zeroable};

/// Carves zeroed, aligned, typed slices off the front of a byte buffer.
pub struct Arena<'a> {
    rest: &'a mut [u8],
    used: usize,
    capacity: usize,
}

impl<'a> Arena<'a> {
    /// An arena over `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        let capacity = buf.len();
        Arena {
            rest: buf,
            used: 0,
            capacity,
        }
    }

    /// Bytes handed out so far, padding included.
    pub fn used(&self) -> usize {
        self.used
    }

    /// Total bytes of the buffer.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// A zeroed slice of `n` values of `T`, or [`Error::ArenaTooSmall`].
    pub fn take<T: Pod>(&mut self, n: usize) -> Result<&'a mut [T], Error> {
        let size = core::mem::size_of::<T>();
        let pad = self.rest.as_ptr().align_offset(core::mem::align_of::<T>());
        let bytes = n.checked_mul(size).ok_or(Error::ArenaTooSmall {
            needed: usize::MAX,
            given: self.capacity,
        })?;
        let total = pad.checked_add(bytes).ok_or(Error::ArenaTooSmall {
            needed: usize::MAX,
            given: self.capacity,
        })?;
        if total > self.rest.len() {
            return Err(Error::ArenaTooSmall {
                needed: self.used.saturating_add(total),
                given: self.capacity,
            });
        }
        let rest = core::mem::take(&mut self.rest);
        let (head, tail) = rest.split_at_mut(total);
        self.rest = tail;
        self.used = self.used.saturating_add(total);
        let (_, body) = head.split_at_mut(pad);
        body.fill(0);
        bytemuck::try_cast_slice_mut(body).map_err(|_| Error::ArenaTooSmall {
            needed: self.used,
            given: self.capacity,
        })
    }

    /// A zeroed slice of at most `n` values of `T`: as many as the rest of the buffer
    /// holds (possibly none). For optional working memory, such as a cache that only
    /// makes a query faster.
    pub fn take_up_to<T: Pod>(&mut self, n: usize) -> &'a mut [T] {
        let size = core::mem::size_of::<T>().max(1);
        let pad = self.rest.as_ptr().align_offset(core::mem::align_of::<T>());
        let fit = self
            .rest
            .len()
            .checked_sub(pad)
            .and_then(|room| room.checked_div(size))
            .unwrap_or(0)
            .min(n);
        // `fit` values plus the padding fit by construction, so `take` cannot fail here.
        self.take::<T>(fit).unwrap_or_default()
    }
}

/// Adds up arena requests without memory: `bytes()` is enough for the same sequence of
/// [`Arena::take`] calls at any buffer address.
#[derive(Clone, Copy, Debug, Default)]
pub struct ArenaPlan {
    bytes: usize,
}

impl ArenaPlan {
    /// Records a request for `n` values of `T` (with worst-case padding).
    pub fn take<T: Pod + Zeroable>(&mut self, n: usize) -> &mut Self {
        let size = core::mem::size_of::<T>();
        let worst = n
            .saturating_mul(size)
            .saturating_add(core::mem::align_of::<T>().saturating_sub(1));
        self.bytes = self.bytes.saturating_add(worst);
        self
    }

    /// Total bytes.
    pub fn bytes(&self) -> usize {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_covers_takes_at_any_alignment() {
        let mut storage = [0u8; 256];
        for start in 0..8 {
            let mut plan = ArenaPlan::default();
            plan.take::<u8>(3).take::<u32>(5).take::<u64>(2);
            let buf = &mut storage[start..start + plan.bytes()];
            let mut a = Arena::new(buf);
            let x = a.take::<u8>(3).unwrap();
            x[2] = 1;
            let y = a.take::<u32>(5).unwrap();
            y[4] = 7;
            let z = a.take::<u64>(2).unwrap();
            z[1] = 9;
            assert!(a.used() <= plan.bytes());
        }
    }

    #[test]
    fn take_up_to_gives_what_fits() {
        let mut storage = [0u8; 64];
        let mut a = Arena::new(&mut storage[1..]);
        assert_eq!(a.take::<u8>(2).unwrap().len(), 2);
        // 61 bytes left, the first 1 to 4 of them padding for u32.
        let x = a.take_up_to::<u32>(1000);
        assert!((14..=15).contains(&x.len()), "{}", x.len());
        assert!(x.iter().all(|v| *v == 0));
        assert!(a.take_up_to::<u64>(10).is_empty());
        let mut storage = [0u8; 64];
        let mut a = Arena::new(&mut storage);
        assert_eq!(a.take_up_to::<u8>(10).len(), 10);
        assert_eq!(a.take_up_to::<u8>(100).len(), 54);
    }

    #[test]
    fn too_small_is_an_error() {
        let mut storage = [0u8; 16];
        let mut a = Arena::new(&mut storage);
        assert!(matches!(
            a.take::<u32>(100),
            Err(Error::ArenaTooSmall { .. })
        ));
        assert!(a.take::<u8>(8).is_ok());
        assert!(a.take::<u64>(usize::MAX / 4).is_err());
    }
}
