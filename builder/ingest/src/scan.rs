//! Scanning files and folders for motion, loading them in parallel.

use super::Motion;
use super::{decompress, detect, load_bytes, Detected, IngestError, IngestErrorKind, LoadOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// What a scan found. Each list is in sorted path order.
#[derive(Debug, Default)]
pub struct Scan {
    /// Motions that loaded (source skeleton).
    pub motions: Vec<Motion>,
    /// Files that look like motion but are broken (the caller decides about `--skip-bad`).
    pub errors: Vec<IngestError>,
    /// Files that are not motion (labels, licenses, URDF, skeleton files, ...), and why.
    pub skipped: Vec<(PathBuf, String)>,
}

/// Bytes of (decompressed) head [`detect`] looks at: enough for a full exp-map line.
const HEAD_BYTES: usize = 64 * 1024;

/// Extensions under which an empty file is reported as a broken motion, not skipped.
const MOTION_EXTENSIONS: [&str; 5] = ["bvh", "gz", "txt", "csv", "json"];

enum Outcome {
    Motion(Box<Motion>),
    Error(IngestError),
    Skipped(PathBuf, String),
}

/// Files under `inputs` (folders searched recursively), sorted, without duplicates.
/// Unreadable folders are reported as errors.
fn collect_files(inputs: &[PathBuf], errors: &mut Vec<IngestError>) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack: Vec<PathBuf> = inputs.to_vec();
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            match std::fs::read_dir(&p) {
                Ok(entries) => stack.extend(entries.flatten().map(|e| e.path())),
                Err(e) => errors.push(IngestError::new(
                    &p,
                    None,
                    IngestErrorKind::Io,
                    e.to_string(),
                )),
            }
        } else {
            files.push(p);
        }
    }
    files.sort();
    files.dedup();
    files
}

fn load_one(path: &Path, opts: &LoadOptions) -> Outcome {
    let raw = match std::fs::read(path) {
        Ok(r) => r,
        Err(e) => {
            return Outcome::Error(IngestError::new(
                path,
                None,
                IngestErrorKind::Io,
                e.to_string(),
            ))
        }
    };
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if raw.iter().all(|b| b.is_ascii_whitespace()) {
        return if MOTION_EXTENSIONS.contains(&ext.as_str()) {
            Outcome::Error(IngestError::new(
                path,
                None,
                IngestErrorKind::Empty,
                "empty file".into(),
            ))
        } else {
            Outcome::Skipped(path.to_path_buf(), "empty".into())
        };
    }
    // Names decide first for companions (cheap), before decompressing anything.
    if let Detected::NotMotion(why) = detect(path, b"") {
        if why != "empty" {
            return Outcome::Skipped(path.to_path_buf(), why);
        }
    }
    let bytes = match decompress(path, raw) {
        Ok(b) => b,
        Err(e) => return Outcome::Error(e),
    };
    match detect(path, &bytes[..bytes.len().min(HEAD_BYTES)]) {
        Detected::NotMotion(why) => Outcome::Skipped(path.to_path_buf(), why),
        _ => match load_bytes(path, &bytes, opts) {
            Ok(m) => Outcome::Motion(Box::new(m)),
            Err(e) => Outcome::Error(e),
        },
    }
}

/// Load every motion file under `inputs` (files, or folders searched recursively).
pub fn scan(inputs: &[PathBuf], opts: &LoadOptions) -> Scan {
    scan_with_progress(inputs, opts, None)
}

