//! Pose search, the paper's Tables 3 and 4 protocol: held-out query poses; positives are the
//! database poses within a stated aligned-distance threshold of the query; mAP, P@5, P@10
//! and queries per second per code length and per cluster count, brute force in the same
//! run. The index is rebuilt for every setting (the graph once).

use super::metrics::{average_precision, precision_at};
use super::{cell, EvalData, Lcg, Report};
use crate::blob::{BlobContents, IndexContents};
use crate::graph::EdgeKind;
use crate::index::{build_index, IndexOptions};
use crate::ingest::canonical;
use crate::pipeline::{self, BuildOptions, BuildReport};
use anyhow::anyhow;
use mograph_runtime::blob::edge_kind;
use mograph_runtime::pose::pose_distance;
use mograph_runtime::search::{PoseMatch, PoseSearchJob, SearchMode};
use mograph_runtime::{Arena, Blob};
use rayon::prelude::*;
use std::time::Instant;

/// Protocol parameters.
#[derive(Clone, Debug)]
pub struct PoseSearchProtocol {
    /// Query poses from the held-out part.
    pub queries: usize,
    /// Positive threshold: aligned RMS joint distance in metres.
    pub threshold: f32,
    /// Ranked list length (mAP is AP over this list).
    pub list: usize,
    /// Code lengths to try (clusters fixed at `default_clusters`).
    pub code_bits: Vec<usize>,
    /// Cluster counts to try (code length fixed at `default_bits`).
    pub clusters: Vec<usize>,
    /// Fixed cluster count of the code-length sweep.
    pub default_clusters: usize,
    /// Fixed code length of the cluster sweep.
    pub default_bits: usize,
    /// The hashed search setting.
    pub mode: SearchMode,
    /// Re-rank counts to try with the rest of `mode` at the default clusters and code
    /// length (the speed-accuracy trade-off of the last stage); empty for none.
    pub rerank: Vec<u16>,
}

/// Longest code the index and runtime store (two `u64` words per frame).
pub const MAX_CODE_BITS: usize = mograph_runtime::blob::MAX_CODE_BITS as usize;

fn encode(r: &BuildReport, index: Option<&IndexContents>) -> anyhow::Result<Vec<u8>> {
    let names: Vec<String> = canonical::JOINTS.iter().map(|s| s.to_string()).collect();
    let kinds: Vec<u8> = r
        .graph
        .edge_kinds
        .iter()
        .map(|k| match k {
            EdgeKind::Sequence => edge_kind::SEQUENCE,
            EdgeKind::Transition => edge_kind::TRANSITION,
        })
        .collect();
    let curve: Vec<f32> = r.graph.penalty_curve.iter().map(|v| *v as f32).collect();
    BlobContents {
        fps: r.db.fps,
        joint_names: &names,
        parents: &canonical::PARENTS,
        sequences: &r.db.sequences,
        positions: &r.db.positions,
        stride: crate::graph::GraphOptions::default().stride,
        node_frames: &r.graph.node_frame,
        edge_offsets: &r.graph.edge_offsets,
        edge_targets: &r.graph.edge_targets,
        edge_kinds: &kinds,
        edge_costs: &r.graph.edge_costs,
        transition_nodes: r.graph.transition_nodes.len() as u32,
        largest_scc_nodes: r.graph.largest_scc_nodes as u32,
        penalty_curve: &curve,
        pose_norm: r.graph.pose_norm,
        motion_norm: r.graph.motion_norm,
        index,
        arena: &[],
        transition_net: None,
        transition_report: None,
        rotations: None,
        floor_height: r.db.floor_height,
    }
    .encode()
}

/// The hashed feature of the index, measured: (its length, the numerical rank of its
/// covariance) over up to `sample` database poses, evenly spread, aligned onto the first one
/// the way the index aligns a cluster onto its centre. ITQ's PCA has at most `rank`
/// informative directions; further bits are random projections (see `index::itq`).
pub fn hashed_feature_dims(positions: &[[f32; 3]], joints: usize, sample: usize) -> (usize, usize) {
    use linfa_linalg::eigh::Eigh;
    let frames = positions.len() / joints.max(1);
    if frames == 0 {
        return (0, 0);
    }
    let pose = |f: usize| &positions[f * joints..(f + 1) * joints];
    let centre = pose(0);
    let n = frames.min(sample.max(2));
    let rows: Vec<Vec<f32>> = (0..n)
        .map(|i| crate::index::aligned_vector(pose(i * frames / n), centre))
        .collect();
    let dims = rows[0].len();
    let mut v = ndarray::Array2::<f64>::zeros((n, dims));
    for (mut r, x) in v.rows_mut().into_iter().zip(&rows) {
        for (d, s) in r.iter_mut().zip(x) {
            *d = *s as f64;
        }
    }
    let mean = v.mean_axis(ndarray::Axis(0)).expect("rows");
    let c = &v - &mean;
    let cov = c.t().dot(&c) / (n as f64 - 1.0).max(1.0);
    let Ok((vals, _)) = cov.eigh() else {
        return (dims, dims);
    };
    let top = vals.iter().copied().fold(0.0f64, f64::max);
    let rank = vals.iter().filter(|&&e| e > 1e-9 * top).count();
    (dims, rank)
}

