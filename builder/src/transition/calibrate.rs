//! Post-training int8 quantization that uses calibration windows (from training takes only):
//! error-compensating rounding (GPTQ, Frantar et al. 2023, the optimal-brain-quantizer update
//! with one shared Hessian per layer), a per-channel clipping scale chosen by Hessian-weighted
//! squared error, and bias correction. The result has the plain scheme's format: int8 weights,
//! symmetric, one f32 scale per output channel (row of `A`, column of `W`), f32 biases.
//!
//! Layers are quantized in forward order, each on the inputs `X` the already-quantized layers
//! before it produce. The target of a layer `Y = A X W + b` is, by default, what the float
//! network's layer outputs on its own (float) inputs, so every step also absorbs the error the
//! layers before left (without it, int8 was 2.7% worse than float on held-out Bandai Namco
//! windows; with it, 0.05%):
//! 1. `W` (per output column): refit by ridge regression towards the float `W` on the rows of
//!    `Z = A X` (Hessian `sum Z^T Z`, `F_in x F_in`), then rounded with error compensation;
//! 2. `A` (per output row): refit the same way on the columns of `P = X W_q` (Hessian
//!    `sum P P^T`, `N x N`), so it absorbs what it can of `W`'s rounding, then rounded;
//! 3. bias: the mean over windows and nodes of `target - A_q X W_q` per output feature is added.

use super::data::{dct_forward, local_window, window_starts};
use super::quantize::{QuantizedLayer, QuantizedNet};
use super::reference::{graph_conv, FloatLayer, FloatNet};
use mograph_runtime::transition::{dct_basis, tanh};
use rayon::prelude::*;

/// Calibration options.
#[derive(Clone, Debug)]
pub struct CalibOptions {
    /// Error-compensating rounding (otherwise round to nearest).
    pub gptq: bool,
    /// Choose each channel's scale by Hessian-weighted squared error over clipping ratios
    /// (otherwise `max |w| / 127`).
    pub mse_scale: bool,
    /// Add the mean output error to the bias.
    pub bias_correction: bool,
    /// Hessian damping, as a fraction of its mean diagonal.
    pub damp: f64,
    /// Round inputs in order of decreasing Hessian diagonal (GPTQ's "act order").
    pub act_order: bool,
    /// Before rounding `A`, refit it by least squares to the layer's float output, so it
    /// absorbs what it can of `W`'s rounding error.
    pub refit_a: bool,
    /// Refit `W` (and `A` with `refit_a`) and correct the bias towards the float network's own
    /// layer outputs (on float inputs) instead of the float layer on the quantized inputs, so
    /// they also absorb the error of the layers before.
    pub float_target: bool,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            gptq: true,
            mse_scale: true,
            bias_correction: true,
            damp: 0.01,
            act_order: false,
            refit_a: true,
            float_target: true,
        }
    }
}

/// DCT coefficients (`N x L`) of up to `max` windows evenly spaced over `sequences` (takes of
/// `positions`, frame-major): the calibration set. Pass training takes only.
pub fn calibration_coefs(
    net: &FloatNet,
    positions: &[[f32; 3]],
    sequences: &[(String, usize)],
    joints: usize,
    max: usize,
) -> Vec<Vec<f32>> {
    let s = net.shape;
    let (t, n, l) = (s.window(), s.nodes(), s.dct_keep);
    let all = window_starts(sequences, t, 1);
    let keep = max.min(all.len());
    let mut basis = vec![0.0f32; l * t];
    dct_basis(t, l, &mut basis);
    (0..keep)
        .map(|i| {
            let start = all[i * all.len() / keep];
            let (mut input, mut target) = (vec![0.0; t * n], vec![0.0; t * n]);
            local_window(positions, joints, start, &s, &mut input, &mut target);
            let mut cin = vec![0.0f32; n * l];
            dct_forward(&basis, &input, t, n, l, &mut cin);
            cin
        })
        .collect()
}

/// The input (`N x F_in`) of layer `target` when the network runs on `cin`.
fn layer_input(net: &FloatNet, cin: &[f32], target: usize) -> Vec<f32> {
    let s = &net.shape;
    let n = s.nodes();
    if target == 0 {
        return cin.to_vec();
    }
    let dims = |l| s.layer_dims(l);
    let (fin, fout) = dims(0);
    let mut h = graph_conv(&net.layers[0], n, fin, fout, cin);
    h.iter_mut().for_each(|v| *v = tanh(*v));
    for b in 0..s.blocks {
        let (l1, l2) = (1 + 2 * b, 2 + 2 * b);
        if target == l1 {
            return h;
        }
        let mut y = graph_conv(&net.layers[l1], n, dims(l1).0, dims(l1).1, &h);
        y.iter_mut().for_each(|v| *v = tanh(*v));
        if target == l2 {
            return y;
        }
        let y = graph_conv(&net.layers[l2], n, dims(l2).0, dims(l2).1, &y);
        for (hv, yv) in h.iter_mut().zip(&y) {
            *hv += tanh(*yv);
        }
    }
    h
}

