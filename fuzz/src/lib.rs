//! Shared harness of the fuzz targets: the seed blob, input generators for floats and
//! integers at and past their bounds, header surgery with the checksums fixed up, and the
//! contract checks every query result must pass.
//!
//! What counts as a failure (issue 7): a panic or abort (overflow checks and debug
//! assertions are on in cargo-fuzz builds), an out-of-bounds access (AddressSanitizer), a
//! hang (libFuzzer's `-timeout`), a heap allocation inside a runtime call (the counting
//! allocator below), or a result that breaks its contract (`check_*`).

use arbitrary::Arbitrary;
use mograph_runtime::blob::{align_up, Header, SectionKind, PREFIX_LEN};
use mograph_runtime::restore::{RestoreJob, RestoreOptions, Transition};
use mograph_runtime::rotations::{RotationRestoreJob, SourcePoseJob};
use mograph_runtime::search::plan::MAX_JUMPS;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseMatch, PoseSearchJob, PredictionJob,
    PredictionOptions, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::RefCell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A valid blob built from the bundled CMU takes:
/// `mograph build data/cmu --fps 15 --clusters 8 --code-bits 16 --out fuzz/seeds/blob/cmu15.mgb`
/// (573 frames, 17 joints, 5 takes, 36 nodes, 2 pose-search clusters; 81 KB).
pub static SEED_BLOB: &[u8] = include_bytes!("../seeds/blob/cmu15.mgb");

// ---------------------------------------------------------------------------------------
// No allocation inside runtime calls.

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs one runtime call and asserts it made no heap allocation.
pub fn no_alloc<R>(what: &str, f: impl FnOnce() -> R) -> R {
    let before = ALLOCS.load(Ordering::Relaxed);
    let r = f();
    let after = ALLOCS.load(Ordering::Relaxed);
    assert_eq!(before, after, "{what} allocated on the heap");
    r
}

// ---------------------------------------------------------------------------------------
// Input generators.

/// A float: mostly ordinary small values, often special ones (NaN, infinities, huge, tiny,
/// subnormal, the pose bound 1e6 and just past it), sometimes any bit pattern.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub struct F {
    mode: u8,
    bits: u32,
}

const SPECIAL_F: [f32; 22] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    f32::MIN,
    f32::MIN_POSITIVE,
    1.0e-45, // smallest subnormal
    1.0e-30,
    -1.0e-30,
    1.0e6,
    1.000_001e6,
    -1.0e6,
    1.0e20,
    1.0e-7,
    0.999_999_9,
    1.000_000_1,
    2.0,
];

impl F {
    /// The value.
    pub fn get(self) -> f32 {
        match self.mode % 4 {
            0 => SPECIAL_F[self.bits as usize % SPECIAL_F.len()],
            1 => f32::from_bits(self.bits),
            // Ordinary: [-2, 2) in steps of 1/1024.
            _ => (self.bits % 4096) as f32 / 1024.0 - 2.0,
        }
    }
}

/// An integer chosen near the bounds of its field (`bounds`, plus or minus 1), small, the
/// maximum, or anything.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub struct N {
    mode: u8,
    raw: u32,
}

impl N {
    /// The value, saturated to `max`.
    pub fn get(self, bounds: &[u64], max: u64) -> u64 {
        let v = match self.mode % 5 {
            0 => self.raw as u64,
            1 => (self.raw % 64) as u64,
            2 | 3 => {
                let b = bounds.get(self.raw as usize % bounds.len().max(1)).copied();
                let b = b.unwrap_or(0);
                match (self.raw >> 16) % 3 {
                    0 => b.saturating_sub(1),
                    1 => b,
                    _ => b.saturating_add(1),
                }
            }
            _ => max,
        };
        v.min(max)
    }
    /// As a `u8`.
    pub fn u8(self, bounds: &[u64]) -> u8 {
        self.get(bounds, u8::MAX as u64) as u8
    }
    /// As a `u16`.
    pub fn u16(self, bounds: &[u64]) -> u16 {
        self.get(bounds, u16::MAX as u64) as u16
    }
    /// As a `u32`.
    pub fn u32(self, bounds: &[u64]) -> u32 {
        self.get(bounds, u32::MAX as u64) as u32
    }
}

/// A query pose.
#[derive(Arbitrary, Debug, Clone)]
pub enum PoseSpec {
    /// A database frame, turned and moved on the floor, with a few coordinates edited.
    Frame {
        /// Frame (modulo the blob's frames).
        frame: u16,
        /// Yaw, radians.
        yaw: F,
        /// Floor shift.
        shift: [F; 2],
        /// Coordinate edits: joint, axis, new value.
        edits: Vec<(u8, u8, F)>,
    },
    /// Any joint count, any values.
    Raw(Vec<[F; 3]>),
}

