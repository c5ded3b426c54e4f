//! Writing BVH: a result's source-skeleton rotations on the source hierarchy, with each
//! joint's channels in the source's order, in the source's file unit (so the project's
//! parser, which picks the unit from the skeleton family, reads back the same metres).
//!
//! Standard HIERARCHY / MOTION syntax as Blender's importer reads it: `ROOT`, nested
//! `JOINT` blocks with `OFFSET` and `CHANNELS`, an `End Site` under every leaf, then
//! `Frames:`, `Frame Time:` and one line of channel values per frame (degrees). A joint's
//! local rotation is `R = R_c1 · R_c2 · R_c3` over its rotation channels in file order
//! (column vectors), as the parser reads it; position channels carry the root translation
//! (the root) or the rest offset (other joints, as Bandai Namco files do).

use crate::ingest::skeleton::{quat_to_mat, Mat3};
use mograph_runtime::blob::SourceSkeleton;
use mograph_runtime::Blob;
use std::fmt::Write;

/// The source skeleton as plain vectors (from a blob's `source_skeleton` section).
#[derive(Clone, Debug, PartialEq)]
pub struct BvhSkeleton {
    /// Joint names.
    pub names: Vec<String>,
    /// Parents (root `None`; parents precede children).
    pub parents: Vec<Option<usize>>,
    /// Rest offsets from the parent, metres.
    pub offsets: Vec<[f32; 3]>,
    /// Channel codes per joint (0..=2 X/Y/Z position, 3..=5 X/Y/Z rotation).
    pub channels: Vec<Vec<u8>>,
    /// Metres per file unit.
    pub unit_m: f32,
    /// Joints besides the root whose local translation is animated (translation slot
    /// `1 + i` is joint `animated[i]`'s).
    pub animated: Vec<usize>,
}

impl BvhSkeleton {
    /// Copies a blob's source skeleton, with the rest offsets of set 0 (the first take's).
    pub fn from_blob(s: &SourceSkeleton) -> BvhSkeleton {
        Self::with_offset_set(s, 0)
    }

    /// Copies a blob's source skeleton with the rest offsets of the take that holds
    /// database frame `frame` (a result's BVH uses its first segment's take); set 0 when
    /// the frame is past the end.
    pub fn for_frame(blob: &Blob, frame: u32) -> Option<BvhSkeleton> {
        let rot = blob.rotations()?;
        let set = blob.rest_offset_set(frame).unwrap_or(0);
        Some(Self::with_offset_set(rot.skeleton(), set))
    }

    /// Copies a blob's source skeleton with the rest offsets of set `set` (set 0 when
    /// there is no such set).
    pub fn with_offset_set(s: &SourceSkeleton, set: usize) -> BvhSkeleton {
        let n = s.joints();
        let set = if set < s.offset_sets() { set } else { 0 };
        BvhSkeleton {
            names: (0..n)
                .map(|j| s.name(j).unwrap_or("joint").to_string())
                .collect(),
            parents: (0..n).map(|j| s.parent(j)).collect(),
            offsets: (0..n)
                .map(|j| s.offset_in(set, j).unwrap_or([0.0; 3]))
                .collect(),
            channels: (0..n)
                .map(|j| {
                    (0..s.channel_count(j).unwrap_or(0))
                        .filter_map(|i| s.channel(j, i))
                        .collect()
                })
                .collect(),
            unit_m: s.unit_m(),
            animated: (0..s.animated_joints())
                .filter_map(|k| s.animated_joint(k))
                .collect(),
        }
    }
}

/// Intrinsic Euler angles (radians) with `R = R_i(a) · R_j(b) · R_k(c)` for three distinct
/// axes `i, j, k` (0 = X, 1 = Y, 2 = Z).
pub fn euler(m: &Mat3, i: usize, j: usize, k: usize) -> [f64; 3] {
    // +1 for the cyclic orders XYZ, YZX, ZXY; -1 for the others.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let b = (s * m[i][k]).clamp(-1.0, 1.0).asin();
    let a = (-s * m[j][k]).atan2(m[k][k]);
    let c = (-s * m[i][j]).atan2(m[i][i]);
    [a, b, c]
}

/// Rotation-channel values (degrees) of a local rotation, for the axes `axes` in order.
/// Fewer than three axes take the decomposition with the missing axes appended, dropped.
fn rotation_values(q: [f32; 4], axes: &[usize]) -> Vec<f64> {
    if axes.is_empty() {
        return Vec::new();
    }
    let mut order: Vec<usize> = axes.to_vec();
    for a in 0..3 {
        if !order.contains(&a) {
            order.push(a);
        }
    }
    let m = quat_to_mat([q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]);
    let e = euler(&m, order[0], order[1], order[2]);
    e[..axes.len()].iter().map(|v| v.to_degrees()).collect()
}