/// Timed passes over the queries: at least this many, and more until this much time, but
/// never more than `MAX_TIMED_PASSES` (a handful of queries on a tiny graph time at ~0).
const MIN_TIMED_PASSES: usize = 4;
const MIN_TIMED_SECONDS: f64 = 2.0;
const MAX_TIMED_PASSES: usize = 1000;

/// Runs `queries` through `mode` on the blob `bytes`: (QPS of the fastest timed pass, QPS
/// of the median one, ranked frames per query). The first pass gives the ranking and warms
/// the caches. On this project's shared 2-core VM the same blob's hashed QPS moves between
/// about 4,600 and 9,700, in phases lasting seconds and also with where the blob lies in
/// memory: eight copies of one blob timed six passes each had some copies slow for all six
/// (session 7). So every timed pass runs on a fresh copy of the blob, and the fastest pass
/// is what the table reports (as `timeit` advises: the others measure the machine's other
/// load and unlucky placements), for brute force alike.
fn run_queries(
    bytes: &[u8],
    queries: &[&[[f32; 3]]],
    mode: SearchMode,
    list: usize,
) -> anyhow::Result<(f64, f64, Vec<Vec<u32>>)> {
    let mut arena = vec![0u8; PoseSearchJob::arena_bytes(mode).max(64)];
    let mut out = vec![PoseMatch::default(); list];
    let mut ranked = Vec::with_capacity(queries.len());
    let mut pass = |ranked: Option<&mut Vec<Vec<u32>>>| -> anyhow::Result<f64> {
        let copy = bytes.to_vec();
        let blob = Blob::open(&copy).map_err(|e| anyhow!("{e}"))?;
        let t = Instant::now();
        let mut ranked = ranked;
        for q in queries {
            let n = PoseSearchJob {
                blob: &blob,
                pose: q,
                mode,
                out: &mut out,
            }
            .run(&mut Arena::new(&mut arena))
            .map_err(|e| anyhow!("pose search: {e}"))?;
            if let Some(r) = ranked.as_deref_mut() {
                r.push(out[..n].iter().map(|m| m.frame).collect());
            }
        }
        Ok(t.elapsed().as_secs_f64())
    };
    pass(Some(&mut ranked))?;
    let mut times = Vec::new();
    while times.len() < MIN_TIMED_PASSES
        || (times.iter().sum::<f64>() < MIN_TIMED_SECONDS && times.len() < MAX_TIMED_PASSES)
    {
        times.push(pass(None)?);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let qps = |t: f64| queries.len() as f64 / t.max(1e-12);
    Ok((qps(times[0]), qps(times[times.len() / 2]), ranked))
}

/// (mAP, P@5, P@10) of ranked lists against the per-query positive sets.
fn score(ranked: &[Vec<u32>], dist: &[Vec<f32>], threshold: f32) -> (f64, f64, f64) {
    let (mut ap, mut p5, mut p10, mut n) = (0.0, 0.0, 0.0, 0usize);
    for (r, d) in ranked.iter().zip(dist) {
        let positives = d.iter().filter(|&&x| x <= threshold).count();
        if positives == 0 {
            continue;
        }
        let rel: Vec<bool> = r.iter().map(|&f| d[f as usize] <= threshold).collect();
        ap += average_precision(&rel, positives);
        p5 += precision_at(&rel, 5);
        p10 += precision_at(&rel, 10);
        n += 1;
    }
    let n = n.max(1) as f64;
    (ap / n, p5 / n, p10 / n)
}

/// Runs the evaluation. The graph is built from the training part here (without an index),
/// then re-encoded with each index setting.
pub fn evaluate(data: &EvalData, p: &PoseSearchProtocol) -> anyhow::Result<Report> {
    let j = data.train.joints;
    anyhow::ensure!(p.queries >= 1, "pose search: need at least one query");
    // Checked before any work: a search re-ranks at least the results it returns.
    if let Some(r) = p.rerank.iter().find(|&&r| (r as usize) < p.list) {
        anyhow::bail!(
            "pose search: re-rank count {r} is below the list length {}",
            p.list
        );
    }
    let sp = crate::progress::spinner("building the graph from the train part");
    let built = pipeline::build_from(
        data.train.subset(|_| true),
        &BuildOptions {
            index: None,
            ..Default::default()
        },
    )?;
    sp.finish_and_clear();
    let frames = built.db.positions.len() / j;
    let mut rng = Lcg(7);
    let test_frames = data.test.positions.len() / j;
    let queries: Vec<&[[f32; 3]]> = (0..p.queries)
        .map(|_| {
            let f = rng.next(test_frames);
            &data.test.positions[f * j..(f + 1) * j]
        })
        .collect();
    // Exact distances to every database pose: the positives.
    let bar = crate::progress::bar(queries.len() as u64, "distances (positives)");
    let dist: Vec<Vec<f32>> = queries
        .par_iter()
        .map(|q| {
            let d = built
                .db
                .positions
                .chunks_exact(j)
                .map(|db| pose_distance(q, db))
                .collect();
            bar.inc(1);
            d
        })
        .collect();
    bar.finish_and_clear();
    let pos_counts: Vec<usize> = dist
        .iter()
        .map(|d| d.iter().filter(|&&x| x <= p.threshold).count())
        .collect();
    let with_pos = pos_counts.iter().filter(|&&c| c > 0).count();
    let mut sorted = pos_counts.clone();
    sorted.sort_unstable();
    let median_pos = sorted.get(sorted.len() / 2).copied().unwrap_or(0);

    let mut report = Report::default();
    // Brute force (exact search; the index is not used).
    let plain = encode(&built, None)?;
    let sp = crate::progress::status("timing brute force");
    let (bf_qps, bf_median, bf_ranked) = run_queries(&plain, &queries, SearchMode::Exact, p.list)?;
    sp.finish_and_clear();
    let (bf_map, bf_p5, bf_p10) = score(&bf_ranked, &dist, p.threshold);
    for (k, v) in [
        ("mAP", bf_map),
        ("P@5", bf_p5),
        ("P@10", bf_p10),
        ("QPS", bf_qps),
        ("QPS_median", bf_median),
    ] {
        report.set("brute_force", &[k], v);
    }
    let (probes, rerank) = match p.mode {
        SearchMode::Hashed { probes, rerank } => (probes, rerank),
        SearchMode::Exact => (0, 0),
    };
    let mut md = format!(
        "{} held-out query poses against {frames} database frames; positives: database poses within {} m aligned RMS joint distance (median {median_pos} per query; {with_pos} queries have at least one and are scored); mAP = AP over the top {} results; hashed search: {probes} probes, {rerank} re-ranked; one thread; QPS = the fastest of at least {MIN_TIMED_PASSES} timed passes (and {MIN_TIMED_SECONDS} s), each on a fresh copy of the blob, after an untimed warm-up pass (the median pass is in the JSON as `QPS_median`).\n\n",
        queries.len(),
        p.threshold,
        p.list
    );
    let (dims, rank) = hashed_feature_dims(&built.db.positions, j, 4000);
    md += &format!(
        "Hashed feature: {j} joints x 3 = {dims} aligned coordinates, covariance rank {rank} (measured on 4000 database poses), so ITQ's PCA gives at most {rank} learned bits; bits beyond that are seeded random projections (each still splits its cluster roughly in half around the mean, but learns nothing from the data). Codes are stored as ceil(bits / 64) u64 words per frame (at most {MAX_CODE_BITS} bits).\n\n"
    );
    report.note("hashed_dims", dims);
    report.note("hashed_rank", rank);
    report.note("joints", j);
    md += "| setting | mAP | P@5 | P@10 | QPS | QPS vs brute force | mAP vs brute force |\n|---|---:|---:|---:|---:|---:|---:|\n";
    md += &format!(
        "| brute force | {} | {} | {} | {:.0} | 1x | 100% |\n",
        cell(bf_map, 3),
        cell(bf_p5, 3),
        cell(bf_p10, 3),
        bf_qps
    );
    let mut settings: Vec<(&str, usize, usize)> = Vec::new();
    for &b in &p.code_bits {
        settings.push(("bits", b, p.default_clusters));
    }
    for &c in &p.clusters {
        settings.push(("clusters", p.default_bits, c));
    }
    let cap = (frames / 256).max(1);
    // A blob of the graph with an index of `bits` bits in `clusters` clusters.
    let index_blob = |bits: usize, clusters: usize| -> anyhow::Result<Vec<u8>> {
        let index = build_index(
            &built.db.positions,
            j,
            &IndexOptions {
                clusters: clusters.min(cap),
                code_bits: bits,
                ..Default::default()
            },
        )?;
        encode(&built, Some(&index))
    };
    // One hashed row: run and score the queries, record the numbers under `graph.<at>`,
    // and return the table cells after the label.
    let row = |report: &mut Report, bytes: &[u8], mode: SearchMode, at: &[&str]| {
        let sp = crate::progress::status(&format!("timing {}", at.join(" ")));
        let (qps, median_qps, ranked) = run_queries(bytes, &queries, mode, p.list)?;
        sp.finish_and_clear();
        let (map, p5, p10) = score(&ranked, &dist, p.threshold);
        for (k, v) in [
            ("mAP", map),
            ("P@5", p5),
            ("P@10", p10),
            ("QPS", qps),
            ("QPS_median", median_qps),
        ] {
            report.set("graph", &[at, &[k]].concat(), v);
        }
        anyhow::Ok(format!(
            " {} | {} | {} | {:.0} | {:.0}x | {:.1}% |\n",
            cell(map, 3),
            cell(p5, 3),
            cell(p10, 3),
            qps,
            qps / bf_qps,
            100.0 * map / bf_map
        ))
    };
    // The default setting's blob, kept for the re-rank sweep.
    let mut default_blob: Option<Vec<u8>> = None;
    for (kind, bits, clusters) in settings {
        let (label, key, group) = if kind == "bits" {
            (
                format!("{bits} bits, {clusters} clusters"),
                bits,
                "code_bits",
            )
        } else {
            (
                format!("{clusters} clusters, {bits} bits"),
                clusters,
                "clusters",
            )
        };
        anyhow::ensure!(
            (1..=MAX_CODE_BITS).contains(&bits),
            "pose search: code length {bits} is not 1..={MAX_CODE_BITS} bits"
        );
        let sp = crate::progress::spinner(&format!("index: {label}"));
        let bytes = index_blob(bits, clusters)?;
        sp.finish_and_clear();
        let cells = row(&mut report, &bytes, p.mode, &[group, &key.to_string()])?;
        let capped = if clusters > cap {
            format!(" (capped at {cap})")
        } else {
            String::new()
        };
        md += &format!("| {label}{capped} |{cells}");
        if (bits, clusters) == (p.default_bits, p.default_clusters) {
            default_blob = Some(bytes);
        }
    }
    if !p.rerank.is_empty() {
        let bytes = match default_blob {
            Some(b) => b,
            None => index_blob(p.default_bits, p.default_clusters)?,
        };
        md += &format!(
            "\nRe-rank count: how many Hamming-ranked candidates the last stage compares exactly ({} clusters, {} bits, {probes} probes; the table above uses {rerank}):\n\n| re-ranked | mAP | P@5 | P@10 | QPS | QPS vs brute force | mAP vs brute force |\n|---:|---:|---:|---:|---:|---:|---:|\n",
            p.default_clusters.min(cap),
            p.default_bits
        );
        for &r in &p.rerank {
            let mode = SearchMode::Hashed { probes, rerank: r };
            let cells = row(&mut report, &bytes, mode, &["rerank", &r.to_string()])?;
            md += &format!("| {r} |{cells}");
        }
    }
    report.note("queries", queries.len());
    report.note("scored_queries", with_pos);
    report.note("threshold_m", p.threshold as f64);
    report.note("median_positives", median_pos);
    report.note("database_frames", frames);
    report.note("list", p.list);
    report.note("default_clusters", p.default_clusters);
    report.note("default_bits", p.default_bits);
    report.note("probes", probes);
    report.note("rerank", rerank);
    report.markdown = md;
    let curve = super::PenaltyCurve::of_graph(&built.graph);
    curve.note(&mut report);
    report.curve = Some(curve);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Passes that time at nothing (no queries, or a few on a tiny graph) still end: the
    /// timing loop stops at `MAX_TIMED_PASSES` instead of waiting for 2 s that never add up.
    #[test]
    fn timing_ends_when_passes_take_no_time() {
        let blob = crate::blob::tiny_example();
        let (qps, median, ranked) = run_queries(&blob, &[], SearchMode::Exact, 1).unwrap();
        assert!(ranked.is_empty());
        assert!(qps == 0.0 && median == 0.0, "{qps} {median}");
    }
}
