//! The broken-mocap corpus (`tests/data/broken/`, made by `make_corpus.py` from real takes):
//! every failure kind the ingestion knows, each giving its error kind with the file and the
//! line, none panicking, none allocating without bound.

use mograph::ingest::{self, canonical, IngestErrorKind as K, LoadOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};

/// Counts the live and peak heap bytes of the current thread (tests run on many threads;
/// each measures its own).
struct Peak;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn note(delta: isize) {
    // `try_with`: the thread-locals may already be gone while a thread shuts down.
    let _ = LIVE.try_with(|l| {
        let v = l.get() + delta;
        l.set(v);
        let _ = PEAK.try_with(|p| p.set(p.get().max(v)));
    });
}

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size() as isize);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        note(-(l.size() as isize));
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        note(new as isize - l.size() as isize);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// Runs `f` and returns its result with the most heap bytes it held at once.
fn peak_bytes<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let base = LIVE.with(|l| l.get());
    PEAK.with(|p| p.set(base));
    let r = f();
    let peak = PEAK.with(|p| p.get()) - base;
    (r, peak.max(0) as usize)
}

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/broken")
        .join(name)
}

fn real_skeleton() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu-expmap/skeleton_cmu38.txt")
}

/// Loads `file` (with `skeleton`, for exp-map files, when given) and maps it onto the
/// canonical skeleton, as `mograph build` does.
fn load(file: &Path, skeleton: Option<PathBuf>) -> Result<(), ingest::IngestError> {
    let opts = LoadOptions {
        fps: Some(30.0),
        skeleton_override: skeleton,
        ..Default::default()
    };
    let m = ingest::load_file(file, &opts)?;
    canonical::to_canonical(&m)?;
    Ok(())
}

/// One corpus file: the error it must give.
struct Case {
    file: &'static str,
    /// A skeleton file for exp-map data (`None`: the loader's own search).
    skeleton: Option<&'static str>,
    kind: K,
    /// The file the error must name (the skeleton's, for skeleton errors).
    blamed: &'static str,
    line: Option<usize>,
}

const fn case(file: &'static str, kind: K, line: Option<usize>) -> Case {
    Case {
        file,
        skeleton: None,
        kind,
        blamed: file,
        line,
    }
}

const fn with_skeleton(file: &'static str, skeleton: &'static str, kind: K, line: usize) -> Case {
    Case {
        file,
        skeleton: Some(skeleton),
        kind,
        blamed: skeleton,
        line: Some(line),
    }
}

// The BVH files keep 02_01.bvh's 184-line hierarchy: "MOTION" is line 185, "Frames:" 186,
// "Frame Time:" 187 and the three frames 188-190.
const CASES: &[Case] = &[
    // Cut after line 100, inside the hierarchy: the header ends while a joint is open.
    case("bvh_truncated_header.bvh", K::TruncatedHeader, Some(100)),
    case("bvh_no_motion_section.bvh", K::TruncatedHeader, Some(184)),
    // Frames: 10 with three frames: the motion ends on line 191.
    case("bvh_truncated_motion.bvh", K::TruncatedMotion, Some(191)),
    case("bvh_huge_frame_claim.bvh", K::TruncatedMotion, Some(191)),
    case("bvh_missing_channel.bvh", K::ChannelCount, Some(189)),
    case("bvh_extra_channel.bvh", K::ChannelCount, Some(190)),
    case("bvh_nan.bvh", K::NonFinite, Some(189)),
    case("bvh_inf.bvh", K::NonFinite, Some(188)),
    case("bvh_overflow.bvh", K::NonFinite, Some(190)),
    // Checked after forward kinematics and resampling, so no line.
    case("bvh_far_root.bvh", K::OutOfRange, None),
    case("bvh_zero_frame_time.bvh", K::FrameTime, Some(187)),
    case("bvh_negative_frame_time.bvh", K::FrameTime, Some(187)),
    case("bvh_bad_number.bvh", K::Syntax, Some(189)),
    // Joint names of no known family: the whole hierarchy is at fault, no single line.
    case("bvh_unknown_joints.bvh", K::UnknownSkeleton, None),
    case("bvh_gzip_cut.bvh.gz", K::Gzip, None),
    case("empty.bvh", K::Empty, None),
    case("whitespace_only.bvh", K::Empty, None),
    case("no_such_file.bvh", K::Io, None),
    case("expmap_missing_column.csv", K::ChannelCount, Some(3)),
    case("expmap_nan.csv", K::NonFinite, Some(2)),
    // 120 columns: no skeleton_*.txt with 39 joints in this folder or above it.
    case("expmap_unknown_width.csv", K::UnknownSkeleton, Some(1)),
    // Skeleton files: the error names the skeleton file and the offending joint's line
    // (four comment lines come first, joint j is on line j + 5).
    with_skeleton(
        "expmap_ok.csv",
        "bad_skeleton_cyclic_parents.txt",
        K::BadParents,
        7,
    ),
    with_skeleton(
        "expmap_ok.csv",
        "bad_skeleton_missing_parent.txt",
        K::BadParents,
        12,
    ),
    with_skeleton(
        "expmap_ok.csv",
        "bad_skeleton_second_root.txt",
        K::BadParents,
        17,
    ),
    // DeepMimic: frames are on lines 5-7.
    case("deepmimic_wrong_width.txt", K::ChannelCount, Some(6)),
    case("deepmimic_negative_duration.txt", K::FrameTime, Some(7)),
    case("deepmimic_cut.txt", K::TruncatedMotion, Some(7)),
];

