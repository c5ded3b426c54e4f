//! The node distance `d(u, v) = alpha * d_pose / D_pose + (1 - alpha) * d_mot / D_mot`.
//!
//! - `d_pose`: [`pose_distance`], RMS joint distance in metres after the floor-plane
//!   Procrustes alignment (yaw about Y plus a floor translation) of the two node poses.
//! - `d_mot`: [`motion_distance`] (`1 - cos`) of the `motion_window - 1` frame-to-frame
//!   differences of the window ending at each node, the first turned by the pose yaw.
//! - `D_pose`, `D_mot`: the 95th percentile of `d_pose` and `d_mot` over a deterministic
//!   random sample of linkable node pairs (not over candidate pairs: those depend on `d`).
//!
//! Every pair is evaluated in the order (min, max) of node index, so `d` is bit-exactly
//! symmetric; the runtime's functions agree with the other order only up to rounding.
//! Node poses are stored shifted so their floor centroid is 0: `d_pose` does not change,
//! but coordinates stay small (a take may end 50 m from the origin), which keeps rounding
//! tiny and lets [`NodeMetric::pose_bound`] bound it safely.

use mograph_runtime::pose::{align, motion_distance, pose_distance};

use super::nodes::Nodes;
use super::Database;

/// Pairs sampled for the normalisers; the 95th percentile of 20k draws is stable to ~1%.
const NORM_SAMPLE: usize = 20_000;
/// Percentile of the sampled distances used as D_pose and D_mot.
const NORM_PERCENTILE: f64 = 0.95;
const NORM_SEED: u64 = 0x6d6f_6772_6170_6821; // "mograph!"
/// Width of the feature vectors' independent partial sums (one AVX register of f32).
const FEATURE_LANES: usize = 8;
/// Rounding slack of [`NodeMetric::pose_bound`], relative to the squared feature norms.
const BOUND_SLACK: f32 = 1e-4;

/// Node poses and motion windows, and the weights that turn raw distances into `d`.
pub struct NodeMetric {
    joints: usize,
    /// `joints` floor-centred positions per node.
    poses: Vec<[f32; 3]>,
    /// Per node, per joint `(height, horizontal distance to the floor centroid)`, zero
    /// padded to [`FEATURE_LANES`]: invariant under yaw and floor shift.
    features: Vec<[f32; FEATURE_LANES]>,
    feature_chunks: usize,
    /// Per node, slack for rounding in the bound (proportional to the squared feature norm).
    slack: Vec<f32>,
    /// `window * joints` positions per node, oldest frame first.
    windows: Vec<[f32; 3]>,
    window: usize,
    alpha: f32,
    pose_weight: f32,
    motion_weight: f32,
}

impl NodeMetric {
    /// Gather each node's motion window (clamped at its sequence start by repeating the
    /// first frame). The normalisers start at 1; set them with [`NodeMetric::with_norms`].
    pub fn new(db: &Database, nodes: &Nodes, window: usize, alpha: f32) -> Self {
        let j = db.joints;
        let feature_chunks = (2 * j).div_ceil(FEATURE_LANES);
        let mut poses = Vec::with_capacity(nodes.len() * j);
        let mut features = Vec::with_capacity(nodes.len() * feature_chunks);
        let mut feature = Vec::with_capacity(feature_chunks * FEATURE_LANES);
        let mut slack = Vec::with_capacity(nodes.len());
        for &f in &nodes.frame {
            let pose = &db.positions[f as usize * j..(f as usize + 1) * j];
            // centroid in f64: the centred pose is then exact to f32 rounding
            let (sx, sz) = pose.iter().fold((0.0f64, 0.0f64), |(x, z), p| {
                (x + p[0] as f64, z + p[2] as f64)
            });
            let (cx, cz) = (sx / j as f64, sz / j as f64);
            feature.clear();
            for p in pose {
                let q = [(p[0] as f64 - cx) as f32, p[1], (p[2] as f64 - cz) as f32];
                poses.push(q);
                feature.push(q[1]);
                feature.push((q[0] * q[0] + q[2] * q[2]).sqrt());
            }
            feature.resize(feature_chunks * FEATURE_LANES, 0.0);
            features.extend(feature.chunks_exact(FEATURE_LANES).map(|c| {
                let mut lane = [0.0f32; FEATURE_LANES];
                lane.copy_from_slice(c);
                lane
            }));
            let norm: f32 = feature.iter().map(|x| x * x).sum();
            slack.push(BOUND_SLACK * norm);
        }
        let mut windows = Vec::with_capacity(nodes.len() * window * j);
        for (&f, &s) in nodes.frame.iter().zip(&nodes.seq_start) {
            let (f, s) = (f as usize, s as usize);
            for i in 0..window {
                let g = (f + i + 1).saturating_sub(window).max(s);
                windows.extend_from_slice(&db.positions[g * j..(g + 1) * j]);
            }
        }
        NodeMetric {
            joints: j,
            poses,
            features,
            feature_chunks,
            slack,
            windows,
            window,
            alpha,
            pose_weight: alpha,
            motion_weight: 1.0 - alpha,
        }
    }

