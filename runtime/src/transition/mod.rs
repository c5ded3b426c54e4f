//! The transition network: an int8 DCT-GCN (Mao et al., ICCV 2019) that fills the frames of a
//! jump between the `context` frames before it and the `context` frames after it.
//!
//! # Math
//! A window of `T = 2 * context + missing` frames of `J` joints is turned into the local frame of
//! its last "before" frame ([`Facing`]); the gap is filled by linear interpolation; each of the
//! `N = 3 J` joint coordinates is transformed by the first `L` rows of the orthonormal DCT-II over
//! time ([`dct_basis`], computed on the fly into the arena). `N x L` coefficients go through graph
//! convolutions `H' = A H W + b` (`A`: `N x N` per layer, `W`: `F_in x F_out`):
//!
//! ```text
//! H = tanh(gc_0(C))                                   L -> F
//! repeat blocks: H = H + tanh(gc_2b+2(tanh(gc_2b+1(H))))   F -> F
//! C' = C + gc_last(H)                                 F -> L
//! ```
//! and the inverse DCT of `C'` gives the gap frames, turned back into world coordinates.
//!
//! # Arithmetic
//! Weights are int8, symmetric, one f32 scale per output channel: per row of `A` (output node)
//! and per column of `W` (output feature). Activations are f32 and every dot product is
//! accumulated in f32 in a fixed order (increasing input index, one accumulator per output
//! element), then multiplied by its scale. `tanh` is a rational function ([`tanh`]). Only
//! `+ - * /`, `libm::sqrtf` and `libm::cos` are used: all IEEE-exact or software, with no fused
//! multiply-add, so the same bytes
//! give the same bits on x86-64, wasm32 and thumbv7em (the stated tolerance is 1e-6 m; the host
//! golden test checks 1e-6 m).
//!
//! # Section layout (`SectionKind::TRANSITION_NET`, little-endian)
//! ```text
//! 0   [u8; 4]  magic "MGTN"
//! 4   u16      version (1)
//! 6   u16      joints J (1..=64)
//! 8   u16      context C (1..=64)
//! 10  u16      missing M (1..=256)
//! 12  u16      dct_keep L (1..=2C+M)
//! 14  u16      hidden F (1..=512)
//! 16  u16      blocks B (0..=32); layers = 2 + 2B
//! 18  u16      root joint
//! 20  u16      left hip joint
//! 22  u16      right hip joint
//! 24  u32      reserved, 0
//! 28  u32      total section length in bytes
//! 32  layers, in order, each:
//!       f32[N]            a_scale   (per row of A)
//!       f32[F_out]        w_scale   (per column of W)
//!       f32[F_out]        bias
//!       i8[N * N]         A, row-major (output node, input node)
//!       i8[F_in * F_out]  W, row-major (input feature, output feature)
//!       zero padding to a multiple of 4
//! ```
//! Layer 0 maps `L -> F`, the last `F -> L`, the rest `F -> F`. Scales and biases are read with
//! `from_le_bytes`, so the section may sit at any address.

mod math;

pub use math::{dct_basis, gap_weight, tanh, Facing};

use crate::arena::{Arena, ArenaPlan};
use crate::blob::SectionKind;
use crate::error::{BlobError, Error};

/// First bytes of the section.
pub const MAGIC: [u8; 4] = *b"MGTN";
/// Section layout version this runtime reads.
pub const VERSION: u16 = 1;
/// Bytes before the first layer.
pub const HEADER_LEN: usize = 32;
/// Largest joint count.
pub const MAX_JOINTS: usize = 64;
/// Largest context.
pub const MAX_CONTEXT: usize = 64;
/// Largest gap.
pub const MAX_MISSING: usize = 256;
/// Largest hidden width.
pub const MAX_HIDDEN: usize = 512;
/// Largest residual block count.
pub const MAX_BLOCKS: usize = 32;

/// Network shape, from the section header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetShape {
    /// Joints per frame.
    pub joints: usize,
    /// Known frames on each side of the gap.
    pub context: usize,
    /// Frames in the gap.
    pub missing: usize,
    /// DCT coefficients kept.
    pub dct_keep: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Residual blocks.
    pub blocks: usize,
    /// Root joint (origin of the local frame).
    pub root: usize,
    /// Left hip joint (facing).
    pub left_hip: usize,
    /// Right hip joint (facing).
    pub right_hip: usize,
}

