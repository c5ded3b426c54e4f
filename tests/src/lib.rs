//! Shared helpers for the end-to-end tests in `tests/tests/`: real bundled data, a
//! held-out take, and checks that every query path keeps its contract.

use mograph::ingest::{self, canonical, LoadOptions};
use mograph::pipeline::{self, BuildOptions};
use mograph_runtime::blob::{align_up, Header, Section, SectionKind, PREFIX_LEN};
use std::path::PathBuf;

/// The bundled CMU BVH folder.
pub fn bundled() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/cmu"))
}

/// The take kept out of the test graph; queries come from it.
pub const HELD_OUT: &str = "131_02.bvh";

/// A blob built at 30 fps from the bundled takes except [`HELD_OUT`] (built once per
/// test binary).
pub fn graph_without_held_out() -> Vec<u8> {
    static BLOB: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BLOB.get_or_init(build_without_held_out).clone()
}

/// The bundled transition network (trained on the bundled CMU exp-map takes; see
/// `data/nets/README.md`).
pub fn bundled_net() -> Vec<u8> {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/nets/cmu-30fps.mgtn"
    ));
    std::fs::read(&p).expect("data/nets/cmu-30fps.mgtn")
}

/// [`graph_without_held_out`] with the bundled transition network embedded.
pub fn graph_without_held_out_with_net() -> Vec<u8> {
    static BLOB: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BLOB.get_or_init(|| build(pipeline::NetSource::Section(bundled_net())))
        .clone()
}

fn build_without_held_out() -> Vec<u8> {
    build(pipeline::NetSource::None)
}

fn build(transition: pipeline::NetSource) -> Vec<u8> {
    let inputs: Vec<PathBuf> = std::fs::read_dir(bundled())
        .expect("bundled data")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh") && !p.ends_with(HELD_OUT))
        .collect();
    let opts = BuildOptions {
        fps: Some(30.0),
        transition,
        ..Default::default()
    };
    pipeline::build(&inputs, &opts).expect("build").blob
}

/// The held-out take as canonical positions at 30 fps: (frames, joints) -> frame-major.
pub fn held_out_take() -> (Vec<[f32; 3]>, usize) {
    let m = ingest::load_file(
        &bundled().join(HELD_OUT),
        &LoadOptions {
            fps: Some(30.0),
            ..Default::default()
        },
    )
    .expect("load held-out take");
    let c = canonical::to_canonical(&m).expect("canonical");
    let j = c.skeleton.len();
    (c.positions, j)
}

/// Frames where a knee's bend turns over: both this frame's and the next frame's knee
/// stand off their hip-ankle line by more than 5% of the thigh, and the two offsets point
/// more than 90 degrees apart (a knee that folds the wrong way for a frame).
pub fn knee_flips(out: &[[f32; 3]], j: usize, legs: &[(usize, usize, usize)]) -> usize {
    let bend = |f: usize, (h, k, a): (usize, usize, usize)| {
        let (hip, knee, ankle) = (out[f * j + h], out[f * j + k], out[f * j + a]);
        let thigh: Vec<f32> = (0..3).map(|i| knee[i] - hip[i]).collect();
        let leg: Vec<f32> = (0..3).map(|i| ankle[i] - hip[i]).collect();
        let dot = |x: &[f32], y: &[f32]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f32>();
        let t = dot(&thigh, &leg) / dot(&leg, &leg);
        let off: Vec<f32> = (0..3).map(|i| thigh[i] - leg[i] * t).collect();
        (dot(&off, &off).sqrt() > 0.05 * dot(&thigh, &thigh).sqrt()).then_some(off)
    };
    let frames = out.len() / j;
    let mut flips = 0;
    for &leg in legs {
        for f in 1..frames {
            if let (Some(x), Some(y)) = (bend(f - 1, leg), bend(f, leg)) {
                if x.iter().zip(&y).map(|(p, q)| p * q).sum::<f32>() < 0.0 {
                    flips += 1;
                }
            }
        }
    }
    flips
}

pub use mograph::eval::metrics::{knee_speeds, quantile};

