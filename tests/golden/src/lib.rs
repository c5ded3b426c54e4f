//! # mograph-golden
//!
//! One file of queries and answers, `tests/golden/golden.json`, drives every target the
//! runtime runs on: native (this crate's test), the C ABI (`capi/tests/c`), the WASM
//! sandbox (`capi/tests/wasm.rs`), the browser page (`web/test`) and the firmware.
//!
//! The queries run on `tests/golden/cmu30.mgb`, built deterministically from the bundled
//! data with `mograph build data/cmu --fps 30 --transition-net data/nets/cmu-30fps.mgtn --out tests/golden/cmu30.mgb`.
//!
//! Answers are what the native runtime returns. Integers (matched frames, path segments,
//! counts, arena sizes) must agree bit for bit; floats within [`Tolerance`]. Re-bless after
//! an intended change of the runtime or the blob with
//! `MOGRAPH_BLESS=1 cargo test -p mograph-golden` (see `tests/golden/README.md`).

use mograph_runtime::restore::{RestoreJob, RestoreOptions, Transition};
use mograph_runtime::rotations::RotationRestoreJob;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PoseMatch, PoseSearchJob, PredictionJob,
    PredictionOptions, SearchMode,
};
use mograph_runtime::{Arena, Blob};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Version of the golden file's layout.
pub const FORMAT: u32 = 1;

/// The folder holding the golden file and its blob.
pub fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Path of the golden file.
pub fn golden_path() -> PathBuf {
    dir().join("golden.json")
}

/// The checked-in golden file.
pub fn load() -> Golden {
    let text = std::fs::read_to_string(golden_path()).expect("read tests/golden/golden.json");
    serde_json::from_str(&text).expect("parse tests/golden/golden.json")
}