impl NetShape {
    /// Graph nodes: 3 coordinates per joint.
    pub fn nodes(&self) -> usize {
        3 * self.joints
    }

    /// Frames per window.
    pub fn window(&self) -> usize {
        2 * self.context + self.missing
    }

    /// Graph-convolution layers.
    pub fn layers(&self) -> usize {
        2 + 2 * self.blocks
    }

    /// (input, output) features of layer `l`.
    pub fn layer_dims(&self, l: usize) -> (usize, usize) {
        if l == 0 {
            (self.dct_keep, self.hidden)
        } else if l + 1 == self.layers() {
            (self.hidden, self.dct_keep)
        } else {
            (self.hidden, self.hidden)
        }
    }

    /// Bytes of layer `l` in the section, padding included (shapes are bounded, so no overflow).
    pub fn layer_bytes(&self, l: usize) -> usize {
        let n = self.nodes();
        let (fin, fout) = self.layer_dims(l);
        let raw = 4 * (n + 2 * fout) + n * n + fin * fout;
        raw.div_ceil(4) * 4
    }

    /// Bytes of the whole section.
    pub fn section_bytes(&self) -> usize {
        HEADER_LEN
            + (0..self.layers())
                .map(|l| self.layer_bytes(l))
                .sum::<usize>()
    }

    /// Widest activation row.
    fn width(&self) -> usize {
        self.hidden.max(self.dct_keep)
    }
}

/// One layer's views into the section.
#[derive(Clone, Copy)]
struct Layer<'a> {
    a_scale: &'a [u8],
    w_scale: &'a [u8],
    bias: &'a [u8],
    a: &'a [i8],
    w: &'a [i8],
    fin: usize,
    fout: usize,
}

