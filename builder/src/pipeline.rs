//! The build pipeline: mocap files -> canonical motions -> graph (+ index) -> blob bytes.

use crate::blob::BlobContents;
use crate::graph::{self, Database, EdgeKind, GraphOptions, SeqRange};
use crate::index::{build_index, IndexOptions};
use crate::ingest::{self, canonical, IngestError, LoadOptions, Motion};
use crate::transition::TrainOptions;
use anyhow::{bail, Context};
use mograph_runtime::blob::edge_kind;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `mograph build`.
#[derive(Clone, Debug)]
pub struct BuildOptions {
    /// Resample every source to this rate (`None`: keep the source rate; all must agree).
    pub fps: Option<f32>,
    /// Graph parameters.
    pub graph: GraphOptions,
    /// Go on past malformed files (each is still reported).
    pub skip_bad: bool,
    /// Pose-search index parameters (`None`: no index, exact search only).
    pub index: Option<IndexOptions>,
    /// Where the blob's transition network comes from.
    pub transition: NetSource,
    /// Source-skeleton rotations in the blob: `Some(true)` required, `Some(false)` left
    /// out, `None` kept when every source has them on one shared hierarchy.
    pub rotations: Option<bool>,
    /// Keep every take at the height it was recorded at, instead of moving each onto one
    /// floor ([`ingest::floor`]).
    pub keep_heights: bool,
    /// Map every take onto the canonical joints with this instead of a built-in table
    /// (rigs the tables do not know; `mograph build --joint-map`).
    pub joint_map: Option<std::sync::Arc<ingest::JointMap>>,
}

/// Where the blob's transition network comes from (restore blends jumps without one).
#[derive(Clone, Debug, Default)]
pub enum NetSource {
    /// No network.
    #[default]
    None,
    /// An encoded `TRANSITION_NET` section (`mograph train-transitions --out`, or a blob's).
    Section(Vec<u8>),
    /// Train one on the loaded takes (needs the `train` feature).
    Train(TrainOptions),
    /// Train when the database has at least [`AUTO_TRAIN_MIN_FRAMES`] frames and
    /// [`AUTO_TRAIN_MIN_TAKES`] takes (and the `train` feature is built in), else none.
    Auto(TrainOptions),
}

/// Smallest database [`NetSource::Auto`] trains on: about 17 minutes at 30 fps, enough
/// windows for the default network not to overfit (the bundled 22k frames are not).
pub const AUTO_TRAIN_MIN_FRAMES: usize = 30_000;
/// Fewest takes [`NetSource::Auto`] trains on: validation holds out every 8th take.
pub const AUTO_TRAIN_MIN_TAKES: usize = 16;

/// What the build's network is and what it measured.
#[derive(Clone, Debug)]
pub struct NetSummary {
    /// Encoded section bytes.
    pub section_bytes: usize,
    /// The network's shape.
    pub shape: mograph_runtime::transition::NetShape,
    /// Trained in this build: validation figures (float and int8 on the validation takes).
    pub validation: Option<crate::transition::EvalReport>,
    /// Training wall time, seconds (0 when not trained here).
    pub train_seconds: f64,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            fps: None,
            graph: GraphOptions::default(),
            skip_bad: false,
            index: Some(IndexOptions::default()),
            transition: NetSource::None,
            rotations: None,
            keep_heights: false,
            joint_map: None,
        }
    }
}

/// The loaded, canonical database: every take's positions back to back.
pub struct LoadedDatabase {
    /// Frame rate.
    pub fps: f32,
    /// Canonical joint count.
    pub joints: usize,
    /// Global positions, frame-major.
    pub positions: Vec<[f32; 3]>,
    /// (name, frames) per take.
    pub sequences: Vec<(String, usize)>,
    /// Malformed files passed over (only with `skip_bad`).
    pub bad: Vec<IngestError>,
    /// Non-motion files passed over, with the reason.
    pub skipped: Vec<(PathBuf, String)>,
    /// Local rotations on the source skeleton, frame for frame with `positions`.
    pub rotations: Option<crate::blob::SourceRotations>,
    /// Why there are no rotations, when they were not turned off.
    pub rotations_note: Option<String>,
    /// The height every take's standing ankles were moved to
    /// ([`ingest::floor::ANKLE_FLOOR_HEIGHT`]); `None` with `keep_heights`.
    pub floor_height: Option<f32>,
    /// Which tables mapped the takes onto the canonical joints, with how many takes each.
    pub mappings: Vec<(&'static str, usize)>,
}

impl LoadedDatabase {
    /// The takes whose index `keep` accepts, in order (for train/test splits).
    pub fn subset(&self, keep: impl Fn(usize) -> bool) -> LoadedDatabase {
        let mut positions = Vec::new();
        let mut sequences = Vec::new();
        let mut start = 0;
        for (i, (name, len)) in self.sequences.iter().enumerate() {
            if keep(i) {
                positions.extend_from_slice(
                    &self.positions[start * self.joints..(start + len) * self.joints],
                );
                sequences.push((name.clone(), *len));
            }
            start += len;
        }
        let lens: Vec<usize> = self.sequences.iter().map(|s| s.1).collect();
        LoadedDatabase {
            fps: self.fps,
            joints: self.joints,
            positions,
            sequences,
            bad: Vec::new(),
            skipped: Vec::new(),
            rotations: self
                .rotations
                .as_ref()
                .map(|r| crate::rotations::subset(r, &lens, &keep)),
            rotations_note: self.rotations_note.clone(),
            floor_height: self.floor_height,
            mappings: self.mappings.clone(),
        }
    }

