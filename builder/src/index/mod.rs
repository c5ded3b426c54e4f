//! Pose-search index (DESIGN.md, "Pose search"): spectral clustering of poses with medoid
//! centres, every frame assigned to its nearest centre, and per-cluster ITQ binary codes of
//! the poses aligned onto their centre.
//!
//! A query then goes: nearest centre -> Hamming ranking inside that cluster -> exact
//! re-rank of the best few. [`encode`] is the hash the runtime evaluates.

mod itq;
mod spectral;

use crate::blob::IndexContents;
use mograph_runtime::blob::{code_words, Code, MAX_CODE_BITS, MAX_CODE_WORDS};
use mograph_runtime::pose::{align, pose_distance};
use rayon::prelude::*;
use spectral::pose;

/// Index build parameters.
#[derive(Clone, Debug)]
pub struct IndexOptions {
    /// Number of clusters C (fewer when there are fewer distinct samples).
    pub clusters: usize,
    /// Bits per ITQ code, 1..=128 (stored as `ceil(bits / 64)` `u64` words per frame).
    pub code_bits: usize,
    /// Frames used for spectral clustering (evenly spaced; all frames if fewer).
    pub sample: usize,
    /// Neighbours per sample in the sparse affinity graph.
    pub knn: usize,
    /// Seed of every random choice (KMeans, LOBPCG start, ITQ start, random bits).
    pub seed: u64,
}

impl Default for IndexOptions {
    fn default() -> Self {
        IndexOptions {
            clusters: 80,
            code_bits: 48,
            sample: 6000,
            knn: 10,
            seed: 0x006d_6f67_7261_7068, // "mograph"
        }
    }
}

/// Code of vector `v`: bit `b` (bit `b % 64` of word `b / 64`) is 1 iff
/// `sum_d proj[b * dims + d] * (v[d] - mean[d]) > 0`, with `dims = v.len()`. Bits beyond
/// what `proj`/`mean` provide, and past `bits` (at most [`MAX_CODE_BITS`]), are 0. The dot
/// product is summed in `f32` in order `d = 0..dims`; the runtime sums the same way, so
/// stored codes are reproduced bit for bit.
pub fn encode(proj_row_major: &[f32], mean: &[f32], bits: usize, v: &[f32]) -> Code {
    let dims = v.len();
    let mut code: Code = [0; MAX_CODE_WORDS];
    for b in 0..bits.min(MAX_CODE_BITS as usize) {
        let Some(row) = proj_row_major.get(b * dims..(b + 1) * dims) else {
            break;
        };
        let dot: f32 = row
            .iter()
            .zip(v.iter().zip(mean))
            .map(|(p, (x, m))| p * (x - m))
            .sum();
        if dot > 0.0 {
            code[b / 64] |= 1 << (b % 64);
        }
    }
    code
}

/// Pose `a` aligned onto `centre` (yaw about Y + floor shift), flattened x, y, z per joint.
pub fn aligned_vector(a: &[[f32; 3]], centre: &[[f32; 3]]) -> Vec<f32> {
    let t = align(a, centre);
    a.iter().flat_map(|p| t.apply(*p)).collect()
}

