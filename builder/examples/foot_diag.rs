//! Where the foot skating of long completions comes from (issue 6 diagnosis).
//!
//! `cargo run --release -p mograph --no-default-features --example foot_diag -- \
//!    @out/eval/bn-train.txt @out/eval/bn-test.txt [seconds...]`
//!
//! Choose restore defaults on a validation split cut from a training list (for example
//! `out/eval/cmu-val-train.txt` / `cmu-val-test.txt`, the `_4` takes of `cmu-train.txt`, both
//! written by `scripts/eval.sh`),
//! never on the test lists.
//!
//! Draws the same long-completion pairs as `mograph eval completion` (same seed), completes
//! them with several restore options, and splits each result's foot skating (the eval's
//! metric: ankle horizontal speed while within 2.5 cm of its rest height) by where the frame
//! lies: near a junction, in the start/end fades, or on plain segment frames. Beside it, the
//! skating the database frames the path plays have on their own ("source"), and how fast
//! the knees turn with the lock and without it.

use mograph::eval::metrics::{foot_skating, knee_speeds, quantile, CANONICAL_LEGS};
use mograph::eval::{prepare, DataSpec, Lcg};
use mograph::query;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::CompletionOptions;
use std::path::PathBuf;

const FEET: [usize; 2] = [3, 6];

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spec = DataSpec {
        train: vec![PathBuf::from(&args[0])],
        test: vec![PathBuf::from(&args[1])],
        graph: None,
        fps: Some(30.0),
        joint_map: None,
    };
    let seconds: Vec<f32> = if args.len() > 2 && args[2] == "none" {
        vec![]
    } else if args.len() > 2 {
        args[2..].iter().map(|s| s.parse().unwrap()).collect()
    } else {
        vec![1.0, 5.0, 10.0, 20.0, 30.0]
    };
    let data = prepare(&spec, true)?;
    let blob = data.blob()?;
    let j = data.train.joints;
    let fps = data.fps();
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
    println!("floor {floor:?}");
    mocap_by_speed(&data.test.positions, &data.test.sequences, j, floor, fps);
    if seconds.is_empty() {
        return Ok(());
    }
    let d = RestoreOptions::default();
    let variants: Vec<(String, RestoreOptions)> = vec![
        (
            "off".into(),
            RestoreOptions {
                foot_lock: false,
                ..d
            },
        ),
        ("default".into(), d),
        (
            "height 0.025".into(),
            RestoreOptions {
                contact_height: 0.025,
                ..d
            },
        ),
    ];
    let long_opts = CompletionOptions {
        max_jumps: 15,
        ..Default::default()
    };
    let mut rng = Lcg(11);
    for &sec in &seconds {
        let len = (sec * fps).round() as usize + 1;
        let long_takes: Vec<usize> = (0..data.test.sequences.len())
            .filter(|&t| data.test.sequences[t].1 > len)
            .collect();
        let natural = !long_takes.is_empty();
        let pairs: Vec<(usize, usize)> = (0..20)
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
        println!(
            "== {sec} s ({})",
            if natural { "natural" } else { "random" }
        );
        for (name, ro) in &variants {
            // Sums of per-step skating (m/s summed over steps and feet) by class.
            let (mut near_j, mut fades, mut plain, mut src_sum) = (0.0f64, 0.0, 0.0, 0.0);
            let (mut n_steps, mut found, mut total) = (0usize, 0usize, 0.0f64);
            let (mut leg_ratio, mut nleg) = (0.0f64, 0usize);
            let mut by_speed = [0.0f64; 4];
            let mut band = 0.0f64;
            let mut disp: Vec<f32> = Vec::new();
            let mut jerk_on = vec![0.0f64; j];
            let mut jerk_off = vec![0.0f64; j];
            let (mut straight, mut touched) = (0usize, 0usize);
            let (mut knee_on, mut knee_off) = (Vec::new(), Vec::new());
            for &(s, e) in &pairs {
                let pos = &data.test.positions;
                let (a, b) = (&pos[s * j..(s + 1) * j], &pos[e * j..(e + 1) * j]);
                let res = query::complete(&blob, a, b, len as u32, 1, long_opts, *ro)?;
                let Some(g) = res.first() else { continue };
                found += 1;
                let off = query::complete(
                    &blob,
                    a,
                    b,
                    len as u32,
                    1,
                    long_opts,
                    RestoreOptions {
                        foot_lock: false,
                        ..*ro
                    },
                )?;
                let o = &off[0].frames;
                let jerk = |m: &[[f32; 3]], q: usize| -> f64 {
                    let mut acc = 0.0;
                    for t in 3..len {
                        let p = |k: usize| m[(t - k) * j + q];
                        let (a, b, c, e) = (p(0), p(1), p(2), p(3));
                        acc += (0..3)
                            .map(|i| {
                                (a[i] as f64 - 3.0 * b[i] as f64 + 3.0 * c[i] as f64 - e[i] as f64)
                                    .powi(2)
                            })
                            .sum::<f64>()
                            .sqrt();
                    }
                    acc * (fps as f64).powi(3) / (len - 3) as f64
                };
                knee_speeds(&g.frames, j, &CANONICAL_LEGS, fps, &mut knee_on);
                knee_speeds(o, j, &CANONICAL_LEGS, fps, &mut knee_off);
                for q in 0..j {
                    jerk_on[q] += jerk(&g.frames, q);
                    jerk_off[q] += jerk(o, q);
                }
                for t in 0..len {
                    for &(h, k, f) in &[(1usize, 2usize, 3usize), (4, 5, 6)] {
                        let (x, y) = (g.frames[t * j + f], o[t * j + f]);
                        let dh = ((x[0] - y[0]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
                        disp.push(dh);
                        let d = |p: &[[f32; 3]], x: usize, y: usize| {
                            let (a, b) = (p[t * j + x], p[t * j + y]);
                            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                                .sqrt()
                        };
                        let fr = &g.frames;
                        if dh > 1e-4 && d(fr, h, f) > 0.999 * (d(fr, h, k) + d(fr, k, f)) {
                            straight += 1;
                        }
                        if dh > 1e-4 {
                            touched += 1;
                        }
                    }
                }
                total += foot_skating(&g.frames, j, &FEET, &floor, 0.025, fps);
                let natural_len = g.plan.frames().max(2) as f64;
                let scale = (natural_len - 1.0) / (len - 1) as f64;
                let mut junctions = Vec::new();
                let mut cum = 0.0;
                for seg in &g.plan.segments()[..g.plan.segments().len() - 1] {
                    cum += seg.len() as f64;
                    junctions.push((cum - 0.5) / scale);
                }
                // Source frames along the plan (natural index -> global db frame).
                let mut src: Vec<usize> = Vec::new();
                let mut seg_of: Vec<usize> = Vec::new();
                for (si, seg) in g.plan.segments().iter().enumerate() {
                    for f in seg.first..=seg.last {
                        src.push(f as usize);
                        seg_of.push(si);
                    }
                }
                let mut pa = vec![[0.0f32; 3]; j];
                let mut pb = vec![[0.0f32; 3]; j];
                for t in 1..len {
                    let nt = (t as f64 * scale).floor() as usize;
                    let nt = nt.min(src.len() - 2);
                    for (fi, &f) in FEET.iter().enumerate() {
                        let (x, y) = (g.frames[(t - 1) * j + f], g.frames[t * j + f]);
                        let low = x[1].max(y[1]) - floor[fi] < 0.025;
                        if low {
                            let v = ((y[0] - x[0]) as f64).hypot((y[2] - x[2]) as f64) * fps as f64;
                            let tt = t as f64 - 0.5;
                            let dj = junctions
                                .iter()
                                .map(|&c| (c - tt).abs())
                                .fold(f64::INFINITY, f64::min);
                            let b = if v < 0.2 {
                                0
                            } else if v < 0.5 {
                                1
                            } else if v < 1.0 {
                                2
                            } else {
                                3
                            };
                            by_speed[b] += v;
                            // Low for the metric but above the lock's contact height.
                            if x[1].min(y[1]) - floor[fi] >= ro.contact_height {
                                band += v;
                            }
                            if tt < 10.0 || (len as f64 - 1.0 - tt) < 10.0 {
                                fades += v;
                            } else if dj <= 12.0 {
                                near_j += v;
                            } else {
                                plain += v;
                            }
                        }
                        // The same step in the database (within one segment), sped up by
                        // the retiming, counted where the source foot is low.
                        if seg_of[nt] == seg_of[nt + 1] {
                            blob.pose(src[nt], &mut pa);
                            blob.pose(src[nt + 1], &mut pb);
                            let (x, y) = (pa[f], pb[f]);
                            if x[1].max(y[1]) - floor[fi] < 0.025 {
                                src_sum += ((y[0] - x[0]) as f64).hypot((y[2] - x[2]) as f64)
                                    * fps as f64
                                    * scale;
                            }
                        }
                    }
                    n_steps += 2;
                }
                // Leg length of the output's middle frame over the database's.
                let mid = len / 2;
                let nt = ((mid as f64 * scale) as usize).min(src.len() - 1);
                blob.pose(src[nt], &mut pa);
                let d = |p: &[[f32; 3]], x: usize, y: usize| {
                    let (a, b) = (p[x], p[y]);
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
                };
                let out = &g.frames[mid * j..(mid + 1) * j];
                let lo = d(out, 1, 2) + d(out, 2, 3);
                let ls = d(&pa, 1, 2) + d(&pa, 2, 3);
                leg_ratio += (lo / ls) as f64;
                nleg += 1;
            }
            let n = n_steps.max(1) as f64;
            println!(
                "{name:>12}: found {found}/20 skating {:.3} = near-junction {:.3} + fades {:.3} + plain {:.3}; source along plan {:.3}; leg out/src {:.3}",
                total / found.max(1) as f64,
                near_j / n,
                fades / n,
                plain / n,
                src_sum / n,
                leg_ratio / nleg.max(1) as f64
            );
            disp.sort_by(|a, b| a.total_cmp(b));
            let nf = found.max(1) as f64;
            println!(
                "              jerk per joint on/off: {}",
                (0..j)
                    .map(|q| format!("{q}:{:.0}/{:.0}", jerk_on[q] / nf, jerk_off[q] / nf))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
            let q = |f: f64| disp[((disp.len() - 1) as f64 * f) as usize];
            println!(
                "              ankle moved: touched {:.1}% of ankle-frames; of all: p90 {:.3} p99 {:.3} max {:.3} m; leg straight (clamped) in {} of {} touched",
                100.0 * touched as f64 / disp.len() as f64,
                q(0.9),
                q(0.99),
                q(1.0),
                straight,
                touched
            );
            println!(
                "              knee speed (rad/s) on/off: p99 {:.2}/{:.2} p99.9 {:.2}/{:.2} max {:.2}/{:.2}",
                quantile(&mut knee_on, 0.99),
                quantile(&mut knee_off, 0.99),
                quantile(&mut knee_on, 0.999),
                quantile(&mut knee_off, 0.999),
                quantile(&mut knee_on, 1.0),
                quantile(&mut knee_off, 1.0)
            );
            println!(
                "              by speed <0.2 {:.3}, 0.2-0.5 {:.3}, 0.5-1 {:.3}, >1 m/s {:.3}; above contact height {:.3}",
                by_speed[0] / n,
                by_speed[1] / n,
                by_speed[2] / n,
                by_speed[3] / n,
                band / n
            );
        }
    }
    Ok(())
}

/// Skating of held-out mocap by speed bucket (m/s summed / steps).
pub fn mocap_by_speed(
    pos: &[[f32; 3]],
    seqs: &[(String, usize)],
    j: usize,
    floor: [f32; 2],
    fps: f32,
) {
    let mut by = [0.0f64; 4];
    let mut lowframes = [0usize; 4];
    let mut n = 0usize;
    let mut first = 0;
    for (_, len) in seqs {
        for t in first + 1..first + len {
            for (fi, &f) in FEET.iter().enumerate() {
                let (x, y) = (pos[(t - 1) * j + f], pos[t * j + f]);
                if x[1].max(y[1]) - floor[fi] < 0.025 {
                    let v = ((y[0] - x[0]) as f64).hypot((y[2] - x[2]) as f64) * fps as f64;
                    let b = if v < 0.2 {
                        0
                    } else if v < 0.5 {
                        1
                    } else if v < 1.0 {
                        2
                    } else {
                        3
                    };
                    by[b] += v;
                    lowframes[b] += 1;
                }
                n += 1;
            }
        }
        first += len;
    }
    let n = n as f64;
    println!(
        "mocap: skating {:.3}; by speed <0.2 {:.3}, 0.2-0.5 {:.3}, 0.5-1 {:.3}, >1 {:.3}; low steps per bucket {:?} of {}",
        by.iter().sum::<f64>() / n,
        by[0] / n,
        by[1] / n,
        by[2] / n,
        by[3] / n,
        lowframes,
        n
    );
}
