//! Evaluation metrics on plain frame-major data.
//!
//! A *flat* motion is `frames * dims` numbers, frame-major (one frame = one flattened pose).
//! A *joint* motion is `frames * joints` points `[x, y, z]`, frame-major, metres, Y up.

/// L2 distance between two equal-length vectors.
pub fn l2(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((x - y) as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Root-relative poses with the root dropped (the DLow protocol): per frame, joints
/// `1..joints` minus joint 0, flattened to `frames * 3 (joints - 1)` numbers.
pub fn root_relative(frames: &[[f32; 3]], joints: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(frames.len() / joints.max(1) * 3 * joints.saturating_sub(1));
    for f in frames.chunks_exact(joints) {
        let r = f[0];
        for p in &f[1..] {
            out.extend_from_slice(&[p[0] - r[0], p[1] - r[1], p[2] - r[2]]);
        }
    }
    out
}

/// Average pairwise distance: mean over sample pairs of the L2 distance between the whole
/// flattened motions (0 with fewer than two samples).
pub fn apd(samples: &[&[f32]]) -> f64 {
    let (mut sum, mut pairs) = (0.0, 0usize);
    for a in 0..samples.len() {
        for b in a + 1..samples.len() {
            sum += l2(samples[a], samples[b]);
            pairs += 1;
        }
    }
    if pairs == 0 {
        0.0
    } else {
        sum / pairs as f64
    }
}

/// Mean over frames of the per-frame L2 distance (flat motions of `dims` per frame).
pub fn mean_frame_distance(a: &[f32], b: &[f32], dims: usize) -> f64 {
    let n = (a.len().min(b.len()) / dims.max(1)).max(1);
    a.chunks_exact(dims)
        .zip(b.chunks_exact(dims))
        .map(|(x, y)| l2(x, y))
        .sum::<f64>()
        / n as f64
}

/// Per-frame L2 distance at the last frame.
pub fn last_frame_distance(a: &[f32], b: &[f32], dims: usize) -> f64 {
    let n = a.len().min(b.len()) / dims.max(1);
    if n == 0 {
        return 0.0;
    }
    let r = (n - 1) * dims..n * dims;
    l2(&a[r.clone()], &b[r])
}

/// Average displacement error: min over samples of [`mean_frame_distance`] to `truth`.
pub fn ade(samples: &[&[f32]], truth: &[f32], dims: usize) -> f64 {
    samples
        .iter()
        .map(|s| mean_frame_distance(s, truth, dims))
        .fold(f64::INFINITY, f64::min)
}

/// Final displacement error: min over samples of [`last_frame_distance`] to `truth`.
pub fn fde(samples: &[&[f32]], truth: &[f32], dims: usize) -> f64 {
    samples
        .iter()
        .map(|s| last_frame_distance(s, truth, dims))
        .fold(f64::INFINITY, f64::min)
}

/// Multi-modal ADE and FDE: the mean over the group's futures of [`ade`] and [`fde`].
pub fn multimodal(samples: &[&[f32]], group: &[&[f32]], dims: usize) -> (f64, f64) {
    if group.is_empty() {
        return (0.0, 0.0);
    }
    let (mut a, mut f) = (0.0, 0.0);
    for t in group {
        a += ade(samples, t, dims);
        f += fde(samples, t, dims);
    }
    (a / group.len() as f64, f / group.len() as f64)
}

/// Per-dimension mean and standard deviation over the frames of flat motions (`dims` per
/// frame); a standard deviation below 1e-6 is raised to 1 (LaFAN1 does the same for zeros).
pub fn frame_stats(frames: &[f32], dims: usize) -> (Vec<f32>, Vec<f32>) {
    let n = frames.len() / dims.max(1);
    let mut mean = vec![0.0f64; dims];
    let mut sq = vec![0.0f64; dims];
    for f in frames.chunks_exact(dims) {
        for d in 0..dims {
            mean[d] += f[d] as f64;
            sq[d] += (f[d] as f64).powi(2);
        }
    }
    let n = n.max(1) as f64;
    let mut std = vec![0.0f32; dims];
    let mut m32 = vec![0.0f32; dims];
    for d in 0..dims {
        let m = mean[d] / n;
        let v = (sq[d] / n - m * m).max(0.0).sqrt();
        m32[d] = m as f32;
        std[d] = if v < 1e-6 { 1.0 } else { v as f32 };
    }
    (m32, std)
}

/// L2P (LaFAN1): mean over frames of the L2 distance between the normalized flat poses,
/// each dimension normalized as `(x - mean) / std` (the mean cancels in the difference).
pub fn l2p(pred: &[f32], truth: &[f32], std: &[f32]) -> f64 {
    let dims = std.len();
    let n = (pred.len().min(truth.len()) / dims.max(1)).max(1);
    pred.chunks_exact(dims)
        .zip(truth.chunks_exact(dims))
        .map(|(p, t)| {
            (0..dims)
                .map(|d| (((p[d] - t[d]) / std[d]) as f64).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum::<f64>()
        / n as f64
}

/// Normalized power spectrum similarity (Gopalakrishnan et al. 2019, as in the LaFAN1
/// benchmark code): per dimension, the power spectrum over time (DFT along frames) normalized
/// to sum 1 is turned into a cumulative distribution; the L1 distance between the predicted
/// and true cumulative spectra is averaged over dimensions, weighted by the true total power.
/// `pred` and `truth`: `frames * dims` flat motions. 0 for identical inputs.
pub fn npss(pred: &[f32], truth: &[f32], dims: usize) -> f64 {
    let t = pred.len().min(truth.len()) / dims.max(1);
    if t == 0 {
        return 0.0;
    }
    let power = |x: &[f32], d: usize| -> Vec<f64> {
        (0..t)
            .map(|k| {
                let (mut re, mut im) = (0.0f64, 0.0f64);
                for n in 0..t {
                    let a = -2.0 * std::f64::consts::PI * (k * n) as f64 / t as f64;
                    let v = x[n * dims + d] as f64;
                    re += v * a.cos();
                    im += v * a.sin();
                }
                re * re + im * im
            })
            .collect()
    };
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for d in 0..dims {
        let (pp, tp) = (power(pred, d), power(truth, d));
        let (ps, ts): (f64, f64) = (pp.iter().sum(), tp.iter().sum());
        if ts <= 0.0 {
            continue;
        }
        let (mut cp, mut ct, mut emd) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..t {
            cp += if ps > 0.0 { pp[k] / ps } else { 0.0 };
            ct += tp[k] / ts;
            emd += (cp - ct).abs();
        }
        num += emd * ts;
        den += ts;
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Foot skating: mean over frames and feet of the horizontal foot speed (m/s) counted only
/// while the foot is below `height` metres above `floor[i]` (its rest height), else 0.
/// A step counts when the foot is low at both of its frames.
pub fn foot_skating(
    frames: &[[f32; 3]],
    joints: usize,
    feet: &[usize],
    floor: &[f32],
    height: f32,
    fps: f32,
) -> f64 {
    let n = frames.len() / joints.max(1);
    if n < 2 || feet.is_empty() {
        return 0.0;
    }
    let mut sum = 0.0f64;
    for t in 1..n {
        for (i, &f) in feet.iter().enumerate() {
            let (a, b) = (frames[(t - 1) * joints + f], frames[t * joints + f]);
            if a[1].max(b[1]) - floor[i] < height {
                let v = ((b[0] - a[0]) as f64).hypot((b[2] - a[2]) as f64) * fps as f64;
                sum += v;
            }
        }
    }
    sum / ((n - 1) * feet.len()) as f64
}

/// Canonical legs as (hip, knee, ankle): right, then left.
pub const CANONICAL_LEGS: [(usize, usize, usize); 2] = [(1, 2, 3), (4, 5, 6)];

/// Appends the speed (rad/s) of every leg's knee angle (between thigh and shin; `legs` as
/// (hip, knee, ankle) joints) from each frame to the next. The foot lock's cost: a lock
/// that meets its target by snapping a knee shows here, not in the foot skating.
pub fn knee_speeds(
    frames: &[[f32; 3]],
    joints: usize,
    legs: &[(usize, usize, usize)],
    fps: f32,
    into: &mut Vec<f32>,
) {
    let angle = |p: &[[f32; 3]], (h, k, a): (usize, usize, usize)| {
        let u = [p[h][0] - p[k][0], p[h][1] - p[k][1], p[h][2] - p[k][2]];
        let v = [p[a][0] - p[k][0], p[a][1] - p[k][1], p[a][2] - p[k][2]];
        let dot = |x: [f32; 3], y: [f32; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let n = (dot(u, u) * dot(v, v)).sqrt();
        (dot(u, v) / n.max(1e-12)).clamp(-1.0, 1.0).acos()
    };
    let poses: Vec<&[[f32; 3]]> = frames.chunks_exact(joints.max(1)).collect();
    for &leg in legs {
        for w in poses.windows(2) {
            into.push((angle(w[1], leg) - angle(w[0], leg)).abs() * fps);
        }
    }
}

/// The `q` quantile (0..=1, nearest rank below) of `v`, sorted in place; NaN when empty.
pub fn quantile(v: &mut [f32], q: f64) -> f32 {
    v.sort_by(|a, b| a.total_cmp(b));
    let i = (v.len().saturating_sub(1) as f64 * q.clamp(0.0, 1.0)) as usize;
    v.get(i).copied().unwrap_or(f32::NAN)
}

/// Mean jerk magnitude (m/s^3): the third finite difference of every joint, times fps^3,
/// averaged over joints and frames (0 with fewer than 4 frames).
pub fn mean_jerk(frames: &[[f32; 3]], joints: usize, fps: f32) -> f64 {
    let n = frames.len() / joints.max(1);
    if n < 4 {
        return 0.0;
    }
    let f3 = (fps as f64).powi(3);
    let mut sum = 0.0f64;
    for t in 3..n {
        for j in 0..joints {
            let p = |k: usize| frames[(t - k) * joints + j];
            let (a, b, c, d) = (p(0), p(1), p(2), p(3));
            let v: f64 = (0..3)
                .map(|i| {
                    (a[i] as f64 - 3.0 * b[i] as f64 + 3.0 * c[i] as f64 - d[i] as f64).powi(2)
                })
                .sum::<f64>()
                .sqrt();
            sum += v * f3;
        }
    }
    sum / ((n - 3) * joints) as f64
}

/// Mean per-joint acceleration magnitude (m/s^2) at frame `t` (second difference around it);
/// `None` at the ends.
pub fn acceleration_at(frames: &[[f32; 3]], joints: usize, t: usize, fps: f32) -> Option<f64> {
    let n = frames.len() / joints.max(1);
    if t == 0 || t + 1 >= n {
        return None;
    }
    let f2 = (fps as f64).powi(2);
    let mut sum = 0.0;
    for j in 0..joints {
        let p = |k: usize| frames[k * joints + j];
        let (a, b, c) = (p(t - 1), p(t), p(t + 1));
        sum += (0..3)
            .map(|i| (a[i] as f64 - 2.0 * b[i] as f64 + c[i] as f64).powi(2))
            .sum::<f64>()
            .sqrt()
            * f2;
    }
    Some(sum / joints as f64)
}

/// Mean per-joint distance (metres) between two poses.
pub fn mpjpe(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    a.iter().zip(b).map(|(p, q)| l2(p, q)).sum::<f64>() / n as f64
}

/// RMS over the joints of the horizontal distance between two poses as they stand (no
/// alignment): how far from the asked end pose a motion really ends (the completion
/// table's `end offset`).
pub fn floor_offset(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            let (dx, dz) = ((p[0] - q[0]) as f64, (p[2] - q[2]) as f64);
            dx * dx + dz * dz
        })
        .sum();
    (sum / a.len().max(1) as f64).sqrt()
}

/// Average precision of one ranked list: `relevant[i]` says whether rank `i` is a positive;
/// `positives` is how many positives exist (the denominator is `min(positives, len)`, so a
/// list that ranks every positive it can first scores 1). 0 when there are none.
pub fn average_precision(relevant: &[bool], positives: usize) -> f64 {
    let denom = positives.min(relevant.len());
    if denom == 0 {
        return 0.0;
    }
    let (mut hits, mut sum) = (0usize, 0.0);
    for (i, &r) in relevant.iter().enumerate() {
        if r {
            hits += 1;
            sum += hits as f64 / (i + 1) as f64;
        }
    }
    sum / denom as f64
}

/// Precision at `k`: positives among the first `k` ranks, divided by `k`.
pub fn precision_at(relevant: &[bool], k: usize) -> f64 {
    if k == 0 {
        return 0.0;
    }
    relevant.iter().take(k).filter(|r| **r).count() as f64 / k as f64
}

/// Linear resampling in time of a joint motion to `frames` frames (first and last kept).
pub fn resample(motion: &[[f32; 3]], joints: usize, frames: usize) -> Vec<[f32; 3]> {
    let n = motion.len() / joints.max(1);
    let mut out = Vec::with_capacity(frames * joints);
    for t in 0..frames {
        let x = if frames <= 1 || n <= 1 {
            0.0
        } else {
            t as f64 * (n - 1) as f64 / (frames - 1) as f64
        };
        let i = (x.floor() as usize).min(n.saturating_sub(1));
        let k = (i + 1).min(n - 1);
        let w = (x - i as f64) as f32;
        for j in 0..joints {
            let (a, b) = (motion[i * joints + j], motion[k * joints + j]);
            out.push([
                a[0] + (b[0] - a[0]) * w,
                a[1] + (b[1] - a[1]) * w,
                a[2] + (b[2] - a[2]) * w,
            ]);
        }
    }
    out
}

/// Linear interpolation from pose `a` to pose `b` over `frames` frames (both ends included).
pub fn lerp_motion(a: &[[f32; 3]], b: &[[f32; 3]], frames: usize) -> Vec<[f32; 3]> {
    let mut two = a.to_vec();
    two.extend_from_slice(b);
    resample(&two, a.len(), frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn floor_offset_ignores_height_and_takes_the_rms() {
        // Joint 0 is 3 m off along x and 1 m higher; joint 1 is 4 m off along z.
        let a = [[3.0, 1.0, 0.0], [0.0, 0.0, 4.0]];
        let b = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(close(floor_offset(&a, &b), (12.5f64).sqrt()));
        assert!(close(floor_offset(&b, &b), 0.0));
    }

    #[test]
    fn apd_of_known_samples() {
        // Three 1-frame, 2-d samples: (0,0), (3,4), (6,8): pair distances 5, 10, 5.
        let s: [&[f32]; 3] = [&[0.0, 0.0], &[3.0, 4.0], &[6.0, 8.0]];
        assert!(close(apd(&s), 20.0 / 3.0));
        assert!(close(apd(&s[..1]), 0.0));
    }

    #[test]
    fn ade_and_fde_take_the_best_sample() {
        // 2 frames of 1 dim. Truth 0, 0. Sample A: 1, 1 (ADE 1, FDE 1); B: 0, 3 (ADE 1.5, FDE 3);
        // C: 2, 0 (ADE 1, FDE 0). min ADE = 1, min FDE = 0 (from different samples).
        let truth = [0.0, 0.0];
        let s: [&[f32]; 3] = [&[1.0, 1.0], &[0.0, 3.0], &[2.0, 0.0]];
        assert!(close(ade(&s, &truth, 1), 1.0));
        assert!(close(fde(&s, &truth, 1), 0.0));
        // Per-frame distance is the norm of the whole frame, not a per-coordinate mean.
        let s2: [&[f32]; 1] = [&[3.0, 4.0]];
        assert!(close(ade(&s2, &[0.0, 0.0], 2), 5.0));
    }

    #[test]
    fn multimodal_averages_over_the_group() {
        let s: [&[f32]; 1] = [&[1.0]];
        let g: [&[f32]; 2] = [&[1.0], &[4.0]];
        let (a, f) = multimodal(&s, &g, 1);
        assert!(close(a, 1.5) && close(f, 1.5));
    }

    #[test]
    fn root_relative_drops_the_root() {
        let frames = [[1.0, 2.0, 3.0], [2.0, 2.0, 5.0]];
        assert_eq!(root_relative(&frames, 2), vec![1.0, 0.0, 2.0]);
    }

    #[test]
    fn l2p_normalizes_by_std() {
        let (mean, std) = frame_stats(&[0.0, 0.0, 2.0, 10.0], 2);
        assert_eq!(mean, vec![1.0, 5.0]);
        assert_eq!(std, vec![1.0, 5.0]);
        // Errors (1, 5) normalize to (1, 1): norm sqrt 2.
        assert!(close(l2p(&[1.0, 5.0], &[0.0, 0.0], &std), 2f64.sqrt()));
        // Constant dimension: std raised to 1.
        let (_, s) = frame_stats(&[3.0, 3.0], 1);
        assert_eq!(s, vec![1.0]);
    }

    #[test]
    fn npss_is_zero_for_equal_and_positive_for_different_spectra() {
        let slow: Vec<f32> = (0..16).map(|t| (t as f32 * 0.4).sin() + 2.0).collect();
        let fast: Vec<f32> = (0..16).map(|t| (t as f32 * 2.5).sin() + 2.0).collect();
        assert!(npss(&slow, &slow, 1) < 1e-9);
        assert!(npss(&fast, &slow, 1) > 0.05);
        // Scaling a motion does not change its normalized spectrum.
        let scaled: Vec<f32> = slow.iter().map(|v| v * 3.0).collect();
        assert!(npss(&scaled, &slow, 1) < 1e-6);
        // Hand case, 2 frames: truth (1, 1): power [4, 0] -> cdf [1, 1]; pred (1, -1):
        // power [0, 4] -> cdf [0, 1]; EMD = 1.
        assert!(close(npss(&[1.0, -1.0], &[1.0, 1.0], 1), 1.0));
    }

    #[test]
    fn knee_speed_is_the_knee_angle_change_per_second() {
        // Hip above the knee; the ankle swings from straight below (angle pi) to straight
        // ahead (pi / 2) in one frame at 10 fps: pi / 2 * 10 rad/s; then it stays.
        let leg = |ankle: [f32; 3]| [[0.0, 1.0, 0.0], [0.0, 0.5, 0.0], ankle];
        let frames: Vec<[f32; 3]> = [
            leg([0.0, 0.0, 0.0]),
            leg([0.0, 0.5, 0.5]),
            leg([0.0, 0.5, 0.5]),
        ]
        .concat();
        let mut v = Vec::new();
        knee_speeds(&frames, 3, &[(0, 1, 2)], 10.0, &mut v);
        assert_eq!(v.len(), 2);
        let quarter_turn = std::f32::consts::FRAC_PI_2 * 10.0;
        assert!((v[0] - quarter_turn).abs() < 1e-4, "{v:?}");
        assert!(v[1].abs() < 1e-4, "{v:?}");
        assert_eq!(quantile(&mut v, 1.0), v[1].max(v[0]));
        let mut five = [5.0, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(quantile(&mut five, 0.5), 3.0);
        assert_eq!(quantile(&mut five, 0.0), 1.0);
        assert!(quantile(&mut [], 0.5).is_nan());
    }

    #[test]
    fn foot_skating_counts_only_low_feet() {
        // One joint, moving 0.1 m per frame in x at 10 fps = 1 m/s; low for the first step only.
        let frames = [[0.0, 0.0, 0.0], [0.1, 0.01, 0.0], [0.2, 0.5, 0.0]];
        let v = foot_skating(&frames, 1, &[0], &[0.0], 0.025, 10.0);
        assert!(close(v, 0.5), "{v}");
        // A foot that stays put skates 0.
        let still = [[0.0, 0.0, 0.0]; 3];
        assert!(close(
            foot_skating(&still, 1, &[0], &[0.0], 0.025, 10.0),
            0.0
        ));
    }

    #[test]
    fn jerk_of_known_curves() {
        // x = t^3 (frame units) at 1 fps: third difference 6 everywhere.
        let cubic: Vec<[f32; 3]> = (0..6).map(|t| [(t * t * t) as f32, 0.0, 0.0]).collect();
        assert!(close(mean_jerk(&cubic, 1, 1.0), 6.0));
        // Straight line: no jerk; at 2 fps the cubic's jerk is 6 * 8.
        let line: Vec<[f32; 3]> = (0..6).map(|t| [t as f32, 0.0, 0.0]).collect();
        assert!(close(mean_jerk(&line, 1, 1.0), 0.0));
        assert!(close(mean_jerk(&cubic, 1, 2.0), 48.0));
        let q: Vec<[f32; 3]> = (0..3).map(|t| [(t * t) as f32, 0.0, 0.0]).collect();
        assert!(close(acceleration_at(&q, 1, 1, 1.0).unwrap_or(0.0), 2.0));
        assert!(acceleration_at(&q, 1, 0, 1.0).is_none());
    }

    #[test]
    fn average_precision_of_known_rankings() {
        // Positives at ranks 1 and 3 of 2 total: (1/1 + 2/3) / 2.
        assert!(close(
            average_precision(&[true, false, true], 2),
            (1.0 + 2.0 / 3.0) / 2.0
        ));
        // A positive missed by the list counts (3 positives, list finds 2).
        assert!(close(
            average_precision(&[true, true, false, false], 3),
            2.0 / 3.0
        ));
        assert!(close(average_precision(&[true, true], 5), 1.0));
        assert!(close(average_precision(&[false], 0), 0.0));
        assert!(close(
            precision_at(&[true, false, true, false, false], 5),
            0.4
        ));
    }

    #[test]
    fn resample_and_lerp() {
        let m = lerp_motion(&[[0.0, 0.0, 0.0]], &[[4.0, 0.0, -2.0]], 5);
        assert_eq!(m.len(), 5);
        assert_eq!(m[1], [1.0, 0.0, -0.5]);
        assert_eq!(m[4], [4.0, 0.0, -2.0]);
        let r = resample(&m, 1, 3);
        assert_eq!(r, vec![[0.0, 0.0, 0.0], [2.0, 0.0, -1.0], [4.0, 0.0, -2.0]]);
    }
}
