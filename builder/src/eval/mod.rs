//! `mograph eval`: the paper's prediction, completion and pose-search tables on held-out
//! data, with the baselines in the same run (issue 6).
//!
//! Every evaluation takes a training part (the graph is built from it, or given prebuilt)
//! and a test part it never saw. [`Report`] holds one object per method, mapping metric names
//! to numbers (nested by column where a table has columns), and prints as markdown.

pub mod completion;
pub mod metrics;
pub mod plot;
pub mod pose_search;
pub mod prediction;

use crate::pipeline::{self, BuildOptions, LoadedDatabase};
use anyhow::{bail, ensure, Context};
use mograph_runtime::Blob;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// Where the data comes from.
#[derive(Clone, Debug, Default)]
pub struct DataSpec {
    /// Training inputs (files, folders, `@list.txt`).
    pub train: Vec<PathBuf>,
    /// Held-out inputs.
    pub test: Vec<PathBuf>,
    /// A graph built from the training part (else it is built here).
    pub graph: Option<PathBuf>,
    /// Resample everything to this rate.
    pub fps: Option<f32>,
    /// Map both parts onto the canonical joints with this (`--joint-map`).
    pub joint_map: Option<std::sync::Arc<crate::ingest::JointMap>>,
}

/// Loaded train and test parts and the graph blob.
pub struct EvalData {
    /// The training part.
    pub train: LoadedDatabase,
    /// The held-out part.
    pub test: LoadedDatabase,
    /// Graph blob bytes.
    pub blob: Vec<u8>,
    /// Graph build seconds (0 when given).
    pub build_seconds: f64,
    /// The transition selection's penalty-reduction curve (`None` when no graph was needed).
    pub curve: Option<PenaltyCurve>,
}

/// The penalty-reduction curve of the greedy transition selection and the k it led to.
#[derive(Clone, Debug, PartialEq)]
pub struct PenaltyCurve {
    /// F(A_k) for k = 1..=len.
    pub values: Vec<f64>,
    /// The knee of the curve.
    pub knee_k: Option<usize>,
    /// The k the build used (the knee, raised to connect the graph; unknown for a graph read
    /// from a file, whose transition nodes also count the take ends).
    pub chosen_k: Option<usize>,
}

impl PenaltyCurve {
    /// From a graph just built.
    pub fn of_graph(g: &crate::graph::Graph) -> Self {
        PenaltyCurve {
            values: g.penalty_curve.clone(),
            knee_k: g.knee_k,
            chosen_k: Some(g.chosen_k),
        }
    }

    /// From a blob's stored curve (the knee recomputed).
    pub fn of_blob(blob: &Blob) -> Self {
        let c = blob.penalty_curve();
        let values: Vec<f64> = (0..c.len())
            .filter_map(|i| c.get(i))
            .map(f64::from)
            .collect();
        PenaltyCurve {
            knee_k: crate::graph::submodular::knee(&values),
            values,
            chosen_k: None,
        }
    }

    /// Writes a summary under `protocol.transition_selection`.
    pub fn note(&self, report: &mut Report) {
        let last = self.values.last().copied().unwrap_or(f64::NAN);
        let at = |k: Option<usize>| -> Value {
            k.and_then(|k| self.values.get(k.wrapping_sub(1)))
                .and_then(|v| serde_json::Number::from_f64(v / last))
                .map_or(Value::Null, Value::Number)
        };
        let mut m = Map::new();
        m.insert("curve_length".into(), self.values.len().into());
        m.insert("knee_k".into(), self.knee_k.into());
        m.insert("chosen_k".into(), self.chosen_k.into());
        m.insert("F_fraction_at_knee".into(), at(self.knee_k));
        m.insert("F_fraction_at_chosen".into(), at(self.chosen_k));
        report.note("transition_selection", Value::Object(m));
    }
}

impl EvalData {
    /// Frame rate.
    pub fn fps(&self) -> f32 {
        self.train.fps
    }

