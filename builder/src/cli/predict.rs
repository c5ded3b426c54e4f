//! `mograph predict --graph G --history FILE@FRAME --seconds S -k K [--out OUT]`

use crate::cli::complete::frames_for;
use crate::cli::inspect::read_blob;
use crate::cli::{DiversityArgs, RestoreArgs};
use crate::output::{self, QueryJson, SearchOptionsJson};
use crate::query::{self, FrameRef};
use clap::Args;
use mograph_runtime::search::{PredictionOptions, SearchMode};
use mograph_runtime::Blob;
use std::path::PathBuf;

/// Arguments of `mograph predict`.
#[derive(Args, Debug)]
pub struct PredictArgs {
    /// The graph blob.
    #[arg(long)]
    pub graph: PathBuf,
    /// Observed frames: FILE@FRAME means the frames ending at FRAME.
    #[arg(long)]
    pub history: FrameRef,
    /// How many observed frames to use.
    #[arg(long, default_value_t = 10)]
    pub observed: usize,
    /// Seconds to predict.
    #[arg(long)]
    pub seconds: f32,
    /// Futures wanted.
    #[arg(short, long, default_value_t = 50)]
    pub k: usize,
    /// Most jumps per future (J).
    #[arg(long, default_value_t = 4)]
    pub jumps: u8,
    /// Exact pose search for the start candidates.
    #[arg(long)]
    pub exact: bool,
    /// Output file (.json, .csv, or .bvh / .glb: one file per result, needs a blob with rotations).
    /// Without it the results are only summarized on the terminal.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Map pose files of a rig no built-in table knows onto the canonical joints (the
    /// `--joint-map` the graph was built with).
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
    /// How results are restored (transition, foot lock).
    #[command(flatten)]
    pub restore: RestoreArgs,
    /// How far apart the K futures are picked.
    // Last: clap lists the flattened flags under their own heading, and a heading holds
    // every flag after it.
    #[command(flatten)]
    pub diversity: DiversityArgs,
}

/// Runs `mograph predict`.
pub fn run(a: PredictArgs) -> anyhow::Result<()> {
    anyhow::ensure!((1..=1000).contains(&a.k), "-k must be 1..=1000");
    anyhow::ensure!(
        (1..=1000).contains(&a.observed),
        "--observed must be 1..=1000"
    );
    let bytes = read_blob(&a.graph)?;
    let blob = Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    output::check_out(a.out.as_deref(), &blob)?;
    let horizon = frames_for(a.seconds, blob.fps())? - 1;
    let map = query::read_joint_map(a.joint_map.as_deref())?;
    let history = query::load_frames(&a.history, &blob, a.observed, map.as_ref())?;
    // A history ending near its take's start has fewer frames than asked for.
    let observed = history.len() / blob.joints().max(1);
    if observed < a.observed {
        eprintln!(
            "note: {} has {observed} frames up to frame {}; predicting from those, not {}",
            a.history.path.display(),
            a.history.frame,
            a.observed
        );
    }
    let options = a.diversity.apply(PredictionOptions {
        max_jumps: a.jumps,
        search: if a.exact || blob.index().is_none() {
            SearchMode::Exact
        } else {
            PredictionOptions::default().search
        },
        ..Default::default()
    });
    // The last observed frame's rotations, when its file is on the blob's source skeleton.
    let last_rot = query::load_rotations(&blob, &a.history);
    let restore = a.restore.options();
    let motions = query::predict_with(
        &blob,
        &history,
        horizon,
        a.k,
        options,
        restore,
        last_rot.as_deref(),
    )?;
    anyhow::ensure!(
        !motions.is_empty(),
        "no future of {} s found from this history",
        a.seconds
    );
    println!(
        "{} futures of {} frames (K asked: {})",
        motions.len(),
        horizon,
        a.k
    );
    const SHOWN: usize = 10;
    for (i, m) in motions.iter().take(SHOWN).enumerate() {
        println!("future {}: {}", i + 1, m.summary(horizon + 1));
    }
    if motions.len() > SHOWN {
        println!("({} more)", motions.len() - SHOWN);
    }
    let j = blob.joints();
    let doc = output::to_json(
        &blob,
        QueryJson {
            kind: "predict".into(),
            start: history[history.len() - j..].to_vec(),
            end: None,
            frames: horizon as usize + 1,
            options: SearchOptionsJson::Prediction { options, observed },
            restore,
        },
        &motions,
    );
    output::write_or_say(a.out.as_deref(), &blob, &doc, &motions)
}
