use super::*;
use mograph_runtime::pose::{aligned_sq_sum, FloorTransform, Yaw};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256Plus;

const J: usize = 17;

/// A 17-joint figure (Human3.6M-like order) facing +Z with its pelvis above the origin.
/// `a`: left thigh, left knee, right thigh, right knee, left shoulder swing, abduction,
/// elbow, right shoulder swing, abduction, elbow, trunk lean (radians).
fn figure(a: &[f32; 11]) -> [[f32; 3]; J] {
    let add =
        |p: [f32; 3], l: f32, d: [f32; 3]| [p[0] + l * d[0], p[1] + l * d[1], p[2] + l * d[2]];
    let down = |t: f32| [0.0, -t.cos(), t.sin()];
    let mut out = [[0.0f32; 3]; J];
    let pelvis = [0.0, 0.95, 0.0];
    out[0] = pelvis;
    for (side, base, thigh, knee) in [(-1.0f32, 1, a[2], a[3]), (1.0, 4, a[0], a[1])] {
        let hip = [side * 0.12, 0.95, 0.0];
        let kn = add(hip, 0.45, down(thigh));
        out[base] = hip;
        out[base + 1] = kn;
        out[base + 2] = add(kn, 0.42, down(thigh - knee));
    }
    let up = [0.0, a[10].cos(), a[10].sin()];
    out[7] = add(pelvis, 0.25, up);
    out[8] = add(out[7], 0.25, up);
    out[9] = add(out[8], 0.10, up);
    out[10] = add(out[9], 0.12, up);
    for (side, base, sw, abd, el) in [(1.0f32, 11, a[4], a[5], a[6]), (-1.0, 14, a[7], a[8], a[9])]
    {
        let arm = |s: f32| [side * abd.sin(), -abd.cos() * s.cos(), abd.cos() * s.sin()];
        let sh = add(out[8], 0.18, [side, 0.0, 0.0]);
        let elb = add(sh, 0.30, arm(sw));
        out[base] = sh;
        out[base + 1] = elb;
        out[base + 2] = add(elb, 0.27, arm(sw + el));
    }
    out
}

fn place(p: &[[f32; 3]; J], rng: &mut Xoshiro256Plus) -> [[f32; 3]; J] {
    let t = FloorTransform {
        yaw: Yaw::from_angle(rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI)),
        shift: [rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0)],
    };
    p.map(|q| t.apply(q))
}

/// `groups` limb configurations, `per` frames each with per-angle noise `noise` (radians),
/// each frame at a random heading and floor position. Returns positions and true labels.
fn grouped(groups: usize, per: usize, noise: f32, seed: u64) -> (Vec<[f32; 3]>, Vec<usize>) {
    let mut rng = Xoshiro256Plus::seed_from_u64(seed);
    let bases: Vec<[f32; 11]> = (0..groups)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.3..1.3)))
        .collect();
    let mut pos = Vec::new();
    let mut labels = Vec::new();
    for f in 0..groups * per {
        let g = f / per; // contiguous, like takes in a database
        let a: [f32; 11] = std::array::from_fn(|i| bases[g][i] + rng.gen_range(-noise..noise));
        pos.extend_from_slice(&place(&figure(&a), &mut rng));
        labels.push(g);
    }
    (pos, labels)
}

fn opts(clusters: usize, bits: usize) -> IndexOptions {
    IndexOptions {
        clusters,
        code_bits: bits,
        sample: 6000,
        knn: 10,
        seed: 7,
    }
}

/// Cluster of every frame from the CSR layout.
fn labels_of(ix: &IndexContents, frames: usize) -> Vec<usize> {
    let mut l = vec![usize::MAX; frames];
    for c in 0..ix.centres.len() {
        for &f in &ix.members[ix.offsets[c] as usize..ix.offsets[c + 1] as usize] {
            l[f as usize] = c;
        }
    }
    l
}

/// Fraction of items whose label in `a` is the majority `b` label of their `a` cluster.
fn purity(a: &[usize], b: &[usize]) -> f64 {
    let mut counts = std::collections::HashMap::<(usize, usize), usize>::new();
    for (&x, &y) in a.iter().zip(b) {
        *counts.entry((x, y)).or_default() += 1;
    }
    let mut best = std::collections::HashMap::<usize, usize>::new();
    for (&(x, _), &n) in &counts {
        let e = best.entry(x).or_default();
        *e = (*e).max(n);
    }
    best.values().sum::<usize>() as f64 / a.len() as f64
}