/// `g` as the golden file's text: pretty JSON with every array of numbers on one line
/// (a point, a quaternion), so a pose reads as one line per joint.
pub fn to_json(g: &Golden) -> String {
    let pretty = serde_json::to_string_pretty(g).expect("golden file to JSON");
    let mut out = String::with_capacity(pretty.len());
    let mut lines = pretty.lines().peekable();
    while let Some(line) = lines.next() {
        // An opening bracket followed by numbers and its closing bracket: join them.
        if line.ends_with('[') {
            let mut items = Vec::new();
            while let Some(next) = lines.peek() {
                let v = next.trim().trim_end_matches(',');
                if v.parse::<f64>().is_err() {
                    break;
                }
                items.push(v);
                lines.next();
            }
            if !items.is_empty() {
                if let Some(close) = lines.next_if(|l| l.trim_start().starts_with(']')) {
                    out.push_str(line);
                    out.push_str(&items.join(", "));
                    out.push_str(close.trim_start());
                    out.push('\n');
                    continue;
                }
                // Not a flat array after all (cannot happen for serde_json's output).
                out.push_str(line);
                out.push('\n');
                for v in items {
                    out.push_str(v);
                    out.push('\n');
                }
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// The bytes of the golden file's blob.
pub fn blob_bytes(g: &Golden) -> Vec<u8> {
    std::fs::read(dir().join(&g.blob)).expect("read the golden blob")
}

/// The whole golden file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Golden {
    /// [`FORMAT`].
    pub format: u32,
    /// What this file is.
    pub about: String,
    /// Blob file name, relative to this folder.
    pub blob: String,
    /// How the blob was built (from the repository root).
    pub build: String,
    /// Its size.
    pub blob_bytes: usize,
    /// CRC-32 (IEEE) of the blob file.
    pub blob_crc32: u32,
    /// Joints per pose.
    pub joints: usize,
    /// Frames in the blob.
    pub frames: usize,
    /// How close floats must be.
    pub tolerance: Tolerance,
    /// The queries with their answers.
    pub queries: Vec<Query>,
}

/// Float tolerances (integers are exact).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Tolerance {
    /// Pose-search distances, metres, absolute.
    pub distance: f32,
    /// Path costs, relative to `max(1, |cost|)`.
    pub cost: f32,
    /// Restored joint positions, metres, absolute.
    pub position: f32,
    /// Restored rotations, per quaternion component, absolute (translations use
    /// `position`). Absent in files written before rotation answers: [`TOLERANCE`]'s.
    #[serde(default = "rotation_tolerance")]
    pub rotation: f32,
}

fn rotation_tolerance() -> f32 {
    TOLERANCE.rotation
}

/// Pose-search mode as stored.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Mode {
    /// Every frame.
    Exact,
    /// Centres, ITQ codes, re-rank.
    Hashed {
        /// Clusters probed.
        probes: u8,
        /// Candidates re-ranked.
        rerank: u16,
    },
}

impl From<Mode> for SearchMode {
    fn from(m: Mode) -> Self {
        match m {
            Mode::Exact => SearchMode::Exact,
            Mode::Hashed { probes, rerank } => SearchMode::Hashed { probes, rerank },
        }
    }
}

/// [`CompletionOptions`], field for field.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[allow(missing_docs)]
pub struct CompletionOpts {
    pub max_jumps: u8,
    pub beam: u16,
    pub start_candidates: u16,
    pub end_candidates: u16,
    pub candidate_pool: u16,
    pub search: Mode,
    pub speed_tolerance: f32,
    pub min_segment: u16,
    pub max_overlap: f32,
    pub duration_weight: f32,
    pub finished: u32,
    pub slide_weight: f32,
    /// Absent: 0 (where a path ends does not count).
    #[serde(default)]
    pub placement_weight: f32,
}

impl From<CompletionOpts> for CompletionOptions {
    fn from(o: CompletionOpts) -> Self {
        CompletionOptions {
            max_jumps: o.max_jumps,
            beam: o.beam,
            start_candidates: o.start_candidates,
            end_candidates: o.end_candidates,
            candidate_pool: o.candidate_pool,
            search: o.search.into(),
            speed_tolerance: o.speed_tolerance,
            min_segment: o.min_segment,
            max_overlap: o.max_overlap,
            duration_weight: o.duration_weight,
            finished: o.finished,
            slide_weight: o.slide_weight,
            placement_weight: o.placement_weight,
        }
    }
}

/// [`PredictionOptions`], field for field.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[allow(missing_docs)]
pub struct PredictionOpts {
    pub max_jumps: u8,
    pub beam: u16,
    pub start_candidates: u16,
    pub start_pool: u16,
    pub search: Mode,
    pub alpha: f32,
    pub min_segment: u16,
    pub max_overlap: f32,
    pub finished: u32,
    pub spread_pool: u16,
}

impl From<PredictionOpts> for PredictionOptions {
    fn from(o: PredictionOpts) -> Self {
        PredictionOptions {
            max_jumps: o.max_jumps,
            beam: o.beam,
            start_candidates: o.start_candidates,
            start_pool: o.start_pool,
            search: o.search.into(),
            alpha: o.alpha,
            min_segment: o.min_segment,
            max_overlap: o.max_overlap,
            finished: o.finished,
            spread_pool: o.spread_pool,
        }
    }
}

/// [`RestoreOptions`], field for field.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[allow(missing_docs)]
pub struct RestoreOpts {
    pub blend: u16,
    pub smooth_sigma: f32,
    pub smooth_radius: u16,
    /// `auto` (absent), `network` or `blend`.
    #[serde(default)]
    pub transition: TransitionOpt,
    pub foot_lock: bool,
    pub contact_height: f32,
    pub contact_speed: f32,
    pub lock_blend: u16,
    pub lock_radius: f32,
    pub knee_rate: f32,
    /// Meet the end pose where it stands (absent: false).
    #[serde(default)]
    pub place_end: bool,
    /// Lock the feet of the rotation restore too (absent: false; the position restore
    /// does not read it).
    #[serde(default)]
    pub foot_lock_rotations: bool,
}

/// [`Transition`], by name.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum TransitionOpt {
    #[default]
    Auto,
    Network,
    Blend,
}

impl TransitionOpt {
    /// The C ABI's number for it (`MographRestoreOptions::transition`).
    pub fn code(self) -> u32 {
        match self {
            TransitionOpt::Auto => 0,
            TransitionOpt::Network => 1,
            TransitionOpt::Blend => 2,
        }
    }
}

impl From<TransitionOpt> for Transition {
    fn from(t: TransitionOpt) -> Self {
        match t {
            TransitionOpt::Auto => Transition::Auto,
            TransitionOpt::Network => Transition::Network,
            TransitionOpt::Blend => Transition::Blend,
        }
    }
}

impl From<RestoreOpts> for RestoreOptions {
    fn from(o: RestoreOpts) -> Self {
        RestoreOptions {
            blend: o.blend,
            smooth_sigma: o.smooth_sigma,
            smooth_radius: o.smooth_radius,
            transition: o.transition.into(),
            foot_lock: o.foot_lock,
            contact_height: o.contact_height,
            contact_speed: o.contact_speed,
            lock_blend: o.lock_blend,
            lock_radius: o.lock_radius,
            foot_lock_rotations: o.foot_lock_rotations,
            knee_rate: o.knee_rate,
            place_end: o.place_end,
        }
    }
}

