//! Writing query results: `.json` (schema in the README), `.csv`; chosen by extension.

use crate::query::Motion;
use anyhow::bail;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::{CompletionOptions, PredictionOptions};
use mograph_runtime::Blob;
use serde::Serialize;
use std::path::Path;

/// One result in the JSON output.
#[derive(Serialize)]
pub struct ResultJson {
    /// Path cost (lower is better).
    pub cost: f32,
    /// Jumps between takes.
    pub jumps: u32,
    /// Database frames the path plays, as (take, first frame in take, last frame in take).
    pub segments: Vec<(String, u32, u32)>,
    /// Frames, each a list of `[x, y, z]` per joint (metres, Y up).
    pub frames: Vec<Vec<[f32; 3]>>,
    /// Per frame, each source joint's local rotation `[w, x, y, z]` (blobs with rotations).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotations: Option<Vec<Vec<[f32; 4]>>>,
    /// Per frame, the source root's translation `[x, y, z]` (metres), then the local
    /// translation of each joint in `source_animated`, with `rotations`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translations: Option<Vec<Vec<[f32; 3]>>>,
}

/// The query as asked.
#[derive(Serialize)]
pub struct QueryJson {
    /// `complete` or `predict`.
    pub kind: String,
    /// Start pose (completion) or last observed pose (prediction).
    pub start: Vec<[f32; 3]>,
    /// End pose (completion only).
    pub end: Option<Vec<[f32; 3]>>,
    /// Frames requested per result.
    pub frames: usize,
    /// The search options the results were found with.
    pub options: SearchOptionsJson,
    /// The restore options they were restored with.
    pub restore: RestoreOptions,
}

/// A query's search options, as the runtime took them.
#[derive(Serialize)]
#[serde(untagged)]
pub enum SearchOptionsJson {
    /// `complete`.
    Completion(CompletionOptions),
    /// `predict`, with the frames of history it observed.
    Prediction {
        /// The options.
        #[serde(flatten)]
        options: PredictionOptions,
        /// Observed frames (the history's length).
        observed: usize,
    },
}

/// The whole output file.
#[derive(Serialize)]
pub struct OutputJson {
    /// Frames per second.
    pub fps: f32,
    /// Joint names.
    pub joints: Vec<String>,
    /// Parent index per joint (-1 for the root).
    pub parents: Vec<i32>,
    /// The query.
    pub query: QueryJson,
    /// Results, best first.
    pub results: Vec<ResultJson>,
    /// The source skeleton's joint names, when results carry rotations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_joints: Option<Vec<String>>,
    /// The source skeleton's parents (-1 for the root), with `source_joints`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_parents: Option<Vec<i32>>,
    /// Source joints besides the root whose local translation is animated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_animated: Option<Vec<usize>>,
}

/// Builds the JSON document.
pub fn to_json(blob: &Blob, query: QueryJson, motions: &[Motion]) -> OutputJson {
    let j = blob.joints();
    OutputJson {
        fps: blob.fps(),
        joints: (0..j)
            .map(|q| blob.joint_name(q).unwrap_or("?").to_string())
            .collect(),
        parents: (0..j)
            .map(|q| blob.parent(q).map(|p| p as i32).unwrap_or(-1))
            .collect(),
        query,
        source_joints: blob.rotations().map(|r| {
            let sk = r.skeleton();
            (0..sk.joints())
                .map(|q| sk.name(q).unwrap_or("?").to_string())
                .collect()
        }),
        source_parents: blob.rotations().map(|r| {
            let sk = r.skeleton();
            (0..sk.joints())
                .map(|q| sk.parent(q).map(|p| p as i32).unwrap_or(-1))
                .collect()
        }),
        source_animated: blob.rotations().map(|r| {
            let sk = r.skeleton();
            (0..sk.animated_joints())
                .filter_map(|k| sk.animated_joint(k))
                .collect()
        }),
        results: motions
            .iter()
            .map(|m| ResultJson {
                cost: m.plan.cost,
                jumps: m.plan.jumps(),
                segments: m
                    .plan
                    .segments()
                    .iter()
                    .map(|s| {
                        let seq = blob.sequence_of_frame(s.first);
                        let (name, base) = seq
                            .map(|q| {
                                (
                                    blob.sequence_name(q.index as usize)
                                        .unwrap_or("?")
                                        .to_string(),
                                    q.first_frame,
                                )
                            })
                            .unwrap_or_default();
                        (name, s.first - base, s.last - base)
                    })
                    .collect(),
                frames: m.frames.chunks(j).map(|f| f.to_vec()).collect(),
                rotations: m.rotations.as_ref().and_then(|r| {
                    let s = blob.rotations()?.joints();
                    Some(r.chunks(s).map(|f| f.to_vec()).collect())
                }),
                translations: m.translations.as_ref().and_then(|t| {
                    let k = blob.rotations()?.translation_slots();
                    Some(t.chunks(k).map(|f| f.to_vec()).collect())
                }),
            })
            .collect(),
    }
}

