//! The optional `rotations` and `source_skeleton` sections: local joint rotations of the
//! source skeleton per database frame, for skinning-ready output.
//!
//! ```text
//! source_skeleton:
//!   u32 S (source joints, 1..=MAX_JOINTS)   f32 unit_m (metres per BVH file unit)
//!   u32 C (= header joints)                 u32 X (joints besides the root whose local
//!                                                  translation is animated, < S)
//!   u32 K (rest-offset sets, 1..=max(T, 1))  u32 T (= header sequences)
//!   S records of 24 bytes:
//!     u16 parent (NO_PARENT for joint 0; otherwise < its own index)
//!     u8  channel count n (<= 6)   u8 0
//!     6 x u8 channel codes, n used (0..=2 X/Y/Z position, 3..=5 X/Y/Z rotation), rest 0xff
//!     2 x u8 0
//!     3 x f32 rest offset from the parent, metres (offset set 0)
//!   (K - 1) x S x 3 x f32: rest offsets of sets 1..K, metres
//!   C x (u16 a, u16 b): canonical joint c is the midpoint of source joints a and b
//!   X x u16: the animated joints, strictly increasing, each in 1..S
//!   T x u16: the rest-offset set of each take (< K)
//!   string table of the S joint names (as `joint_names`)
//! rotations:
//!   frames x (1 + X) x 3 x f32   root (joint 0) translation, then the X animated joints'
//!                                local translations (parent frame), metres
//!   frames x S x 6 B             local rotation of each joint, smallest-three in 48 bits
//! ```
//! Every other joint's local translation is its rest offset (Bandai Namco files animate
//! `Hips` under a still `joint_Root` through position channels: such joints are listed).
//!
//! Every take shares one hierarchy (joint names, parents, channel layout); the rest
//! offsets may differ between takes (several performers), so each take names one of the
//! K distinct offset sets. The rotations themselves are per frame and need no offsets;
//! a result's BVH is written with the rest offsets of its first segment's take.
//!
//! **Smallest-three in 48 bits** (little-endian `u48`): bits 0..45 hold the three
//! components other than the largest-magnitude one, in index order, 15 bits each
//! (`q = round((v + 1/√2) / √2 · 32767)`); bits 45..47 hold the index of the dropped
//! component; bit 47 is 0. The quaternion is flipped so the dropped component is positive
//! (q and −q are the same rotation) and rebuilt as `sqrt(1 − |v|²)`. Each kept component
//! is off by at most h = √2 / 32767 / 2 = 2.16e-5; the dropped one is at least 1/2, so the
//! chord error on the unit sphere is at most 2·√3·h and the rotation angle error at most
//! **4·√3·h = 1.50e-4 rad (0.0086°)** ([`MAX_ANGLE_ERROR`], tested over random rotations).
//! Any 48-bit value decodes to some unit quaternion, so only counts and offsets need
//! validation.

use super::{
    header::{Header, SectionKind as K},
    le::LeSlice,
    validate::section,
    view::StrTab,
    NO_PARENT,
};
use crate::error::BlobError;
use crate::pose::MAX_COORD;

/// Bytes per joint per frame of an encoded rotation.
pub const ROTATION_BYTES: usize = 6;
/// Bytes per source-skeleton joint record.
pub const JOINT_RECORD_BYTES: usize = 24;
/// Worst-case rotation angle error of the 48-bit encoding, radians.
pub const MAX_ANGLE_ERROR: f32 = 1.50e-4;

const LEVELS: f32 = 32767.0;
const INV_SQRT2: f32 = core::f32::consts::FRAC_1_SQRT_2;
const SQRT2: f32 = core::f32::consts::SQRT_2;

/// Encodes a unit quaternion `[w, x, y, z]` (normalized first; zero becomes identity).
pub fn encode_quat(q: [f32; 4]) -> [u8; ROTATION_BYTES] {
    let n = libm::sqrtf(q.iter().map(|v| v * v).sum::<f32>());
    let q = if n > 1e-12 && n.is_finite() {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        [1.0, 0.0, 0.0, 0.0]
    };
    let mut big = 0usize;
    let mut best = -1.0f32;
    for (i, v) in q.iter().enumerate() {
        if v.abs() > best {
            best = v.abs();
            big = i;
        }
    }
    let sign = if q.get(big).copied().unwrap_or(1.0) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let mut bits: u64 = (big as u64) << 45;
    let mut shift = 0u32;
    for (i, v) in q.iter().enumerate() {
        if i == big {
            continue;
        }
        let t = ((v * sign + INV_SQRT2) / SQRT2 * LEVELS).clamp(0.0, LEVELS);
        let code = libm::roundf(t) as u64;
        bits |= code << shift;
        shift = shift.saturating_add(15);
    }
    let b = bits.to_le_bytes();
    [b[0], b[1], b[2], b[3], b[4], b[5]]
}