/// Distance between two points.
pub fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The bundled takes of CMU subject 131 (one shared skeleton, so the blob carries the
/// rotations section).
pub const SUBJECT_131: [&str; 3] = ["131_01.bvh", "131_02.bvh", "131_03.bvh"];

/// A blob with rotations built at 30 fps from [`SUBJECT_131`], without the pose-search
/// index (queries use exact search); built once per test binary.
pub fn graph_with_rotations() -> Vec<u8> {
    static BLOB: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BLOB.get_or_init(|| rotations_blob(pipeline::NetSource::None))
        .clone()
}

/// [`graph_with_rotations`] with the bundled transition network embedded, so restores
/// bridge jumps with the network while rotations are blended.
pub fn graph_with_rotations_and_net() -> Vec<u8> {
    static BLOB: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BLOB.get_or_init(|| rotations_blob(pipeline::NetSource::Section(bundled_net())))
        .clone()
}

fn rotations_blob(transition: pipeline::NetSource) -> Vec<u8> {
    let inputs: Vec<PathBuf> = SUBJECT_131.iter().map(|f| bundled().join(f)).collect();
    let opts = BuildOptions {
        fps: Some(30.0),
        index: None,
        rotations: Some(true),
        transition,
        ..Default::default()
    };
    pipeline::build(&inputs, &opts).expect("build").blob
}

/// Up to `k` completion paths between two poses by exact pose search and J = 4 (the
/// restore tests' set-up; at least one usually jumps).
pub fn exact_completions(
    blob: &mograph_runtime::Blob,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: u32,
    k: usize,
) -> Vec<mograph_runtime::search::PathPlan> {
    use mograph_runtime::search::{CompletionJob, CompletionOptions, PathPlan, SearchMode};
    let options = CompletionOptions {
        max_jumps: 4,
        search: SearchMode::Exact,
        ..Default::default()
    };
    let mut arena = vec![0u8; CompletionJob::arena_bytes(blob, &options)];
    let mut plans = vec![PathPlan::default(); k];
    let n = CompletionJob {
        blob,
        start,
        end,
        frames,
        options,
        out: &mut plans,
    }
    .run(&mut mograph_runtime::Arena::new(&mut arena))
    .unwrap();
    plans.truncate(n);
    plans
}

/// A blob's decoded header and where its payload starts.
pub fn split(bytes: &[u8]) -> (Header, usize) {
    let hl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let header: Header = postcard::from_bytes(&bytes[PREFIX_LEN..PREFIX_LEN + hl]).unwrap();
    (header, align_up(PREFIX_LEN + hl).unwrap())
}

/// The header's entry for section `kind` (panics if the blob has none).
pub fn section(header: &Header, kind: SectionKind) -> Section {
    *header
        .sections
        .iter()
        .find(|s| s.kind == kind)
        .unwrap_or_else(|| panic!("no {} section", kind.name()))
}

/// [`section`], to edit.
pub fn section_mut(header: &mut Header, kind: SectionKind) -> &mut Section {
    header
        .sections
        .iter_mut()
        .find(|s| s.kind == kind)
        .unwrap_or_else(|| panic!("no {} section", kind.name()))
}

/// `bytes` with `header` re-encoded in front of its payload (which starts at
/// `payload_start`) and both checksums fixed, so that validation past the checksums is
/// what a test reaches. `None` if the new header does not fit before the payload.
///
/// A header that encodes shorter (a smaller count's varint) could end before an earlier
/// alignment boundary, and a reader would then start the payload there. Whether it does
/// depends on the header's length, which depends on the take names stored in the blob and
/// so on the checkout's path. So the zero padding up to the old payload start is declared
/// part of the header (postcard reads the header and ignores bytes after it): the payload
/// stays where it is, whatever the path.
pub fn reassemble(bytes: &[u8], mut header: Header, payload_start: usize) -> Option<Vec<u8>> {
    header.payload_crc = crc32fast::hash(bytes.get(payload_start..)?);
    let enc = postcard::to_allocvec(&header).ok()?;
    let end = PREFIX_LEN.checked_add(enc.len())?;
    if align_up(end)? > payload_start {
        return None;
    }
    let mut out = bytes.to_vec();
    out[PREFIX_LEN..payload_start].fill(0);
    out[PREFIX_LEN..end].copy_from_slice(&enc);
    let header_len = if align_up(end)? == payload_start {
        enc.len()
    } else {
        payload_start - PREFIX_LEN
    };
    let declared = &out[PREFIX_LEN..PREFIX_LEN + header_len];
    let crc = crc32fast::hash(declared);
    out[12..16].copy_from_slice(&(header_len as u32).to_le_bytes());
    out[16..20].copy_from_slice(&crc.to_le_bytes());
    Some(out)
}
