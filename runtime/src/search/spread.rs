//! The diversity pass of prediction: K futures out of the finished paths, spread as far
//! apart as the search can make them.
//!
//! The finished paths come grouped by the number of jumps they take (their level), each
//! group cheapest first and filled independently of J (see [`super::beam`]). The pass
//! looks at the levels one after another, and each level only adds to what the levels
//! before it chose:
//!
//! 1. The level's `quota` cheapest paths join the *pool*. Its picks so far are kept.
//! 2. Greedy: while fewer than K are picked, the pool path farthest on average from the
//!    picks (the cheapest on ties; the cheapest of all first) is picked, unless it repeats
//!    a pick (more than `max_overlap` of its frames shared after the two part, see
//!    [`PathPlan::overlap_after_branch`]).
//! 3. Swaps (a bounded local search for the largest sum of pairwise distances): the pick
//!    that adds least to the sum (never the first, cheapest pick) is replaced by a pool
//!    path that would add more, if that path repeats no other pick at the rule the
//!    replaced pick was admitted under; at most K swaps and [`SWAP_TRIES`] tries each per
//!    level.
//! 4. Fill: while fewer than K are picked, the overlap rule is relaxed step by step,
//!    from `max_overlap` to 1 in [`RELAX_STEPS`] steps; at each step the pool paths are
//!    tried farthest first (as in 2), then the other finished paths of the levels so far,
//!    cheapest first. Two futures that play the same frames after they part (the same
//!    path) count as repeats at every step: results are always distinct.
//!
//! So the picks for J are the picks for J - 1 plus what level J adds or swaps in: the
//! sum of the pairwise distances (the APD prediction is judged by, times the number of
//! pairs) never falls as J grows, and K is filled whenever the levels up to J hold K
//! distinct futures.
//!
//! Work per level, with P = pool paths so far and F = finished paths so far: at most 2K
//! picks or swaps, each updating P + K distance sums (one distance each, two for a swap),
//! O(P) scans per try, and `(RELAX_STEPS + 1) * F * K` overlap checks in the fill.

use super::plan::PathPlan;

/// Relaxation steps of the fill, from `max_overlap` (step 0) to only distinct paths.
pub const RELAX_STEPS: u8 = 4;
/// Swap candidates tried against the weakest pick before the swaps of a level stop.
pub const SWAP_TRIES: usize = 8;

/// The overlap bound of relaxation step `step` (0: `max_overlap`, [`RELAX_STEPS`]: 1).
pub fn threshold(max_overlap: f32, step: u8) -> f32 {
    let s = step.min(RELAX_STEPS) as f32 / RELAX_STEPS as f32;
    max_overlap + (1.0 - max_overlap) * s
}

/// Whether `a` repeats `b` at relaxation step `step`: more than the step's bound of frames
/// shared after they part, or all of them (the same path, at every step).
pub fn repeats(a: &PathPlan, b: &PathPlan, max_overlap: f32, step: u8) -> bool {
    let shared = a.overlap_after_branch(b);
    shared > threshold(max_overlap, step) || shared >= 1.0
}

/// The finished paths the pass chooses from. A path is named by `level * cap() + i`, `i`
/// its rank among the level's paths (cheapest first).
pub trait Futures {
    /// What the distance compares (sampled poses).
    type Point;
    /// Levels (J + 1).
    fn levels(&self) -> usize;
    /// Room per level.
    fn cap(&self) -> usize;
    /// Paths on `level` (at most `cap()`).
    fn len(&self, level: usize) -> usize;
    /// Called once per path, levels in order and cheapest first, before its first
    /// `point`; pool paths are all prepared when their level opens.
    fn prepare(&mut self, id: usize);
    /// The path.
    fn plan(&self, id: usize) -> Option<PathPlan>;
    /// Its point; false if it has none (then it is never picked).
    fn point(&self, id: usize, out: &mut Self::Point) -> bool;
    /// Distance of two points (non-negative).
    fn dist(&self, a: &Self::Point, b: &Self::Point) -> f32;
    /// `dist` of path `id`'s point and `p` (the same value) when the futures keep that
    /// point at hand, so that it need not be rebuilt; `None` otherwise. Answers never
    /// depend on which paths are kept: it is only a cache.
    fn cached_dist(&self, _id: usize, _p: &Self::Point) -> Option<f32> {
        None
    }
}

