//! A bounded binary max-heap over a caller-owned slice, keyed by an `f32` cost.
//!
//! The beam keeps the Q cheapest entries: while the heap is full, a new entry replaces the
//! most expensive one only when it is cheaper. All operations are O(log Q), no allocation.

/// A cost kept finite: every cost is a sum of non-negative terms, and a sum past `f32::MAX`
/// (or NaN) saturates to `f32::MAX`, the worst cost, instead of reaching infinity. Hostile
/// edge costs in a blob or a huge `duration_weight` then still rank correctly and never
/// show up as `inf` in a result.
#[inline]
pub fn finite_cost(c: f32) -> f32 {
    if c <= f32::MAX {
        c
    } else {
        f32::MAX
    }
}

/// Something with a cost.
pub trait Costed: Copy {
    /// Lower is better.
    fn cost(&self) -> f32;
}

/// Pushes `item` into the max-heap `heap[..*len]` of capacity `heap.len()`, dropping the most
/// expensive entry when full. Returns false when `item` was not kept.
pub fn push_bounded<T: Costed>(heap: &mut [T], len: &mut usize, item: T) -> bool {
    let cap = heap.len();
    if cap == 0 {
        return false;
    }
    if *len < cap {
        if let Some(slot) = heap.get_mut(*len) {
            *slot = item;
        }
        let at = *len;
        *len = at.saturating_add(1);
        sift_up(heap, at);
        true
    } else {
        match heap.first_mut() {
            Some(top) if item.cost() < top.cost() => {
                *top = item;
                sift_down(heap, 0, *len);
                true
            }
            _ => false,
        }
    }
}

/// Like [`push_bounded`], for a caller that only needs the kept set, not heap order:
/// items are appended while there is room (no sifting: the beam's children mostly arrive
/// in rising cost, the worst case for a max-heap), and the slice is made a heap once, when
/// it fills; from then on it is [`push_bounded`]. Keeps the same set as [`push_bounded`]
/// up to which of equally cheap items survive.
pub fn push_lazy<T: Costed>(heap: &mut [T], len: &mut usize, item: T) -> bool {
    let cap = heap.len();
    if *len >= cap {
        return push_bounded(heap, len, item);
    }
    if let Some(slot) = heap.get_mut(*len) {
        *slot = item;
    }
    *len = len.saturating_add(1);
    if *len == cap {
        // Heapify: sift down every parent, last first.
        for i in (0..cap / 2).rev() {
            sift_down(heap, i, cap);
        }
    }
    true
}

fn sift_up<T: Costed>(heap: &mut [T], mut i: usize) {
    while i > 0 {
        let p = i.saturating_sub(1) / 2;
        let (Some(a), Some(b)) = (heap.get(i).copied(), heap.get(p).copied()) else {
            return;
        };
        if a.cost() <= b.cost() {
            return;
        }
        heap.swap(i, p);
        i = p;
    }
}

fn sift_down<T: Costed>(heap: &mut [T], i: usize, len: usize) {
    sift_down_by(heap, i, len, &|a: &T, b: &T| a.cost() > b.cost());
}

/// Moves the item at `i` down the heap `heap[..len]` ordered by `above` (`above(a, b)`: `a`
/// belongs nearer the root than `b`), through a hole instead of a swap at every level.
/// Ties between the children go left, and the item stops at the first child not above it.
fn sift_down_by<T: Copy, F: Fn(&T, &T) -> bool>(heap: &mut [T], i: usize, len: usize, above: &F) {
    let len = len.min(heap.len());
    let Some(item) = heap.get(i).copied() else {
        return;
    };
    let mut i = i;
    loop {
        // `i < len <= heap.len()`, so these cannot overflow in practice and a saturated
        // index fails the `< len` tests below.
        let l = i.saturating_mul(2).saturating_add(1);
        if l >= len {
            break;
        }
        let r = l.saturating_add(1);
        let Some(lc) = heap.get(l).copied() else {
            break;
        };
        let (big, child) = match heap.get(r).copied() {
            Some(rc) if r < len && above(&rc, &lc) => (r, rc),
            _ => (l, lc),
        };
        if !above(&child, &item) {
            break;
        }
        if let Some(slot) = heap.get_mut(i) {
            *slot = child;
        }
        i = big;
    }
    if let Some(slot) = heap.get_mut(i) {
        *slot = item;
    }
}

/// Makes `v` a heap ordered by `above` in O(n).
fn heapify_by<T: Copy, F: Fn(&T, &T) -> bool>(v: &mut [T], above: &F) {
    let n = v.len();
    for i in (0..n / 2).rev() {
        sift_down_by(v, i, n, above);
    }
}