#[test]
fn every_broken_file_gives_its_error_kind_file_and_line() {
    let mut failures = Vec::new();
    for c in CASES {
        let file = corpus(c.file);
        let skeleton = c.skeleton.map(corpus);
        let got = std::panic::catch_unwind(|| load(&file, skeleton.clone()));
        let e = match got {
            Err(_) => {
                failures.push(format!("{}: panicked", c.file));
                continue;
            }
            Ok(Ok(())) => {
                failures.push(format!("{}: loaded without an error", c.file));
                continue;
            }
            Ok(Err(e)) => e,
        };
        let blamed = corpus(c.blamed);
        if (e.kind, e.line, &e.path) != (c.kind, c.line, &blamed) {
            failures.push(format!(
                "{}: want {:?} at {}:{:?}, got {:?} at {}:{:?} ({})",
                c.file,
                c.kind,
                c.blamed,
                c.line,
                e.kind,
                e.path.display(),
                e.line,
                e.message
            ));
        }
        // The message a user sees names the file (and the line, when there is one).
        let shown = e.to_string();
        let want = match c.line {
            Some(l) => format!("{}:{l}: ", blamed.display()),
            None => format!("{}: ", blamed.display()),
        };
        if !shown.starts_with(&want) {
            failures.push(format!(
                "{}: message {shown:?} does not start with {want:?}",
                c.file
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn every_failure_kind_is_covered() {
    use K::*;
    for kind in [
        Io,
        TruncatedHeader,
        TruncatedMotion,
        ChannelCount,
        NonFinite,
        OutOfRange,
        FrameTime,
        UnknownSkeleton,
        BadParents,
        Gzip,
        Syntax,
        Empty,
    ] {
        // `match` makes a new kind a compile error here until the corpus covers it.
        match kind {
            Io | TruncatedHeader | TruncatedMotion | ChannelCount | NonFinite | OutOfRange
            | FrameTime | UnknownSkeleton | BadParents | Gzip | Syntax | Empty => {}
        }
        assert!(
            CASES.iter().any(|c| c.kind == kind),
            "no corpus file for {kind:?}"
        );
    }
}

#[test]
fn the_unedited_cuts_load() {
    load(&corpus("bvh_ok_3_frames.bvh"), None).expect("3-frame BVH cut");
    load(&corpus("expmap_ok.csv"), Some(real_skeleton())).expect("4-frame exp-map cut");
}

#[test]
fn corpus_files_are_small() {
    for c in CASES {
        if let Ok(m) = std::fs::metadata(corpus(c.file)) {
            assert!(m.len() <= 8 * 1024, "{} is {} bytes", c.file, m.len());
        }
    }
}

/// A claimed frame count is never trusted before the frames are there: a BVH claiming
/// 2,000,000,000 frames with three in its body holds about what the 3-frame file holds.
#[test]
fn a_huge_frame_claim_does_not_allocate_for_the_claim() {
    let (ok, ok_peak) =
        peak_bytes(|| ingest::load_file(&corpus("bvh_ok_3_frames.bvh"), &LoadOptions::default()));
    assert!(ok.is_ok());
    let (huge, huge_peak) = peak_bytes(|| {
        ingest::load_file(&corpus("bvh_huge_frame_claim.bvh"), &LoadOptions::default())
    });
    assert_eq!(huge.unwrap_err().kind, K::TruncatedMotion);
    // 2e9 frames x 31 joints x 12 bytes would be ~700 GB; the loader reserves at most a
    // bounded number of frames up front (10,000), a few MB.
    assert!(
        huge_peak < 32 << 20,
        "peak {huge_peak} bytes for a 7 KB file (3-frame file: {ok_peak})"
    );
}
