//! Prediction, the DLow protocol: test windows of H history + F future frames taken with
//! stride H from the held-out takes; poses root-relative in metres with the root dropped;
//! K samples per window; APD, ADE, FDE, MMADE, MMFDE (multi-modal ground truth: the futures
//! of every test window whose last history pose lies within tau of this window's).

use super::metrics::{ade, apd, fde, multimodal, root_relative};
use super::{cell, spread, window_starts, EvalData, Report};
use crate::query;
use anyhow::ensure;
use mograph_runtime::search::PredictionOptions;
use mograph_runtime::transition::Facing;
use rayon::prelude::*;

/// Protocol parameters.
#[derive(Clone, Debug)]
pub struct PredictionProtocol {
    /// History frames H.
    pub history: usize,
    /// Future frames F.
    pub future: usize,
    /// Samples per window K.
    pub samples: usize,
    /// Multi-modal threshold on the last history pose (flattened root-relative L2, metres).
    pub tau: f64,
    /// At most this many test windows (evenly spread; 0 = all).
    pub max_windows: usize,
    /// Stride of the training windows the nearest-neighbour baseline retrieves from.
    pub train_stride: usize,
    /// Jump limit of the graph search (the table's J).
    pub max_jumps: u8,
    /// More jump limits to run the graph search with (APD and ADE as J varies, reported
    /// under `graph.jumps.J`); empty for the table alone.
    pub sweep_jumps: Vec<u8>,
    /// Search options of the graph's futures but the jump limit (the diversity pass's
    /// `spread_pool` and `max_overlap`; `PredictionOptions::default()` for the tables).
    pub search: PredictionOptions,
    /// Restore options of the graph's futures (foot locking on or off, etc.).
    pub restore: mograph_runtime::restore::RestoreOptions,
}

/// A preset: rate, H, F.
pub fn preset(name: &str) -> anyhow::Result<(f32, usize, usize)> {
    match name {
        "h36m" => Ok((50.0, 25, 100)),
        "humaneva" => Ok((60.0, 15, 60)),
        _ => anyhow::bail!("unknown preset '{name}' (h36m or humaneva)"),
    }
}

const ROOT: usize = 0;
const LEFT_HIP: usize = 4;
const RIGHT_HIP: usize = 1;

/// Flat history (all joints, local frame of its last pose) of a window.
fn local_history(frames: &[[f32; 3]], joints: usize, h: usize) -> (Vec<f32>, Facing) {
    let last = &frames[(h - 1) * joints..h * joints];
    let f = Facing::of_pose(last, ROOT, LEFT_HIP, RIGHT_HIP);
    let v = frames[..h * joints]
        .iter()
        .flat_map(|p| f.to_local(*p))
        .collect();
    (v, f)
}

