//! The `.mgb` blob: layout, header and validated zero-copy views.
//!
//! ```text
//! 0   magic  b"MOGRAPH\0"           8 bytes
//! 8   format version                u16 LE
//! 10  reserved (0)                  u16 LE
//! 12  header length H               u32 LE
//! 16  CRC-32 of the header bytes    u32 LE
//! 20  header, postcard-encoded      H bytes   (see [`Header`])
//! ..  zero padding to a multiple of [`SECTION_ALIGN`]
//! ..  sections, each starting at a multiple of SECTION_ALIGN, in table order
//! ```
//! The version sits in the fixed prefix, before the postcard header, so a blob of another
//! format version is reported as such even when its header no longer decodes.

mod header;
mod le;
pub mod legs;
pub mod rotations;
mod validate;
mod view;

pub use header::{ArenaHint, Header, Section, SectionKind, MAX_SECTIONS};
pub use le::{LeScalar, LeSlice};
pub use legs::{LegChain, Legs, MAX_LEGS};
pub use rotations::{RotationsView, SourceSkeleton};
pub use view::{
    nodes_for, Blob, EdgeRef, IndexView, SequenceRef, StrTab, TransitionReport, MAX_JOINTS,
};

/// First eight bytes of every blob.
pub const MAGIC: [u8; 8] = *b"MOGRAPH\0";
/// The format version this runtime reads and the builder writes.
pub const FORMAT_VERSION: u16 = 1;
/// Size of the fixed prefix before the postcard header.
pub const PREFIX_LEN: usize = 20;
/// Every section starts at a multiple of this many bytes from the start of the blob.
pub const SECTION_ALIGN: usize = 16;
const _: () = assert!(SECTION_ALIGN.is_power_of_two());
/// Upper bound on the postcard header's length; anything larger is hostile.
pub const MAX_HEADER_LEN: usize = 4096;

/// Describes the sections and their element types; hashed into [`SCHEMA_HASH`] so a blob
/// written against another layout is refused even when the version number was not bumped.
pub const SCHEMA: &str = "mgb1;joint_parents:u16;joint_names:strtab;sequence_names:strtab;\
sequences:u32x4(first_frame,frames,first_node,nodes);root:f32x3;poses:i16x3(root-relative);\
node_frames:u32;node_seq:u32;edge_offsets:u32;edge_targets:u32;edge_costs:f32;edge_kinds:u8;penalty_curve:f32;\
cluster_centres:u32;cluster_offsets:u32;cluster_members:u32;cluster_codes:u64xW(W=ceil(code_bits/64),low-word-first);itq_mean:f32;itq_proj:f32;\
transition_net:mgtn1;transition_report:f32x5(windows,linear,float,int8,train_seconds);\
rotations?:f32x3(root)+smallest3_u48(local);source_skeleton?:u32x6+24B/joint+f32x3/joint/extra_offset_set+u16x2/canonical+u16/animated+u16/take+strtab;\
leg_chains?:u16x4(hip,knee,ankle,0)+f32(rest_height);floor_height?:f32;\
node_slide?:f32(with leg_chains)";

/// FNV-1a of [`SCHEMA`], computed at compile time.
pub const SCHEMA_HASH: u32 = fnv1a(SCHEMA.as_bytes());

const fn fnv1a(bytes: &[u8]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    let mut rest = bytes;
    while let [b, tail @ ..] = rest {
        h ^= *b as u32;
        h = h.wrapping_mul(0x0100_0193);
        rest = tail;
    }
    h
}

/// Rounds `n` up to the next multiple of [`SECTION_ALIGN`] (`None` on overflow).
pub const fn align_up(n: usize) -> Option<usize> {
    match n.checked_add(SECTION_ALIGN - 1) {
        // SECTION_ALIGN is a power of two: masking rounds down to a multiple of it.
        Some(v) => Some(v & !(SECTION_ALIGN - 1)),
        None => None,
    }
}

/// Edge kinds stored in the `edge_kinds` section.
pub mod edge_kind {
    /// Play on along the same take.
    pub const SEQUENCE: u8 = 0;
    /// Jump to a similar pose elsewhere in the database.
    pub const TRANSITION: u8 = 1;
}

