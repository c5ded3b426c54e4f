//! Pose search: which database frames look most like a query pose.
//!
//! Two modes. [`SearchMode::Exact`] compares the query with every frame (the ground truth
//! for tests and benchmarks). [`SearchMode::Hashed`] follows the paper: nearest cluster
//! centres, Hamming ranking of the members' ITQ codes, exact re-ranking of the best few.
//! Both compare poses after floor-plane alignment ([`crate::pose`]), so the character's
//! place on the floor and its heading do not matter.

use crate::arena::{Arena, ArenaPlan};
use crate::blob::{Blob, Code, MAX_CODE_BITS, MAX_CODE_WORDS, MAX_JOINTS};
use crate::error::Error;
use crate::pose::{align, PreparedPose};

/// Most clusters a hashed search may probe.
pub const MAX_PROBES: usize = 16;
/// Most results one pose search returns.
pub const MAX_RESULTS: usize = 1024;

/// How to search. With serde: `{"kind": "exact"}` or
/// `{"kind": "hashed", "probes": P, "rerank": R}`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SearchMode {
    /// Compare with every frame.
    Exact,
    /// Cluster centres, then ITQ codes, then exact re-ranking.
    Hashed {
        /// Clusters to search, nearest centres first (1..=[`MAX_PROBES`]).
        probes: u8,
        /// Candidates re-ranked exactly (at least the result count).
        rerank: u16,
    },
}

impl SearchMode {
    /// The default hashed search: 3 clusters, 512 re-ranked (the smallest setting with
    /// recall@10 above 0.9 on the Bandai Namco graph; see BENCHMARKS.md).
    pub const DEFAULT_HASHED: SearchMode = SearchMode::Hashed {
        probes: 3,
        rerank: 512,
    };
}

/// One match: a database frame and its aligned RMS distance in metres.
#[derive(Clone, Copy, Debug, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct PoseMatch {
    /// Global frame index.
    pub frame: u32,
    /// Aligned root-mean-square joint distance, metres.
    pub distance: f32,
}

/// Checks a query pose: right joint count, finite, not absurdly far from the origin.
pub fn check_pose(blob: &Blob, pose: &[[f32; 3]]) -> Result<(), Error> {
    if pose.len() != blob.joints() {
        return Err(Error::BadPose {
            what: "joint count differs from the blob's skeleton",
        });
    }
    // MAX_COORD (1e6 m) keeps every squared sum far from f32 overflow.
    if pose
        .iter()
        .flatten()
        .any(|v| !v.is_finite() || v.abs() > crate::pose::MAX_COORD)
    {
        return Err(Error::BadPose {
            what: "coordinates must be finite and within 1e6 m",
        });
    }
    Ok(())
}

/// A pose-search job: inputs plus the caller's output buffer.
pub struct PoseSearchJob<'b, 'q, 'o> {
    /// The database.
    pub blob: &'b Blob<'b>,
    /// The query pose (`blob.joints()` joints, metres, Y up).
    pub pose: &'q [[f32; 3]],
    /// Search mode.
    pub mode: SearchMode,
    /// Results, best first; its length is the number of matches asked for.
    pub out: &'o mut [PoseMatch],
}

/// Candidates kept while re-ranking.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Candidate {
    frame: u32,
    hamming: u32,
}

impl PoseSearchJob<'_, '_, '_> {
    /// Checks the inputs without running.
    pub fn validate(&self) -> Result<(), Error> {
        check_pose(self.blob, self.pose)?;
        if self.out.is_empty() || self.out.len() > MAX_RESULTS {
            return Err(Error::BadOption {
                what: "results must be 1..=1024",
            });
        }
        if let SearchMode::Hashed { probes, rerank } = self.mode {
            if self.blob.index().is_none() {
                return Err(Error::NoIndex);
            }
            if probes == 0 || probes as usize > MAX_PROBES {
                return Err(Error::BadOption {
                    what: "probes must be 1..=16",
                });
            }
            if (rerank as usize) < self.out.len() {
                return Err(Error::BadOption {
                    what: "rerank must be at least the number of results",
                });
            }
        }
        Ok(())
    }

    /// Arena bytes [`run`](Self::run) needs.
    pub fn arena_bytes(mode: SearchMode) -> usize {
        let mut p = ArenaPlan::default();
        if let SearchMode::Hashed { rerank, .. } = mode {
            p.take::<Candidate>((rerank as usize).saturating_mul(2));
        }
        p.bytes()
    }

    /// Runs the search; returns how many matches were written (fewer than asked only when
    /// the database is smaller).
    pub fn run(self, arena: &mut Arena) -> Result<usize, Error> {
        self.validate()?;
        match self.mode {
            SearchMode::Exact => Ok(exact(self.blob, self.pose, self.out)),
            SearchMode::Hashed { probes, rerank } => {
                hashed(self.blob, self.pose, probes, rerank, self.out, arena)
            }
        }
    }
}

