//! Completion: (a) gap filling, 10 seed frames and a target frame n + 1 frames after the last
//! seed (n filled frames, the LaFAN1 convention), scored by L2P and NPSS; (b) long completion
//! between a start and an end pose from the held-out data, scored by foot skating, jerk,
//! discontinuity at junctions and start / end error. Baselines: linear interpolation and the
//! transition network alone (stretched in time to the gap).

use super::metrics::{
    acceleration_at, floor_offset, foot_skating, frame_stats, knee_speeds, l2p, lerp_motion,
    mean_jerk, mpjpe, npss, quantile, resample, CANONICAL_LEGS,
};
use super::{cell, spread, window_starts, EvalData, Lcg, Report};
use crate::query;
use anyhow::{anyhow, ensure};
use mograph_runtime::pose::pose_distance;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::CompletionOptions;
use mograph_runtime::transition::{Facing, TransitionNet};
use mograph_runtime::Arena;
use rayon::prelude::*;

/// Protocol parameters.
#[derive(Clone, Debug)]
pub struct CompletionProtocol {
    /// Seed frames.
    pub seed: usize,
    /// Gap lengths n (filled frames).
    pub gaps: Vec<usize>,
    /// Stride between gap windows in a take.
    pub gap_stride: usize,
    /// At most this many gap windows per n (0 = all).
    pub max_windows: usize,
    /// Long completion lengths in seconds.
    pub seconds: Vec<f32>,
    /// Pairs per long length.
    pub pairs: usize,
    /// Jump limit for long completion.
    pub long_jumps: u8,
    /// Foot height threshold (metres above the foot's rest height).
    pub foot_height: f32,
    /// Restore options of the graph's results (foot locking on or off, etc.).
    pub restore: RestoreOptions,
    /// The search's foot-slide weight (`CompletionOptions::slide_weight`).
    pub slide_weight: f32,
    /// The search's placement weight (`CompletionOptions::placement_weight`).
    pub placement_weight: f32,
}

const ROOT: usize = 0;
const LEFT_HIP: usize = 4;
const RIGHT_HIP: usize = 1;
/// Canonical ankles (RightFoot, LeftFoot).
const FEET: [usize; 2] = [3, 6];
/// The knee-speed column's quantile: the foot lock's rare snaps, not the typical knee.
const KNEE_QUANTILE: f64 = 0.999;

/// The network alone from `a` to `b` over `frames` frames (both ends included): its window's
/// context is `a` and `b` held (or the given frames before `a`), its `missing` frames are
/// filled, and [a, filled..., b] is stretched in time to `frames`.
fn net_motion(
    net: &TransitionNet,
    before: &[[f32; 3]],
    b: &[[f32; 3]],
    joints: usize,
    frames: usize,
    arena: &mut [u8],
) -> anyhow::Result<Vec<[f32; 3]>> {
    let (c, m) = (net.context(), net.missing());
    let have = before.len() / joints;
    let mut w = Vec::with_capacity(net.window_frames() * joints);
    for i in 0..c {
        // The last c frames of `before`, the first repeated when there are fewer.
        let k = (i + have).saturating_sub(c);
        w.extend_from_slice(&before[k * joints..(k + 1) * joints]);
    }
    for _ in 0..m {
        w.extend_from_slice(b);
    }
    for _ in 0..c {
        w.extend_from_slice(b);
    }
    net.fill(&mut w, joints, &mut Arena::new(arena))
        .map_err(|e| anyhow!("transition network: {e}"))?;
    let mut seq = w[(c - 1) * joints..(c + m + 1) * joints].to_vec();
    // The window's first after-context frame is b itself.
    seq.truncate((m + 2) * joints);
    Ok(resample(&seq, joints, frames))
}

fn local_flat(frames: &[[f32; 3]], f: &Facing) -> Vec<f32> {
    frames.iter().flat_map(|p| f.to_local(*p)).collect()
}

