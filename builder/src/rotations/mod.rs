//! Gathering the source skeleton's local rotations for the blob's `rotations` section.
//!
//! Rotations are kept only when every source has rotation channels and all sources share
//! one hierarchy: the same parents, channel layout and file unit. Rest offsets may differ
//! (several performers): each distinct set (within [`OFFSET_TOLERANCE_M`]) is stored once
//! and every take names its set, so a rotation track is always played on the bones it was
//! captured with. A take whose joint names differ from the first take's, or whose rest pose
//! turns a bone by more than [`RETARGET_ANGLE_DEG`] (another export of the same skeleton),
//! is first re-expressed on the first take's rest pose ([`retarget`]); the blob keeps the
//! first take's joint names.

pub mod retarget;

use crate::blob::SourceRotations;
use crate::ingest::skeleton::{mat_mul, mat_vec, quat_to_mat, transpose, Mat3};
use crate::ingest::{canonical, Motion};

/// Largest rest-offset difference, metres, for two sources to share one offset set.
pub const OFFSET_TOLERANCE_M: f32 = 1e-4;

/// A rest bone (of at least [`retarget::MIN_COMPARED_BONE_M`]) turned by more than this
/// (degrees) from the first take's means another rest pose: the take's rotations are
/// re-expressed on the first take's. Performers of one export differ by a few degrees;
/// a T-pose and an arms-down rest by 90.
pub const RETARGET_ANGLE_DEG: f64 = 30.0;

/// A joint with position channels whose local translation leaves its rest offset by more
/// than this (metres) in any frame is stored as animated.
pub const ANIMATED_TOLERANCE_M: f64 = 1e-3;

/// Local translation (parent frame, metres) of every joint in every frame of `m`, from its
/// global positions and local rotations: `t_j = G_parent^T (p_j - p_parent)`.
fn local_translations(m: &Motion, rot: &[[f32; 4]]) -> Vec<[f64; 3]> {
    let n = m.skeleton.len();
    let mut out = Vec::with_capacity(rot.len());
    let mut globals: Vec<Mat3> = Vec::with_capacity(n);
    for f in 0..m.frames() {
        globals.clear();
        let pos = m.frame(f);
        for j in 0..n {
            let q = rot[f * n + j];
            let local = quat_to_mat([q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]);
            match m.skeleton.parents[j] {
                Some(p) => {
                    let d = [
                        (pos[j][0] - pos[p][0]) as f64,
                        (pos[j][1] - pos[p][1]) as f64,
                        (pos[j][2] - pos[p][2]) as f64,
                    ];
                    out.push(mat_vec(&transpose(&globals[p]), d));
                    globals.push(mat_mul(&globals[p], &local));
                }
                None => {
                    let p = pos[j];
                    out.push([p[0] as f64, p[1] as f64, p[2] as f64]);
                    globals.push(local);
                }
            }
        }
    }
    out
}

/// Default BVH channels when a source is not BVH: root XYZ position then ZYX rotation,
/// every other joint ZYX rotation (codes as in `ingest::channel`).
fn default_channels(joints: usize) -> Vec<Vec<u8>> {
    (0..joints)
        .map(|j| {
            if j == 0 {
                vec![0, 1, 2, 5, 4, 3]
            } else {
                vec![5, 4, 3]
            }
        })
        .collect()
}

