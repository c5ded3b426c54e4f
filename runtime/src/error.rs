//! Error values. Nothing in the runtime panics; every failure is one of these.

use crate::blob::SectionKind;
use core::fmt;

/// What is wrong with a blob. Each variant names the part that failed validation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlobError {
    /// Fewer bytes than the fixed prefix and header need.
    TooShort {
        /// Bytes given.
        len: usize,
    },
    /// The first eight bytes are not `MOGRAPH\0`.
    BadMagic,
    /// Written by another format version.
    Version {
        /// Version in the blob.
        found: u16,
        /// Version this runtime reads.
        supported: u16,
    },
    /// The header length field is zero, too large or runs past the end.
    HeaderLength {
        /// Claimed header length.
        len: u32,
    },
    /// The header bytes do not match their CRC.
    HeaderChecksum,
    /// The header bytes are not a valid postcard header.
    HeaderDecode,
    /// Written against another section schema.
    Schema {
        /// Hash in the blob.
        found: u32,
        /// Hash this runtime reads.
        expected: u32,
    },
    /// A section's offset or length runs past the end of the blob.
    SectionBounds {
        /// The section.
        kind: SectionKind,
    },
    /// A section does not start on a `SECTION_ALIGN` boundary.
    SectionAlign {
        /// The section.
        kind: SectionKind,
    },
    /// Sections overlap, are out of order, or start inside the header.
    SectionOrder {
        /// The section.
        kind: SectionKind,
    },
    /// A section is listed twice.
    DuplicateSection {
        /// The section.
        kind: SectionKind,
    },
    /// A required section is missing.
    MissingSection {
        /// The section.
        kind: SectionKind,
    },
    /// A section's length does not match the counts in the header.
    SectionLength {
        /// The section.
        kind: SectionKind,
        /// Bytes the counts imply.
        expected: u64,
        /// Bytes found.
        found: u32,
    },
    /// The payload does not match its CRC.
    PayloadChecksum {
        /// CRC in the header.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// A header count or parameter is out of range.
    Count {
        /// Which one.
        what: &'static str,
    },
    /// A value inside a section is out of range.
    Invalid {
        /// The section.
        kind: SectionKind,
        /// Element index.
        index: u32,
        /// What is wrong.
        what: &'static str,
    },
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            BlobError::TooShort { len } => write!(f, "blob too short ({len} bytes)"),
            BlobError::BadMagic => write!(f, "not a mograph blob (bad magic)"),
            BlobError::Version { found, supported } => write!(
                f,
                "blob format version {found}, this runtime reads version {supported}"
            ),
            BlobError::HeaderLength { len } => write!(f, "bad header length {len}"),
            BlobError::HeaderChecksum => write!(f, "header checksum mismatch"),
            BlobError::HeaderDecode => write!(f, "header does not decode"),
            BlobError::Schema { found, expected } => write!(
                f,
                "blob schema {found:08x}, this runtime reads schema {expected:08x} (written by another version of mograph: rebuild it with this one)"
            ),
            BlobError::SectionBounds { kind } => {
                write!(f, "section {} runs past the end of the blob", kind.name())
            }
            BlobError::SectionAlign { kind } => {
                write!(f, "section {} is misaligned", kind.name())
            }
            BlobError::SectionOrder { kind } => {
                write!(
                    f,
                    "section {} overlaps another or is out of order",
                    kind.name()
                )
            }
            BlobError::DuplicateSection { kind } => {
                write!(f, "section {} is listed twice", kind.name())
            }
            BlobError::MissingSection { kind } => {
                write!(f, "required section {} is missing", kind.name())
            }
            BlobError::SectionLength {
                kind,
                expected,
                found,
            } => write!(
                f,
                "section {} has {found} bytes, the header's counts need {expected}",
                kind.name()
            ),
            BlobError::PayloadChecksum { stored, computed } => write!(
                f,
                "payload checksum mismatch (stored {stored:08x}, computed {computed:08x})"
            ),
            BlobError::Count { what } => write!(f, "header count out of range: {what}"),
            BlobError::Invalid { kind, index, what } => {
                write!(f, "section {} element {index}: {what}", kind.name())
            }
        }
    }
}

/// Why a query failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// The blob is invalid.
    Blob(BlobError),
    /// The arena cannot hold what the query needs.
    ArenaTooSmall {
        /// Bytes the query needs (a lower bound when it failed part-way).
        needed: usize,
        /// Bytes given.
        given: usize,
    },
    /// The caller's output buffer is too short.
    OutputTooSmall {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        given: usize,
    },
    /// A pose has the wrong joint count or a non-finite coordinate.
    BadPose {
        /// What is wrong.
        what: &'static str,
    },
    /// An option is out of its allowed range.
    BadOption {
        /// Which option, and its range.
        what: &'static str,
    },
    /// Hashed search asked of a blob built without a pose-search index.
    NoIndex,
}

impl From<BlobError> for Error {
    fn from(e: BlobError) -> Self {
        Error::Blob(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Blob(e) => write!(f, "{e}"),
            Error::ArenaTooSmall { needed, given } => {
                write!(f, "arena too small: needs {needed} bytes, given {given}")
            }
            Error::OutputTooSmall { needed, given } => {
                write!(f, "output buffer too small: needs {needed}, given {given}")
            }
            Error::BadPose { what } => write!(f, "bad pose: {what}"),
            Error::BadOption { what } => write!(f, "bad option: {what}"),
            Error::NoIndex => write!(f, "the blob has no pose-search index (built without one)"),
        }
    }
}