    /// The blob view.
    pub fn blob(&self) -> anyhow::Result<Blob<'_>> {
        Blob::open(&self.blob).map_err(|e| anyhow::anyhow!("graph: {e}"))
    }
}

fn load_part(what: &str, inputs: &[PathBuf], spec: &DataSpec) -> anyhow::Result<LoadedDatabase> {
    ensure!(!inputs.is_empty(), "no --{what} inputs given");
    let db = pipeline::load(
        inputs,
        &BuildOptions {
            fps: spec.fps,
            joint_map: spec.joint_map.clone(),
            ..Default::default()
        },
    )
    .with_context(|| format!("reading the {what} part"))?;
    ensure!(
        !db.sequences.is_empty() && !db.positions.is_empty(),
        "the {what} part is empty (no frames)"
    );
    Ok(db)
}

/// Loads both parts (checking they agree on the frame rate) and builds or reads the graph.
pub fn prepare(spec: &DataSpec, build_graph: bool) -> anyhow::Result<EvalData> {
    let train = load_part("train", &spec.train, spec)?;
    let test = load_part("test", &spec.test, spec)?;
    if (train.fps - test.fps).abs() > 1e-3 {
        bail!(
            "test data is at {} fps but the training data at {} fps: pass --fps (or a --preset) to resample both",
            test.fps,
            train.fps
        );
    }
    let names: std::collections::HashSet<&str> =
        train.sequences.iter().map(|s| s.0.as_str()).collect();
    if let Some(s) = test.sequences.iter().find(|s| names.contains(s.0.as_str())) {
        bail!(
            "take {} is in both the train and the test part: the test part must be held out",
            s.0
        );
    }
    // The same motion under another name (a copy, or frames one take repeats of another).
    let train_poses: Vec<Vec<[f32; 3]>> = train
        .positions
        .chunks_exact(train.joints.max(1))
        .map(root_relative)
        .collect();
    if let Some(take) = first_take_held_in(&test, &train_poses) {
        bail!(
            "test take {take} repeats frames of the train part (at a quarter, half and three quarters of it): the test part must be held out"
        );
    }
    let t = std::time::Instant::now();
    let (blob, curve) = match &spec.graph {
        Some(g) => {
            let bytes = crate::cli::inspect::read_blob(g)?;
            let blob = Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
            check_rate(g, &blob, train.fps)?;
            if let Some(take) = test_take_in_graph(&test, &blob) {
                bail!(
                    "test take {take} is in the graph {}: a graph for the tables must be built from the train part only",
                    g.display()
                );
            }
            let curve = PenaltyCurve::of_blob(&blob);
            (bytes, Some(curve))
        }
        None if build_graph => {
            let sp = crate::progress::spinner("building the graph from the train part");
            let sub = train.subset(|_| true);
            let r = pipeline::build_from(sub, &BuildOptions::default())?;
            sp.finish_and_clear();
            (r.blob, Some(PenaltyCurve::of_graph(&r.graph)))
        }
        None => (Vec::new(), None),
    };
    Ok(EvalData {
        train,
        test,
        blob,
        build_seconds: if spec.graph.is_some() {
            0.0
        } else {
            t.elapsed().as_secs_f64()
        },
        curve,
    })
}

/// The first test take whose frames the graph holds (see [`first_take_held_in`]).
pub fn test_take_in_graph(test: &LoadedDatabase, blob: &Blob) -> Option<String> {
    if test.joints != blob.joints() {
        return None;
    }
    let mut buf = vec![[0.0f32; 3]; blob.joints()];
    let poses: Vec<Vec<[f32; 3]>> = (0..blob.frames())
        .filter_map(|f| blob.pose(f, &mut buf).map(|()| root_relative(&buf)))
        .collect();
    first_take_held_in(test, &poses)
}

