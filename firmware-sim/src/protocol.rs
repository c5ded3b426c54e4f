//! The line protocol the firmware prints over semihosting and the host harness parses.
//!
//! One record per line, fields separated by single spaces; integers in decimal; every
//! float as its IEEE-754 bits in hex (`0x3f800000`), so the host compares bits, not text.
//!
//! ```text
//! FW mograph-firmware-sim <protocol version>
//! CLOCK <name> <ticks per second>                 how TIME is counted (firmware only)
//! BLOB <bytes> <frames> <nodes> <edges> <joints> <takes> <fps> <has index 0|1> <has net 0|1>
//! OPEN <ticks>                                    Blob::open, validation and CRC included
//! ARENA plan <needed> <capacity>                  largest job's arena_bytes vs the static arena
//! MATCH <q> exact|hashed <rank> <frame> <distance>
//! COMPLETE <q> <found> <frames> <ticks>           search time; restore is timed apart
//! PATH complete|predict <q> <k> <cost> <jumps> <natural frames> <first>-<last> ...
//! TRANSITIONS blend|network                       how restore hides the jumps
//! FRAMES complete|predict <q> <k> <frames> <fnv1a-32 of every coordinate's bits> <ticks>
//! POSE complete|predict <q> <k> <frame> <x0> <y0> <z0> <x1> ...   sampled restored frames
//! PREDICT <q> <found> <horizon> <ticks>
//! JOB <name> <q> <arena planned> <arena used>     per job: arena_bytes (+ optional cache) and Arena::used
//! ARENA peak <bytes> <capacity>
//! ERROR <code> <job> <message>                    see [`error_code`]; 301-303 firmware's own
//! STACK <high-water bytes> <stack region bytes>   firmware only, by stack painting
//! STATIC <data> <bss> <uninit>                    firmware only, from linker symbols
//! RAM <static + stack high-water> <budget>
//! END ok|error
//! ```
//! Lines starting with `#` are comments for people.

use mograph_runtime::{BlobError, Error};

/// Version of this protocol (the `FW` line).
pub const VERSION: u32 = 1;

/// Error code of a firmware check that is not a runtime error: the arena is too small.
pub const ERR_ARENA_BUDGET: u32 = 301;
/// Error code: a query's input frame is outside the blob.
pub const ERR_QUERY_FRAME: u32 = 302;

/// The error code of a runtime error: the same numbers as the C ABI's `MographStatus`
/// (`capi/include/mograph.h`), so every target reports a corrupted blob alike; the
/// message after the code names the exact variant.
pub fn error_code(e: &Error) -> u32 {
    match e {
        Error::Blob(b) => blob_error_code(b),
        Error::ArenaTooSmall { .. } => 20,
        Error::OutputTooSmall { .. } => 21,
        Error::BadPose { .. } => 22,
        Error::BadOption { .. } => 23,
        Error::NoIndex => 24,
    }
}

/// The code of a blob error (10-18, as `MographStatus`).
pub fn blob_error_code(e: &BlobError) -> u32 {
    match e {
        BlobError::TooShort { .. } => 10,
        BlobError::BadMagic => 11,
        BlobError::Version { .. } => 12,
        BlobError::HeaderLength { .. } | BlobError::HeaderDecode => 13,
        BlobError::HeaderChecksum | BlobError::PayloadChecksum { .. } => 14,
        BlobError::Schema { .. } => 15,
        BlobError::SectionBounds { .. }
        | BlobError::SectionAlign { .. }
        | BlobError::SectionOrder { .. }
        | BlobError::DuplicateSection { .. }
        | BlobError::MissingSection { .. }
        | BlobError::SectionLength { .. } => 16,
        BlobError::Count { .. } => 17,
        BlobError::Invalid { .. } => 18,
    }
}

/// FNV-1a (32-bit) over the little-endian bits of every coordinate, in order.
pub fn frames_hash(frames: &[[f32; 3]]) -> u32 {
    floats_hash(frames.iter().flatten())
}

/// FNV-1a over the little-endian bits of every float (rotations, translations).
pub fn floats_hash<'a>(values: impl IntoIterator<Item = &'a f32>) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u32;
            h = h.wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// The restored frames sampled on `POSE` lines: first, middle, last.
pub fn sampled_frames(frames: usize) -> [usize; 3] {
    [0, frames / 2, frames.saturating_sub(1)]
}

/// Formats a float as its bits, the protocol's way.
pub struct Bits(pub f32);

impl core::fmt::Display for Bits {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "0x{:08x}", self.0.to_bits())
    }
}
