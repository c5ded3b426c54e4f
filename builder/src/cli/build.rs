//! `mograph build INPUT... --out graph.mgb`

use crate::graph::GraphOptions;
use crate::index::IndexOptions;
use crate::pipeline::{self, BuildOptions, NetSource};
use crate::transition::TrainOptions;
use anyhow::Context;
use clap::Args;
use mograph_runtime::blob::SectionKind;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `mograph build`.
#[derive(Args, Debug)]
pub struct BuildArgs {
    /// Motion files or folders (searched recursively; formats recognized by content).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output blob.
    #[arg(long, short, default_value = "graph.mgb")]
    pub out: PathBuf,
    /// Resample every source to this frame rate (default: keep the source rate).
    #[arg(long)]
    pub fps: Option<f32>,
    /// Frames between graph nodes (the paper's I).
    #[arg(long, default_value_t = 20)]
    pub stride: usize,
    /// Number of transition nodes to select (default: the knee of the penalty-reduction curve).
    #[arg(long)]
    pub transitions: Option<usize>,
    /// Nearest neighbours each transition node links to.
    #[arg(long, default_value_t = 5)]
    pub knn: usize,
    /// With the knee rule, raise k until the largest component a search can walk holds this
    /// fraction of what linking every node would connect (0 keeps the plain knee).
    #[arg(long, default_value_t = 0.9)]
    pub min_scc: f32,
    /// Build past malformed files (each is still reported).
    #[arg(long)]
    pub skip_bad: bool,
    /// Pose-search clusters (spectral clustering).
    #[arg(long, default_value_t = 80)]
    pub clusters: usize,
    /// ITQ code length in bits (1..=128; more than 64 stores two `u64` words per frame).
    #[arg(long, default_value_t = 48)]
    pub code_bits: usize,
    /// Leave out the pose-search index (queries then use exact search).
    #[arg(long)]
    pub no_index: bool,
    /// Train the transition network on these takes. Without this flag (and without
    /// `--transition-net` or `--no-transition-net`) it is trained when the database has at
    /// least 30,000 frames in 16 takes.
    #[arg(long, conflicts_with_all = ["transition_net", "no_transition_net"])]
    pub train_transitions: bool,
    /// Embed this encoded transition network (a `.mgtn` section, see `--save-transition-net`).
    #[arg(long, value_name = "FILE.mgtn", conflicts_with = "no_transition_net")]
    pub transition_net: Option<PathBuf>,
    /// Build without a transition network (restore then blends every jump).
    #[arg(long)]
    pub no_transition_net: bool,
    /// Training time budget in minutes (the best weights so far are kept).
    #[arg(long, default_value_t = 9.0)]
    pub train_minutes: f64,
    /// Also write the blob's transition network section to this file.
    #[arg(long, value_name = "FILE.mgtn")]
    pub save_transition_net: Option<PathBuf>,
    /// Require the source-skeleton rotations section (default: kept when every source
    /// has rotation channels on one shared hierarchy).
    #[arg(long, conflicts_with = "no_rotations")]
    pub rotations: bool,
    /// Leave out the rotations section.
    #[arg(long)]
    pub no_rotations: bool,
    /// Keep each take at the height it was recorded at (default: every take is raised or
    /// lowered so its standing ankles are 10 cm up; see the README, "One floor").
    #[arg(long)]
    pub keep_heights: bool,
    /// Map the takes onto the canonical joints with this file (`Canonical = SourceJoint`
    /// lines) instead of a built-in table: for rigs the tables do not know (README, "Your
    /// own rig").
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
}

impl BuildArgs {
    /// The pipeline options these arguments ask for (`--transition-net` is read by [`run`]).
    pub fn options(&self) -> anyhow::Result<BuildOptions> {
        let train = TrainOptions {
            time_budget: Some(Duration::from_secs_f64(self.train_minutes.max(0.0) * 60.0)),
            ..TrainOptions::default()
        };
        let transition = if self.no_transition_net {
            NetSource::None
        } else if self.train_transitions {
            NetSource::Train(train)
        } else {
            NetSource::Auto(train)
        };
        let joint_map = match &self.joint_map {
            Some(p) => Some(std::sync::Arc::new(crate::ingest::JointMap::read(p)?)),
            None => None,
        };
        Ok(BuildOptions {
            transition,
            fps: self.fps,
            graph: GraphOptions {
                stride: self.stride,
                transitions: self.transitions,
                knn: self.knn,
                min_scc: self.min_scc,
                ..GraphOptions::default()
            },
            skip_bad: self.skip_bad,
            index: (!self.no_index).then(|| IndexOptions {
                clusters: self.clusters,
                code_bits: self.code_bits,
                ..IndexOptions::default()
            }),
            rotations: match (self.rotations, self.no_rotations) {
                (true, _) => Some(true),
                (_, true) => Some(false),
                _ => None,
            },
            keep_heights: self.keep_heights,
            joint_map,
        })
    }
}