/// `f.dist` of path `id`'s point and `p`, from the cache when it can (`x`: scratch); `None`
/// when the path has no point.
fn dist_to<F: Futures>(f: &F, id: usize, p: &F::Point, x: &mut F::Point) -> Option<f32> {
    if let Some(d) = f.cached_dist(id, p) {
        return Some(d);
    }
    f.point(id, x).then(|| f.dist(x, p))
}

/// Working memory of [`select`], one entry per path id (`levels * cap` each).
pub struct Scratch<'a> {
    /// Sum of distances to the picks.
    pub far: &'a mut [f32],
    /// 0: not picked; `k + 1`: picked, in `out[k]`.
    pub slot: &'a mut [u32],
    /// Relaxation step a pick was admitted at.
    pub step: &'a mut [u8],
    /// Last scan that tried the path (see `Sel::stamp`).
    pub seen: &'a mut [u32],
}

struct Sel<'f, 's, 'o, F: Futures> {
    f: &'f mut F,
    s: Scratch<'s>,
    out: &'o mut [PathPlan],
    n: usize,
    quota: usize,
    max_overlap: f32,
    open: usize,
    stamp: u32,
    a: F::Point,
    b: F::Point,
    x: F::Point,
}

/// Picks up to `out.len()` futures as the module describes; returns how many. `blank`
/// makes a point buffer.
pub fn select<F: Futures>(
    f: &mut F,
    quota: usize,
    max_overlap: f32,
    out: &mut [PathPlan],
    scratch: Scratch,
    blank: fn() -> F::Point,
) -> usize {
    scratch.far.fill(0.0);
    scratch.slot.fill(0);
    scratch.step.fill(0);
    scratch.seen.fill(0);
    let mut s = Sel {
        f,
        s: scratch,
        out,
        n: 0,
        quota,
        max_overlap,
        open: 0,
        stamp: 0,
        a: blank(),
        b: blank(),
        x: blank(),
    };
    for level in 0..s.f.levels() {
        s.open_level(level);
        s.greedy(0);
        s.swaps();
        for step in 0..=RELAX_STEPS {
            s.greedy(step);
            s.rest(step);
        }
    }
    s.n
}