    /// The same metric with normalisers `D_pose` and `D_mot` (each must be > 0).
    pub fn with_norms(mut self, pose_norm: f32, motion_norm: f32) -> Self {
        self.pose_weight = self.alpha / pose_norm;
        self.motion_weight = (1.0 - self.alpha) / motion_norm;
        self
    }

    /// The pose of node `u`.
    pub fn pose(&self, u: usize) -> &[[f32; 3]] {
        &self.poses[u * self.joints..(u + 1) * self.joints]
    }

    fn feature(&self, u: usize) -> &[[f32; FEATURE_LANES]] {
        &self.features[u * self.feature_chunks..(u + 1) * self.feature_chunks]
    }

    /// A lower bound of [`NodeMetric::pose_term`]`(`[`NodeMetric::pose_dist`]`(u, v))`,
    /// about 10x cheaper. Per joint, neither the yaw nor the floor shift changes the height
    /// or the horizontal distance to the centroid (which the optimal shift matches), so
    /// the aligned squared residual is at least the squared distance of those features
    /// (triangle inequality). The slack, 1e-4 of the squared feature norms, dwarfs the
    /// rounding of both sides (~1e-6 of those norms for 17 joints), so the bound also
    /// holds for the f32 values; sqrt, division and scaling are monotone in IEEE rounding.
    #[inline]
    pub fn pose_bound(&self, u: usize, v: usize) -> f32 {
        let (a, b) = (self.feature(u), self.feature(v));
        // FEATURE_LANES independent sums so the loop vectorises without reassociation
        let mut acc = [0.0f32; FEATURE_LANES];
        for (x, y) in a.iter().zip(b) {
            for k in 0..FEATURE_LANES {
                let t = x[k] - y[k];
                acc[k] += t * t;
            }
        }
        let sq = acc.iter().sum::<f32>() - (self.slack[u] + self.slack[v]);
        if sq <= 0.0 {
            return 0.0;
        }
        self.pose_term((sq / self.joints.max(1) as f32).sqrt())
    }

    fn window(&self, u: usize) -> &[[f32; 3]] {
        let n = self.window * self.joints;
        &self.windows[u * n..(u + 1) * n]
    }

    /// `d_pose(u, v)` in metres.
    #[inline]
    pub fn pose_dist(&self, u: usize, v: usize) -> f32 {
        let (a, b) = (u.min(v), u.max(v));
        pose_distance(self.pose(a), self.pose(b))
    }

    /// `d_mot(u, v)`, in [0, 2].
    #[inline]
    pub fn motion_dist(&self, u: usize, v: usize) -> f32 {
        let (a, b) = (u.min(v), u.max(v));
        let yaw = align(self.pose(a), self.pose(b)).yaw;
        motion_distance(self.window(a), self.window(b), self.joints, yaw)
    }

    /// The pose term of `d`. Since the motion term is never negative, this is an exact
    /// lower bound of `d` (also in floating point: adding `+0.0` or more never rounds down).
    #[inline]
    pub fn pose_term(&self, pose_dist: f32) -> f32 {
        self.pose_weight * pose_dist
    }

    /// `d` from its pose term ([`NodeMetric::pose_term`]) and `d_mot`.
    #[inline]
    pub fn combine(&self, pose_term: f32, motion_dist: f32) -> f32 {
        pose_term + self.motion_weight * motion_dist
    }

    /// The node distance `d(u, v)`.
    pub fn distance(&self, u: usize, v: usize) -> f32 {
        self.combine(self.pose_term(self.pose_dist(u, v)), self.motion_dist(u, v))
    }
}

/// SplitMix64: a tiny deterministic generator, enough for sampling pairs.
pub(crate) struct SplitMix(pub u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0), by a multiply-shift (bias < n / 2^64).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