impl PoseSpec {
    /// The pose for `blob` (an ordinary pose when the spec cannot be honoured).
    pub fn pose(&self, blob: &Blob) -> Vec<[f32; 3]> {
        let j = blob.joints();
        match self {
            PoseSpec::Frame {
                frame,
                yaw,
                shift,
                edits,
            } => {
                let mut p = vec![[0.0f32; 3]; j.max(1)];
                let f = *frame as usize % blob.frames().max(1);
                if blob.pose(f, &mut p).is_none() {
                    p.fill([0.0, 1.0, 0.0]);
                }
                let (s, c) = yaw.get().sin_cos();
                let (dx, dz) = (shift[0].get(), shift[1].get());
                for q in p.iter_mut() {
                    *q = [c * q[0] + s * q[2] + dx, q[1], -s * q[0] + c * q[2] + dz];
                }
                for (joint, axis, v) in edits.iter().take(4) {
                    let k = *joint as usize % p.len();
                    p[k][*axis as usize % 3] = v.get();
                }
                p.truncate(j);
                p
            }
            PoseSpec::Raw(v) => v
                .iter()
                .take(4 * 64)
                .map(|q| [q[0].get(), q[1].get(), q[2].get()])
                .collect(),
        }
    }
}

/// How a pose search is asked.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum ModeSpec {
    /// Exact.
    Exact,
    /// Hashed with these probes and re-rank count.
    Hashed(N, N),
}

impl ModeSpec {
    /// The mode.
    pub fn mode(self) -> SearchMode {
        match self {
            ModeSpec::Exact => SearchMode::Exact,
            ModeSpec::Hashed(p, r) => SearchMode::Hashed {
                probes: p.u8(&[0, 1, 3, 16, 17]),
                rerank: r.u16(&[0, 1, 10, 256, 1024, 1025]),
            },
        }
    }
}

/// Arena size relative to what the query says it needs.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum ArenaSpec {
    /// No bytes at all.
    Zero,
    /// Exactly the figure the query's `arena_bytes` gives.
    Exact,
    /// That many bytes fewer.
    Short(u16),
    /// Plenty.
    Plenty,
    /// Any size (up to the buffer).
    Raw(u32),
}

/// Largest arena handed to a query (bigger requests are `ArenaTooSmall`, also a path).
pub const ARENA_CAP: usize = 48 << 20;

impl ArenaSpec {
    /// Bytes to give for a query that needs `needed`.
    pub fn bytes(self, needed: usize) -> usize {
        let n = match self {
            ArenaSpec::Zero => 0,
            ArenaSpec::Exact => needed,
            ArenaSpec::Short(d) => needed.saturating_sub(d as usize + 1),
            ArenaSpec::Plenty => needed.saturating_mul(2).saturating_add(4096),
            ArenaSpec::Raw(r) => r as usize,
        };
        n.min(ARENA_CAP)
    }
}

/// Restore options.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub struct RestoreSpec {
    blend: N,
    sigma: F,
    radius: N,
    transition: N,
    knee_rate: F,
    default: bool,
    lock_rotations: bool,
    place_end: bool,
}

impl RestoreSpec {
    /// The options.
    pub fn options(self) -> RestoreOptions {
        if self.default {
            return RestoreOptions {
                foot_lock_rotations: self.lock_rotations,
                place_end: self.place_end,
                ..RestoreOptions::default()
            };
        }
        RestoreOptions {
            blend: self.blend.u16(&[0, 1, 10, 65535]),
            smooth_sigma: self.sigma.get(),
            smooth_radius: self.radius.u16(&[0, 1, 5, 16, 17]),
            transition: match self.transition.u16(&[0, 1, 2]) {
                0 => Transition::Auto,
                1 => Transition::Network,
                _ => Transition::Blend,
            },
            foot_lock_rotations: self.lock_rotations,
            knee_rate: self.knee_rate.get(),
            place_end: self.place_end,
            ..RestoreOptions::default()
        }
    }
}

// ---------------------------------------------------------------------------------------
// Scratch memory, allocated once, outside every runtime call.

/// Output buffers and the arena.
pub struct Scratch {
    /// Arena storage (`ARENA_CAP` plus room to misalign).
    pub arena: Vec<u8>,
    /// Pose-search output.
    pub matches: Vec<PoseMatch>,
    /// Completion and prediction output.
    pub plans: Vec<PathPlan>,
    /// Restore output.
    pub frames: Vec<[f32; 3]>,
    /// Rotation restore output: local rotations, and translations.
    pub rotations: Vec<[f32; 4]>,
    /// See `rotations`.
    pub translations: Vec<[f32; 3]>,
}

