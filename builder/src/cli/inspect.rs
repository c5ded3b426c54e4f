//! `mograph inspect graph.mgb [--json]`

use anyhow::Context;
use clap::Args;
use mograph_runtime::{blob::edge_kind, Blob};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `mograph inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The blob.
    pub graph: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also list every take: its name (what `FILE@FRAME` may name instead of a file), frames
    /// and seconds. The JSON always has them.
    #[arg(long)]
    pub takes: bool,
}

/// One take of the database, as `inspect` lists it.
#[derive(Serialize, Debug)]
pub struct TakeInfo {
    /// Its name: the file it was built from, as given to `build`.
    pub name: String,
    /// Frames at the graph's rate.
    pub frames: u32,
}

/// What `inspect --json` prints.
#[derive(Serialize, Debug)]
pub struct Summary {
    /// Frames in the database.
    pub frames: u32,
    /// Frames per second.
    pub fps: f32,
    /// Joints per pose.
    pub joints: u16,
    /// Graph nodes.
    pub nodes: u32,
    /// All edges.
    pub edges: u32,
    /// Takes.
    pub sequences: u32,
    /// Nodes chosen as transition nodes.
    pub transition_nodes: u32,
    /// Edges of kind transition.
    pub transition_edges: usize,
    /// Nodes in the largest strongly connected component a search can walk (README,
    /// *walkable SCC*): what `build` prints.
    pub largest_scc_nodes: u32,
    /// Blob size.
    pub bytes: usize,
    /// Bytes per database frame.
    pub bytes_per_frame: f64,
    /// Position quantization step in millimetres.
    pub pose_step_mm: f32,
    /// Pose-search clusters.
    pub clusters: u16,
    /// ITQ code bits.
    pub code_bits: u8,
    /// Size of each section.
    pub bytes_by_section: BTreeMap<String, u32>,
    /// The penalty-reduction curve of transition selection (the paper's Figure 3): F(A_k)
    /// after each greedy pick, normalized by its final value, sampled at up to 20 points
    /// as `[k, F(A_k) / F(A_max)]`.
    pub penalty_curve: Vec<(usize, f32)>,
    /// The transition network, when the blob has one.
    pub transition_net: Option<NetInfo>,
    /// Height (m) the takes' standing ankles were moved to; `None`: recorded heights kept.
    pub floor_height: Option<f32>,
    /// Every take, in database order.
    pub takes: Vec<TakeInfo>,
}

/// What `inspect` tells of the transition network.
#[derive(Serialize, Debug)]
pub struct NetInfo {
    /// Section bytes (int8 weights, f32 scales and biases).
    pub bytes: usize,
    /// Joints.
    pub joints: usize,
    /// Known frames on each side of the gap.
    pub context: usize,
    /// Frames in the gap.
    pub missing: usize,
    /// DCT coefficients kept.
    pub dct_keep: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Residual blocks.
    pub blocks: usize,
    /// Arena bytes one transition clip needs (besides its window).
    pub arena_bytes: usize,
    /// Validation windows the builder measured on (absent when the network came from a file).
    pub validation_windows: Option<usize>,
    /// Linear interpolation's error on them, mm (mean per joint over the gap frames).
    pub validation_linear_mm: Option<f32>,
    /// The float network's error, mm.
    pub validation_float_mm: Option<f32>,
    /// The int8 network's error, mm (what the runtime runs).
    pub validation_int8_mm: Option<f32>,
    /// Training wall time, seconds.
    pub train_seconds: Option<f32>,
}

fn net_info(blob: &Blob) -> Option<NetInfo> {
    let net = blob.transition_net()?;
    let s = net.shape();
    let r = blob.transition_report();
    Some(NetInfo {
        bytes: s.section_bytes(),
        joints: s.joints,
        context: s.context,
        missing: s.missing,
        dct_keep: s.dct_keep,
        hidden: s.hidden,
        blocks: s.blocks,
        arena_bytes: net.arena_bytes(),
        validation_windows: r.map(|r| r.windows as usize),
        validation_linear_mm: r.map(|r| 1e3 * r.linear),
        validation_float_mm: r.map(|r| 1e3 * r.float),
        validation_int8_mm: r.map(|r| 1e3 * r.int8),
        train_seconds: r.map(|r| r.train_seconds),
    })
}

/// Up to 20 evenly spaced points of the normalized penalty-reduction curve.
pub fn curve_points(blob: &Blob) -> Vec<(usize, f32)> {
    let c = blob.penalty_curve();
    let n = c.len();
    let last = c
        .get(n.saturating_sub(1))
        .unwrap_or(1.0)
        .max(f32::MIN_POSITIVE);
    let steps = n.min(20);
    (1..=steps)
        .filter_map(|i| {
            let k = (i * n).div_ceil(steps);
            c.get(k - 1).map(|v| (k, v / last))
        })
        .collect()
}

/// Summarizes an opened blob.
pub fn summary(blob: &Blob) -> Summary {
    let h = blob.header();
    let transition_edges = (0..blob.nodes() as u32)
        .flat_map(|n| blob.edges(n))
        .filter(|e| e.kind == edge_kind::TRANSITION)
        .count();
    Summary {
        frames: h.frames,
        fps: h.fps,
        joints: h.joints,
        nodes: h.nodes,
        edges: h.edges,
        sequences: h.sequences,
        transition_nodes: h.transition_nodes,
        transition_edges,
        largest_scc_nodes: h.largest_scc_nodes,
        bytes: blob.len(),
        bytes_per_frame: blob.len() as f64 / (h.frames.max(1)) as f64,
        pose_step_mm: h.pose_scale * 1000.0,
        clusters: h.clusters,
        code_bits: h.code_bits,
        bytes_by_section: blob
            .section_sizes()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        penalty_curve: curve_points(blob),
        transition_net: net_info(blob),
        floor_height: blob.floor_height(),
        takes: (0..blob.sequence_count())
            .filter_map(|s| {
                Some(TakeInfo {
                    name: blob.sequence_name(s)?.to_string(),
                    frames: blob.sequence(s)?.frames,
                })
            })
            .collect(),
    }
}

/// Reads and validates a blob file; the error names the file and what is wrong.
pub fn read_blob(path: &std::path::Path) -> anyhow::Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(bytes)
}

/// Runs `mograph inspect`.
pub fn run(args: InspectArgs) -> anyhow::Result<()> {
    let bytes = read_blob(&args.graph)?;
    let blob = Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let s = summary(&blob);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    println!("{}", args.graph.display());
    println!(
        "  {} frames at {} fps, {} joints, {} takes",
        s.frames, s.fps, s.joints, s.sequences
    );
    println!(
        "  graph: {} nodes, {} edges, {} transition nodes, {} transition edges, largest SCC a search can walk {} nodes ({:.1}%)",
        s.nodes,
        s.edges,
        s.transition_nodes,
        s.transition_edges,
        s.largest_scc_nodes,
        100.0 * s.largest_scc_nodes as f64 / s.nodes.max(1) as f64
    );
    if s.clusters > 0 {
        println!(
            "  pose search: {} clusters, {}-bit codes",
            s.clusters, s.code_bits
        );
    }
    println!(
        "  {} bytes ({:.1} per frame), pose step {:.4} mm",
        s.bytes, s.bytes_per_frame, s.pose_step_mm
    );
    if let Some(r) = blob.rotations() {
        let sk = r.skeleton();
        let animated: Vec<&str> = (0..sk.animated_joints())
            .filter_map(|k| sk.animated_joint(k).and_then(|j| sk.name(j)))
            .collect();
        println!(
            "  rotations: {} source joints (root {}), {} rest-offset set{}, 48-bit smallest-three, {} translation{} per frame{}",
            r.joints(),
            sk.name(0).unwrap_or("?"),
            sk.offset_sets(),
            if sk.offset_sets() == 1 { "" } else { "s" },
            r.translation_slots(),
            if r.translation_slots() == 1 { "" } else { "s" },
            if animated.is_empty() {
                String::new()
            } else {
                format!(" (animated: {})", animated.join(", "))
            }
        );
    }
    if !s.penalty_curve.is_empty() {
        let pts: Vec<String> = s
            .penalty_curve
            .iter()
            .map(|(k, v)| format!("{k}:{v:.3}"))
            .collect();
        println!(
            "  penalty reduction F(A_k)/F(A_max) by k: {}",
            pts.join(" ")
        );
    }
    match &s.transition_net {
        Some(n) => {
            println!(
                "  transition network: {} bytes, {} joints, context {}, gap {}, {} DCT coefficients, hidden {}, {} blocks; {} arena bytes per clip",
                n.bytes, n.joints, n.context, n.missing, n.dct_keep, n.hidden, n.blocks, n.arena_bytes
            );
            if let (Some(w), Some(l), Some(f), Some(q)) = (
                n.validation_windows,
                n.validation_linear_mm,
                n.validation_float_mm,
                n.validation_int8_mm,
            ) {
                println!(
                    "    validation ({w} windows): linear {l:.2} mm, float {f:.2} mm, int8 {q:.2} mm ({:+.1}% vs float, {:+.1}% vs linear); trained {:.0} s",
                    100.0 * (q / f - 1.0),
                    100.0 * (q / l - 1.0),
                    n.train_seconds.unwrap_or(0.0)
                );
            }
        }
        None => println!("  transition network: none (jumps are blended)"),
    }
    let legs: Vec<String> = blob
        .legs()
        .iter()
        .map(|l| {
            let name = |j: u16| blob.joint_name(j as usize).unwrap_or("?").to_string();
            format!(
                "{} -> {} -> {} (rest height {:.3} m)",
                name(l.hip),
                name(l.knee),
                name(l.ankle),
                l.rest_height
            )
        })
        .collect();
    if legs.is_empty() {
        println!("  foot locking: no leg chains (restore locks no feet)");
    } else {
        println!("  foot locking: {}", legs.join("; "));
    }
    match s.floor_height {
        Some(y) => println!(
            "  floor: every take moved so its standing ankles are at {y:.3} m (query files too)"
        ),
        None => println!("  floor: takes keep their recorded heights (built with --keep-heights)"),
    }
    for (k, v) in &s.bytes_by_section {
        println!("    {k:<16} {v:>10}");
    }
    if args.takes {
        println!("  takes (name, frames, seconds):");
        for t in &s.takes {
            println!(
                "    {}  {}  {:.2}",
                t.name,
                t.frames,
                t.frames as f32 / s.fps
            );
        }
    }
    Ok(())
}
