//! Transition-node selection: greedy maximisation of expected penalty reduction.
//!
//! Reading of the paper's objective (Krause et al.) chosen here: facility location over
//! the eligible nodes V,
//!
//! `F(A) = sum_{v in V} (C_max - min(C_max, min_{s in A} d(v, s)))`
//!
//! The penalty of a node is the cost of its cheapest jump to a transition node, capped at
//! `C_max` (no transition nearby); F is the total reduction from the all-`C_max` state, so
//! F / |V| is the expected reduction for a uniformly drawn node. Sparse: `d(v, s) = C_max`
//! unless `s` is among v's candidates. Every node is also its own candidate at distance 0
//! (a transition node needs no jump), so F(V) = |V| C_max and gains stay positive until
//! every node is covered exactly. `C_max` is the largest distance in any candidate list,
//! so every stored candidate can count; a node whose list is tighter than that loses the
//! (small) credit of non-candidates below `C_max`, which only under-estimates F.
//!
//! F is monotone submodular, so lazy greedy (max-heap of stale gains, re-evaluated on pop)
//! returns exactly plain greedy's picks, with its (1 - 1/e) guarantee. Gains are f64 sums
//! over reverse candidate lists, in a fixed order; ties go to the smaller node index.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::candidates::Candidates;
use super::nodes::Nodes;

/// Greedy picks and the penalty curve.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Selection {
    /// Picked nodes in order, until every gain is 0 (or every node is picked).
    pub order: Vec<u32>,
    /// F(A_k) after each pick.
    pub curve: Vec<f64>,
    /// The cap C_max.
    pub c_max: f32,
}

/// The facility-location instance: for every node s, the nodes it serves and at what cost.
pub struct Coverage {
    /// CSR over s: the (v, min(C_max, d(v, s))) with s in v's candidates, plus (s, 0).
    offsets: Vec<usize>,
    served: Vec<(u32, f64)>,
    ground: Vec<u32>,
    c_max: f64,
}

