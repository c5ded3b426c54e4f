//! Blob writer: sections are appended in order, then the header is encoded in front.

use mograph_runtime::blob::{
    align_up, edge_kind, ArenaHint, Header, Section, SectionKind as K, FORMAT_VERSION, MAGIC,
    MAX_SECTIONS, NO_PARENT, PREFIX_LEN, SCHEMA_HASH,
};

/// Collects sections and produces the final byte string.
#[derive(Default)]
pub struct BlobWriter {
    sections: Vec<(K, Vec<u8>)>,
}

impl BlobWriter {
    /// Appends a section (its position in the file follows call order).
    pub fn section(&mut self, kind: K, bytes: Vec<u8>) -> &mut Self {
        self.sections.push((kind, bytes));
        self
    }

    /// Lays out the sections after the header, fills in offsets and checksums.
    pub fn finish(&self, mut header: Header) -> anyhow::Result<Vec<u8>> {
        anyhow::ensure!(
            self.sections.len() <= MAX_SECTIONS,
            "too many sections ({})",
            self.sections.len()
        );
        header.schema_hash = SCHEMA_HASH;
        header.sections.clear();
        // The header's encoded size depends on the offsets (postcard varints), so lay the
        // sections out for a generous header size first, then shrink-wrap once: a second
        // pass with the real size is exact because offsets only move by the same delta
        // and the header never grows past the reserved space.
        let mut reserve = 1024usize;
        for _attempt in 0..8 {
            let payload_start = align_up(PREFIX_LEN + reserve).expect("small");
            let mut offsets = Vec::with_capacity(self.sections.len());
            let mut cursor = payload_start;
            for (_, bytes) in &self.sections {
                offsets.push(cursor);
                cursor = align_up(cursor + bytes.len()).expect("blob under 4 GiB");
            }
            anyhow::ensure!(cursor <= u32::MAX as usize, "blob would exceed 4 GiB");
            header.sections.clear();
            for ((kind, bytes), off) in self.sections.iter().zip(&offsets) {
                header
                    .sections
                    .push(Section {
                        kind: *kind,
                        offset: *off as u32,
                        len: bytes.len() as u32,
                    })
                    .map_err(|_| anyhow::anyhow!("too many sections"))?;
            }
            let mut out = vec![0u8; cursor];
            for ((_, bytes), off) in self.sections.iter().zip(&offsets) {
                out[*off..*off + bytes.len()].copy_from_slice(bytes);
            }
            header.payload_crc = crc32fast::hash(&out[payload_start..]);
            let encoded = postcard::to_allocvec(&header)?;
            if align_up(PREFIX_LEN + encoded.len()) != Some(payload_start) {
                // Retry with the exact header size (converges in one step: offsets only
                // shrink, so the varints can only get shorter or stay).
                reserve = encoded.len();
                continue;
            }
            out[..8].copy_from_slice(&MAGIC);
            out[8..10].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
            out[10..12].copy_from_slice(&0u16.to_le_bytes());
            out[12..16].copy_from_slice(&(encoded.len() as u32).to_le_bytes());
            out[16..20].copy_from_slice(&crc32fast::hash(&encoded).to_le_bytes());
            out[PREFIX_LEN..PREFIX_LEN + encoded.len()].copy_from_slice(&encoded);
            return Ok(out);
        }
        anyhow::bail!("blob header layout did not converge")
    }
}

/// Little-endian encoding of a slice of scalars.
pub fn le_bytes<T: Copy, const N: usize>(values: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * N);
    for v in values {
        out.extend_from_slice(&f(*v));
    }
    out
}

fn u32s(v: &[u32]) -> Vec<u8> {
    le_bytes(v, u32::to_le_bytes)
}
fn f32s(v: &[f32]) -> Vec<u8> {
    le_bytes(v, f32::to_le_bytes)
}

/// A string table: count, count + 1 offsets, UTF-8 bytes.
fn string_table<S: AsRef<str>>(names: &[S]) -> Vec<u8> {
    let mut offsets = vec![names.len() as u32, 0];
    let mut data = Vec::new();
    for n in names {
        data.extend_from_slice(n.as_ref().as_bytes());
        offsets.push(data.len() as u32);
    }
    let mut out = u32s(&offsets);
    out.extend_from_slice(&data);
    out
}

