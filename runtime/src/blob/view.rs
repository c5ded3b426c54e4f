//! [`Blob`]: a validated, borrowed view of every section.

use super::{
    code_mask, code_words, edge_kind,
    header::{Header, SectionKind as K},
    le::LeSlice,
    legs::Legs,
    rotations::RotationsView,
    validate::{read_header, required, section},
    Code, MAX_CODE_BITS, MAX_CODE_WORDS, NO_PARENT,
};
use crate::error::BlobError;
use crate::pose::MAX_COORD;
use crate::transition::TransitionNet;

/// Most joints a skeleton may have (bounds per-pose scratch buffers on the stack).
pub const MAX_JOINTS: usize = 64;

/// A string table: `u32` count, `count + 1` `u32` offsets into the UTF-8 bytes that follow.
#[derive(Clone, Copy)]
pub struct StrTab<'a> {
    offsets: LeSlice<'a, u32>,
    data: &'a [u8],
}

impl<'a> StrTab<'a> {
    pub(super) fn parse(bytes: &'a [u8], kind: K, count: usize) -> Result<Self, BlobError> {
        let bad = |index: usize, what| BlobError::Invalid {
            kind,
            index: index as u32,
            what,
        };
        let n = LeSlice::<u32>::new(bytes)
            .get(0)
            .ok_or(bad(0, "no count"))? as usize;
        if n != count {
            return Err(bad(0, "string count differs from the header"));
        }
        let table_end = n
            .checked_add(2)
            .and_then(|v| v.checked_mul(4))
            .ok_or(bad(0, "count overflows"))?;
        let offsets = bytes.get(4..table_end).ok_or(bad(0, "offsets truncated"))?;
        let data = bytes.get(table_end..).ok_or(bad(0, "offsets truncated"))?;
        let tab = StrTab {
            offsets: LeSlice::new(offsets),
            data,
        };
        let mut prev = 0u32;
        for (i, o) in tab.offsets.iter().enumerate() {
            if o < prev || o as usize > data.len() {
                return Err(bad(i, "string offset out of order or past the end"));
            }
            prev = o;
        }
        if prev as usize != data.len() {
            return Err(bad(n, "string data has trailing bytes"));
        }
        for i in 0..n {
            if tab
                .raw(i)
                .and_then(|b| core::str::from_utf8(b).ok())
                .is_none()
            {
                return Err(bad(i, "not UTF-8"));
            }
        }
        Ok(tab)
    }

    fn raw(&self, i: usize) -> Option<&'a [u8]> {
        let a = self.offsets.get(i)? as usize;
        let b = self.offsets.get(i.checked_add(1)?)? as usize;
        self.data.get(a..b)
    }

    /// String `i`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<&'a str> {
        core::str::from_utf8(self.raw(i)?).ok()
    }
}

/// One sequence (take) of the database.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SequenceRef {
    /// Index of the sequence.
    pub index: u32,
    /// First global frame.
    pub first_frame: u32,
    /// Number of frames.
    pub frames: u32,
    /// First node.
    pub first_node: u32,
    /// Number of nodes.
    pub nodes: u32,
}

/// One outgoing edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeRef {
    /// Target node.
    pub target: u32,
    /// [`edge_kind`] value.
    pub kind: u8,
    /// Cost (node distance for transitions, 0 along a sequence).
    pub cost: f32,
}

/// What the builder measured of the transition network on its validation takes
/// (errors: mean per-joint position error over the gap frames, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionReport {
    /// Validation windows.
    pub windows: f32,
    /// Linear interpolation's error.
    pub linear: f32,
    /// The float network's error.
    pub float: f32,
    /// The int8 network's error (what the runtime runs).
    pub int8: f32,
    /// Training wall time, seconds.
    pub train_seconds: f32,
}

/// Views of the pose-search index sections.
#[derive(Clone, Copy)]
pub struct IndexView<'a> {
    /// Medoid frame of each cluster.
    pub centres: LeSlice<'a, u32>,
    /// CSR starts into `members`, `clusters + 1`.
    pub offsets: LeSlice<'a, u32>,
    /// Frames grouped by cluster.
    pub members: LeSlice<'a, u32>,
    /// ITQ code of each member: [`words`](Self::words) little-endian `u64` words per
    /// member, low word first (see [`Code`]).
    pub codes: LeSlice<'a, u64>,
    /// Words per code, [`code_words`]`(code_bits)`: 1 or 2.
    pub words: usize,
    /// Per-cluster mean, `clusters * dims`.
    pub mean: LeSlice<'a, f32>,
    /// Per-cluster projection, `clusters * bits * dims`.
    pub proj: LeSlice<'a, f32>,
}