/// Decodes 6 bytes written by [`encode_quat`] into a unit quaternion `[w, x, y, z]`.
pub fn decode_quat(b: [u8; ROTATION_BYTES]) -> [f32; 4] {
    let bits = u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], 0, 0]);
    let big = ((bits >> 45) & 3) as usize;
    let mut q = [0.0f32; 4];
    let mut shift = 0u32;
    let mut sum = 0.0f32;
    for (i, v) in q.iter_mut().enumerate() {
        if i == big {
            continue;
        }
        let code = ((bits >> shift) & 0x7fff) as f32;
        *v = code / LEVELS * SQRT2 - INV_SQRT2;
        sum += *v * *v;
        shift = shift.saturating_add(15);
    }
    if let Some(v) = q.get_mut(big) {
        *v = libm::sqrtf((1.0 - sum).max(0.0));
    }
    // A hostile code can have |v| > 1; renormalize so the result is always a rotation.
    let n = libm::sqrtf(q.iter().map(|v| v * v).sum::<f32>());
    if n > 1e-12 {
        for v in q.iter_mut() {
            *v /= n;
        }
    }
    q
}

/// The source skeleton the rotations are defined on.
#[derive(Clone, Copy)]
pub struct SourceSkeleton<'a> {
    joints: usize,
    unit_m: f32,
    records: &'a [u8],
    extra_offsets: LeSlice<'a, f32>,
    offset_sets: usize,
    take_sets: LeSlice<'a, u16>,
    mapping: LeSlice<'a, u16>,
    animated: LeSlice<'a, u16>,
    names: StrTab<'a>,
}

fn bad(kind: K, index: usize, what: &'static str) -> BlobError {
    BlobError::Invalid {
        kind,
        index: index as u32,
        what,
    }
}

fn f32_at(b: &[u8], at: usize) -> Option<f32> {
    LeSlice::<f32>::new(b.get(at..at.checked_add(4)?)?).get(0)
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    LeSlice::<u32>::new(b.get(at..at.checked_add(4)?)?).get(0)
}

