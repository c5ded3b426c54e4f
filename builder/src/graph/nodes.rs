//! Node placement: a node every `stride` frames of each sequence, plus one on its last frame.

use super::Database;

/// The graph's nodes, in sequence order (a sequence's nodes are consecutive indices).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Nodes {
    /// Global frame of each node.
    pub frame: Vec<u32>,
    /// Sequence of each node.
    pub seq: Vec<u32>,
    /// First global frame of the node's sequence (where motion windows are clamped).
    pub seq_start: Vec<u32>,
    /// Whether the node may take part in transitions (its sequence spans a motion window).
    pub eligible: Vec<bool>,
}

impl Nodes {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.frame.len()
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.frame.is_empty()
    }

    /// Indices of the nodes that may take part in transitions, ascending.
    pub fn eligible_ids(&self) -> Vec<u32> {
        (0..self.len() as u32)
            .filter(|&u| self.eligible[u as usize])
            .collect()
    }

    /// True when `u` and `v` must not be linked: the same node, or the same sequence and
    /// fewer than `min_jump` frames apart (that jump would only skip or repeat a sub-clip),
    /// or consecutive nodes of one sequence, however far apart (with a stride of
    /// `min_jump` or more): their sequence edge already joins them, and a blob holds one
    /// edge per pair, so a transition there would have no reverse edge.
    #[inline]
    pub fn too_close(&self, u: usize, v: usize, min_jump: usize) -> bool {
        u == v
            || (self.seq[u] == self.seq[v]
                && ((self.frame[u].abs_diff(self.frame[v]) as usize) < min_jump
                    || u.abs_diff(v) == 1))
    }

    /// Sequence edges `(i, i + 1)` between consecutive nodes of one sequence.
    pub fn sequence_edges(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (1..self.len())
            .filter(|&i| self.seq[i - 1] == self.seq[i])
            .map(|i| (i as u32 - 1, i as u32))
    }
}

/// Place the nodes of `db`; the caller has validated the ranges (see `validate`).
///
/// The node on a sequence's last frame means every frame lies on some sequence edge; the
/// last edge of a sequence is then shorter than `stride`. Empty sequences get no node.
pub fn place_nodes(db: &Database, stride: usize, motion_window: usize) -> Nodes {
    let mut n = Nodes::default();
    for (si, s) in db.sequences.iter().enumerate() {
        if s.len == 0 {
            continue;
        }
        let last = s.start + s.len - 1;
        let eligible = s.len >= motion_window;
        let mut push = |f: usize| {
            n.frame.push(f as u32);
            n.seq.push(si as u32);
            n.seq_start.push(s.start as u32);
            n.eligible.push(eligible);
        };
        for f in (s.start..=last).step_by(stride) {
            push(f);
        }
        if (last - s.start) % stride != 0 {
            push(last);
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::super::SeqRange;
    use super::*;

    fn nodes(seqs: &[SeqRange], stride: usize) -> Nodes {
        let frames = seqs.iter().map(|s| s.start + s.len).max().unwrap_or(0);
        let positions = vec![[0.0f32; 3]; frames];
        let db = Database {
            joints: 1,
            fps: 30.0,
            positions: &positions,
            sequences: seqs,
        };
        place_nodes(&db, stride, 10)
    }

    #[test]
    fn a_node_every_stride_frames_plus_the_last_frame() {
        let seqs = [
            SeqRange { start: 0, len: 45 },  // 0 20 40 + 44
            SeqRange { start: 45, len: 41 }, // 45 65 85 (last frame is on the stride)
            SeqRange { start: 86, len: 0 },  // nothing
            SeqRange { start: 86, len: 1 },  // 86
            SeqRange { start: 87, len: 5 },  // 87 91, too short for transitions
        ];
        let n = nodes(&seqs, 20);
        assert_eq!(n.frame, [0, 20, 40, 44, 45, 65, 85, 86, 87, 91]);
        assert_eq!(n.seq, [0, 0, 0, 0, 1, 1, 1, 3, 4, 4]);
        assert_eq!(n.seq_start, [0, 0, 0, 0, 45, 45, 45, 86, 87, 87]);
        assert_eq!(
            n.eligible,
            [true, true, true, true, true, true, true, false, false, false]
        );
        assert_eq!(n.eligible_ids(), [0, 1, 2, 3, 4, 5, 6]);
        // every frame of every sequence lies on some sequence edge (or is a lone node)
        for s in seqs.iter().filter(|s| s.len > 1) {
            for f in s.start..s.start + s.len {
                let f = f as u32;
                assert!(
                    n.sequence_edges()
                        .any(|(a, b)| n.frame[a as usize] <= f && f <= n.frame[b as usize]),
                    "frame {f} not covered"
                );
            }
        }
    }

    #[test]
    fn sequence_edges_link_consecutive_nodes_of_one_sequence() {
        let seqs = [
            SeqRange { start: 0, len: 45 },
            SeqRange { start: 45, len: 41 },
            SeqRange { start: 86, len: 1 },
        ];
        let n = nodes(&seqs, 20);
        let e: Vec<_> = n.sequence_edges().collect();
        assert_eq!(e, [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6)]);
    }

    #[test]
    fn too_close_is_symmetric_and_per_sequence() {
        let seqs = [
            SeqRange { start: 0, len: 100 },
            SeqRange {
                start: 100,
                len: 100,
            },
        ];
        let n = nodes(&seqs, 20);
        // frames 0 20 40 60 80 99 | 100 120 ...
        assert!(n.too_close(0, 0, 0));
        assert!(n.too_close(0, 1, 40) && n.too_close(1, 0, 40));
        assert!(!n.too_close(0, 2, 40));
        assert!(!n.too_close(5, 6, 40)); // frames 99 and 100, but different sequences

        // A stride past the jump limit: neighbours on one sequence stay unlinked.
        let n = nodes(&seqs, 50);
        // frames 0 50 99 | 100 150 199
        assert!(n.too_close(0, 1, 40) && n.too_close(1, 2, 40) && n.too_close(2, 1, 40));
        assert!(!n.too_close(0, 2, 40));
        assert!(!n.too_close(2, 3, 40)); // different sequences
    }
}
