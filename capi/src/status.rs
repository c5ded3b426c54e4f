//! Status codes and their messages, and the library's versions.

use core::ffi::c_char;
use mograph_runtime::{BlobError, Error};

/// Result of every call that can fail. `MOGRAPH_STATUS_OK` is 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MographStatus {
    /// Success.
    Ok = 0,
    /// A required pointer is NULL.
    NullPointer = 1,
    /// A pointer is not aligned for its type (handle memory, `float`s, outputs).
    Misaligned = 2,
    /// A length is wrong: not a whole number of poses, or handle memory too small.
    BadLength = 3,
    /// An index (frame, sequence, joint) is past the end.
    OutOfRange = 4,
    /// The blob is shorter than its fixed header.
    BlobTooShort = 10,
    /// The blob does not start with the mograph magic.
    BlobBadMagic = 11,
    /// The blob was written in another format version.
    BlobVersion = 12,
    /// The blob header is malformed (length or encoding).
    BlobHeader = 13,
    /// A blob checksum (header or payload) does not match: corrupted bytes.
    BlobChecksum = 14,
    /// The blob was written against another section schema.
    BlobSchema = 15,
    /// The blob's section table is inconsistent (bounds, order, alignment, lengths).
    BlobSections = 16,
    /// A blob header count or parameter is out of range.
    BlobCount = 17,
    /// A value inside a blob section is out of range.
    BlobInvalid = 18,
    /// The arena is smaller than the query needs (ask the `*_arena_bytes` function).
    ArenaTooSmall = 20,
    /// An output buffer is too small.
    OutputTooSmall = 21,
    /// A pose has the wrong joint count or a non-finite / absurd coordinate.
    BadPose = 22,
    /// An option is out of its allowed range.
    BadOption = 23,
    /// Hashed pose search asked of a blob built without a pose-search index.
    NoIndex = 24,
}

impl From<BlobError> for MographStatus {
    fn from(e: BlobError) -> Self {
        use MographStatus as S;
        match e {
            BlobError::TooShort { .. } => S::BlobTooShort,
            BlobError::BadMagic => S::BlobBadMagic,
            BlobError::Version { .. } => S::BlobVersion,
            BlobError::HeaderLength { .. } | BlobError::HeaderDecode => S::BlobHeader,
            BlobError::HeaderChecksum | BlobError::PayloadChecksum { .. } => S::BlobChecksum,
            BlobError::Schema { .. } => S::BlobSchema,
            BlobError::SectionBounds { .. }
            | BlobError::SectionAlign { .. }
            | BlobError::SectionOrder { .. }
            | BlobError::DuplicateSection { .. }
            | BlobError::MissingSection { .. }
            | BlobError::SectionLength { .. } => S::BlobSections,
            BlobError::Count { .. } => S::BlobCount,
            BlobError::Invalid { .. } => S::BlobInvalid,
        }
    }
}

impl From<Error> for MographStatus {
    fn from(e: Error) -> Self {
        match e {
            Error::Blob(b) => b.into(),
            Error::ArenaTooSmall { .. } => MographStatus::ArenaTooSmall,
            Error::OutputTooSmall { .. } => MographStatus::OutputTooSmall,
            Error::BadPose { .. } => MographStatus::BadPose,
            Error::BadOption { .. } => MographStatus::BadOption,
            Error::NoIndex => MographStatus::NoIndex,
        }
    }
}

/// A static, NUL-terminated message for a status code (any integer: unknown codes get
/// "unknown mograph status code"). Never NULL; never free it.
#[no_mangle]
pub extern "C" fn mograph_error_message(code: i32) -> *const c_char {
    let s: &'static core::ffi::CStr = match code {
        0 => c"ok",
        1 => c"a required pointer is NULL",
        2 => c"a pointer is not aligned for its type",
        3 => c"a length is wrong (not whole poses, or handle memory too small)",
        4 => c"an index (frame, sequence, joint) is out of range",
        10 => c"blob too short",
        11 => c"not a mograph blob (bad magic)",
        12 => c"blob written in another format version",
        13 => c"blob header is malformed",
        14 => c"blob checksum mismatch (corrupted bytes)",
        15 => c"blob written against another section schema",
        16 => c"blob section table is inconsistent",
        17 => c"blob header count out of range",
        18 => c"blob section holds an out-of-range value",
        20 => c"arena too small (ask the matching *_arena_bytes function)",
        21 => c"output buffer too small",
        22 => c"bad pose (wrong joint count, or coordinates not finite / beyond 1e6 m)",
        23 => c"option out of its allowed range",
        24 => c"the blob has no pose-search index (use exact search)",
        _ => c"unknown mograph status code",
    };
    s.as_ptr()
}

/// Version of the C ABI: the layout of every struct and the declaration of every export
/// in this header. It changes whenever one of them does (the header test fails until it
/// is raised). A caller that loads the library at run time compares
/// `mograph_abi_version()` with this macro and refuses a library built for another
/// header, which would read its structs wrongly.
pub const MOGRAPH_ABI_VERSION: u32 = 3;

/// The `MOGRAPH_ABI_VERSION` this library was built with.
#[no_mangle]
pub extern "C" fn mograph_abi_version() -> u32 {
    MOGRAPH_ABI_VERSION
}

/// Version of this library, e.g. "0.1.0" (static, NUL-terminated).
#[no_mangle]
pub extern "C" fn mograph_version() -> *const c_char {
    const V: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    V.as_ptr().cast()
}