/// Most frames restored at once (restore cost is linear in them).
pub const MAX_RESTORE_FRAMES: usize = 2048;
/// Most matches / plans asked for (past the runtime's own limits on purpose).
pub const MAX_MATCHES: usize = 1100;
/// Most plans asked for.
pub const MAX_PLANS: usize = 40;

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch {
        arena: vec![0u8; ARENA_CAP + 64],
        matches: vec![PoseMatch::default(); MAX_MATCHES],
        plans: vec![PathPlan::default(); MAX_PLANS],
        frames: vec![[0.0; 3]; MAX_RESTORE_FRAMES * 64],
        rotations: vec![[0.0; 4]; MAX_RESTORE_FRAMES * 64],
        translations: vec![[0.0; 3]; MAX_RESTORE_FRAMES * 64],
    });
}

/// Runs `f` with the scratch buffers.
pub fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|s| f(&mut s.borrow_mut()))
}

/// `len` bytes of the arena storage starting `misalign % 16` bytes in.
pub fn arena_slice(storage: &mut [u8], misalign: u8, len: usize) -> &mut [u8] {
    let start = misalign as usize % 16;
    let end = (start + len).min(storage.len());
    &mut storage[start..end]
}

// ---------------------------------------------------------------------------------------
// Contracts.

/// Pose-search results: count within the output, frames in the database, distances finite,
/// non-negative and ascending.
pub fn check_matches(blob: &Blob, out: &[PoseMatch], n: usize) {
    assert!(n <= out.len(), "{n} matches written into {}", out.len());
    let found = &out[..n];
    for m in found {
        assert!(
            (m.frame as usize) < blob.frames(),
            "match frame {}",
            m.frame
        );
        assert!(
            m.distance.is_finite() && m.distance >= 0.0,
            "match distance {}",
            m.distance
        );
    }
    for w in found.windows(2) {
        assert!(w[0].distance <= w[1].distance, "matches out of order");
    }
}

/// A path: 1..=16 segments, each inside one take of the database, a finite cost.
pub fn check_plan(blob: &Blob, p: &PathPlan) {
    assert!(
        p.count >= 1 && p.count as usize <= MAX_JUMPS + 1,
        "plan with {} segments",
        p.count
    );
    for s in p.segments() {
        assert!(s.first <= s.last, "empty segment {s:?}");
        assert!(
            (s.last as usize) < blob.frames(),
            "segment {s:?} past the end"
        );
        let a = blob.sequence_of_frame(s.first).map(|q| q.index);
        let b = blob.sequence_of_frame(s.last).map(|q| q.index);
        assert!(a.is_some() && a == b, "segment {s:?} spans takes");
    }
    assert!(p.cost.is_finite(), "plan cost {}", p.cost);
}