impl Coverage {
    /// Build the reverse candidate lists over the eligible nodes.
    pub fn new(nodes: &Nodes, cands: &Candidates) -> Self {
        let ground = nodes.eligible_ids();
        let largest = cands.dists.iter().copied().fold(0.0f32, f32::max);
        // all candidates at distance 0 (a frozen database): any positive cap will do
        let c_max = if largest > 0.0 { largest as f64 } else { 1.0 };
        let n = nodes.len();
        let mut count = vec![0usize; n + 1];
        for &v in &ground {
            count[v as usize] += 1; // itself
            for &s in cands.row(v as usize).0 {
                count[s as usize] += 1;
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut acc = 0;
        for c in &count[..n] {
            offsets.push(acc);
            acc += c;
        }
        offsets.push(acc);
        let mut fill = offsets.clone();
        let mut served = vec![(0u32, 0.0f64); acc];
        // v ascending, so every reverse list is in node order: gains are summed reproducibly
        for &v in &ground {
            let (t, d) = cands.row(v as usize);
            let own = std::iter::once((v, 0.0f32));
            for (s, dv) in own.chain(t.iter().copied().zip(d.iter().copied())) {
                let slot = &mut fill[s as usize];
                served[*slot] = (v, (dv as f64).min(c_max));
                *slot += 1;
            }
        }
        Coverage {
            offsets,
            served,
            ground,
            c_max,
        }
    }

    fn served(&self, s: u32) -> &[(u32, f64)] {
        &self.served[self.offsets[s as usize]..self.offsets[s as usize + 1]]
    }

    /// F(A + s) - F(A), given each node's current penalty.
    fn gain(&self, s: u32, penalty: &[f64]) -> f64 {
        self.served(s)
            .iter()
            .map(|&(v, c)| (penalty[v as usize] - c).max(0.0))
            .sum()
    }

    fn take(&self, s: u32, penalty: &mut [f64]) {
        for &(v, c) in self.served(s) {
            let p = &mut penalty[v as usize];
            *p = p.min(c);
        }
    }

    fn start(&self) -> Vec<f64> {
        vec![self.c_max; self.offsets.len() - 1]
    }
}

/// A heap entry: a gain computed after `round` picks. Max gain first, then smaller node.
#[derive(PartialEq)]
struct Entry {
    gain: f64,
    node: u32,
    round: usize,
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.gain
            .total_cmp(&other.gain)
            .then(other.node.cmp(&self.node))
    }
}

/// Lazy greedy over the whole ground set (the full curve is cheap: O(sum of list lengths)
/// per re-evaluation), with a progress bar over the picks.
pub fn select(nodes: &Nodes, cands: &Candidates) -> Selection {
    lazy_greedy(&Coverage::new(nodes, cands))
}

/// Lazy greedy: a stale gain is an upper bound (submodularity), so the top of the heap,
/// once fresh, is the true argmax.
pub fn lazy_greedy(cov: &Coverage) -> Selection {
    let mut penalty = cov.start();
    let mut heap: BinaryHeap<Entry> = cov
        .ground
        .iter()
        .map(|&s| Entry {
            gain: cov.gain(s, &penalty),
            node: s,
            round: 0,
        })
        .collect();
    let pb = super::progress(cov.ground.len(), "selection");
    let mut sel = Selection {
        c_max: cov.c_max as f32,
        ..Default::default()
    };
    let mut f = 0.0f64;
    while let Some(top) = heap.pop() {
        if top.round == sel.order.len() {
            if top.gain <= 0.0 {
                break;
            }
            cov.take(top.node, &mut penalty);
            f += top.gain;
            sel.order.push(top.node);
            sel.curve.push(f);
            pb.inc(1);
        } else {
            heap.push(Entry {
                gain: cov.gain(top.node, &penalty),
                round: sel.order.len(),
                ..top
            });
        }
    }
    pb.finish_and_clear();
    sel
}

/// Plain greedy: every gain re-evaluated every round. O(k sum of list lengths); reference.
pub fn plain_greedy(cov: &Coverage) -> Selection {
    let mut penalty = cov.start();
    let mut taken = vec![false; penalty.len()];
    let mut sel = Selection {
        c_max: cov.c_max as f32,
        ..Default::default()
    };
    let mut f = 0.0f64;
    loop {
        let best = cov
            .ground
            .iter()
            .filter(|&&s| !taken[s as usize])
            .map(|&s| Entry {
                gain: cov.gain(s, &penalty),
                node: s,
                round: 0,
            })
            .max();
        let Some(best) = best.filter(|b| b.gain > 0.0) else {
            break;
        };
        taken[best.node as usize] = true;
        cov.take(best.node, &mut penalty);
        f += best.gain;
        sel.order.push(best.node);
        sel.curve.push(f);
    }
    sel
}

/// The knee of a concave increasing curve `F(A_k)`, k = 1..=len (Kneedle): with the
/// origin (0, 0) prepended and both axes scaled to [0, 1], the k whose point lies
/// farthest above the chord from the origin to the last point. Returns the last k when
/// no point lies above the chord (no diminishing returns), `None` for an empty curve.
pub fn knee(curve: &[f64]) -> Option<usize> {
    let n = curve.len();
    let last = *curve.last()?;
    if last.is_nan() || last <= 0.0 {
        return Some(1);
    }
    let mut best = (0.0f64, n);
    for (i, &f) in curve.iter().enumerate() {
        let k = i + 1;
        let above = f / last - k as f64 / n as f64;
        if above > best.0 + 1e-12 {
            best = (above, k);
        }
    }
    Some(best.1)
}

#[cfg(test)]
mod tests {
    use super::super::candidates::{compute, Cand};
    use super::super::synth::{Fixture, Gait};
    use super::*;

    fn instance() -> (Nodes, Candidates) {
        let Fixture { nodes, metric, .. } = Fixture::new(&[
            (400, Gait::walk(0)),
            (300, Gait::turn(1)),
            (300, Gait::stand(2)),
            (350, Gait::walk(3)),
            (300, Gait::turn(4)),
        ]);
        let c = compute(&nodes, &metric, 12, 40);
        (nodes, c)
    }

    /// F(A) evaluated from scratch, straight from the definition.
    fn objective(nodes: &Nodes, cands: &Candidates, c_max: f64, a: &[u32]) -> f64 {
        nodes
            .eligible_ids()
            .iter()
            .map(|&v| {
                let (t, d) = cands.row(v as usize);
                let best = a
                    .iter()
                    .map(|&s| {
                        if s == v {
                            0.0
                        } else {
                            t.iter()
                                .position(|&x| x == s)
                                .map_or(c_max, |i| d[i] as f64)
                        }
                    })
                    .fold(c_max, f64::min);
                c_max - best.min(c_max)
            })
            .sum()
    }