/// Longest pose-search code the format stores (`code_bits` is 1..=128 with an index).
pub const MAX_CODE_BITS: u8 = 128;
/// `u64` words of the longest code.
pub const MAX_CODE_WORDS: usize = 2;

/// An ITQ code, low word first: bit `b` is bit `b % 64` of word `b / 64`. Bits past
/// `code_bits`, and words past [`code_words`], are 0.
pub type Code = [u64; MAX_CODE_WORDS];

/// Little-endian `u64` words stored per cluster member for `bits`-bit codes:
/// `ceil(bits / 64)` (1 for 1..=64 bits, so those blobs keep one word per member).
pub const fn code_words(bits: u8) -> usize {
    (bits as usize).div_ceil(64)
}

/// Hamming distance of two codes (every word; unused words are 0 in both).
#[inline]
pub fn hamming(a: &Code, b: &Code) -> u32 {
    hamming_words(a, b, MAX_CODE_WORDS)
}

/// [`hamming`] over the first `words` words only: the same for codes of at most
/// `64 * words` bits, whose other words are zero (pose search skips the empty word).
#[inline]
pub fn hamming_words(a: &Code, b: &Code, words: usize) -> u32 {
    let mut d = 0u32;
    for (x, y) in a.iter().zip(b).take(words) {
        d = d.saturating_add((x ^ y).count_ones());
    }
    d
}

/// Bits a `bits`-bit code may set, per word.
pub fn code_mask(bits: u8) -> Code {
    let mut m = [0u64; MAX_CODE_WORDS];
    let mut left = bits as u32;
    for w in m.iter_mut() {
        let take = left.min(64);
        // 2^take - 1; `checked_shl` is `None` for take = 64, which is all ones.
        *w = 1u64
            .checked_shl(take)
            .map_or(u64::MAX, |v| v.wrapping_sub(1));
        left = left.saturating_sub(take);
    }
    m
}

/// `joint_parents` value of the root joint.
pub const NO_PARENT: u16 = u16::MAX;

#[cfg(test)]
mod code_tests {
    use super::*;

    /// Bit `b` of a code, read one bit at a time.
    fn bit(c: &Code, b: usize) -> bool {
        (c[b / 64] >> (b % 64)) & 1 == 1
    }

    #[test]
    fn words_and_masks() {
        assert_eq!(code_words(0), 0);
        assert_eq!(code_words(1), 1);
        assert_eq!(code_words(48), 1);
        assert_eq!(code_words(64), 1);
        assert_eq!(code_words(65), 2);
        assert_eq!(code_words(96), 2);
        assert_eq!(code_words(128), 2);
        assert_eq!(code_mask(0), [0, 0]);
        assert_eq!(code_mask(12), [0xfff, 0]);
        assert_eq!(code_mask(64), [u64::MAX, 0]);
        assert_eq!(code_mask(72), [u64::MAX, 0xff]);
        assert_eq!(code_mask(128), [u64::MAX, u64::MAX]);
        for bits in 0..=128u8 {
            let m = code_mask(bits);
            let ones: usize = (0..128).filter(|&b| bit(&m, b)).count();
            assert_eq!(ones, bits as usize);
            assert!((0..bits as usize).all(|b| bit(&m, b)));
        }
    }

    #[test]
    fn hamming_over_two_words_is_the_per_bit_count() {
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.next_u64();
        for bits in [1u8, 12, 24, 48, 63, 64, 65, 72, 96, 127, 128] {
            let m = code_mask(bits);
            for _ in 0..200 {
                let a: Code = [next() & m[0], next() & m[1]];
                let b: Code = [next() & m[0], next() & m[1]];
                let naive = (0..bits as usize)
                    .filter(|&i| bit(&a, i) != bit(&b, i))
                    .count();
                assert_eq!(hamming(&a, &b) as usize, naive, "{bits} bits");
                assert_eq!(hamming(&a, &a), 0);
            }
        }
        assert_eq!(hamming(&[u64::MAX; 2], &[0; 2]), 128);
        assert_eq!(hamming(&[0, 1 << 31], &[0, 0]), 1);
    }
}
