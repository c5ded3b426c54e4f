//! A found path, as the search returns it and restore reads it.

/// Most jumps one path may take.
pub const MAX_JUMPS: usize = 15;
/// Most segments one path has (jumps + 1).
pub const MAX_SEGMENTS: usize = MAX_JUMPS + 1;

/// A run of consecutive database frames `[first, last]` of one take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Segment {
    /// First global frame.
    pub first: u32,
    /// Last global frame (inclusive).
    pub last: u32,
}

impl Segment {
    /// Frames in the segment.
    pub fn len(&self) -> u32 {
        self.last.saturating_sub(self.first).saturating_add(1)
    }
    /// Never true for a segment the search made.
    pub fn is_empty(&self) -> bool {
        self.last < self.first
    }
}

/// A path through the graph: segments played one after another, a jump between each.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct PathPlan {
    /// The segments; `segments[..count]` are used.
    pub segments: [Segment; MAX_SEGMENTS],
    /// Segments used (jumps + 1).
    pub count: u32,
    /// Total cost: match costs at both ends, transition costs, duration mismatch, and for
    /// a completion with a slide weight the foot-slide term.
    pub cost: f32,
}

impl PathPlan {
    /// The used segments.
    pub fn segments(&self) -> &[Segment] {
        self.segments.get(..self.count as usize).unwrap_or(&[])
    }
    /// Jumps taken.
    pub fn jumps(&self) -> u32 {
        self.count.saturating_sub(1)
    }
    /// Natural length in frames (before retiming).
    pub fn frames(&self) -> u32 {
        self.segments()
            .iter()
            .fold(0u32, |n, s| n.saturating_add(s.len()))
    }
    /// Fraction of the shorter path's frames that the two paths share.
    pub fn overlap(&self, other: &PathPlan) -> f32 {
        let n = self.frames().min(other.frames()).max(1);
        self.shared_frames(other) as f32 / n as f32
    }

    /// Frames the two paths both play (a frame played twice by one counts twice).
    fn shared_frames(&self, other: &PathPlan) -> u32 {
        let mut shared = 0u32;
        for a in self.segments() {
            for b in other.segments() {
                let lo = a.first.max(b.first);
                let hi = a.last.min(b.last);
                if hi >= lo {
                    shared = shared.saturating_add(hi.saturating_sub(lo).saturating_add(1));
                }
            }
        }
        shared
    }

    /// Like [`overlap`](Self::overlap), but leaving out the beginning the two paths have in
    /// common (the same frames in the same order from their first frame): the fraction of
    /// the shorter path's remaining frames that the other path also plays. Futures of one
    /// query branch from a few starts, so a shared beginning is what a set of futures
    /// looks like, not a repeat; frames shared after they part are. A path that is all
    /// beginning (the same path, or the start of the other) counts 1.
    pub fn overlap_after_branch(&self, other: &PathPlan) -> f32 {
        let mut prefix = 0u32;
        for (a, b) in self.segments().iter().zip(other.segments()) {
            if a.first != b.first {
                break;
            }
            prefix = prefix.saturating_add(a.last.min(b.last).saturating_sub(a.first));
            prefix = prefix.saturating_add(1);
            if a.last != b.last {
                break;
            }
        }
        let rest = self.frames().min(other.frames()).saturating_sub(prefix);
        if rest == 0 {
            return 1.0;
        }
        self.shared_frames(other).saturating_sub(prefix) as f32 / rest as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_counts_shared_frames() {
        let mut a = PathPlan::default();
        a.segments[0] = Segment { first: 0, last: 9 };
        a.segments[1] = Segment {
            first: 100,
            last: 109,
        };
        a.count = 2;
        let mut b = PathPlan::default();
        b.segments[0] = Segment { first: 5, last: 14 };
        b.count = 1;
        assert_eq!(a.frames(), 20);
        assert_eq!(a.jumps(), 1);
        assert!((a.overlap(&b) - 0.5).abs() < 1e-6);
        assert!((a.overlap(&a) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn overlap_after_branch_leaves_out_the_common_beginning() {
        // Both play 0..=39, then one goes on in its take and the other jumps away.
        let mut a = PathPlan::default();
        a.segments[0] = Segment { first: 0, last: 59 };
        a.count = 1;
        let mut b = PathPlan::default();
        b.segments[0] = Segment { first: 0, last: 39 };
        b.segments[1] = Segment {
            first: 500,
            last: 519,
        };
        b.count = 2;
        assert!(a.overlap(&b) > 0.6);
        assert_eq!(a.overlap_after_branch(&b), 0.0);
        // Jumping back into the frames the other plays after they part is a repeat.
        let mut c = b;
        c.segments[1] = Segment {
            first: 41,
            last: 60,
        };
        assert!(a.overlap_after_branch(&c) > 0.9);
        assert_eq!(a.overlap_after_branch(&a), 1.0);
        // Different starts: as `overlap`.
        let mut d = PathPlan::default();
        d.segments[0] = Segment {
            first: 30,
            last: 89,
        };
        d.count = 1;
        assert!((a.overlap_after_branch(&d) - a.overlap(&d)).abs() < 1e-6);
    }
}