/// `x W` for `x`: `rows x fin`, `W`: `fin x fout`, in f64.
fn matmul(x: &[f32], rows: usize, fin: usize, w: &[f32], fout: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; rows * fout];
    for r in 0..rows {
        let o = &mut out[r * fout..(r + 1) * fout];
        for k in 0..fin {
            let xv = x[r * fin + k] as f64;
            if xv != 0.0 {
                for (ov, wv) in o.iter_mut().zip(&w[k * fout..(k + 1) * fout]) {
                    *ov += xv * *wv as f64;
                }
            }
        }
    }
    out
}

/// `x W` for an f64 `x`.
fn matmul_f64(x: &[f64], rows: usize, fin: usize, w: &[f32], fout: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; rows * fout];
    for r in 0..rows {
        let o = &mut out[r * fout..(r + 1) * fout];
        for k in 0..fin {
            let xv = x[r * fin + k];
            for (ov, wv) in o.iter_mut().zip(&w[k * fout..(k + 1) * fout]) {
                *ov += xv * *wv as f64;
            }
        }
    }
    out
}

/// `A x` for `A`: `n x n`, `x`: `n x f`.
fn left_mul(a: &[f32], n: usize, x: &[f64], f: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; n * f];
    for i in 0..n {
        let o = &mut out[i * f..(i + 1) * f];
        for m in 0..n {
            let av = a[i * n + m] as f64;
            for (ov, xv) in o.iter_mut().zip(&x[m * f..(m + 1) * f]) {
                *ov += av * xv;
            }
        }
    }
    out
}

/// Adds `sum_r v_r v_r^T` over the rows of `v` (`rows x d`) to `h` (`d x d`).
fn add_gram_rows(h: &mut [f64], v: &[f64], d: usize) {
    for row in v.chunks_exact(d) {
        for i in 0..d {
            let vi = row[i];
            if vi != 0.0 {
                for (hv, vj) in h[i * d..(i + 1) * d].iter_mut().zip(row) {
                    *hv += vi * vj;
                }
            }
        }
    }
}

/// Lower Cholesky factor of the symmetric positive definite `h` (`d x d`); `None` if it is not.
fn cholesky(h: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0f64; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = h[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    Some(l)
}

/// Inverse of `h` from its lower Cholesky factor.
fn spd_inverse(l: &[f64], d: usize) -> Vec<f64> {
    // L^-1 by forward substitution, then H^-1 = L^-T L^-1.
    let mut li = vec![0.0f64; d * d];
    for c in 0..d {
        for i in c..d {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                s -= l[i * d + k] * li[k * d + c];
            }
            li[i * d + c] = s / l[i * d + i];
        }
    }
    let mut inv = vec![0.0f64; d * d];
    for i in 0..d {
        for j in 0..d {
            let mut s = 0.0;
            for k in i.max(j)..d {
                s += li[k * d + i] * li[k * d + j];
            }
            inv[i * d + j] = s;
        }
    }
    inv
}

