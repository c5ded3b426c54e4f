//! `mograph complete --graph G --from FILE@FRAME --to FILE@FRAME --seconds S -k K [--out OUT]`

use crate::cli::inspect::read_blob;
use crate::cli::RestoreArgs;
use crate::output::{self, QueryJson, SearchOptionsJson};
use crate::query::{self, FrameRef};
use clap::Args;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::{CompletionOptions, SearchMode};
use mograph_runtime::Blob;
use std::path::PathBuf;

/// Arguments of `mograph complete`.
#[derive(Args, Debug)]
pub struct CompleteArgs {
    /// The graph blob.
    #[arg(long)]
    pub graph: PathBuf,
    /// Start pose, FILE@FRAME.
    #[arg(long)]
    pub from: FrameRef,
    /// End pose, FILE@FRAME.
    #[arg(long)]
    pub to: FrameRef,
    /// Duration in seconds.
    #[arg(long)]
    pub seconds: f32,
    /// Results wanted.
    #[arg(short, long, default_value_t = 5)]
    pub k: usize,
    /// Most jumps per result (J).
    #[arg(long, default_value_t = 6)]
    pub jumps: u8,
    /// Beam width (Q).
    #[arg(long, default_value_t = 1000)]
    pub beam: u16,
    /// Exact pose search for the start and end candidates.
    #[arg(long)]
    pub exact: bool,
    /// Cost per metre that the database's ankles slide along the floor in the frames a
    /// result plays (0: off). Prefers clean contacts over the closest match; docs/foot-slide.md.
    #[arg(long, default_value_t = 0.0)]
    pub slide_weight: f32,
    /// Meet the end pose where it stands and the way it faces (the file's own placement),
    /// bending the whole motion onto it; by default its posture is met where the motion
    /// arrives.
    #[arg(long)]
    pub place_end: bool,
    /// Cost per metre that a path would land from the end pose as given (default 2 with
    /// `--place-end`, else 0).
    #[arg(long)]
    pub placement_weight: Option<f32>,
    /// Output file (.json, .csv, or .bvh / .glb: one file per result, needs a blob with rotations).
    /// Without it the results are only summarized on the terminal.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Map pose files of a rig no built-in table knows onto the canonical joints (the
    /// `--joint-map` the graph was built with).
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
    /// How results are restored (transition, foot lock).
    // Last: clap lists the flattened flags under their own heading.
    #[command(flatten)]
    pub restore: RestoreArgs,
}

/// Frames for `seconds` at `fps`, first and last included.
pub fn frames_for(seconds: f32, fps: f32) -> anyhow::Result<u32> {
    anyhow::ensure!(
        seconds.is_finite() && seconds > 0.0 && seconds <= 600.0,
        "--seconds must be in (0, 600]"
    );
    Ok(((seconds * fps).round() as u32 + 1).max(2))
}

/// Runs `mograph complete`.
pub fn run(a: CompleteArgs) -> anyhow::Result<()> {
    anyhow::ensure!((1..=1000).contains(&a.k), "-k must be 1..=1000");
    let bytes = read_blob(&a.graph)?;
    let blob = Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    output::check_out(a.out.as_deref(), &blob)?;
    let frames = frames_for(a.seconds, blob.fps())?;
    // 600 s at 120 fps is one frame more than the runtime takes.
    let most = mograph_runtime::search::complete::MAX_FRAMES;
    anyhow::ensure!(
        frames <= most,
        "--seconds {} is {frames} frames at {} fps, and a completion has at most {most}",
        a.seconds,
        blob.fps()
    );
    let map = query::read_joint_map(a.joint_map.as_deref())?;
    let start = query::load_frames(&a.from, &blob, 1, map.as_ref())?;
    let end = query::load_frames(&a.to, &blob, 1, map.as_ref())?;
    let options = CompletionOptions {
        max_jumps: a.jumps,
        beam: a.beam,
        search: if a.exact || blob.index().is_none() {
            SearchMode::Exact
        } else {
            SearchMode::DEFAULT_HASHED
        },
        slide_weight: a.slide_weight,
        placement_weight: query::placement_weight(a.place_end, a.placement_weight),
        ..Default::default()
    };
    // Rotations of the query poses, when their files are on the blob's source skeleton.
    let start_rot = query::load_rotations(&blob, &a.from);
    let end_rot = query::load_rotations(&blob, &a.to);
    let restore = RestoreOptions {
        place_end: a.place_end,
        ..a.restore.options()
    };
    let motions = query::complete_with(
        &blob,
        &start,
        &end,
        frames,
        a.k,
        options,
        restore,
        start_rot.as_deref(),
        end_rot.as_deref(),
    )?;
    if motions.is_empty() {
        anyhow::bail!(
            "no path of {} s (±{:.0}% speed) connects these poses within {} jumps and a beam of {}; \
             try more --jumps, a wider --beam (long completions between unrelated poses find \
             more with 4000) or another duration",
            a.seconds,
            options.speed_tolerance * 100.0,
            a.jumps,
            a.beam
        );
    }
    for (i, m) in motions.iter().enumerate() {
        println!("result {}: {}", i + 1, m.summary(frames));
    }
    let doc = output::to_json(
        &blob,
        QueryJson {
            kind: "complete".into(),
            start,
            end: Some(end),
            frames: frames as usize,
            options: SearchOptionsJson::Completion(options),
            restore,
        },
        &motions,
    );
    output::write_or_say(a.out.as_deref(), &blob, &doc, &motions)
}
