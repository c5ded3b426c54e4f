//! # mograph-ingest
//!
//! Ingestion, the first step of mograph's builder: motion files on disk -> [`Motion`]
//! (joint positions in metres, Y up), then onto the canonical 17 joints ([`canonical`]) and
//! one floor ([`floor`]). The builder re-exports it as `mograph::ingest`.
//!
//! Formats are recognized by content, not extension (see [`detect`]).
//! Every parser returns [`IngestError`] naming the file and, for text formats, the line.

use mograph_runtime::pose::MAX_COORD;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub mod bvh;
pub mod canonical;
pub mod deepmimic;
pub mod expmap;
pub mod floor;
pub mod guess;
pub mod resample;
pub mod scan;
pub mod skeleton;

pub use canonical::{family_of, to_canonical, JointMap};
pub use scan::{scan, scan_with_progress, Scan};

/// A skeleton: joint names, parent indices and rest offsets (metres, parent frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// Joint names, in file order.
    pub names: Vec<String>,
    /// Parent of each joint; `None` for the root. Parents always precede children.
    pub parents: Vec<Option<usize>>,
    /// Rest offset of each joint from its parent, in metres.
    pub offsets: Vec<[f32; 3]>,
}

impl Skeleton {
    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// True when the skeleton has no joints.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// Which known skeleton family a motion came from (decides the canonical mapping and units).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// CMU BVH, cgspeed "3dsMax-friendly" naming (LeftHip, LeftKnee, ...).
    CmuBvhMax,
    /// CMU BVH, cgspeed "MotionBuilder-friendly" naming (LeftUpLeg, LeftLeg, ...).
    CmuBvhMb,
    /// Bandai Namco Research BVH (22 joints).
    BandaiNamco,
    /// DeepMimic humanoid (pybullet humanoid.urdf).
    DeepMimic,
    /// CMU 38-joint exponential-map skeleton.
    CmuExpmap38,
    /// Human3.6M 32-joint exponential-map skeleton.
    H36mExpmap32,
    /// Already in the canonical 17-joint layout.
    Canonical,
    /// MotionBuilder / HumanIK joint names (LAFAN1, Mixamo, Rokoko, ...).
    HumanIk,
    /// Unreal Engine mannequin joint names (pelvis, thigh_l, calf_l, ...).
    UnrealMannequin,
    /// Not a recognized skeleton (loads fine, but has no canonical mapping).
    Unknown,
}

/// One motion sequence after forward kinematics and resampling.
#[derive(Clone, Debug)]
pub struct Motion {
    /// Where it came from (file path, used in messages and sequence names).
    pub source: PathBuf,
    /// Frames per second of `positions`.
    pub fps: f32,
    /// The skeleton `positions` are laid out on.
    pub skeleton: Skeleton,
    /// Skeleton family.
    pub family: Family,
    /// Global joint positions in metres, Y up: `frames * joints` entries, frame-major.
    pub positions: Vec<[f32; 3]>,
    /// Local joint rotations as unit quaternions `[w, x, y, z]`, `frames * joints`, when the
    /// source has rotation channels (BVH, DeepMimic, exp-map). Same frame rate as `positions`.
    pub rotations: Option<Vec<[f32; 4]>>,
    /// Root (joint 0) translation per frame in metres, when `rotations` is present.
    pub root_translation: Option<Vec<[f32; 3]>>,
    /// For BVH sources: each joint's channel list and the file's unit, so the motion can
    /// be written back as BVH with the source's channel order.
    pub bvh: Option<BvhLayout>,
    /// The user's mapping onto the canonical joints (`--joint-map`), which takes the place
    /// of the family's built-in table.
    pub joint_map: Option<Arc<canonical::JointMap>>,
}

/// Channel codes of a BVH joint, in file order.
pub mod channel {
    /// `Xposition`, `Yposition`, `Zposition` are 0, 1, 2.
    pub const X_POSITION: u8 = 0;
    /// `Xrotation`, `Yrotation`, `Zrotation` are 3, 4, 5.
    pub const X_ROTATION: u8 = 3;
    /// BVH channel name of a code (`None` past 5).
    pub fn name(c: u8) -> Option<&'static str> {
        [
            "Xposition",
            "Yposition",
            "Zposition",
            "Xrotation",
            "Yrotation",
            "Zrotation",
        ]
        .get(c as usize)
        .copied()
    }
}

/// How a BVH source laid out its channels.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhLayout {
    /// Per joint, its channel codes (see [`channel`]) in file order.
    pub channels: Vec<Vec<u8>>,
    /// Metres per file unit.
    pub unit_m: f32,
}