impl<'a> IndexView<'a> {
    /// The codes of members `start..end` (empty when out of range).
    pub fn codes_in(&self, start: usize, end: usize) -> impl Iterator<Item = Code> + 'a {
        let w = self.words.clamp(1, MAX_CODE_WORDS);
        let mut words = self
            .codes
            .slice(start.saturating_mul(w), end.saturating_mul(w))
            .unwrap_or(LeSlice::empty())
            .iter();
        // `w` words at a time, without `chunks_exact(8 * w)`: its zero-size check keeps a
        // panic site wherever the compiler does not inline it (the Cortex-M build).
        core::iter::from_fn(move || {
            let mut c: Code = [0; MAX_CODE_WORDS];
            for slot in c.iter_mut().take(w) {
                *slot = words.next()?;
            }
            Some(c)
        })
    }

    /// The code of member `k`.
    pub fn code(&self, k: usize) -> Option<Code> {
        self.codes_in(k, k.checked_add(1)?).next()
    }
}

/// A validated blob, borrowing its bytes. Cheap to copy around by reference.
pub struct Blob<'a> {
    header: Header,
    parents: LeSlice<'a, u16>,
    joint_names: StrTab<'a>,
    sequence_names: StrTab<'a>,
    sequences: LeSlice<'a, u32>,
    root: LeSlice<'a, f32>,
    poses: LeSlice<'a, i16>,
    node_frames: LeSlice<'a, u32>,
    node_seq: LeSlice<'a, u32>,
    edge_offsets: LeSlice<'a, u32>,
    edge_targets: LeSlice<'a, u32>,
    edge_costs: LeSlice<'a, f32>,
    edge_kinds: LeSlice<'a, u8>,
    penalty_curve: LeSlice<'a, f32>,
    index: Option<IndexView<'a>>,
    transition_net: Option<TransitionNet<'a>>,
    rotations: Option<RotationsView<'a>>,
    legs: Legs,
    node_slide: LeSlice<'a, f32>,
    floor_height: Option<f32>,
    bytes: &'a [u8],
}

fn count(v: u64, max: u64, what: &'static str) -> Result<u64, BlobError> {
    if v > max {
        Err(BlobError::Count { what })
    } else {
        Ok(v)
    }
}

fn invalid(kind: K, index: usize, what: &'static str) -> BlobError {
    BlobError::Invalid {
        kind,
        index: index as u32,
        what,
    }
}

/// Nodes a sequence of `frames` frames gets with node stride `stride`: one every
/// `stride` frames from the first, plus one on the last frame.
pub const fn nodes_for(frames: u32, stride: u32) -> u32 {
    if frames == 0 || stride == 0 {
        return 0;
    }
    let last = frames.saturating_sub(1);
    let (Some(q), Some(r)) = (last.checked_div(stride), last.checked_rem(stride)) else {
        return 0;
    };
    // q + 2 <= frames whenever r != 0 (then stride >= 2), so this never saturates.
    q.saturating_add(1)
        .saturating_add(if r != 0 { 1 } else { 0 })
}

