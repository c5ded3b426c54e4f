//! Motion graph construction (DESIGN.md, pipeline steps 2-4).
//!
//! Data flows through the submodules in this order:
//! [`nodes`] (a node every `stride` frames) -> [`distance`] (the node distance `d`) ->
//! [`candidates`] (the `M` nearest nodes of every node, never a dense matrix) ->
//! [`submodular`] (lazy-greedy facility location picks the transition nodes) ->
//! [`knn`] (transition edges, CSR) -> [`scc`] (largest strongly connected component).

pub mod candidates;
pub mod distance;
pub mod knn;
pub mod nodes;
pub mod scc;
pub mod submodular;
#[cfg(test)]
pub(crate) mod synth;

use indicatif::{ProgressBar, ProgressStyle};

/// Frames `[start, start + len)` of [`Database::positions`], counted in frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeqRange {
    /// First frame.
    pub start: usize,
    /// Number of frames.
    pub len: usize,
}

/// The motion database a graph is built from.
#[derive(Clone, Copy, Debug)]
pub struct Database<'a> {
    /// Joints per frame (17 for the canonical layout).
    pub joints: usize,
    /// Frames per second.
    pub fps: f32,
    /// Joint positions, frame-major, `joints` per frame, metres, Y up.
    pub positions: &'a [[f32; 3]],
    /// The sequences (takes) inside `positions`.
    pub sequences: &'a [SeqRange],
}

/// Parameters of the graph build; [`Default`] gives the paper's values.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphOptions {
    /// Frames between consecutive nodes of a sequence (I = 20).
    pub stride: usize,
    /// Number of transition nodes k; `None` picks it at the knee of the penalty curve.
    pub transitions: Option<usize>,
    /// Transition edges per transition node (5-NN).
    pub knn: usize,
    /// Weight of the pose term in `d` (0.7).
    pub alpha: f32,
    /// Length of every node's candidate-neighbour list (M).
    pub candidates: usize,
    /// Frames in the motion window ending at a node (10 frames -> 9 differences).
    pub motion_window: usize,
    /// Nodes of the same sequence closer than this many frames are never linked.
    pub min_jump_frames: usize,
    /// When k comes from the knee rule, raise it (along the same greedy order) until the
    /// largest strongly connected component holds at least this fraction of the nodes: a
    /// search can only reach what is connected, and on data made of many short takes the
    /// knee alone leaves most takes without a way in or out. The component is the one a
    /// search can walk ([`scc::largest_playable_scc`]: no two jumps back to back), not the
    /// plain node graph's. 0 keeps the plain knee.
    pub min_scc: f32,
    /// Also make the last node of every take a transition node: otherwise a take whose end
    /// was not selected is a dead end, and a query matching its last frames (often the
    /// idle pose takes end in) has nowhere to go.
    pub link_take_ends: bool,
}

impl Default for GraphOptions {
    fn default() -> Self {
        GraphOptions {
            stride: 20,
            transitions: None,
            knn: 5,
            alpha: 0.7,
            candidates: 32,
            motion_window: 10,
            min_jump_frames: 40,
            min_scc: 0.9,
            link_take_ends: true,
        }
    }
}

/// What an edge carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeKind {
    /// The database sub-clip between two consecutive nodes of a sequence.
    Sequence,
    /// A jump between two similar nodes (the clip is generated later).
    Transition,
}

/// The motion graph: nodes, CSR adjacency and what the selection saw.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    /// Global frame index of each node.
    pub node_frame: Vec<u32>,
    /// Sequence of each node.
    pub node_seq: Vec<u32>,
    /// CSR row offsets, `nodes + 1` entries.
    pub edge_offsets: Vec<u32>,
    /// Edge targets, sorted by source then target.
    pub edge_targets: Vec<u32>,
    /// Edge kinds, parallel to `edge_targets`.
    pub edge_kinds: Vec<EdgeKind>,
    /// Edge costs: the node distance `d` for transitions, 0 for sequence edges.
    pub edge_costs: Vec<f32>,
    /// Selected transition nodes, in selection order.
    pub transition_nodes: Vec<u32>,
    /// F(A_k) for k = 1..=len (the paper's Fig. 3).
    pub penalty_curve: Vec<f64>,
    /// The k actually used (`transition_nodes.len()`).
    pub chosen_k: usize,
    /// The knee of `penalty_curve`, `None` when the curve is empty.
    pub knee_k: Option<usize>,
    /// D_pose, the pose-distance normaliser.
    pub pose_norm: f32,
    /// D_mot, the motion-distance normaliser.
    pub motion_norm: f32,
    /// Nodes in the largest strongly connected component a search can walk (a jump into a
    /// node plays on to a later node before jumping again).
    pub largest_scc_nodes: usize,
}