impl Motion {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        if self.skeleton.is_empty() {
            0
        } else {
            self.positions.len() / self.skeleton.len()
        }
    }
    /// Joint positions of frame `f`.
    pub fn frame(&self, f: usize) -> &[[f32; 3]] {
        let j = self.skeleton.len();
        &self.positions[f * j..(f + 1) * j]
    }
}

/// What kind of problem a bad file has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IngestErrorKind {
    /// The file could not be read.
    Io,
    /// Header ended early / missing required section.
    TruncatedHeader,
    /// Motion section ended before the claimed frame count.
    TruncatedMotion,
    /// A frame has more or fewer numbers than the channels declare.
    ChannelCount,
    /// NaN or infinite value.
    NonFinite,
    /// A position farther from the origin than a blob holds (`MAX_COORD`, 1e6 m).
    OutOfRange,
    /// Zero, negative or missing frame time.
    FrameTime,
    /// Skeleton not one of the supported families (no canonical mapping).
    UnknownSkeleton,
    /// Skeleton file with cyclic, missing or out-of-range parents.
    BadParents,
    /// Gzip stream corrupt or ended early.
    Gzip,
    /// Any other syntax error (unparsable number, unexpected token, bad JSON).
    Syntax,
    /// The file holds no frames.
    Empty,
}

/// A malformed motion file: names the file, the line for text formats, and what is wrong.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct IngestError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number, for text formats, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub kind: IngestErrorKind,
    /// Human-readable detail.
    pub message: String,
}

impl IngestError {
    /// Build an error.
    pub fn new(path: &Path, line: Option<usize>, kind: IngestErrorKind, message: String) -> Self {
        IngestError {
            path: path.to_path_buf(),
            line,
            kind,
            message,
        }
    }
}

/// How to load motion files.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Resample every motion to this rate; `None` keeps the source rate
    /// (DeepMimic clips, whose frame durations vary, always get a uniform rate).
    pub fps: Option<f32>,
    /// Exp-map skeleton file to use instead of searching for `skeleton_*.txt`.
    pub skeleton_override: Option<PathBuf>,
    /// Map every motion onto the canonical joints with this instead of a built-in table.
    pub joint_map: Option<Arc<canonical::JointMap>>,
}

/// What a file holds, judged by content.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Detected {
    /// BVH (starts with `HIERARCHY`).
    Bvh,
    /// DeepMimic JSON clip (`{` ... `"Frames"`).
    DeepMimic,
    /// Exp-map CSV with this many columns per line.
    Expmap {
        /// Numbers per line.
        columns: usize,
    },
    /// Not a motion file, and why.
    NotMotion(String),
}

/// Gzip magic bytes.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Recognize a file by its first bytes (`head`, possibly gzip-compressed) and, for files that
/// are known companions (URDF, skeleton files, licenses, READMEs), its name.
pub fn detect(path: &Path, head: &[u8]) -> Detected {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if name.ends_with(".urdf") {
        return Detected::NotMotion("URDF skeleton (read next to DeepMimic clips)".into());
    }
    if name.starts_with("skeleton_") && name.ends_with(".txt") {
        return Detected::NotMotion("exp-map skeleton file".into());
    }
    if name.starts_with("license") || name.starts_with("readme") || name.ends_with(".md") {
        return Detected::NotMotion("license or documentation".into());
    }
    // A gzip head: decompress what we can (the head is a prefix, so the stream is cut short).
    let mut inflated = Vec::new();
    let head = if head.starts_with(&GZIP_MAGIC) {
        let mut dec = flate2::read::GzDecoder::new(head);
        let mut buf = [0u8; 8192];
        loop {
            match dec.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => inflated.extend_from_slice(&buf[..n]),
            }
        }
        &inflated[..]
    } else {
        head
    };
    let text = String::from_utf8_lossy(head);
    let text = text.trim_start_matches('\u{feff}').trim_start();
    if text.is_empty() {
        return Detected::NotMotion("empty".into());
    }
    if text.starts_with("HIERARCHY") {
        return Detected::Bvh;
    }
    if text.starts_with('{') && text.contains("\"Frames\"") {
        return Detected::DeepMimic;
    }
    // Exp-map: the first line is all comma-separated numbers (at least a root + one joint).
    let first = text.lines().next().unwrap_or("");
    let fields: Vec<&str> = first.split(',').map(str::trim).collect();
    if fields.len() >= 6 && fields.iter().all(|f| f.parse::<f64>().is_ok()) {
        return Detected::Expmap {
            columns: fields.len(),
        };
    }
    Detected::NotMotion("not BVH, DeepMimic JSON or exp-map CSV (e.g. a label list)".into())
}

