//! The transition network (DESIGN §5): a DCT-GCN that fills the `missing` frames of a jump from
//! the `context` frames before it and the `context` frames after it.
//!
//! - [`data`]: windows cut from the training takes, split by take, normalized with the runtime's
//!   own [`Facing`](mograph_runtime::transition::Facing) and DCT basis;
//! - [`model`]: the burn model and its training ([`train`]);
//! - [`reference`]: the float network as plain Rust (the same math as the runtime's int8 one);
//! - [`quantize`]: int8 per output channel and the section encoder;
//! - [`calibrate`]: the same int8 format, rounded with calibration windows (GPTQ, clipping,
//!   bias correction);
//! - [`eval`]: zero velocity, linear interpolation, float and int8 on held-out windows.
//!
//! Shapes, layout and arithmetic are documented in `mograph_runtime::transition`.

pub mod calibrate;
pub mod data;
pub mod eval;
#[cfg(feature = "train")]
pub mod model;
pub mod quantize;
pub mod reference;

#[cfg(all(test, feature = "train"))]
mod tests;

pub use calibrate::{calibration_coefs, quantize_calibrated, CalibOptions};
pub use data::{split_by_sequence, Split};
pub use eval::{evaluate, EvalReport};
#[cfg(feature = "train")]
pub use model::train;
pub use quantize::{encode_section, quantize, quantize_float, QuantizedNet};
pub use reference::{FloatLayer, FloatNet};

use std::time::Duration;

/// Training options.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Frames in the gap.
    pub missing: usize,
    /// Known frames on each side.
    pub context: usize,
    /// DCT coefficients kept (of `2 * context + missing`).
    pub dct_keep: usize,
    /// Hidden width of the graph convolutions.
    pub hidden: usize,
    /// Residual blocks (two graph convolutions each).
    pub blocks: usize,
    /// Passes over the training windows at most.
    pub epochs: usize,
    /// Windows per step.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Learning rate factor applied after each validation check.
    pub lr_decay: f64,
    /// Seed of initialization and shuffling.
    pub seed: u64,
    /// Stop when training has run this long (the best weights so far are kept).
    pub time_budget: Option<Duration>,
    /// Frames between window starts.
    pub stride: usize,
    /// Every `val_every`-th take (by index, starting at take `val_every - 1`) is validation.
    pub val_every: usize,
    /// Steps between validation checks (also one at the end of every epoch).
    pub check_every: usize,
    /// Stop after this many checks without a new best.
    pub patience: usize,
    /// Validation windows used per check at most (evenly spaced over the validation takes).
    pub max_val_windows: usize,
    /// Loss weight of the known frames (the gap's weight is 1).
    pub known_weight: f32,
    /// Root, left-hip and right-hip joints (canonical: Hips, LeftUpLeg, RightUpLeg).
    pub facing_joints: [usize; 3],
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            missing: 10,
            context: 10,
            dct_keep: 20,
            hidden: 64,
            blocks: 2,
            epochs: 50,
            batch: 64,
            lr: 2e-3,
            lr_decay: 0.97,
            seed: 1,
            time_budget: None,
            stride: 5,
            val_every: 8,
            check_every: 250,
            patience: 6,
            max_val_windows: 3000,
            known_weight: 0.1,
            facing_joints: [0, 4, 1],
            progress: true,
        }
    }
}

/// What training measured on its validation takes (errors in metres, mean per joint over the
/// gap frames).
#[derive(Clone, Debug, Default)]
pub struct TrainReport {
    /// Training windows.
    pub train_windows: usize,
    /// Validation windows used per check.
    pub val_windows: usize,
    /// Validation takes.
    pub val_sequences: usize,
    /// Steps run.
    pub steps: usize,
    /// Epochs started.
    pub epochs: usize,
    /// Wall time.
    pub seconds: f64,
    /// Linear interpolation on the validation windows.
    pub val_interp: f64,
    /// The best network on the validation windows.
    pub val_best: f64,
    /// (step, mean training loss since the last check, validation error) per check.
    pub history: Vec<(usize, f64, f64)>,
}

/// A trained float network and its validation report.
#[derive(Clone, Debug)]
pub struct TrainedNet {
    /// The weights (the best validation check's).
    pub net: FloatNet,
    /// Validation report.
    pub report: TrainReport,
}
