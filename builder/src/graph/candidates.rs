//! Candidate-neighbour lists: for every node, its `M` nearest linkable nodes by `d`.
//!
//! Never a dense N x N matrix: rows are computed independently in parallel, each ending
//! with M entries. Three tiers per pair, each a lower bound of the next:
//! 1. [`NodeMetric::pose_bound`]: a 2J-dim rotation-invariant feature distance, vectorised;
//! 2. the pose term `alpha * d_pose / D_pose` (the exact floor-plane Procrustes distance;
//!    a bound of `d` because the motion term is >= 0);
//! 3. the full `d`, adding the motion distance (the costliest: W J yaw-turned vectors).
//!
//! A row computes tier 1 for every linkable node, then refines best-first (see [`row`]).
//! The lists are exact: the same as evaluating `d` for every pair and sorting by (d, node).
//!
//! Cost: O(N^2 J) tier-1 bounds, plus O(N P1 J) Procrustes and O(N P2 W J) motion
//! distances for the P1 >= P2 pairs per row whose bound is below that row's M-th distance
//! (a few times M on mocap); memory O(N M) plus O(N) scratch per thread. Measured on the
//! synthetic walkers of `graph::tests::scale_6600_nodes` (release, 2 shared cores): about
//! 2 s for 6,600 nodes, 27 s for 30,000, where tier 1 dominates.

use std::collections::BinaryHeap;

use indicatif::ParallelProgressIterator;
use rayon::prelude::*;

use super::distance::NodeMetric;
use super::nodes::Nodes;

/// One candidate: a node and its distance. Ordered by (distance, node), so the top-M is
/// unique even with ties and does not depend on evaluation order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cand {
    /// Distance `d`.
    pub d: f32,
    /// The neighbour.
    pub v: u32,
}

impl Eq for Cand {}
impl PartialOrd for Cand {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cand {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.d.total_cmp(&other.d).then(self.v.cmp(&other.v))
    }
}

/// Candidate lists in CSR form; each row sorted by ascending (distance, node).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Candidates {
    /// Row offsets, `nodes + 1` entries.
    pub offsets: Vec<u32>,
    /// Neighbour nodes.
    pub targets: Vec<u32>,
    /// Distances, parallel to `targets`.
    pub dists: Vec<f32>,
}

impl Candidates {
    /// Build from one sorted row per node.
    pub fn from_rows(rows: &[Vec<Cand>]) -> Self {
        let mut c = Candidates {
            offsets: Vec::with_capacity(rows.len() + 1),
            ..Default::default()
        };
        c.offsets.push(0);
        for row in rows {
            c.targets.extend(row.iter().map(|x| x.v));
            c.dists.extend(row.iter().map(|x| x.d));
            c.offsets.push(c.targets.len() as u32);
        }
        c
    }

    /// Number of nodes (rows).
    pub fn nodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Neighbours and distances of node `u`.
    pub fn row(&self, u: usize) -> (&[u32], &[f32]) {
        let (lo, hi) = (self.offsets[u] as usize, self.offsets[u + 1] as usize);
        (&self.targets[lo..hi], &self.dists[lo..hi])
    }
}

/// A neighbour waiting in the best-first queue: `key` is a lower bound of its `d` from
/// `tier` (1: features, 2: pose term), or `d` itself (tier 3). Min-heap order on (key, v).
#[derive(Clone, Copy, PartialEq)]
struct Pending {
    key: f32,
    v: u32,
    tier: u8,
}

impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.key.total_cmp(&self.key).then(other.v.cmp(&self.v))
    }
}

/// Tier-1 entries heapified up front, as a multiple of M; the rest join only if needed.
const FIRST_WAVE: usize = 4;

/// The `m` nearest linkable nodes of every eligible node (ineligible nodes get empty rows).
pub fn compute(nodes: &Nodes, metric: &NodeMetric, m: usize, min_jump: usize) -> Candidates {
    let ids = nodes.eligible_ids();
    let pb = super::progress(nodes.len(), "candidates");
    let rows: Vec<Vec<Cand>> = (0..nodes.len())
        .into_par_iter()
        .progress_with(pb.clone())
        .map_init(Vec::new, |scratch, u| {
            if nodes.eligible[u] {
                row(u, nodes, metric, &ids, m, min_jump, scratch)
            } else {
                Vec::new()
            }
        })
        .collect();
    pb.finish_and_clear();
    Candidates::from_rows(&rows)
}