/// The first take of `test` whose frames at a quarter, half and three quarters of its
/// length are all among `poses` (root-relative, within 1 mm: the blob's 16-bit
/// quantization; frames of different takes are centimetres apart). Names cannot tell: a
/// take may be stored under another path, CMU's train and test folders both have a
/// `walking_1`, and two Bandai Namco takes repeat 135 and 125 frames of two others.
pub fn first_take_held_in(test: &LoadedDatabase, poses: &[Vec<[f32; 3]>]) -> Option<String> {
    let j = test.joints;
    if j == 0 {
        return None;
    }
    let held = |probe: &[[f32; 3]]| {
        let probe = root_relative(probe);
        poses.iter().any(|g| {
            g.len() == j
                && g.iter()
                    .zip(&probe)
                    .all(|(a, b)| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3))
        })
    };
    let mut first = 0;
    for (name, frames) in &test.sequences {
        let frame = |q: usize| &test.positions[(first + frames * q / 4) * j..][..j];
        if *frames > 0 && [2, 1, 3].into_iter().all(|q| held(frame(q))) {
            return Some(name.clone());
        }
        first += frames;
    }
    None
}

/// A pose with the root joint's position taken off every joint.
fn root_relative(pose: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let root = pose.first().copied().unwrap_or_default();
    pose.iter()
        .map(|p| [p[0] - root[0], p[1] - root[1], p[2] - root[2]])
        .collect()
}

/// Reads a graph and checks it is at the data's frame rate.
pub fn read_graph(path: &Path, fps: f32) -> anyhow::Result<Vec<u8>> {
    let bytes = crate::cli::inspect::read_blob(path)?;
    check_rate(
        path,
        &Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?,
        fps,
    )?;
    Ok(bytes)
}

/// Checks that the graph read from `path` is at the data's frame rate.
pub fn check_rate(path: &Path, blob: &Blob, fps: f32) -> anyhow::Result<()> {
    if (blob.fps() - fps).abs() > 1e-3 {
        bail!(
            "{} is a {} fps graph but the data is read at {} fps: build the graph at that rate (mograph build --fps {}) or pass --fps {}",
            path.display(),
            blob.fps(),
            fps,
            fps,
            blob.fps()
        );
    }
    Ok(())
}

/// A tiny deterministic generator (evaluations must pick the same windows every run).
pub struct Lcg(pub u64);