fn check_layout(ix: &IndexContents, frames: usize, joints: usize) {
    let c = ix.centres.len();
    assert!(c >= 1);
    assert_eq!(ix.offsets.len(), c + 1);
    assert_eq!(ix.offsets[0], 0);
    assert_eq!(*ix.offsets.last().unwrap() as usize, frames);
    assert_eq!(ix.members.len(), frames);
    let words = code_words(ix.code_bits);
    assert_eq!(ix.codes.len(), frames * words);
    let mut seen = vec![false; frames];
    for k in 0..c {
        let m = &ix.members[ix.offsets[k] as usize..ix.offsets[k + 1] as usize];
        assert!(!m.is_empty(), "empty cluster {k}");
        assert!(m.windows(2).all(|w| w[0] < w[1]), "members not ascending");
        assert!(m.contains(&ix.centres[k]), "centre not in its cluster");
        for &f in m {
            assert!(!std::mem::replace(&mut seen[f as usize], true));
        }
    }
    assert!(seen.iter().all(|&s| s), "not a partition");
    let dims = 3 * joints;
    let bits = ix.code_bits as usize;
    assert_eq!(ix.mean.len(), c * dims);
    assert_eq!(ix.proj.len(), c * bits * dims);
    assert!(ix.mean.iter().chain(&ix.proj).all(|x| x.is_finite()));
    let mask = mograph_runtime::blob::code_mask(ix.code_bits);
    for c in ix.codes.chunks(words) {
        assert!(c.iter().zip(&mask).all(|(x, m)| x & !m == 0));
    }
}

#[test]
fn recovers_groups_at_any_heading() {
    let (pos, truth) = grouped(5, 120, 0.08, 1);
    let ix = build_index(&pos, J, &opts(5, 16)).unwrap();
    check_layout(&ix, truth.len(), J);
    let got = labels_of(&ix, truth.len());
    assert!(
        purity(&got, &truth) > 0.9,
        "purity {}",
        purity(&got, &truth)
    );

    // Same poses, every frame moved to a different random heading and floor position.
    let mut rng = Xoshiro256Plus::seed_from_u64(99);
    let moved: Vec<[f32; 3]> = pos
        .chunks(J)
        .flat_map(|p| {
            let t = FloorTransform {
                yaw: Yaw::from_angle(rng.gen_range(-3.0..3.0)),
                shift: [rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0)],
            };
            p.iter().map(move |q| t.apply(*q)).collect::<Vec<_>>()
        })
        .collect();
    let ix2 = build_index(&moved, J, &opts(5, 16)).unwrap();
    let got2 = labels_of(&ix2, truth.len());
    assert!(purity(&got2, &got) > 0.99 && purity(&got, &got2) > 0.99);
}

#[test]
fn lobpcg_path_recovers_groups() {
    // 1500 samples: above the dense limit, so the sparse LOBPCG solver runs.
    let (pos, truth) = grouped(6, 250, 0.08, 2);
    let ix = build_index(&pos, J, &opts(6, 24)).unwrap();
    check_layout(&ix, truth.len(), J);
    let got = labels_of(&ix, truth.len());
    assert!(
        purity(&got, &truth) > 0.9,
        "purity {}",
        purity(&got, &truth)
    );
}

#[test]
fn sample_smaller_than_frames_still_assigns_every_frame() {
    let (pos, truth) = grouped(4, 100, 0.08, 3);
    let o = IndexOptions {
        sample: 60,
        ..opts(4, 20)
    };
    let ix = build_index(&pos, J, &o).unwrap();
    check_layout(&ix, truth.len(), J);
    let got = labels_of(&ix, truth.len());
    assert!(
        purity(&got, &truth) > 0.9,
        "purity {}",
        purity(&got, &truth)
    );
}

#[test]
fn every_frame_is_nearest_to_its_own_centre() {
    let (pos, truth) = grouped(3, 60, 0.1, 4);
    let ix = build_index(&pos, J, &opts(3, 8)).unwrap();
    for (k, &c) in ix.centres.iter().enumerate() {
        // every frame of cluster k is at least as close to its centre as to any other
        let m = &ix.members[ix.offsets[k] as usize..ix.offsets[k + 1] as usize];
        for &f in m {
            let p = pose(&pos, J, f as usize);
            let own = pose_distance(p, pose(&pos, J, c as usize));
            for &o in &ix.centres {
                assert!(own <= pose_distance(p, pose(&pos, J, o as usize)) + 1e-6);
            }
        }
    }
    assert_eq!(ix.centres.len(), 3);
    let _ = truth;
}