/// Inserts `m` into the sorted top list `out[..*len]` (kept ascending by distance).
pub(crate) fn insert_top(out: &mut [PoseMatch], len: &mut usize, m: PoseMatch) {
    let cap = out.len();
    if *len == cap {
        match out.last() {
            Some(worst) if m.distance < worst.distance => {}
            _ => return,
        }
    } else {
        *len = len.saturating_add(1);
    }
    let mut i = len.saturating_sub(1);
    while i > 0 {
        let prev = match out.get(i.saturating_sub(1)) {
            Some(p) if p.distance > m.distance => *p,
            _ => break,
        };
        if let Some(slot) = out.get_mut(i) {
            *slot = prev;
        }
        i = i.saturating_sub(1);
    }
    if let Some(slot) = out.get_mut(i) {
        *slot = m;
    }
}

/// Most matches [`spread`] keeps.
pub const MAX_SPREAD: usize = 256;

/// Keeps, in order, at most `limit` matches, each at least `min_gap` frames from every
/// earlier kept match of the same take: neighbouring frames of one take are
/// near-duplicates, and a query should get candidates from many places. Returns the
/// new length. O(len * kept).
pub fn spread(
    blob: &Blob,
    matches: &mut [PoseMatch],
    len: usize,
    min_gap: u32,
    limit: usize,
) -> usize {
    let limit = limit.min(MAX_SPREAD);
    let mut seqs = [u32::MAX; MAX_SPREAD];
    let mut kept = 0usize;
    for i in 0..len.min(matches.len()) {
        if kept >= limit {
            break;
        }
        let Some(m) = matches.get(i).copied() else {
            break;
        };
        let seq = blob
            .sequence_of_frame(m.frame)
            .map(|s| s.index)
            .unwrap_or(u32::MAX);
        let close = matches
            .iter()
            .zip(seqs.iter())
            .take(kept)
            .any(|(k, s)| *s == seq && k.frame.abs_diff(m.frame) < min_gap);
        if !close {
            if let (Some(slot), Some(s)) = (matches.get_mut(kept), seqs.get_mut(kept)) {
                *slot = m;
                *s = seq;
            }
            kept = kept.saturating_add(1);
        }
    }
    kept
}

fn rms(sq: f32, joints: usize) -> f32 {
    libm::sqrtf(sq / joints.max(1) as f32)
}

/// Exact search over every frame.
pub(crate) fn exact(blob: &Blob, query: &[[f32; 3]], out: &mut [PoseMatch]) -> usize {
    let j = blob.joints();
    let prepared = PreparedPose::new(query.get(..j).unwrap_or(query));
    let mut len = 0;
    for f in 0..blob.frames() {
        let Some(joints) = blob.joints_on_root(f) else {
            continue;
        };
        let d = prepared.sq_sum_of(joints);
        insert_top(
            out,
            &mut len,
            PoseMatch {
                frame: f as u32,
                distance: rms(d, j),
            },
        );
    }
    len
}

