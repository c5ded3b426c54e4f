//! The postcard-encoded blob header.

use serde::{Deserialize, Serialize};

/// Most sections a header may list.
pub const MAX_SECTIONS: usize = 32;

/// Identifies a section. Stored as a plain `u16` so that a reader can name an unknown
/// section in its error instead of failing to decode the header.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SectionKind(pub u16);

impl SectionKind {
    /// `u16` parent per joint, [`NO_PARENT`](super::NO_PARENT) for the root.
    pub const JOINT_PARENTS: Self = Self(1);
    /// String table of joint names.
    pub const JOINT_NAMES: Self = Self(2);
    /// String table of sequence (take) names.
    pub const SEQUENCE_NAMES: Self = Self(3);
    /// Per sequence: first frame, frame count, first node, node count (`u32` each).
    pub const SEQUENCES: Self = Self(4);
    /// Per frame: global root (joint 0) position, `f32` x, y, z in metres.
    pub const ROOT: Self = Self(5);
    /// Per frame and joint: position relative to the root, `i16` x, y, z in `pose_scale` units.
    pub const POSES: Self = Self(6);
    /// Per node: its global frame index (`u32`).
    pub const NODE_FRAMES: Self = Self(7);
    /// CSR row starts, `nodes + 1` `u32`.
    pub const EDGE_OFFSETS: Self = Self(8);
    /// Per edge: target node (`u32`).
    pub const EDGE_TARGETS: Self = Self(9);
    /// Per edge: cost (`f32`, 0 for sequence edges).
    pub const EDGE_COSTS: Self = Self(10);
    /// Per edge: kind (`u8`, see [`edge_kind`](super::edge_kind)).
    pub const EDGE_KINDS: Self = Self(11);
    /// Penalty reduction F(A_k) after each transition pick (`f32`), for `inspect`.
    pub const PENALTY_CURVE: Self = Self(12);
    /// Per cluster: medoid frame (`u32`).
    pub const CLUSTER_CENTRES: Self = Self(13);
    /// CSR starts into `CLUSTER_MEMBERS`, `clusters + 1` `u32`.
    pub const CLUSTER_OFFSETS: Self = Self(14);
    /// Frames grouped by cluster (`u32`).
    pub const CLUSTER_MEMBERS: Self = Self(15);
    /// ITQ code of each member, in member order: `ceil(code_bits / 64)` `u64` words per
    /// member, low word first, low `code_bits` bits used (the rest 0).
    pub const CLUSTER_CODES: Self = Self(16);
    /// Per cluster: mean of the centre-aligned pose vectors (`f32`, `3 * joints`).
    pub const ITQ_MEAN: Self = Self(17);
    /// Per cluster: projection, `code_bits x 3 * joints` `f32` (PCA then ITQ rotation).
    pub const ITQ_PROJ: Self = Self(18);
    /// The int8 transition network (layout in `transition`).
    pub const TRANSITION_NET: Self = Self(19);
    /// Per-frame local joint rotations of the source skeleton (layout in `rotations`).
    pub const ROTATIONS: Self = Self(20);
    /// The source skeleton for the rotations (layout in `rotations`).
    pub const SOURCE_SKELETON: Self = Self(21);
    /// Per node: its sequence (`u32`), for O(1) lookups in the search's inner loops.
    pub const NODE_SEQ: Self = Self(22);
    /// What the builder measured of the transition network on its validation takes
    /// (`f32`, see [`TransitionReport`](super::TransitionReport)); for `inspect` only.
    pub const TRANSITION_REPORT: Self = Self(23);
    /// Per leg: hip, knee and ankle joints and the ankle's rest height, for foot locking
    /// (layout in [`legs`](super::legs)).
    pub const LEG_CHAINS: Self = Self(24);
    /// The height (`f32`, metres, Y up) the builder moved every take's standing ankles to,
    /// so that all takes share one floor; absent when the takes keep their recorded
    /// heights. Query poses from other files belong on the same floor.
    pub const FLOOR_HEIGHT: Self = Self(25);
    /// Per node: metres its legs' ankles slide from the first frame of its take to the
    /// node's frame (`f32`, see [`search::slide`](crate::search::slide)); present exactly
    /// when `LEG_CHAINS` is, so the completion's foot-slide term needs no pass over the
    /// frames at query time.
    pub const NODE_SLIDE: Self = Self(26);

    /// A short name for messages.
    pub fn name(self) -> &'static str {
        match self.0 {
            1 => "joint_parents",
            2 => "joint_names",
            3 => "sequence_names",
            4 => "sequences",
            5 => "root",
            6 => "poses",
            7 => "node_frames",
            8 => "edge_offsets",
            9 => "edge_targets",
            10 => "edge_costs",
            11 => "edge_kinds",
            12 => "penalty_curve",
            13 => "cluster_centres",
            14 => "cluster_offsets",
            15 => "cluster_members",
            16 => "cluster_codes",
            17 => "itq_mean",
            18 => "itq_proj",
            19 => "transition_net",
            20 => "rotations",
            21 => "source_skeleton",
            22 => "node_seq",
            23 => "transition_report",
            24 => "leg_chains",
            25 => "floor_height",
            26 => "node_slide",
            _ => "unknown",
        }
    }
}

/// One entry of the section table: where a section's bytes are in the blob.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Section {
    /// What the section holds.
    pub kind: SectionKind,
    /// Byte offset from the start of the blob (a multiple of `SECTION_ALIGN`).
    pub offset: u32,
    /// Length in bytes.
    pub len: u32,
}

/// Arena bytes a query kind needs with its default options, precomputed by the builder
/// so a host can reserve memory before it opens the runtime. The runtime recomputes the
/// exact figure for any other options.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArenaHint {
    /// Query kind (0 pose search, 1 completion, 2 prediction).
    pub query: u8,
    /// Bytes.
    pub bytes: u32,
}

/// Counts and parameters of the blob, followed by its section table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// FNV-1a of the section schema this blob was written against.
    pub schema_hash: u32,
    /// Frame rate of every sequence.
    pub fps: f32,
    /// Joints per pose.
    pub joints: u16,
    /// Total frames over all sequences.
    pub frames: u32,
    /// Number of sequences (takes).
    pub sequences: u32,
    /// Graph nodes.
    pub nodes: u32,
    /// Graph edges (sequence and transition).
    pub edges: u32,
    /// Frames between consecutive nodes of a sequence (the paper's I).
    pub stride: u16,
    /// Nodes chosen as transition nodes.
    pub transition_nodes: u32,
    /// Nodes in the largest strongly connected component.
    pub largest_scc_nodes: u32,
    /// D_pose: the pose-distance scale node distances were normalized by (metres).
    pub pose_norm: f32,
    /// D_mot: the motion-distance scale node distances were normalized by.
    pub motion_norm: f32,
    /// Metres per `i16` unit in the `poses` section.
    pub pose_scale: f32,
    /// Pose-search clusters (0 when the blob has no index).
    pub clusters: u16,
    /// Bits per ITQ code (1..=128 with an index; see [`MAX_CODE_BITS`](super::MAX_CODE_BITS)).
    pub code_bits: u8,
    /// CRC-32 of every byte after the header's padding.
    pub payload_crc: u32,
    /// Arena sizes for default queries.
    pub arena: heapless::Vec<ArenaHint, 4>,
    /// The section table, in increasing offset order.
    pub sections: heapless::Vec<Section, MAX_SECTIONS>,
}