impl Graph {
    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.node_frame.len()
    }

    /// Outgoing edges of `node` as (target, kind, cost); empty for an unknown node.
    pub fn edges(&self, node: usize) -> impl Iterator<Item = (u32, EdgeKind, f32)> + '_ {
        let (lo, hi) = match (self.edge_offsets.get(node), self.edge_offsets.get(node + 1)) {
            (Some(&lo), Some(&hi)) => (lo as usize, hi as usize),
            _ => (0, 0),
        };
        (lo..hi).map(move |e| (self.edge_targets[e], self.edge_kinds[e], self.edge_costs[e]))
    }
}

/// Why a graph could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    /// `joints == 0`.
    #[error("the database has no joints")]
    NoJoints,
    /// `positions.len()` is not a whole number of frames.
    #[error("{len} joint positions are not a whole number of {joints}-joint frames")]
    RaggedPositions {
        /// Length of `positions`.
        len: usize,
        /// Joints per frame.
        joints: usize,
    },
    /// A sequence reaches past the end of `positions`.
    #[error(
        "sequence {index} (frames {start}..{end}) lies outside the {frames} frames of the database"
    )]
    SequenceOutOfRange {
        /// Index into `sequences`.
        index: usize,
        /// Its first frame.
        start: usize,
        /// One past its last frame.
        end: usize,
        /// Frames in the database.
        frames: usize,
    },
    /// Every sequence is empty (or there are none).
    #[error("no frames: the database has no non-empty sequence")]
    NoFrames,
    /// The database is too large for the graph's `u32` indices.
    #[error("{frames} frames exceed the u32 index range of the graph")]
    TooManyFrames {
        /// Frames in the database.
        frames: usize,
    },
    /// A joint position is NaN or infinite.
    #[error("non-finite joint position in frame {frame}")]
    NonFinite {
        /// The global frame holding it.
        frame: usize,
    },
    /// `stride == 0`.
    #[error("node stride must be at least 1 frame")]
    ZeroStride,
    /// `motion_window < 2`: no frame-to-frame difference to compare.
    #[error("motion window must be at least 2 frames, got {0}")]
    MotionWindowTooShort(usize),
    /// `alpha` outside `[0, 1]`.
    #[error("alpha must lie in [0, 1], got {0}")]
    BadAlpha(f32),
}

/// Check the database and options before any work starts; returns the number of frames.
fn validate(db: &Database, opts: &GraphOptions) -> Result<usize, GraphError> {
    if db.joints == 0 {
        return Err(GraphError::NoJoints);
    }
    if opts.stride == 0 {
        return Err(GraphError::ZeroStride);
    }
    if opts.motion_window < 2 {
        return Err(GraphError::MotionWindowTooShort(opts.motion_window));
    }
    if !(0.0..=1.0).contains(&opts.alpha) {
        return Err(GraphError::BadAlpha(opts.alpha));
    }
    if db.joints == 0 || db.positions.len() % db.joints != 0 {
        return Err(GraphError::RaggedPositions {
            len: db.positions.len(),
            joints: db.joints,
        });
    }
    let frames = db.positions.len() / db.joints;
    if frames > u32::MAX as usize {
        return Err(GraphError::TooManyFrames { frames });
    }
    for (index, s) in db.sequences.iter().enumerate() {
        let end = s.start.saturating_add(s.len);
        if end > frames {
            return Err(GraphError::SequenceOutOfRange {
                index,
                start: s.start,
                end,
                frames,
            });
        }
    }
    if db.sequences.iter().all(|s| s.len == 0) {
        return Err(GraphError::NoFrames);
    }
    // Only frames inside sequences are ever read; a NaN there would poison every ordering.
    for s in db.sequences {
        for f in s.start..s.start + s.len {
            let pose = &db.positions[f * db.joints..(f + 1) * db.joints];
            if pose.iter().flatten().any(|x| !x.is_finite()) {
                return Err(GraphError::NonFinite { frame: f });
            }
        }
    }
    Ok(frames)
}

