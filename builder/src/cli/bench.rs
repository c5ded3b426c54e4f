//! `mograph bench`: speed and quality figures on real data, for BENCHMARKS.md.
//!
//! Takes are split deterministically: every `holdout`-th take is kept out of the graph and
//! query poses come only from those. The graph is then built from 25%, 50% and 100% of
//! the remaining takes, so growth with the database size shows in the same run.

use crate::eval::metrics;
use crate::pipeline::{self, BuildOptions, LoadedDatabase};
use clap::Args;
use mograph_runtime::restore::RestoreJob;
use mograph_runtime::rotations::RotationRestoreJob;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseMatch, PoseSearchJob, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `mograph bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Mocap files or folders (for example ../shared/data/bandai-namco-research).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Keep every N-th take out of the graph; queries come from those takes.
    #[arg(long, default_value_t = 5)]
    pub holdout: usize,
    /// Pose-search queries.
    #[arg(long, default_value_t = 1000)]
    pub queries: usize,
    /// Completion queries.
    #[arg(long, default_value_t = 100)]
    pub completions: usize,
    /// Completion length in seconds.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f32,
    /// Resample to this rate (with `--graph`: the graph's rate unless given).
    #[arg(long)]
    pub fps: Option<f32>,
    /// Map the takes onto the canonical joints with this file, for a rig no built-in
    /// table knows (README, "Your own rig").
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
    /// Fractions of the training takes to build graphs from.
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1")]
    pub fractions: Vec<f32>,
    /// Most jumps per completion (J).
    #[arg(long, default_value_t = 6)]
    pub jumps: u8,
    /// Start and end candidates per completion.
    #[arg(long, default_value_t = 16)]
    pub candidates: u16,
    /// Allowed playback-speed change.
    #[arg(long, default_value_t = 0.2)]
    pub speed_tolerance: f32,
    /// The completions' foot-slide weight (`CompletionOptions::slide_weight`).
    #[arg(long, default_value_t = 0.0)]
    pub slide_weight: f32,
    /// The completions' placement weight (`CompletionOptions::placement_weight`; the
    /// search time of `--place-end`, whose bend is part of the restore, not timed here).
    #[arg(long, default_value_t = 0.0)]
    pub placement_weight: f32,
    /// Completion pairs: `natural` takes both poses from one held-out take, `seconds`
    /// apart (a motion known to exist); `random` pairs any two held-out poses.
    #[arg(long, default_value = "natural")]
    pub pairs: String,
    /// Prediction queries (K = 50, 2 s after 10 observed frames) per jump limit.
    #[arg(long, default_value_t = 30)]
    pub predictions: usize,
    /// Use this prebuilt graph instead of building from the inputs; every input take is
    /// then a query take (give only takes the graph was not built from).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Hashed-search settings to compare on the full graph, as PROBES:RERANK pairs.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1:128,2:256,3:256,3:512,4:512,6:1024"
    )]
    pub sweep: Vec<String>,
}

fn parse_mode(s: &str) -> anyhow::Result<SearchMode> {
    use mograph_runtime::search::pose_search::MAX_PROBES;
    let bad = || {
        anyhow::anyhow!(
            "--sweep wants PROBES:RERANK (probes 1..={MAX_PROBES}, rerank at least 10), got {s}"
        )
    };
    let (p, r) = s.split_once(':').ok_or_else(bad)?;
    let (probes, rerank): (u8, u16) =
        (p.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?);
    // The ranges `PoseSearchJob::validate` holds a top-10 search to.
    anyhow::ensure!(
        (1..=MAX_PROBES).contains(&(probes as usize)) && rerank >= 10,
        bad()
    );
    Ok(SearchMode::Hashed { probes, rerank })
}

/// Checks what can be checked before the data is read and the graphs built, so that a
/// typo does not fail minutes into a run.
fn check_args(a: &BenchArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.holdout >= 2, "--holdout must be at least 2");
    anyhow::ensure!(a.queries >= 1, "--queries must be at least 1");
    anyhow::ensure!(
        a.seconds > 0.0 && a.seconds <= 600.0,
        "--seconds must be in (0, 600]"
    );
    if let Some(f) = a.fractions.iter().find(|f| !(**f > 0.0 && **f <= 1.0)) {
        anyhow::bail!("--fractions: each must be in (0, 1], got {f}");
    }
    anyhow::ensure!(
        a.jumps as usize <= mograph_runtime::search::plan::MAX_JUMPS,
        "--jumps must be at most {}",
        mograph_runtime::search::plan::MAX_JUMPS
    );
    for m in &a.sweep {
        parse_mode(m)?;
    }
    Ok(())
}

/// Queries per second and recall@k of `mode` against the exact answers.
fn measure(
    blob: &Blob,
    poses: &[&[[f32; 3]]],
    mode: SearchMode,
    exact: &[[PoseMatch; 10]],
) -> anyhow::Result<(f64, f64, Vec<[PoseMatch; 10]>)> {
    let mut arena = vec![0u8; PoseSearchJob::arena_bytes(mode).max(64)];
    let mut out = vec![[PoseMatch::default(); 10]; poses.len()];
    let t = Instant::now();
    for (p, o) in poses.iter().zip(out.iter_mut()) {
        PoseSearchJob {
            blob,
            pose: p,
            mode,
            out: o,
        }
        .run(&mut Arena::new(&mut arena))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let qps = poses.len() as f64 / t.elapsed().as_secs_f64();
    let mut hits = 0usize;
    for (e, h) in exact.iter().zip(&out) {
        hits += h
            .iter()
            .filter(|m| e.iter().any(|x| x.frame == m.frame))
            .count();
    }
    Ok((qps, hits as f64 / (10 * poses.len().max(1)) as f64, out))
}

/// A borrowed pose.
type Pose<'a> = &'a [[f32; 3]];

/// A tiny deterministic generator (benchmarks must pick the same queries every run).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

/// Milliseconds to restore `plan` into `frames` frames of positions and, when the blob has
/// rotations, of source-skeleton rotations (each job alone, its arena allocated before).
fn restore_times(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: usize,
) -> anyhow::Result<(f64, Option<f64>)> {
    let err = |e: mograph_runtime::Error| anyhow::anyhow!("{e}");
    let natural = plan.frames() as usize;
    let mut arena = vec![0u8; RestoreJob::arena_bytes(blob, natural, frames)];
    let mut out = vec![[0.0f32; 3]; frames * blob.joints()];
    let t = Instant::now();
    RestoreJob {
        blob,
        plan,
        start,
        end: Some(end),
        options: Default::default(),
        out: &mut out,
    }
    .run(&mut Arena::new(&mut arena))
    .map_err(err)?;
    let positions = t.elapsed().as_secs_f64() * 1e3;
    let Some(view) = blob.rotations() else {
        return Ok((positions, None));
    };
    let mut arena = vec![0u8; RotationRestoreJob::arena_bytes(blob, natural, frames)];
    let mut rotations = vec![[0.0f32; 4]; frames * view.joints()];
    let mut translations = vec![[0.0f32; 3]; frames * view.translation_slots()];
    let t = Instant::now();
    RotationRestoreJob {
        blob,
        plan,
        start,
        end: Some(end),
        start_rotations: None,
        end_rotations: None,
        options: Default::default(),
        out_rotations: &mut rotations,
        out_translations: &mut translations,
    }
    .run(&mut Arena::new(&mut arena))
    .map_err(err)?;
    Ok((positions, Some(t.elapsed().as_secs_f64() * 1e3)))
}

/// FNV-1a over the found paths (every segment and the cost's bits, in result order): two
/// runs with the same fingerprint returned the same answers, so a change meant only to be
/// faster can be checked on the bench's own queries.
#[derive(Default)]
struct Fingerprint(u64);

impl Fingerprint {
    fn word(&mut self, w: u32) {
        if self.0 == 0 {
            self.0 = 0xcbf2_9ce4_8422_2325;
        }
        for b in w.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn plans(&mut self, plans: &[PathPlan]) {
        self.word(plans.len() as u32);
        for p in plans {
            for s in p.segments() {
                self.word(s.first);
                self.word(s.last);
            }
            self.word(p.cost.to_bits());
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// A blob's view, its error as an `anyhow` one.
fn open_blob(bytes: &[u8]) -> anyhow::Result<Blob<'_>> {
    Blob::open(bytes).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Runs `mograph bench`.
pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    check_args(&a)?;
    let prebuilt = match &a.graph {
        Some(g) => Some(crate::cli::inspect::read_blob(g)?),
        None => None,
    };
    // A prebuilt graph sets the rate the inputs are read at (unless --fps says otherwise,
    // which `check_rate` then refuses): its frames are what the seconds are counted in.
    let graph_fps = match &prebuilt {
        Some(bytes) => Some(open_blob(bytes)?.fps()),
        None => None,
    };
    let all = pipeline::load(
        &a.inputs,
        &BuildOptions {
            fps: a.fps.or(graph_fps),
            joint_map: crate::query::read_joint_map(a.joint_map.as_deref())?,
            ..Default::default()
        },
    )?;
    // Every input is a query take: the graph must hold none of them.
    if let (Some(g), Some(bytes)) = (&a.graph, &prebuilt) {
        let blob = open_blob(bytes)?;
        crate::eval::check_rate(g, &blob, all.fps)?;
        if let Some(take) = crate::eval::test_take_in_graph(&all, &blob) {
            anyhow::bail!(
                "take {take} is in the graph {}: with --graph give only takes it was not built from",
                g.display()
            );
        }
    }
    let test = if prebuilt.is_some() {
        all.subset(|_| true)
    } else {
        all.subset(|i| i % a.holdout == 0)
    };
    let train = all.subset(|i| i % a.holdout != 0);
    let j = all.joints;
    println!(
        "data: {} takes, {} frames at {} fps; held out {} takes ({} frames) for queries",
        all.sequences.len(),
        all.positions.len() / j,
        all.fps,
        test.sequences.len(),
        test.positions.len() / j
    );
    // Query poses: frames of held-out takes, spread deterministically.
    let mut rng = Lcg(7);
    let test_frames = test.positions.len() / j;
    let poses: Vec<&[[f32; 3]]> = (0..a.queries)
        .map(|_| {
            let f = rng.next(test_frames);
            &test.positions[f * j..(f + 1) * j]
        })
        .collect();
    let length = (a.seconds * all.fps).round() as usize + 1;
    anyhow::ensure!(
        a.pairs == "natural" || a.pairs == "random",
        "--pairs is natural or random"
    );
    let long_takes: Vec<usize> = (0..test.sequences.len())
        .filter(|&t| test.sequences[t].1 > length)
        .collect();
    anyhow::ensure!(
        a.pairs == "random" || !long_takes.is_empty(),
        "no held-out take is longer than {} s",
        a.seconds
    );
    let pairs: Vec<(Pose, Pose)> = (0..a.completions)
        .map(|_| {
            if a.pairs == "natural" {
                let take = test.take(long_takes[rng.next(long_takes.len())]);
                let s = rng.next(take.len() / j - length + 1);
                let e = s + length - 1;
                (&take[s * j..(s + 1) * j], &take[e * j..(e + 1) * j])
            } else {
                let (u, v) = (
                    test.take(rng.next(test.sequences.len())),
                    test.take(rng.next(test.sequences.len())),
                );
                let (s, e) = (rng.next(u.len() / j), rng.next(v.len() / j));
                (&u[s * j..(s + 1) * j], &v[e * j..(e + 1) * j])
            }
        })
        .collect();

    let mut sweep_rows = Vec::new();
    let mut last_blob: Option<Vec<u8>> = None;
    let mut fingerprints = Vec::new();
    println!("\n| graph | frames | nodes | build s | exact QPS | hashed QPS | speed-up | recall@10 | completion median ms | p90 ms | found | arena KiB | restore median ms | rotations median ms |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let fractions = if prebuilt.is_some() {
        vec![1.0]
    } else {
        a.fractions.clone()
    };
    for &frac in &fractions {
        let n = train.sequences.len();
        // With `--graph` every input is a query take and `train` may be empty.
        let keep = ((n as f32 * frac).round() as usize).clamp(1, n.max(1));
        // Every take whose rank falls in the first `frac` of a fixed shuffle-free spread.
        let t = Instant::now();
        let bytes = match &prebuilt {
            Some(b) => b.clone(),
            None => {
                let sub: LoadedDatabase =
                    train.subset(|i| (i * keep) / n != ((i + 1) * keep) / n || keep == n);
                pipeline::build_from(sub, &BuildOptions::default())?.blob
            }
        };
        let build_s = t.elapsed().as_secs_f64();
        last_blob = Some(bytes.clone());
        let blob = open_blob(&bytes)?;
        let frames = blob.frames();

        // Pose search: exact versus hashed, recall of the exact top 10.
        let exact_empty = vec![[PoseMatch::default(); 10]; poses.len()];
        let (exact_qps, _, exact_out) = measure(&blob, &poses, SearchMode::Exact, &exact_empty)?;
        let (hashed_qps, recall, _) =
            measure(&blob, &poses, SearchMode::DEFAULT_HASHED, &exact_out)?;
        if frac >= 1.0 {
            for m in &a.sweep {
                let mode = parse_mode(m)?;
                let (q, r, _) = measure(&blob, &poses, mode, &exact_out)?;
                sweep_rows.push(format!("| {m} | {q:.0} | {:.0}x | {r:.3} |", q / exact_qps));
            }
        }

        // Completion search time (no restore), J = 6, Q = 1000, K = 10.
        let options = CompletionOptions {
            max_jumps: a.jumps,
            start_candidates: a.candidates,
            end_candidates: a.candidates,
            candidate_pool: a.candidates.max(128),
            speed_tolerance: a.speed_tolerance,
            slide_weight: a.slide_weight,
            placement_weight: a.placement_weight,
            ..Default::default()
        };
        let arena_bytes = CompletionJob::arena_bytes(&blob, &options);
        let mut arena = vec![0u8; arena_bytes];
        let mut times = Vec::new();
        let mut found = 0;
        let mut answers = Fingerprint::default();
        let (mut restore_ms, mut rotations_ms) = (Vec::new(), Vec::new());
        for (s, e) in &pairs {
            let mut plans = [PathPlan::default(); 10];
            let t = Instant::now();
            let n = CompletionJob {
                blob: &blob,
                start: s,
                end: e,
                frames: length as u32,
                options,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut arena))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            found += (n > 0) as usize;
            answers.plans(&plans[..n]);
            // What a caller pays next: the best path into frames (default options, the
            // blob's network at its jumps when it has one), then onto the source skeleton.
            if let Some(plan) = plans[..n].first() {
                let (r, rot) = restore_times(&blob, plan, s, e, length)?;
                restore_ms.push(r);
                rotations_ms.extend(rot);
            }
        }
        fingerprints.push(format!("{:.0}%: {:016x}", frac * 100.0, answers.0));
        println!(
            "| {:.0}% | {} | {} | {:.1} | {:.0} | {:.0} | {:.0}x | {:.3} | {:.2} | {:.2} | {}/{} | {} | {:.2} | {} |",
            frac * 100.0,
            frames,
            blob.nodes(),
            build_s,
            exact_qps,
            hashed_qps,
            hashed_qps / exact_qps,
            recall,
            median(&mut times.clone()),
            percentile(&mut times, 0.9),
            found,
            pairs.len(),
            arena_bytes / 1024,
            median(&mut restore_ms),
            if rotations_ms.is_empty() {
                "-".to_string()
            } else {
                format!("{:.2}", median(&mut rotations_ms))
            }
        );
    }
    println!(
        "\nCompletion answers, fingerprint of every path's segments and cost (a speed change \
         that keeps the answers keeps it): {}",
        fingerprints.join(", ")
    );
    if let Some(b) = &last_blob {
        predictions(b, &test, a.predictions, &mut rng)?;
    }
    if !sweep_rows.is_empty() {
        println!(
            "\nHashed search settings on the full graph (same queries, exact top 10 as truth):\n"
        );
        println!("| probes:rerank | QPS | speed-up | recall@10 |\n|---|---|---|---|");
        for r in sweep_rows {
            println!("{r}");
        }
    }
    Ok(())
}

/// Prediction on the full graph: K = 50 futures of 2 s after 10 observed held-out frames,
/// for J = 0, 2, 4, 6: how many futures come back, their APD (mean pairwise L2 distance of
/// the root-relative flattened futures, metres) and the search time.
fn predictions(
    bytes: &[u8],
    test: &LoadedDatabase,
    count: usize,
    rng: &mut Lcg,
) -> anyhow::Result<()> {
    use mograph_runtime::search::{PredictionJob, PredictionOptions};
    let blob = open_blob(bytes)?;
    let j = blob.joints();
    let horizon = (2.0 * blob.fps()).round() as u32;
    let takes: Vec<usize> = (0..test.sequences.len())
        .filter(|&t| test.sequences[t].1 >= 10)
        .collect();
    anyhow::ensure!(!takes.is_empty(), "no held-out take has 10 frames");
    let histories: Vec<&[[f32; 3]]> = (0..count)
        .map(|_| {
            let take = test.take(takes[rng.next(takes.len())]);
            let end = 10 + rng.next(take.len() / j - 9);
            &take[(end - 10) * j..end * j]
        })
        .collect();
    println!(
        "\nPrediction, K = 50, {} frames after 10 observed (held-out takes, {} queries):\n",
        horizon, count
    );
    println!(
        "| J | futures returned (mean) | queries with all 50 | APD m | search median ms | answers |\n\
         |---|---|---|---|---|---|"
    );
    for jumps in [0u8, 2, 4, 6] {
        let options = PredictionOptions {
            max_jumps: jumps,
            ..Default::default()
        };
        let (mut n_sum, mut full, mut apd_sum, mut times) = (0usize, 0usize, 0.0f64, Vec::new());
        let mut answers = Fingerprint::default();
        for h in &histories {
            let t = Instant::now();
            let bytes = PredictionJob::arena_bytes(&options)
                .saturating_add(PredictionJob::cache_bytes(&options, 50, blob.joints()));
            let mut arena = vec![0u8; bytes];
            let mut plans = vec![PathPlan::default(); 50];
            let n = PredictionJob {
                blob: &blob,
                history: h,
                horizon,
                options,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut arena))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            answers.plans(&plans[..n]);
            let futures = crate::query::restore_all(
                &blob,
                &plans[..n],
                &h[h.len() - j..],
                None,
                horizon as usize + 1,
                Default::default(),
            )?;
            // The futures after the present frame, root-relative (the DLow protocol's APD).
            let flat: Vec<Vec<f32>> = futures
                .iter()
                .map(|m| metrics::root_relative(m.frames.get(j..).unwrap_or(&[]), j))
                .collect();
            let refs: Vec<&[f32]> = flat.iter().map(|f| f.as_slice()).collect();
            n_sum += n;
            full += usize::from(n == plans.len());
            apd_sum += metrics::apd(&refs);
        }
        println!(
            "| {jumps} | {:.1} | {full} of {count} | {:.3} | {:.2} | {:016x} |",
            n_sum as f64 / count as f64,
            apd_sum / count as f64,
            median(&mut times),
            answers.0
        );
    }
    Ok(())
}