impl Lcg {
    /// A number in `0..n`.
    pub fn next(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

/// At most `max` items of `v`, evenly spread (all when `max` is 0 or `v` is shorter).
pub fn spread<T: Clone>(v: &[T], max: usize) -> Vec<T> {
    if max == 0 || v.len() <= max {
        return v.to_vec();
    }
    (0..max).map(|i| v[i * v.len() / max].clone()).collect()
}

/// Start frames (global, into the part's positions) of windows of `window` frames, `stride`
/// apart, inside every take.
pub fn window_starts(db: &LoadedDatabase, window: usize, stride: usize) -> Vec<usize> {
    crate::transition::data::window_starts(&db.sequences, window, stride)
}

/// Results: method -> metric (or column -> metric) -> number, plus notes, and markdown tables.
#[derive(Default)]
pub struct Report {
    /// One object per method.
    pub methods: Map<String, Value>,
    /// Protocol facts (window counts, thresholds...), written under `"protocol"`.
    pub protocol: Map<String, Value>,
    /// Markdown text.
    pub markdown: String,
    /// The graph's penalty-reduction curve, for the plot (summarised in `protocol`).
    pub curve: Option<PenaltyCurve>,
}

impl Report {
    /// Sets `methods[method][path...] = value`.
    pub fn set(&mut self, method: &str, path: &[&str], value: f64) {
        let mut obj = self
            .methods
            .entry(method.to_string())
            .or_insert_with(|| Value::Object(Map::new()));
        for (i, key) in path.iter().enumerate() {
            let map = match obj {
                Value::Object(m) => m,
                _ => return,
            };
            if i + 1 == path.len() {
                let v = serde_json::Number::from_f64(value)
                    .map(Value::Number)
                    .unwrap_or(Value::Null);
                map.insert(key.to_string(), v);
                return;
            }
            obj = map
                .entry(key.to_string())
                .or_insert_with(|| Value::Object(Map::new()));
        }
    }

    /// A protocol note.
    pub fn note(&mut self, key: &str, value: impl Into<Value>) {
        self.protocol.insert(key.to_string(), value.into());
    }

    /// The JSON document.
    pub fn json(&self) -> Value {
        let mut m = self.methods.clone();
        m.insert("protocol".into(), Value::Object(self.protocol.clone()));
        Value::Object(m)
    }

    /// Writes the JSON document.
    pub fn write_json(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(&self.json())?;
        crate::atomic::write(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// A number for a table cell ("–" when not a number).
pub fn cell(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

#[cfg(test)]
mod tests {
    use super::completion::{self, CompletionProtocol};
    use super::pose_search::{self, PoseSearchProtocol};
    use super::prediction::{self, PredictionProtocol};
    use super::*;
    use mograph_runtime::search::SearchMode;

    fn get(r: &Report, path: &[&str]) -> f64 {
        let mut v = &Value::Object(r.methods.clone());
        for k in path {
            v = &v[*k];
        }
        v.as_f64().unwrap_or(f64::NAN)
    }

    fn spec(fps: f32) -> DataSpec {
        let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/cmu-expmap");
        let f = |a: &str, n: usize| d.join(format!("{a}/{a}_{n}.txt.gz"));
        DataSpec {
            train: vec![
                f("walking", 1),
                f("walking", 2),
                f("walking", 3),
                f("running", 1),
                f("running", 2),
                f("jumping", 1),
            ],
            test: vec![f("walking", 5), f("running", 5)],
            graph: None,
            fps: Some(fps),
            joint_map: None,
        }
    }

    /// All three evaluations end to end on the bundled data (held-out takes).
    #[test]
    fn eval_end_to_end_on_bundled_data() {
        let data = prepare(&spec(30.0), true).unwrap();
        assert!(data.test.sequences.len() == 2 && data.train.sequences.len() == 6);
        // The penalty-reduction curve of the real graph's transition selection: F rises,
        // each pick's marginal gain is no larger than the one before (lazy greedy on a
        // submodular objective), and the knee and the k used lie on it.
        let curve = data.curve.clone().expect("a built graph has a curve");
        assert!(curve.values.len() > 20, "{}", curve.values.len());
        let tol = 1e-9 * curve.values.last().unwrap();
        let mut prev = (0.0, f64::INFINITY);
        for (k, &f) in curve.values.iter().enumerate() {
            let gain = f - prev.0;
            assert!(gain > 0.0, "F not increasing at k = {}", k + 1);
            assert!(
                gain <= prev.1 + tol,
                "gain grew at k = {}: {gain} > {}",
                k + 1,
                prev.1
            );
            prev = (f, gain);
        }
        let (knee, chosen) = (curve.knee_k.unwrap(), curve.chosen_k.unwrap());
        assert!(knee >= 1 && knee <= chosen && chosen <= curve.values.len());
        // The curve stored in the blob is the same one (as f32), with the same knee.
        let stored = PenaltyCurve::of_blob(&data.blob().unwrap());
        assert_eq!(stored.values.len(), curve.values.len());
        assert_eq!(stored.knee_k, curve.knee_k);
        // The plot of it is written.
        let png = tempfile::tempdir().unwrap();
        let path = png.path().join("curve.png");
        plot::penalty_curve(&path, "curve", &curve.values, curve.knee_k, curve.chosen_k).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        // A graph at another rate than the data is refused with both rates named.
        let dir = tempfile::tempdir().unwrap();
        let g = dir.path().join("g.mgb");
        std::fs::write(&g, &data.blob).unwrap();
        let e = read_graph(&g, 50.0)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("30 fps graph") && e.contains("50 fps"), "{e}");
        assert!(read_graph(&g, 30.0).is_ok());
        // The graph given for the right split is taken; given with the parts swapped, its
        // own takes would be the test part, which is refused by content, not by name.
        let given = DataSpec {
            graph: Some(g.clone()),
            ..spec(30.0)
        };
        assert!(prepare(&given, true).is_ok());
        let swapped = DataSpec {
            train: given.test.clone(),
            test: given.train.clone(),
            ..given
        };
        let e = prepare(&swapped, true).err().map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("is in the graph")),
            "{e:?}"
        );
        // A training take under another name is not a test take either (two Bandai Namco
        // takes repeat frames of two others).
        let copy = dir.path().join("copy_of_walking_1.txt.gz");
        std::fs::copy(&given.train[0], &copy).unwrap();
        let skeleton = "skeleton_cmu38.txt"; // the exp-map reader looks for it beside the take
        let bundled = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/cmu-expmap");
        std::fs::copy(bundled.join(skeleton), dir.path().join(skeleton)).unwrap();
        let copied = DataSpec {
            test: vec![copy],
            ..spec(30.0)
        };
        let e = prepare(&copied, false).err().map(|e| e.to_string());
        assert!(
            e.as_deref()
                .is_some_and(|e| e.contains("repeats frames of the train part")),
            "{e:?}"
        );

        let p = prediction::evaluate(
            &data,
            &PredictionProtocol {
                history: 15,
                future: 30,
                samples: 10,
                tau: 0.5,
                max_windows: 8,
                train_stride: 15,
                max_jumps: 4,
                sweep_jumps: vec![0, 2],
                search: Default::default(),
                restore: Default::default(),
            },
        )
        .unwrap();
        assert_eq!(get(&p, &["zero_velocity", "APD"]), 0.0);
        assert!(get(&p, &["graph", "APD"]) > 0.0);
        assert!(get(&p, &["nearest_neighbour", "APD"]) > 0.0);
        let (g, z) = (
            get(&p, &["graph", "ADE"]),
            get(&p, &["zero_velocity", "ADE"]),
        );
        assert!(
            g.is_finite() && g > 0.0 && g < z,
            "graph ADE {g}, zero velocity {z}"
        );
        assert!(get(&p, &["graph", "MMADE"]) >= get(&p, &["graph", "ADE"]) - 1e-9);
        assert!(p.markdown.contains("| zero velocity |"));
        // The J sweep: the table's J is one of its rows, the same numbers.
        assert_eq!(
            get(&p, &["graph", "jumps", "4", "APD"]),
            get(&p, &["graph", "APD"])
        );
        let apd0 = get(&p, &["graph", "jumps", "0", "APD"]);
        assert!(apd0.is_finite() && get(&p, &["graph", "jumps", "2", "ADE"]).is_finite());
        assert!(p.markdown.contains("by jump limit J"));

        let c = completion::evaluate(
            &data,
            &CompletionProtocol {
                seed: 10,
                gaps: vec![5, 15],
                gap_stride: 40,
                max_windows: 6,
                seconds: vec![1.0, 2.0],
                pairs: 4,
                long_jumps: 6,
                foot_height: 0.025,
                restore: Default::default(),
                slide_weight: 0.0,
                placement_weight: 0.0,
            },
            None,
        )
        .unwrap();
        let l = get(&c, &["linear_interpolation", "gap_15", "L2P"]);
        assert!(l.is_finite() && l > 0.0);
        assert!(get(&c, &["linear_interpolation", "gap_5", "NPSS"]) >= 0.0);
        assert!(get(&c, &["graph", "gap_15", "L2P"]).is_finite());
        assert!(c.methods.get("transition_network").is_none());
        assert!(c.markdown.contains("no network given"));
        let found = get(&c, &["graph", "1s", "found"]);
        assert!((0.0..=1.0).contains(&found));
        if found > 0.0 {
            assert!(get(&c, &["linear_interpolation", "1s", "start_error"]) < 1e-6);
            assert!(get(&c, &["linear_interpolation", "1s", "jerk"]) < 0.1);
            // The held-out takes are longer than 1 s, so the pairs are natural and their
            // truth is scored too: it starts and ends on the pair, and it moves.
            assert!(c.markdown.contains("| 1 s | 4 natural |"), "{}", c.markdown);
            assert!(get(&c, &["held_out_mocap", "1s", "start_error"]) < 1e-6);
            assert!(get(&c, &["held_out_mocap", "1s", "end_error"]) < 1e-3);
            assert!(get(&c, &["held_out_mocap", "1s", "jerk"]) > 0.1);
            // Linear interpolation and the truth end on the end pose as it stands.
            assert!(get(&c, &["linear_interpolation", "1s", "end_offset"]) < 1e-4);
            assert!(get(&c, &["held_out_mocap", "1s", "end_offset"]) < 1e-4);
        }
        assert!(c
            .markdown
            .contains("held-out mocap (the pair's own frames)"));

        let s = pose_search::evaluate(
            &data,
            &PoseSearchProtocol {
                queries: 40,
                threshold: 0.1,
                list: 20,
                code_bits: vec![16, 96],
                clusters: vec![],
                default_clusters: 8,
                default_bits: 48,
                mode: SearchMode::DEFAULT_HASHED,
                rerank: vec![20, 64],
            },
        )
        .unwrap();
        assert!(get(&s, &["brute_force", "mAP"]) > 0.99);
        let m = get(&s, &["graph", "code_bits", "16", "mAP"]);
        assert!(m > 0.0 && m <= 1.0 + 1e-9, "{m}");
        let m96 = get(&s, &["graph", "code_bits", "96", "mAP"]);
        assert!(m96 > 0.0 && m96 <= 1.0 + 1e-9, "{m96}");
        assert!(!s.markdown.contains("not available"));
        assert!(s.markdown.contains("| 96 bits, 8 clusters"));
        // The re-rank sweep (its index built here: 48 bits is not among the code lengths).
        for r in ["20", "64"] {
            let m = get(&s, &["graph", "rerank", r, "mAP"]);
            assert!(m > 0.0 && m <= 1.0 + 1e-9, "{m}");
            assert!(get(&s, &["graph", "rerank", r, "QPS"]) > 0.0);
        }
        assert!(s.markdown.contains("| 64 |"));
        // A re-rank count below the list length is an error, not a silent clamp.
        let e = pose_search::evaluate(
            &data,
            &PoseSearchProtocol {
                queries: 4,
                threshold: 0.1,
                list: 20,
                code_bits: vec![],
                clusters: vec![],
                default_clusters: 8,
                default_bits: 48,
                mode: SearchMode::DEFAULT_HASHED,
                rerank: vec![10],
            },
        )
        .err()
        .expect("a re-rank count below the list length");
        assert!(e.to_string().contains("below the list length"), "{e}");
    }

    #[test]
    fn overlapping_split_and_wrong_fps_are_errors() {
        let mut sp = spec(30.0);
        sp.test.push(sp.train[0].clone());
        let e = prepare(&sp, false)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("in both the train and the test part"), "{e}");
        let mut sp = spec(30.0);
        sp.test.clear();
        let e = prepare(&sp, false)
            .err()
            .map(|e| format!("{e:#}"))
            .unwrap_or_default();
        assert!(e.contains("no --test inputs"), "{e}");
    }

    #[test]
    fn report_nests_and_spread_is_even() {
        let mut r = Report::default();
        r.set("graph", &["gap_5", "L2P"], 1.5);
        r.set("graph", &["gap_5", "NPSS"], 0.25);
        assert_eq!(r.json()["graph"]["gap_5"]["L2P"], 1.5);
        assert_eq!(r.json()["graph"]["gap_5"]["NPSS"], 0.25);
        assert_eq!(spread(&[0, 1, 2, 3, 4, 5], 3), vec![0, 2, 4]);
        assert_eq!(spread(&[0, 1], 5), vec![0, 1]);
    }
}