/// Root positions (`f32`) and root-relative joint positions (`i16` at one global scale).
/// Returns (root, poses, scale in metres per unit). The rounding error per coordinate is at
/// most `scale / 2`.
pub fn quantize_poses(positions: &[[f32; 3]], joints: usize) -> (Vec<f32>, Vec<i16>, f32) {
    let frames = positions.len() / joints.max(1);
    let mut max_abs = 0.0f32;
    for f in 0..frames {
        let root = positions[f * joints];
        for p in &positions[f * joints..(f + 1) * joints] {
            for c in 0..3 {
                max_abs = max_abs.max((p[c] - root[c]).abs());
            }
        }
    }
    // Keep the step below 0.1 mm for any human-sized pose; never divide by zero.
    let scale = max_abs.max(1e-3) / i16::MAX as f32;
    let mut root = Vec::with_capacity(frames * 3);
    let mut rel = Vec::with_capacity(frames * joints * 3);
    for f in 0..frames {
        let r = positions[f * joints];
        root.extend_from_slice(&r);
        for p in &positions[f * joints..(f + 1) * joints] {
            for c in 0..3 {
                let q = ((p[c] - r[c]) / scale).round();
                rel.push(q.clamp(i16::MIN as f32, i16::MAX as f32) as i16);
            }
        }
    }
    (root, rel, scale)
}

/// The pose-search index, laid out as the runtime reads it.
pub struct IndexContents {
    /// Medoid frame per cluster.
    pub centres: Vec<u32>,
    /// CSR starts, clusters + 1.
    pub offsets: Vec<u32>,
    /// Frames grouped by cluster.
    pub members: Vec<u32>,
    /// ITQ code per member: `code_words(code_bits)` `u64` words each, low word first.
    pub codes: Vec<u64>,
    /// Bits per code (1..=128).
    pub code_bits: u8,
    /// Per-cluster mean, clusters * dims.
    pub mean: Vec<f32>,
    /// Per-cluster projection, clusters * bits * dims.
    pub proj: Vec<f32>,
}

/// Everything that goes into a blob.
pub struct BlobContents<'a> {
    /// Frame rate.
    pub fps: f32,
    /// Joint names.
    pub joint_names: &'a [String],
    /// Joint parents (root `None`, parents precede children).
    pub parents: &'a [Option<usize>],
    /// (name, frame count) of each sequence, in storage order.
    pub sequences: &'a [(String, usize)],
    /// Global positions, frame-major.
    pub positions: &'a [[f32; 3]],
    /// Node stride.
    pub stride: usize,
    /// Global frame of each node.
    pub node_frames: &'a [u32],
    /// CSR over nodes.
    pub edge_offsets: &'a [u32],
    /// Edge targets.
    pub edge_targets: &'a [u32],
    /// Edge kinds (`edge_kind` values).
    pub edge_kinds: &'a [u8],
    /// Edge costs.
    pub edge_costs: &'a [f32],
    /// Transition nodes chosen.
    pub transition_nodes: u32,
    /// Largest SCC size.
    pub largest_scc_nodes: u32,
    /// Penalty reduction curve.
    pub penalty_curve: &'a [f32],
    /// D_pose.
    pub pose_norm: f32,
    /// D_mot.
    pub motion_norm: f32,
    /// Pose-search index.
    pub index: Option<&'a IndexContents>,
    /// Arena hints.
    pub arena: &'a [ArenaHint],
    /// The encoded int8 transition network section, when trained.
    pub transition_net: Option<&'a [u8]>,
    /// Validation figures of the network (windows, linear, float, int8 error in metres,
    /// training seconds), when the builder measured them.
    pub transition_report: Option<[f32; 5]>,
    /// Local rotations on the source skeleton, frame for frame with `positions`.
    pub rotations: Option<&'a SourceRotations>,
    /// The height the takes' standing ankles were moved to (one floor), `None` when they
    /// keep their recorded heights.
    pub floor_height: Option<f32>,
}

