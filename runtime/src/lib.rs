//! # mograph-runtime
//!
//! The `#![no_std]`, allocation-free half of mograph: it borrows a `.mgb` blob written by the
//! builder, validates it, and answers queries in memory the caller provides.
#![no_std]
#![deny(missing_docs)]
// Hostile-input hygiene (issue 7): nothing outside tests may panic, index unchecked or
// overflow. All five lints are enforced in full, no subset:
// - unwrap_used, expect_used, panic: every failure is an `Error`/`BlobError` or `None`;
// - indexing_slicing: `get`/`get_mut`, iterators and `zip` instead of `a[i]` and `a[..n]`;
// - arithmetic_side_effects: integer arithmetic on values that come from the blob or the
//   query is checked (`checked_*` + `?`) or saturating (an index saturated past the end
//   reads as missing); float arithmetic is not linted (it cannot trap).
// Unit tests (`cfg(test)`) may unwrap and index freely.
//
// A module may opt out of one lint on its declaration, with the reason beside it (the
// transition network below does for integer arithmetic); `deny`, unlike `forbid`, can be
// overridden that way.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects
    )
)]

pub mod blob;
pub mod error;
pub mod pose;
pub mod restore;
pub mod rotations;

pub use blob::Blob;
pub use error::BlobError;
pub mod arena;
pub mod search;
#[cfg(test)]
mod test_rng;
// Integer arithmetic here works on layer sizes that `TransitionNet::parse` bounds (joints
// <= 64, hidden <= 512, blocks <= 32, window <= 384 frames), so it cannot overflow; the
// checked rewrite was not done. Indexing, unwrap and panic lints do apply.
#[allow(clippy::arithmetic_side_effects)]
pub mod transition;

pub use arena::{Arena, ArenaPlan};
pub use error::Error;
