//! Edges: sequence edges plus `knn` transition edges per transition node, in CSR form.

use super::candidates::Candidates;
use super::nodes::Nodes;
use super::EdgeKind;

/// The graph's adjacency: rows sorted by target, no duplicates, no self loops.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Edges {
    /// Row offsets, `nodes + 1` entries.
    pub offsets: Vec<u32>,
    /// Targets.
    pub targets: Vec<u32>,
    /// Kinds, parallel to `targets`.
    pub kinds: Vec<EdgeKind>,
    /// Costs (`d` for transitions, 0 for sequence edges), parallel to `targets`.
    pub costs: Vec<f32>,
}

/// Sequence edges, and for each transition node `s` an edge to and from each of the first
/// `knn` nodes of its candidate list (its k nearest linkable nodes; `d` is symmetric, so
/// both directions cost the same). Where a transition would duplicate a sequence edge,
/// the sequence edge (real data, cost 0) wins; a pair reached twice is kept once.
pub fn build_edges(nodes: &Nodes, cands: &Candidates, transitions: &[u32], knn: usize) -> Edges {
    let mut all: Vec<(u32, u32, EdgeKind, f32)> = nodes
        .sequence_edges()
        .map(|(a, b)| (a, b, EdgeKind::Sequence, 0.0))
        .collect();
    for &s in transitions {
        let (t, d) = cands.row(s as usize);
        for (&v, &dv) in t.iter().zip(d).take(knn) {
            if v != s {
                all.push((s, v, EdgeKind::Transition, dv));
                all.push((v, s, EdgeKind::Transition, dv));
            }
        }
    }
    let rank = |k: EdgeKind| match k {
        EdgeKind::Sequence => 0u8,
        EdgeKind::Transition => 1,
    };
    all.sort_by(|x, y| {
        (x.0, x.1, rank(x.2))
            .cmp(&(y.0, y.1, rank(y.2)))
            .then(x.3.total_cmp(&y.3))
    });
    all.dedup_by_key(|e| (e.0, e.1));

    let n = nodes.len();
    let mut e = Edges {
        offsets: Vec::with_capacity(n + 1),
        targets: Vec::with_capacity(all.len()),
        kinds: Vec::with_capacity(all.len()),
        costs: Vec::with_capacity(all.len()),
    };
    let mut next = all.iter().peekable();
    for u in 0..n as u32 {
        e.offsets.push(e.targets.len() as u32);
        while let Some(&(_, b, k, c)) = next.next_if(|x| x.0 == u) {
            e.targets.push(b);
            e.kinds.push(k);
            e.costs.push(c);
        }
    }
    e.offsets.push(e.targets.len() as u32);
    e
}

#[cfg(test)]
mod tests {
    use super::super::candidates::compute;
    use super::super::submodular::select;
    use super::super::synth::{Fixture, Gait};
    use super::*;

    #[test]
    fn transition_edges_are_symmetric_knn_without_self_loops() {
        let Fixture { nodes, metric, .. } = Fixture::new(&[
            (400, Gait::walk(0)),
            (300, Gait::turn(1)),
            (300, Gait::stand(2)),
            (350, Gait::walk(3)),
        ]);
        let c = compute(&nodes, &metric, 32, 40);
        let sel = select(&nodes, &c);
        let tr = &sel.order[..12];
        let e = build_edges(&nodes, &c, tr, 5);

        let edge = |a: u32, b: u32| {
            let (lo, hi) = (
                e.offsets[a as usize] as usize,
                e.offsets[a as usize + 1] as usize,
            );
            (lo..hi)
                .find(|&i| e.targets[i] == b)
                .map(|i| (e.kinds[i], e.costs[i]))
        };
        assert_eq!(e.offsets.len(), nodes.len() + 1);
        for u in 0..nodes.len() {
            let (lo, hi) = (e.offsets[u] as usize, e.offsets[u + 1] as usize);
            let row = &e.targets[lo..hi];
            assert!(row.windows(2).all(|w| w[0] < w[1]), "row {u}");
            assert!(!row.contains(&(u as u32)), "self loop at {u}");
            for i in lo..hi {
                let v = e.targets[i];
                match e.kinds[i] {
                    EdgeKind::Transition => {
                        assert_eq!(edge(v, u as u32), Some((EdgeKind::Transition, e.costs[i])));
                        assert_eq!(e.costs[i], metric.distance(u, v as usize));
                    }
                    EdgeKind::Sequence => {
                        assert_eq!(v as usize, u + 1);
                        assert_eq!(e.costs[i], 0.0);
                    }
                }
            }
        }
        for &s in tr {
            let knn = &c.row(s as usize).0[..5];
            for &v in knn {
                assert!(matches!(edge(s, v), Some((EdgeKind::Transition, _))));
                assert!(matches!(edge(v, s), Some((EdgeKind::Transition, _))));
            }
            let out = (e.offsets[s as usize]..e.offsets[s as usize + 1])
                .filter(|&i| e.kinds[i as usize] == EdgeKind::Transition)
                .count();
            assert!(out >= 5);
        }
        let transitions = e
            .kinds
            .iter()
            .filter(|&&k| k == EdgeKind::Transition)
            .count();
        assert!(transitions >= 2 * 5 && transitions <= 2 * 5 * tr.len());
        // sequence edges are all there
        assert_eq!(
            e.kinds.iter().filter(|&&k| k == EdgeKind::Sequence).count(),
            nodes.sequence_edges().count()
        );
    }

    #[test]
    fn a_transition_never_replaces_a_sequence_edge() {
        use super::super::candidates::Cand;
        let nodes = Nodes {
            frame: vec![0, 20, 40],
            seq: vec![0, 0, 0],
            seq_start: vec![0; 3],
            eligible: vec![true; 3],
        };
        let c = Candidates::from_rows(&[
            vec![Cand { d: 0.5, v: 1 }, Cand { d: 0.6, v: 2 }],
            vec![Cand { d: 0.5, v: 0 }],
            vec![Cand { d: 0.6, v: 0 }],
        ]);
        let e = build_edges(&nodes, &c, &[0, 1], 5);
        assert_eq!(e.offsets, [0, 2, 4, 5]);
        assert_eq!(e.targets, [1, 2, 0, 2, 0]);
        use EdgeKind::*;
        assert_eq!(
            e.kinds,
            [Sequence, Transition, Transition, Sequence, Transition]
        );
        assert_eq!(e.costs, [0.0, 0.6, 0.5, 0.0, 0.6]);
    }
}
