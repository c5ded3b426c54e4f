//! Completion on real data: poses from a take that is not in the graph.

use mograph::eval::metrics;
use mograph_runtime::pose::pose_distance;
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan, SearchMode};
use mograph_runtime::{Arena, Blob};
use mograph_tests::*;

#[test]
fn completion_meets_both_poses_and_keeps_the_body_intact() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    assert_eq!(j, blob.joints());
    let start = &take[100 * j..101 * j];
    let end = &take[250 * j..251 * j];
    let frames = 150u32;
    let options = CompletionOptions {
        max_jumps: 4,
        search: SearchMode::Exact,
        ..Default::default()
    };
    let mut arena_buf = vec![0u8; CompletionJob::arena_bytes(&blob, &options)];
    let mut plans = [PathPlan::default(); 5];
    let found = CompletionJob {
        blob: &blob,
        start,
        end,
        frames,
        options,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena_buf))
    .unwrap();
    assert!(found >= 2, "found {found} paths");

    // The data's own root speed, for the 99.9th percentile bound.
    let mut speeds: Vec<f32> = Vec::new();
    let mut a = [[0.0f32; 3]; 17];
    let mut b = [[0.0f32; 3]; 17];
    for f in 1..blob.frames() {
        let (sa, sb) = (
            blob.sequence_of_frame(f as u32 - 1),
            blob.sequence_of_frame(f as u32),
        );
        if sa.map(|s| s.index) != sb.map(|s| s.index) {
            continue;
        }
        blob.pose(f - 1, &mut a).unwrap();
        blob.pose(f, &mut b).unwrap();
        speeds.push(dist(a[0], b[0]));
    }
    speeds.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let p999 = speeds[(speeds.len() as f64 * 0.999) as usize];

    for (r, plan) in plans.iter().take(found).enumerate() {
        let mut out = vec![[0.0f32; 3]; frames as usize * j];
        let natural = plan.frames() as usize;
        let mut buf = vec![0u8; RestoreJob::arena_bytes(&blob, natural, frames as usize)];
        RestoreJob {
            blob: &blob,
            plan,
            start,
            end: Some(end),
            options: RestoreOptions::default(),
            out: &mut out,
        }
        .run(&mut Arena::new(&mut buf))
        .unwrap();
        assert!(out.iter().flatten().all(|v| v.is_finite()));
        for q in 0..j {
            assert!(dist(out[q], start[q]) < 1e-3, "result {r}: start joint {q}");
        }
        let last = &out[(frames as usize - 1) * j..];
        assert!(pose_distance(last, end) < 1e-3, "result {r}: end pose");
        for f in 1..frames as usize {
            let v = dist(out[f * j], out[(f - 1) * j]);
            assert!(
                v <= p999,
                "result {r}: root speed {v} > p99.9 {p999} at frame {f}"
            );
        }
        for f in 0..frames as usize {
            for q in 1..j {
                let p = blob.parent(q).unwrap();
                let want = dist(start[q], start[p]);
                let got = dist(out[f * j + q], out[f * j + p]);
                assert!(
                    (got - want).abs() <= 0.01 * want + 1e-4,
                    "result {r} frame {f} bone {q}: {got} vs {want}"
                );
            }
        }
        for other in plans.iter().take(r) {
            assert!(plan.overlap(other) <= 0.5);
        }
        println!(
            "result {r}: cost {:.3}, {} jumps, natural {} frames",
            plan.cost,
            plan.jumps(),
            plan.frames()
        );
    }
}