/// `(D_pose, D_mot)`: the 95th percentile of `d_pose` and `d_mot` over linkable pairs of
/// eligible nodes: all of them when there are at most [`NORM_SAMPLE`], else a fixed-seed
/// sample of that many. Falls back to 1 when there is no pair or the percentile is ~0
/// (e.g. a database that never moves), so `d` stays finite.
pub fn normalisers(metric: &NodeMetric, nodes: &Nodes, min_jump: usize) -> (f32, f32) {
    let ids = nodes.eligible_ids();
    let n = ids.len();
    let mut pairs = Vec::new();
    if n * n.saturating_sub(1) / 2 <= NORM_SAMPLE {
        for (i, &u) in ids.iter().enumerate() {
            for &v in &ids[i + 1..] {
                if !nodes.too_close(u as usize, v as usize, min_jump) {
                    pairs.push((u as usize, v as usize));
                }
            }
        }
    } else {
        let mut rng = SplitMix(NORM_SEED);
        // bounded tries: a database that is one long sequence still terminates
        for _ in 0..4 * NORM_SAMPLE {
            let (u, v) = (ids[rng.below(n)] as usize, ids[rng.below(n)] as usize);
            if !nodes.too_close(u, v, min_jump) {
                pairs.push((u, v));
                if pairs.len() == NORM_SAMPLE {
                    break;
                }
            }
        }
    }
    let mut dp: Vec<f32> = pairs.iter().map(|&(u, v)| metric.pose_dist(u, v)).collect();
    let mut dm: Vec<f32> = pairs
        .iter()
        .map(|&(u, v)| metric.motion_dist(u, v))
        .collect();
    (percentile(&mut dp), percentile(&mut dm))
}

/// The [`NORM_PERCENTILE`] quantile (nearest rank), or 1 when it is empty or ~0.
fn percentile(x: &mut [f32]) -> f32 {
    if x.is_empty() {
        return 1.0;
    }
    let k = ((x.len() - 1) as f64 * NORM_PERCENTILE).round() as usize;
    let (_, q, _) = x.select_nth_unstable_by(k, f32::total_cmp);
    if *q > 1e-6 {
        *q
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::super::nodes::place_nodes;
    use super::super::synth::{self, Fixture, Gait};
    use super::*;

    #[test]
    fn distance_is_symmetric_zero_on_self_and_matches_its_parts() {
        let f = Fixture::new(&[(200, Gait::walk(0)), (200, Gait::turn(1))]);
        assert!(f.norms.0 > 0.0 && f.norms.1 > 0.0);
        let (m, nodes, p) = (&f.metric, &f.nodes, &f.positions);
        for u in 0..nodes.len() {
            assert!(m.distance(u, u).abs() < 1e-3);
            for v in 0..nodes.len() {
                let d = m.distance(u, v);
                assert_eq!(d, m.distance(v, u));
                assert!(d.is_finite() && d >= 0.0);
                let pt = m.pose_term(m.pose_dist(u, v));
                assert!(pt <= d);
                assert!(m.pose_bound(u, v) <= pt);
                assert_eq!(m.pose_bound(u, v), m.pose_bound(v, u));
                // the runtime in the other order agrees up to rounding
                let (fu, fv) = (nodes.frame[u] as usize, nodes.frame[v] as usize);
                let (j, pos) = (synth::JOINTS, p);
                let raw = pose_distance(&pos[fv * j..(fv + 1) * j], &pos[fu * j..(fu + 1) * j]);
                assert!((raw - m.pose_dist(u, v)).abs() < 1e-4);
                let yaw = align(m.pose(v), m.pose(u)).yaw;
                let raw = motion_distance(m.window(v), m.window(u), synth::JOINTS, yaw);
                assert!((raw - m.motion_dist(u, v)).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn window_is_clamped_at_the_sequence_start() {
        let (p, s) = synth::database(&[(30, Gait::walk(0)), (30, Gait::walk(1))]);
        let db = synth::at_30fps(&p, &s);
        let nodes = place_nodes(&db, 20, 10);
        let m = NodeMetric::new(&db, &nodes, 10, 0.7);
        let j = synth::JOINTS;
        // node 0 sits on frame 0: its window is frame 0 repeated, i.e. standing still
        assert!(m.window(0).chunks(j).all(|f| f == &p[..j]));
        // node at frame 30 (second sequence start) must not reach back into the first one
        let second = nodes.frame.iter().position(|&f| f == 30).unwrap();
        assert!(m.window(second).chunks(j).all(|f| f == &p[30 * j..31 * j]));
        // node at frame 20: frames 11..=20
        assert_eq!(m.window(1), &p[11 * j..21 * j]);
    }

    #[test]
    fn percentile_falls_back_to_one() {
        assert_eq!(percentile(&mut []), 1.0);
        assert_eq!(percentile(&mut [0.0, 0.0]), 1.0);
        let mut x: Vec<f32> = (0..=100).map(|i| i as f32).collect();
        assert_eq!(percentile(&mut x), 95.0);
    }
}
