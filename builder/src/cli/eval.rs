//! `mograph eval prediction|completion|pose-search`: the paper's tables on held-out data.

use crate::eval::completion::{self, CompletionProtocol};
use crate::eval::pose_search::{self, PoseSearchProtocol};
use crate::eval::prediction::{self, PredictionProtocol};
use crate::eval::{prepare, DataSpec, Report};
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use mograph_runtime::search::SearchMode;
use std::path::PathBuf;

/// Which table.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Kind {
    /// DLow-protocol prediction: APD, ADE, FDE, MMADE, MMFDE.
    Prediction,
    /// Gap filling (L2P, NPSS) and long completion (foot skating, jerk, ...).
    Completion,
    /// mAP, P@5, P@10, QPS per code length and cluster count.
    PoseSearch,
}

/// Arguments of `mograph eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Which evaluation.
    #[arg(value_enum)]
    pub kind: Kind,
    /// Training data: files, folders or `@list.txt` (the graph is built from it).
    #[arg(long, num_args = 1.., required = true)]
    pub train: Vec<PathBuf>,
    /// Held-out data: files, folders or `@list.txt`.
    #[arg(long, num_args = 1.., required = true)]
    pub test: Vec<PathBuf>,
    /// A graph already built from the training part (at the evaluation's rate).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Prediction preset: h36m (50 Hz, H = 25, F = 100) or humaneva (60 Hz, H = 15, F = 60).
    #[arg(long, default_value = "h36m")]
    pub preset: String,
    /// Resample to this rate (prediction: the preset's rate unless given).
    #[arg(long)]
    pub fps: Option<f32>,
    /// Write the results here as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the markdown table here too.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// At most this many test windows (prediction; per gap for completion), evenly spread; 0 = all.
    #[arg(long, default_value_t = 0)]
    pub windows: usize,
    /// Samples per prediction window (K).
    #[arg(long, default_value_t = 50)]
    pub samples: usize,
    /// Stride of the training windows nearest-neighbour prediction retrieves from.
    #[arg(long, default_value_t = 25)]
    pub train_stride: usize,
    /// Transition network section (.mgtn) for the completion baseline (default: the graph's own,
    /// when `--graph` has one).
    #[arg(long)]
    pub transition_net: Option<PathBuf>,
    /// Stride between gap-filling windows.
    #[arg(long, default_value_t = 40)]
    pub gap_stride: usize,
    /// Long-completion pairs per length.
    #[arg(long, default_value_t = 20)]
    pub pairs: usize,
    /// Long-completion lengths in seconds.
    #[arg(long, value_delimiter = ',', default_value = "1,5,10,20,30")]
    pub seconds: Vec<f32>,
    /// Pose-search queries.
    #[arg(long, default_value_t = 1000)]
    pub queries: usize,
    /// Pose-search positive threshold (aligned RMS joint distance, metres).
    #[arg(long, default_value_t = 0.1)]
    pub threshold: f32,
    /// Pose-search code lengths.
    #[arg(long, value_delimiter = ',', default_value = "12,24,48,64,72,96")]
    pub code_bits: Vec<usize>,
    /// Pose-search cluster counts.
    #[arg(long, value_delimiter = ',', default_value = "20,40,60,80,100")]
    pub clusters: Vec<usize>,
}

/// Runs `mograph eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let report = evaluate(&a)?;
    println!("{}", report.markdown);
    if let Some(p) = &a.json {
        report.write_json(p)?;
    }
    if let Some(p) = &a.markdown {
        crate::atomic::write(p, report.markdown.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

/// Runs the evaluation `a` asks for.
pub fn evaluate(a: &EvalArgs) -> anyhow::Result<Report> {
    let mut spec = DataSpec {
        train: a.train.clone(),
        test: a.test.clone(),
        graph: a.graph.clone(),
        fps: a.fps,
    };
    match a.kind {
        Kind::Prediction => {
            let (fps, h, f) = prediction::preset(&a.preset)?;
            if let Some(given) = a.fps {
                if (given - fps).abs() > 1e-3 {
                    bail!(
                        "--preset {} is at {fps} fps; --fps {given} disagrees",
                        a.preset
                    );
                }
            }
            spec.fps = Some(fps);
            let data = prepare(&spec, true)?;
            prediction::evaluate(
                &data,
                &PredictionProtocol {
                    history: h,
                    future: f,
                    samples: a.samples,
                    tau: 0.5,
                    max_windows: a.windows,
                    train_stride: a.train_stride,
                    max_jumps: 6,
                },
            )
        }
        Kind::Completion => {
            let data = prepare(&spec, true)?;
            let net = match &a.transition_net {
                Some(p) => {
                    Some(std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?)
                }
                None => None,
            };
            completion::evaluate(
                &data,
                &CompletionProtocol {
                    seed: 10,
                    gaps: vec![5, 15, 30, 45],
                    gap_stride: a.gap_stride,
                    max_windows: a.windows,
                    seconds: a.seconds.clone(),
                    pairs: a.pairs,
                    long_jumps: 15,
                    foot_height: 0.025,
                },
                net.as_deref(),
            )
        }
        Kind::PoseSearch => {
            if a.graph.is_some() {
                bail!("eval pose-search rebuilds the index for every setting from --train; leave out --graph");
            }
            let data = prepare(&spec, false)?;
            pose_search::evaluate(
                &data,
                &PoseSearchProtocol {
                    queries: a.queries,
                    threshold: a.threshold,
                    list: 100,
                    code_bits: a.code_bits.clone(),
                    clusters: a.clusters.clone(),
                    default_clusters: 80,
                    default_bits: 48,
                    mode: SearchMode::DEFAULT_HASHED,
                },
            )
        }
    }
}