impl<'a> Blob<'a> {
    /// Validates `bytes` and returns typed views of its sections.
    ///
    /// Checks the magic, format version, schema hash, both checksums, the section table,
    /// every section's length against the header's counts, and every index stored in a
    /// section (parents, sequence ranges, node frames, edge targets and kinds, cluster
    /// members). Work is linear in the blob's size.
    pub fn open(bytes: &'a [u8]) -> Result<Blob<'a>, BlobError> {
        let (header, _payload) = read_header(bytes)?;
        let h = &header;
        let joints = count(h.joints as u64, MAX_JOINTS as u64, "joints")?;
        if joints == 0 {
            return Err(BlobError::Count { what: "joints" });
        }
        let frames = h.frames as u64;
        let nodes = h.nodes as u64;
        let edges = h.edges as u64;
        let seqs = h.sequences as u64;
        if h.stride == 0 {
            return Err(BlobError::Count { what: "stride" });
        }
        if !(h.fps.is_finite() && h.fps > 0.0 && h.fps <= 1000.0) {
            return Err(BlobError::Count { what: "fps" });
        }
        // i16 offsets times the scale must stay within MAX_COORD (real blobs: ~3e-5 m).
        if !(h.pose_scale.is_finite() && h.pose_scale > 0.0 && h.pose_scale * 32768.0 <= MAX_COORD)
        {
            return Err(BlobError::Count { what: "pose_scale" });
        }
        if !(h.pose_norm.is_finite()
            && h.pose_norm > 0.0
            && h.motion_norm.is_finite()
            && h.motion_norm > 0.0)
        {
            return Err(BlobError::Count {
                what: "pose_norm / motion_norm",
            });
        }
        if h.code_bits > MAX_CODE_BITS {
            return Err(BlobError::Count { what: "code_bits" });
        }
        // Sizes implied by the counts; u64 arithmetic cannot overflow from u32 counts
        // (the saturating forms only spell that out).
        let parents = LeSlice::new(required(
            bytes,
            h,
            K::JOINT_PARENTS,
            joints.saturating_mul(2),
        )?);
        let joint_names = StrTab::parse(
            section(bytes, h, K::JOINT_NAMES).ok_or(BlobError::MissingSection {
                kind: K::JOINT_NAMES,
            })?,
            K::JOINT_NAMES,
            joints as usize,
        )?;
        let sequence_names = StrTab::parse(
            section(bytes, h, K::SEQUENCE_NAMES).ok_or(BlobError::MissingSection {
                kind: K::SEQUENCE_NAMES,
            })?,
            K::SEQUENCE_NAMES,
            seqs as usize,
        )?;
        let blob = Blob {
            parents,
            joint_names,
            sequence_names,
            sequences: LeSlice::new(required(bytes, h, K::SEQUENCES, seqs.saturating_mul(16))?),
            root: LeSlice::new(required(bytes, h, K::ROOT, frames.saturating_mul(12))?),
            poses: LeSlice::new(required(
                bytes,
                h,
                K::POSES,
                frames.saturating_mul(joints).saturating_mul(6),
            )?),
            node_frames: LeSlice::new(required(bytes, h, K::NODE_FRAMES, nodes.saturating_mul(4))?),
            node_seq: LeSlice::new(required(bytes, h, K::NODE_SEQ, nodes.saturating_mul(4))?),
            edge_offsets: LeSlice::new(required(
                bytes,
                h,
                K::EDGE_OFFSETS,
                nodes.saturating_add(1).saturating_mul(4),
            )?),
            edge_targets: LeSlice::new(required(
                bytes,
                h,
                K::EDGE_TARGETS,
                edges.saturating_mul(4),
            )?),
            edge_costs: LeSlice::new(required(bytes, h, K::EDGE_COSTS, edges.saturating_mul(4))?),
            edge_kinds: LeSlice::new(required(bytes, h, K::EDGE_KINDS, edges)?),
            penalty_curve: section(bytes, h, K::PENALTY_CURVE)
                .map(LeSlice::new)
                .unwrap_or_else(LeSlice::empty),
            index: None,
            transition_net: None,
            rotations: RotationsView::open(bytes, h)?,
            legs: Legs::default(),
            node_slide: LeSlice::empty(),
            floor_height: None,
            header: header.clone(),
            bytes,
        };
        let mut blob = blob;
        blob.check_skeleton()?;
        blob.check_sequences()?;
        blob.check_edges()?;
        blob.check_root()?;
        blob.index = blob.open_index()?;
        blob.transition_net = blob.open_transition_net()?;
        if let Some(l) = section(bytes, &blob.header, K::LEG_CHAINS) {
            blob.legs = Legs::parse(l, joints as usize, |j| blob.parents.get(j))?;
        }
        blob.node_slide = blob.open_node_slide(nodes)?;
        if let Some(f) = section(bytes, &blob.header, K::FLOOR_HEIGHT) {
            let y = match f.len() {
                4 => LeSlice::<f32>::new(f).get(0),
                _ => None,
            };
            blob.floor_height = match y {
                Some(y) if y.is_finite() => Some(y),
                Some(_) => return Err(invalid(K::FLOOR_HEIGHT, 0, "not finite")),
                None => return Err(invalid(K::FLOOR_HEIGHT, 0, "must be one f32 (4 bytes)")),
            };
        }
        Ok(blob)
    }

    /// The slide prefixes: required with leg chains, refused without; per take they start
    /// at 0 and never fall (a sum of slides), and every one is finite.
    fn open_node_slide(&self, nodes: u64) -> Result<LeSlice<'a, f32>, BlobError> {
        let listed = section(self.bytes, &self.header, K::NODE_SLIDE);
        let bytes = match (listed, self.legs.is_empty()) {
            (None, true) => return Ok(LeSlice::empty()),
            (Some(_), true) => return Err(invalid(K::NODE_SLIDE, 0, "present without leg chains")),
            (_, false) => required(
                self.bytes,
                &self.header,
                K::NODE_SLIDE,
                nodes.saturating_mul(4),
            )?,
        };
        let slide = LeSlice::<f32>::new(bytes);
        for s in 0..self.sequence_count() {
            let Some(seq) = self.sequence(s) else {
                continue;
            };
            let mut prev = 0.0f32;
            for k in 0..seq.nodes {
                let n = seq.first_node.saturating_add(k) as usize;
                let v = slide.get(n).unwrap_or(f32::NAN);
                if !v.is_finite() {
                    return Err(invalid(K::NODE_SLIDE, n, "not finite"));
                }
                if (k == 0 && v != 0.0) || v < prev {
                    return Err(invalid(
                        K::NODE_SLIDE,
                        n,
                        "not a running sum from 0 over its take",
                    ));
                }
                prev = v;
            }
        }
        Ok(slide)
    }