/// Runs the evaluation.
pub fn evaluate(data: &EvalData, p: &PredictionProtocol) -> anyhow::Result<Report> {
    let j = data.train.joints;
    let (h, f, k) = (p.history, p.future, p.samples);
    ensure!(h >= 2 && f >= 1 && k >= 1, "need H >= 2, F >= 1, K >= 1");
    let all = window_starts(&data.test, h + f, h);
    ensure!(
        !all.is_empty(),
        "no held-out take has {} frames (H + F) at {} fps",
        h + f,
        data.fps()
    );
    let starts = spread(&all, p.max_windows);
    let dims = 3 * (j - 1);
    let test = &data.test.positions;
    let window = |s: usize| &test[s * j..(s + h + f) * j];
    // Ground truth: root-relative futures and last history poses.
    let truths: Vec<Vec<f32>> = starts
        .iter()
        .map(|&s| root_relative(&window(s)[h * j..], j))
        .collect();
    let lasts: Vec<Vec<f32>> = starts
        .iter()
        .map(|&s| root_relative(&window(s)[(h - 1) * j..h * j], j))
        .collect();
    let groups: Vec<Vec<usize>> = (0..starts.len())
        .map(|a| {
            (0..starts.len())
                .filter(|&b| super::metrics::l2(&lasts[a], &lasts[b]) < p.tau)
                .collect()
        })
        .collect();
    let mean_group = groups.iter().map(|g| g.len()).sum::<usize>() as f64 / starts.len() as f64;

    // Nearest-neighbour database: training windows of H + F frames.
    let train_starts = window_starts(&data.train, h + f, p.train_stride.max(1));
    ensure!(
        !train_starts.is_empty(),
        "no training take has {} frames (H + F)",
        h + f
    );
    let train = &data.train.positions;
    let train_hist: Vec<Vec<f32>> = train_starts
        .par_iter()
        .map(|&s| local_history(&train[s * j..(s + h) * j], j, h).0)
        .collect();

    let blob = data.blob()?;
    ensure!(blob.joints() == j, "graph and data joint counts differ");
    // The jump limits to run: the table's J first, then the rest of the sweep.
    let mut sweep: Vec<u8> = vec![p.max_jumps];
    for &jj in &p.sweep_jumps {
        if !sweep.contains(&jj) {
            sweep.push(jj);
        }
    }
    // Metrics of one method on one window: [APD, ADE, FDE, MMADE, MMFDE], `None` when the
    // method returned nothing.
    let score = |i: usize, samples: &[Vec<f32>]| -> Option<[f64; 5]> {
        if samples.is_empty() {
            return None;
        }
        let sm: Vec<&[f32]> = samples.iter().map(|v| v.as_slice()).collect();
        let group: Vec<&[f32]> = groups[i].iter().map(|&g| truths[g].as_slice()).collect();
        let (mma, mmf) = multimodal(&sm, &group, dims);
        Some([
            apd(&sm),
            ade(&sm, &truths[i], dims),
            fde(&sm, &truths[i], dims),
            mma,
            mmf,
        ])
    };
    let bar = crate::progress::bar(starts.len() as u64, "prediction windows");
    struct Row {
        /// Per J of `sweep`: metrics and futures returned.
        graph: Vec<(Option<[f64; 5]>, usize)>,
        zero: Option<[f64; 5]>,
        nn: Option<[f64; 5]>,
    }
    let rows: Vec<anyhow::Result<Row>> = starts
        .par_iter()
        .enumerate()
        .map(|(i, &s)| {
            let w = window(s);
            let hist = &w[..h * j];
            // The method: K futures from the graph, restored from the last observed pose.
            let mut graph = Vec::with_capacity(sweep.len());
            for &jumps in &sweep {
                let options = PredictionOptions {
                    max_jumps: jumps,
                    ..p.search
                };
                let futures = query::predict(&blob, hist, f as u32, k, options, p.restore)?;
                let samples: Vec<Vec<f32>> = futures
                    .iter()
                    .map(|m| root_relative(&m.frames[j..], j))
                    .collect();
                graph.push((score(i, &samples), samples.len()));
            }
            // Nearest neighbour: futures of the K training histories nearest in the local
            // frame of the last history pose, carried into this window's frame.
            let (q, facing) = local_history(hist, j, h);
            let mut d: Vec<(f32, usize)> = train_hist
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let s: f32 = v.iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum();
                    (s, i)
                })
                .collect();
            let kk = k.min(d.len());
            d.select_nth_unstable_by(kk - 1, |a, b| a.0.total_cmp(&b.0));
            let nn: Vec<Vec<f32>> = d[..kk]
                .iter()
                .map(|&(_, i)| {
                    let ts = train_starts[i];
                    let tw = &train[ts * j..(ts + h + f) * j];
                    let tf = Facing::of_pose(&tw[(h - 1) * j..h * j], ROOT, LEFT_HIP, RIGHT_HIP);
                    let fut: Vec<[f32; 3]> = tw[h * j..]
                        .iter()
                        .map(|p| facing.to_world(tf.to_local(*p)))
                        .collect();
                    root_relative(&fut, j)
                })
                .collect();
            let zero = score(i, &[lasts[i].repeat(f)]);
            bar.inc(1);
            Ok(Row {
                graph,
                zero,
                nn: score(i, &nn),
            })
        })
        .collect();
    bar.finish_and_clear();
    let rows: Vec<Row> = rows.into_iter().collect::<anyhow::Result<_>>()?;

    // Means over the windows a method returned something for (NaN when none).
    let mean = |get: &dyn Fn(&Row) -> Option<[f64; 5]>| -> ([f64; 5], usize) {
        let mut sum = [0.0f64; 5];
        let mut n = 0usize;
        for v in rows.iter().filter_map(get) {
            for (a, b) in sum.iter_mut().zip(v) {
                *a += b;
            }
            n += 1;
        }
        let m = sum.map(|x| if n == 0 { f64::NAN } else { x / n as f64 });
        (m, n)
    };
    let mut report = Report::default();
    let names = ["APD", "ADE", "FDE", "MMADE", "MMFDE"];
    let mut md = "| method | APD | ADE | FDE | MMADE | MMFDE |\n|---|---:|---:|---:|---:|---:|\n"
        .to_string();
    let (g, g_counted) = mean(&|r: &Row| r.graph[0].0);
    let table = [
        ("graph", "graph search (this)", g),
        ("zero_velocity", "zero velocity", mean(&|r: &Row| r.zero).0),
        (
            "nearest_neighbour",
            "nearest neighbour (K training futures)",
            mean(&|r: &Row| r.nn).0,
        ),
    ];
    for (key, label, v) in table {
        let mut row = format!("| {label} |");
        for (name, x) in names.iter().zip(v) {
            report.set(key, &[name], x);
            row += &format!(" {} |", cell(x, 3));
        }
        md += &row;
        md += "\n";
    }
    let returned: usize = rows.iter().map(|r| r.graph[0].1).sum();
    if sweep.len() > 1 {
        let mut order: Vec<usize> = (0..sweep.len()).collect();
        order.sort_by_key(|&c| sweep[c]);
        md += "\nGraph search by jump limit J (same windows; the table above uses J = ";
        md += &format!("{}):\n\n| J | APD | ADE | FDE | MMADE | MMFDE | futures per window | windows with none |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n", p.max_jumps);
        for c in order {
            let (v, n) = mean(&|r: &Row| r.graph[c].0);
            let key = sweep[c].to_string();
            let got: usize = rows.iter().map(|r| r.graph[c].1).sum();
            let mut row = format!("| {} |", sweep[c]);
            for (name, x) in names.iter().zip(v) {
                report.set("graph", &["jumps", &key, name], x);
                row += &format!(" {} |", cell(x, 3));
            }
            let per = got as f64 / starts.len() as f64;
            report.set("graph", &["jumps", &key, "futures_returned"], per);
            row += &format!(" {per:.1} | {} |\n", starts.len() - n);
            md += &row;
        }
    }
    let mean_returned = returned as f64 / starts.len() as f64;
    report.set("graph", &["futures_returned"], mean_returned);
    report.note("foot_lock", p.restore.foot_lock);
    report.note("windows", starts.len());
    report.note("windows_available", all.len());
    report.note("history", h);
    report.note("future", f);
    report.note("K", k);
    report.note("fps", data.fps());
    report.note("tau", p.tau);
    report.note("mean_group_size", mean_group);
    report.note("train_windows", train_starts.len());
    report.note("graph_windows_with_no_future", starts.len() - g_counted);
    report.note("max_jumps", p.max_jumps);
    report.note("spread_pool", p.search.spread_pool);
    report.note("max_overlap", p.search.max_overlap);
    report.markdown = format!(
        "{} test windows (of {} with stride H = {h}; H = {h}, F = {f} at {} fps), K = {k}; root-relative metres, root dropped; MM ground truth: last history pose within {} (mean group size {:.1}); graph returned {:.1} futures per window on average (of {k}); nearest neighbour retrieves from {} training windows.\n\n{md}",
        starts.len(),
        all.len(),
        data.fps(),
        p.tau,
        mean_group,
        mean_returned,
        train_starts.len()
    );
    let d = PredictionOptions::default();
    if (p.search.spread_pool, p.search.max_overlap) != (d.spread_pool, d.max_overlap) {
        report.markdown = format!(
            "Graph search with a diversity pass other than the default: `spread_pool` {} (default {}), `max_overlap` {} (default {}).\n\n{}",
            p.search.spread_pool, d.spread_pool, p.search.max_overlap, d.max_overlap, report.markdown
        );
    }
    if let Some(c) = &data.curve {
        c.note(&mut report);
        report.curve = Some(c.clone());
    }
    Ok(report)
}
