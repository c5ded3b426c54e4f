//! `mograph eval prediction|completion|pose-search`: the paper's tables on held-out data.

use crate::cli::{DiversityArgs, FootLockArgs};
use crate::eval::completion::{self, CompletionProtocol};
use crate::eval::pose_search::{self, PoseSearchProtocol};
use crate::eval::prediction::{self, PredictionProtocol};
use crate::eval::{plot, prepare, DataSpec, Report};
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use mograph_runtime::search::SearchMode;
use serde_json::Value;
use std::path::{Path, PathBuf};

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
    /// Map both parts onto the canonical joints with this file, for a rig no built-in
    /// table knows (README, "Your own rig").
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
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
    /// Prediction: also run the graph search with these jump limits J (APD and ADE as J
    /// varies: a second table, JSON under `graph.jumps.J`); the main table keeps J = 6.
    #[arg(long, value_delimiter = ',')]
    pub jumps: Vec<u8>,
    /// Write PNG plots to `PREFIX-<plot>.png`: prediction with `--jumps`: `apd-ade`;
    /// prediction and pose-search: `penalty-curve` (the graph's transition selection);
    /// pose-search: `qps-map`.
    #[arg(long, value_name = "PREFIX")]
    pub plots: Option<PathBuf>,
    /// Pose-search cluster counts.
    #[arg(long, value_delimiter = ',', default_value = "20,40,60,80,100")]
    pub clusters: Vec<usize>,
    /// Pose-search re-rank counts, tried at 80 clusters and 48 bits (each at least the
    /// list length, 100); `--rerank` with no value for none.
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "128,256,512,1024")]
    pub rerank: Vec<u16>,
    /// Completion: the search's cost per metre of foot slide in the frames a path plays.
    #[arg(long, default_value_t = 0.0)]
    pub slide_weight: f32,
    /// Completion: meet the end pose where it stands, bending the graph's results onto it
    /// (`RestoreOptions::place_end`), with the search preferring paths that land near it.
    #[arg(long)]
    pub place_end: bool,
    /// Completion: the search's cost per metre that a path would land from the end pose
    /// (`CompletionOptions::placement_weight`; default: the CLI's with `--place-end`, else 0).
    #[arg(long)]
    pub placement_weight: Option<f32>,
    /// Prediction: how far apart the graph's K futures are picked (the search's diversity
    /// pass; the runtime's defaults unless given).
    #[command(flatten)]
    pub diversity: DiversityArgs,
    /// Completion and prediction: the foot lock of the graph's results (`--no-foot-lock`
    /// for the before/after comparison of issue 6).
    // Last: clap lists the flattened flags under their own heading.
    #[command(flatten)]
    pub lock: FootLockArgs,
}

impl EvalArgs {
    /// Restore options for the graph's results: the runtime's, with the foot-lock flags.
    fn restore_options(&self) -> mograph_runtime::restore::RestoreOptions {
        self.lock.apply(mograph_runtime::restore::RestoreOptions {
            place_end: self.place_end,
            ..Default::default()
        })
    }
}

/// Checks the numbers that can be checked before the data is read and the graph built,
/// so that a typo does not wait for them (or, for `--queries 0`, time an empty pass
/// forever).
fn check_args(a: &EvalArgs) -> anyhow::Result<()> {
    if let Some(f) = a.fps {
        anyhow::ensure!(f > 0.0 && f <= 1000.0, "--fps must be in (0, 1000]");
    }
    for (name, v) in [
        ("--samples", a.samples),
        ("--train-stride", a.train_stride),
        ("--gap-stride", a.gap_stride),
        ("--queries", a.queries),
    ] {
        anyhow::ensure!(v >= 1, "{name} must be at least 1");
    }
    if let Some(s) = a.seconds.iter().find(|s| !(**s > 0.0 && **s <= 600.0)) {
        bail!("--seconds {s}: every long-completion length must be in (0, 600]");
    }
    anyhow::ensure!(
        a.threshold > 0.0 && a.threshold.is_finite(),
        "--threshold must be a positive distance in metres"
    );
    Ok(())
}