/// [`scan`], calling `progress(done, total)` after each file (from worker threads).
/// With indicatif: `let bar = ProgressBar::new(0); scan_with_progress(.., Some(&|d, t| {
/// bar.set_length(t as u64); bar.set_position(d as u64) }))`.
pub fn scan_with_progress(
    inputs: &[PathBuf],
    opts: &LoadOptions,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Scan {
    let mut out = Scan::default();
    let files = collect_files(inputs, &mut out.errors);
    let done = AtomicUsize::new(0);
    let total = files.len();
    // `collect` on an indexed parallel iterator keeps input order: deterministic output.
    let outcomes: Vec<Outcome> = files
        .par_iter()
        .map(|p| {
            let o = load_one(p, opts);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(cb) = progress {
                cb(d, total);
            }
            o
        })
        .collect();
    for o in outcomes {
        match o {
            Outcome::Motion(m) => out.motions.push(*m),
            Outcome::Error(e) => out.errors.push(e),
            Outcome::Skipped(p, why) => out.skipped.push((p, why)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data;

    #[test]
    fn bandai_dataset_1() {
        // README: 174 takes, 31,914 frames at 30 fps; cfg/ label lists and the license skipped.
        let Some(dir) = test_data("bandai-namco-research/dataset-1") else {
            return;
        };
        let calls = AtomicUsize::new(0);
        let s = scan_with_progress(
            std::slice::from_ref(&dir),
            &LoadOptions::default(),
            Some(&|_, _| {
                calls.fetch_add(1, Ordering::Relaxed);
            }),
        );
        assert!(s.errors.is_empty(), "{:?}", s.errors.first());
        assert_eq!(s.motions.len(), 174);
        assert_eq!(s.motions.iter().map(Motion::frames).sum::<usize>(), 31_914);
        assert!(s.motions.iter().all(|m| (m.fps - 30.0).abs() < 0.01));
        assert_eq!(s.skipped.len(), 2, "{:?}", s.skipped); // content_label, style_label
        assert_eq!(calls.load(Ordering::Relaxed), 176);
        let names: Vec<_> = s.motions.iter().map(|m| m.source.clone()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted, "deterministic sorted order");
    }

    #[test]
    fn mixed_folders_and_bad_files() {
        let Some(cmu) = test_data("cmu-bvh-cgspeed") else {
            return;
        };
        let Some(dm) = test_data("deepmimic-pybullet") else {
            return;
        };
        let Some(bandai) = test_data("bandai-namco-research") else {
            return;
        };
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("empty.bvh"), b"").unwrap();
        std::fs::write(tmp.path().join("notes"), b"").unwrap();
        let real = std::fs::read_to_string(cmu.join("02_01.bvh")).unwrap();
        std::fs::write(tmp.path().join("cut.bvh"), &real[..real.len() / 2]).unwrap();
        let s = scan(
            &[
                cmu.clone(),
                dm,
                bandai.join("LICENSE-dataset-1"),
                tmp.path().to_path_buf(),
                cmu.join("02_01.bvh"), // listed twice: loaded once
            ],
            &LoadOptions {
                fps: Some(30.0),
                skeleton_override: None,
                joint_map: None,
            },
        );
        assert_eq!(s.motions.len(), 5 + 15);
        assert!(s.motions.iter().all(|m| m.fps == 30.0));
        let kinds: Vec<_> = s.errors.iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [IngestErrorKind::TruncatedMotion, IngestErrorKind::Empty]
        );
        // humanoid.urdf, the license, and the empty extension-less file.
        assert_eq!(s.skipped.len(), 3, "{:?}", s.skipped);
    }

    /// The whole shared data set (slow: run with `--ignored`). Frame totals from the README.
    #[test]
    #[ignore]
    fn everything_in_shared_data() {
        let Some(root) = test_data("") else { return };
        let s = scan(&[root], &LoadOptions::default());
        assert!(s.errors.is_empty(), "{:?}", s.errors);
        let frames = |f: crate::Family| -> usize {
            s.motions
                .iter()
                .filter(|m| m.family == f)
                .map(Motion::frames)
                .sum()
        };
        use crate::Family::*;
        assert_eq!(frames(BandaiNamco), 131_506);
        assert_eq!(frames(CmuBvhMax) + frames(CmuBvhMb), 4_571);
        assert_eq!(frames(CmuExpmap38), 33_794);
        for m in &s.motions {
            crate::to_canonical(m).unwrap();
        }
    }
}