/// A pose: `joints` points `[x, y, z]`, metres, Y up.
pub type Pose = Vec<[f32; 3]>;

/// One query with its inputs and the native answer.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Query {
    /// Pose search.
    PoseSearch {
        /// Name for messages.
        name: String,
        /// Database frame the pose came from (before any perturbation).
        source_frame: u32,
        /// The query pose.
        pose: Pose,
        /// Search mode.
        mode: Mode,
        /// Matches asked for.
        results: usize,
        /// `PoseSearchJob::arena_bytes`.
        arena_bytes: usize,
        /// The answer.
        answer: SearchAnswer,
    },
    /// Completion, then restore of the best path.
    Completion {
        /// Name for messages.
        name: String,
        /// When the poses are exactly database frames: those frames (the browser page
        /// replays such a query from its frame sliders).
        start_frame: Option<u32>,
        /// See `start_frame`.
        end_frame: Option<u32>,
        /// Start pose.
        start: Pose,
        /// End pose.
        end: Pose,
        /// Requested length in frames.
        frames: u32,
        /// Paths asked for (K).
        k: usize,
        /// Options.
        options: CompletionOpts,
        /// Restore options.
        restore: RestoreOpts,
        /// `CompletionJob::arena_bytes`.
        arena_bytes: usize,
        /// The answer.
        answer: PlansAnswer,
    },
    /// Prediction, then restore of the best future.
    Prediction {
        /// Name for messages.
        name: String,
        /// Database frame of the last observed pose (before perturbation).
        source_frame: u32,
        /// Observed frames, oldest first, frame-major (`observed * joints` points).
        history: Pose,
        /// Frames of history.
        observed: usize,
        /// Future frames wanted.
        horizon: u32,
        /// Futures asked for (K).
        k: usize,
        /// Options.
        options: PredictionOpts,
        /// Restore options.
        restore: RestoreOpts,
        /// `PredictionJob::arena_bytes`.
        arena_bytes: usize,
        /// The answer.
        answer: PlansAnswer,
    },
}

impl Query {
    /// The query's name.
    pub fn name(&self) -> &str {
        match self {
            Query::PoseSearch { name, .. }
            | Query::Completion { name, .. }
            | Query::Prediction { name, .. } => name,
        }
    }
}

/// Pose-search answer.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SearchAnswer {
    /// Matches, best first.
    pub matches: Vec<Match>,
}

/// One pose-search match.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Match {
    /// Global frame (exact).
    pub frame: u32,
    /// Aligned RMS distance, metres (tolerance `distance`).
    pub distance: f32,
}

/// Answer of a completion or prediction.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PlansAnswer {
    /// Paths found, best first.
    pub paths: Vec<PathAnswer>,
    /// The best path restored to frames (absent when none was found).
    pub restored: Option<Restored>,
    /// The same path as the source skeleton's rotations (absent when none was found, and
    /// in files written before rotation answers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotated: Option<Rotated>,
}

/// One path.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PathAnswer {
    /// `[first, last]` global frames of each segment, inclusive (exact).
    pub segments: Vec<[u32; 2]>,
    /// Jumps (segments - 1).
    pub jumps: u32,
    /// Database frames before retiming.
    pub natural_frames: u32,
    /// Total cost (tolerance `cost`).
    pub cost: f32,
}

/// The best path turned into frames.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Restored {
    /// Frames written (completion: `frames`; prediction: `horizon + 1`).
    pub frames: u32,
    /// `RestoreJob::arena_bytes` for this path.
    pub arena_bytes: usize,
    /// Some of the frames (first, quarters, last), positions within `position`.
    pub samples: Vec<Sample>,
}

/// One restored frame.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Sample {
    /// Output frame index.
    pub frame: u32,
    /// Its pose.
    pub pose: Pose,
}

/// The best path turned into source-skeleton rotations (`RotationRestoreJob`, with the
/// query's `restore` options, `foot_lock_rotations` among them, no start or end
/// rotations, into as many frames as [`Restored`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Rotated {
    /// Frames written.
    pub frames: u32,
    /// `RotationRestoreJob::arena_bytes` for this path.
    pub arena_bytes: usize,
    /// Source joints per frame.
    pub joints: usize,
    /// Translations per frame (the root's, then each animated joint's).
    pub slots: usize,
    /// The frames of [`sample_frames`]: rotations within `rotation`, translations within
    /// `position`.
    pub samples: Vec<RotationSample>,
}