/// Visits the items of `v` smallest first by `cmp` until `visit` returns false. Taking
/// the first few of many is cheap: a heap is built in O(n) and each visited item costs
/// O(log n). A visitor that keeps going past [`HEAP_VISITS`] items (a small graph, whose
/// finished paths mostly repeat each other, can visit them all) gets the rest from one
/// sort of what is left instead, in the same order: `cmp` must be a total order. `v` is
/// left reordered.
pub fn visit_ascending_by<T: Copy, F: Fn(&T, &T) -> core::cmp::Ordering + Copy>(
    v: &mut [T],
    cmp: F,
    mut visit: impl FnMut(&T) -> bool,
) {
    let below = |a: &T, b: &T| cmp(a, b) == core::cmp::Ordering::Less;
    heapify_by(v, &below);
    let mut end = v.len();
    let mut visited = 0usize;
    while end > 0 {
        if visited == HEAP_VISITS {
            let rest = v.get_mut(..end).unwrap_or(&mut []);
            // By value, as prediction's per-level sort calls it: one instance of the sort.
            rest.sort_unstable_by(cmp);
            for item in rest.iter() {
                if !visit(item) {
                    return;
                }
            }
            return;
        }
        let Some(first) = v.first().copied() else {
            return;
        };
        if !visit(&first) {
            return;
        }
        visited = visited.saturating_add(1);
        end = end.saturating_sub(1);
        v.swap(0, end);
        sift_down_by(v, 0, end, &below);
    }
}

/// Items [`visit_ascending_by`] takes from its heap before it sorts the rest.
pub const HEAP_VISITS: usize = 64;

/// Sorts the max-heap `heap[..len]` ascending by cost, in place (heapsort).
#[cfg(test)]
fn sort_ascending<T: Costed>(heap: &mut [T], len: usize) {
    let mut end = len.min(heap.len());
    while end > 1 {
        end = end.saturating_sub(1);
        heap.swap(0, end);
        sift_down(heap, 0, end);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    struct C(f32);
    impl Costed for C {
        fn cost(&self) -> f32 {
            self.0
        }
    }

    #[test]
    fn lazy_pushes_keep_the_same_cheapest_set() {
        let mut heap = [C(0.0); 4];
        let mut len = 0;
        for v in [1.0, 2.0, 3.0, 4.0, 5.0, 0.5, 9.0, 0.25, 2.5] {
            push_lazy(&mut heap, &mut len, C(v));
        }
        sort_ascending(&mut heap, len);
        assert_eq!(heap, [C(0.25), C(0.5), C(1.0), C(2.0)]);
        // Not full: everything kept, in arrival order.
        let mut heap = [C(0.0); 4];
        let mut len = 0;
        for v in [3.0, 1.0] {
            push_lazy(&mut heap, &mut len, C(v));
        }
        assert_eq!((len, heap[0], heap[1]), (2, C(3.0), C(1.0)));
    }

    #[test]
    fn sorts_and_visits_in_order() {
        let mut v = [5.0, 1.0, 9.0, 3.0, 7.0, 0.5, 2.0, 8.0].map(C);
        let cmp = |a: &C, b: &C| a.0.total_cmp(&b.0);
        let mut seen = [C(0.0); 3];
        let mut n = 0;
        visit_ascending_by(&mut v, cmp, |c| {
            seen[n] = *c;
            n += 1;
            n < 3
        });
        assert_eq!(seen, [C(0.5), C(1.0), C(2.0)]);
        v.sort_unstable_by(cmp);
        assert_eq!(v, [0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 8.0, 9.0].map(C));
    }

    #[test]
    fn a_long_visit_sorts_the_rest_in_the_same_order() {
        // 300 distinct costs in a scrambled order: every one visited, ascending, across
        // the switch from the heap to the sort.
        let mut v: [C; 300] = core::array::from_fn(|i| C(((i * 137) % 300) as f32));
        let mut seen = [C(-1.0); 300];
        let mut n = 0;
        visit_ascending_by(
            &mut v,
            |a: &C, b: &C| a.0.total_cmp(&b.0),
            |c| {
                seen[n] = *c;
                n += 1;
                true
            },
        );
        assert_eq!(n, 300);
        assert!(seen.iter().enumerate().all(|(i, c)| c.0 == i as f32));
        // Stopping after the switch stops there.
        let mut n = 0;
        visit_ascending_by(
            &mut v,
            |a: &C, b: &C| a.0.total_cmp(&b.0),
            |_| {
                n += 1;
                n < HEAP_VISITS + 10
            },
        );
        assert_eq!(n, HEAP_VISITS + 10);
    }

    #[test]
    fn keeps_the_cheapest_and_sorts_them() {
        let mut heap = [C(0.0); 4];
        let mut len = 0;
        for v in [5.0, 1.0, 9.0, 3.0, 7.0, 0.5, 2.0, 8.0] {
            push_bounded(&mut heap, &mut len, C(v));
        }
        sort_ascending(&mut heap, len);
        assert_eq!(heap, [C(0.5), C(1.0), C(2.0), C(3.0)]);
    }
}
