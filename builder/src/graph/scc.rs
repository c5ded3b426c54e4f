//! Largest strongly connected component: the part of the graph a search can roam freely.

use petgraph::algo::kosaraju_scc;
use petgraph::graph::DiGraph;

use super::EdgeKind;

/// Size of the largest strongly connected component of a CSR graph (0 when empty).
/// Kosaraju in petgraph runs on an explicit stack, so long sequence chains cannot
/// overflow the call stack.
pub fn largest_scc(offsets: &[u32], targets: &[u32]) -> usize {
    let n = offsets.len().saturating_sub(1);
    let mut g = DiGraph::<(), (), u32>::with_capacity(n, targets.len());
    for _ in 0..n {
        g.add_node(());
    }
    for u in 0..n {
        let (lo, hi) = (offsets[u] as usize, offsets[u + 1] as usize);
        for &v in targets.get(lo..hi).unwrap_or(&[]) {
            if (v as usize) < n {
                g.add_edge((u as u32).into(), v.into(), ());
            }
        }
    }
    kosaraju_scc(&g).iter().map(Vec::len).max().unwrap_or(0)
}

/// Nodes in the largest strongly connected component of the graph as a search can walk
/// it: a path that jumps into a node must play on to a later node of that take before it
/// may jump again (the runtime's `min_segment`, shorter than the node stride). Each node
/// has two states, "entered by a jump" and "reached by playing"; sequence edges lead from
/// either to the next node's played state, transitions only from a played state to the
/// target's entered state. The plain node graph of [`largest_scc`] also counts chains of
/// back-to-back jumps through a node, which no search may take, and so overstates how
/// much of the database a completion can reach. Counts nodes with a state in the
/// component (0 when empty).
pub fn largest_playable_scc(offsets: &[u32], targets: &[u32], kinds: &[EdgeKind]) -> usize {
    let n = offsets.len().saturating_sub(1);
    // State 2u: u entered by a jump; 2u + 1: u reached by playing.
    let mut g = DiGraph::<(), (), u32>::with_capacity(2 * n, 2 * targets.len());
    for _ in 0..2 * n {
        g.add_node(());
    }
    for u in 0..n {
        let (lo, hi) = (offsets[u] as usize, offsets[u + 1] as usize);
        for (&v, kind) in targets
            .get(lo..hi)
            .unwrap_or(&[])
            .iter()
            .zip(&kinds[lo..hi])
        {
            let (u, v) = (u as u32, v);
            if v as usize >= n {
                continue;
            }
            match kind {
                EdgeKind::Sequence => {
                    g.add_edge((2 * u).into(), (2 * v + 1).into(), ());
                    g.add_edge((2 * u + 1).into(), (2 * v + 1).into(), ());
                }
                EdgeKind::Transition => {
                    g.add_edge((2 * u + 1).into(), (2 * v).into(), ());
                }
            }
        }
    }
    kosaraju_scc(&g)
        .iter()
        .map(|c| {
            let mut nodes: Vec<u32> = c.iter().map(|s| s.index() as u32 / 2).collect();
            nodes.sort_unstable();
            nodes.dedup();
            nodes.len()
        })
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CSR from an edge list over `n` nodes.
    fn csr(n: usize, edges: &[(u32, u32)]) -> (Vec<u32>, Vec<u32>) {
        let mut e = edges.to_vec();
        e.sort();
        let mut offsets = vec![0u32];
        for u in 0..n as u32 {
            offsets.push(offsets.last().unwrap() + e.iter().filter(|x| x.0 == u).count() as u32);
        }
        (offsets, e.iter().map(|x| x.1).collect())
    }

    #[test]
    fn hand_made_graphs() {
        // cycle 0-1-2-3, a tail 3 -> 4 -> 5, and a 2-cycle 5 <-> 6
        let (o, t) = csr(
            7,
            &[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (3, 4),
                (4, 5),
                (5, 6),
                (6, 5),
            ],
        );
        assert_eq!(largest_scc(&o, &t), 4);
        // closing the tail merges everything
        let (o, t) = csr(
            7,
            &[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (3, 4),
                (4, 5),
                (5, 6),
                (6, 5),
                (6, 0),
            ],
        );
        assert_eq!(largest_scc(&o, &t), 7);
        // a DAG: every component is a single node
        let (o, t) = csr(3, &[(0, 1), (1, 2)]);
        assert_eq!(largest_scc(&o, &t), 1);
        assert_eq!(largest_scc(&[0], &[]), 0);
        assert_eq!(largest_scc(&[], &[]), 0);
    }

    #[test]
    fn a_long_chain_does_not_overflow_the_stack() {
        let n = 200_000u32;
        let mut e: Vec<(u32, u32)> = (0..n - 1).map(|i| (i, i + 1)).collect();
        e.push((n - 1, 0));
        let offsets: Vec<u32> = (0..=n).collect();
        let targets: Vec<u32> = e.iter().map(|x| x.1).collect();
        assert_eq!(largest_scc(&offsets, &targets), n as usize);
    }

    #[test]
    fn playable_component_needs_a_walk_between_jumps() {
        use EdgeKind::{Sequence as S, Transition as T};
        // CSR with kinds from (source, target, kind), sorted.
        let csr = |n: usize, edges: &[(u32, u32, EdgeKind)]| {
            let mut e = edges.to_vec();
            e.sort_by_key(|x| (x.0, x.1));
            let mut offsets = vec![0u32];
            for u in 0..n as u32 {
                offsets
                    .push(offsets.last().unwrap() + e.iter().filter(|x| x.0 == u).count() as u32);
            }
            let targets: Vec<u32> = e.iter().map(|x| x.1).collect();
            let kinds: Vec<EdgeKind> = e.iter().map(|x| x.2).collect();
            (offsets, targets, kinds)
        };
        // Takes 0 -> 1 and 2 -> 3; transitions 0 <-> 2 and 1 <-> 3. The node graph has
        // cycles 0-2 and 1-3, but each is a jump straight back: nothing a search can walk.
        let (o, t, k) = csr(
            4,
            &[
                (0, 1, S),
                (2, 3, S),
                (0, 2, T),
                (2, 0, T),
                (1, 3, T),
                (3, 1, T),
            ],
        );
        assert_eq!(largest_scc(&o, &t), 2);
        assert_eq!(largest_playable_scc(&o, &t, &k), 1);
        // Takes 0 -> 1 -> 2 and 3 -> 4 -> 5; transitions 1 <-> 3 and 4 <-> 0: enter 3, play
        // to 4, jump to 0, play to 1, jump to 3 again. Nodes 2 and 5 are dead ends.
        let (o, t, k) = csr(
            6,
            &[
                (0, 1, S),
                (1, 2, S),
                (3, 4, S),
                (4, 5, S),
                (1, 3, T),
                (3, 1, T),
                (4, 0, T),
                (0, 4, T),
            ],
        );
        assert_eq!(largest_playable_scc(&o, &t, &k), 4);
    }
}