/// One frame of a rotation restore.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RotationSample {
    /// Output frame index.
    pub frame: u32,
    /// Local rotations `[w, x, y, z]`, one per source joint (the root's in the world).
    pub rotations: Vec<[f32; 4]>,
    /// The root's translation, then each animated joint's local one, metres.
    pub translations: Vec<[f32; 3]>,
}

/// Output frames sampled into [`Restored::samples`] for an `n`-frame result.
pub fn sample_frames(n: u32) -> Vec<u32> {
    let last = n.saturating_sub(1);
    let mut v = vec![0, last / 4, last / 2, 3 * last / 4, last];
    v.dedup();
    v
}

/// Tolerances the golden file states. The runtime's float work is IEEE single precision
/// with a fixed operation order and software `libm`, so wasm32 and x86_64 agree bit for
/// bit in practice; the tolerances leave room for targets that differ.
pub const TOLERANCE: Tolerance = Tolerance {
    distance: 1e-5,
    cost: 1e-5,
    position: 1e-4,
    rotation: 1e-5,
};

fn pose_of(blob: &Blob, f: u32) -> Pose {
    let mut p = vec![[0.0f32; 3]; blob.joints()];
    blob.pose(f as usize, &mut p).expect("frame in range");
    p
}

/// A floor transform plus a small deterministic jitter per coordinate (`noise` metres).
fn perturb(pose: &[[f32; 3]], yaw: f32, shift: [f32; 2], noise: f32, seed: u32) -> Pose {
    let (s, c) = yaw.sin_cos();
    pose.iter()
        .enumerate()
        .map(|(j, p)| {
            let mut q = [
                c * p[0] + s * p[2] + shift[0],
                p[1],
                -s * p[0] + c * p[2] + shift[1],
            ];
            for (k, v) in q.iter_mut().enumerate() {
                // xorshift-style integer hash -> [-1, 1)
                let mut h = seed ^ ((j as u32) << 8 | k as u32).wrapping_mul(0x9e37_79b9);
                h ^= h << 13;
                h ^= h >> 17;
                h ^= h << 5;
                let u = (h % 20001) as f32 / 10000.0 - 1.0;
                *v += noise * u;
            }
            q
        })
        .collect()
}

/// Options used by the golden completions: small enough for the firmware's RAM budget.
pub const COMPLETION_OPTS: CompletionOpts = CompletionOpts {
    max_jumps: 4,
    beam: 200,
    start_candidates: 8,
    end_candidates: 8,
    candidate_pool: 64,
    search: Mode::Hashed {
        probes: 3,
        rerank: 256,
    },
    speed_tolerance: 0.2,
    min_segment: 10,
    max_overlap: 0.5,
    duration_weight: 1.0,
    finished: 1024,
    slide_weight: 0.0,
    placement_weight: 0.0,
};

/// Options used by the golden prediction.
pub const PREDICTION_OPTS: PredictionOpts = PredictionOpts {
    max_jumps: 3,
    beam: 200,
    start_candidates: 16,
    start_pool: 128,
    search: Mode::Hashed {
        probes: 4,
        rerank: 256,
    },
    alpha: 0.7,
    min_segment: 10,
    max_overlap: 0.5,
    finished: 256,
    spread_pool: 8,
};

/// The restore options of every golden query (the runtime's defaults).
pub const RESTORE_OPTS: RestoreOpts = RestoreOpts {
    blend: 10,
    smooth_sigma: 2.0,
    smooth_radius: 5,
    transition: TransitionOpt::Auto,
    foot_lock: true,
    contact_height: 0.025,
    contact_speed: 0.5,
    lock_blend: 10,
    lock_radius: 0.2,
    knee_rate: 2.0,
    place_end: false,
    foot_lock_rotations: false,
};

/// Global frame `offset` frames into sequence `seq` (clamped to the take).
fn frame_in(blob: &Blob, seq: usize, offset: u32) -> u32 {
    let s = blob.sequence(seq).expect("sequence");
    s.first_frame + offset.min(s.frames - 1)
}