    #[test]
    fn lazy_greedy_equals_plain_greedy() {
        let (nodes, c) = instance();
        let cov = Coverage::new(&nodes, &c);
        let lazy = lazy_greedy(&cov);
        let plain = plain_greedy(&cov);
        assert_eq!(lazy, plain);
        assert!(lazy.order.len() > 10);
        let mut seen = lazy.order.clone();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), lazy.order.len(), "a node picked twice");
    }

    #[test]
    fn curve_is_the_objective_monotone_with_diminishing_gains() {
        let (nodes, c) = instance();
        let sel = select(&nodes, &c);
        let c_max = sel.c_max as f64;
        let tol = 1e-9 * sel.curve.last().unwrap();
        let mut prev = (0.0, f64::INFINITY);
        for (k, &f) in sel.curve.iter().enumerate() {
            let gain = f - prev.0;
            assert!(gain > 0.0, "F not increasing at k = {}", k + 1);
            assert!(gain <= prev.1 + tol, "gain grew at k = {}", k + 1);
            prev = (f, gain);
            if k % 7 == 0 {
                let direct = objective(&nodes, &c, c_max, &sel.order[..=k]);
                assert!((direct - f).abs() <= tol, "k = {}: {direct} vs {f}", k + 1);
            }
        }
        // run to exhaustion: every eligible node is covered at distance 0 then
        let n = nodes.eligible_ids().len() as f64;
        assert!((sel.curve.last().unwrap() - n * c_max).abs() <= tol);
    }

    #[test]
    fn greedy_on_a_hand_made_instance() {
        // 0 serves 1 and 2 closely; 3 is alone; 4 is a near copy of 3.
        let nodes = Nodes {
            frame: vec![0, 100, 200, 300, 400],
            seq: vec![0, 1, 2, 3, 4],
            seq_start: vec![0, 100, 200, 300, 400],
            eligible: vec![true; 5],
        };
        let row =
            |xs: &[(u32, f32)]| -> Vec<Cand> { xs.iter().map(|&(v, d)| Cand { d, v }).collect() };
        let c = Candidates::from_rows(&[
            row(&[(1, 0.1), (2, 0.2)]),
            row(&[(0, 0.1), (2, 0.3)]),
            row(&[(0, 0.2), (1, 0.3)]),
            row(&[(4, 0.05), (0, 1.0)]),
            row(&[(3, 0.05), (0, 1.0)]),
        ]);
        let sel = lazy_greedy(&Coverage::new(&nodes, &c));
        assert_eq!(sel.c_max, 1.0);
        // gains: 0 -> 1 + 0.9 + 0.8 = 2.7; 3 and 4 -> 1.95 each, 3 wins the tie
        assert_eq!(&sel.order[..2], &[0, 3]);
        assert!((sel.curve[0] - 2.7).abs() < 1e-6);
        assert!((sel.curve[1] - 4.65).abs() < 1e-6);
        assert_eq!(sel, plain_greedy(&Coverage::new(&nodes, &c)));
    }

    #[test]
    fn knee_of_hand_made_curves() {
        // steep until k = 10, then almost flat
        let curve: Vec<f64> = (1..=50)
            .map(|k| (k.min(10) as f64) + 0.01 * k as f64)
            .collect();
        assert_eq!(knee(&curve), Some(10));
        // a saturating exponential 1 - exp(-k/8) on 1..=100: Kneedle's knee is near 8 ln(100/8)
        let curve: Vec<f64> = (1..=100).map(|k| 1.0 - (-(k as f64) / 8.0).exp()).collect();
        let k = knee(&curve).unwrap();
        assert!((18..=23).contains(&k), "{k}");
        // a straight line has no knee: take everything
        let line: Vec<f64> = (1..=20).map(|k| k as f64).collect();
        assert_eq!(knee(&line), Some(20));
        assert_eq!(knee(&[]), None);
        assert_eq!(knee(&[3.0]), Some(1));
        assert_eq!(knee(&[0.0, 0.0]), Some(1));
    }
}
