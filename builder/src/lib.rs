//! mograph builder: reads mocap, builds the motion graph, writes the `.mgb` blob.
//!
//! Data flows through the modules in this order: [`ingest`] -> [`graph`] -> [`index`] ->
//! [`blob`]; [`pipeline`] strings them together and [`cli`] is the command line on top.
//! [`query`], [`output`] and [`render`] are host-side helpers around the runtime's jobs.

pub mod atomic;
pub mod blob;
pub mod bvh_out;
pub mod cli;
pub mod eval;
pub mod gltf_out;
pub mod graph;
pub mod index;
pub mod output;
pub mod pipeline;
pub mod progress;
pub mod query;
pub mod render;
pub mod rotations;
pub mod transition;

/// The mocap readers (`builder/ingest/`, the `mograph-ingest` crate).
pub use mograph_ingest as ingest;