/// The ITQ code of `query` in cluster `c` (`code_bits` projections, at most
/// [`MAX_CODE_BITS`]).
fn code_in_cluster(blob: &Blob, query: &[[f32; 3]], c: usize, centre: &[[f32; 3]]) -> Option<Code> {
    let ix = blob.index()?;
    let j = blob.joints();
    let dims = j.saturating_mul(3);
    let bits = (blob.header().code_bits as usize).min(MAX_CODE_BITS as usize);
    let t = align(query, centre);
    let mut v = [0.0f32; MAX_JOINTS * 3];
    for (p, slot) in query.iter().take(j).zip(v.chunks_exact_mut(3)) {
        slot.copy_from_slice(&t.apply(*p));
    }
    let mean = ix
        .mean
        .slice(c.checked_mul(dims)?, c.checked_add(1)?.checked_mul(dims)?)?;
    let rows = bits.checked_mul(dims)?;
    let proj = ix
        .proj
        .slice(c.checked_mul(rows)?, c.checked_add(1)?.checked_mul(rows)?)?;
    for (d, m) in mean.iter().enumerate() {
        *v.get_mut(d)? -= m;
    }
    let mut code: Code = [0; MAX_CODE_WORDS];
    for b in 0..bits {
        let row = proj.slice(b.checked_mul(dims)?, b.checked_add(1)?.checked_mul(dims)?)?;
        let dot: f32 = row.iter().zip(v.iter()).map(|(w, x)| w * x).sum();
        if dot > 0.0 {
            // b < 128: word b / 64, bit b % 64.
            let word = code.get_mut(b.checked_div(64)?)?;
            *word |= 1u64.checked_shl(b.checked_rem(64)? as u32)?;
        }
    }
    Some(code)
}

/// Cuts `buf[..len]` down to its `r` smallest Hamming distances, in place and in order:
/// all below the cut-off distance and the earliest ties at it. Returns the new length and
/// the cut-off when the cut dropped anything (only strictly closer members can then
/// improve the set), else `MAX_CODE_BITS + 1`.
fn keep_best(buf: &mut [Candidate], len: usize, r: usize) -> (usize, u32) {
    let len = len.min(buf.len());
    if len <= r {
        return (len, u32::from(MAX_CODE_BITS).saturating_add(1));
    }
    let mut hist = [0usize; MAX_CODE_BITS as usize + 1];
    for c in buf.iter().take(len) {
        if let Some(slot) = hist.get_mut(c.hamming as usize) {
            *slot = slot.saturating_add(1);
        }
    }
    // The smallest distance `cut` with at least `r` members at or below it.
    let (mut cut, mut below) = (0usize, 0usize);
    for (h, count) in hist.iter().enumerate() {
        if below.saturating_add(*count) >= r {
            cut = h;
            break;
        }
        below = below.saturating_add(*count);
    }
    let mut ties = r.saturating_sub(below);
    let mut kept = 0usize;
    for i in 0..len {
        let Some(c) = buf.get(i).copied() else { break };
        let h = c.hamming as usize;
        let keep = h < cut || (h == cut && ties > 0);
        if h == cut && keep {
            ties = ties.saturating_sub(1);
        }
        if keep {
            if let Some(slot) = buf.get_mut(kept) {
                *slot = c;
            }
            kept = kept.saturating_add(1);
        }
    }
    (kept, cut as u32)
}

/// The best `keep` Hamming candidates so far, gathered in one pass. Members go into a
/// buffer of twice that; when it fills, it is cut down to the `keep` best (see
/// [`keep_best`]) and from then on only strictly closer members are taken on.
struct Shortlist<'a> {
    buf: &'a mut [Candidate],
    len: usize,
    keep: usize,
    admit_below: u32,
}

impl Shortlist<'_> {
    #[inline]
    fn offer(&mut self, frame: u32, hamming: u32) {
        if self.len >= self.buf.len() {
            let (kept, cut) = keep_best(self.buf, self.len, self.keep);
            self.len = kept;
            self.admit_below = cut;
            if hamming >= self.admit_below {
                return;
            }
        }
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = Candidate { frame, hamming };
            self.len = self.len.saturating_add(1);
        }
    }
}