impl<'a> SourceSkeleton<'a> {
    fn parse(bytes: &'a [u8], canonical: usize, takes: usize) -> Result<Self, BlobError> {
        let k = K::SOURCE_SKELETON;
        let s = u32_at(bytes, 0).ok_or(bad(k, 0, "truncated"))? as usize;
        if s == 0 || s > super::MAX_JOINTS {
            return Err(BlobError::Count {
                what: "source joints",
            });
        }
        let unit_m = f32_at(bytes, 4).ok_or(bad(k, 0, "truncated"))?;
        if !(unit_m.is_finite() && unit_m > 0.0 && unit_m <= 1.0e3) {
            return Err(bad(k, 0, "unit must be finite and positive"));
        }
        let c = u32_at(bytes, 8).ok_or(bad(k, 0, "truncated"))? as usize;
        if c != canonical {
            return Err(bad(k, 0, "canonical joint count differs from the header"));
        }
        let x = u32_at(bytes, 12).ok_or(bad(k, 0, "truncated"))? as usize;
        if x >= s {
            return Err(bad(
                k,
                0,
                "more animated joints than joints besides the root",
            ));
        }
        let sets = u32_at(bytes, 16).ok_or(bad(k, 0, "truncated"))? as usize;
        let t = u32_at(bytes, 20).ok_or(bad(k, 0, "truncated"))? as usize;
        if t != takes {
            return Err(bad(k, 0, "take count differs from the header"));
        }
        if sets == 0 || sets > takes.max(1) {
            return Err(BlobError::Count {
                what: "rest-offset sets",
            });
        }
        // s <= 64 and c <= 64; sets <= takes, and every product is checked against the
        // section's length by the slicing below (saturating sums past it fail).
        let rec_end = 24usize.saturating_add(s.saturating_mul(JOINT_RECORD_BYTES));
        let extra_end = rec_end.saturating_add(
            (sets.saturating_sub(1))
                .saturating_mul(s)
                .saturating_mul(12),
        );
        let map_end = extra_end.saturating_add(c.saturating_mul(4));
        let anim_end = map_end.saturating_add(x.saturating_mul(2));
        let take_end = anim_end.saturating_add(t.saturating_mul(2));
        let records = bytes.get(24..rec_end).ok_or(bad(k, 0, "truncated"))?;
        let extra_offsets = LeSlice::new(bytes.get(rec_end..extra_end).ok_or(bad(
            k,
            0,
            "truncated",
        ))?);
        let mapping = LeSlice::new(
            bytes
                .get(extra_end..map_end)
                .ok_or(bad(k, 0, "truncated"))?,
        );
        let animated = LeSlice::new(bytes.get(map_end..anim_end).ok_or(bad(k, 0, "truncated"))?);
        let take_sets = LeSlice::new(bytes.get(anim_end..take_end).ok_or(bad(
            k,
            0,
            "truncated",
        ))?);
        let names = StrTab::parse(bytes.get(take_end..).unwrap_or(&[]), k, s)?;
        let sk = SourceSkeleton {
            joints: s,
            unit_m,
            records,
            extra_offsets,
            offset_sets: sets,
            take_sets,
            mapping,
            animated,
            names,
        };
        for (i, v) in sk.take_sets.iter().enumerate() {
            if v as usize >= sets {
                return Err(bad(k, i, "take's rest-offset set past the last set"));
            }
        }
        for (i, v) in sk.extra_offsets.iter().enumerate() {
            if !(v.is_finite() && v.abs() <= MAX_COORD) {
                return Err(bad(
                    k,
                    (i / 3).checked_rem(s).unwrap_or(0),
                    "rest offset not finite or past 1e6 m",
                ));
            }
        }
        let mut prev = 0u16;
        for (i, a) in sk.animated.iter().enumerate() {
            if a <= prev || a as usize >= s {
                return Err(bad(k, i, "animated joints must rise within 1..joints"));
            }
            prev = a;
        }
        for j in 0..s {
            let p = sk.parent_raw(j).ok_or(bad(k, j, "truncated"))?;
            let ok = if j == 0 {
                p == NO_PARENT
            } else {
                (p as usize) < j
            };
            if !ok {
                return Err(bad(k, j, "parent must precede its child"));
            }
            let n = sk.channel_count(j).ok_or(bad(k, j, "truncated"))?;
            if n > 6 {
                return Err(bad(k, j, "more than 6 channels"));
            }
            for i in 0..n {
                if sk.channel(j, i).is_none_or(|c| c > 5) {
                    return Err(bad(k, j, "channel code past 5"));
                }
            }
            let o = sk.offset(j).ok_or(bad(k, j, "truncated"))?;
            if o.iter().any(|v| !(v.is_finite() && v.abs() <= MAX_COORD)) {
                return Err(bad(k, j, "rest offset not finite or past 1e6 m"));
            }
        }
        for (i, v) in sk.mapping.iter().enumerate() {
            if v as usize >= s {
                return Err(bad(
                    k,
                    i / 2,
                    "canonical mapping past the last source joint",
                ));
            }
        }
        Ok(sk)
    }