#[test]
fn prediction_gives_diverse_futures_that_grow_with_jumps() {
    use mograph_runtime::search::{PredictionJob, PredictionOptions};
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    let history = &take[(300 - 10) * j..300 * j];
    let horizon = 60u32;
    let mut apd_by_j = Vec::new();
    for max_jumps in [0u8, 2, 4] {
        let options = PredictionOptions {
            max_jumps,
            search: SearchMode::Exact,
            ..Default::default()
        };
        let mut buf = vec![0u8; PredictionJob::arena_bytes(&options)];
        let mut plans = [PathPlan::default(); 10];
        let n = PredictionJob {
            blob: &blob,
            history,
            horizon,
            options,
            out: &mut plans,
        }
        .run(&mut Arena::new(&mut buf))
        .unwrap();
        assert!(n >= 1);
        let mut futures = Vec::new();
        for plan in plans.iter().take(n) {
            assert_eq!(plan.frames(), horizon + 1);
            let mut out = vec![[0.0f32; 3]; (horizon as usize + 1) * j];
            let mut rb =
                vec![
                    0u8;
                    RestoreJob::arena_bytes(&blob, plan.frames() as usize, horizon as usize + 1)
                ];
            RestoreJob {
                blob: &blob,
                plan,
                start: &history[9 * j..],
                end: None,
                options: RestoreOptions::default(),
                out: &mut out,
            }
            .run(&mut Arena::new(&mut rb))
            .unwrap();
            for q in 0..j {
                assert!(dist(out[q], history[9 * j + q]) < 1e-3);
            }
            futures.push(out);
        }
        // APD: mean pairwise L2 distance of the flattened futures (root-relative).
        let flat = |f: &Vec<[f32; 3]>| -> Vec<f32> {
            f.chunks(j)
                .flat_map(|p| {
                    p.iter()
                        .flat_map(move |q| [q[0] - p[0][0], q[1] - p[0][1], q[2] - p[0][2]])
                })
                .collect()
        };
        let (mut sum, mut pairs) = (0.0f64, 0);
        for a in 0..futures.len() {
            for b in a + 1..futures.len() {
                let (x, y) = (flat(&futures[a]), flat(&futures[b]));
                sum += x
                    .iter()
                    .zip(&y)
                    .map(|(p, q)| ((p - q) as f64).powi(2))
                    .sum::<f64>()
                    .sqrt();
                pairs += 1;
            }
        }
        let apd = if pairs > 0 { sum / pairs as f64 } else { 0.0 };
        println!("J = {max_jumps}: {n} futures, APD {apd:.3}");
        apd_by_j.push(apd);
    }
    assert!(apd_by_j[2] > 0.0);
    assert!(apd_by_j[2] >= apd_by_j[0], "{apd_by_j:?}");
}

/// The diversity pass's cache of sampled poses only saves time: with none of it, part of
/// it or all of it, every window gets the same futures. (A wrong slot or a stale entry
/// would change the distances, so the picks.)
#[test]
fn prediction_answers_do_not_depend_on_the_cache() {
    use mograph_runtime::search::{PredictionJob, PredictionOptions};
    const K: usize = 20;
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    let frames = take.len() / j;
    let mut compared = 0;
    // The defaults, and a pool (K * spread_pool = 160) larger than a level holds (64).
    for (i, finished) in [(1, 1024), (2, 1024), (3, 1024), (2, 64)] {
        let options = PredictionOptions {
            max_jumps: 3,
            search: SearchMode::Exact,
            finished,
            ..Default::default()
        };
        let base = PredictionJob::arena_bytes(&options);
        let cache = PredictionJob::cache_bytes(&options, K, j);
        assert!(cache > 0);
        let end = 10 + i * (frames - 10) / 4;
        let history = &take[(end - 10) * j..end * j];
        let run = |bytes: usize| {
            let mut buf = vec![0u8; bytes];
            let mut plans = vec![PathPlan::default(); K];
            let n = PredictionJob {
                blob: &blob,
                history,
                horizon: 60,
                options,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut buf))
            .unwrap();
            plans.truncate(n);
            plans
        };
        let none = run(base);
        assert!(!none.is_empty());
        let at = format!("window ending at {end}, finished {finished}");
        assert_eq!(run(base + cache / 3), none, "{at}, a third cached");
        assert_eq!(run(base + cache), none, "{at}, all cached");
        compared += none.len();
    }
    assert!(compared >= 4 * K / 2, "{compared} futures compared");
}