/// Offers one cluster's members to `list`: `codes` holds `W` little-endian `u64` words per
/// member, `members` one little-endian `u32` frame per member. This is the hot loop of a
/// hashed search (thousands of members per query), so it reads the bytes directly.
#[inline]
fn scan<const W: usize>(codes: &[u8], members: &[u8], q: &Code, list: &mut Shortlist) {
    // Distances a block at a time (a loop without branches, which the compiler can vectorize:
    // a quarter fewer instructions per query than one loop with the test inside),
    // then the few members under the cut-off are offered.
    const BLOCK: usize = 64;
    let le64 = |b: &[u8]| u64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
    let mut dist = [0u32; BLOCK];
    let code_bytes = W.saturating_mul(8);
    let blocks = codes
        .chunks(code_bytes.saturating_mul(BLOCK))
        .zip(members.chunks(BLOCK.saturating_mul(4)));
    for (codes, frames) in blocks {
        for (h, code) in dist.iter_mut().zip(codes.chunks_exact(code_bytes)) {
            let mut d = 0u32;
            for (word, q) in code.chunks_exact(8).zip(q.iter()) {
                d = d.wrapping_add((le64(word) ^ q).count_ones());
            }
            *h = d;
        }
        for (h, frame) in dist.iter().zip(frames.chunks_exact(4)) {
            if *h < list.admit_below {
                list.offer(u32::from_le_bytes(frame.try_into().unwrap_or([0; 4])), *h);
            }
        }
    }
}

