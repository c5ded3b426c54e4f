//! The optional `leg_chains` section: which joints form each leg, for foot locking.
//!
//! Layout: one 12-byte record per leg, at most [`MAX_LEGS`]:
//!
//! ```text
//! u16 hip, u16 knee, u16 ankle, u16 reserved (0), f32 rest_height (metres, Y up)
//! ```
//!
//! `parent(knee) == hip` and `parent(ankle) == knee` (a real two-bone chain), every index
//! is a joint of the blob, no ankle is listed twice and the rest height (the builder uses
//! the 5th percentile of the ankle's height over the database) is finite and within
//! [`MAX_COORD`]. The joints below an ankle (toes, if the skeleton has them) are not
//! stored: they are the ankle's descendants, read from the joint parents.
//! A blob without the section has no leg chains, and restore locks no feet.

use super::{header::SectionKind as K, le::LeScalar, NO_PARENT};
use crate::error::BlobError;
use crate::pose::MAX_COORD;

/// Most legs the section may list.
pub const MAX_LEGS: usize = 4;
/// Bytes per leg record.
pub const LEG_RECORD: usize = 12;

/// One leg: a two-bone chain hip -> knee -> ankle and the ankle's height when the foot is
/// down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegChain {
    /// The upper bone's first joint (fixed by the IK).
    pub hip: u16,
    /// The joint between the two bones.
    pub knee: u16,
    /// The foot joint whose position is locked.
    pub ankle: u16,
    /// Ankle height (metres) of the foot resting on the floor.
    pub rest_height: f32,
}

impl LegChain {
    /// The section record.
    pub fn to_bytes(&self) -> [u8; LEG_RECORD] {
        let mut b = [0u8; LEG_RECORD];
        let parts = [
            self.hip.to_le_bytes(),
            self.knee.to_le_bytes(),
            self.ankle.to_le_bytes(),
            [0, 0],
        ];
        for (dst, src) in b.chunks_exact_mut(2).zip(parts.iter()) {
            dst.copy_from_slice(src);
        }
        if let Some(dst) = b.get_mut(8..12) {
            dst.copy_from_slice(&self.rest_height.to_le_bytes());
        }
        b
    }

    fn read(r: &[u8]) -> Option<(LegChain, u16)> {
        let u = |at: usize| r.get(at..at.checked_add(2)?).map(u16::read);
        Some((
            LegChain {
                hip: u(0)?,
                knee: u(2)?,
                ankle: u(4)?,
                rest_height: f32::read(r.get(8..12)?),
            },
            u(6)?,
        ))
    }
}

/// The validated legs of a blob (empty when it has none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Legs {
    legs: [Option<LegChain>; MAX_LEGS],
    count: usize,
}

impl Legs {
    /// Parses and checks the section against the joint parents (`parent(j)` as stored,
    /// [`NO_PARENT`] for the root) of `joints` joints.
    pub(super) fn parse(
        bytes: &[u8],
        joints: usize,
        parent: impl Fn(usize) -> Option<u16>,
    ) -> Result<Legs, BlobError> {
        let bad = |index: usize, what| BlobError::Invalid {
            kind: K::LEG_CHAINS,
            index: index as u32,
            what,
        };
        if bytes.len() % LEG_RECORD != 0 {
            return Err(BlobError::SectionLength {
                kind: K::LEG_CHAINS,
                expected: (bytes.len() / LEG_RECORD).saturating_mul(LEG_RECORD) as u64,
                found: bytes.len() as u32,
            });
        }
        let mut out = Legs::default();
        for (i, r) in bytes.chunks_exact(LEG_RECORD).enumerate() {
            let (leg, reserved) = LegChain::read(r).ok_or(bad(i, "record truncated"))?;
            if i >= MAX_LEGS {
                return Err(bad(i, "more than 4 legs"));
            }
            if reserved != 0 {
                return Err(bad(i, "reserved field must be 0"));
            }
            let (h, k, a) = (leg.hip as usize, leg.knee as usize, leg.ankle as usize);
            if h >= joints || k >= joints || a >= joints {
                return Err(bad(i, "leg joint past the last joint"));
            }
            let real = |j: usize, p: u16| parent(j).is_some_and(|q| q == p && q != NO_PARENT);
            if !real(k, leg.hip) || !real(a, leg.knee) {
                return Err(bad(i, "hip -> knee -> ankle is not a chain of parents"));
            }
            if !(leg.rest_height.is_finite() && leg.rest_height.abs() <= MAX_COORD) {
                return Err(bad(i, "rest height not finite or past 1e6 m"));
            }
            if out.iter().any(|o| o.ankle == leg.ankle) {
                return Err(bad(i, "ankle listed twice"));
            }
            if let Some(slot) = out.legs.get_mut(i) {
                *slot = Some(leg);
                out.count = out.count.saturating_add(1);
            }
        }
        Ok(out)
    }

    /// Number of legs.
    pub fn len(&self) -> usize {
        self.count
    }

    /// No legs (the blob has no `leg_chains` section, or an empty one).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Leg `i`.
    pub fn get(&self, i: usize) -> Option<LegChain> {
        self.legs.get(i).copied().flatten()
    }

    /// The legs in order.
    pub fn iter(&self) -> impl Iterator<Item = LegChain> + '_ {
        self.legs.iter().flatten().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heapless::Vec;

    /// Room for five records: the "more than 4 legs" case below.
    type Bytes = Vec<u8, { (MAX_LEGS + 1) * LEG_RECORD }>;

    // Canonical-like: 0 root, 1 hip, 2 knee, 3 ankle, 4 hip, 5 knee, 6 ankle.
    const PARENTS: [u16; 7] = [NO_PARENT, 0, 1, 2, 0, 4, 5];
    fn parent(j: usize) -> Option<u16> {
        PARENTS.get(j).copied()
    }
    fn leg(h: u16, k: u16, a: u16, r: f32) -> LegChain {
        LegChain {
            hip: h,
            knee: k,
            ankle: a,
            rest_height: r,
        }
    }

    #[test]
    fn round_trip_and_rejects() {
        let mut b = Bytes::new();
        b.extend_from_slice(&leg(1, 2, 3, 0.1).to_bytes()).unwrap();
        b.extend_from_slice(&leg(4, 5, 6, 0.09).to_bytes()).unwrap();
        let legs = Legs::parse(&b, 7, parent).unwrap();
        assert_eq!(legs.len(), 2);
        assert_eq!(legs.get(1), Some(leg(4, 5, 6, 0.09)));
        assert!(Legs::parse(&[], 7, parent).unwrap().is_empty());
        // Truncated, not a chain, out of range, NaN height, duplicate, reserved, too many.
        assert!(Legs::parse(&b[..13], 7, parent).is_err());
        for bad in [
            leg(1, 3, 2, 0.1),
            leg(1, 2, 9, 0.1),
            leg(1, 2, 3, f32::NAN),
            leg(0, 1, 2, f32::INFINITY),
        ] {
            assert!(Legs::parse(&bad.to_bytes(), 7, parent).is_err(), "{bad:?}");
        }
        let dup: Bytes = (0..2).flat_map(|_| leg(1, 2, 3, 0.1).to_bytes()).collect();
        assert!(Legs::parse(&dup, 7, parent).is_err());
        let mut r = leg(1, 2, 3, 0.1).to_bytes();
        r[6] = 1;
        assert!(Legs::parse(&r, 7, parent).is_err());
        let five: Bytes = (0..5).flat_map(|_| leg(1, 2, 3, 0.1).to_bytes()).collect();
        assert!(Legs::parse(&five, 7, parent).is_err());
    }
}