    /// Frames of take `i`, frame-major.
    pub fn take(&self, i: usize) -> &[[f32; 3]] {
        let start: usize = self.sequences[..i].iter().map(|s| s.1).sum();
        let len = self.sequences[i].1;
        &self.positions[start * self.joints..(start + len) * self.joints]
    }

    /// Frame ranges for the graph builder.
    pub fn ranges(&self) -> Vec<SeqRange> {
        let mut start = 0;
        self.sequences
            .iter()
            .map(|(_, len)| {
                let r = SeqRange { start, len: *len };
                start += len;
                r
            })
            .collect()
    }
}

/// A sequence name: the file path relative to the input it was found under, or its stem.
fn take_name(m: &Motion) -> String {
    let s = m.source.to_string_lossy();
    s.trim_end_matches(".gz").to_string()
}

/// Replaces every `@list.txt` argument with the paths it lists (one per line, relative to
/// the list's folder; blank lines and `#` comments ignored).
pub fn expand_lists(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        let s = p.to_string_lossy();
        let Some(list) = s.strip_prefix('@') else {
            out.push(p.clone());
            continue;
        };
        let list = PathBuf::from(list);
        let text = std::fs::read_to_string(&list)
            .with_context(|| format!("cannot read file list {}", list.display()))?;
        let base = list.parent().map(PathBuf::from).unwrap_or_default();
        for line in text.lines().map(str::trim) {
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let q = PathBuf::from(line);
            out.push(if q.is_absolute() { q } else { base.join(q) });
        }
    }
    Ok(out)
}

fn snap_fps(fps: f32) -> f32 {
    if (fps - fps.round()).abs() < 1e-4 * fps {
        fps.round()
    } else {
        fps
    }
}

/// Reads every input, maps it to the canonical skeleton, and concatenates the takes.
pub fn load(inputs: &[PathBuf], opts: &BuildOptions) -> anyhow::Result<LoadedDatabase> {
    let inputs = expand_lists(inputs)?;
    if inputs.is_empty() {
        bail!("no input files or folders given");
    }
    for p in &inputs {
        if !p.exists() {
            bail!("{}: no such file or folder", p.display());
        }
    }
    let bar = crate::progress::bar(0, "reading mocap");
    let scan = ingest::scan_with_progress(
        &inputs,
        &LoadOptions {
            fps: opts.fps,
            joint_map: opts.joint_map.clone(),
            ..Default::default()
        },
        Some(&|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }),
    );
    bar.finish_and_clear();
    let mut bad = scan.errors;
    let mut motions = Vec::with_capacity(scan.motions.len());
    let mut sources = Vec::with_capacity(scan.motions.len());
    let mut mappings: Vec<(&'static str, usize)> = Vec::new();
    for mut m in scan.motions {
        let c = if opts.keep_heights {
            canonical::to_canonical(&m)
        } else {
            ingest::floor::to_canonical_on_floor(&mut m)
        };
        match c {
            Ok(c) => {
                let name = canonical::mapping_name(&m).unwrap_or("?");
                match mappings.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, count)) => *count += 1,
                    None => mappings.push((name, 1)),
                }
                motions.push(c);
                sources.push(m);
            }
            Err(e) => bad.push(e),
        }
    }
    if !bad.is_empty() && !opts.skip_bad {
        // One line however many files are bad (the CLI prints errors as one line): the
        // first few in full, then a count; `--skip-bad` lists every one.
        const SHOWN: usize = 3;
        let mut list: Vec<String> = bad.iter().take(SHOWN).map(|e| e.to_string()).collect();
        if bad.len() > SHOWN {
            list.push(format!("and {} more", bad.len() - SHOWN));
        }
        let them = if bad.len() == 1 { "it" } else { "them" };
        bail!(
            "{} malformed motion file{}: {} (pass --skip-bad to build without {them})",
            bad.len(),
            if bad.len() == 1 { "" } else { "s" },
            list.join("; ")
        );
    }
    if motions.is_empty() {
        // With --skip-bad every file may have been malformed: say so, and why the first was.
        let bad_note = match bad.first() {
            Some(first) => format!("{} malformed, the first: {first}; ", bad.len()),
            None => String::new(),
        };
        bail!(
            "no motion data found in {} ({bad_note}{} non-motion files passed over)",
            inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            scan.skipped.len()
        );
    }
    // BVH frame times are printed with few digits (0.0333333 s): snap near-integer rates.
    let fps = snap_fps(motions[0].fps);
    if let Some(other) = motions
        .iter()
        .find(|m| (snap_fps(m.fps) - fps).abs() > 1e-3)
    {
        bail!(
            "sources have different frame rates ({} has {} fps, {} has {} fps): pass --fps to resample them to one rate",
            motions[0].source.display(),
            fps,
            other.source.display(),
            other.fps
        );
    }
    let joints = canonical::JOINTS.len();
    let mut positions = Vec::new();
    let mut sequences = Vec::new();
    let mut kept = Vec::new();
    for (m, src) in motions.into_iter().zip(&sources) {
        if m.frames() == 0 {
            continue;
        }
        sequences.push((take_name(&m), m.frames()));
        positions.extend_from_slice(&m.positions);
        kept.push(src);
    }
    let (rotations, rotations_note) = match opts.rotations {
        Some(false) => (None, None),
        ask => match crate::rotations::collect(&kept) {
            Ok(r) => (Some(r), None),
            Err(why) if ask == Some(true) => bail!("--rotations: {why}"),
            Err(why) => (None, Some(why)),
        },
    };
    Ok(LoadedDatabase {
        fps,
        joints,
        positions,
        sequences,
        bad,
        skipped: scan.skipped,
        rotations,
        rotations_note,
        floor_height: (!opts.keep_heights).then_some(ingest::floor::ANKLE_FLOOR_HEIGHT),
        mappings,
    })
}