/// The source skeleton and its per-frame local rotations, for the `rotations` and
/// `source_skeleton` sections (layout in `mograph_runtime::blob::rotations`).
#[derive(Clone, Debug, PartialEq)]
pub struct SourceRotations {
    /// Source joint names.
    pub names: Vec<String>,
    /// Source parents (root `None`, parents precede children).
    pub parents: Vec<Option<usize>>,
    /// Rest offsets from the parent, metres: one set per distinct skeleton (performer),
    /// at least one.
    pub offsets: Vec<Vec<[f32; 3]>>,
    /// Per take (in storage order), the index of its set in `offsets`.
    pub take_sets: Vec<usize>,
    /// BVH channel codes per joint (0..=2 position, 3..=5 rotation), in file order.
    pub channels: Vec<Vec<u8>>,
    /// Metres per BVH file unit.
    pub unit_m: f32,
    /// Per canonical joint, the source joints whose midpoint it is.
    pub canonical: Vec<(usize, usize)>,
    /// Joints besides the root whose local translation is animated (increasing).
    pub animated: Vec<usize>,
    /// Local rotations `[w, x, y, z]`, `frames * joints`, frame-major.
    pub rotations: Vec<[f32; 4]>,
    /// Per frame, the root translation then each animated joint's local translation
    /// (metres): `frames * (1 + animated.len())`.
    pub translations: Vec<[f32; 3]>,
}

impl SourceRotations {
    /// Source joints.
    pub fn joints(&self) -> usize {
        self.names.len()
    }