/// Runs both parts.
pub fn evaluate(
    data: &EvalData,
    p: &CompletionProtocol,
    net_section: Option<&[u8]>,
) -> anyhow::Result<Report> {
    let j = data.train.joints;
    let fps = data.fps();
    let blob = data.blob()?;
    let net = match net_section {
        Some(s) => {
            let n = TransitionNet::parse(s).map_err(|e| anyhow!("transition network: {e}"))?;
            ensure!(
                n.joints() == j,
                "the transition network has {} joints, the data {j}",
                n.joints()
            );
            Some(n)
        }
        // Without a file, the graph's own network (which the graph method uses too).
        None => blob.transition_net().copied(),
    };
    let mut report = Report::default();
    let methods = ["graph", "linear_interpolation", "transition_network"];
    let dims = 3 * j;

    // Normalization statistics from training windows (local frame of the last seed frame).
    let longest = p.gaps.iter().copied().max().unwrap_or(0);
    let stat_starts = window_starts(&data.train, p.seed + longest + 1, 20);
    ensure!(
        !stat_starts.is_empty(),
        "no training take is long enough for the statistics"
    );
    let mut stat_frames = Vec::new();
    for &s in &stat_starts {
        let w = &data.train.positions[s * j..(s + p.seed + longest + 1) * j];
        let f = Facing::of_pose(&w[(p.seed - 1) * j..p.seed * j], ROOT, LEFT_HIP, RIGHT_HIP);
        stat_frames.extend(local_flat(w, &f));
    }
    let (_, std) = frame_stats(&stat_frames, dims);

    let mut md = String::from("Gap filling (L2P / NPSS; lower is better):\n\n| method |");
    for n in &p.gaps {
        md += &format!(" L2P n={n} |");
    }
    for n in &p.gaps {
        md += &format!(" NPSS n={n} |");
    }
    md += "\n|---|";
    md += &"---:|".repeat(2 * p.gaps.len());
    md += "\n";
    let mut gap_cells = vec![vec![(f64::NAN, f64::NAN); p.gaps.len()]; 3];
    let mut gap_notes = Vec::new();
    let options = CompletionOptions {
        slide_weight: p.slide_weight,
        placement_weight: p.placement_weight,
        ..Default::default()
    };
    for (gi, &n) in p.gaps.iter().enumerate() {
        let len = p.seed + n + 1;
        let all = window_starts(&data.test, len, p.gap_stride);
        ensure!(!all.is_empty(), "no held-out take has {len} frames");
        let starts = spread(&all, p.max_windows);
        let bar = crate::progress::bar(starts.len() as u64, &format!("gap filling n = {n}"));
        let per: Vec<anyhow::Result<([f64; 6], bool)>> = starts
            .par_iter()
            .map(|&s| {
                let w = &data.test.positions[s * j..(s + len) * j];
                let last = &w[(p.seed - 1) * j..p.seed * j];
                let target = &w[(len - 1) * j..];
                let facing = Facing::of_pose(last, ROOT, LEFT_HIP, RIGHT_HIP);
                let truth = local_flat(&w[p.seed * j..(p.seed + n) * j], &facing);
                let score = |m: &[[f32; 3]]| {
                    let v = local_flat(&m[j..(n + 1) * j], &facing);
                    (l2p(&v, &truth, &std), npss(&v, &truth, dims))
                };
                let linear = lerp_motion(last, target, n + 2);
                let found =
                    query::complete(&blob, last, target, (n + 2) as u32, 1, options, p.restore)?;
                let ok = !found.is_empty();
                let g = if ok {
                    score(&found[0].frames)
                } else {
                    score(&linear)
                };
                let l = score(&linear);
                let t = match &net {
                    Some(net) => {
                        let mut arena = vec![0u8; net.arena_bytes()];
                        let m = net_motion(net, &w[..p.seed * j], target, j, n + 2, &mut arena)?;
                        score(&m)
                    }
                    None => (f64::NAN, f64::NAN),
                };
                bar.inc(1);
                Ok(([g.0, g.1, l.0, l.1, t.0, t.1], ok))
            })
            .collect();
        bar.finish_and_clear();
        let per: Vec<([f64; 6], bool)> = per.into_iter().collect::<anyhow::Result<_>>()?;
        let found = per.iter().filter(|r| r.1).count();
        for m in 0..3 {
            let mean = |c: usize| per.iter().map(|r| r.0[c]).sum::<f64>() / per.len() as f64;
            gap_cells[m][gi] = (mean(2 * m), mean(2 * m + 1));
            if m < 2 || net.is_some() {
                let key = format!("gap_{n}");
                report.set(methods[m], &[&key, "L2P"], gap_cells[m][gi].0);
                report.set(methods[m], &[&key, "NPSS"], gap_cells[m][gi].1);
            }
        }
        report.set(
            "graph",
            &[&format!("gap_{n}"), "found"],
            found as f64 / per.len() as f64,
        );
        gap_notes.push(format!(
            "n = {n}: {} windows, graph found a path for {found}",
            per.len()
        ));
    }
    let labels = [
        "graph search (this)",
        "linear interpolation",
        "transition network alone (stretched)",
    ];
    for m in 0..3 {
        if m == 2 && net.is_none() {
            md += "| transition network alone | no network given |\n";
            continue;
        }
        md += &format!("| {} |", labels[m]);
        for c in &gap_cells[m] {
            md += &format!(" {} |", cell(c.0, 3));
        }
        for c in &gap_cells[m] {
            md += &format!(" {} |", cell(c.1, 4));
        }
        md += "\n";
    }
    md += &format!(
        "\n{}; stride {} frames between windows; where the graph finds no path its row uses linear interpolation. L2P on global positions in the frame of the last seed pose, normalized per dimension by the standard deviation over {} training windows.\n",
        gap_notes.join("; "),
        p.gap_stride,
        stat_starts.len()
    );

    // (b) Long completion.
    let mut floor = [0.0f32; 2];
    for (i, &f) in FEET.iter().enumerate() {
        let mut h: Vec<f32> = data
            .train
            .positions
            .chunks_exact(j)
            .map(|p| p[f][1])
            .collect();
        h.sort_by(|a, b| a.total_cmp(b));
        floor[i] = h[h.len() / 20];
    }
    // Held-out mocap reference: mean jerk, acceleration, foot skating and knee speeds over
    // every take.
    let (mut mj, mut ma, mut mfs, mut mt) = (0.0, 0.0, 0.0, 0usize);
    let mut mocap_knees = Vec::new();
    for t in 0..data.test.sequences.len() {
        let take = data.test.take(t);
        let nf = take.len() / j;
        if nf < 4 {
            continue;
        }
        mj += mean_jerk(take, j, fps) * nf as f64;
        mfs += foot_skating(take, j, &FEET, &floor, p.foot_height, fps) * nf as f64;
        knee_speeds(take, j, &CANONICAL_LEGS, fps, &mut mocap_knees);
        let acc: f64 = (1..nf - 1)
            .filter_map(|k| acceleration_at(take, j, k, fps))
            .sum();
        ma += acc;
        mt += nf;
    }
    let mt = mt.max(1) as f64;
    let (mocap_jerk, mocap_acc, mocap_skate) = (mj / mt, ma / mt, mfs / mt);
    report.set("mocap", &["jerk"], mocap_jerk);
    report.set("mocap", &["foot_skating"], mocap_skate);
    report.set("mocap", &["acceleration"], mocap_acc);
    let mocap_knee = quantile(&mut mocap_knees, KNEE_QUANTILE) as f64;
    report.set("mocap", &["knee_speed_p999"], mocap_knee);

    md += "\nLong completion between held-out start and end poses (foot skating m/s, jerk m/s³, discontinuity = mean joint acceleration at junctions m/s², start / end error m (the end's after floor alignment), end offset = RMS distance on the floor between the last frame and the end pose as given m, knee p99.9 = 99.9th percentile of the knee angle's speed rad/s):\n\n| length | pairs | method | scored (= graph found) | foot skating | jerk | jerk / mocap | discontinuity | start error | end error | end offset | knee p99.9 |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    let long_methods = [methods[0], methods[1], methods[2], "held_out_mocap"];
    let long_labels = [
        labels[0],
        labels[1],
        labels[2],
        "held-out mocap (the pair's own frames)",
    ];
    let mut rng = Lcg(11);
    let long_opts = CompletionOptions {
        max_jumps: p.long_jumps,
        slide_weight: p.slide_weight,
        placement_weight: p.placement_weight,
        ..Default::default()
    };
    for &sec in &p.seconds {
        let len = (sec * fps).round() as usize + 1;
        let long_takes: Vec<usize> = (0..data.test.sequences.len())
            .filter(|&t| data.test.sequences[t].1 > len)
            .collect();
        let natural = !long_takes.is_empty();
        let pairs: Vec<(usize, usize)> = (0..p.pairs)
            .map(|_| {
                if natural {
                    let t = long_takes[rng.next(long_takes.len())];
                    let first: usize = data.test.sequences[..t].iter().map(|s| s.1).sum();
                    let s = first + rng.next(data.test.sequences[t].1 - len + 1);
                    (s, s + len - 1)
                } else {
                    let total = data.test.positions.len() / j;
                    (rng.next(total), rng.next(total))
                }
            })
            .collect();
        let bar = crate::progress::bar(pairs.len() as u64, &format!("long completion {sec} s"));
        // Per method (graph, linear interpolation, network, the pair's own held-out frames):
        // the scores and the knee speeds.
        type LongRow = Option<([[f64; 6]; 4], [Vec<f32>; 4])>;
        let rows: Vec<anyhow::Result<LongRow>> = pairs
            .par_iter()
            .map(|&(s, e)| {
                let pos = &data.test.positions;
                let (a, b) = (&pos[s * j..(s + 1) * j], &pos[e * j..(e + 1) * j]);
                let found = query::complete(&blob, a, b, len as u32, 1, long_opts, p.restore)?;
                bar.inc(1);
                let Some(g) = found.first() else {
                    return Ok(None);
                };
                let knees = |m: &[[f32; 3]]| {
                    let mut v = Vec::new();
                    knee_speeds(m, j, &CANONICAL_LEGS, fps, &mut v);
                    v
                };
                let score = |m: &[[f32; 3]], junctions: &[usize]| {
                    let disc: Vec<f64> = junctions
                        .iter()
                        .filter_map(|&t| acceleration_at(m, j, t, fps))
                        .collect();
                    [
                        foot_skating(m, j, &FEET, &floor, p.foot_height, fps),
                        mean_jerk(m, j, fps),
                        if disc.is_empty() {
                            f64::NAN
                        } else {
                            disc.iter().sum::<f64>() / disc.len() as f64
                        },
                        mpjpe(&m[..j], a),
                        pose_distance(&m[(len - 1) * j..], b) as f64,
                        floor_offset(&m[(len - 1) * j..], b),
                    ]
                };
                // Junctions: jump points of the plan, mapped through the retiming.
                let natural_len = g.plan.frames().max(2) as f64;
                let mut cum = 0.0;
                let mut junctions = Vec::new();
                for seg in &g.plan.segments()[..g.plan.segments().len().saturating_sub(1)] {
                    cum += seg.len() as f64;
                    junctions.push(
                        ((cum - 0.5) * (len - 1) as f64 / (natural_len - 1.0)).round() as usize,
                    );
                }
                let gs = score(&g.frames, &junctions);
                let lerp = lerp_motion(a, b, len);
                let ls = score(&lerp, &[]);
                let (ts, tk) = match &net {
                    Some(net) => {
                        let mut arena = vec![0u8; net.arena_bytes()];
                        let m = net_motion(net, a, b, j, len, &mut arena)?;
                        (score(&m, &[]), knees(&m))
                    }
                    None => ([f64::NAN; 6], Vec::new()),
                };
                // Natural pairs have a truth: the take's own frames from start to end.
                let (ms, mk) = if natural {
                    let truth = &pos[s * j..(e + 1) * j];
                    (score(truth, &[]), knees(truth))
                } else {
                    ([f64::NAN; 6], Vec::new())
                };
                Ok(Some((
                    [gs, ls, ts, ms],
                    [knees(&g.frames), knees(&lerp), tk, mk],
                )))
            })
            .collect();
        bar.finish_and_clear();
        let rows: Vec<LongRow> = rows.into_iter().collect::<anyhow::Result<_>>()?;
        let ok: Vec<&[[f64; 6]; 4]> = rows.iter().flatten().map(|r| &r.0).collect();
        let key = format!("{sec}s");
        let mode = if natural { "natural" } else { "random" };
        for m in 0..4 {
            if (m == 2 && net.is_none()) || (m == 3 && !natural) {
                continue;
            }
            let mean = |c: usize| {
                let v: Vec<f64> = ok
                    .iter()
                    .map(|r| r[m][c])
                    .filter(|v| v.is_finite())
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            };
            let names = [
                "foot_skating",
                "jerk",
                "discontinuity",
                "start_error",
                "end_error",
                "end_offset",
            ];
            for (c, name) in names.iter().enumerate() {
                report.set(long_methods[m], &[&key, name], mean(c));
            }
            report.set(
                long_methods[m],
                &[&key, "jerk_vs_mocap"],
                mean(1) / mocap_jerk,
            );
            let mut knees: Vec<f32> = rows
                .iter()
                .flatten()
                .flat_map(|r| r.1[m].iter().copied())
                .collect();
            let knee = quantile(&mut knees, KNEE_QUANTILE) as f64;
            report.set(long_methods[m], &[&key, "knee_speed_p999"], knee);
            let found = if m == 0 { ok.len() } else { pairs.len() };
            report.set(
                long_methods[m],
                &[&key, "found"],
                found as f64 / pairs.len() as f64,
            );
            md += &format!(
                "| {sec} s | {} {mode} | {} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                pairs.len(),
                long_labels[m],
                ok.len(),
                pairs.len(),
                cell(mean(0), 3),
                cell(mean(1), 1),
                cell(mean(1) / mocap_jerk, 2),
                cell(mean(2), 1),
                cell(mean(3), 3),
                cell(mean(4), 3),
                cell(mean(5), 2),
                cell(knee, 1)
            );
        }
        if net.is_none() {
            md += &format!(
                "| {sec} s | | transition network alone | no network given | | | | | | | | |\n"
            );
        }
    }
    md += &format!(
        "\nBaselines are scored on the pairs the graph found; `held-out mocap` is the truth of a natural pair, the take's own frames from its start pose to its end pose (no row for random pairs). Held-out mocap reference (all held-out frames): foot skating {:.3} m/s, jerk {:.1} m/s³, mean joint acceleration {:.1} m/s², knee p99.9 {:.1} rad/s. Pairs: `natural` = start and end the length apart in one held-out take, `random` = any two held-out frames (used when no held-out take is that long). Feet = ankles, low when within {} m of their rest height (5th percentile of training ankle heights); long completion allows {} jumps. Graph results restored with foot locking {}{}{}.\n",
        mocap_skate,
        mocap_jerk,
        mocap_acc,
        mocap_knee,
        p.foot_height,
        p.long_jumps,
        if p.restore.foot_lock { "on" } else { "off" },
        if p.slide_weight > 0.0 {
            format!("; the graph's search (gap filling too) charges {} per metre of foot slide (`slide_weight`, docs/foot-slide.md)", p.slide_weight)
        } else {
            String::new()
        },
        if p.restore.place_end {
            format!("; results end where the end pose stands (`place_end`; the search charges {} per metre a path would land from it, `placement_weight`, docs/place-end.md)", p.placement_weight)
        } else {
            String::new()
        }
    );
    report.note("gap_windows", gap_notes.join("; "));
    report.note("fps", fps);
    report.note("seed_frames", p.seed);
    report.note("foot_height", p.foot_height);
    report.note("foot_lock", p.restore.foot_lock);
    report.note("slide_weight", p.slide_weight);
    report.note("place_end", p.restore.place_end);
    report.note("placement_weight", p.placement_weight);
    report.note("transition_network", net.is_some());
    report.markdown = md;
    Ok(report)
}