/// The golden queries' inputs, answered by the native runtime.
pub fn generate(bytes: &[u8], blob_name: &str) -> Golden {
    let blob = Blob::open(bytes).expect("golden blob opens");
    let j = blob.joints();
    let mut queries = Vec::new();

    // Pose search on a turned, shifted and jittered database pose.
    let src = frame_in(&blob, 2, 150);
    let pose = perturb(&pose_of(&blob, src), 0.9, [1.5, -2.0], 0.01, 7);
    for (name, mode) in [
        ("search_exact", Mode::Exact),
        (
            "search_hashed",
            Mode::Hashed {
                probes: 3,
                rerank: 256,
            },
        ),
    ] {
        let q = Query::PoseSearch {
            name: name.into(),
            source_frame: src,
            pose: pose.clone(),
            mode,
            results: 8,
            arena_bytes: PoseSearchJob::arena_bytes(mode.into()),
            answer: SearchAnswer { matches: vec![] },
        };
        queries.push(q);
    }

    // Completion between two database frames of different takes (replayable by the page).
    let (a, b) = (frame_in(&blob, 0, 40), frame_in(&blob, 3, 120));
    queries.push(Query::Completion {
        name: "complete_frames".into(),
        start_frame: Some(a),
        end_frame: Some(b),
        start: pose_of(&blob, a),
        end: pose_of(&blob, b),
        frames: 91,
        k: 3,
        options: COMPLETION_OPTS,
        // Its rotations are restored with the feet locked, the other completion's and the
        // predictions' without.
        restore: RestoreOpts {
            foot_lock_rotations: true,
            ..RESTORE_OPTS
        },
        arena_bytes: CompletionJob::arena_bytes(&blob, &COMPLETION_OPTS.into()),
        answer: PlansAnswer {
            paths: vec![],
            restored: None,
            rotated: None,
        },
    });
    // Completion between perturbed poses, exact candidate search, with the foot-slide
    // term in the cost.
    let (a, b) = (frame_in(&blob, 1, 60), frame_in(&blob, 4, 200));
    let exact = CompletionOpts {
        search: Mode::Exact,
        slide_weight: 0.5,
        ..COMPLETION_OPTS
    };
    queries.push(Query::Completion {
        name: "complete_perturbed_exact".into(),
        start_frame: None,
        end_frame: None,
        start: perturb(&pose_of(&blob, a), -0.4, [0.3, 0.8], 0.02, 11),
        end: perturb(&pose_of(&blob, b), 2.1, [-1.0, 4.0], 0.02, 13),
        frames: 121,
        k: 3,
        options: exact,
        restore: RESTORE_OPTS,
        arena_bytes: CompletionJob::arena_bytes(&blob, &exact.into()),
        answer: PlansAnswer {
            paths: vec![],
            restored: None,
            rotated: None,
        },
    });

    // Completion that must end where the end pose stands: the search's placement cost
    // and the restore's bend (the end pose moved and turned away from its take).
    let (a, b) = (frame_in(&blob, 0, 40), frame_in(&blob, 3, 150));
    let placed = CompletionOpts {
        placement_weight: 1.0,
        ..COMPLETION_OPTS
    };
    queries.push(Query::Completion {
        name: "complete_placed_end".into(),
        start_frame: None,
        end_frame: None,
        start: perturb(&pose_of(&blob, a), 0.3, [0.5, -0.2], 0.0, 0),
        end: perturb(&pose_of(&blob, b), -1.2, [1.5, 2.0], 0.0, 0),
        frames: 121,
        k: 3,
        options: placed,
        restore: RestoreOpts {
            place_end: true,
            foot_lock_rotations: true,
            ..RESTORE_OPTS
        },
        arena_bytes: CompletionJob::arena_bytes(&blob, &placed.into()),
        answer: PlansAnswer {
            paths: vec![],
            restored: None,
            rotated: None,
        },
    });

    // A prediction of 2 s (K = 3) after the observed frames `history` ending at `last`.
    let observed = 10usize;
    let prediction = |name: &str, last: u32, history: Pose| Query::Prediction {
        name: name.into(),
        source_frame: last,
        history,
        observed,
        horizon: 60,
        k: 3,
        options: PREDICTION_OPTS,
        restore: RESTORE_OPTS,
        arena_bytes: PredictionJob::arena_bytes(&PREDICTION_OPTS.into()),
        answer: PlansAnswer {
            paths: vec![],
            restored: None,
            rotated: None,
        },
    };
    // Ten observed frames of a take, turned and shifted as a whole.
    let last = frame_in(&blob, 2, 90);
    let history = (last + 1 - observed as u32..=last)
        .flat_map(|f| perturb(&pose_of(&blob, f), 1.3, [2.0, 1.0], 0.0, 0))
        .collect();
    queries.push(prediction("predict", last, history));
    // Ten database frames as they are: what the demo page runs (its start slider on
    // `source_frame`, 2 s; web/test/browser-test.mjs compares its answer).
    let last = frame_in(&blob, 1, 60);
    let history = (last + 1 - observed as u32..=last)
        .flat_map(|f| pose_of(&blob, f))
        .collect();
    queries.push(prediction("predict_frames", last, history));

    for q in &mut queries {
        answer(&blob, q);
    }
    Golden {
        format: FORMAT,
        about: "mograph golden queries: inputs and native answers; integers exact, floats \
                within `tolerance`; see tests/golden/README.md"
            .into(),
        blob: blob_name.into(),
        build: "mograph build data/cmu --fps 30 --transition-net data/nets/cmu-30fps.mgtn --out tests/golden/cmu30.mgb".into(),
        blob_bytes: bytes.len(),
        blob_crc32: crc32fast::hash(bytes),
        joints: j,
        frames: blob.frames(),
        tolerance: TOLERANCE,
        queries,
    }
}