/// Futures of 2 s from several windows of the held-out take, for J = 0, 2, 4.
///
/// Filling: with K = 50 every window gets as many as a run with room for 1000 finds (all
/// the distinct futures the search has), up to 50; with jumps that is all 50. APD: with K
/// the smallest count J = 0 fills on every window, so that every J fills K, the mean APD
/// of the restored futures does not fall from J = 0 to 2 to 4 (the picks for J are those
/// for J - 1 plus what the paths of J jumps add or swap in); with K = 50 (full for J >= 2)
/// it does not fall from J = 2 to 4. APD over a different number of futures is a mean over
/// different pairs, so J = 0 with fewer futures is not compared at K = 50.
#[test]
fn prediction_fills_more_of_k_and_spreads_more_with_jumps() {
    use mograph_runtime::search::{PredictionJob, PredictionOptions};
    const K: usize = 50;
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let (take, j) = held_out_take();
    let frames = take.len() / j;
    let horizon = 60u32;
    let ends: Vec<usize> = (1..=4).map(|i| 10 + i * (frames - 10) / 4).collect();
    // (count, APD of the restored futures) of one window.
    let predict = |max_jumps: u8, end: usize, k: usize| -> (usize, f64) {
        let options = PredictionOptions {
            max_jumps,
            search: SearchMode::Exact,
            ..Default::default()
        };
        let history = &take[(end - 10) * j..end * j];
        let mut buf = vec![0u8; PredictionJob::arena_bytes(&options)];
        let mut plans = vec![PathPlan::default(); k];
        let n = PredictionJob {
            blob: &blob,
            history,
            horizon,
            options,
            out: &mut plans,
        }
        .run(&mut Arena::new(&mut buf))
        .unwrap();
        for a in 0..n {
            for b in a + 1..n {
                assert_ne!(plans[a], plans[b], "window ending at {end}: a future twice");
            }
        }
        let futures = mograph::query::restore_all(
            &blob,
            &plans[..n],
            &history[9 * j..],
            None,
            horizon as usize + 1,
            RestoreOptions::default(),
        )
        .unwrap();
        let flat: Vec<Vec<f32>> = futures
            .iter()
            .map(|m| metrics::root_relative(&m.frames[j..], j))
            .collect();
        let refs: Vec<&[f32]> = flat.iter().map(|f| f.as_slice()).collect();
        (n, metrics::apd(&refs))
    };
    let jumps = [0u8, 2, 4];
    let mut counts = Vec::new();
    let mut apd_k = Vec::new();
    for &max_jumps in &jumps {
        let (mut n_all, mut apd_sum) = (Vec::new(), 0.0f64);
        for &end in &ends {
            let (n, apd) = predict(max_jumps, end, K);
            let (all, _) = predict(max_jumps, end, 1000);
            assert!(n >= 1, "window ending at {end}, J = {max_jumps}: no future");
            assert_eq!(n, all.min(K), "window ending at {end}, J = {max_jumps}");
            if max_jumps > 0 {
                assert_eq!(n, K, "window ending at {end}, J = {max_jumps}");
            }
            n_all.push(n);
            apd_sum += apd;
        }
        let apd = apd_sum / ends.len() as f64;
        println!("J = {max_jumps}: futures {n_all:?} of {K}, mean APD {apd:.4}");
        counts.push(n_all);
        apd_k.push(apd);
    }
    assert!(apd_k[1] > 0.0 && apd_k[1] <= apd_k[2], "{apd_k:?}");
    // Equal counts: K that J = 0 fills everywhere.
    let k0 = *counts[0].iter().min().unwrap();
    assert!(k0 >= 2, "{counts:?}");
    let mut apd_eq = Vec::new();
    for &max_jumps in &jumps {
        let mut apd_sum = 0.0f64;
        for &end in &ends {
            let (n, apd) = predict(max_jumps, end, k0);
            assert_eq!(n, k0);
            apd_sum += apd;
        }
        apd_eq.push(apd_sum / ends.len() as f64);
    }
    println!("K = {k0}: mean APD by J {apd_eq:?}");
    assert!(apd_eq[0] > 0.0);
    assert!(
        apd_eq[0] <= apd_eq[1] && apd_eq[1] <= apd_eq[2],
        "{apd_eq:?}"
    );
}

