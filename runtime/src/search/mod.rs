//! Queries: pose search, completion and prediction.
//!
//! The modules read in the order a completion runs: [`pose_search`] finds start and end
//! candidates, [`bound`] computes the per-query jump bound D(·, T), [`slide`] (only with a
//! slide weight) the feet's slide along each take, [`beam`] grows paths, [`plan`] is what it
//! returns.

pub mod beam;
pub mod bound;
pub mod complete;
mod heap;
pub mod placement;
pub mod plan;
pub mod pose_search;
pub mod predict;
pub mod slide;
pub mod spread;

pub use complete::{CompletionJob, CompletionOptions};
pub use plan::{PathPlan, Segment};
pub use pose_search::{PoseMatch, PoseSearchJob, SearchMode};
pub use predict::{PredictionJob, PredictionOptions};