/// Quantizes `channels` weight vectors over `d` inputs (`w[c][k]`) that share the Hessian `h`
/// (`d x d`, the sum of input outer products): returns (scales, int8 values).
fn quantize_group(
    w: &[Vec<f32>],
    h: &[f64],
    d: usize,
    opts: &CalibOptions,
) -> (Vec<f32>, Vec<Vec<i8>>) {
    if opts.act_order {
        let mut perm: Vec<usize> = (0..d).collect();
        perm.sort_by(|&a, &b| h[b * d + b].total_cmp(&h[a * d + a]));
        let hp: Vec<f64> = (0..d * d)
            .map(|i| h[perm[i / d] * d + perm[i % d]])
            .collect();
        let wp: Vec<Vec<f32>> = w
            .iter()
            .map(|row| perm.iter().map(|&k| row[k]).collect())
            .collect();
        let plain = CalibOptions {
            act_order: false,
            ..opts.clone()
        };
        let (scales, qp) = quantize_group(&wp, &hp, d, &plain);
        let qs = qp
            .iter()
            .map(|row| {
                let mut q = vec![0i8; d];
                for (i, &k) in perm.iter().enumerate() {
                    q[k] = row[i];
                }
                q
            })
            .collect();
        return (scales, qs);
    }
    let mut h = h.to_vec();
    let mean_diag = (0..d).map(|i| h[i * d + i]).sum::<f64>() / d.max(1) as f64;
    let damp = opts.damp * mean_diag.max(1e-12);
    let mut dead = vec![false; d];
    for i in 0..d {
        if h[i * d + i] <= 0.0 {
            dead[i] = true;
        }
        h[i * d + i] += damp;
    }
    let diag: Vec<f64> = (0..d).map(|i| h[i * d + i]).collect();
    // Scales first (kept fixed during the sequential rounding, as GPTQ does).
    let scales: Vec<f32> = w
        .iter()
        .map(|row| {
            let max = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            if max == 0.0 {
                return 0.0;
            }
            if !opts.mse_scale {
                return max / 127.0;
            }
            let mut best = (f64::INFINITY, max / 127.0);
            for step in 0..=40 {
                let r = 1.0 - 0.01 * step as f32;
                let sc = r * max / 127.0;
                let err: f64 = row
                    .iter()
                    .zip(&diag)
                    .map(|(&v, &hd)| {
                        let q = (v / sc).round().clamp(-127.0, 127.0) * sc;
                        hd * ((v - q) as f64).powi(2)
                    })
                    .sum();
                if err < best.0 {
                    best = (err, sc);
                }
            }
            best.1
        })
        .collect();
    let round = |v: f64, sc: f32| -> i8 {
        if sc > 0.0 {
            (v / sc as f64).round().clamp(-127.0, 127.0) as i8
        } else {
            0
        }
    };
    // Upper Cholesky factor of H^-1 (rows give the compensation of each rounding).
    let u = if opts.gptq {
        cholesky(&h, d)
            .map(|l| spd_inverse(&l, d))
            .and_then(|inv| cholesky(&inv, d))
    } else {
        None
    };
    let qs = w
        .iter()
        .zip(&scales)
        .map(|(row, &sc)| {
            let mut x: Vec<f64> = row.iter().map(|&v| v as f64).collect();
            for (xv, &dd) in x.iter_mut().zip(&dead) {
                if dd {
                    *xv = 0.0;
                }
            }
            let mut q = vec![0i8; d];
            for k in 0..d {
                q[k] = round(x[k], sc);
                if let Some(lo) = &u {
                    // Upper factor U = L^T, so U[k][j] = lo[j][k].
                    let ukk = lo[k * d + k];
                    let err = (x[k] - q[k] as f64 * sc as f64) / ukk;
                    for j in k + 1..d {
                        x[j] -= err * lo[j * d + k];
                    }
                }
            }
            q
        })
        .collect();
    (scales, qs)
}