/// Converts runtime plans to answers.
pub fn paths_answer(plans: &[PathPlan]) -> Vec<PathAnswer> {
    plans
        .iter()
        .map(|p| PathAnswer {
            segments: p.segments().iter().map(|s| [s.first, s.last]).collect(),
            jumps: p.jumps(),
            natural_frames: p.frames(),
            cost: p.cost,
        })
        .collect()
}

/// Restores `plan` natively and samples it.
pub fn restore_samples(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: u32,
    opts: RestoreOpts,
) -> Restored {
    let j = blob.joints();
    let arena_bytes = RestoreJob::arena_bytes(blob, plan.frames() as usize, frames as usize);
    let mut buf = vec![0u8; arena_bytes];
    let mut out = vec![[0.0f32; 3]; frames as usize * j];
    RestoreJob {
        blob,
        plan,
        start,
        end,
        options: opts.into(),
        out: &mut out,
    }
    .run(&mut Arena::new(&mut buf))
    .expect("restore");
    Restored {
        frames,
        arena_bytes,
        samples: sample_frames(frames)
            .into_iter()
            .map(|f| Sample {
                frame: f,
                pose: out[f as usize * j..(f as usize + 1) * j].to_vec(),
            })
            .collect(),
    }
}

/// Restores `plan` natively as the source skeleton's rotations and samples it; `None` for
/// a blob without rotations.
pub fn rotation_samples(
    blob: &Blob,
    plan: &PathPlan,
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: u32,
    opts: RestoreOpts,
) -> Option<Rotated> {
    let rot = blob.rotations()?;
    let (joints, slots) = (rot.joints(), rot.translation_slots());
    let arena_bytes =
        RotationRestoreJob::arena_bytes(blob, plan.frames() as usize, frames as usize);
    let mut buf = vec![0u8; arena_bytes];
    let mut q = vec![[0.0f32; 4]; frames as usize * joints];
    let mut t = vec![[0.0f32; 3]; frames as usize * slots];
    RotationRestoreJob {
        blob,
        plan,
        start,
        end,
        start_rotations: None,
        end_rotations: None,
        options: opts.into(),
        out_rotations: &mut q,
        out_translations: &mut t,
    }
    .run(&mut Arena::new(&mut buf))
    .expect("rotation restore");
    let samples = sample_frames(frames)
        .into_iter()
        .map(|f| {
            let f_ = f as usize;
            RotationSample {
                frame: f,
                rotations: q[f_ * joints..(f_ + 1) * joints].to_vec(),
                translations: t[f_ * slots..(f_ + 1) * slots].to_vec(),
            }
        })
        .collect();
    Some(Rotated {
        frames,
        arena_bytes,
        joints,
        slots,
        samples,
    })
}