    fn record(&self, j: usize) -> Option<&'a [u8]> {
        let a = j.checked_mul(JOINT_RECORD_BYTES)?;
        self.records.get(a..a.checked_add(JOINT_RECORD_BYTES)?)
    }

    fn parent_raw(&self, j: usize) -> Option<u16> {
        LeSlice::<u16>::new(self.record(j)?.get(0..2)?).get(0)
    }

    /// Source joints.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Metres per BVH file unit of the source.
    pub fn unit_m(&self) -> f32 {
        self.unit_m
    }

    /// Parent of source joint `j` (`None` for the root or past the end).
    pub fn parent(&self, j: usize) -> Option<usize> {
        match self.parent_raw(j)? {
            NO_PARENT => None,
            p => Some(p as usize),
        }
    }

    /// Name of source joint `j`.
    pub fn name(&self, j: usize) -> Option<&'a str> {
        self.names.get(j)
    }

    /// Number of BVH channels of joint `j`.
    pub fn channel_count(&self, j: usize) -> Option<usize> {
        self.record(j)?.get(2).map(|n| *n as usize)
    }

    /// Channel `i` of joint `j`: 0..=2 X/Y/Z position, 3..=5 X/Y/Z rotation.
    pub fn channel(&self, j: usize, i: usize) -> Option<u8> {
        if i >= self.channel_count(j)? {
            return None;
        }
        self.record(j)?.get(i.checked_add(4)?).copied()
    }

    /// Rest offset of joint `j` from its parent in offset set 0 (the first take's),
    /// metres.
    pub fn offset(&self, j: usize) -> Option<[f32; 3]> {
        let r = self.record(j)?;
        Some([f32_at(r, 12)?, f32_at(r, 16)?, f32_at(r, 20)?])
    }

    /// Distinct rest-offset sets (one per performer's skeleton; at least 1).
    pub fn offset_sets(&self) -> usize {
        self.offset_sets
    }

    /// Rest offset of joint `j` in offset set `set`, metres.
    pub fn offset_in(&self, set: usize, j: usize) -> Option<[f32; 3]> {
        if set == 0 {
            return self.offset(j);
        }
        if j >= self.joints {
            return None;
        }
        let b = set
            .checked_sub(1)?
            .checked_mul(self.joints)?
            .checked_add(j)?
            .checked_mul(3)?;
        Some([
            self.extra_offsets.get(b)?,
            self.extra_offsets.get(b.checked_add(1)?)?,
            self.extra_offsets.get(b.checked_add(2)?)?,
        ])
    }

    /// The rest-offset set of take `take` (`None` past the last take).
    pub fn take_offset_set(&self, take: usize) -> Option<usize> {
        self.take_sets.get(take).map(usize::from)
    }

    /// Joints besides the root whose local translation is animated.
    pub fn animated_joints(&self) -> usize {
        self.animated.len()
    }

    /// The `k`-th animated joint.
    pub fn animated_joint(&self, k: usize) -> Option<usize> {
        self.animated.get(k).map(usize::from)
    }

    /// Which animated slot joint `j` has (`None` for the root and for joints at rest).
    pub fn animated_slot(&self, j: usize) -> Option<usize> {
        self.animated.iter().position(|a| a as usize == j)
    }

    /// The two source joints whose midpoint canonical joint `c` is (equal for a plain pick).
    pub fn canonical_source(&self, c: usize) -> Option<(usize, usize)> {
        let i = c.checked_mul(2)?;
        Some((
            self.mapping.get(i)? as usize,
            self.mapping.get(i.checked_add(1)?)? as usize,
        ))
    }
}

/// Per-frame local rotations and root translations.
#[derive(Clone, Copy)]
pub struct RotationsView<'a> {
    skeleton: SourceSkeleton<'a>,
    root: LeSlice<'a, f32>,
    codes: &'a [u8],
}

impl<'a> RotationsView<'a> {
    /// Opens both sections: `None` when the blob has neither, an error when only one is
    /// there or either is malformed.
    pub(super) fn open(bytes: &'a [u8], h: &Header) -> Result<Option<Self>, BlobError> {
        let rot = section(bytes, h, K::ROTATIONS);
        let skel = section(bytes, h, K::SOURCE_SKELETON);
        let (rot, skel) = match (rot, skel) {
            (None, None) => return Ok(None),
            (Some(r), Some(s)) => (r, s),
            (None, Some(_)) => return Err(BlobError::MissingSection { kind: K::ROTATIONS }),
            (Some(_), None) => {
                return Err(BlobError::MissingSection {
                    kind: K::SOURCE_SKELETON,
                })
            }
        };
        let skeleton = SourceSkeleton::parse(skel, h.joints as usize, h.sequences as usize)?;
        let frames = h.frames as u64;
        let s = skeleton.joints as u64;
        let per_frame = (skeleton.animated.len() as u64).saturating_add(1);
        let root_len = frames.saturating_mul(per_frame).saturating_mul(12);
        let expected = root_len.saturating_add(
            frames
                .saturating_mul(s)
                .saturating_mul(ROTATION_BYTES as u64),
        );
        if rot.len() as u64 != expected {
            return Err(BlobError::SectionLength {
                kind: K::ROTATIONS,
                expected,
                found: rot.len() as u32,
            });
        }
        let root_len = usize::try_from(root_len).map_err(|_| BlobError::Count {
            what: "rotation frames",
        })?;
        let view = RotationsView {
            skeleton,
            root: LeSlice::new(rot.get(..root_len).unwrap_or(&[])),
            codes: rot.get(root_len..).unwrap_or(&[]),
        };
        for (i, v) in view.root.iter().enumerate() {
            if !(v.is_finite() && v.abs() <= MAX_COORD) {
                return Err(bad(
                    K::ROTATIONS,
                    i / 3,
                    "root translation not finite or past 1e6 m",
                ));
            }
        }
        Ok(Some(view))
    }

