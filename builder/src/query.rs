//! Host-side helpers around the runtime's query jobs: poses from files, arenas sized from
//! the options, and results restored to frames. The CLI, the demo and the evaluations use
//! these; a game engine would call the runtime jobs directly.

use crate::ingest::{self, canonical, JointMap, LoadOptions};
use anyhow::{anyhow, bail, Context};
use mograph_runtime::blob::SequenceRef;
use mograph_runtime::restore::{RestoreJob, RestoreOptions};
use mograph_runtime::rotations::RotationRestoreJob;
use mograph_runtime::search::{
    CompletionJob, CompletionOptions, PathPlan, PredictionJob, PredictionOptions,
};
use mograph_runtime::{Arena, Blob};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `FILE@FRAME`: a motion file and a 0-based frame in it (at the graph's frame rate). Where
/// no file of that name exists, `FILE` may name one of the graph's own takes, as `search`
/// prints them and the results' `segments` name them: the pose is then the database
/// frame itself, so a graph can be queried without its mocap.
#[derive(Clone, Debug)]
pub struct FrameRef {
    /// The file.
    pub path: PathBuf,
    /// The frame.
    pub frame: usize,
}

impl std::str::FromStr for FrameRef {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (p, f) = s
            .rsplit_once('@')
            .ok_or_else(|| format!("expected FILE@FRAME, got '{s}'"))?;
        let frame = f
            .parse()
            .map_err(|_| format!("'{f}' in '{s}' is not a frame number"))?;
        Ok(FrameRef {
            path: PathBuf::from(p),
            frame,
        })
    }
}

/// Loads a motion file as canonical positions at the blob's rate (frame-major, 17 joints),
/// moved onto the floor the blob's takes were put on ([`ingest::floor`]), or at its recorded
/// height when the blob kept its takes' heights (`mograph build --keep-heights`).
///
/// `joint_map` maps a rig no built-in table knows (the map the graph was built with).
pub fn load_canonical(
    path: &Path,
    blob: &Blob,
    joint_map: Option<&Arc<JointMap>>,
) -> anyhow::Result<Vec<[f32; 3]>> {
    let fps = blob.fps();
    if !path.exists() {
        bail!("{}: no such file", path.display());
    }
    let mut m = ingest::load_file(
        path,
        &LoadOptions {
            fps: Some(fps),
            joint_map: joint_map.cloned(),
            ..Default::default()
        },
    )?;
    // On the blob's floor, so a database frame read back from its file is the pose the
    // blob holds.
    Ok(match blob.floor_height() {
        Some(y) => ingest::floor::to_canonical_at(&mut m, y)?.positions,
        None => ingest::canonical::to_canonical(&m)?.positions,
    })
}

/// The map of `--joint-map FILE`, read and checked, when given.
pub fn read_joint_map(path: Option<&Path>) -> anyhow::Result<Option<Arc<JointMap>>> {
    path.map(|p| JointMap::read(p).map(Arc::new)).transpose()
}

/// `count` frames ending at `r.frame` (clamped at the start of the file), as
/// [`load_canonical`] reads them for `blob`, or from the graph's take of that name.
pub fn load_frames(
    r: &FrameRef,
    blob: &Blob,
    count: usize,
    joint_map: Option<&Arc<JointMap>>,
) -> anyhow::Result<Vec<[f32; 3]>> {
    let fps = blob.fps();
    // A file is read onto the canonical skeleton; a take is the blob's own poses.
    let (pos, what, j) = match graph_take(blob, r)? {
        Some(take) => (take_frames(blob, &take)?, "the graph's take", blob.joints()),
        None => (
            load_canonical(&r.path, blob, joint_map)?,
            "the file",
            canonical::JOINTS.len(),
        ),
    };
    let frames = pos.len() / j;
    if r.frame >= frames {
        bail!(
            "{}: frame {} asked, {what} has {frames} frames at {fps} fps",
            r.path.display(),
            r.frame
        );
    }
    let first = (r.frame + 1).saturating_sub(count.max(1));
    Ok(pos[first * j..(r.frame + 1) * j].to_vec())
}

/// The graph's take named `r.path`, when no file of that name exists; an error when there
/// is neither. Take names are the source files' paths as given to `build`, so a take may
/// also be named by its file name or by its stem (`walk_01` for `.../walk_01.bvh.gz`)
/// when only one take has it.
fn graph_take(blob: &Blob, r: &FrameRef) -> anyhow::Result<Option<SequenceRef>> {
    if r.path.exists() {
        return Ok(None);
    }
    let name = r.path.to_string_lossy();
    let names: Vec<&str> = (0..blob.sequence_count())
        .map(|s| blob.sequence_name(s).unwrap_or(""))
        .collect();
    let exact: Vec<usize> = (0..names.len()).filter(|&s| names[s] == name).collect();
    let by_file = |key: fn(&str) -> &str| -> Vec<usize> {
        (0..names.len())
            .filter(|&s| key(names[s]) == key(&name))
            .collect()
    };
    let mut found = exact;
    if found.is_empty() {
        found = by_file(file_name);
    }
    if found.is_empty() {
        found = by_file(take_stem);
    }
    match found.as_slice() {
        [s] => Ok(blob.sequence(*s)),
        [] => bail!(
            "{name}: no such file, and the graph has no take of that name (its {} takes are \
             named like '{}', or by file name or stem alone, '{}'; `mograph inspect --takes` \
             lists them)",
            blob.sequence_count(),
            names.first().copied().unwrap_or(""),
            names.first().map(|n| take_stem(n)).unwrap_or("")
        ),
        many => bail!(
            "{name}: no such file, and {} of the graph's takes have that name: {}{}; give more \
             of the path",
            many.len(),
            many.iter()
                .take(4)
                .map(|&s| format!("'{}'", names[s]))
                .collect::<Vec<_>>()
                .join(", "),
            if many.len() > 4 { ", ..." } else { "" }
        ),
    }
}

