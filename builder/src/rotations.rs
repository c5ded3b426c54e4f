//! Gathering the source skeleton's local rotations for the blob's `rotations` section.
//!
//! Rotations are kept only when every source has rotation channels and all sources share
//! one skeleton: the same joint names, parents and channel layout, and rest offsets within
//! [`OFFSET_TOLERANCE_M`] (one performer's skeleton: a rotation track is meaningless on
//! bones of other lengths).

use crate::blob::SourceRotations;
use crate::ingest::{canonical, Motion};

/// Largest rest-offset difference, metres, for two sources to count as one skeleton.
pub const OFFSET_TOLERANCE_M: f32 = 1e-4;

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
        offsets: sk.offsets.clone(),
        channels,
        unit_m,
        canonical,
        rotations: Vec::new(),
        root: Vec::new(),
    };
    for m in sources {
        let (Some(rot), Some(root)) = (&m.rotations, &m.root_translation) else {
            return Err(format!("{} has no rotation channels", m.source.display()));
        };
        let same = m.skeleton.names == out.names
            && m.skeleton.parents == out.parents
            && layout(m).0 == out.channels
            && m.skeleton.offsets.iter().zip(&out.offsets).all(|(a, b)| {
                a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= OFFSET_TOLERANCE_M)
            });
        if !same {
            return Err(format!(
                "{} and {} have different skeletons",
                first.source.display(),
                m.source.display()
            ));
        }
        let frames = m.frames();
        if rot.len() != frames * out.names.len() || root.len() != frames {
            return Err(format!(
                "{}: rotations do not cover every frame",
                m.source.display()
            ));
        }
        out.rotations.extend_from_slice(rot);
        out.root.extend_from_slice(root);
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
    let mut out = SourceRotations {
        rotations: Vec::new(),
        root: Vec::new(),
        ..r.clone_skeleton()
    };
    let mut start = 0;
    for (i, len) in lens.iter().enumerate() {
        if keep(i) {
            out.rotations
                .extend_from_slice(&r.rotations[start * s..(start + len) * s]);
            out.root.extend_from_slice(&r.root[start..start + len]);
        }
        start += len;
    }
    out
}

impl SourceRotations {
    /// The skeleton without any frames.
    pub fn clone_skeleton(&self) -> SourceRotations {
        SourceRotations {
            names: self.names.clone(),
            parents: self.parents.clone(),
            offsets: self.offsets.clone(),
            channels: self.channels.clone(),
            unit_m: self.unit_m,
            canonical: self.canonical.clone(),
            rotations: Vec::new(),
            root: Vec::new(),
        }
    }
}