    fn check_skeleton(&self) -> Result<(), BlobError> {
        for (j, p) in self.parents.iter().enumerate() {
            let ok = if j == 0 {
                p == NO_PARENT
            } else {
                (p as usize) < j
            };
            if !ok {
                return Err(invalid(
                    K::JOINT_PARENTS,
                    j,
                    "parent must precede its child",
                ));
            }
        }
        Ok(())
    }

    fn check_sequences(&self) -> Result<(), BlobError> {
        let stride = self.header.stride as u32;
        let (mut frame, mut node) = (0u64, 0u64);
        for s in 0..self.header.sequences as usize {
            let seq = self
                .sequence(s)
                .ok_or(invalid(K::SEQUENCES, s, "missing"))?;
            if seq.frames == 0 {
                return Err(invalid(K::SEQUENCES, s, "empty sequence"));
            }
            if seq.first_frame as u64 != frame || seq.first_node as u64 != node {
                return Err(invalid(K::SEQUENCES, s, "ranges not contiguous"));
            }
            if seq.nodes != nodes_for(seq.frames, stride) {
                return Err(invalid(K::SEQUENCES, s, "node count does not match stride"));
            }
            for k in 0..seq.nodes {
                let n = (seq.first_node as u64).saturating_add(k as u64) as usize;
                let want = (seq.first_frame as u64).saturating_add(
                    (k as u64)
                        .saturating_mul(stride as u64)
                        .min((seq.frames as u64).saturating_sub(1)),
                );
                if self.node_seq.get(n) != Some(s as u32) {
                    return Err(invalid(K::NODE_SEQ, n, "node sequence does not match"));
                }
                if self.node_frames.get(n).map(u64::from) != Some(want) {
                    return Err(invalid(
                        K::NODE_FRAMES,
                        n,
                        "node frame does not match its sequence",
                    ));
                }
            }
            frame = frame.saturating_add(seq.frames as u64);
            node = node.saturating_add(seq.nodes as u64);
        }
        if frame != self.header.frames as u64 {
            return Err(BlobError::Count {
                what: "frames differ from the sequences' sum",
            });
        }
        if node != self.header.nodes as u64 {
            return Err(BlobError::Count {
                what: "nodes differ from the sequences' sum",
            });
        }
        Ok(())
    }

    fn check_edges(&self) -> Result<(), BlobError> {
        let nodes = self.header.nodes as usize;
        let mut prev = 0u32;
        for (i, o) in self.edge_offsets.iter().enumerate() {
            if (i == 0 && o != 0) || o < prev || o > self.header.edges {
                return Err(invalid(
                    K::EDGE_OFFSETS,
                    i,
                    "offsets must rise from 0 to edges",
                ));
            }
            prev = o;
        }
        if prev != self.header.edges {
            return Err(invalid(
                K::EDGE_OFFSETS,
                nodes,
                "last offset must equal edges",
            ));
        }
        let mut transitions = 0u32;
        for n in 0..nodes {
            let (a, b) = self
                .edge_range(n as u32)
                .ok_or(invalid(K::EDGE_OFFSETS, n, "range"))?;
            let mut last_target: Option<u32> = None;
            for e in a..b {
                let t = self
                    .edge_targets
                    .get(e)
                    .ok_or(invalid(K::EDGE_TARGETS, e, "missing"))?;
                let kind = self
                    .edge_kinds
                    .get(e)
                    .ok_or(invalid(K::EDGE_KINDS, e, "missing"))?;
                let cost = self
                    .edge_costs
                    .get(e)
                    .ok_or(invalid(K::EDGE_COSTS, e, "missing"))?;
                if t as usize >= nodes {
                    return Err(invalid(K::EDGE_TARGETS, e, "target past the last node"));
                }
                // Sorted targets make the symmetry check below a binary search.
                if last_target.is_some_and(|p| p >= t) {
                    return Err(invalid(
                        K::EDGE_TARGETS,
                        e,
                        "targets of a node must be strictly increasing",
                    ));
                }
                last_target = Some(t);
                if !(cost.is_finite() && cost >= 0.0) {
                    return Err(invalid(K::EDGE_COSTS, e, "cost must be finite and >= 0"));
                }
                match kind {
                    // A sequence edge must step to the next node of the same take: restore
                    // reads the frames between the two nodes as one clip.
                    edge_kind::SEQUENCE => {
                        let same = self.sequence_of_node(n as u32).map(|s| s.index)
                            == self.sequence_of_node(t).map(|s| s.index);
                        if t as usize != n.saturating_add(1) || !same {
                            return Err(invalid(
                                K::EDGE_TARGETS,
                                e,
                                "sequence edge must go to the next node of its take",
                            ));
                        }
                    }
                    // Transitions are symmetric (the builder adds both directions); the
                    // search's reverse sweep relies on it instead of storing reverse edges.
                    edge_kind::TRANSITION => {
                        if self.find_edge(t, n as u32).map(|r| r.kind)
                            != Some(edge_kind::TRANSITION)
                        {
                            return Err(invalid(
                                K::EDGE_TARGETS,
                                e,
                                "transition without its reverse edge",
                            ));
                        }
                        transitions = transitions.saturating_add(1);
                    }
                    _ => return Err(invalid(K::EDGE_KINDS, e, "unknown edge kind")),
                }
            }
        }
        Ok(())
    }