/// Sum over `0..count` of `f(i)` (vectors of `len`), in parallel.
fn par_sum(count: usize, len: usize, f: impl Fn(usize) -> Vec<f64> + Sync) -> Vec<f64> {
    (0..count)
        .into_par_iter()
        .fold(
            || vec![0.0f64; len],
            |mut acc, i| {
                acc.iter_mut().zip(&f(i)).for_each(|(a, v)| *a += v);
                acc
            },
        )
        .reduce(
            || vec![0.0f64; len],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

/// `(H + damp I)^-1` of a symmetric `d x d` matrix; `None` if it is not positive definite.
fn damped_inverse(h: &[f64], d: usize, damp: f64) -> Option<Vec<f64>> {
    let mean_diag = (0..d).map(|i| h[i * d + i]).sum::<f64>() / d.max(1) as f64;
    let mut hd = h.to_vec();
    for i in 0..d {
        hd[i * d + i] += damp * mean_diag.max(1e-12);
    }
    cholesky(&hd, d).map(|l| spd_inverse(&l, d))
}

/// `sum_r u_r^T v_r` over the rows of `u` (`rows x du`) and `v` (`rows x dv`): `du x dv`.
fn cross_rows(u: &[f64], du: usize, v: &[f64], dv: usize) -> Vec<f64> {
    let mut out = vec![0.0f64; du * dv];
    for (ur, vr) in u.chunks_exact(du).zip(v.chunks_exact(dv)) {
        for (i, &ui) in ur.iter().enumerate() {
            if ui != 0.0 {
                for (o, vj) in out[i * dv..(i + 1) * dv].iter_mut().zip(vr) {
                    *o += ui * vj;
                }
            }
        }
    }
    out
}

/// Transpose of a `rows x cols` matrix.
fn transpose(x: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut t = vec![0.0f64; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = x[r * cols + c];
        }
    }
    t
}

/// Quantizes `net` with the calibration coefficients `calib` (from [`calibration_coefs`]).
pub fn quantize_calibrated(
    net: &FloatNet,
    calib: &[Vec<f32>],
    opts: &CalibOptions,
) -> QuantizedNet {
    let s = net.shape;
    let n = s.nodes();
    // `mixed`: layers before the current one are replaced by their dequantized weights.
    let mut mixed = net.clone();
    let mut out = Vec::new();
    for l in 0..s.layers() {
        let (fin, fout) = s.layer_dims(l);
        let layer = &net.layers[l];
        let xs: Vec<Vec<f32>> = calib
            .par_iter()
            .map(|c| layer_input(&mixed, c, l))
            .collect();
        // What the layer should output (before its bias), per window: `n x fout`.
        let target = |i: usize| -> Vec<f64> {
            let x = if opts.float_target {
                layer_input(net, &calib[i], l)
            } else {
                xs[i].clone()
            };
            let xw = matmul(&x, n, fin, &layer.w, fout);
            left_mul(&layer.a, n, &xw, fout)
        };
        let z = |i: usize| -> Vec<f64> {
            let xd: Vec<f64> = xs[i].iter().map(|&v| v as f64).collect();
            left_mul(&layer.a, n, &xd, fin)
        };
        let count = xs.len();
        // 1. W per output column; its inputs are the rows of Z = A X.
        let hw = par_sum(count, fin * fin, |i| {
            let mut h = vec![0.0f64; fin * fin];
            add_gram_rows(&mut h, &z(i), fin);
            h
        });
        let mut w_target = layer.w.clone();
        if opts.float_target {
            // W* = W + (Z^T Z + damp)^-1 Z^T (T - Z W): ridge towards the float weights, so
            // directions the calibration windows do not excite keep their float values.
            let zr = par_sum(count, fin * fout, |i| {
                let zi = z(i);
                let mut r = target(i);
                let zw = matmul_f64(&zi, n, fin, &layer.w, fout);
                r.iter_mut().zip(&zw).for_each(|(a, b)| *a -= b);
                cross_rows(&zi, fin, &r, fout)
            });
            if let Some(inv) = damped_inverse(&hw, fin, opts.damp) {
                for k in 0..fin {
                    for j in 0..fout {
                        let d: f64 = (0..fin).map(|m| inv[k * fin + m] * zr[m * fout + j]).sum();
                        w_target[k * fout + j] += d as f32;
                    }
                }
            }
        }
        let cols: Vec<Vec<f32>> = (0..fout)
            .map(|j| (0..fin).map(|k| w_target[k * fout + j]).collect())
            .collect();
        let (w_scale, wq_cols) = quantize_group(&cols, &hw, fin, opts);
        let mut w = vec![0i8; fin * fout];
        let mut w_deq = vec![0.0f32; fin * fout];
        for (j, col) in wq_cols.iter().enumerate() {
            for (k, &q) in col.iter().enumerate() {
                w[k * fout + j] = q;
                w_deq[k * fout + j] = q as f32 * w_scale[j];
            }
        }
        // 2. A per output row; its inputs are the columns of P = X W_q.
        let p = |i: usize| transpose(&matmul(&xs[i], n, fin, &w_deq, fout), n, fout);
        let ha = par_sum(count, n * n, |i| {
            let mut h = vec![0.0f64; n * n];
            add_gram_rows(&mut h, &p(i), n);
            h
        });
        let mut a_target = layer.a.clone();
        if opts.refit_a {
            // A* = A + (T - A P) P^T (P P^T + damp)^-1 (rows of P^T are P's columns).
            let rp = par_sum(count, n * n, |i| {
                let pt = p(i);
                let xw = matmul(&xs[i], n, fin, &w_deq, fout);
                let mut r = target(i);
                let ap = left_mul(&layer.a, n, &xw, fout);
                r.iter_mut().zip(&ap).for_each(|(a, b)| *a -= b);
                cross_rows(&transpose(&r, n, fout), n, &pt, n)
            });
            if let Some(inv) = damped_inverse(&ha, n, opts.damp) {
                for r in 0..n {
                    for c in 0..n {
                        let d: f64 = (0..n).map(|m| rp[r * n + m] * inv[m * n + c]).sum();
                        a_target[r * n + c] += d as f32;
                    }
                }
            }
        }
        let rows: Vec<Vec<f32>> = a_target.chunks_exact(n).map(|r| r.to_vec()).collect();
        let (a_scale, aq_rows) = quantize_group(&rows, &ha, n, opts);
        let a: Vec<i8> = aq_rows.iter().flatten().copied().collect();
        let a_deq: Vec<f32> = aq_rows
            .iter()
            .zip(&a_scale)
            .flat_map(|(r, &sc)| r.iter().map(move |&q| q as f32 * sc))
            .collect();
        // 3. Bias correction: the mean of (target - A_q X W_q) per output feature.
        let mut b = layer.b.clone();
        if opts.bias_correction {
            let sum = par_sum(count, fout, |i| {
                let t = target(i);
                let xw = matmul(&xs[i], n, fin, &w_deq, fout);
                let y = left_mul(&a_deq, n, &xw, fout);
                let mut acc = vec![0.0f64; fout];
                for (k, (tv, yv)) in t.iter().zip(&y).enumerate() {
                    acc[k % fout] += tv - yv;
                }
                acc
            });
            let total = (count * n).max(1) as f64;
            for (bv, sv) in b.iter_mut().zip(&sum) {
                *bv += (sv / total) as f32;
            }
        }
        mixed.layers[l] = FloatLayer {
            a: a_deq,
            w: w_deq,
            b: b.clone(),
        };
        out.push(QuantizedLayer {
            a_scale,
            a,
            w_scale,
            w,
            b,
        });
    }
    QuantizedNet {
        shape: s,
        layers: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::{self, BuildOptions};
    use crate::transition::data::split_by_sequence;
    use crate::transition::quantize::quantize_float;
    use mograph_runtime::transition::NetShape;
    use std::path::PathBuf;

    /// A random float network with the training initialization's scales.
    fn random_net(shape: NetShape, seed: u64) -> FloatNet {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let n = shape.nodes();
        let layers = (0..shape.layers())
            .map(|l| {
                let (fin, fout) = shape.layer_dims(l);
                let gain = if l == 0 { 0.3 } else { 1.0 };
                let (ba, bw) = ((3.0 / n as f32).sqrt(), gain * (3.0 / fin as f32).sqrt());
                FloatLayer {
                    a: (0..n * n).map(|_| ba * next()).collect(),
                    w: (0..fin * fout).map(|_| bw * next()).collect(),
                    b: (0..fout).map(|_| 0.1 * next()).collect(),
                }
            })
            .collect();
        FloatNet { shape, layers }
    }

    /// Calibrated rounding (on training takes) is closer to float than round to nearest on
    /// held-out takes, and the JSON form round-trips.
    #[test]
    fn calibrated_int8_beats_round_to_nearest() {
        let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/cmu"));
        let db = pipeline::load(
            &[dir],
            &BuildOptions {
                fps: Some(30.0),
                ..Default::default()
            },
        )
        .unwrap();
        let shape = NetShape {
            joints: db.joints,
            context: 10,
            missing: 10,
            dct_keep: 20,
            hidden: 16,
            blocks: 1,
            root: 0,
            left_hip: 4,
            right_hip: 1,
        };
        let net = random_net(shape, 5);
        assert_eq!(FloatNet::from_json(&net.to_json()).unwrap(), net);
        let split = split_by_sequence(&db.positions, &db.sequences, db.joints, 5);
        let calib = calibration_coefs(
            &net,
            &split.train_positions,
            &split.train_sequences,
            db.joints,
            300,
        );
        let held = calibration_coefs(
            &net,
            &split.test_positions,
            &split.test_sequences,
            db.joints,
            100,
        );
        assert!(!calib.is_empty() && !held.is_empty());
        let err = |q: &QuantizedNet| -> f64 {
            let deq = q.dequantized();
            held.iter()
                .map(|c| {
                    let (f, g) = (net.forward_coefs(c), deq.forward_coefs(c));
                    f.iter()
                        .zip(&g)
                        .map(|(a, b)| ((a - b) as f64).powi(2))
                        .sum::<f64>()
                })
                .sum()
        };
        let rtn = err(&quantize_float(&net));
        let cal = err(&quantize_calibrated(&net, &calib, &CalibOptions::default()));
        eprintln!("held-out squared error: calibrated {cal}, round to nearest {rtn}");
        assert!(
            cal < 0.5 * rtn,
            "calibrated {cal} vs round to nearest {rtn}"
        );
    }
}