/// The last component of a take name (or a path).
fn file_name(name: &str) -> &str {
    name.rsplit(['/', '\\']).next().unwrap_or(name)
}

/// A take name's file name without the extensions the ingestion reads (`.gz`, then
/// `.bvh`, `.txt`, `.json` or `.csv`).
fn take_stem(name: &str) -> &str {
    let mut s = file_name(name);
    s = s.strip_suffix(".gz").unwrap_or(s);
    for ext in [".bvh", ".txt", ".json", ".csv"] {
        if let Some(t) = s.strip_suffix(ext) {
            return t;
        }
    }
    s
}

/// Every frame of one of the graph's takes, frame-major.
fn take_frames(blob: &Blob, take: &SequenceRef) -> anyhow::Result<Vec<[f32; 3]>> {
    let j = blob.joints();
    let mut out = vec![[0.0; 3]; take.frames as usize * j];
    for (k, pose) in out.chunks_exact_mut(j).enumerate() {
        blob.pose(take.first_frame as usize + k, pose)
            .ok_or_else(|| {
                anyhow!(
                    "the graph's frame {} cannot be read",
                    take.first_frame as usize + k
                )
            })?;
    }
    Ok(out)
}

/// One restored result.
#[derive(Clone, Debug)]
pub struct Motion {
    /// The path.
    pub plan: PathPlan,
    /// `frames * joints` positions.
    pub frames: Vec<[f32; 3]>,
    /// `frames * source joints` local rotations `[w, x, y, z]`, when the blob has them.
    pub rotations: Option<Vec<[f32; 4]>>,
    /// Per frame, the root translation then each animated joint's local translation
    /// (metres; `RotationsView::translation_slots` per frame), with `rotations`.
    pub translations: Option<Vec<[f32; 3]>>,
}

impl Motion {
    /// One line for the terminal: "cost 0.363, 1 jump, 119 database frames retimed to 121".
    pub fn summary(&self, frames_out: u32) -> String {
        format!(
            "cost {:.3}, {}, {} database frames retimed to {frames_out}",
            self.plan.cost,
            jumps_text(self.plan.jumps()),
            self.plan.frames()
        )
    }
}

/// The search's placement weight the CLI uses with `--place-end` unless told otherwise
/// (cost per metre a path would land from the end pose; README, *Ending where the end pose
/// stands*).
pub const PLACEMENT_WEIGHT: f32 = 2.0;

/// The placement weight for `--place-end` and an optional `--placement-weight`.
pub fn placement_weight(place_end: bool, given: Option<f32>) -> f32 {
    given.unwrap_or(if place_end { PLACEMENT_WEIGHT } else { 0.0 })
}

/// "1 jump", "2 jumps".
pub fn jumps_text(jumps: u32) -> String {
    format!("{jumps} jump{}", if jumps == 1 { "" } else { "s" })
}

/// Local rotations of frame `r.frame` of a file on the blob's source skeleton (at the
/// blob's rate), or `None` when the blob has no rotations or the file another skeleton.
/// For one of the graph's own takes, the database frame's rotations.
pub fn load_rotations(blob: &Blob, r: &FrameRef) -> Option<Vec<[f32; 4]>> {
    let rot = blob.rotations()?;
    let sk = rot.skeleton();
    if let Some(take) = graph_take(blob, r).ok()? {
        let mut q = vec![[0.0; 4]; sk.joints()];
        let frame =
            (r.frame < take.frames as usize).then_some(take.first_frame as usize + r.frame)?;
        rot.frame(frame, &mut q)?;
        return Some(q);
    }
    let m = ingest::load_file(
        &r.path,
        &LoadOptions {
            fps: Some(blob.fps()),
            ..Default::default()
        },
    )
    .ok()?;
    let n = sk.joints();
    let same =
        m.skeleton.len() == n && (0..n).all(|j| sk.name(j) == Some(m.skeleton.names[j].as_str()));
    let q = m.rotations?;
    (same && (r.frame + 1) * n <= q.len()).then(|| q[r.frame * n..(r.frame + 1) * n].to_vec())
}

fn runtime_err(e: mograph_runtime::Error) -> anyhow::Error {
    anyhow!("{e}")
}