    /// The source skeleton.
    pub fn skeleton(&self) -> &SourceSkeleton<'a> {
        &self.skeleton
    }

    /// Source joints per frame.
    pub fn joints(&self) -> usize {
        self.skeleton.joints
    }

    /// Translations stored per frame: the root's plus one per animated joint.
    pub fn translation_slots(&self) -> usize {
        self.skeleton.animated.len().saturating_add(1)
    }

    /// Root translation of frame `f`, metres.
    pub fn root(&self, f: usize) -> Option<[f32; 3]> {
        self.translation(f, 0)
    }

    /// Translation slot `k` of frame `f`, metres: 0 the root's, `1 + i` the local
    /// translation of animated joint `i`.
    pub fn translation(&self, f: usize, k: usize) -> Option<[f32; 3]> {
        let slots = self.translation_slots();
        if k >= slots {
            return None;
        }
        let b = f.checked_mul(slots)?.checked_add(k)?.checked_mul(3)?;
        Some([
            self.root.get(b)?,
            self.root.get(b.checked_add(1)?)?,
            self.root.get(b.checked_add(2)?)?,
        ])
    }

    /// Local rotation `[w, x, y, z]` of joint `j` in frame `f`.
    pub fn rotation(&self, f: usize, j: usize) -> Option<[f32; 4]> {
        let i = f.checked_mul(self.skeleton.joints)?.checked_add(j)?;
        if j >= self.skeleton.joints {
            return None;
        }
        let a = i.checked_mul(ROTATION_BYTES)?;
        let b = self.codes.get(a..a.checked_add(ROTATION_BYTES)?)?;
        let c: [u8; ROTATION_BYTES] = b.try_into().ok()?;
        Some(decode_quat(c))
    }

    /// Writes frame `f`'s local rotations into `out` (at least `joints()` long).
    pub fn frame(&self, f: usize, out: &mut [[f32; 4]]) -> Option<()> {
        for (j, o) in out.get_mut(..self.skeleton.joints)?.iter_mut().enumerate() {
            *o = self.rotation(f, j)?;
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotation angle between two unit quaternions, from the chord (acos near 1 would
    /// lose the small angles measured here to rounding).
    fn angle(a: [f32; 4], b: [f32; 4]) -> f64 {
        let chord = |s: f64| {
            a.iter()
                .zip(&b)
                .map(|(x, y)| (*x as f64 - s * *y as f64).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        4.0 * (chord(1.0).min(chord(-1.0)) / 2.0).min(1.0).asin()
    }

    #[test]
    fn smallest_three_error_is_within_the_bound() {
        // xorshift: deterministic random rotations, plus the axes and near-ties.
        let mut rng = crate::test_rng::XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.signed_unit();
        let mut worst = 0.0f64;
        let fixed: [[f32; 4]; 5] = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, -1.0],
            [0.5, 0.5, 0.5, 0.5],
            [0.5, -0.5, 0.5, -0.5],
            [0.70710677, 0.70710677, 0.0, 0.0],
        ];
        let mut i = 0usize;
        while i < 200_005 {
            let q = match fixed.get(i) {
                Some(q) => *q,
                None => {
                    let q = [next(), next(), next(), next()];
                    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if n < 1e-3 {
                        continue;
                    }
                    q.map(|v| (v / n) as f32)
                }
            };
            i += 1;
            let d = decode_quat(encode_quat(q));
            let n: f32 = d.iter().map(|v| v * v).sum();
            assert!((n - 1.0).abs() < 1e-5);
            worst = worst.max(angle(q, d));
        }
        assert!(worst <= MAX_ANGLE_ERROR as f64, "worst {worst}");
        assert!(
            worst > 0.2 * MAX_ANGLE_ERROR as f64,
            "bound is loose: {worst}"
        );
    }

    #[test]
    fn any_bits_decode_to_a_rotation() {
        for b in [[0xffu8; 6], [0u8; 6], [0x55; 6], [0, 0, 0, 0, 0, 0x80]] {
            let q = decode_quat(b);
            let n: f32 = q.iter().map(|v| v * v).sum();
            assert!((n - 1.0).abs() < 1e-5, "{q:?}");
        }
    }
}