/// Writes `doc` to `path` as `.json` or `.csv` (atomically).
pub fn write(path: &Path, doc: &OutputJson) -> anyhow::Result<()> {
    let ext = extension(path);
    let bytes = match ext.as_str() {
        "json" => serde_json::to_vec(doc)?,
        "csv" => {
            let mut s = String::from("result,frame,joint,x,y,z\n");
            for (r, res) in doc.results.iter().enumerate() {
                for (f, frame) in res.frames.iter().enumerate() {
                    for (q, p) in frame.iter().enumerate() {
                        s.push_str(&format!(
                            "{r},{f},{},{:.5},{:.5},{:.5}\n",
                            doc.joints[q], p[0], p[1], p[2]
                        ));
                    }
                }
            }
            s.into_bytes()
        }
        "bvh" | "glb" => bail!(
            "{}: BVH and glTF output is written by output::write_results (it needs the results' rotations)",
            path.display()
        ),
        _ => bail!(
            "{}: unknown output format (use .json or .csv)",
            path.display()
        ),
    };
    crate::atomic::write(path, &bytes)
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn no_rotations(path: &Path) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: BVH and glTF output need joint rotations, and this graph has none (rebuild it with \
         `mograph build --rotations` from sources that share one hierarchy), or write .json or .csv",
        path.display()
    )
}

/// Checks, before a query runs, that [`write_results`] can write this kind of file for
/// this blob, so a wrong `--out` fails at once rather than after the search.
pub fn check_out(path: Option<&Path>, blob: &Blob) -> anyhow::Result<()> {
    let Some(path) = path else { return Ok(()) };
    match extension(path).as_str() {
        "json" | "csv" => crate::atomic::check_writable(path),
        "bvh" | "glb" if blob.rotations().is_some() => crate::atomic::check_writable(path),
        "bvh" | "glb" => Err(no_rotations(path)),
        _ => bail!(
            "{}: unknown output format (use .json, .csv, .bvh or .glb)",
            path.display()
        ),
    }
}

/// [`write_results`] to `path` and names the files written; without a path, says that
/// nothing was written.
pub fn write_or_say(
    path: Option<&Path>,
    blob: &Blob,
    doc: &OutputJson,
    motions: &[Motion],
) -> anyhow::Result<()> {
    let Some(path) = path else {
        println!("no --out given: nothing written");
        return Ok(());
    };
    for p in write_results(path, blob, doc, motions)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Writes `doc` like [`write`], or for `.bvh` and `.glb` (binary glTF) one file per
/// result on the blob's source skeleton: the best to `path`, result `r` (1-based, r > 1)
/// to `STEM-r.bvh` (`.glb`) beside it. Returns the files written.
pub fn write_results(
    path: &Path,
    blob: &Blob,
    doc: &OutputJson,
    motions: &[Motion],
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    let ext = extension(path);
    if ext != "bvh" && ext != "glb" {
        write(path, doc)?;
        return Ok(vec![path.to_path_buf()]);
    }
    let Some(rot) = blob.rotations() else {
        return Err(no_rotations(path));
    };
    let mut written = Vec::new();
    for (r, m) in motions.iter().enumerate() {
        let (Some(q), Some(root)) = (&m.rotations, &m.translations) else {
            bail!("result {} has no rotations", r + 1);
        };
        // The rest offsets of the first segment's take (its performer's skeleton).
        let first = m.plan.segments().first().map_or(0, |s| s.first);
        let sk = crate::bvh_out::BvhSkeleton::for_frame(blob, first)
            .unwrap_or_else(|| crate::bvh_out::BvhSkeleton::from_blob(rot.skeleton()));
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("result");
        let bytes = if ext == "glb" {
            let name = format!("{stem} {}", r + 1);
            crate::gltf_out::write_glb(&sk, blob.fps(), &name, q, root)?
        } else {
            crate::bvh_out::write_bvh(&sk, blob.fps(), q, root).into_bytes()
        };
        let p = if r == 0 {
            path.to_path_buf()
        } else {
            path.with_file_name(format!("{stem}-{}.{ext}", r + 1))
        };
        crate::atomic::write(&p, &bytes)?;
        written.push(p);
    }
    Ok(written)
}