/// Fills in `q`'s answer (and arena sizes) with the native runtime.
pub fn answer(blob: &Blob, q: &mut Query) {
    match q {
        Query::PoseSearch {
            pose,
            mode,
            results,
            arena_bytes,
            answer,
            ..
        } => {
            let m: SearchMode = (*mode).into();
            *arena_bytes = PoseSearchJob::arena_bytes(m);
            let mut buf = vec![0u8; *arena_bytes];
            let mut out = vec![PoseMatch::default(); *results];
            let n = PoseSearchJob {
                blob,
                pose,
                mode: m,
                out: &mut out,
            }
            .run(&mut Arena::new(&mut buf))
            .expect("pose search");
            answer.matches = out[..n]
                .iter()
                .map(|m| Match {
                    frame: m.frame,
                    distance: m.distance,
                })
                .collect();
        }
        Query::Completion {
            start,
            end,
            frames,
            k,
            options,
            restore,
            arena_bytes,
            answer,
            ..
        } => {
            let o: CompletionOptions = (*options).into();
            *arena_bytes = CompletionJob::arena_bytes(blob, &o);
            let mut buf = vec![0u8; *arena_bytes];
            let mut plans = vec![PathPlan::default(); *k];
            let n = CompletionJob {
                blob,
                start,
                end,
                frames: *frames,
                options: o,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut buf))
            .expect("completion");
            answer.paths = paths_answer(&plans[..n]);
            answer.restored = plans[..n]
                .first()
                .map(|p| restore_samples(blob, p, start, Some(end), *frames, *restore));
            answer.rotated = plans[..n]
                .first()
                .and_then(|p| rotation_samples(blob, p, start, Some(end), *frames, *restore));
        }
        Query::Prediction {
            history,
            horizon,
            k,
            options,
            restore,
            arena_bytes,
            answer,
            ..
        } => {
            let o: PredictionOptions = (*options).into();
            *arena_bytes = PredictionJob::arena_bytes(&o);
            let mut buf = vec![0u8; *arena_bytes];
            let mut plans = vec![PathPlan::default(); *k];
            let n = PredictionJob {
                blob,
                history,
                horizon: *horizon,
                options: o,
                out: &mut plans,
            }
            .run(&mut Arena::new(&mut buf))
            .expect("prediction");
            answer.paths = paths_answer(&plans[..n]);
            let j = blob.joints();
            let last = &history[history.len() - j..];
            answer.restored = plans[..n]
                .first()
                .map(|p| restore_samples(blob, p, last, None, *horizon + 1, *restore));
            answer.rotated = plans[..n]
                .first()
                .and_then(|p| rotation_samples(blob, p, last, None, *horizon + 1, *restore));
        }
    }
}

/// Differences between an expected and an observed golden file (empty when they agree):
/// inputs and integers exactly, floats within `expected.tolerance`.
pub fn diff(expected: &Golden, got: &Golden) -> Vec<String> {
    let mut d = Vec::new();
    let t = expected.tolerance;
    macro_rules! same {
        ($what:expr, $a:expr, $b:expr) => {
            if $a != $b {
                d.push(format!("{}: expected {:?}, got {:?}", $what, $a, $b));
            }
        };
    }
    same!("format", expected.format, got.format);
    same!("blob", expected.blob, got.blob);
    same!("blob_bytes", expected.blob_bytes, got.blob_bytes);
    same!("blob_crc32", expected.blob_crc32, got.blob_crc32);
    same!("joints", expected.joints, got.joints);
    same!("frames", expected.frames, got.frames);
    same!("tolerance", expected.tolerance, got.tolerance);
    same!("query count", expected.queries.len(), got.queries.len());
    for (e, g) in expected.queries.iter().zip(&got.queries) {
        let n = e.name();
        match (e, g) {
            (
                Query::PoseSearch {
                    answer: ea,
                    pose: ep,
                    ..
                },
                Query::PoseSearch {
                    answer: ga,
                    pose: gp,
                    ..
                },
            ) => {
                same!(format!("{n}: pose"), bits(ep), bits(gp));
                let mut e2 = e.clone();
                let mut g2 = g.clone();
                strip(&mut e2);
                strip(&mut g2);
                same!(format!("{n}: inputs"), e2, g2);
                d.extend(diff_search(n, ea, ga, t));
            }
            (Query::Completion { answer: ea, .. }, Query::Completion { answer: ga, .. })
            | (Query::Prediction { answer: ea, .. }, Query::Prediction { answer: ga, .. }) => {
                let mut e2 = e.clone();
                let mut g2 = g.clone();
                strip(&mut e2);
                strip(&mut g2);
                same!(format!("{n}: inputs"), e2, g2);
                d.extend(diff_plans(n, ea, ga, t));
            }
            _ => d.push(format!("{n}: kind differs")),
        }
    }
    d
}

fn bits(p: &[[f32; 3]]) -> Vec<u32> {
    p.iter().flatten().map(|v| v.to_bits()).collect()
}

