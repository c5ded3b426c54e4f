//! Iterative quantization (Gong & Lazebnik 2011) of one cluster's aligned pose vectors.
//!
//! PCA to `k = min(bits, dims, members - 1)` directions, then ITQ finds the rotation `R`
//! of the PCA space that minimizes the quantization loss `|B - V R|^2` with `B = sign(V R)`.
//! Bits beyond `k` (more bits than useful PCA directions) use seeded random Gaussian
//! directions in the full vector space: they still split the cluster roughly in half around
//! the mean, which keeps codes informative, and they are reproducible from the seed.
//!
//! In practice that is most bits past about 45: the hashed feature is 17 canonical joints x 3
//! = 51 aligned coordinates, and its covariance has rank 45 to 47 on the bundled and benchmark
//! data, so of a 72-, 96- or 128-bit code only the first `k` bits are learned; the rest are
//! seeded random projections (learned from nothing, but cheap: one dot product each).

use linfa_linalg::eigh::{EigSort, Eigh};
use linfa_linalg::svd::SVD;
use ndarray::{Array1, Array2, ArrayView2, Axis};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256Plus;

/// ITQ iterations (the paper reports convergence after about 50).
pub(crate) const ITQ_ITERATIONS: usize = 50;

/// One cluster's hashing function: code bit `b` is 1 iff `proj[b] . (v - mean) > 0`.
pub(crate) struct ClusterHash {
    /// `dims` floats.
    pub mean: Vec<f32>,
    /// `bits x dims`, row-major.
    pub proj: Vec<f32>,
}

/// Fits the hash of one cluster from its vectors (`members x dims`).
pub(crate) fn fit(v: ArrayView2<f64>, bits: usize, seed: u64) -> anyhow::Result<ClusterHash> {
    let (m, dims) = v.dim();
    let mut rng = Xoshiro256Plus::seed_from_u64(seed);
    let mean: Array1<f64> = v.mean_axis(Axis(0)).unwrap_or_else(|| Array1::zeros(dims));
    let centred = &v - &mean;

    let k = bits.min(dims).min(m.saturating_sub(1));
    let mut proj = Array2::<f64>::zeros((bits, dims));
    if k > 0 {
        // PCA: top-k eigenvectors of the dims x dims covariance (small: 51 x 51).
        let cov = centred.t().dot(&centred) / (m as f64 - 1.0);
        let (_, vecs) = cov
            .eigh()
            .map_err(|e| anyhow::anyhow!("ITQ: covariance eigh failed: {e}"))?
            .sort_eig_desc();
        let basis = vecs.slice(ndarray::s![.., ..k]).to_owned(); // dims x k
        let projected = centred.dot(&basis); // m x k
        let (r, _) = itq_rotation(projected.view(), ITQ_ITERATIONS, &mut rng)?;
        // bit b = sign(sum_j (x . basis_j) R[j, b]): row b of proj = (basis R)[:, b]^T.
        let combined = basis.dot(&r); // dims x k
        proj.slice_mut(ndarray::s![..k, ..]).assign(&combined.t());
    }
    for b in k..bits {
        for d in 0..dims {
            proj[[b, d]] = StandardNormal.sample(&mut rng);
        }
    }
    let to_f32 = |x: f64| if x.is_finite() { x as f32 } else { 0.0 };
    Ok(ClusterHash {
        mean: mean.iter().map(|&x| to_f32(x)).collect(),
        proj: proj.iter().map(|&x| to_f32(x)).collect(),
    })
}

/// ITQ on PCA-projected data `v` (`m x k`): returns the rotation `R` (`k x k`) and the
/// quantization loss `|B - V R|^2` after each iteration.
pub(crate) fn itq_rotation(
    v: ArrayView2<f64>,
    iterations: usize,
    rng: &mut Xoshiro256Plus,
) -> anyhow::Result<(Array2<f64>, Vec<f64>)> {
    let k = v.ncols();
    // Random orthogonal start: the orthogonal factor U Vt of a Gaussian matrix.
    let g = Array2::from_shape_fn((k, k), |_| StandardNormal.sample(&mut *rng));
    let mut r = procrustes(g.view())?;
    // |B - V R|^2 = |B|^2 + |V|^2 - 2 tr(R^T V^T B) for orthogonal R, with |B|^2 = m k:
    // the loss comes from the small k x k product instead of another m x k pass.
    let const_part = (v.len() as f64) + v.iter().map(|x| x * x).sum::<f64>();
    let mut losses = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let b = v.dot(&r).mapv(|x| if x > 0.0 { 1.0 } else { -1.0 });
        // Fix B, solve min_R |B - V R| over orthogonal R: R = U Wt for V^T B = U S Wt.
        let vtb = v.t().dot(&b);
        r = procrustes(vtb.view())?;
        losses.push(const_part - 2.0 * (&r * &vtb).sum());
    }
    Ok((r, losses))
}

/// The orthogonal matrix nearest to `a` (square): `U Vt` from its SVD.
fn procrustes(a: ArrayView2<f64>) -> anyhow::Result<Array2<f64>> {
    let (u, _, vt) = a
        .svd(true, true)
        .map_err(|e| anyhow::anyhow!("ITQ: SVD failed: {e}"))?;
    match (u, vt) {
        (Some(u), Some(vt)) => Ok(u.dot(&vt)),
        _ => anyhow::bail!("ITQ: SVD returned no factors"),
    }
}