/// Builds the pose-search index over frame-major global joint positions.
pub fn build_index(
    positions: &[[f32; 3]],
    joints: usize,
    opts: &IndexOptions,
) -> anyhow::Result<IndexContents> {
    anyhow::ensure!(joints > 0, "index: zero joints per frame");
    anyhow::ensure!(
        positions.len() % joints == 0,
        "index: {} positions are not a whole number of {joints}-joint frames",
        positions.len()
    );
    let frames = positions.len() / joints;
    anyhow::ensure!(frames > 0, "index: no frames");
    anyhow::ensure!(frames <= u32::MAX as usize, "index: too many frames");
    anyhow::ensure!(
        (1..=MAX_CODE_BITS as usize).contains(&opts.code_bits),
        "index: code_bits must be 1..=128, got {}",
        opts.code_bits
    );
    anyhow::ensure!(opts.clusters > 0, "index: clusters must be at least 1");
    anyhow::ensure!(
        positions.iter().flatten().all(|x| x.is_finite()),
        "index: non-finite joint position"
    );

    // 1. Spectral clustering of the sample.
    let sc = spectral::cluster_sample(
        positions,
        joints,
        opts.sample,
        opts.knn,
        opts.clusters,
        opts.seed,
    )?;

    // 2. Medoid per non-empty sample cluster, then every frame to its nearest centre.
    let centres = medoids(positions, joints, &sc);
    let assignment = assign(positions, joints, &centres);
    let (centres, groups) = group(&centres, &assignment);

    // 3 + 4. Per cluster: vectors aligned onto the centre, ITQ hash, codes.
    let bits = opts.code_bits;
    let words = code_words(bits as u8);
    let dims = 3 * joints;
    let hashed: Vec<(itq::ClusterHash, Vec<u64>)> = centres
        .par_iter()
        .zip(&groups)
        .enumerate()
        .map(|(c, (&centre, members))| {
            let cp = pose(positions, joints, centre);
            let mut v = ndarray::Array2::<f64>::zeros((members.len(), dims));
            let mut flat = Vec::with_capacity(members.len());
            for (row, &f) in v.rows_mut().into_iter().zip(members) {
                let x = aligned_vector(pose(positions, joints, f), cp);
                for (dst, src) in row.into_iter().zip(&x) {
                    *dst = *src as f64;
                }
                flat.push(x);
            }
            let seed = opts.seed ^ (c as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
            let hash = itq::fit(v.view(), bits, seed)?;
            let codes = flat
                .iter()
                .flat_map(|x| {
                    let c = encode(&hash.proj, &hash.mean, bits, x);
                    c.into_iter().take(words)
                })
                .collect();
            Ok((hash, codes))
        })
        .collect::<anyhow::Result<_>>()?;

    // 5. CSR layout.
    let mut offsets = Vec::with_capacity(groups.len() + 1);
    offsets.push(0u32);
    let mut members = Vec::with_capacity(frames);
    let mut codes = Vec::with_capacity(frames * words);
    let mut mean = Vec::with_capacity(groups.len() * dims);
    let mut proj = Vec::with_capacity(groups.len() * bits * dims);
    for (g, (hash, c)) in groups.iter().zip(hashed) {
        members.extend(g.iter().map(|&f| f as u32));
        offsets.push(members.len() as u32);
        codes.extend(c);
        mean.extend(hash.mean);
        proj.extend(hash.proj);
    }
    Ok(IndexContents {
        centres: centres.iter().map(|&f| f as u32).collect(),
        offsets,
        members,
        codes,
        code_bits: bits as u8,
        mean,
        proj,
    })
}

/// Per non-empty sample cluster, the sampled member with the least summed distance to the
/// cluster's other sampled members (ties: lowest frame). Empty KMeans clusters vanish here.
fn medoids(positions: &[[f32; 3]], joints: usize, sc: &spectral::SampleClusters) -> Vec<usize> {
    let mut by_label: Vec<Vec<usize>> = vec![Vec::new(); sc.clusters];
    for (&f, &l) in sc.sample.iter().zip(&sc.labels) {
        if let Some(g) = by_label.get_mut(l) {
            g.push(f);
        }
    }
    by_label
        .par_iter()
        .filter(|g| !g.is_empty())
        .map(|g| {
            let cost = |a: usize| -> f64 {
                let pa = pose(positions, joints, a);
                g.iter()
                    .map(|&b| pose_distance(pa, pose(positions, joints, b)) as f64)
                    .sum()
            };
            let mut best = (f64::INFINITY, g[0]);
            for &a in g {
                let c = cost(a);
                if c < best.0 {
                    best = (c, a);
                }
            }
            best.1
        })
        .collect()
}

/// Index of the nearest centre of every frame (ties: lowest index). Each centre frame is
/// pinned to its own cluster, so a duplicate centre pose cannot steal it.
fn assign(positions: &[[f32; 3]], joints: usize, centres: &[usize]) -> Vec<usize> {
    let frames = positions.len() / joints;
    let pb = crate::progress::bar(frames as u64, "assign frames to centres");
    let mut out: Vec<usize> = (0..frames)
        .into_par_iter()
        .map(|f| {
            let p = pose(positions, joints, f);
            let mut best = (f32::INFINITY, 0usize);
            for (c, &cf) in centres.iter().enumerate() {
                let d = pose_distance(p, pose(positions, joints, cf));
                if d < best.0 {
                    best = (d, c);
                }
            }
            if f % 1024 == 0 {
                pb.inc(1024.min((frames - f) as u64));
            }
            best.1
        })
        .collect();
    pb.finish_and_clear();
    for (c, &cf) in centres.iter().enumerate() {
        out[cf] = c;
    }
    out
}

/// Frames grouped by cluster in ascending order; empty clusters dropped and renumbered.
fn group(centres: &[usize], assignment: &[usize]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); centres.len()];
    for (f, &c) in assignment.iter().enumerate() {
        groups[c].push(f);
    }
    centres
        .iter()
        .zip(groups)
        .filter(|(_, g)| !g.is_empty())
        .map(|(&c, g)| (c, g))
        .unzip()
}

#[cfg(test)]
mod tests;
