//! Trains the transition network on mocap takes, rounds it to int8 with calibration windows
//! from the training takes, evaluates both on held-out takes (every `--every`-th input take, or
//! the `--test` takes) and prints the comparison as a markdown table.
//!
//! ```text
//! cargo run --release -p mograph --features train --example train_transitions -- \
//!     @bn_train.txt --test @bn_test.txt --minutes 8 --save-float bn-float.json --out bn.mgtn
//! # re-round the saved float weights without training:
//! ... train_transitions -- @bn_train.txt --test @bn_test.txt --load-float bn-float.json --out bn.mgtn
//! # everything for training (no evaluation):
//! ... train_transitions -- data/cmu-expmap --every 0 --out cmu-expmap.mgtn
//! ```

use clap::Parser;
use mograph::pipeline::{self, BuildOptions};
use mograph::transition::{self, TrainOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Parser)]
struct Args {
    /// Mocap files or folders.
    inputs: Vec<PathBuf>,
    /// Hold out every N-th take for the final evaluation (0: none, train on everything).
    #[arg(long, default_value_t = 5)]
    every: usize,
    /// Training time budget in minutes.
    #[arg(long, default_value_t = 9.0)]
    minutes: f64,
    /// Frame rate to resample to.
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    #[arg(long)]
    missing: Option<usize>,
    #[arg(long)]
    dct_keep: Option<usize>,
    #[arg(long)]
    hidden: Option<usize>,
    #[arg(long)]
    blocks: Option<usize>,
    #[arg(long)]
    batch: Option<usize>,
    #[arg(long)]
    lr: Option<f64>,
    #[arg(long)]
    stride: Option<usize>,
    #[arg(long)]
    epochs: Option<usize>,
    #[arg(long)]
    seed: Option<u64>,
    /// Write the encoded section here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Held-out takes (files, folders or @list.txt); without it every `--every`-th input take
    /// is held out.
    #[arg(long, num_args = 1..)]
    test: Vec<PathBuf>,
    /// Write the trained float weights here (JSON), to quantize again without retraining.
    #[arg(long)]
    save_float: Option<PathBuf>,
    /// Calibration windows (from the training takes) for the int8 rounding.
    #[arg(long, default_value_t = 2048)]
    calib: usize,
    /// int8 rounding, one letter per step: g error-compensating (GPTQ), m clipping scale by
    /// weighted error, b bias correction, o act order, r refit A, f aim at the float network's
    /// own activations (refits W too); empty: round to nearest.
    #[arg(long, default_value = "gmbrf")]
    quant: String,
    /// Other roundings (`;`-separated `--quant` values) to report against float too.
    #[arg(long, default_value = "")]
    compare: String,
    /// Write 256 held-out windows here (world positions, f32 little-endian, frame-major, each
    /// `(2 context + missing) x joints x 3`), for `cargo bench -p mograph-runtime`.
    #[arg(long)]
    save_windows: Option<PathBuf>,
    /// Skip training: read the float weights from this JSON file (`--save-float`'s output).
    #[arg(long)]
    load_float: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let t0 = Instant::now();
    let db = pipeline::load(
        &a.inputs,
        &BuildOptions {
            fps: Some(a.fps),
            skip_bad: true,
            ..Default::default()
        },
    )?;
    eprintln!(
        "loaded {} takes, {} frames in {:.1} s",
        db.sequences.len(),
        db.positions.len() / db.joints,
        t0.elapsed().as_secs_f64()
    );
    let split = if a.test.is_empty() {
        transition::split_by_sequence(&db.positions, &db.sequences, db.joints, a.every)
    } else {
        let test = pipeline::load(
            &a.test,
            &BuildOptions {
                fps: Some(a.fps),
                skip_bad: true,
                ..Default::default()
            },
        )?;
        anyhow::ensure!(
            test.joints == db.joints,
            "held-out takes have another skeleton"
        );
        transition::Split {
            train_positions: db.positions.clone(),
            train_sequences: db.sequences.clone(),
            test_positions: test.positions,
            test_sequences: test.sequences,
        }
    };
    eprintln!(
        "{} training takes, {} held-out takes",
        split.train_sequences.len(),
        split.test_sequences.len()
    );
    let d = TrainOptions::default();
    let opts = TrainOptions {
        missing: a.missing.unwrap_or(d.missing),
        dct_keep: a.dct_keep.unwrap_or(d.dct_keep),
        hidden: a.hidden.unwrap_or(d.hidden),
        blocks: a.blocks.unwrap_or(d.blocks),
        batch: a.batch.unwrap_or(d.batch),
        lr: a.lr.unwrap_or(d.lr),
        stride: a.stride.unwrap_or(d.stride),
        epochs: a.epochs.unwrap_or(d.epochs),
        seed: a.seed.unwrap_or(d.seed),
        time_budget: Some(Duration::from_secs_f64(a.minutes * 60.0)),
        ..d
    };
    let (net, seconds) = if let Some(path) = &a.load_float {
        let net = transition::FloatNet::from_json(&std::fs::read_to_string(path)?)?;
        eprintln!(
            "read float weights from {}, shape {:?}",
            path.display(),
            net.shape
        );
        (net, 0.0)
    } else {
        let trained = transition::train(
            &split.train_positions,
            &split.train_sequences,
            db.joints,
            &opts,
        )?;
        let r = &trained.report;
        eprintln!(
            "trained {} steps ({} epochs) on {} windows in {:.1} s; validation {:.2} mm (linear {:.2} mm, {} windows of {} takes)",
            r.steps,
            r.epochs,
            r.train_windows,
            r.seconds,
            1e3 * r.val_best,
            1e3 * r.val_interp,
            r.val_windows,
            r.val_sequences
        );
        for (step, loss, val) in &r.history {
            eprintln!(
                "  step {step:6}  train loss {:.2} mm  val {:.2} mm",
                1e3 * loss,
                1e3 * val
            );
        }
        if let Some(path) = &a.save_float {
            std::fs::write(path, trained.net.to_json())?;
        }
        (trained.net, r.seconds)
    };
    let calib = transition::calibration_coefs(
        &net,
        &split.train_positions,
        &split.train_sequences,
        db.joints,
        a.calib,
    );
    let quant = |flags: &str| {
        let t1 = Instant::now();
        let q = if flags.is_empty() || calib.is_empty() {
            transition::quantize_float(&net)
        } else {
            let has = |c| flags.contains(c);
            let o = transition::CalibOptions {
                gptq: has('g'),
                mse_scale: has('m'),
                bias_correction: has('b'),
                act_order: has('o'),
                refit_a: has('r'),
                float_target: has('f'),
                ..Default::default()
            };
            transition::quantize_calibrated(&net, &calib, &o)
        };
        eprintln!(
            "int8 rounding '{flags}' on {} training windows in {:.1} s",
            calib.len(),
            t1.elapsed().as_secs_f64()
        );
        q
    };
    let have_test = !split.test_sequences.is_empty();
    if have_test {
        for flags in a.compare.split(';').filter(|f| *f != a.quant) {
            let r = transition::evaluate(
                &net,
                &quant(flags),
                &split.test_positions,
                &split.test_sequences,
                db.joints,
                opts.stride,
            )?;
            eprintln!(
                "  int8 '{flags}': {:.3} mm, {:+.2}% vs float ({:.3} mm), max diff {:.2} mm",
                1e3 * r.int8,
                100.0 * (r.int8 / r.float - 1.0),
                1e3 * r.float,
                1e3 * r.max_float_int8_diff
            );
        }
    }
    let q = quant(&a.quant);
    if let Some(out) = &a.out {
        std::fs::write(out, transition::encode_section(&q))?;
        eprintln!("wrote {}", out.display());
    }
    if !have_test {
        eprintln!("no held-out takes: nothing to evaluate");
        return Ok(());
    }
    if let Some(path) = &a.save_windows {
        let t = net.shape.window();
        let starts = transition::data::window_starts(&split.test_sequences, t, opts.stride);
        let keep = starts.len().min(256);
        let mut bytes = Vec::new();
        for i in 0..keep {
            let s0 = starts[i * starts.len() / keep];
            for p in &split.test_positions[s0 * db.joints..(s0 + t) * db.joints] {
                for v in p {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        std::fs::write(path, bytes)?;
        eprintln!("wrote {keep} held-out windows to {}", path.display());
    }
    let report = transition::evaluate(
        &net,
        &q,
        &split.test_positions,
        &split.test_sequences,
        db.joints,
        opts.stride,
    )?;
    let names = |v: &[PathBuf]| {
        v.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let title = if a.test.is_empty() {
        names(&a.inputs)
    } else {
        format!(
            "trained on {}, held out {}",
            names(&a.inputs),
            names(&a.test)
        )
    };
    println!("{}", report.markdown(&title));
    println!("training wall time {:.1} s; shape {:?}", seconds, net.shape);
    Ok(())
}