/// The per-query frame bound must cover every node the jump bound says can reach the
/// targets: a node left at `NO_FRAMES` is pruned by the beam as "too late", so a bound
/// that stopped at the targets' own takes (as it once did) silently finds no path that
/// needs two or more jumps. Its `via` scratch must end up as what it stands for.
#[test]
fn frame_bound_covers_every_node_the_jump_bound_reaches() {
    use mograph_runtime::search::bound::{
        frames_to_targets, jumps_to_targets, FrameBoundScratch, Target, NO_FRAMES, UNREACHABLE,
    };
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let mut checked_far = 0;
    for s in (0..blob.sequence_count()).step_by(3) {
        let seq = blob.sequence(s).unwrap();
        let t = Target {
            frame: seq.first_frame + seq.frames / 2,
            seq: seq.index,
            cost: 0.0,
        };
        let jumps = 6u8;
        let mut dist = vec![0u8; blob.nodes()];
        jumps_to_targets(&blob, &[t], jumps, 10, &mut dist);
        let mut frames = vec![0u32; blob.nodes()];
        let mut dirty = vec![0u8; blob.sequence_count()];
        let mut via = vec![0u32; blob.nodes()];
        frames_to_targets(
            &blob,
            &[t],
            jumps,
            10,
            u32::MAX / 4,
            &mut frames,
            FrameBoundScratch {
                dirty: &mut dirty,
                via: &mut via,
            },
        );
        for n in 0..blob.nodes() {
            // The sweeps read `via` instead of each exit's transitions: it must hold the
            // best bound over the node's transitions as they stand at the end.
            let best = blob
                .transition_targets(n as u32)
                .map(|t| frames[t as usize])
                .min()
                .unwrap_or(NO_FRAMES);
            assert_eq!(via[n], best, "node {n}: via is stale");
            if dist[n] != UNREACHABLE {
                assert_ne!(
                    frames[n], NO_FRAMES,
                    "node {n}: {} jumps, no frame bound",
                    dist[n]
                );
                checked_far += usize::from(dist[n] >= 2);
            }
        }
    }
    assert!(
        checked_far >= 10,
        "only {checked_far} nodes two or more jumps away"
    );
}

/// Between poses of two different takes, a completion that needs several jumps is found.
#[test]
fn completion_across_takes_uses_several_jumps() {
    let bytes = graph_without_held_out();
    let blob = Blob::open(&bytes).unwrap();
    let j = blob.joints();
    let (mut found_multi, mut tried) = (0, 0);
    let takes = blob.sequence_count();
    let pairs = (0..takes).flat_map(|a| (0..takes).filter(move |&b| b != a).map(move |b| (a, b)));
    for (a, b) in pairs.take(8) {
        let (Some(sa), Some(sb)) = (blob.sequence(a), blob.sequence(b)) else {
            continue;
        };
        let mut start = vec![[0.0f32; 3]; j];
        let mut end = vec![[0.0f32; 3]; j];
        blob.pose((sa.first_frame + sa.frames / 3) as usize, &mut start)
            .unwrap();
        blob.pose((sb.first_frame + sb.frames / 2) as usize, &mut end)
            .unwrap();
        let options = CompletionOptions {
            max_jumps: 8,
            search: SearchMode::Exact,
            ..Default::default()
        };
        let mut arena_buf = vec![0u8; CompletionJob::arena_bytes(&blob, &options)];
        let mut plans = [PathPlan::default(); 3];
        let frames = (10.0 * blob.fps()) as u32;
        let n = CompletionJob {
            blob: &blob,
            start: &start,
            end: &end,
            frames,
            options,
            out: &mut plans,
        }
        .run(&mut Arena::new(&mut arena_buf))
        .unwrap();
        tried += 1;
        if plans[..n].iter().any(|p| p.segments().len() >= 3) {
            found_multi += 1;
        }
    }
    assert!(
        tried >= 4 && found_multi >= 3,
        "{found_multi} of {tried} pairs found with 2+ jumps"
    );
}