/// Centres -> Hamming ranking -> exact re-rank.
fn hashed(
    blob: &Blob,
    query: &[[f32; 3]],
    probes: u8,
    rerank: u16,
    out: &mut [PoseMatch],
    arena: &mut Arena,
) -> Result<usize, Error> {
    let ix = blob.index().ok_or(Error::NoIndex)?;
    let j = blob.joints();
    let clusters = blob.header().clusters as usize;
    let prepared = PreparedPose::new(query.get(..j).unwrap_or(query));
    let mut pose = [[0.0f32; 3]; MAX_JOINTS];

    // 1. The nearest `probes` centres (a tiny sorted list).
    let mut near = [PoseMatch::default(); MAX_PROBES];
    let near = near
        .get_mut(..(probes as usize).min(clusters))
        .unwrap_or(&mut []);
    let mut n_near = 0;
    for c in 0..clusters {
        let Some(f) = ix.centres.get(c) else { continue };
        let Some(joints) = blob.joints_on_root(f as usize) else {
            continue;
        };
        let d = prepared.sq_sum_of(joints);
        insert_top(
            near,
            &mut n_near,
            PoseMatch {
                frame: c as u32,
                distance: d,
            },
        );
    }

    // 2. Hamming ranking: keep the `rerank` members with the smallest code distance, in
    // one pass (see `Shortlist`).
    let words = ix.words;
    let r = rerank as usize;
    let mut list = Shortlist {
        buf: arena.take::<Candidate>(r.saturating_mul(2))?,
        len: 0,
        keep: r,
        admit_below: u32::from(MAX_CODE_BITS).saturating_add(1),
    };
    for m in near.iter().take(n_near) {
        let c = m.frame as usize;
        let centre = ix.centres.get(c).unwrap_or(0) as usize;
        if blob.pose(centre, &mut pose).is_none() {
            continue;
        }
        let q = code_in_cluster(blob, query, c, pose.get(..j).unwrap_or(&[]))
            .unwrap_or([0; MAX_CODE_WORDS]);
        let (a, b) = (
            ix.offsets.get(c).unwrap_or(0) as usize,
            ix.offsets.get(c.saturating_add(1)).unwrap_or(0) as usize,
        );
        let (Some(codes), Some(members)) = (
            ix.codes
                .slice(a.saturating_mul(words), b.saturating_mul(words)),
            ix.members.slice(a, b),
        ) else {
            continue;
        };
        // One loop per code width, so the word loop unrolls.
        if words == 1 {
            scan::<1>(codes.as_bytes(), members.as_bytes(), &q, &mut list);
        } else {
            scan::<MAX_CODE_WORDS>(codes.as_bytes(), members.as_bytes(), &q, &mut list);
        }
    }
    let (buf, n_buf) = (list.buf, list.len);
    let (n_cand, _) = keep_best(buf, n_buf, r);
    let cands = buf.get(..n_cand).unwrap_or(&[]);

    // 3. Exact re-rank.
    let mut len = 0;
    for c in cands {
        let Some(joints) = blob.joints_on_root(c.frame as usize) else {
            continue;
        };
        let d = prepared.sq_sum_of(joints);
        insert_top(
            out,
            &mut len,
            PoseMatch {
                frame: c.frame,
                distance: rms(d, j),
            },
        );
    }
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use heapless::Vec;

    /// Largest cluster the scan test below uses.
    const MAX_MEMBERS: usize = 200;
    /// Largest shortlist (`keep`) the scan test below uses; its buffer holds twice that.
    const MAX_KEEP: usize = 64;

    fn cands(h: &[u32]) -> [Candidate; 8] {
        let mut c = [Candidate::default(); 8];
        for (i, (slot, h)) in c.iter_mut().zip(h).enumerate() {
            *slot = Candidate {
                frame: i as u32,
                hamming: *h,
            };
        }
        c
    }

    /// `scan` against the plain definition: every member whose `hamming_words` distance is
    /// among the `keep` smallest (earliest ties first), for both code widths and cluster
    /// sizes that are not a multiple of the block.
    #[test]
    fn scan_shortlists_the_members_with_the_smallest_hamming_distance() {
        use crate::blob::hamming_words;
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.next_u64();
        for (words, members, keep) in [
            (1usize, 1usize, 4usize),
            (1, 200, 16),
            (2, 131, 8),
            (2, 64, 64),
        ] {
            // Codes with few set bits, so distances repeat and ties are exercised.
            let codes: Vec<Code, MAX_MEMBERS> = (0..members)
                .map(|_| {
                    let mut c = [0u64; MAX_CODE_WORDS];
                    for w in c.iter_mut().take(words) {
                        *w = next() & next() & next();
                    }
                    c
                })
                .collect();
            let q: Code = [
                next() & next(),
                if words == 2 { next() & next() } else { 0 },
            ];
            let code_bytes: Vec<u8, { MAX_MEMBERS * MAX_CODE_WORDS * 8 }> = codes
                .iter()
                .flat_map(|c| c.iter().take(words).flat_map(|w| w.to_le_bytes()))
                .collect();
            let frames: Vec<u8, { MAX_MEMBERS * 4 }> = (0..members as u32)
                .flat_map(|f| (f * 3 + 1).to_le_bytes())
                .collect();
            let mut buf: Vec<Candidate, { MAX_KEEP * 2 }> = Vec::new();
            buf.resize(keep * 2, Candidate::default()).unwrap();
            let mut list = Shortlist {
                buf: &mut buf,
                len: 0,
                keep,
                admit_below: u32::from(MAX_CODE_BITS) + 1,
            };
            if words == 1 {
                scan::<1>(&code_bytes, &frames, &q, &mut list);
            } else {
                scan::<2>(&code_bytes, &frames, &q, &mut list);
            }
            let len = list.len;
            let (n, _) = keep_best(&mut buf, len, keep);
            // `sort` needs alloc; on whole tuples `sort_unstable` gives the same order.
            let mut got: Vec<(u32, u32), { MAX_KEEP * 2 }> =
                buf[..n].iter().map(|c| (c.hamming, c.frame)).collect();
            got.sort_unstable();
            let mut want: Vec<(u32, u32), MAX_MEMBERS> = codes
                .iter()
                .enumerate()
                .map(|(i, c)| (hamming_words(c, &q, words), i as u32 * 3 + 1))
                .collect();
            want.sort_unstable();
            want.truncate(keep);
            assert_eq!(got, want, "words {words}, members {members}, keep {keep}");
        }
    }

    #[test]
    fn keep_best_keeps_the_closest_and_the_earliest_ties_in_order() {
        let mut c = cands(&[5, 2, 3, 2, 7, 3, 1, 3]);
        let (kept, cut) = keep_best(&mut c, 8, 4);
        assert_eq!((kept, cut), (4, 3));
        let frames: [u32; 4] = core::array::from_fn(|i| c[i].frame);
        // 2, 2 and 1 are below the cut; of the three 3s the first (frame 2) fills the last slot.
        assert_eq!(frames, [1, 2, 3, 6]);
        // Nothing to drop: unchanged, and the cut-off admits every distance.
        let mut c = cands(&[4, 4, 4]);
        assert_eq!(keep_best(&mut c, 3, 4), (3, u32::from(MAX_CODE_BITS) + 1));
    }
}