fn f32_at(bytes: &[u8], i: usize) -> f32 {
    let b = i
        .checked_mul(4)
        .and_then(|s| bytes.get(s..s.checked_add(4)?));
    match b {
        Some(&[a, b, c, d]) => f32::from_le_bytes([a, b, c, d]),
        _ => 0.0,
    }
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    match bytes.get(at..at + 2) {
        Some(&[a, b]) => u16::from_le_bytes([a, b]),
        _ => 0,
    }
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    match bytes.get(at..at + 4) {
        Some(&[a, b, c, d]) => u32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

fn invalid(index: usize, what: &'static str) -> BlobError {
    BlobError::Invalid {
        kind: SectionKind::TRANSITION_NET,
        index: index.min(u32::MAX as usize) as u32,
        what,
    }
}

/// A validated transition network borrowed from its section bytes.
#[derive(Clone, Copy, Debug)]
pub struct TransitionNet<'a> {
    bytes: &'a [u8],
    shape: NetShape,
}

impl<'a> TransitionNet<'a> {
    /// Parses and validates a `TRANSITION_NET` section: magic, version, every count against its
    /// limit, the exact length the shapes imply, and that every scale and bias is finite.
    pub fn parse(bytes: &'a [u8]) -> Result<TransitionNet<'a>, BlobError> {
        if bytes.len() < HEADER_LEN {
            return Err(invalid(0, "transition section shorter than its header"));
        }
        if bytes.get(..4) != Some(&MAGIC[..]) {
            return Err(invalid(0, "transition section has a bad magic"));
        }
        if u16_at(bytes, 4) != VERSION {
            return Err(invalid(0, "transition section version is not 1"));
        }
        let g = |at| u16_at(bytes, at) as usize;
        let shape = NetShape {
            joints: g(6),
            context: g(8),
            missing: g(10),
            dct_keep: g(12),
            hidden: g(14),
            blocks: g(16),
            root: g(18),
            left_hip: g(20),
            right_hip: g(22),
        };
        let check = |ok: bool, what| if ok { Ok(()) } else { Err(invalid(0, what)) };
        check(
            (1..=MAX_JOINTS).contains(&shape.joints),
            "joint count out of range",
        )?;
        check(
            (1..=MAX_CONTEXT).contains(&shape.context),
            "context out of range",
        )?;
        check(
            (1..=MAX_MISSING).contains(&shape.missing),
            "missing out of range",
        )?;
        check(
            (1..=shape.window()).contains(&shape.dct_keep),
            "dct_keep out of range",
        )?;
        check(
            (1..=MAX_HIDDEN).contains(&shape.hidden),
            "hidden width out of range",
        )?;
        check(shape.blocks <= MAX_BLOCKS, "block count out of range")?;
        check(
            shape.root < shape.joints
                && shape.left_hip < shape.joints
                && shape.right_hip < shape.joints,
            "facing joint out of range",
        )?;
        check(u32_at(bytes, 24) == 0, "reserved field is not zero")?;
        let expected = shape.section_bytes();
        check(
            u32_at(bytes, 28) as usize == expected,
            "stored length does not match the shapes",
        )?;
        if bytes.len() != expected {
            return Err(BlobError::SectionLength {
                kind: SectionKind::TRANSITION_NET,
                expected: expected as u64,
                found: bytes.len().min(u32::MAX as usize) as u32,
            });
        }
        let net = TransitionNet { bytes, shape };
        for l in 0..shape.layers() {
            let layer = net.layer(l).ok_or(invalid(l, "layer out of bounds"))?;
            let n = shape.nodes();
            let finite = |b: &[u8], count: usize| (0..count).all(|i| f32_at(b, i).is_finite());
            if !finite(layer.a_scale, n) || !finite(layer.w_scale, layer.fout) {
                return Err(invalid(l, "non-finite weight scale"));
            }
            if !finite(layer.bias, layer.fout) {
                return Err(invalid(l, "non-finite bias"));
            }
        }
        Ok(net)
    }

    /// The header's shape.
    pub fn shape(&self) -> NetShape {
        self.shape
    }

    /// Frames in the gap this network fills.
    pub fn missing(&self) -> usize {
        self.shape.missing
    }

    /// Known frames needed on each side of the gap.
    pub fn context(&self) -> usize {
        self.shape.context
    }

    /// Joints per frame.
    pub fn joints(&self) -> usize {
        self.shape.joints
    }

    /// Frames in a window: `2 * context + missing`.
    pub fn window_frames(&self) -> usize {
        self.shape.window()
    }

    /// Exact arena bytes [`fill`](Self::fill) takes (worst-case alignment included).
    pub fn arena_bytes(&self) -> usize {
        let mut plan = ArenaPlan::default();
        self.plan(&mut plan);
        plan.bytes()
    }

    /// The arena requests of `fill`, in order; `fill` makes the same ones.
    fn plan(&self, plan: &mut ArenaPlan) {
        let s = self.shape;
        let (n, t, l, f) = (s.nodes(), s.window(), s.dct_keep, s.width());
        plan.take::<f32>(l * t) // basis
            .take::<f32>(t * n) // local window, frame-major
            .take::<f32>(n * l) // input coefficients
            .take::<f32>(n * f) // running activation
            .take::<f32>(n * f) // block branch
            .take::<f32>(n * f); // H W scratch
    }

    fn layer(&self, l: usize) -> Option<Layer<'a>> {
        let s = self.shape;
        if l >= s.layers() {
            return None;
        }
        let start = HEADER_LEN + (0..l).map(|i| s.layer_bytes(i)).sum::<usize>();
        let n = s.nodes();
        let (fin, fout) = s.layer_dims(l);
        let body = self.bytes.get(start..start + s.layer_bytes(l))?;
        let (a_scale, rest) = body.split_at_checked(4 * n)?;
        let (w_scale, rest) = rest.split_at_checked(4 * fout)?;
        let (bias, rest) = rest.split_at_checked(4 * fout)?;
        let (a, rest) = rest.split_at_checked(n * n)?;
        let w = rest.get(..fin * fout)?;
        Some(Layer {
            a_scale,
            w_scale,
            bias,
            a: bytemuck::cast_slice(a),
            w: bytemuck::cast_slice(w),
            fin,
            fout,
        })
    }

    /// Fills the gap of `window`: `(2 * context + missing) * joints` GLOBAL positions, frame-major;
    /// the middle `missing` frames are overwritten, the known frames are read only (and must be
    /// finite). Scratch comes from `arena` ([`arena_bytes`](Self::arena_bytes) is enough).
    pub fn fill(
        &self,
        window: &mut [[f32; 3]],
        joints: usize,
        arena: &mut Arena,
    ) -> Result<(), Error> {
        let s = self.shape;
        if joints != s.joints {
            return Err(Error::BadPose {
                what: "joint count differs from the transition network's",
            });
        }
        let (n, t, l, c, m) = (s.nodes(), s.window(), s.dct_keep, s.context, s.missing);
        // No shape that passes `Blob::open` has a zero here; the check lets the compiler
        // drop `chunks_exact`'s zero-size panic from the loops below.
        if joints == 0 || n == 0 || t == 0 || l == 0 {
            return Err(Error::BadOption {
                what: "transition network shape",
            });
        }
        if window.len() != t * joints {
            return Err(Error::BadPose {
                what: "window is not (2 * context + missing) frames",
            });
        }
        let known = |ti: usize| ti < c || ti >= c + m;
        for (ti, frame) in window.chunks_exact(joints).enumerate() {
            if known(ti) && frame.iter().flatten().any(|v| !v.is_finite()) {
                return Err(Error::BadPose {
                    what: "non-finite coordinate in a known frame",
                });
            }
        }
        let f = s.width();
        let basis = arena.take::<f32>(l * t)?;
        let x = arena.take::<f32>(t * n)?;
        let cin = arena.take::<f32>(n * l)?;
        let h = arena.take::<f32>(n * f)?;
        let branch = arena.take::<f32>(n * f)?;
        let hw = arena.take::<f32>(n * f)?;
        dct_basis(t, l, basis);

        let frame = |ti: usize| window.get(ti * joints..(ti + 1) * joints).unwrap_or(&[]);
        let facing = Facing::of_pose(frame(c - 1), s.root, s.left_hip, s.right_hip);
        let (before, after) = (frame(c - 1), frame(c + m));
        for (ti, row) in x.chunks_exact_mut(n).enumerate() {
            for (jj, out) in row.chunks_exact_mut(3).enumerate() {
                let p = if known(ti) {
                    frame(ti).get(jj).copied().unwrap_or_default()
                } else {
                    // Linear interpolation across the gap, in world space (it is affine).
                    let w = gap_weight(ti - c, m);
                    let (a, b) = (
                        before.get(jj).copied().unwrap_or_default(),
                        after.get(jj).copied().unwrap_or_default(),
                    );
                    [
                        a[0] + (b[0] - a[0]) * w,
                        a[1] + (b[1] - a[1]) * w,
                        a[2] + (b[2] - a[2]) * w,
                    ]
                };
                out.copy_from_slice(&facing.to_local(p));
            }
        }
        // C[node][k] = sum_t basis[k][t] x[t][node], accumulated over increasing t into `hw`
        // (k-major, so the node loop is innermost and contiguous), then transposed.
        let ct = hw.get_mut(..l * n).unwrap_or(&mut []);
        ct.fill(0.0);
        for (acc_row, b) in ct.chunks_exact_mut(n).zip(basis.chunks_exact(t)) {
            for (&bt, xt) in b.iter().zip(x.chunks_exact(n)) {
                for (acc, xv) in acc_row.iter_mut().zip(xt) {
                    *acc += bt * xv;
                }
            }
        }
        for (node, row) in cin.chunks_exact_mut(l).enumerate() {
            for (k, coef) in row.iter_mut().enumerate() {
                *coef = ct.get(k * n + node).copied().unwrap_or(0.0);
            }
        }

        let layer = |i| {
            self.layer(i)
                .ok_or(Error::Blob(invalid(i, "layer missing")))
        };
        for (hv, cv) in h.iter_mut().zip(cin.iter()) {
            *hv = *cv;
        }
        graph_conv(&layer(0)?, n, h, hw);
        tanh_all(h, n * s.hidden);
        for b in 0..s.blocks {
            for (bv, hv) in branch.iter_mut().zip(h.iter()) {
                *bv = *hv;
            }
            graph_conv(&layer(1 + 2 * b)?, n, branch, hw);
            tanh_all(branch, n * s.hidden);
            graph_conv(&layer(2 + 2 * b)?, n, branch, hw);
            for (hv, bv) in h.iter_mut().zip(branch.iter()).take(n * s.hidden) {
                *hv += tanh(*bv);
            }
        }
        graph_conv(&layer(s.layers() - 1)?, n, h, hw);
        for (hv, cv) in h.iter_mut().zip(cin.iter()) {
            *hv += cv;
        }

        // Gap frames only: x[t][node] = sum_k basis[k][t] C'[node][k], then back to world.
        for ti in c..c + m {
            let Some(out) = window.get_mut(ti * joints..(ti + 1) * joints) else {
                continue;
            };
            for (jj, p) in out.iter_mut().enumerate() {
                let mut local = [0.0f32; 3];
                for (d, v) in local.iter_mut().enumerate() {
                    let coefs = h.get((3 * jj + d) * l..(3 * jj + d + 1) * l).unwrap_or(&[]);
                    let mut acc = 0.0f32;
                    for (k, ck) in coefs.iter().enumerate() {
                        acc += basis.get(k * t + ti).copied().unwrap_or(0.0) * ck;
                    }
                    *v = acc;
                }
                *p = facing.to_world(local);
            }
        }
        Ok(())
    }
}

fn tanh_all(v: &mut [f32], len: usize) {
    for x in v.iter_mut().take(len) {
        *x = tanh(*x);
    }
}

/// `buf (n x fin) <- A (buf W) + b`, in place (`buf` rows are re-strided from `fin` to `fout`);
/// `hw` is scratch of at least `n * fout`. Each output accumulates over its inputs in increasing
/// order, one accumulator per output element (the loops over outputs are innermost, so they
/// vectorize without reassociating). Each int8 row of `W` is widened to f32 once per call, not
/// once per node; the sums are the same.
fn graph_conv(layer: &Layer, n: usize, buf: &mut [f32], hw: &mut [f32]) {
    let (fin, fout) = (layer.fin, layer.fout);
    // Never zero for a network that passed `Blob::open`; checked so that `chunks_exact`
    // has no zero-size panic left below.
    if n == 0 || fout == 0 {
        return;
    }
    let (Some(input), Some(hw)) = (buf.get(..n * fin), hw.get_mut(..n * fout)) else {
        return;
    };
    let mut wf = [0.0f32; MAX_HIDDEN];
    let Some(wf) = wf.get_mut(..fout) else {
        return;
    };
    hw.fill(0.0);
    for (k, w_row) in layer.w.chunks_exact(fout).enumerate() {
        for (d, &q) in wf.iter_mut().zip(w_row) {
            *d = q as f32;
        }
        // Four nodes at a time: each converted weight is loaded once for four rows.
        let mut rows = hw.chunks_exact_mut(4 * fout);
        let mut m = 0;
        for block in rows.by_ref() {
            let (r0, rest) = block.split_at_mut(fout);
            let (r1, rest) = rest.split_at_mut(fout);
            let (r2, r3) = rest.split_at_mut(fout);
            let at = |i: usize| input.get(i * fin + k).copied().unwrap_or(0.0);
            let (h0, h1, h2, h3) = (at(m), at(m + 1), at(m + 2), at(m + 3));
            for ((((o0, o1), o2), o3), &w) in r0
                .iter_mut()
                .zip(r1.iter_mut())
                .zip(r2.iter_mut())
                .zip(r3.iter_mut())
                .zip(wf.iter())
            {
                *o0 += h0 * w;
                *o1 += h1 * w;
                *o2 += h2 * w;
                *o3 += h3 * w;
            }
            m += 4;
        }
        for row in rows.into_remainder().chunks_exact_mut(fout) {
            let hv = input.get(m * fin + k).copied().unwrap_or(0.0);
            for (o, &w) in row.iter_mut().zip(wf.iter()) {
                *o += hv * w;
            }
            m += 1;
        }
    }
    for row in hw.chunks_exact_mut(fout) {
        for (j, o) in row.iter_mut().enumerate() {
            *o *= f32_at(layer.w_scale, j);
        }
    }
    let Some(out) = buf.get_mut(..n * fout) else {
        return;
    };
    for (i, (out_row, a_row)) in out
        .chunks_exact_mut(fout)
        .zip(layer.a.chunks_exact(n))
        .enumerate()
    {
        out_row.fill(0.0);
        for (&aq, hw_row) in a_row.iter().zip(hw.chunks_exact(fout)) {
            let a = aq as f32;
            for (o, v) in out_row.iter_mut().zip(hw_row) {
                *o += a * v;
            }
        }
        let sa = f32_at(layer.a_scale, i);
        for (j, o) in out_row.iter_mut().enumerate() {
            *o = *o * sa + f32_at(layer.bias, j);
        }
    }
}

// The unit tests live outside `src/` (they use std to re-bless their golden file); a
// subfolder of `tests/` is not an integration-test target of its own.
#[cfg(test)]
#[path = "../../tests/unit/transition.rs"]
mod tests;