#[test]
fn codes_are_deterministic_and_follow_the_sign_convention() {
    let (pos, truth) = grouped(3, 80, 0.2, 5);
    let a = build_index(&pos, J, &opts(3, 48)).unwrap();
    let b = build_index(&pos, J, &opts(3, 48)).unwrap();
    assert_eq!(a.codes, b.codes);
    assert_eq!(a.proj, b.proj);
    assert_eq!(a.members, b.members);
    check_layout(&a, truth.len(), J);

    let dims = 3 * J;
    let bits = 48;
    for k in 0..a.centres.len() {
        let centre = pose(&pos, J, a.centres[k] as usize);
        let mean = &a.mean[k * dims..(k + 1) * dims];
        let proj = &a.proj[k * bits * dims..(k + 1) * bits * dims];
        for i in a.offsets[k] as usize..a.offsets[k + 1] as usize {
            let t = align(pose(&pos, J, a.members[i] as usize), centre);
            let v: Vec<f32> = pose(&pos, J, a.members[i] as usize)
                .iter()
                .flat_map(|p| t.apply(*p))
                .collect();
            let mut code = 0u64;
            for bit in 0..bits {
                let s: f32 = (0..dims)
                    .map(|d| proj[bit * dims + d] * (v[d] - mean[d]))
                    .sum();
                if s > 0.0 {
                    code |= 1 << bit;
                }
            }
            assert_eq!(code, a.codes[i]);
            assert_eq!([code, 0], encode(proj, mean, bits, &v));
        }
    }
}

#[test]
fn hamming_ranking_finds_the_true_neighbour() {
    let (pos, _) = grouped(4, 400, 0.35, 6);
    let bits = 32;
    let ix = build_index(&pos, J, &opts(4, bits)).unwrap();
    let dims = 3 * J;
    let mut rng = Xoshiro256Plus::seed_from_u64(60);
    let (queries, mut hits) = (200, 0);
    for _ in 0..queries {
        // a database pose with fresh limb noise, at a new heading and place
        let f = rng.gen_range(0..pos.len() / J);
        let mut q: Vec<[f32; 3]> = pose(&pos, J, f)
            .iter()
            .map(|p| p.map(|x| x + rng.gen_range(-0.03..0.03)))
            .collect();
        let t = FloorTransform {
            yaw: Yaw::from_angle(rng.gen_range(-3.0..3.0)),
            shift: [rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0)],
        };
        q.iter_mut().for_each(|p| *p = t.apply(*p));

        let k = (0..ix.centres.len())
            .min_by(|&a, &b| {
                let da = pose_distance(&q, pose(&pos, J, ix.centres[a] as usize));
                let db = pose_distance(&q, pose(&pos, J, ix.centres[b] as usize));
                da.total_cmp(&db)
            })
            .unwrap();
        let v = aligned_vector(&q, pose(&pos, J, ix.centres[k] as usize));
        let code = encode(
            &ix.proj[k * bits * dims..(k + 1) * bits * dims],
            &ix.mean[k * dims..(k + 1) * dims],
            bits,
            &v,
        );
        // Leave-one-out: the source frame itself is not a candidate, so the true
        // neighbour is a different frame and the ranking has to earn it.
        let candidates: Vec<usize> = (ix.offsets[k] as usize..ix.offsets[k + 1] as usize)
            .filter(|&i| ix.members[i] as usize != f)
            .collect();
        let truth = *candidates
            .iter()
            .min_by(|&&a, &&b| {
                let da = aligned_sq_sum(&q, pose(&pos, J, ix.members[a] as usize));
                let db = aligned_sq_sum(&q, pose(&pos, J, ix.members[b] as usize));
                da.total_cmp(&db)
            })
            .unwrap();
        let h = (ix.codes[truth] ^ code[0]).count_ones();
        let better = candidates
            .iter()
            .filter(|&&i| (ix.codes[i] ^ code[0]).count_ones() < h)
            .count();
        if better < candidates.len() / 10 {
            hits += 1;
        }
    }
    let rate = hits as f64 / queries as f64;
    eprintln!("true neighbour in top 10% by Hamming: {rate:.3}");
    // Measured 0.985 (200 leave-one-out queries, 32 bits, ~400 members per cluster); a
    // random ranking would give ~0.10.
    assert!(rate > 0.9, "rate {rate}");
}