/// Runs `mograph build`.
pub fn run(args: BuildArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.stride > 0, "--stride must be at least 1");
    anyhow::ensure!(args.knn > 0, "--knn must be at least 1");
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.min_scc),
        "--min-scc must be in [0, 1]"
    );
    anyhow::ensure!(
        (1..=128).contains(&args.code_bits),
        "--code-bits must be 1..=128"
    );
    anyhow::ensure!(
        (1..=4096).contains(&args.clusters),
        "--clusters must be 1..=4096"
    );
    if let Some(f) = args.fps {
        anyhow::ensure!(
            f.is_finite() && f > 0.0 && f <= 1000.0,
            "--fps must be in (0, 1000]"
        );
    }
    anyhow::ensure!(
        args.train_minutes.is_finite() && args.train_minutes > 0.0,
        "--train-minutes must be positive"
    );
    let mut options = args.options()?;
    // A build can take minutes: find out now, not after it, if its files cannot be written.
    for p in std::iter::once(&args.out).chain(&args.save_transition_net) {
        crate::atomic::check_writable(p)?;
    }
    if let Some(p) = &args.transition_net {
        let bytes = std::fs::read(p)
            .with_context(|| format!("reading the transition network {}", p.display()))?;
        options.transition = NetSource::Section(bytes);
    }
    let report = pipeline::build(&args.inputs, &options)?;
    if let Some(p) = &args.save_transition_net {
        let blob = mograph_runtime::Blob::open(&report.blob).map_err(|e| anyhow::anyhow!("{e}"))?;
        let net = section_bytes(&report.blob, &blob, SectionKind::TRANSITION_NET)
            .context("--save-transition-net: the blob has no transition network")?;
        crate::atomic::write(p, net)?;
    }
    crate::atomic::write(&args.out, &report.blob)?;
    print_report(&report);
    if let Some(p) = &args.save_transition_net {
        println!("wrote {}", p.display());
    }
    println!("wrote {} ({} bytes)", args.out.display(), report.blob.len());
    Ok(())
}

/// The bytes of one section of an opened blob.
fn section_bytes<'a>(
    bytes: &'a [u8],
    blob: &mograph_runtime::Blob,
    kind: SectionKind,
) -> Option<&'a [u8]> {
    let s = blob.header().sections.iter().find(|s| s.kind == kind)?;
    bytes.get(s.offset as usize..(s.offset as usize).checked_add(s.len as usize)?)
}

/// Prints what was read and what was built.
pub fn print_report(r: &pipeline::BuildReport) {
    for e in &r.db.bad {
        eprintln!("skipped malformed file: {e}");
    }
    let frames = r.db.positions.len() / r.db.joints.max(1);
    println!(
        "read {} takes, {} frames at {} fps ({:.1} min); passed over {} non-motion files, {} malformed",
        r.db.sequences.len(),
        frames,
        r.db.fps,
        frames as f32 / r.db.fps / 60.0,
        r.db.skipped.len(),
        r.db.bad.len()
    );
    let mapped: Vec<String> =
        r.db.mappings
            .iter()
            .map(|(name, n)| format!("{name} ({n} take{})", if *n == 1 { "" } else { "s" }))
            .collect();
    println!("canonical joints from: {}", mapped.join(", "));
    match (&r.db.rotations, &r.db.rotations_note) {
        (Some(rot), _) => println!(
            "rotations: {} source joints, 6 bytes per joint per frame, {} rest-offset set{}",
            rot.joints(),
            rot.offsets.len(),
            if rot.offsets.len() == 1 { "" } else { "s" }
        ),
        (None, Some(why)) => println!("no rotations section: {why}"),
        (None, None) => {}
    }
    let g = &r.graph;
    let transition_edges = g
        .edge_kinds
        .iter()
        .filter(|k| **k == crate::graph::EdgeKind::Transition)
        .count();
    println!(
        "graph: {} nodes, {} edges ({} transitions from {} transition nodes, k {}), largest SCC a search can walk {} nodes ({:.1}%)",
        g.node_frame.len(),
        g.edge_targets.len(),
        transition_edges,
        g.transition_nodes.len(),
        match g.knee_k {
            _ if r.transitions_asked => format!("{} as asked", g.chosen_k),
            Some(k) if g.chosen_k == k => format!("{k} from the knee rule"),
            Some(k) if g.chosen_k > k => format!(
                "{} = knee {k} raised until the walkable SCC holds {:.0}% of its most",
                g.chosen_k,
                100.0 * r.graph_min_scc
            ),
            _ => format!("{} as asked", g.chosen_k),
        },
        g.largest_scc_nodes,
        100.0 * g.largest_scc_nodes as f64 / g.node_frame.len().max(1) as f64
    );
    let t: Vec<String> = r
        .timings
        .iter()
        .map(|(k, s)| format!("{k} {s:.2}s"))
        .collect();
    match (&r.net, &r.net_skipped) {
        (Some(n), _) => {
            let s = n.shape;
            print!(
                "transition network: {} bytes; {} joints, context {}, gap {}, {} DCT coefficients, hidden {}, {} blocks",
                n.section_bytes, s.joints, s.context, s.missing, s.dct_keep, s.hidden, s.blocks
            );
            match &n.validation {
                Some(v) => println!(
                    "; trained in {:.0} s; validation ({} windows of {} held-out takes): linear {:.2} mm, float {:.2} mm, int8 {:.2} mm",
                    n.train_seconds,
                    v.windows,
                    v.sequences,
                    1e3 * v.linear,
                    1e3 * v.float,
                    1e3 * v.int8
                ),
                None => println!(" (from a file)"),
            }
        }
        (None, Some(why)) => println!("transition network: none ({why}); jumps are blended"),
        (None, None) => println!("transition network: none; jumps are blended"),
    }
    println!(
        "blob: {} bytes ({:.1} bytes per frame); time: {}",
        r.blob.len(),
        r.blob.len() as f64 / frames.max(1) as f64,
        t.join(", ")
    );
}