/// What a build produced, for the summary.
pub struct BuildReport {
    /// The blob bytes.
    pub blob: Vec<u8>,
    /// The database it was built from.
    pub db: LoadedDatabase,
    /// The graph.
    pub graph: graph::Graph,
    /// Seconds spent per step.
    pub timings: Vec<(&'static str, f64)>,
    /// The SCC fraction the knee rule was raised to.
    pub graph_min_scc: f32,
    /// Whether k was given by the user.
    pub transitions_asked: bool,
    /// The transition network, when the blob has one.
    pub net: Option<NetSummary>,
    /// Why a [`NetSource::Auto`] build has no network, when it has none.
    pub net_skipped: Option<String>,
}

/// An encoded network section and what it is.
type EncodedNet = (Vec<u8>, NetSummary);

/// Makes (or reads) the transition network `source` asks for (or why `Auto` made none).
fn transition_net(
    db: &LoadedDatabase,
    source: &NetSource,
) -> anyhow::Result<(Option<EncodedNet>, Option<String>)> {
    let frames = db.positions.len() / db.joints.max(1);
    let train = match source {
        NetSource::None => return Ok((None, None)),
        NetSource::Section(bytes) => {
            let net = mograph_runtime::transition::TransitionNet::parse(bytes)
                .map_err(|e| anyhow::anyhow!("the transition network file is not valid: {e}"))?;
            anyhow::ensure!(
                net.joints() == db.joints,
                "the transition network has {} joints, the database {}",
                net.joints(),
                db.joints
            );
            let summary = NetSummary {
                section_bytes: bytes.len(),
                shape: net.shape(),
                validation: None,
                train_seconds: 0.0,
            };
            return Ok((Some((bytes.clone(), summary)), None));
        }
        NetSource::Auto(o) => {
            if !cfg!(feature = "train") {
                return Ok((
                    None,
                    Some("this mograph was built without the `train` feature".into()),
                ));
            }
            if frames < AUTO_TRAIN_MIN_FRAMES || db.sequences.len() < AUTO_TRAIN_MIN_TAKES {
                return Ok((
                    None,
                    Some(format!(
                        "{frames} frames in {} takes is below the automatic threshold ({AUTO_TRAIN_MIN_FRAMES} frames, {AUTO_TRAIN_MIN_TAKES} takes); pass --train-transitions to train anyway",
                        db.sequences.len()
                    )),
                ));
            }
            o
        }
        NetSource::Train(o) => o,
    };
    train_net(db, train).map(|n| (Some(n), None))
}

#[cfg(not(feature = "train"))]
fn train_net(_: &LoadedDatabase, _: &TrainOptions) -> anyhow::Result<(Vec<u8>, NetSummary)> {
    bail!("training the transition network needs mograph built with the `train` feature")
}

#[cfg(feature = "train")]
fn train_net(db: &LoadedDatabase, o: &TrainOptions) -> anyhow::Result<(Vec<u8>, NetSummary)> {
    use crate::transition;
    let trained = transition::train(&db.positions, &db.sequences, db.joints, o)
        .context("training the transition network")?;
    // The validation takes training held out (the same split), float against int8; the
    // int8 rounding is calibrated on windows of the training takes only.
    let val =
        transition::split_by_sequence(&db.positions, &db.sequences, db.joints, o.val_every.max(2));
    let calib = transition::calibration_coefs(
        &trained.net,
        &val.train_positions,
        &val.train_sequences,
        db.joints,
        2048,
    );
    let q = if calib.is_empty() {
        transition::quantize_float(&trained.net)
    } else {
        transition::quantize_calibrated(&trained.net, &calib, &transition::CalibOptions::default())
    };
    let bytes = transition::encode_section(&q);
    let validation = transition::evaluate(
        &trained.net,
        &q,
        &val.test_positions,
        &val.test_sequences,
        db.joints,
        o.stride,
    )
    .context("evaluating the transition network on its validation takes")?;
    let summary = NetSummary {
        section_bytes: bytes.len(),
        shape: trained.net.shape,
        validation: Some(validation),
        train_seconds: trained.report.seconds,
    };
    Ok((bytes, summary))
}

/// Builds the graph and encodes the blob for an already loaded database.
pub fn build_from(db: LoadedDatabase, opts: &BuildOptions) -> anyhow::Result<BuildReport> {
    let mut timings = Vec::new();
    let t = Instant::now();
    let ranges = db.ranges();
    let g = graph::build_graph(
        &Database {
            joints: db.joints,
            fps: db.fps,
            positions: &db.positions,
            sequences: &ranges,
        },
        &opts.graph,
    )
    .context("building the motion graph")?;
    timings.push(("graph", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let index = match &opts.index {
        Some(o) => {
            // A cluster per 256 frames at most: tiny databases would otherwise carry more
            // projection matrices than poses.
            let frames = db.positions.len() / db.joints.max(1);
            let o = IndexOptions {
                clusters: o.clusters.min((frames / 256).max(1)),
                ..o.clone()
            };
            Some(
                build_index(&db.positions, db.joints, &o)
                    .context("building the pose-search index")?,
            )
        }
        None => None,
    };
    timings.push(("index", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let (net, net_skipped) = transition_net(&db, &opts.transition)?;
    timings.push(("transitions", t.elapsed().as_secs_f64()));
    let report_row = net.as_ref().and_then(|(_, s)| {
        s.validation.as_ref().map(|v| {
            [
                v.windows as f32,
                v.linear as f32,
                v.float as f32,
                v.int8 as f32,
                s.train_seconds as f32,
            ]
        })
    });

    let t = Instant::now();
    let names: Vec<String> = canonical::JOINTS.iter().map(|s| s.to_string()).collect();
    let kinds: Vec<u8> = g
        .edge_kinds
        .iter()
        .map(|k| match k {
            EdgeKind::Sequence => edge_kind::SEQUENCE,
            EdgeKind::Transition => edge_kind::TRANSITION,
        })
        .collect();
    let curve: Vec<f32> = g.penalty_curve.iter().map(|v| *v as f32).collect();
    let blob = BlobContents {
        fps: db.fps,
        joint_names: &names,
        parents: &canonical::PARENTS,
        sequences: &db.sequences,
        positions: &db.positions,
        stride: opts.graph.stride,
        node_frames: &g.node_frame,
        edge_offsets: &g.edge_offsets,
        edge_targets: &g.edge_targets,
        edge_kinds: &kinds,
        edge_costs: &g.edge_costs,
        transition_nodes: g.transition_nodes.len() as u32,
        largest_scc_nodes: g.largest_scc_nodes as u32,
        penalty_curve: &curve,
        pose_norm: g.pose_norm,
        motion_norm: g.motion_norm,
        index: index.as_ref(),
        arena: &[],
        transition_net: net.as_ref().map(|(b, _)| b.as_slice()),
        transition_report: report_row,
        rotations: db.rotations.as_ref(),
        floor_height: db.floor_height,
    }
    .encode()?;
    timings.push(("encode", t.elapsed().as_secs_f64()));
    Ok(BuildReport {
        blob,
        db,
        graph: g,
        timings,
        graph_min_scc: opts.graph.min_scc,
        transitions_asked: opts.graph.transitions.is_some(),
        net: net.map(|(_, s)| s),
        net_skipped,
    })
}

/// Loads, builds and encodes.
pub fn build(inputs: &[PathBuf], opts: &BuildOptions) -> anyhow::Result<BuildReport> {
    let t = Instant::now();
    let db = load(inputs, opts)?;
    let load_s = t.elapsed().as_secs_f64();
    let mut r = build_from(db, opts)?;
    r.timings.insert(0, ("load", load_s));
    Ok(r)
}