#[test]
fn kernel_width_is_the_median_positive_knn_distance() {
    let lists = vec![
        vec![(1, 0.0), (2, 0.3)],
        vec![(0, 0.0), (2, 0.1)],
        vec![(0, 0.2)],
    ];
    assert_eq!(spectral::kernel_width(&lists), 0.2);
    assert_eq!(
        spectral::kernel_width(&[vec![(1, 0.0)], vec![(0, 0.0)]]),
        1.0
    );
}

#[test]
fn itq_loss_decreases() {
    let mut rng = Xoshiro256Plus::seed_from_u64(8);
    // correlated data: 300 x 12 with decaying scales
    let v = ndarray::Array2::from_shape_fn((300, 12), |(_, j)| {
        rng.gen_range(-1.0..1.0) * (1.0 + 3.0 / (1.0 + j as f64))
    });
    let v = &v - &v.mean_axis(ndarray::Axis(0)).unwrap();
    let (r, losses) = itq::itq_rotation(v.view(), 50, &mut rng).unwrap();
    assert_eq!(losses.len(), 50);
    for w in losses.windows(2) {
        assert!(w[1] <= w[0] + 1e-6 * w[0].abs(), "{w:?}");
    }
    assert!(losses[49] < losses[0]);
    let rtr = r.t().dot(&r);
    assert!((rtr - ndarray::Array2::<f64>::eye(12))
        .iter()
        .all(|x| x.abs() < 1e-9));
}

#[test]
fn odd_inputs() {
    assert!(build_index(&[], J, &opts(4, 8)).is_err());
    assert!(build_index(&[[0.0; 3]; 5], 0, &opts(4, 8)).is_err());
    assert!(build_index(&[[0.0; 3]; 5], 2, &opts(4, 8)).is_err());
    let (pos, _) = grouped(2, 3, 0.1, 9);
    assert!(build_index(&pos, J, &opts(4, 0)).is_err());
    assert!(build_index(&pos, J, &opts(4, 129)).is_err());
    let mut bad = pos.clone();
    bad[3][1] = f32::NAN;
    assert!(build_index(&bad, J, &opts(4, 8)).is_err());

    // fewer frames than clusters; 64-bit codes (one word), 65 and 128 (two words)
    for bits in [64, 65, 128] {
        let ix = build_index(&pos, J, &opts(80, bits)).unwrap();
        check_layout(&ix, 6, J);
        assert!(ix.centres.len() <= 6);
    }

    // a single frame
    let one = build_index(&pos[..J], J, &opts(80, 48)).unwrap();
    check_layout(&one, 1, J);

    // all frames the same pose (after alignment), plus exact duplicates
    let mut rng = Xoshiro256Plus::seed_from_u64(10);
    let base = figure(&[0.1; 11]);
    let mut dup = Vec::new();
    for i in 0..200 {
        if i % 2 == 0 {
            dup.extend_from_slice(&base);
        } else {
            dup.extend_from_slice(&place(&base, &mut rng));
        }
    }
    let ix = build_index(&dup, J, &opts(10, 48)).unwrap();
    check_layout(&ix, 200, J);
}

/// Synthetic database of the target size: 131k frames of a walking-like figure with
/// sin/cos limbs at random headings. Run with
/// `cargo test --release -p mograph index::tests::timing_131k -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_131k() {
    let frames = 131_000;
    let mut rng = Xoshiro256Plus::seed_from_u64(11);
    let mut pos = Vec::with_capacity(frames * J);
    let mut phase = [0.0f32; 11];
    let mut speed = [0.05f32; 11];
    for f in 0..frames {
        if f % 500 == 0 {
            // new "take": new limb frequencies and amplitudes
            speed = std::array::from_fn(|_| rng.gen_range(0.01..0.12));
        }
        for (p, s) in phase.iter_mut().zip(&speed) {
            *p += s;
        }
        let a: [f32; 11] = std::array::from_fn(|i| {
            let amp = 0.3 + 0.1 * (i % 4) as f32;
            amp * phase[i].sin() + 0.2 * (0.5 * phase[(i + 3) % 11]).cos()
        });
        pos.extend_from_slice(&place(&figure(&a), &mut rng));
    }
    let t = std::time::Instant::now();
    let ix = build_index(&pos, J, &IndexOptions::default()).unwrap();
    let secs = t.elapsed().as_secs_f64();
    check_layout(&ix, frames, J);
    eprintln!(
        "131k frames, {} clusters, {} bits: {secs:.1} s",
        ix.centres.len(),
        ix.code_bits
    );
}