/// The rotations of `sources` (the kept takes, in storage order), or why there are none.
pub fn collect(sources: &[&Motion]) -> Result<SourceRotations, String> {
    let Some(first) = sources.first() else {
        return Err("no sources".into());
    };
    let sk = &first.skeleton;
    let layout = |m: &Motion| {
        m.bvh.as_ref().map_or_else(
            || (default_channels(m.skeleton.len()), 0.01),
            |b| (b.channels.clone(), b.unit_m),
        )
    };
    let (channels, unit_m) = layout(first);
    let canonical = canonical::canonical_sources(first)
        .ok_or_else(|| format!("{}: no canonical mapping", first.source.display()))?;
    let mut out = SourceRotations {
        names: sk.names.clone(),
        parents: sk.parents.clone(),
        offsets: Vec::new(),
        take_sets: Vec::with_capacity(sources.len()),
        channels,
        unit_m,
        canonical,
        animated: Vec::new(),
        rotations: Vec::new(),
        translations: Vec::new(),
    };
    let mut locals = Vec::with_capacity(sources.len());
    for m in sources {
        let (Some(rot), Some(root)) = (&m.rotations, &m.root_translation) else {
            return Err(format!("{} has no rotation channels", m.source.display()));
        };
        let (ch, unit) = layout(m);
        // Rotations are stored as quaternions, so only the channels' kinds must agree, not
        // their order (the BVH writer uses the first take's order).
        let kinds = |c: &[Vec<u8>]| -> Vec<Vec<u8>> {
            c.iter()
                .map(|j| {
                    let mut j = j.clone();
                    j.sort_unstable();
                    j
                })
                .collect()
        };
        let same = m.skeleton.parents == out.parents
            && kinds(&ch) == kinds(&out.channels)
            && unit == out.unit_m;
        if !same {
            return Err(format!(
                "{} and {} have different hierarchies (parents, channels or unit)",
                first.source.display(),
                m.source.display()
            ));
        }
        // The canonical joints must come from the same source joints, or the positions
        // (the search representation) and the rotations would describe different joints.
        if canonical::canonical_sources(m).as_ref() != Some(&out.canonical) {
            return Err(format!(
                "{} and {} map different joints to the canonical skeleton",
                first.source.display(),
                m.source.display()
            ));
        }
        // Another export of the same skeleton: rotations on the first take's rest pose.
        // Offsets of joints with position channels are where the capture put them, not bones.
        let bone: Vec<bool> = out
            .channels
            .iter()
            .map(|c| c.iter().all(|k| *k >= 3))
            .collect();
        let other_rest = m.skeleton.names != out.names
            || retarget::largest_rest_angle_deg(&bone, &sk.offsets, &m.skeleton.offsets)
                > RETARGET_ANGLE_DEG;
        let retargeted;
        let (rot, offsets) = if other_rest {
            retargeted =
                retarget::retarget(&out.parents, &bone, &sk.offsets, &m.skeleton.offsets, rot);
            (&retargeted.0, &retargeted.1)
        } else {
            (rot, &m.skeleton.offsets)
        };
        let close = |set: &Vec<[f32; 3]>| {
            offsets.len() == set.len()
                && offsets.iter().zip(set).all(|(a, b)| {
                    a.iter()
                        .zip(b)
                        .all(|(x, y)| (x - y).abs() <= OFFSET_TOLERANCE_M)
                })
        };
        let set = match out.offsets.iter().position(close) {
            Some(i) => i,
            None => {
                out.offsets.push(offsets.clone());
                out.offsets.len() - 1
            }
        };
        if set > u16::MAX as usize {
            return Err("more than 65,535 distinct rest-offset sets".into());
        }
        out.take_sets.push(set);
        let frames = m.frames();
        if rot.len() != frames * out.names.len() || root.len() != frames {
            return Err(format!(
                "{}: rotations do not cover every frame",
                m.source.display()
            ));
        }
        out.rotations.extend_from_slice(rot);
        locals.push(local_translations(m, rot));
    }
    // Joints with position channels that move off their rest offset (Bandai Namco's Hips).
    let n = out.names.len();
    out.animated = (1..n)
        .filter(|&j| {
            out.channels[j].iter().any(|c| *c < 3)
                && locals.iter().zip(&out.take_sets).any(|(l, &set)| {
                    let rest = out.offsets[set][j];
                    l.chunks(n).any(|fr| {
                        (0..3).any(|k| (fr[j][k] - rest[k] as f64).abs() > ANIMATED_TOLERANCE_M)
                    })
                })
        })
        .collect();
    for (m, l) in sources.iter().zip(&locals) {
        let root = m.root_translation.as_ref().expect("checked above");
        for (f, fr) in l.chunks(n).enumerate() {
            out.translations.push(root[f]);
            for &j in &out.animated {
                let t = fr[j];
                out.translations
                    .push([t[0] as f32, t[1] as f32, t[2] as f32]);
            }
        }
    }
    Ok(out)
}

/// The rotations of the takes `keep` accepts, given each take's frame count.
pub fn subset(
    r: &SourceRotations,
    lens: &[usize],
    keep: impl Fn(usize) -> bool,
) -> SourceRotations {
    let s = r.joints();
    let t = 1 + r.animated.len();
    let mut out = r.clone_skeleton();
    out.take_sets.clear();
    let mut start = 0;
    for (i, len) in lens.iter().enumerate() {
        if keep(i) {
            out.take_sets.push(r.take_sets[i]);
            out.rotations
                .extend_from_slice(&r.rotations[start * s..(start + len) * s]);
            out.translations
                .extend_from_slice(&r.translations[start * t..(start + len) * t]);
        }
        start += len;
    }
    // Only the offset sets the kept takes use, in first-use order.
    let mut used: Vec<usize> = Vec::new();
    for t in out.take_sets.iter_mut() {
        *t = match used.iter().position(|u| u == t) {
            Some(i) => i,
            None => {
                used.push(*t);
                used.len() - 1
            }
        };
    }
    if used.is_empty() {
        out.offsets.truncate(1);
    } else {
        out.offsets = used.iter().map(|&u| r.offsets[u].clone()).collect();
    }
    out
}

impl SourceRotations {
    /// The skeleton (every offset set, every take's set) without any frames.
    pub fn clone_skeleton(&self) -> SourceRotations {
        SourceRotations {
            names: self.names.clone(),
            parents: self.parents.clone(),
            offsets: self.offsets.clone(),
            take_sets: self.take_sets.clone(),
            channels: self.channels.clone(),
            unit_m: self.unit_m,
            canonical: self.canonical.clone(),
            animated: self.animated.clone(),
            rotations: Vec::new(),
            translations: Vec::new(),
        }
    }
}
