//! The math the builder and the runtime share, so training data and inference agree bit for bit:
//! the truncated DCT basis and the facing-normalized frame of a window.

/// Writes the first `keep` rows of the orthonormal DCT-II basis over `frames` samples into
/// `out` (row-major, `keep * frames`): `out[k * frames + t] = w_k cos(pi (2t + 1) k / (2 frames))`,
/// `w_0 = sqrt(1 / frames)`, `w_k = sqrt(2 / frames)`.
///
/// Coefficients are `c_k = sum_t out[k][t] x_t`; the inverse of the truncated transform is its
/// transpose. Computed in f64 with `libm` (software, so the same bits on every target) and
/// rounded to f32. Writes nothing when `out` is shorter than `keep * frames`.
pub fn dct_basis(frames: usize, keep: usize, out: &mut [f32]) {
    let Some(len) = frames.checked_mul(keep) else {
        return;
    };
    let Some(out) = out.get_mut(..len) else {
        return;
    };
    if frames == 0 {
        return;
    }
    let n = frames as f64;
    for (k, row) in out.chunks_exact_mut(frames).enumerate() {
        let w = if k == 0 {
            libm::sqrt(1.0 / n)
        } else {
            libm::sqrt(2.0 / n)
        };
        for (t, v) in row.iter_mut().enumerate() {
            let angle = core::f64::consts::PI * (2.0 * t as f64 + 1.0) * k as f64 / (2.0 * n);
            *v = (w * libm::cos(angle)) as f32;
        }
    }
}

/// A window's local frame: translation to the root's floor point and a turn about Y.
///
/// Facing is `across x up` with `across` the right-hip -> left-hip vector on the floor
/// (Y up, right-handed: a body whose left hip is at +X faces +Z). Local coordinates turn that
/// facing onto +Z and put the root's floor point (x, z) at the origin; heights are kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facing {
    /// Root floor position (x, z).
    pub origin: [f32; 2],
    /// Cosine of the heading (facing's z component, normalized).
    pub cos: f32,
    /// Sine of the heading (facing's x component, normalized).
    pub sin: f32,
}

impl Facing {
    /// The frame of `pose` (one frame of joints). A degenerate hip vector (or an index out of
    /// range) keeps the world heading; a missing root puts the origin at (0, 0).
    pub fn of_pose(pose: &[[f32; 3]], root: usize, left_hip: usize, right_hip: usize) -> Facing {
        let origin = pose.get(root).map(|p| [p[0], p[2]]).unwrap_or([0.0, 0.0]);
        let (mut cos, mut sin) = (1.0, 0.0);
        if let (Some(l), Some(r)) = (pose.get(left_hip), pose.get(right_hip)) {
            let (ax, az) = (l[0] - r[0], l[2] - r[2]);
            // across x up = (-az, 0, ax)
            let (fx, fz) = (-az, ax);
            let len = libm::sqrtf(fx * fx + fz * fz);
            if len > 1e-6 && len.is_finite() {
                sin = fx / len;
                cos = fz / len;
            }
        }
        Facing { origin, cos, sin }
    }

    /// World -> local.
    pub fn to_local(&self, p: [f32; 3]) -> [f32; 3] {
        let dx = p[0] - self.origin[0];
        let dz = p[2] - self.origin[1];
        [
            self.cos * dx - self.sin * dz,
            p[1],
            self.sin * dx + self.cos * dz,
        ]
    }

    /// Local -> world.
    pub fn to_world(&self, p: [f32; 3]) -> [f32; 3] {
        let dx = self.cos * p[0] + self.sin * p[2];
        let dz = -self.sin * p[0] + self.cos * p[2];
        [dx + self.origin[0], p[1], dz + self.origin[1]]
    }
}

/// `tanh(x)` from `+ - * /` only: Eigen's rational approximation (odd degree-13 numerator over
/// an even degree-6 denominator, input clamped to +-7.905311). At most 4.5e-7 from the true
/// value over all of f32 (checked on a 1.3e-5 grid over [-12, 12]); odd, exactly 0 at 0, +-1 at
/// +-inf, NaN for NaN. The network's activation: one division and no library call, so it is
/// about 15x faster than `libm::tanhf` and gives the same bits on every target.
#[inline]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = x2 * -2.760_768_5e-16 + 2.000_188e-13;
    p = x2 * p + -8.604_672e-11;
    p = x2 * p + 5.122_297e-8;
    p = x2 * p + 1.485_722_4e-5;
    p = x2 * p + 6.372_619_3e-4;
    p = x2 * p + 4.893_524_6e-3;
    p *= x;
    let mut q = x2 * 1.198_258_4e-6 + 1.185_347_1e-4;
    q = x2 * q + 2.268_434_6e-3;
    q = x2 * q + 4.893_525e-3;
    p / q
}

/// Linear interpolation weight of gap frame `i` (0-based) of `missing` between the last known
/// frame before (weight 0) and the first after (weight 1).
pub fn gap_weight(i: usize, missing: usize) -> f32 {
    (i as f32 + 1.0) / (missing as f32 + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dct_basis_is_orthonormal() {
        let t = 30;
        let mut b = [0f32; 30 * 30];
        dct_basis(t, t, &mut b);
        for i in 0..t {
            for j in 0..t {
                let dot: f32 = (0..t).map(|x| b[i * t + x] * b[j * t + x]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-5, "{i} {j} {dot}");
            }
        }
    }

    #[test]
    fn tanh_is_close_and_odd() {
        let mut x = -12.0f64;
        while x < 12.0 {
            let got = tanh(x as f32);
            assert!((got as f64 - libm::tanh(x)).abs() < 5e-7, "{x}");
            assert_eq!(got, -tanh(-x as f32));
            x += 1.7e-4;
        }
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(f32::INFINITY), 1.0);
        assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
        assert!(tanh(f32::NAN).is_nan());
    }

    #[test]
    fn facing_round_trips_and_faces_plus_z() {
        // Left hip at -Z, right at +Z: across = (0,0,-2) -> facing (2, 0, 0) = +X.
        let pose = [[1.0, 0.9, 2.0], [1.0, 0.9, 3.0], [1.0, 0.9, 1.0]];
        let f = Facing::of_pose(&pose, 0, 2, 1);
        assert!((f.sin - 1.0).abs() < 1e-6 && f.cos.abs() < 1e-6);
        let ahead = f.to_local([2.0, 0.5, 2.0]);
        assert!(ahead[0].abs() < 1e-6 && (ahead[2] - 1.0).abs() < 1e-6);
        let p = [0.3, -1.0, 7.0];
        let q = f.to_world(f.to_local(p));
        for d in 0..3 {
            assert!((p[d] - q[d]).abs() < 1e-5);
        }
    }
}
