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
pub mod rotations;
mod validate;
mod view;

pub use header::{ArenaHint, Header, Section, SectionKind, MAX_SECTIONS};
pub use le::{LeScalar, LeSlice};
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
cluster_centres:u32;cluster_offsets:u32;cluster_members:u32;cluster_codes:u64;itq_mean:f32;itq_proj:f32;\
transition_net:mgtn1;transition_report:f32x5(windows,linear,float,int8,train_seconds);\
rotations?:f32x3(root)+smallest3_u48(local);source_skeleton?:u32x6+24B/joint+f32x3/joint/extra_offset_set+u16x2/canonical+u16/animated+u16/take+strtab";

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

/// `joint_parents` value of the root joint.
pub const NO_PARENT: u16 = u16::MAX;