/// Restores each plan into `frames` frames.
pub fn restore_all(
    blob: &Blob,
    plans: &[PathPlan],
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: usize,
    options: RestoreOptions,
) -> anyhow::Result<Vec<Motion>> {
    restore_all_with(blob, plans, start, end, frames, options, None, None)
}

/// [`restore_all`], also meeting start and end rotations when given (blobs with rotations).
#[allow(clippy::too_many_arguments)]
pub fn restore_all_with(
    blob: &Blob,
    plans: &[PathPlan],
    start: &[[f32; 3]],
    end: Option<&[[f32; 3]]>,
    frames: usize,
    options: RestoreOptions,
    start_rotations: Option<&[[f32; 4]]>,
    end_rotations: Option<&[[f32; 4]]>,
) -> anyhow::Result<Vec<Motion>> {
    let j = blob.joints();
    let src_joints = blob.rotations().map(|r| r.joints());
    let longest = plans.iter().map(|p| p.frames() as usize).max().unwrap_or(0);
    let mut arena = vec![0u8; RestoreJob::arena_bytes(blob, longest, frames)];
    plans
        .iter()
        .map(|plan| {
            let mut out = vec![[0.0f32; 3]; frames * j];
            RestoreJob {
                blob,
                plan,
                start,
                end,
                options,
                out: &mut out,
            }
            .run(&mut Arena::new(&mut arena))
            .map_err(runtime_err)?;
            let (rotations, translations) = match src_joints {
                Some(s) => {
                    let mut rot = vec![[0.0f32; 4]; frames * s];
                    let slots = blob.rotations().map_or(1, |r| r.translation_slots());
                    let mut tr = vec![[0.0f32; 3]; frames * slots];
                    let mut arena =
                        vec![
                            0u8;
                            RotationRestoreJob::arena_bytes(blob, plan.frames() as usize, frames)
                        ];
                    RotationRestoreJob {
                        blob,
                        plan,
                        start,
                        end,
                        start_rotations,
                        end_rotations,
                        options,
                        out_rotations: &mut rot,
                        out_translations: &mut tr,
                    }
                    .run(&mut Arena::new(&mut arena))
                    .map_err(runtime_err)?;
                    (Some(rot), Some(tr))
                }
                None => (None, None),
            };
            Ok(Motion {
                plan: *plan,
                frames: out,
                rotations,
                translations,
            })
        })
        .collect()
}

/// Completion: up to `k` motions of exactly `frames` frames from `start` to `end`.
pub fn complete(
    blob: &Blob,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: u32,
    k: usize,
    options: CompletionOptions,
    restore: RestoreOptions,
) -> anyhow::Result<Vec<Motion>> {
    complete_with(blob, start, end, frames, k, options, restore, None, None)
}

/// [`complete`], also meeting start and end rotations when given.
#[allow(clippy::too_many_arguments)]
pub fn complete_with(
    blob: &Blob,
    start: &[[f32; 3]],
    end: &[[f32; 3]],
    frames: u32,
    k: usize,
    options: CompletionOptions,
    restore: RestoreOptions,
    start_rotations: Option<&[[f32; 4]]>,
    end_rotations: Option<&[[f32; 4]]>,
) -> anyhow::Result<Vec<Motion>> {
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
    .run(&mut Arena::new(&mut arena))
    .map_err(runtime_err)
    .context("completion")?;
    restore_all_with(
        blob,
        &plans[..n],
        start,
        Some(end),
        frames as usize,
        restore,
        start_rotations,
        end_rotations,
    )
}

/// Prediction: up to `k` futures of `horizon` frames after `history` (returned with the
/// last observed frame first, so each has `horizon + 1` frames).
pub fn predict(
    blob: &Blob,
    history: &[[f32; 3]],
    horizon: u32,
    k: usize,
    options: PredictionOptions,
    restore: RestoreOptions,
) -> anyhow::Result<Vec<Motion>> {
    predict_with(blob, history, horizon, k, options, restore, None)
}

/// [`predict`], also starting from the last observed frame's rotations when given.
pub fn predict_with(
    blob: &Blob,
    history: &[[f32; 3]],
    horizon: u32,
    k: usize,
    options: PredictionOptions,
    restore: RestoreOptions,
    last_rotations: Option<&[[f32; 4]]>,
) -> anyhow::Result<Vec<Motion>> {
    let j = blob.joints();
    let bytes = PredictionJob::arena_bytes(&options)
        .saturating_add(PredictionJob::cache_bytes(&options, k, j));
    let mut arena = vec![0u8; bytes];
    let mut plans = vec![PathPlan::default(); k];
    let n = PredictionJob {
        blob,
        history,
        horizon,
        options,
        out: &mut plans,
    }
    .run(&mut Arena::new(&mut arena))
    .map_err(runtime_err)
    .context("prediction")?;
    let last = &history[history.len() - j..];
    restore_all_with(
        blob,
        &plans[..n],
        last,
        None,
        horizon as usize + 1,
        restore,
        last_rotations,
        None,
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_jump_is_singular() {
        assert_eq!(super::jumps_text(0), "0 jumps");
        assert_eq!(super::jumps_text(1), "1 jump");
        assert_eq!(super::jumps_text(2), "2 jumps");
    }
}