/// Restores `plan` into `frames` frames and checks every coordinate is finite.
#[allow(clippy::too_many_arguments)]
pub fn restore_and_check(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    options: RestoreOptions,
    frames: usize,
    arena: ArenaSpec,
    misalign: u8,
    s: &mut Scratch,
) {
    let j = blob.joints();
    let frames = frames.min(MAX_RESTORE_FRAMES);
    let out = &mut s.frames[..(frames * j).min(MAX_RESTORE_FRAMES * 64)];
    let natural = plan.frames() as usize;
    let needed = RestoreJob::arena_bytes(blob, natural, frames);
    let buf = arena_slice(&mut s.arena, misalign, arena.bytes(needed));
    let r = no_alloc("restore", || {
        RestoreJob {
            blob,
            plan,
            start,
            end,
            options,
            out,
        }
        .run(&mut Arena::new(buf))
    });
    if r.is_ok() {
        assert!(frames >= 2, "restore accepted {frames} frames");
        for (i, v) in out.iter().enumerate() {
            assert!(
                v.iter().all(|c| c.is_finite()),
                "restored frame {} joint {} is {v:?}",
                i / j,
                i % j
            );
        }
    }
    // The same path through the rotation restore, when the blob has rotations.
    let Some(rot) = blob.rotations() else {
        return;
    };
    let (n, slots) = (rot.joints(), rot.translation_slots());
    let rotations = &mut s.rotations[..(frames * n).min(MAX_RESTORE_FRAMES * 64)];
    let translations = &mut s.translations[..(frames * slots).min(MAX_RESTORE_FRAMES * 64)];
    let needed = RotationRestoreJob::arena_bytes(blob, natural, frames);
    let buf = arena_slice(&mut s.arena, misalign, arena.bytes(needed));
    let r = no_alloc("rotation restore", || {
        RotationRestoreJob {
            blob,
            plan,
            start,
            end,
            start_rotations: None,
            end_rotations: None,
            options,
            out_rotations: rotations,
            out_translations: translations,
        }
        .run(&mut Arena::new(buf))
    });
    if r.is_ok() {
        for (i, q) in rotations.iter().enumerate() {
            let norm = q.iter().map(|c| c * c).sum::<f32>();
            assert!(
                (norm - 1.0).abs() < 1e-3,
                "rotation of frame {} joint {} is {q:?}",
                i / n,
                i % n
            );
        }
        assert!(translations.iter().flatten().all(|c| c.is_finite()));
        // The first and last frames back into canonical poses, as an engine turns its
        // character's pose into a query: no allocation, and finite when accepted.
        let set = plan
            .segments()
            .first()
            .and_then(|seg| blob.rest_offset_set(seg.first))
            .unwrap_or(0);
        let mut pose = [[0.0f32; 3]; 64];
        for f in [0, frames.saturating_sub(1)] {
            let (Some(q), Some(t)) = (
                rotations.get(f * n..(f + 1) * n),
                translations.get(f * slots..(f + 1) * slots),
            ) else {
                continue;
            };
            let out = &mut pose[..j];
            let r = no_alloc("source pose", || {
                SourcePoseJob {
                    blob,
                    rotations: q,
                    translations: t,
                    offset_set: set,
                    out,
                }
                .run()
            });
            if r.is_ok() {
                assert!(
                    pose[..j].iter().flatten().all(|c| c.is_finite()),
                    "source pose of frame {f} is not finite"
                );
            }
        }
    }
}

/// Options of modest cost for running every query on a blob that just opened.
pub fn quick_queries(blob: &Blob, s: &mut Scratch) {
    let j = blob.joints();
    let frames = blob.frames();
    let mut a = vec![[0.0f32; 3]; j];
    let mut b = vec![[0.0f32; 3]; j];
    if blob.pose(0, &mut a).is_none() {
        a.fill([0.0, 1.0, 0.0]);
    }
    if blob.pose(frames / 2, &mut b).is_none() {
        b.fill([0.1, 1.0, 0.0]);
    }
    // Inputs the checks below rely on must be valid for *this* blob.
    let ok_pose = |p: &[[f32; 3]]| p.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e6);
    let modes = [
        SearchMode::Exact,
        SearchMode::Hashed {
            probes: 2,
            rerank: 32,
        },
    ];
    for mode in modes {
        let (out, arena) = (&mut s.matches[..8], &mut s.arena);
        let n = no_alloc("pose search", || {
            PoseSearchJob {
                blob,
                pose: &a,
                mode,
                out,
            }
            .run(&mut Arena::new(&mut arena[..1 << 16]))
        });
        if let Ok(n) = n {
            check_matches(blob, &s.matches[..8], n);
        }
    }
    let copt = CompletionOptions {
        max_jumps: 3,
        beam: 32,
        start_candidates: 4,
        end_candidates: 4,
        candidate_pool: 16,
        search: SearchMode::Exact,
        finished: 64,
        ..Default::default()
    };
    let need = CompletionJob::arena_bytes(blob, &copt).min(ARENA_CAP);
    let (out, arena) = (&mut s.plans[..3], &mut s.arena);
    let r = no_alloc("completion", || {
        CompletionJob {
            blob,
            start: &a,
            end: &b,
            frames: 30,
            options: copt,
            out,
        }
        .run(&mut Arena::new(&mut arena[..need]))
    });
    if let Ok(n) = r {
        assert!(n <= 3);
        let plans: Vec<PathPlan> = s.plans[..n].to_vec();
        for p in &plans {
            check_plan(blob, p);
            if ok_pose(&a) && ok_pose(&b) {
                let o = RestoreOptions::default();
                restore_and_check(blob, p, &a, Some(&b), o, 30, ArenaSpec::Exact, 3, s);
            }
        }
    }
    let popt = PredictionOptions {
        max_jumps: 2,
        beam: 32,
        start_candidates: 4,
        start_pool: 16,
        search: SearchMode::Exact,
        finished: 64,
        ..Default::default()
    };
    let history: Vec<[f32; 3]> = a.iter().chain(b.iter()).copied().collect();
    let need = PredictionJob::arena_bytes(&popt).min(ARENA_CAP);
    let (out, arena) = (&mut s.plans[..3], &mut s.arena);
    let r = no_alloc("prediction", || {
        PredictionJob {
            blob,
            history: &history,
            horizon: 20,
            options: popt,
            out,
        }
        .run(&mut Arena::new(&mut arena[..need]))
    });
    if let Ok(n) = r {
        assert!(n <= 3);
        let plans: Vec<PathPlan> = s.plans[..n].to_vec();
        for p in &plans {
            check_plan(blob, p);
            assert_eq!(p.frames(), 21, "prediction of 20 frames: {p:?}");
            if ok_pose(&b) {
                let o = RestoreOptions::default();
                restore_and_check(blob, p, &b, None, o, 21, ArenaSpec::Plenty, 0, s);
            }
        }
    }
}

