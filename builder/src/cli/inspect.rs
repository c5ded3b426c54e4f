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
    /// Nodes in the largest strongly connected component.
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
        "  graph: {} nodes, {} edges, {} transition nodes, {} transition edges, largest SCC {} nodes ({:.1}%)",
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
    for (k, v) in &s.bytes_by_section {
        println!("    {k:<16} {v:>10}");
    }
    Ok(())
}