    fn check_root(&self) -> Result<(), BlobError> {
        for (i, v) in self.root.iter().enumerate() {
            // Finite is not enough: a root 1e38 m away makes every alignment inf - inf.
            if !(v.is_finite() && v.abs() <= MAX_COORD) {
                return Err(invalid(
                    K::ROOT,
                    i / 3,
                    "root position not finite or past 1e6 m",
                ));
            }
        }
        Ok(())
    }

    fn open_transition_net(&self) -> Result<Option<TransitionNet<'a>>, BlobError> {
        let Some(bytes) = section(self.bytes, &self.header, K::TRANSITION_NET) else {
            return Ok(None);
        };
        let net = TransitionNet::parse(bytes)?;
        if net.joints() != self.header.joints as usize {
            return Err(invalid(
                K::TRANSITION_NET,
                0,
                "transition network joint count differs from the blob's",
            ));
        }
        Ok(Some(net))
    }

    fn open_index(&self) -> Result<Option<IndexView<'a>>, BlobError> {
        let h = &self.header;
        if h.clusters == 0 {
            return Ok(None);
        }
        if h.code_bits == 0 {
            return Err(BlobError::Count { what: "code_bits" });
        }
        let c = h.clusters as u64;
        let dims = (h.joints as u64).saturating_mul(3);
        let f = h.frames as u64;
        let bits = h.code_bits as u64;
        let words = code_words(h.code_bits);
        let b = self.bytes;
        let view = IndexView {
            centres: LeSlice::new(required(b, h, K::CLUSTER_CENTRES, c.saturating_mul(4))?),
            offsets: LeSlice::new(required(
                b,
                h,
                K::CLUSTER_OFFSETS,
                c.saturating_add(1).saturating_mul(4),
            )?),
            members: LeSlice::new(required(b, h, K::CLUSTER_MEMBERS, f.saturating_mul(4))?),
            codes: LeSlice::new(required(
                b,
                h,
                K::CLUSTER_CODES,
                f.saturating_mul(words as u64).saturating_mul(8),
            )?),
            words,
            mean: LeSlice::new(required(
                b,
                h,
                K::ITQ_MEAN,
                c.saturating_mul(dims).saturating_mul(4),
            )?),
            proj: LeSlice::new(required(
                b,
                h,
                K::ITQ_PROJ,
                c.saturating_mul(bits)
                    .saturating_mul(dims)
                    .saturating_mul(4),
            )?),
        };
        for (i, v) in view.centres.iter().enumerate() {
            if v >= h.frames {
                return Err(invalid(K::CLUSTER_CENTRES, i, "centre past the last frame"));
            }
        }
        let mut prev = 0u32;
        for (i, o) in view.offsets.iter().enumerate() {
            if (i == 0 && o != 0) || o < prev || o > h.frames {
                return Err(invalid(
                    K::CLUSTER_OFFSETS,
                    i,
                    "offsets must rise from 0 to frames",
                ));
            }
            prev = o;
        }
        if prev != h.frames {
            return Err(invalid(
                K::CLUSTER_OFFSETS,
                c as usize,
                "last offset must equal frames",
            ));
        }
        for (i, m) in view.members.iter().enumerate() {
            if m >= h.frames {
                return Err(invalid(K::CLUSTER_MEMBERS, i, "member past the last frame"));
            }
        }
        let mask = code_mask(h.code_bits);
        for (i, code) in view.codes_in(0, f as usize).enumerate() {
            if code.iter().zip(&mask).any(|(c, m)| c & !m != 0) {
                return Err(invalid(
                    K::CLUSTER_CODES,
                    i,
                    "code sets bits past code_bits",
                ));
            }
        }
        for (kind, s) in [(K::ITQ_MEAN, view.mean), (K::ITQ_PROJ, view.proj)] {
            if let Some(i) = s.iter().position(|v| !v.is_finite()) {
                return Err(invalid(kind, i, "not finite"));
            }
        }
        Ok(Some(view))
    }

    /// The int8 transition network, when the blob carries one.
    pub fn transition_net(&self) -> Option<&TransitionNet<'a>> {
        self.transition_net.as_ref()
    }

    /// The builder's validation figures for the transition network, when recorded.
    pub fn transition_report(&self) -> Option<TransitionReport> {
        let s = LeSlice::<f32>::new(section(self.bytes, &self.header, K::TRANSITION_REPORT)?);
        Some(TransitionReport {
            windows: s.get(0)?,
            linear: s.get(1)?,
            float: s.get(2)?,
            int8: s.get(3)?,
            train_seconds: s.get(4)?,
        })
    }

    /// `Some(h)`: the builder moved every take up or down until its standing ankles were
    /// at `h` metres, so that all takes stand on one floor (a pose from another file
    /// belongs on this floor too). `None`: the takes kept their recorded heights.
    pub fn floor_height(&self) -> Option<f32> {
        self.floor_height
    }

    /// The decoded header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Total blob size in bytes.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Always false for a validated blob (it has at least a header).
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// The leg chains foot locking uses (empty when the blob has none).
    pub fn legs(&self) -> &Legs {
        &self.legs
    }

    /// Metres node `n`'s legs slide from the first frame of its take to the node's frame
    /// (see [`search::slide`](crate::search::slide)); `None` when the blob has no legs or
    /// `n` is out of range.
    pub fn node_slide(&self, n: u32) -> Option<f32> {
        self.node_slide.get(n as usize)
    }

    /// Joints per pose.
    pub fn joints(&self) -> usize {
        self.header.joints as usize
    }

    /// Total frames.
    pub fn frames(&self) -> usize {
        self.header.frames as usize
    }

    /// Graph nodes.
    pub fn nodes(&self) -> usize {
        self.header.nodes as usize
    }

    /// Frames per second.
    pub fn fps(&self) -> f32 {
        self.header.fps
    }

    /// Parent of joint `j` (`None` for the root or past the end).
    pub fn parent(&self, j: usize) -> Option<usize> {
        match self.parents.get(j)? {
            NO_PARENT => None,
            p => Some(p as usize),
        }
    }

    /// Name of joint `j`.
    pub fn joint_name(&self, j: usize) -> Option<&'a str> {
        self.joint_names.get(j)
    }

    /// Sequence `s`.
    pub fn sequence(&self, s: usize) -> Option<SequenceRef> {
        let base = s.checked_mul(4)?;
        Some(SequenceRef {
            index: s as u32,
            first_frame: self.sequences.get(base)?,
            frames: self.sequences.get(base.checked_add(1)?)?,
            first_node: self.sequences.get(base.checked_add(2)?)?,
            nodes: self.sequences.get(base.checked_add(3)?)?,
        })
    }

    /// Name of sequence `s` (its source file).
    pub fn sequence_name(&self, s: usize) -> Option<&'a str> {
        self.sequence_names.get(s)
    }

    /// Number of sequences.
    pub fn sequence_count(&self) -> usize {
        self.header.sequences as usize
    }

    /// The sequence holding global frame `f` (binary search).
    pub fn sequence_of_frame(&self, f: u32) -> Option<SequenceRef> {
        self.find_sequence(|s| s.first_frame, f)
            .filter(|s| f < s.first_frame.saturating_add(s.frames))
    }

    /// Index of the sequence holding node `n`.
    pub fn node_sequence_index(&self, n: u32) -> Option<u32> {
        self.node_seq.get(n as usize)
    }

    /// The sequence holding node `n`.
    pub fn sequence_of_node(&self, n: u32) -> Option<SequenceRef> {
        self.sequence(self.node_seq.get(n as usize)? as usize)
    }

    fn find_sequence(&self, key: impl Fn(&SequenceRef) -> u32, v: u32) -> Option<SequenceRef> {
        let (mut lo, mut hi) = (0usize, self.sequence_count());
        // Invariant: the answer, if any, is in [lo, hi).
        while hi.saturating_sub(lo) > 1 {
            let mid = lo.saturating_add(hi.saturating_sub(lo) / 2);
            if key(&self.sequence(mid)?) <= v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.sequence(lo).filter(|s| key(s) <= v)
    }

    /// The last node of `seq` whose frame is at most `frame`.
    pub fn node_at_or_before(&self, seq: &SequenceRef, frame: u32) -> Option<u32> {
        if frame < seq.first_frame || seq.nodes == 0 {
            return None;
        }
        let stride = self.header.stride as u32;
        let last = seq.nodes.saturating_sub(1);
        let mut k = frame
            .saturating_sub(seq.first_frame)
            .checked_div(stride)?
            .min(last);
        // The take's final node sits on its last frame, closer than a full stride.
        let last_frame = seq.first_frame.saturating_add(seq.frames).saturating_sub(1);
        if k.saturating_add(1) == last && last_frame <= frame {
            k = last;
        }
        seq.first_node.checked_add(k)
    }

    /// The first node of `seq` whose frame is at least `frame`.
    pub fn node_at_or_after(&self, seq: &SequenceRef, frame: u32) -> Option<u32> {
        let stride = self.header.stride as u32;
        let rel = frame.saturating_sub(seq.first_frame);
        if rel > seq.frames.saturating_sub(1) || seq.nodes == 0 {
            return None;
        }
        if stride == 0 {
            return None;
        }
        let k = rel.div_ceil(stride).min(seq.nodes.saturating_sub(1));
        seq.first_node.checked_add(k)
    }

    /// Global frame of node `n`.
    pub fn node_frame(&self, n: u32) -> Option<u32> {
        self.node_frames.get(n as usize)
    }

    /// Edge index range `[start, end)` of node `n`.
    pub fn edge_range(&self, n: u32) -> Option<(usize, usize)> {
        let a = self.edge_offsets.get(n as usize)? as usize;
        let b = self.edge_offsets.get((n as usize).checked_add(1)?)? as usize;
        (a <= b).then_some((a, b))
    }

    /// Outgoing edges of node `n` (empty past the last node).
    pub fn edges(&self, n: u32) -> impl Iterator<Item = EdgeRef> + '_ {
        let (a, b) = self.edge_range(n).unwrap_or((0, 0));
        (a..b).filter_map(move |e| {
            Some(EdgeRef {
                target: self.edge_targets.get(e)?,
                kind: self.edge_kinds.get(e)?,
                cost: self.edge_costs.get(e)?,
            })
        })
    }

    /// Targets of node `n`'s transition edges (sequence edges left out, costs not read): the
    /// per-query bounds walk every edge of much of the graph and need nothing else.
    pub fn transition_targets(&self, n: u32) -> impl Iterator<Item = u32> + '_ {
        let (a, b) = self.edge_range(n).unwrap_or((0, 0));
        (a..b).filter_map(move |e| {
            (self.edge_kinds.get(e)? == edge_kind::TRANSITION)
                .then(|| self.edge_targets.get(e))
                .flatten()
        })
    }

    /// Node `n`'s transition edges as `(edge index, target)`; [`edge_cost`](Self::edge_cost)
    /// reads a cost only for the edges a search keeps.
    pub fn transitions(&self, n: u32) -> impl Iterator<Item = (usize, u32)> + '_ {
        let (a, b) = self.edge_range(n).unwrap_or((0, 0));
        (a..b).filter_map(move |e| {
            (self.edge_kinds.get(e)? == edge_kind::TRANSITION)
                .then(|| self.edge_targets.get(e).map(|t| (e, t)))
                .flatten()
        })
    }

    /// Cost of edge `e` (an index from [`transitions`](Self::transitions)).
    pub fn edge_cost(&self, e: usize) -> Option<f32> {
        self.edge_costs.get(e)
    }

    /// The edge `from -> to`, if any (binary search: targets are sorted per node).
    pub fn find_edge(&self, from: u32, to: u32) -> Option<EdgeRef> {
        let (mut lo, mut hi) = self.edge_range(from)?;
        while lo < hi {
            let mid = lo.saturating_add(hi.saturating_sub(lo) / 2);
            let t = self.edge_targets.get(mid)?;
            if t == to {
                return Some(EdgeRef {
                    target: t,
                    kind: self.edge_kinds.get(mid)?,
                    cost: self.edge_costs.get(mid)?,
                });
            } else if t < to {
                lo = mid.saturating_add(1);
            } else {
                hi = mid;
            }
        }
        None
    }

    /// Edge count.
    pub fn edge_count(&self) -> usize {
        self.header.edges as usize
    }

    /// Writes the global joint positions of frame `f` into `out` (at least `joints` long).
    /// Returns `None` when `f` is past the last frame or `out` is too short.
    pub fn pose(&self, f: usize, out: &mut [[f32; 3]]) -> Option<()> {
        let j = self.joints();
        let root = self.root_position(f)?;
        let scale = self.header.pose_scale;
        let dims = j.checked_mul(3)?;
        let start = f.checked_mul(dims)?;
        let rel = self.poses.slice(start, start.checked_add(dims)?)?;
        let out = out.get_mut(..j)?;
        let mut rel = rel.iter();
        for p in out.iter_mut() {
            for (v, r) in p.iter_mut().zip(root) {
                *v = r + rel.next()? as f32 * scale;
            }
        }
        Some(())
    }

    /// Like [`pose`](Self::pose), but `x` and `z` relative to the root's (the height stays
    /// global): what the floor-aligned distance needs, with smaller sums.
    pub fn pose_on_root(&self, f: usize, out: &mut [[f32; 3]]) -> Option<()> {
        let out = out.get_mut(..self.joints())?;
        for (p, q) in out.iter_mut().zip(self.joints_on_root(f)?) {
            *p = q;
        }
        Some(())
    }

    /// [`pose_on_root`](Self::pose_on_root) as an iterator over the joints, decoded as it
    /// goes (`None` past the last frame).
    #[inline]
    pub fn joints_on_root(&self, f: usize) -> Option<impl Iterator<Item = [f32; 3]> + 'a> {
        let root_y = self.root.get(f.checked_mul(3)?.checked_add(1)?)?;
        let scale = self.header.pose_scale;
        let dims = self.joints().checked_mul(3)?;
        let start = f.checked_mul(dims)?;
        let rel = self.poses.slice(start, start.checked_add(dims)?)?;
        Some(rel.as_bytes().chunks_exact(6).map(move |r| match *r {
            [x0, x1, y0, y1, z0, z1] => {
                let v = |lo, hi| i16::from_le_bytes([lo, hi]) as f32 * scale;
                [v(x0, x1), root_y + v(y0, y1), v(z0, z1)]
            }
            _ => [0.0; 3], // chunks_exact(6) yields only six-byte chunks
        }))
    }

    /// Position of joint `j` in frame `f` relative to the frame's root (`None` past the last
    /// frame or joint); add [`root_position`](Self::root_position) for the global one.
    #[inline]
    pub fn joint_offset(&self, f: usize, j: usize) -> Option<[f32; 3]> {
        if j >= self.joints() {
            return None;
        }
        let scale = self.header.pose_scale;
        let at = f
            .checked_mul(self.joints())?
            .checked_add(j)?
            .checked_mul(3)?;
        let rel = self.poses.slice(at, at.checked_add(3)?)?;
        let mut out = [0.0f32; 3];
        for (v, r) in out.iter_mut().zip(rel.iter()) {
            *v = r as f32 * scale;
        }
        Some(out)
    }

    /// Global root position of frame `f`.
    pub fn root_position(&self, f: usize) -> Option<[f32; 3]> {
        let b = f.checked_mul(3)?;
        Some([
            self.root.get(b)?,
            self.root.get(b.checked_add(1)?)?,
            self.root.get(b.checked_add(2)?)?,
        ])
    }

    /// The penalty-reduction curve of transition selection (may be empty).
    pub fn penalty_curve(&self) -> LeSlice<'a, f32> {
        self.penalty_curve
    }

    /// Local joint rotations of the source skeleton, when the blob has them.
    pub fn rotations(&self) -> Option<&RotationsView<'a>> {
        self.rotations.as_ref()
    }

    /// The rest-offset set of the take holding global frame `f` (`None` without rotations
    /// or past the last frame): a result's BVH uses its first segment's.
    pub fn rest_offset_set(&self, f: u32) -> Option<usize> {
        let seq = self.sequence_of_frame(f)?;
        self.rotations()?
            .skeleton()
            .take_offset_set(seq.index as usize)
    }

    /// The pose-search index, when the blob has one.
    pub fn index(&self) -> Option<&IndexView<'a>> {
        self.index.as_ref()
    }

    /// Bytes of each listed section, for reports.
    pub fn section_sizes(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        self.header.sections.iter().map(|s| (s.kind.name(), s.len))
    }
}