/// Runs `mograph eval`.
pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    // An evaluation can take minutes: find out now if its files cannot be written.
    let plot = a
        .plots
        .as_deref()
        .map(|prefix| plot_path(prefix, "apd-ade"));
    for p in [a.json.as_ref(), a.markdown.as_ref(), plot.as_ref()]
        .into_iter()
        .flatten()
    {
        crate::atomic::check_writable(p)?;
    }
    let report = evaluate(&a)?;
    println!("{}", report.markdown);
    if let Some(p) = &a.json {
        report.write_json(p)?;
    }
    if let Some(p) = &a.markdown {
        crate::atomic::write(p, report.markdown.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    if let Some(prefix) = &a.plots {
        for p in plots(&a, &report, prefix)? {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `PREFIX-name.png`.
fn plot_path(prefix: &Path, name: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_owned();
    s.push(format!("-{name}.png"));
    PathBuf::from(s)
}

/// Draws the plots of `report` (see `--plots`); the files written.
pub fn plots(a: &EvalArgs, report: &Report, prefix: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let json = report.json();
    let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut written = Vec::new();
    if let Some(c) = &report.curve {
        let path = plot_path(prefix, "penalty-curve");
        let nodes = c.values.len();
        plot::penalty_curve(
            &path,
            &format!("Transition selection: penalty reduction ({nodes} nodes picked in turn)"),
            &c.values,
            c.knee_k,
            c.chosen_k,
        )?;
        written.push(path);
    }
    match a.kind {
        Kind::Prediction => {
            if let Some(by_j) = json["graph"]["jumps"].as_object() {
                let mut pts: Vec<(u32, f64, f64)> = by_j
                    .iter()
                    .filter_map(|(k, v)| Some((k.parse().ok()?, num(&v["APD"]), num(&v["ADE"]))))
                    .collect();
                pts.sort_by_key(|p| p.0);
                let refs: Vec<(&str, f64, f64)> = [
                    ("zero velocity", "zero_velocity"),
                    ("nearest neighbour", "nearest_neighbour"),
                ]
                .iter()
                .map(|(label, key)| (*label, num(&json[key]["APD"]), num(&json[key]["ADE"])))
                .collect();
                let pr = &json["protocol"];
                let path = plot_path(prefix, "apd-ade");
                plot::apd_vs_ade(
                    &path,
                    &format!(
                        "Prediction {}: APD vs ADE as J varies (H = {}, F = {}, K = {}, {} windows)",
                        a.preset, pr["history"], pr["future"], pr["K"], pr["windows"]
                    ),
                    &pts,
                    &refs,
                )?;
                written.push(path);
            }
        }
        Kind::PoseSearch => {
            let pr = &json["protocol"];
            let series = |group: &str, unit: &str| -> Vec<(String, f64, f64)> {
                let mut v: Vec<(usize, f64, f64)> = json["graph"][group]
                    .as_object()
                    .map(|m| {
                        m.iter()
                            .filter_map(|(k, v)| {
                                Some((k.parse().ok()?, num(&v["mAP"]), num(&v["QPS"])))
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                v.sort_by_key(|p| p.0);
                v.into_iter()
                    .map(|(k, m, q)| (format!("{k} {unit}"), m, q))
                    .collect()
            };
            let bits_name = format!("code length ({} clusters)", pr["default_clusters"]);
            let clusters_name = format!("cluster count ({} bits)", pr["default_bits"]);
            let rerank_name = format!(
                "re-rank count ({} clusters, {} bits)",
                pr["default_clusters"], pr["default_bits"]
            );
            let s = [
                plot::QpsSeries {
                    name: &bits_name,
                    points: series("code_bits", "bits"),
                },
                plot::QpsSeries {
                    name: &clusters_name,
                    points: series("clusters", "clusters"),
                },
                plot::QpsSeries {
                    name: &rerank_name,
                    points: series("rerank", "re-ranked"),
                },
            ];
            let s: Vec<plot::QpsSeries> = s.into_iter().filter(|s| !s.points.is_empty()).collect();
            let path = plot_path(prefix, "qps-map");
            plot::qps_vs_map(
                &path,
                &format!(
                    "Pose search: QPS vs mAP ({} queries, threshold {:.2} m, {} database frames)",
                    pr["queries"],
                    num(&pr["threshold_m"]),
                    pr["database_frames"]
                ),
                &s,
                (
                    num(&json["brute_force"]["mAP"]),
                    num(&json["brute_force"]["QPS"]),
                ),
            )?;
            written.push(path);
        }
        Kind::Completion => {}
    }
    Ok(written)
}

/// Runs the evaluation `a` asks for.
pub fn evaluate(a: &EvalArgs) -> anyhow::Result<Report> {
    check_args(a)?;
    let mut spec = DataSpec {
        train: a.train.clone(),
        test: a.test.clone(),
        graph: a.graph.clone(),
        fps: a.fps,
        joint_map: crate::query::read_joint_map(a.joint_map.as_deref())?,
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
                    sweep_jumps: a.jumps.clone(),
                    search: a.diversity.apply(Default::default()),
                    restore: a.restore_options(),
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
                    restore: a.restore_options(),
                    slide_weight: a.slide_weight,
                    placement_weight: crate::query::placement_weight(
                        a.place_end,
                        a.placement_weight,
                    ),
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
                    rerank: a.rerank.clone(),
                },
            )
        }
    }
}