/// The BVH text of one motion: `rotations` is `frames * joints` local rotations,
/// `translations` per frame the root translation then each animated joint's local one
/// (metres).
pub fn write_bvh(
    sk: &BvhSkeleton,
    fps: f32,
    rotations: &[[f32; 4]],
    translations: &[[f32; 3]],
) -> String {
    let slots = 1 + sk.animated.len();
    let n = sk.names.len();
    let unit = sk.unit_m as f64;
    let mut s = String::from("HIERARCHY\n");
    let children = |p: usize| (0..n).filter(move |&c| sk.parents[c] == Some(p));
    fn block(
        s: &mut String,
        sk: &BvhSkeleton,
        j: usize,
        depth: usize,
        children: &dyn Fn(usize) -> Vec<usize>,
    ) {
        let ind = "\t".repeat(depth);
        let unit = sk.unit_m as f64;
        let kw = if depth == 0 { "ROOT" } else { "JOINT" };
        let o = sk.offsets[j];
        let _ = writeln!(s, "{ind}{kw} {}\n{ind}{{", sk.names[j]);
        let _ = writeln!(
            s,
            "{ind}\tOFFSET {:.6} {:.6} {:.6}",
            o[0] as f64 / unit,
            o[1] as f64 / unit,
            o[2] as f64 / unit
        );
        let names: Vec<&str> = sk.channels[j]
            .iter()
            .filter_map(|c| crate::ingest::channel::name(*c))
            .collect();
        let _ = writeln!(s, "{ind}\tCHANNELS {} {}", names.len(), names.join(" "));
        let kids = children(j);
        if kids.is_empty() {
            // Blender sizes a leaf bone from its End Site: continue the bone's direction.
            let len = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
            let e = if len > 1e-6 {
                [o[0] * 0.5, o[1] * 0.5, o[2] * 0.5]
            } else {
                [0.0, 0.05, 0.0]
            };
            let _ = writeln!(
                s,
                "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET {:.6} {:.6} {:.6}\n{ind}\t}}",
                e[0] as f64 / unit,
                e[1] as f64 / unit,
                e[2] as f64 / unit
            );
        }
        for c in kids {
            block(s, sk, c, depth + 1, children);
        }
        let _ = writeln!(s, "{ind}}}");
    }
    let kids = |p: usize| children(p).collect::<Vec<_>>();
    block(&mut s, sk, 0, 0, &kids);
    let frames = (translations.len() / slots).min(rotations.len() / n.max(1));
    let _ = writeln!(
        s,
        "MOTION\nFrames: {frames}\nFrame Time: {:.7}",
        1.0 / fps as f64
    );
    let mut vals: Vec<f64> = Vec::new();
    for f in 0..frames {
        vals.clear();
        for j in 0..n {
            let ch = &sk.channels[j];
            let axes: Vec<usize> = ch
                .iter()
                .filter(|c| **c >= 3)
                .map(|c| (c - 3) as usize)
                .collect();
            let mut rot = rotation_values(rotations[f * n + j], &axes).into_iter();
            let t = if j == 0 {
                translations[f * slots]
            } else {
                match sk.animated.iter().position(|a| *a == j) {
                    Some(k) => translations[f * slots + 1 + k],
                    None => sk.offsets[j],
                }
            };
            for c in ch {
                vals.push(if *c < 3 {
                    t[*c as usize] as f64 / unit
                } else {
                    rot.next().unwrap_or(0.0)
                });
            }
        }
        let line: Vec<String> = vals.iter().map(|v| format!("{v:.6}")).collect();
        let _ = writeln!(s, "{}", line.join(" "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::skeleton::{axis_rotation, mat_mul};

    #[test]
    fn euler_inverts_every_order() {
        let orders = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let angles = [0.3, -1.1, 2.4];
        for o in orders {
            let m = mat_mul(
                &mat_mul(
                    &axis_rotation(o[0], angles[0]),
                    &axis_rotation(o[1], angles[1]),
                ),
                &axis_rotation(o[2], angles[2]),
            );
            let e = euler(&m, o[0], o[1], o[2]);
            for k in 0..3 {
                assert!((e[k] - angles[k]).abs() < 1e-9, "{o:?}: {e:?}");
            }
        }
    }
}