/// Removes the answer, keeping the inputs (compared exactly, via `PartialEq` on floats,
/// which is bit equality for the finite values the queries hold).
fn strip(q: &mut Query) {
    match q {
        Query::PoseSearch { answer, .. } => answer.matches.clear(),
        Query::Completion { answer, .. } | Query::Prediction { answer, .. } => {
            answer.paths.clear();
            answer.restored = None;
            answer.rotated = None;
        }
    }
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

/// Compares pose-search answers.
pub fn diff_search(name: &str, e: &SearchAnswer, g: &SearchAnswer, t: Tolerance) -> Vec<String> {
    let mut d = Vec::new();
    if e.matches.len() != g.matches.len() {
        d.push(format!(
            "{name}: {} matches expected, {} got",
            e.matches.len(),
            g.matches.len()
        ));
    }
    for (i, (a, b)) in e.matches.iter().zip(&g.matches).enumerate() {
        if a.frame != b.frame {
            d.push(format!(
                "{name}: match {i}: frame {} expected, {} got",
                a.frame, b.frame
            ));
        }
        if !close(a.distance, b.distance, t.distance) {
            d.push(format!(
                "{name}: match {i}: distance {} expected, {} got",
                a.distance, b.distance
            ));
        }
    }
    d
}

/// Compares completion or prediction answers.
pub fn diff_plans(name: &str, e: &PlansAnswer, g: &PlansAnswer, t: Tolerance) -> Vec<String> {
    let mut d = Vec::new();
    if e.paths.len() != g.paths.len() {
        d.push(format!(
            "{name}: {} paths expected, {} got",
            e.paths.len(),
            g.paths.len()
        ));
    }
    for (i, (a, b)) in e.paths.iter().zip(&g.paths).enumerate() {
        if (&a.segments, a.jumps, a.natural_frames) != (&b.segments, b.jumps, b.natural_frames) {
            d.push(format!(
                "{name}: path {i}: segments {:?} expected, {:?} got",
                a.segments, b.segments
            ));
        }
        if !close(a.cost, b.cost, t.cost * a.cost.abs().max(1.0)) {
            d.push(format!(
                "{name}: path {i}: cost {} expected, {} got",
                a.cost, b.cost
            ));
        }
    }
    match (&e.restored, &g.restored) {
        (Some(a), Some(b)) => d.extend(diff_restored(name, a, b, t)),
        (None, None) => {}
        _ => d.push(format!("{name}: restored result present on one side only")),
    }
    match (&e.rotated, &g.rotated) {
        (Some(a), Some(b)) => d.extend(diff_rotated(name, a, b, t)),
        (None, None) => {}
        _ => d.push(format!("{name}: rotation result present on one side only")),
    }
    d
}

/// Compares rotation samples: rotations within `rotation`, translations within `position`.
pub fn diff_rotated(name: &str, a: &Rotated, b: &Rotated, t: Tolerance) -> Vec<String> {
    let mut d = Vec::new();
    let shape = |r: &Rotated| (r.frames, r.arena_bytes, r.joints, r.slots, r.samples.len());
    if shape(a) != shape(b) {
        d.push(format!(
            "{name}: rotated frames/arena/joints/slots/samples {:?} expected, {:?} got",
            shape(a),
            shape(b)
        ));
    }
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        let worst_q = max_abs_diff_n(&sa.rotations, &sb.rotations);
        let worst_t = max_abs_diff(&sa.translations, &sb.translations);
        if sa.frame != sb.frame || worst_q > t.rotation || worst_t > t.position {
            d.push(format!(
                "{name}: rotated frame {}: rotations off by {worst_q}, translations by {worst_t} m",
                sa.frame
            ));
        }
    }
    d
}

/// Compares restored samples.
pub fn diff_restored(name: &str, a: &Restored, b: &Restored, t: Tolerance) -> Vec<String> {
    let mut d = Vec::new();
    if (a.frames, a.arena_bytes, a.samples.len()) != (b.frames, b.arena_bytes, b.samples.len()) {
        d.push(format!(
            "{name}: restored frames/arena/samples ({}, {}, {}) expected, ({}, {}, {}) got",
            a.frames,
            a.arena_bytes,
            a.samples.len(),
            b.frames,
            b.arena_bytes,
            b.samples.len()
        ));
    }
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        let worst = max_abs_diff(&sa.pose, &sb.pose);
        if sa.frame != sb.frame || sa.pose.len() != sb.pose.len() || worst > t.position {
            d.push(format!(
                "{name}: restored frame {}: off by {worst} m",
                sa.frame
            ));
        }
    }
    d
}

/// Largest coordinate difference between two poses (infinite when lengths differ).
pub fn max_abs_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    max_abs_diff_n(a, b)
}

/// Largest component difference between two lists of `N`-vectors (infinite when lengths
/// differ).
pub fn max_abs_diff_n<const N: usize>(a: &[[f32; N]], b: &[[f32; N]]) -> f32 {
    if a.len() != b.len() {
        return f32::INFINITY;
    }
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