/// The UTF-8 byte order mark, which some exporters write at the start of a text file.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Read a whole file, transparently un-gzipping it when it starts with the gzip magic.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, IngestError> {
    let raw = std::fs::read(path)
        .map_err(|e| IngestError::new(path, None, IngestErrorKind::Io, e.to_string()))?;
    decompress(path, raw)
}

/// Un-gzip `raw` if it is gzip; a corrupt or truncated stream is [`IngestErrorKind::Gzip`].
pub fn decompress(path: &Path, raw: Vec<u8>) -> Result<Vec<u8>, IngestError> {
    if !raw.starts_with(&GZIP_MAGIC) {
        return Ok(raw);
    }
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(&raw[..])
        .read_to_end(&mut out)
        .map_err(|e| IngestError::new(path, None, IngestErrorKind::Gzip, format!("gzip: {e}")))?;
    Ok(out)
}

/// Load one motion file on its source skeleton (metres, Y up), resampled if `opts.fps` is set.
pub fn load_file(path: &Path, opts: &LoadOptions) -> Result<Motion, IngestError> {
    let bytes = read_bytes(path)?;
    load_bytes(path, &bytes, opts)
}

/// Load motion from bytes already read (and un-gzipped); `path` names it in errors and is
/// where companion files (URDF, skeleton files) are searched from.
pub fn load_bytes(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<Motion, IngestError> {
    // Windows tools may start a text file with a UTF-8 byte order mark; no parser expects it.
    let bytes = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(IngestError::new(
            path,
            None,
            IngestErrorKind::Empty,
            "empty file".into(),
        ));
    }
    let text = || String::from_utf8_lossy(bytes);
    // (motion, whether it is at `opts.fps` already).
    let (motion, resampled) = match detect(path, bytes) {
        Detected::Bvh => (bvh::parse(path, &text())?, false),
        // DeepMimic resamples internally (its frame durations vary).
        Detected::DeepMimic => (deepmimic::load(path, &text(), opts)?, true),
        Detected::Expmap { .. } => (expmap::load(path, &text(), opts)?, false),
        Detected::NotMotion(why) => {
            return Err(IngestError::new(
                path,
                None,
                IngestErrorKind::Syntax,
                format!("not a motion file: {why}"),
            ))
        }
    };
    let mut motion = match opts.fps {
        Some(fps) if !resampled => {
            let seconds = motion.frames() as f64 / motion.fps as f64;
            resample::check_length(path, seconds, fps as f64)?;
            resample::resample(&motion, fps)
        }
        _ => motion,
    };
    check_finite(path, &motion)?;
    motion.joint_map = opts.joint_map.clone();
    Ok(motion)
}

/// Every value each parser read was finite, but values too large for metres in f32 (a root
/// 1e300 units away) overflow on the way, and positions past the runtime's
/// [`MAX_COORD`] (1e6 m) would make a blob it refuses: refuse them here, naming the file
/// and frame (so `--skip-bad` can pass over the take), rather than let them reach the
/// graph.
fn check_finite(path: &Path, m: &Motion) -> Result<(), IngestError> {
    let joints = m.skeleton.len().max(1);
    let bad = |what: &str, i: usize, per_frame: usize| {
        let frame = i / per_frame.max(1);
        let joint = m
            .skeleton
            .names
            .get(i % per_frame.max(1))
            .map(String::as_str);
        IngestError::new(
            path,
            None,
            IngestErrorKind::NonFinite,
            match joint.filter(|_| per_frame == joints) {
                Some(j) => format!("frame {frame}, joint {j}: {what} not finite (too large?)"),
                None => format!("frame {frame}: {what} not finite (too large?)"),
            },
        )
    };
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if let Some(i) = m.positions.iter().position(|p| !finite(p)) {
        return Err(bad("position", i, joints));
    }
    let near = |v: &[f32; 3]| v.iter().all(|x| x.abs() <= MAX_COORD);
    let far = |what: &str, i: usize, per_frame: usize, v: &[f32; 3]| {
        let frame = i / per_frame.max(1);
        let joint = m.skeleton.names.get(i % per_frame.max(1));
        let at = match joint.filter(|_| per_frame == joints) {
            Some(j) => format!("frame {frame}, joint {j}"),
            None => format!("frame {frame}"),
        };
        IngestError::new(
            path,
            None,
            IngestErrorKind::OutOfRange,
            format!(
                "{at}: {what} ({:.3e}, {:.3e}, {:.3e}) m is past {MAX_COORD:e} m from the origin",
                v[0], v[1], v[2]
            ),
        )
    };
    if let Some(i) = m.positions.iter().position(|p| !near(p)) {
        return Err(far("position", i, joints, &m.positions[i]));
    }
    if let Some(r) = &m.rotations {
        if let Some(i) = r.iter().position(|q| !finite(q)) {
            return Err(bad("rotation", i, joints));
        }
    }
    if let Some(t) = &m.root_translation {
        if let Some(i) = t.iter().position(|p| !finite(p)) {
            return Err(bad("root translation", i, 1));
        }
        if let Some(i) = t.iter().position(|p| !near(p)) {
            return Err(far("root translation", i, 1, &t[i]));
        }
    }
    Ok(())
}