/// The `m` smallest (d, v) of row `u`, best first: pop the smallest bound; refine it one
/// tier; a popped exact `d` is final, since every other key bounds its own (d, v) from
/// below in lexicographic order. So a pair is refined only while its bound is below the
/// row's M-th distance: the fewest evaluations any bound-based scheme can do.
fn row(
    u: usize,
    nodes: &Nodes,
    metric: &NodeMetric,
    ids: &[u32],
    m: usize,
    min_jump: usize,
    scratch: &mut Vec<Pending>,
) -> Vec<Cand> {
    let mut out = Vec::with_capacity(m);
    if m == 0 {
        return out;
    }
    scratch.clear();
    scratch.extend(
        ids.iter()
            .filter(|&&v| !nodes.too_close(u, v as usize, min_jump))
            .map(|&v| Pending {
                key: metric.pose_bound(u, v as usize),
                v,
                tier: 1,
            }),
    );
    let wave = (FIRST_WAVE * m).min(scratch.len());
    if wave < scratch.len() {
        scratch.select_nth_unstable_by(wave, |a, b| a.key.total_cmp(&b.key));
    }
    let mut rest = &scratch[wave..];
    // after the partition, no entry of `rest` has a key below this
    let mut rest_floor = rest.first().map_or(f32::INFINITY, |p| p.key);
    let mut queue: BinaryHeap<Pending> = scratch[..wave].iter().copied().collect();
    while out.len() < m {
        let Some(p) = queue.pop() else { break };
        if p.key >= rest_floor {
            // `rest` might hold a smaller (key, v): let it in and look again
            queue.push(p);
            queue.extend(rest.iter().copied());
            rest = &[];
            rest_floor = f32::INFINITY;
            continue;
        }
        let v = p.v as usize;
        match p.tier {
            1 => queue.push(Pending {
                key: metric.pose_term(metric.pose_dist(u, v)),
                tier: 2,
                ..p
            }),
            2 => queue.push(Pending {
                key: metric.combine(p.key, metric.motion_dist(u, v)),
                tier: 3,
                ..p
            }),
            _ => out.push(Cand { d: p.key, v: p.v }),
        }
    }
    out
}

/// Reference: every pair evaluated, full sort. O(N^2 log N); for tests only.
#[cfg(test)]
pub fn brute_force(nodes: &Nodes, metric: &NodeMetric, m: usize, min_jump: usize) -> Candidates {
    let rows: Vec<Vec<Cand>> = (0..nodes.len())
        .map(|u| {
            if !nodes.eligible[u] {
                return Vec::new();
            }
            let mut r: Vec<Cand> = (0..nodes.len())
                .filter(|&v| nodes.eligible[v] && !nodes.too_close(u, v, min_jump))
                .map(|v| Cand {
                    d: metric.distance(u, v),
                    v: v as u32,
                })
                .collect();
            r.sort();
            r.truncate(m);
            r
        })
        .collect();
    Candidates::from_rows(&rows)
}

#[cfg(test)]
mod tests {
    use super::super::synth::{Fixture, Gait};
    use super::*;

    #[test]
    fn lists_are_exact_sorted_and_skip_near_frames_of_the_same_sequence() {
        let Fixture { nodes, metric, .. } = Fixture::new(&[
            (400, Gait::walk(0)),
            (300, Gait::turn(1)),
            (300, Gait::stand(2)),
            (250, Gait::walk(3)),
            (6, Gait::walk(4)),
        ]);
        for m in [0, 1, 8, 32, 1000] {
            let c = compute(&nodes, &metric, m, 40);
            assert_eq!(c, brute_force(&nodes, &metric, m, 40), "m = {m}");
            assert_eq!(c.nodes(), nodes.len());
            for u in 0..nodes.len() {
                let (t, d) = c.row(u);
                assert!(t.len() <= m);
                if !nodes.eligible[u] {
                    assert!(t.is_empty());
                }
                assert!(d.windows(2).all(|w| w[0] <= w[1]), "row {u} unsorted");
                for (&v, &dv) in t.iter().zip(d) {
                    let v = v as usize;
                    assert!(nodes.eligible[v] && v != u);
                    assert!(
                        nodes.seq[u] != nodes.seq[v]
                            || nodes.frame[u].abs_diff(nodes.frame[v]) >= 40
                    );
                    assert_eq!(dv, metric.distance(u, v));
                }
            }
        }
        // with a generous M, every eligible node has a full list
        let c = compute(&nodes, &metric, 16, 40);
        assert!((0..nodes.len())
            .filter(|&u| nodes.eligible[u])
            .all(|u| c.row(u).0.len() == 16));
    }
}