/// Touches every accessor of an opened blob, past the ends too.
pub fn exercise_accessors(blob: &Blob) {
    let mut pose = [[0.0f32; 3]; 64];
    for f in 0..blob.frames() + 2 {
        let _ = blob.pose(f, &mut pose);
        let _ = blob.root_position(f);
        let _ = blob.sequence_of_frame(f as u32);
    }
    let _ = blob.pose(usize::MAX, &mut pose);
    for n in 0..blob.nodes() as u32 + 2 {
        let _ = blob.edges(n).count();
        let _ = blob.sequence_of_node(n);
        let _ = blob.node_frame(n);
        let _ = blob.find_edge(n, n.wrapping_add(1));
    }
    for j in 0..blob.joints() + 2 {
        let _ = (blob.joint_name(j), blob.parent(j));
    }
    for s in 0..blob.sequence_count() + 2 {
        if let Some(seq) = blob.sequence(s) {
            let last = seq.first_frame.saturating_add(seq.frames);
            for f in [0, seq.first_frame, last.saturating_sub(1), last, u32::MAX] {
                let _ = blob.node_at_or_before(&seq, f);
                let _ = blob.node_at_or_after(&seq, f);
            }
        }
    }
    let _ = blob.penalty_curve().iter().count();
    let _ = blob.section_sizes().count();
    if let Some(r) = blob.rotations() {
        let sk = r.skeleton();
        for j in 0..r.joints() + 2 {
            let _ = (sk.name(j), sk.parent(j), sk.offset(j), sk.channel_count(j));
            let _ = (sk.channel(j, 0), sk.channel(j, 7), sk.canonical_source(j));
            let _ = (sk.animated_joint(j), sk.animated_slot(j));
            let _ = (sk.offset_in(sk.offset_sets(), j), sk.offset_in(1, j));
            let _ = sk.take_offset_set(j);
        }
        let mut q = [[0.0f32; 4]; 64];
        for f in 0..blob.frames() + 2 {
            let _ = (r.frame(f, &mut q), r.rotation(f, usize::MAX));
            let _ = blob.rest_offset_set(f as u32);
            for k in 0..r.translation_slots() + 1 {
                let _ = r.translation(f, k);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Blob surgery.

/// The seed blob's header and payload start.
pub fn split(bytes: &[u8]) -> Option<(Header, usize)> {
    let hl = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
    let header: Header = postcard::from_bytes(bytes.get(PREFIX_LEN..PREFIX_LEN + hl)?).ok()?;
    Some((header, align_up(PREFIX_LEN + hl)?))
}

/// Re-encodes `header` in front of `payload` with both checksums fixed up. When the new
/// header needs more room than the old one had, the payload moves back by whole
/// alignment units and every section offset with it.
pub fn reassemble(mut header: Header, payload: &[u8], payload_start: usize) -> Option<Vec<u8>> {
    header.payload_crc = crc32fast::hash(payload);
    let mut start = payload_start;
    let mut enc = postcard::to_allocvec(&header).ok()?;
    for _ in 0..4 {
        let need = align_up(PREFIX_LEN + enc.len())?;
        if need <= start {
            break;
        }
        let delta = need - start;
        for s in header.sections.iter_mut() {
            s.offset = s.offset.wrapping_add(delta as u32);
        }
        start = need;
        enc = postcard::to_allocvec(&header).ok()?;
    }
    if align_up(PREFIX_LEN + enc.len())? > start {
        return None;
    }
    let mut out = Vec::with_capacity(start + payload.len());
    out.extend_from_slice(&mograph_runtime::blob::MAGIC);
    out.extend_from_slice(&mograph_runtime::blob::FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(enc.len() as u32).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&enc).to_le_bytes());
    out.extend_from_slice(&enc);
    out.resize(start, 0);
    out.extend_from_slice(payload);
    Some(out)
}

/// The section kinds a blob may list.
pub fn section_kind(k: u16) -> SectionKind {
    SectionKind(k % 24)
}