/// Root of the shared data set used by the tests, or `None` (with a note) when it is absent,
/// as in a fresh clone.
#[cfg(test)]
pub(crate) fn test_data(sub: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(sub);
    let p = if p.exists() {
        p
    } else {
        Path::new("/work/shared/data").join(sub)
    };
    if p.exists() {
        Some(p)
    } else {
        eprintln!("note: {} absent, skipping real-data test", p.display());
        None
    }
}

/// A folder of the real mocap bundled with the repository (`data/`, with its licenses): what
/// tests that must run in a fresh clone read.
#[cfg(test)]
pub(crate) fn bundled_data(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(sub)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detect_by_content() {
        let Some(root) = test_data("") else { return };
        let head = |p: &Path| {
            let b = std::fs::read(p).unwrap();
            detect(p, &b[..b.len().min(65536)])
        };
        let bandai = root.join("bandai-namco-research");
        let cases = [
            ("cmu-bvh-cgspeed/02_01.bvh", Detected::Bvh),
            (
                "bandai-namco-research/dataset-1/dataset-1_bow_active_001.bvh.gz",
                Detected::Bvh,
            ),
            (
                "deepmimic-pybullet/humanoid3d_walk.txt",
                Detected::DeepMimic,
            ),
            (
                "cmu-expmap-dmgnn/train/walking/walking_1.txt.gz",
                Detected::Expmap { columns: 117 },
            ),
        ];
        for (p, want) in cases {
            assert_eq!(head(&root.join(p)), want, "{p}");
        }
        for p in [
            bandai.join("dataset-1/cfg/content_label.txt"),
            bandai.join("LICENSE-dataset-1"),
            root.join("README.md"),
            root.join("h36m-expmap-format/README.md"),
            root.join("deepmimic-pybullet/humanoid.urdf"),
            root.join("cmu-expmap-dmgnn/skeleton_cmu38.txt"),
        ] {
            assert!(
                matches!(head(&p), Detected::NotMotion(_)),
                "{}",
                p.display()
            );
        }
    }

    /// A bundled file of each text format: BVH, DeepMimic JSON, gzipped exp-map CSV.
    const ONE_OF_EACH_FORMAT: [&str; 3] = [
        "cmu/02_01.bvh",
        "deepmimic/humanoid3d_kick.txt",
        "cmu-expmap/running/running_1.txt.gz",
    ];

    /// A byte order mark in front (as Windows tools write one) reads the same motion, in
    /// each text format. Before, the BVH reader said `expected HIERARCHY, found
    /// "\u{feff}HIERARCHY"`.
    #[test]
    fn a_byte_order_mark_is_skipped() {
        let opts = LoadOptions::default();
        for rel in ONE_OF_EACH_FORMAT {
            let path = bundled_data(rel);
            let plain = read_bytes(&path).unwrap();
            let marked = [UTF8_BOM, &plain].concat();
            let (a, b) = (
                load_bytes(&path, &plain, &opts).unwrap(),
                load_bytes(&path, &marked, &opts).unwrap_or_else(|e| panic!("{rel}: {e}")),
            );
            assert_eq!(a.positions, b.positions, "{rel}");
        }
    }

    /// Every prefix / byte edit of real files must give Ok or Err, never a panic.
    #[test]
    fn never_panics_on_cut_or_edited_files() {
        let opts = LoadOptions::default();
        for rel in ONE_OF_EACH_FORMAT {
            let path = bundled_data(rel);
            let full = read_bytes(&path).unwrap();
            let bytes = &full[..full.len().min(40_000)];
            for cut in (0..bytes.len()).step_by(997) {
                let _ = load_bytes(&path, &bytes[..cut], &opts);
                let mut edited = bytes.to_vec();
                edited[cut] = b"{}[],:-.e\n x9"[cut % 13];
                let _ = load_bytes(&path, &edited, &opts);
            }
        }
    }
}