    /// The `source_skeleton` section.
    pub fn skeleton_section(&self) -> Vec<u8> {
        let s = self.joints();
        let mut out = Vec::new();
        out.extend_from_slice(&(s as u32).to_le_bytes());
        out.extend_from_slice(&self.unit_m.to_le_bytes());
        out.extend_from_slice(&(self.canonical.len() as u32).to_le_bytes());
        out.extend_from_slice(&(self.animated.len() as u32).to_le_bytes());
        out.extend_from_slice(&(self.offsets.len() as u32).to_le_bytes());
        out.extend_from_slice(&(self.take_sets.len() as u32).to_le_bytes());
        for j in 0..s {
            let p = self.parents[j].map(|p| p as u16).unwrap_or(NO_PARENT);
            out.extend_from_slice(&p.to_le_bytes());
            let ch = &self.channels[j];
            out.push(ch.len() as u8);
            out.push(0);
            for i in 0..6 {
                out.push(ch.get(i).copied().unwrap_or(0xff));
            }
            out.extend_from_slice(&[0, 0]);
            for v in self.offsets[0][j] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        for set in &self.offsets[1..] {
            for v in set.iter().flatten() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        for &(a, b) in &self.canonical {
            out.extend_from_slice(&(a as u16).to_le_bytes());
            out.extend_from_slice(&(b as u16).to_le_bytes());
        }
        for &a in &self.animated {
            out.extend_from_slice(&(a as u16).to_le_bytes());
        }
        for &t in &self.take_sets {
            out.extend_from_slice(&(t as u16).to_le_bytes());
        }
        out.extend_from_slice(&string_table(&self.names));
        out
    }

    /// The `rotations` section.
    pub fn rotations_section(&self) -> Vec<u8> {
        let mut out = f32s(
            &self
                .translations
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>(),
        );
        for q in &self.rotations {
            out.extend_from_slice(&mograph_runtime::blob::rotations::encode_quat(*q));
        }
        out
    }
}

/// The leg chains foot locking needs, from the skeleton: every joint named `...Foot` or
/// `...Ankle` (any case) whose parent and grandparent exist is an ankle, its parent the
/// knee and its grandparent the hip (on the canonical skeleton: `RightUpLeg -> RightLeg ->
/// RightFoot` and the left one). The rest height is the 5th percentile of the ankle's
/// height over every frame (as `mograph eval` takes the floor for foot skating).
pub fn leg_chains(
    joint_names: &[String],
    parents: &[Option<usize>],
    positions: &[[f32; 3]],
) -> Vec<mograph_runtime::blob::LegChain> {
    let joints = joint_names.len();
    let mut legs = Vec::new();
    if joints == 0 || positions.len() < joints {
        return legs;
    }
    for (a, name) in joint_names.iter().enumerate() {
        let n = name.to_ascii_lowercase();
        if !(n.ends_with("foot") || n.ends_with("ankle")) {
            continue;
        }
        let Some(k) = parents.get(a).copied().flatten() else {
            continue;
        };
        let Some(h) = parents.get(k).copied().flatten() else {
            continue;
        };
        let mut y: Vec<f32> = positions.chunks_exact(joints).map(|p| p[a][1]).collect();
        y.sort_by(|p, q| p.total_cmp(q));
        let rest_height = y[y.len() / 20];
        if legs.len() < mograph_runtime::blob::MAX_LEGS && rest_height.is_finite() {
            legs.push(mograph_runtime::blob::LegChain {
                hip: h as u16,
                knee: k as u16,
                ankle: a as u16,
                rest_height,
            });
        }
    }
    legs
}

impl BlobContents<'_> {
    /// Encodes the blob.
    pub fn encode(&self) -> anyhow::Result<Vec<u8>> {
        let joints = self.joint_names.len();
        anyhow::ensure!(joints > 0 && joints == self.parents.len(), "bad skeleton");
        let frames = self.positions.len() / joints;
        let mut w = BlobWriter::default();
        let parents: Vec<u16> = self
            .parents
            .iter()
            .map(|p| p.map(|p| p as u16).unwrap_or(NO_PARENT))
            .collect();
        w.section(K::JOINT_PARENTS, le_bytes(&parents, u16::to_le_bytes));
        w.section(K::JOINT_NAMES, string_table(self.joint_names));
        let names: Vec<&str> = self.sequences.iter().map(|s| s.0.as_str()).collect();
        w.section(K::SEQUENCE_NAMES, string_table(&names));
        let mut seq = Vec::with_capacity(self.sequences.len() * 4);
        let (mut frame, mut node) = (0u32, 0u32);
        for (_, len) in self.sequences {
            let len = *len as u32;
            let nodes = mograph_runtime::blob::nodes_for(len, self.stride as u32);
            seq.extend_from_slice(&[frame, len, node, nodes]);
            frame += len;
            node += nodes;
        }
        anyhow::ensure!(
            frame as usize == frames,
            "sequence lengths do not sum to the frames"
        );
        anyhow::ensure!(
            node as usize == self.node_frames.len(),
            "node count mismatch"
        );
        w.section(K::SEQUENCES, u32s(&seq));
        let (root, rel, scale) = quantize_poses(self.positions, joints);
        w.section(K::ROOT, f32s(&root));
        w.section(K::POSES, le_bytes(&rel, i16::to_le_bytes));
        w.section(K::NODE_FRAMES, u32s(self.node_frames));
        let node_seq: Vec<u32> = seq
            .chunks(4)
            .enumerate()
            .flat_map(|(s, c)| std::iter::repeat_n(s as u32, c[3] as usize))
            .collect();
        w.section(K::NODE_SEQ, u32s(&node_seq));
        w.section(K::EDGE_OFFSETS, u32s(self.edge_offsets));
        w.section(K::EDGE_TARGETS, u32s(self.edge_targets));
        w.section(K::EDGE_COSTS, f32s(self.edge_costs));
        w.section(K::EDGE_KINDS, self.edge_kinds.to_vec());
        w.section(K::PENALTY_CURVE, f32s(self.penalty_curve));
        if let Some(net) = self.transition_net {
            w.section(K::TRANSITION_NET, net.to_vec());
        }
        if let Some(r) = self.transition_report {
            w.section(K::TRANSITION_REPORT, f32s(&r));
        }
        if let Some(r) = self.rotations {
            anyhow::ensure!(
                r.translations.len() == frames * (1 + r.animated.len())
                    && r.rotations.len() == frames * r.joints(),
                "rotations cover {} frames, the positions {frames}",
                r.rotations.len() / r.joints().max(1)
            );
            anyhow::ensure!(
                r.take_sets.len() == self.sequences.len()
                    && !r.offsets.is_empty()
                    && r.offsets.len() <= u16::MAX as usize
                    && r.offsets.iter().all(|o| o.len() == r.joints())
                    && r.take_sets.iter().all(|t| *t < r.offsets.len()),
                "rest-offset sets do not match the {} takes and {} joints",
                self.sequences.len(),
                r.joints()
            );
            anyhow::ensure!(
                r.canonical.len() == joints,
                "canonical mapping has {} joints, the positions {joints}",
                r.canonical.len()
            );
            w.section(K::ROTATIONS, r.rotations_section());
            w.section(K::SOURCE_SKELETON, r.skeleton_section());
        }
        if let Some(y) = self.floor_height {
            anyhow::ensure!(y.is_finite(), "floor height {y} is not finite");
            w.section(K::FLOOR_HEIGHT, f32s(&[y]));
        }
        let legs = leg_chains(self.joint_names, self.parents, self.positions);
        // The slide prefixes go with the legs; zeros (a valid running sum) until the
        // runtime can read them off the finished blob below.
        let slide_slot = (!legs.is_empty()).then(|| {
            w.section(
                K::LEG_CHAINS,
                legs.iter().flat_map(|l| l.to_bytes()).collect(),
            );
            w.section(K::NODE_SLIDE, vec![0; 4 * self.node_frames.len()]);
            w.sections.len() - 1
        });
        let (clusters, code_bits) = match self.index {
            Some(ix) => {
                let bits = ix.code_bits;
                anyhow::ensure!(
                    (1..=mograph_runtime::blob::MAX_CODE_BITS).contains(&bits),
                    "index: code_bits must be 1..=128, got {bits}"
                );
                let words = mograph_runtime::blob::code_words(bits);
                anyhow::ensure!(
                    ix.codes.len() == ix.members.len() * words,
                    "index: {} code words for {} members of {bits}-bit codes ({words} words each)",
                    ix.codes.len(),
                    ix.members.len()
                );
                w.section(K::CLUSTER_CENTRES, u32s(&ix.centres));
                w.section(K::CLUSTER_OFFSETS, u32s(&ix.offsets));
                w.section(K::CLUSTER_MEMBERS, u32s(&ix.members));
                w.section(K::CLUSTER_CODES, le_bytes(&ix.codes, u64::to_le_bytes));
                w.section(K::ITQ_MEAN, f32s(&ix.mean));
                w.section(K::ITQ_PROJ, f32s(&ix.proj));
                (ix.centres.len() as u16, ix.code_bits)
            }
            None => (0, 0),
        };
        let header = Header {
            schema_hash: SCHEMA_HASH,
            fps: self.fps,
            joints: joints as u16,
            frames: frames as u32,
            sequences: self.sequences.len() as u32,
            nodes: self.node_frames.len() as u32,
            edges: self.edge_targets.len() as u32,
            stride: self.stride as u16,
            transition_nodes: self.transition_nodes,
            largest_scc_nodes: self.largest_scc_nodes,
            pose_norm: self.pose_norm,
            motion_norm: self.motion_norm,
            pose_scale: scale,
            clusters,
            code_bits,
            payload_crc: 0,
            arena: self.arena.iter().copied().collect(),
            sections: heapless::Vec::new(),
        };
        let Some(slot) = slide_slot else {
            return w.finish(header);
        };
        // The runtime's own pass over the finished blob's frames (quantized as the search
        // reads them), so the stored prefixes and the search's partial segments agree.
        let draft = w.finish(header.clone())?;
        let blob = mograph_runtime::blob::Blob::open(&draft)
            .map_err(|e| anyhow::anyhow!("draft blob: {e}"))?;
        let mut prefix = vec![0f32; self.node_frames.len()];
        mograph_runtime::search::slide::node_prefixes(&blob, &mut prefix);
        w.sections[slot].1 = f32s(&prefix);
        w.finish(header)
    }
}

/// A tiny valid blob: two takes of a 3-joint figure, sequence edges and one jump each way.
pub fn tiny_example() -> Vec<u8> {
    let joints = 3;
    let lens = [45usize, 30];
    let mut positions = Vec::new();
    for (s, len) in lens.iter().enumerate() {
        for f in 0..*len {
            let t = f as f32 * 0.05 + s as f32;
            positions.push([t, 0.9, 0.1 * s as f32]);
            positions.push([t + 0.1, 0.5, 0.0]);
            positions.push([t, 1.5 + 0.01 * (t).sin(), -0.05]);
        }
    }
    let _ = joints;
    let names: Vec<String> = ["Hips", "Knee", "Head"].map(String::from).to_vec();
    let parents = [None, Some(0), Some(0)];
    let seqs = vec![("a".to_string(), 45), ("b".to_string(), 30)];
    // take a: nodes at 0, 20, 40, 44 ; take b: 45, 65, 74
    let node_frames = [0u32, 20, 40, 44, 45, 65, 74];
    let mut offsets = vec![0u32];
    let (mut targets, mut kinds, mut costs) = (vec![], vec![], vec![]);
    for n in 0..7u32 {
        let mut out: Vec<(u32, u8, f32)> = Vec::new();
        if n != 3 && n != 6 {
            out.push((n + 1, edge_kind::SEQUENCE, 0.0));
        }
        if n == 1 || n == 5 {
            out.push((if n == 1 { 5 } else { 1 }, edge_kind::TRANSITION, 0.25));
        }
        out.sort_by_key(|e| e.0);
        for (t, k, c) in out {
            targets.push(t);
            kinds.push(k);
            costs.push(c);
        }
        offsets.push(targets.len() as u32);
    }
    // Source rotations on the same 3-joint figure: a slow turn per joint.
    let frames: usize = lens.iter().sum();
    let rotations = SourceRotations {
        names: names.clone(),
        parents: parents.to_vec(),
        // Two performers: the second take's thigh is 2 cm longer.
        offsets: vec![
            vec![[0.0; 3], [0.1, -0.4, 0.0], [0.0, 0.6, -0.05]],
            vec![[0.0; 3], [0.1, -0.42, 0.0], [0.0, 0.6, -0.05]],
        ],
        take_sets: vec![0, 1],
        channels: vec![vec![0, 1, 2, 5, 4, 3], vec![5, 4, 3], vec![5, 4, 3]],
        unit_m: 0.01,
        canonical: vec![(0, 0), (1, 1), (2, 2)],
        animated: vec![2],
        rotations: (0..frames * 3)
            .map(|i| {
                let a = i as f32 * 0.01;
                [a.cos(), 0.0, a.sin(), 0.0]
            })
            .collect(),
        translations: (0..frames)
            .flat_map(|f| [positions[f * 3], [0.0, 0.6, -0.05 + 0.001 * f as f32]])
            .collect(),
    };
    BlobContents {
        fps: 30.0,
        joint_names: &names,
        parents: &parents,
        sequences: &seqs,
        positions: &positions,
        stride: 20,
        node_frames: &node_frames,
        edge_offsets: &offsets,
        edge_targets: &targets,
        edge_kinds: &kinds,
        edge_costs: &costs,
        transition_nodes: 2,
        largest_scc_nodes: 3,
        penalty_curve: &[1.0, 1.5],
        pose_norm: 0.2,
        motion_norm: 1.0,
        index: None,
        arena: &[],
        transition_net: None,
        transition_report: None,
        rotations: Some(&rotations),
        floor_height: Some(0.1),
    }
    .encode()
    .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mograph_runtime::blob::edge_kind;
    use mograph_runtime::{Blob, BlobError};

    #[test]
    fn round_trip_reads_back_what_was_written() {
        let bytes = tiny_example();
        let blob = Blob::open(&bytes).unwrap();
        assert_eq!(blob.frames(), 75);
        assert_eq!(blob.nodes(), 7);
        assert_eq!(blob.joints(), 3);
        assert_eq!(blob.joint_name(2), Some("Head"));
        assert_eq!(blob.parent(0), None);
        assert_eq!(blob.parent(2), Some(0));
        let s = blob.sequence_of_frame(50).unwrap();
        assert_eq!(
            (
                blob.sequence_name(s.index as usize).unwrap(),
                s.first_frame,
                s.frames,
                s.first_node
            ),
            ("b", 45, 30, 4)
        );
        assert_eq!(blob.sequence_of_node(3).unwrap().index, 0);
        assert!(blob.sequence_of_frame(75).is_none());
        let e: Vec<_> = blob.edges(1).collect();
        assert_eq!(e.len(), 2);
        assert_eq!((e[1].target, e[1].kind), (5, edge_kind::TRANSITION));
        assert_eq!(
            blob.find_edge(5, 1).map(|e| e.kind),
            Some(edge_kind::TRANSITION)
        );
        assert!(blob.find_edge(5, 2).is_none());
        let mut p = [[0.0f32; 3]; 3];
        blob.pose(50, &mut p).unwrap();
        let step = blob.header().pose_scale;
        let t = 5.0 * 0.05 + 1.0;
        assert!((p[1][0] - (t + 0.1)).abs() <= step);
        assert!((p[2][1] - (1.5 + 0.01 * t.sin())).abs() <= step);
        assert!(blob.pose(75, &mut p).is_none());
        let rot = blob.rotations().unwrap();
        assert_eq!(rot.joints(), 3);
        assert_eq!(rot.skeleton().name(1), Some("Knee"));
        assert_eq!(rot.skeleton().parent(2), Some(0));
        assert_eq!(rot.skeleton().channel(0, 3), Some(5));
        assert_eq!(rot.skeleton().canonical_source(2), Some((2, 2)));
        assert_eq!(rot.root(50).unwrap(), p_root(50));
        let q = rot.rotation(50, 1).unwrap();
        let a = (50 * 3 + 1) as f32 * 0.01;
        assert!((q[0] - a.cos()).abs() < 1e-4 && (q[2] - a.sin()).abs() < 1e-4);
        assert!(rot.rotation(75, 0).is_none() && rot.rotation(0, 3).is_none());
        assert_eq!(rot.translation_slots(), 2);
        assert_eq!(rot.skeleton().animated_joint(0), Some(2));
        assert_eq!(rot.skeleton().animated_slot(2), Some(0));
        assert_eq!(rot.translation(10, 1).unwrap(), [0.0, 0.6, -0.05 + 0.01]);
        assert!(rot.translation(10, 2).is_none());
        // Per-take rest offsets: take 1 uses the second set.
        let sk = rot.skeleton();
        assert_eq!(sk.offset_sets(), 2);
        assert_eq!(
            (sk.take_offset_set(0), sk.take_offset_set(1)),
            (Some(0), Some(1))
        );
        assert_eq!(sk.take_offset_set(2), None);
        assert_eq!(sk.offset_in(0, 1), Some([0.1, -0.4, 0.0]));
        assert_eq!(sk.offset_in(1, 1), Some([0.1, -0.42, 0.0]));
        assert_eq!(sk.offset_in(2, 1), None);
        assert_eq!(sk.offset_in(1, 3), None);
        assert_eq!(
            (blob.rest_offset_set(44), blob.rest_offset_set(45)),
            (Some(0), Some(1))
        );
        assert_eq!(blob.rest_offset_set(75), None);
        assert_eq!(blob.floor_height(), Some(0.1));
    }

    fn p_root(f: usize) -> [f32; 3] {
        let (s, k) = if f < 45 { (0, f) } else { (1, f - 45) };
        let t = k as f32 * 0.05 + s as f32;
        [t, 0.9, 0.1 * s as f32]
    }

    #[test]
    fn corrupt_bytes_are_errors() {
        let bytes = tiny_example();
        let mut b = bytes.clone();
        b[0] = b'X';
        assert_eq!(Blob::open(&b).err(), Some(BlobError::BadMagic));
        let mut b = bytes.clone();
        b[8] = 9;
        assert_eq!(
            Blob::open(&b).err(),
            Some(BlobError::Version {
                found: 9,
                supported: 1
            })
        );
        let mut b = bytes.clone();
        let last = b.len() - 1;
        b[last] ^= 0xff;
        assert!(matches!(
            Blob::open(&b),
            Err(BlobError::PayloadChecksum { .. })
        ));
        for cut in [0, 7, 19, 40, bytes.len() / 2, bytes.len() - 1] {
            assert!(Blob::open(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }
}
