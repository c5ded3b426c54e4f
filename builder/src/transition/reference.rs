//! The float network in plain Rust: the runtime's math with f32 weights. Used for validation
//! numbers that do not depend on burn, and as the reference the int8 runtime is tested against.

use super::data::{dct_forward, local_window};
use mograph_runtime::transition::{dct_basis, tanh, NetShape};
use serde::{Deserialize, Serialize};

/// One graph convolution `H' = A H W + b`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FloatLayer {
    /// `N x N`, row-major (output node, input node).
    pub a: Vec<f32>,
    /// `F_in x F_out`, row-major.
    pub w: Vec<f32>,
    /// `F_out`.
    pub b: Vec<f32>,
}

/// The float network.
#[derive(Clone, Debug, PartialEq)]
pub struct FloatNet {
    /// Shape (the same header the section carries).
    pub shape: NetShape,
    /// `2 + 2 blocks` layers.
    pub layers: Vec<FloatLayer>,
}

pub(crate) fn graph_conv(
    layer: &FloatLayer,
    n: usize,
    fin: usize,
    fout: usize,
    h: &[f32],
) -> Vec<f32> {
    let mut hw = vec![0.0f32; n * fout];
    for m in 0..n {
        let out = &mut hw[m * fout..(m + 1) * fout];
        for k in 0..fin {
            let hv = h[m * fin + k];
            for (o, w) in out.iter_mut().zip(&layer.w[k * fout..(k + 1) * fout]) {
                *o += hv * w;
            }
        }
    }
    let mut y = vec![0.0f32; n * fout];
    for i in 0..n {
        let out = &mut y[i * fout..(i + 1) * fout];
        for m in 0..n {
            let a = layer.a[i * n + m];
            for (o, v) in out.iter_mut().zip(&hw[m * fout..(m + 1) * fout]) {
                *o += a * v;
            }
        }
        for (o, b) in out.iter_mut().zip(&layer.b) {
            *o += b;
        }
    }
    y
}

/// The JSON form of a [`FloatNet`] (the runtime's `NetShape` has no serde impls).
#[derive(Serialize, Deserialize)]
struct FloatNetJson {
    joints: usize,
    context: usize,
    missing: usize,
    dct_keep: usize,
    hidden: usize,
    blocks: usize,
    root: usize,
    left_hip: usize,
    right_hip: usize,
    layers: Vec<FloatLayer>,
}

impl FloatNet {
    /// The weights as JSON (f32 values round-trip exactly).
    pub fn to_json(&self) -> String {
        let s = self.shape;
        let j = FloatNetJson {
            joints: s.joints,
            context: s.context,
            missing: s.missing,
            dct_keep: s.dct_keep,
            hidden: s.hidden,
            blocks: s.blocks,
            root: s.root,
            left_hip: s.left_hip,
            right_hip: s.right_hip,
            layers: self.layers.clone(),
        };
        serde_json::to_string(&j).unwrap_or_default()
    }

    /// Reads [`to_json`](Self::to_json)'s output, checking every layer's size against the shape.
    pub fn from_json(text: &str) -> anyhow::Result<FloatNet> {
        let j: FloatNetJson = serde_json::from_str(text)?;
        let shape = NetShape {
            joints: j.joints,
            context: j.context,
            missing: j.missing,
            dct_keep: j.dct_keep,
            hidden: j.hidden,
            blocks: j.blocks,
            root: j.root,
            left_hip: j.left_hip,
            right_hip: j.right_hip,
        };
        anyhow::ensure!(
            j.layers.len() == shape.layers(),
            "layer count differs from the shape"
        );
        let n = shape.nodes();
        for (l, layer) in j.layers.iter().enumerate() {
            let (fin, fout) = shape.layer_dims(l);
            anyhow::ensure!(
                layer.a.len() == n * n && layer.w.len() == fin * fout && layer.b.len() == fout,
                "layer {l} size differs from the shape"
            );
        }
        Ok(FloatNet {
            shape,
            layers: j.layers,
        })
    }

    /// DCT coefficients in (`N x L`) -> coefficients out, residual included.
    pub fn forward_coefs(&self, cin: &[f32]) -> Vec<f32> {
        let s = &self.shape;
        let n = s.nodes();
        let dims = |l| s.layer_dims(l);
        let (fin, fout) = dims(0);
        let mut h = graph_conv(&self.layers[0], n, fin, fout, cin);
        h.iter_mut().for_each(|v| *v = tanh(*v));
        for b in 0..s.blocks {
            let (l1, l2) = (1 + 2 * b, 2 + 2 * b);
            let mut y = graph_conv(&self.layers[l1], n, dims(l1).0, dims(l1).1, &h);
            y.iter_mut().for_each(|v| *v = tanh(*v));
            let y = graph_conv(&self.layers[l2], n, dims(l2).0, dims(l2).1, &y);
            for (hv, yv) in h.iter_mut().zip(&y) {
                *hv += tanh(*yv);
            }
        }
        let last = s.layers() - 1;
        let (fin, fout) = dims(last);
        let mut out = graph_conv(&self.layers[last], n, fin, fout, &h);
        for (o, c) in out.iter_mut().zip(cin) {
            *o += c;
        }
        out
    }

    /// A local interpolated window (`T x N`) -> the network's local window (`T x N`).
    pub fn forward_local(&self, input: &[f32]) -> Vec<f32> {
        let s = &self.shape;
        let (t, n, l) = (s.window(), s.nodes(), s.dct_keep);
        let mut basis = vec![0.0f32; l * t];
        dct_basis(t, l, &mut basis);
        let mut cin = vec![0.0f32; n * l];
        dct_forward(&basis, input, t, n, l, &mut cin);
        let cout = self.forward_coefs(&cin);
        let mut x = vec![0.0f32; t * n];
        for ti in 0..t {
            for node in 0..n {
                let mut acc = 0.0f32;
                for k in 0..l {
                    acc += basis[k * t + ti] * cout[node * l + k];
                }
                x[ti * n + node] = acc;
            }
        }
        x
    }

    /// Local (input, target, output) of the window at global frame `start` of `positions`.
    pub fn run_window(
        &self,
        positions: &[[f32; 3]],
        joints: usize,
        start: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let s = &self.shape;
        let len = s.window() * s.nodes();
        let (mut input, mut target) = (vec![0.0; len], vec![0.0; len]);
        local_window(positions, joints, start, s, &mut input, &mut target);
        let out = self.forward_local(&input);
        (input, target, out)
    }
}