/// A progress bar for a build step; indicatif hides it when stderr is not a terminal.
pub(crate) fn progress(len: usize, msg: &'static str) -> ProgressBar {
    if cfg!(test) {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({eta})")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    ProgressBar::new(len as u64)
        .with_style(style)
        .with_message(msg)
}

/// Build the motion graph of `db`.
///
/// Steps: nodes and sequence edges; the normalisers D_pose and D_mot from a deterministic
/// sample of node pairs; every node's `opts.candidates` nearest nodes; lazy-greedy facility
/// location over those lists to pick the transition nodes (k = `opts.transitions`, or the
/// knee of the penalty curve); `opts.knn` transition edges per transition node, both ways;
/// the largest SCC. The result depends only on the inputs, not on thread scheduling.
pub fn build_graph(db: &Database, opts: &GraphOptions) -> Result<Graph, GraphError> {
    validate(db, opts)?;
    let nodes = nodes::place_nodes(db, opts.stride, opts.motion_window);
    if nodes.is_empty() {
        return Err(GraphError::NoFrames);
    }
    let metric = distance::NodeMetric::new(db, &nodes, opts.motion_window, opts.alpha);
    let (pose_norm, motion_norm) = distance::normalisers(&metric, &nodes, opts.min_jump_frames);
    let metric = metric.with_norms(pose_norm, motion_norm);

    let cands = candidates::compute(&nodes, &metric, opts.candidates, opts.min_jump_frames);
    let selection = submodular::select(&nodes, &cands);
    let knee_k = submodular::knee(&selection.curve);
    let order = &selection.order;
    let ends: Vec<u32> = if opts.link_take_ends {
        (0..nodes.len())
            .filter(|&u| {
                let first = u == 0 || nodes.seq[u - 1] != nodes.seq[u];
                let last = u + 1 == nodes.len() || nodes.seq[u + 1] != nodes.seq[u];
                nodes.eligible[u] && (first || last)
            })
            .map(|u| u as u32)
            .collect()
    } else {
        Vec::new()
    };
    let with_ends = |k: usize| {
        let mut t = order[..k].to_vec();
        let picked: std::collections::HashSet<u32> = t.iter().copied().collect();
        t.extend(ends.iter().filter(|e| !picked.contains(e)));
        t
    };
    let with_k = |k: usize| {
        let edges = knn::build_edges(&nodes, &cands, &with_ends(k), opts.knn);
        let scc = scc::largest_playable_scc(&edges.offsets, &edges.targets, &edges.kinds);
        (edges, scc)
    };
    let mut chosen_k = opts.transitions.or(knee_k).unwrap_or(0).min(order.len());
    let (mut edges, mut largest_scc_nodes) = with_k(chosen_k);
    let mut wanted = (opts.min_scc.clamp(0.0, 1.0) as f64 * nodes.len() as f64).ceil() as usize;
    if opts.transitions.is_none() && largest_scc_nodes < wanted {
        // Take ends and one-node takes can never be walked through, so even every node a
        // transition node may connect less than `min_scc` of them: then aim for `min_scc`
        // of what that most connected graph reaches.
        let ceiling = with_k(order.len()).1;
        wanted = wanted.min((opts.min_scc.clamp(0.0, 1.0) as f64 * ceiling as f64).ceil() as usize);
    }
    if opts.transitions.is_none() && largest_scc_nodes < wanted {
        // Smallest k on the greedy order that connects enough nodes (binary search: the
        // component only grows as edges are added, up to the tie-breaking of 5-NN lists).
        let (mut lo, mut hi) = (chosen_k, order.len());
        while lo + 1 < hi {
            let mid = lo + (hi - lo) / 2;
            if with_k(mid).1 >= wanted {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        chosen_k = hi;
        (edges, largest_scc_nodes) = with_k(chosen_k);
    }
    let transition_nodes = with_ends(chosen_k);
    Ok(Graph {
        node_frame: nodes.frame,
        node_seq: nodes.seq,
        edge_offsets: edges.offsets,
        edge_targets: edges.targets,
        edge_kinds: edges.kinds,
        edge_costs: edges.costs,
        transition_nodes,
        penalty_curve: selection.curve,
        chosen_k,
        knee_k,
        pose_norm,
        motion_norm,
        largest_scc_nodes,
    })
}

#[cfg(test)]
mod tests {
    use super::synth::{self, Gait};
    use super::*;

    fn small() -> (Vec<[f32; 3]>, Vec<SeqRange>) {
        synth::database(&[
            (300, Gait::walk(0)),
            (250, Gait::walk(1)),
            (280, Gait::turn(2)),
            (200, Gait::stand(3)),
            (260, Gait::walk(4)),
            (5, Gait::walk(5)),
            (1, Gait::stand(6)),
        ])
    }

    fn db<'a>(p: &'a [[f32; 3]], s: &'a [SeqRange]) -> Database<'a> {
        synth::at_30fps(p, s)
    }

    #[test]
    fn builds_a_consistent_graph() {
        let (p, s) = small();
        // min_scc 0: the plain knee, so that chosen_k == knee_k below.
        let opts = GraphOptions {
            min_scc: 0.0,
            ..GraphOptions::default()
        };
        let g = build_graph(&db(&p, &s), &opts).unwrap();
        assert_eq!(g.edge_offsets.len(), g.nodes() + 1);
        assert_eq!(
            *g.edge_offsets.last().unwrap() as usize,
            g.edge_targets.len()
        );
        assert_eq!(g.edge_kinds.len(), g.edge_targets.len());
        assert_eq!(g.edge_costs.len(), g.edge_targets.len());
        assert!(g.transition_nodes.len() >= g.chosen_k);
        assert_eq!(Some(g.chosen_k), g.knee_k);
        assert!(g.chosen_k > 0 && g.pose_norm > 0.0 && g.motion_norm > 0.0);
        assert!(g.largest_scc_nodes > 1 && g.largest_scc_nodes <= g.nodes());
        // CSR sorted by source, then target, without duplicates
        for u in 0..g.nodes() {
            let t: Vec<u32> = g.edges(u).map(|e| e.0).collect();
            assert!(
                t.windows(2).all(|w| w[0] < w[1]),
                "row {u} not strictly sorted"
            );
            assert!(!t.contains(&(u as u32)), "self loop at {u}");
        }
        // the 1-frame and 5-frame sequences keep their nodes but never get transitions
        let short: Vec<usize> = (0..g.nodes()).filter(|&u| g.node_seq[u] >= 5).collect();
        assert_eq!(short.len(), 3); // frames 0 and 4 of the 5-frame one, frame 0 of the 1-frame one
        for u in short {
            assert!(g.edges(u).all(|e| e.1 == EdgeKind::Sequence));
        }
    }

    /// Transitions go both ways (the blob requires it) whatever the node stride, including
    /// strides at or past `min_jump_frames`, where consecutive nodes of a take are far
    /// enough apart to be linked but already share their sequence edge.
    #[test]
    fn every_transition_has_its_reverse_at_any_stride() {
        let (p, s) = small();
        for stride in [20, 40, 45, 60, 150] {
            let opts = GraphOptions {
                stride,
                transitions: Some(usize::MAX),
                ..GraphOptions::default()
            };
            let g = build_graph(&db(&p, &s), &opts).unwrap();
            let mut transitions = 0;
            for u in 0..g.nodes() {
                for (v, kind) in g.edges(u).map(|e| (e.0, e.1)) {
                    if kind == EdgeKind::Transition {
                        transitions += 1;
                        assert!(
                            g.edges(v as usize)
                                .any(|r| r.0 == u as u32 && r.1 == EdgeKind::Transition),
                            "stride {stride}: transition {u} -> {v} has no reverse transition"
                        );
                    }
                }
            }
            assert!(transitions > 0, "stride {stride}: no transitions at all");
        }
    }

    #[test]
    fn explicit_k_is_respected_and_clamped() {
        let (p, s) = small();
        let opts = GraphOptions {
            transitions: Some(7),
            link_take_ends: false,
            ..GraphOptions::default()
        };
        let g = build_graph(&db(&p, &s), &opts).unwrap();
        assert_eq!(g.chosen_k, 7);
        assert_eq!(g.transition_nodes.len(), 7);
        // With take ends linked, the selected 7 come first and every long take's first
        // and last nodes are transition nodes too.
        let with_ends = build_graph(
            &db(&p, &s),
            &GraphOptions {
                link_take_ends: true,
                ..opts.clone()
            },
        )
        .unwrap();
        assert_eq!(&with_ends.transition_nodes[..7], &g.transition_nodes[..]);
        for u in 0..with_ends.nodes() {
            let seq = &with_ends.node_seq;
            let take_end =
                u + 1 == seq.len() || seq[u + 1] != seq[u] || u == 0 || seq[u - 1] != seq[u];
            let long = s[with_ends.node_seq[u] as usize].len >= opts.motion_window;
            if take_end && long {
                assert!(
                    with_ends.transition_nodes.contains(&(u as u32)),
                    "take end {u}"
                );
            }
        }
        let opts = GraphOptions {
            transitions: Some(1_000_000),
            ..GraphOptions::default()
        };
        let g = build_graph(&db(&p, &s), &opts).unwrap();
        assert_eq!(g.chosen_k, g.penalty_curve.len());
    }

    #[test]
    fn build_is_deterministic() {
        let (p, s) = small();
        let opts = GraphOptions::default();
        let a = build_graph(&db(&p, &s), &opts).unwrap();
        let b = build_graph(&db(&p, &s), &opts).unwrap();
        assert_eq!(a, b);
        // and independent of the thread count
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let c = pool.install(|| build_graph(&db(&p, &s), &opts).unwrap());
        assert_eq!(a, c);
    }

    #[test]
    fn odd_input_is_an_error_not_a_panic() {
        let (p, s) = small();
        let opts = GraphOptions::default();
        let mut bad = db(&p, &s);
        bad.joints = 0;
        assert_eq!(build_graph(&bad, &opts), Err(GraphError::NoJoints));
        let empty = [SeqRange { start: 0, len: 0 }];
        assert_eq!(
            build_graph(&db(&p, &empty), &opts),
            Err(GraphError::NoFrames)
        );
        assert_eq!(build_graph(&db(&p, &[]), &opts), Err(GraphError::NoFrames));
        assert_eq!(build_graph(&db(&[], &[]), &opts), Err(GraphError::NoFrames));
        let past = [SeqRange {
            start: usize::MAX,
            len: 2,
        }];
        assert!(matches!(
            build_graph(&db(&p, &past), &opts),
            Err(GraphError::SequenceOutOfRange { index: 0, .. })
        ));
        assert!(matches!(
            build_graph(&db(&p[..p.len() - 1], &s), &opts),
            Err(GraphError::RaggedPositions { .. })
        ));
        let mut nan = p.clone();
        nan[synth::JOINTS * 3][1] = f32::NAN;
        assert_eq!(
            build_graph(&db(&nan, &s), &opts),
            Err(GraphError::NonFinite { frame: 3 })
        );
        for (o, e) in [
            (
                GraphOptions {
                    stride: 0,
                    ..opts.clone()
                },
                GraphError::ZeroStride,
            ),
            (
                GraphOptions {
                    motion_window: 1,
                    ..opts.clone()
                },
                GraphError::MotionWindowTooShort(1),
            ),
        ] {
            assert_eq!(build_graph(&db(&p, &s), &o), Err(e));
        }
        let o = GraphOptions {
            alpha: f32::NAN,
            ..opts.clone()
        };
        assert!(matches!(
            build_graph(&db(&p, &s), &o),
            Err(GraphError::BadAlpha(_))
        ));
        // degenerate but valid: one 1-frame sequence, zero candidates, alpha 0 or 1
        let one = [SeqRange { start: 0, len: 1 }];
        let g = build_graph(&db(&p, &one), &opts).unwrap();
        assert_eq!((g.nodes(), g.edge_targets.len(), g.chosen_k), (1, 0, 0));
        for o in [
            GraphOptions {
                candidates: 0,
                ..opts.clone()
            },
            GraphOptions {
                alpha: 0.0,
                knn: 0,
                ..opts.clone()
            },
            GraphOptions {
                alpha: 1.0,
                min_jump_frames: 0,
                ..opts.clone()
            },
        ] {
            build_graph(&db(&p, &s), &o).unwrap();
        }
    }

    /// The target scale: 6,600 nodes (131k frames). Run with
    /// `cargo test --release -p mograph graph -- --ignored --nocapture`;
    /// `MOGRAPH_SCALE_SEQS=300` makes it 30,000 nodes (100 per sequence).
    #[test]
    #[ignore]
    fn scale_6600_nodes() {
        let seqs: usize = std::env::var("MOGRAPH_SCALE_SEQS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(66);
        let specs: Vec<(usize, Gait)> = (0..seqs)
            .map(|i| {
                let g = match i % 3 {
                    0 => Gait::walk(i),
                    1 => Gait::turn(i),
                    _ => Gait::stand(i),
                };
                (1981, g)
            })
            .collect();
        let (p, s) = synth::database(&specs);
        let t = std::time::Instant::now();
        let g = build_graph(&db(&p, &s), &GraphOptions::default()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        eprintln!(
            "{} nodes, k = {}, largest SCC {}, {} edges: {secs:.2} s",
            g.nodes(),
            g.chosen_k,
            g.largest_scc_nodes,
            g.edge_targets.len()
        );
        assert_eq!(g.nodes(), 100 * seqs);
    }
}
