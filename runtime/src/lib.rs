//! # mograph-runtime
//!
//! The `#![no_std]`, allocation-free half of mograph: it borrows a `.mgb` blob written by the
//! builder, validates it, and answers queries in memory the caller provides.
//!
//! Every query is a *job*: a plain struct of inputs and caller-owned outputs, with
//! `validate()` and `run(&mut Arena)`. The arena is one `&mut [u8]` the caller owns; each
//! job says how many bytes it needs (`arena_bytes`) before it runs, and a smaller arena
//! is an [`Error::ArenaTooSmall`], never a crash. Nothing is allocated, nothing panics.
//!
//! ## Quick start
//!
//! A 2-second completion between two poses, restored into frames, then 5 futures after
//! the same start. The blob is the golden test graph (five CMU takes at 30 fps, built by
//! `mograph build`); poses are global joint positions in metres, [`Blob::joints`] of them
//! in the blob's canonical order (here database frames stand in for a character's).
//!
//! ```
//! use mograph_runtime::blob::MAX_JOINTS;
//! use mograph_runtime::restore::{RestoreJob, RestoreOptions};
//! use mograph_runtime::search::{
//!     CompletionJob, CompletionOptions, PathPlan, PredictionJob, PredictionOptions,
//! };
//! use mograph_runtime::{Arena, Blob, Error};
//!
//! # fn main() -> Result<(), Error> {
//! let bytes: &[u8] = include_bytes!("../../tests/golden/cmu30.mgb"); // or flash, or a file
//! let blob = Blob::open(bytes)?; // checks every section once; borrows, never copies
//! let j = blob.joints();
//!
//! let mut start = [[0.0f32; 3]; MAX_JOINTS];
//! let mut end = [[0.0f32; 3]; MAX_JOINTS];
//! blob.pose(100, &mut start).expect("frame 100");
//! blob.pose(400, &mut end).expect("frame 400");
//! let (start, end) = (&start[..j], &end[..j]);
//!
//! // One arena for every job, sized for the largest (here: the search).
//! let options = CompletionOptions::default();
//! let mut memory = vec![0u8; CompletionJob::arena_bytes(&blob, &options)];
//!
//! // Search: up to K = 3 different paths through the graph, best first.
//! let frames = (2.0 * blob.fps()) as u32 + 1;
//! let mut paths = [PathPlan::default(); 3];
//! let found = CompletionJob {
//!     blob: &blob,
//!     start,
//!     end,
//!     frames,
//!     options,
//!     out: &mut paths,
//! }
//! .run(&mut Arena::new(&mut memory))?;
//! assert!(found >= 1);
//!
//! // Restore: the best path into `frames` poses that start on `start` and end on `end`.
//! let best = &paths[0];
//! let mut motion = vec![[0.0f32; 3]; frames as usize * j];
//! let need = RestoreJob::arena_bytes(&blob, best.frames() as usize, frames as usize);
//! memory.resize(memory.len().max(need), 0);
//! RestoreJob {
//!     blob: &blob,
//!     plan: best,
//!     start,
//!     end: Some(end),
//!     options: RestoreOptions::default(),
//!     out: &mut motion,
//! }
//! .run(&mut Arena::new(&mut memory))?;
//! // The first frame is the start pose (to float rounding), the last the end pose up to
//! // where on the floor the motion arrives.
//! let gap = motion.iter().zip(start).flat_map(|(a, b)| (0..3).map(move |i| a[i] - b[i]));
//! assert!(gap.fold(0.0f32, |m, d| m.max(d.abs())) < 1e-5);
//!
//! // Prediction: 5 futures of 1 s after the observed frames (oldest first, frame-major).
//! let mut history = vec![[0.0f32; 3]; 10 * j];
//! for (f, pose) in history.chunks_exact_mut(j).enumerate() {
//!     blob.pose(91 + f, pose).expect("frames 91..=100");
//! }
//! let options = PredictionOptions::default();
//! let need = PredictionJob::arena_bytes(&options);
//! memory.resize(memory.len().max(need), 0);
//! let mut futures = [PathPlan::default(); 5];
//! let found = PredictionJob {
//!     blob: &blob,
//!     history: &history,
//!     horizon: blob.fps() as u32,
//!     options,
//!     out: &mut futures,
//! }
//! .run(&mut Arena::new(&mut memory))?;
//! assert_eq!(found, 5);
//! // Each future restores like a completion, from the last observed pose with `end: None`.
//!
//! // Too little memory is an error that says how much is needed, not a crash.
//! let mut small = [0u8; 64];
//! let too_small = CompletionJob {
//!     blob: &blob,
//!     start,
//!     end,
//!     frames,
//!     options: CompletionOptions::default(),
//!     out: &mut paths,
//! }
//! .run(&mut Arena::new(&mut small));
//! assert!(matches!(too_small, Err(Error::ArenaTooSmall { .. })));
//! # Ok(())
//! # }
//! ```
//!
//! ## A character's pose in, rotations out
//!
//! An engine knows its character as local joint rotations and a root translation. With a
//! blob built with rotations, [`rotations::SourcePoseJob`] makes that the query pose, and
//! [`rotations::RotationRestoreJob`] gives back rotations to play that start on it:
//!
//! ```
//! use mograph_runtime::restore::RestoreOptions;
//! use mograph_runtime::rotations::{RotationRestoreJob, SourcePoseJob};
//! use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan};
//! use mograph_runtime::{Arena, Blob, Error};
//!
//! # fn main() -> Result<(), Error> {
//! # let bytes: &[u8] = include_bytes!("../../tests/golden/cmu30.mgb");
//! let blob = Blob::open(bytes)?;
//! let rot = blob.rotations().expect("built with rotations");
//! let (s, slots, j) = (rot.joints(), rot.translation_slots(), blob.joints());
//!
//! // The character: here database frames 100 and 400 as the source skeleton plays them.
//! let played = |f: usize| {
//!     let mut q = vec![[0.0f32; 4]; s];
//!     rot.frame(f, &mut q).expect("a frame");
//!     let t: Vec<[f32; 3]> = (0..slots).map(|k| rot.translation(f, k).unwrap()).collect();
//!     (q, t)
//! };
//! let ((q0, t0), (q1, t1)) = (played(100), played(400));
//! let as_query = |q: &[[f32; 4]], t: &[[f32; 3]]| -> Result<Vec<[f32; 3]>, Error> {
//!     let mut pose = vec![[0.0f32; 3]; j];
//!     let offset_set = 0; // the bone lengths of take 0's performer
//!     SourcePoseJob { blob: &blob, rotations: q, translations: t, offset_set, out: &mut pose }
//!         .run()?;
//!     Ok(pose)
//! };
//! let (start, end) = (as_query(&q0, &t0)?, as_query(&q1, &t1)?);
//!
//! let options = CompletionOptions::default();
//! let mut memory = vec![0u8; CompletionJob::arena_bytes(&blob, &options)];
//! let frames = 61u32;
//! let mut paths = [PathPlan::default(); 1];
//! CompletionJob { blob: &blob, start: &start, end: &end, frames, options, out: &mut paths }
//!     .run(&mut Arena::new(&mut memory))?;
//!
//! // Rotations to play, starting on the character's own rotations.
//! let need = RotationRestoreJob::arena_bytes(&blob, paths[0].frames() as usize, 61);
//! memory.resize(memory.len().max(need), 0);
//! let mut quats = vec![[0.0f32; 4]; 61 * s];
//! let mut trans = vec![[0.0f32; 3]; 61 * slots];
//! RotationRestoreJob {
//!     blob: &blob,
//!     plan: &paths[0],
//!     start: &start,
//!     end: Some(&end),
//!     start_rotations: Some(&q0),
//!     end_rotations: Some(&q1),
//!     options: RestoreOptions::default(),
//!     out_rotations: &mut quats,
//!     out_translations: &mut trans,
//! }
//! .run(&mut Arena::new(&mut memory))?;
//! let first = as_query(&quats[..s], &trans[..slots])?;
//! let gap = first.iter().zip(&start).flat_map(|(a, b)| (0..3).map(move |i| a[i] - b[i]));
//! assert!(gap.fold(0.0f32, |m, d| m.max(d.abs())) < 1e-3); // the first frame is the character
//! # Ok(())
//! # }
//! ```
//!
//! Pose search alone is [`search::PoseSearchJob`]. The C ABI (`capi/`) wraps these same
//! jobs for C, C#, Python and WASM callers.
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