impl<F: Futures> Sel<'_, '_, '_, F> {
    fn level_of(&self, id: usize) -> (usize, usize) {
        let cap = self.f.cap().max(1);
        (
            id.checked_div(cap).unwrap_or(0),
            id.checked_rem(cap).unwrap_or(0),
        )
    }
    fn id(&self, level: usize, i: usize) -> usize {
        level.saturating_mul(self.f.cap()).saturating_add(i)
    }
    fn pool_len(&self, level: usize) -> usize {
        self.quota.min(self.f.len(level))
    }
    fn picked(&self, id: usize) -> bool {
        self.s.slot.get(id).is_some_and(|s| *s != 0)
    }
    fn far(&self, id: usize) -> f32 {
        self.s.far.get(id).copied().unwrap_or(0.0)
    }

    /// Calls `g` with every id whose distance sum is kept: the pool and the picks.
    fn for_tracked(&mut self, mut g: impl FnMut(&mut Self, usize)) {
        for level in 0..=self.open {
            let pool = self.pool_len(level);
            for i in 0..self.f.len(level) {
                let id = self.id(level, i);
                if i < pool || self.picked(id) {
                    g(self, id);
                }
            }
        }
    }

    /// Adds `d(x, a) - d(x, b)` to every tracked distance sum (`b` only if `sub`).
    fn update(&mut self, sub: bool) {
        self.for_tracked(|s, id| {
            let d = match (s.f.cached_dist(id, &s.a), sub) {
                (Some(da), false) => Some(da),
                (Some(da), true) => s.f.cached_dist(id, &s.b).map(|db| da - db),
                (None, _) => s.f.point(id, &mut s.x).then(|| {
                    let da = s.f.dist(&s.x, &s.a);
                    if sub {
                        da - s.f.dist(&s.x, &s.b)
                    } else {
                        da
                    }
                }),
            };
            if let (Some(d), Some(f)) = (d, s.s.far.get_mut(id)) {
                *f += d;
            }
        });
    }

    /// The distance sum of a path that is not tracked yet (loaded into `a`).
    fn far_from_picks(&mut self, id: usize) -> f32 {
        let mut sum = 0.0f32;
        self.for_tracked(|s, other| {
            if other != id && s.picked(other) {
                if let Some(d) = dist_to(s.f, other, &s.a, &mut s.x) {
                    sum += d;
                }
            }
        });
        sum
    }

    fn open_level(&mut self, level: usize) {
        self.open = level;
        let pool = self.pool_len(level);
        for i in 0..pool {
            let id = self.id(level, i);
            self.f.prepare(id);
        }
        if self.n == 0 {
            return;
        }
        for i in 0..pool {
            let id = self.id(level, i);
            if !self.f.point(id, &mut self.a) {
                continue;
            }
            let sum = self.far_from_picks(id);
            if let Some(f) = self.s.far.get_mut(id) {
                *f = sum;
            }
        }
    }

    /// Whether `plan` repeats no pick (but the one in slot `skip`) at `step`.
    fn admissible(&self, plan: &PathPlan, skip: Option<usize>, step: u8) -> bool {
        !self
            .out
            .iter()
            .take(self.n)
            .enumerate()
            .any(|(k, o)| Some(k) != skip && repeats(plan, o, self.max_overlap, step))
    }

    fn add(&mut self, id: usize, plan: PathPlan, step: u8) {
        if self.n >= self.out.len() || !self.f.point(id, &mut self.a) {
            return;
        }
        let (level, i) = self.level_of(id);
        if i >= self.pool_len(level) {
            let sum = self.far_from_picks(id);
            if let Some(f) = self.s.far.get_mut(id) {
                *f = sum;
            }
        }
        if let Some(slot) = self.out.get_mut(self.n) {
            *slot = plan;
        }
        self.n = self.n.saturating_add(1);
        if let Some(s) = self.s.slot.get_mut(id) {
            *s = u32::try_from(self.n).unwrap_or(u32::MAX);
        }
        if let Some(s) = self.s.step.get_mut(id) {
            *s = step;
        }
        self.update(false);
    }

    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.s.seen.fill(0);
            self.stamp = 1;
        }
        self.stamp
    }

    /// The untried, unpicked pool path with the largest distance sum (first on ties).
    fn farthest_untried(&self, stamp: u32) -> Option<usize> {
        let mut best: Option<(usize, f32)> = None;
        for level in 0..=self.open {
            for i in 0..self.pool_len(level) {
                let id = self.id(level, i);
                if self.picked(id) || self.s.seen.get(id).is_none_or(|s| *s == stamp) {
                    continue;
                }
                let f = self.far(id);
                if best.is_none_or(|(_, b)| f > b) {
                    best = Some((id, f));
                }
            }
        }
        best.map(|(id, _)| id)
    }

    /// Step 2 (and the pool part of step 4): farthest first at relaxation step `step`.
    fn greedy(&mut self, step: u8) {
        let stamp = self.next_stamp();
        while self.n < self.out.len() {
            let Some(id) = self.farthest_untried(stamp) else {
                break;
            };
            if let Some(s) = self.s.seen.get_mut(id) {
                *s = stamp;
            }
            let Some(plan) = self.f.plan(id) else {
                continue;
            };
            if self.admissible(&plan, None, step) {
                self.add(id, plan, step);
            }
        }
    }

    /// The rest of step 4: the other finished paths so far, cheapest first.
    fn rest(&mut self, step: u8) {
        for level in 0..=self.open {
            for i in self.pool_len(level)..self.f.len(level) {
                if self.n >= self.out.len() {
                    return;
                }
                let id = self.id(level, i);
                if self.picked(id) {
                    continue;
                }
                let Some(plan) = self.f.plan(id) else {
                    continue;
                };
                if self.admissible(&plan, None, step) {
                    self.f.prepare(id);
                    self.add(id, plan, step);
                }
            }
        }
    }

    /// Step 3.
    fn swaps(&mut self) {
        for _ in 0..self.out.len() {
            if !self.swap_once() {
                break;
            }
        }
    }

    fn swap_once(&mut self) -> bool {
        // The pick adding least to the sum (first on ties), but never the first pick: the
        // cheapest path, the search's best match, sits among the others and so adds least,
        // and swapping it out cost validation ADE 4 to 9% for no APD.
        let mut weakest: Option<(usize, f32)> = None;
        self.for_tracked(|s, id| {
            let f = s.far(id);
            let first = s.s.slot.get(id).is_some_and(|x| *x == 1);
            if s.picked(id) && !first && weakest.is_none_or(|(_, w)| f < w) {
                weakest = Some((id, f));
            }
        });
        let Some((p, far_p)) = weakest else {
            return false;
        };
        let Some(slot_p) = self
            .s
            .slot
            .get(p)
            .and_then(|s| (*s as usize).checked_sub(1))
        else {
            return false;
        };
        let step_p = self.s.step.get(p).copied().unwrap_or(RELAX_STEPS);
        if !self.f.point(p, &mut self.b) {
            return false;
        }
        let stamp = self.next_stamp();
        for _ in 0..SWAP_TRIES {
            let Some(c) = self.farthest_untried(stamp) else {
                return false;
            };
            if let Some(s) = self.s.seen.get_mut(c) {
                *s = stamp;
            }
            let far_c = self.far(c);
            if far_c <= far_p {
                // Candidates come farthest first: none later can gain either.
                return false;
            }
            if !self.f.point(c, &mut self.a) {
                continue;
            }
            // far_c counts the distance to p, which leaves.
            let gain = far_c - self.f.dist(&self.a, &self.b) - far_p;
            if gain <= 1e-5 * far_p.abs() + f32::MIN_POSITIVE {
                continue;
            }
            let Some(plan) = self.f.plan(c) else {
                continue;
            };
            let Some(step) = (0..=step_p).find(|st| self.admissible(&plan, Some(slot_p), *st))
            else {
                continue;
            };
            if let Some(o) = self.out.get_mut(slot_p) {
                *o = plan;
            }
            if let Some(s) = self.s.slot.get_mut(c) {
                *s = u32::try_from(slot_p.saturating_add(1)).unwrap_or(u32::MAX);
            }
            if let Some(s) = self.s.step.get_mut(c) {
                *s = step;
            }
            // Update while p is still tracked (a pool path stays tracked anyway).
            self.update(true);
            if let Some(s) = self.s.slot.get_mut(p) {
                *s = 0;
            }
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::plan::Segment;
    use heapless::Vec;

    /// Most paths a test line offers: `levels * cap` = 3 levels of 8.
    const MAX_PATHS: usize = 3 * 8;
    /// Most plans a test asks `select` for.
    const MAX_K: usize = 5;

    /// Paths on a line: path `id` plays its own frames (or a given plan), and its point
    /// is a number.
    struct Line {
        levels: usize,
        cap: usize,
        /// Per level: (point, plan) cheapest first.
        paths: [&'static [(f32, u32)]; 3],
        prepared: u32,
    }

    fn plan_of(start: u32) -> PathPlan {
        let mut p = PathPlan::default();
        p.segments[0] = Segment {
            first: start,
            last: start + 99,
        };
        p.count = 1;
        p
    }

    impl Futures for Line {
        type Point = f32;
        fn levels(&self) -> usize {
            self.levels
        }
        fn cap(&self) -> usize {
            self.cap
        }
        fn len(&self, level: usize) -> usize {
            self.paths[level].len().min(self.cap)
        }
        fn prepare(&mut self, _id: usize) {
            self.prepared += 1;
        }
        fn plan(&self, id: usize) -> Option<PathPlan> {
            let (l, i) = (id / self.cap, id % self.cap);
            self.paths[l].get(i).map(|p| plan_of(p.1))
        }
        fn point(&self, id: usize, out: &mut f32) -> bool {
            let (l, i) = (id / self.cap, id % self.cap);
            *out = self.paths[l][i].0;
            true
        }
        fn dist(&self, a: &f32, b: &f32) -> f32 {
            (a - b).abs()
        }
    }

    fn run(line: &mut Line, quota: usize, k: usize) -> Vec<PathPlan, MAX_K> {
        let n = line.levels * line.cap;
        // Fixed-size buffers, of which `select` is given exactly `n` (scratch) and `k` (out).
        let (mut far, mut slot, mut step, mut seen) = (
            [0.0; MAX_PATHS],
            [0u32; MAX_PATHS],
            [0u8; MAX_PATHS],
            [0u32; MAX_PATHS],
        );
        let mut out = [PathPlan::default(); MAX_K];
        let got = select(
            line,
            quota,
            0.5,
            &mut out[..k],
            Scratch {
                far: &mut far[..n],
                slot: &mut slot[..n],
                step: &mut step[..n],
                seen: &mut seen[..n],
            },
            || 0.0,
        );
        Vec::from_slice(&out[..got]).unwrap()
    }

    fn sum_of_distances(out: &[PathPlan], line: &Line) -> f32 {
        // Recover points from the plans' first frames.
        let point = |p: &PathPlan| {
            let start = p.segments[0].first;
            line.paths
                .iter()
                .flat_map(|l| l.iter())
                .find(|q| q.1 == start)
                .unwrap()
                .0
        };
        let mut s = 0.0;
        for a in 0..out.len() {
            for b in a + 1..out.len() {
                s += (point(&out[a]) - point(&out[b])).abs();
            }
        }
        s
    }

    // Starts 1000 apart never overlap; 10 apart overlap 90%, 60 apart 40%.
    const L0: &[(f32, u32)] = &[(0.0, 0), (1.0, 1000), (2.0, 2000), (3.0, 3000)];
    const L1: &[(f32, u32)] = &[(10.0, 10_000), (-10.0, 11_000), (1.5, 12_000)];
    const L2: &[(f32, u32)] = &[(20.0, 20_000), (-20.0, 21_000)];

    #[test]
    fn the_sum_never_falls_as_levels_open() {
        let mut sums: Vec<f32, 3> = Vec::new();
        for levels in 1..=3 {
            let mut line = Line {
                levels,
                cap: 8,
                paths: [L0, L1, L2],
                prepared: 0,
            };
            let out = run(&mut line, 8, 3);
            assert_eq!(out.len(), 3);
            sums.push(sum_of_distances(&out, &line)).unwrap();
        }
        // 0, 1.., 3 -> {0, 3, ...}: 2 * 3 = 6; then -10, 10 plus one: 40; then +-20: 80.
        assert_eq!(sums, [6.0, 40.0, 80.0], "{sums:?}");
    }

    #[test]
    fn swaps_never_take_out_the_cheapest_path() {
        // The cheapest path sits in the middle of the points, so it adds least to the sum,
        // and level 1 offers paths far out on both sides to swap in.
        const MID: &[(f32, u32)] = &[(0.0, 0), (-1.0, 1000), (1.0, 2000)];
        const FAR: &[(f32, u32)] = &[(-9.0, 10_000), (9.0, 11_000), (-8.0, 12_000)];
        let mut line = Line {
            levels: 2,
            cap: 8,
            paths: [MID, FAR, &[]],
            prepared: 0,
        };
        let out = run(&mut line, 8, 3);
        let starts: Vec<u32, MAX_K> = out.iter().map(|p| p.segments[0].first).collect();
        assert_eq!(starts[0], 0, "{starts:?}");
        assert!(
            starts.contains(&10_000) && starts.contains(&11_000),
            "{starts:?}"
        );
    }

    #[test]
    fn the_greedy_picks_the_cheapest_first_then_the_farthest() {
        let mut line = Line {
            levels: 1,
            cap: 8,
            paths: [L0, &[], &[]],
            prepared: 0,
        };
        let out = run(&mut line, 8, 2);
        assert_eq!(out[0].segments[0].first, 0);
        assert_eq!(out[1].segments[0].first, 3000);
    }

    #[test]
    fn k_is_filled_with_the_least_overlapping_distinct_paths() {
        // All start within 100 frames of 0: every pair overlaps; 0 and 5 overlap 95%, 0
        // and 60 only 40%. Paths 7 and 7 are the same: only one may come back.
        const NEAR: &[(f32, u32)] = &[(0.0, 0), (1.0, 5), (2.0, 60), (3.0, 7), (3.0, 7)];
        let mut line = Line {
            levels: 1,
            cap: 8,
            paths: [NEAR, &[], &[]],
            prepared: 0,
        };
        let out = run(&mut line, 2, 5);
        assert_eq!(out.len(), 4, "{out:?}");
        for a in 0..out.len() {
            for b in a + 1..out.len() {
                assert_ne!(out[a], out[b]);
            }
        }
        // 60 overlaps 0 by 40% (< 50%): admitted before the relaxed ones.
        assert_eq!(out[1].segments[0].first, 60);
    }

    #[test]
    fn thresholds_go_from_max_overlap_to_one() {
        assert_eq!(threshold(0.5, 0), 0.5);
        assert_eq!(threshold(0.5, RELAX_STEPS), 1.0);
        assert!(threshold(0.5, 1) > 0.5 && threshold(0.5, 1) < threshold(0.5, 2));
        let a = plan_of(0);
        assert!(repeats(&a, &a, 1.0, RELAX_STEPS));
        assert!(!repeats(&a, &plan_of(50), 0.5, 0));
        assert!(repeats(&a, &plan_of(40), 0.5, 0));
        assert!(!repeats(&a, &plan_of(40), 0.5, 1));
    }
}
