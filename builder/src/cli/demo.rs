//! `mograph demo`: the main job on the bundled data, no download needed.
//!
//! Builds a graph from four of the five bundled CMU takes, then asks it for a completion
//! and a prediction with poses from the fifth (a take the graph has never seen), writes
//! both as JSON and draws them (filmstrips and animations).

use crate::output::{self, QueryJson, SearchOptionsJson};
use crate::pipeline::{self, BuildOptions};
use crate::query;
use crate::render::Clip;
use anyhow::Context;
use clap::Args;
use mograph_runtime::restore::RestoreOptions;
use mograph_runtime::search::{CompletionOptions, PredictionOptions};
use mograph_runtime::Blob;
use std::path::PathBuf;

/// Arguments of `mograph demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Folder with the mocap to use (default: the bundled CMU BVH files).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Where to write the blob, results and previews.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// The bundled CMU data: next to the source tree, or `./data/cmu` when run elsewhere.
pub fn bundled_data() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/cmu");
    // Canonical, so take names in the results read `.../data/cmu/x.bvh`, not `builder/..`.
    if let Ok(here) = here.canonicalize() {
        here
    } else {
        PathBuf::from("data/cmu")
    }
}

/// The take the demo keeps out of its graph to take query poses from.
const HELD_OUT: &str = "131_02.bvh";

/// Runs `mograph demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let data = args.data.unwrap_or_else(bundled_data);
    let mut takes: Vec<PathBuf> = std::fs::read_dir(&data)
        .with_context(|| format!("cannot read {}", data.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    takes.sort();
    let held_out = takes
        .iter()
        .position(|p| p.ends_with(HELD_OUT))
        .map(|i| takes.remove(i))
        .or_else(|| takes.pop())
        .context("the demo needs at least two BVH takes")?;
    anyhow::ensure!(!takes.is_empty(), "the demo needs at least two BVH takes");

    crate::atomic::check_writable(&args.out.join("demo.mgb"))?;
    println!(
        "building a motion graph from {} takes in {}",
        takes.len(),
        data.display()
    );
    // The bundled takes are 120 fps; 30 fps is plenty for a graph and four times smaller.
    let opts = BuildOptions {
        fps: Some(30.0),
        ..BuildOptions::default()
    };
    let report = pipeline::build(&takes, &opts)?;
    let blob_path = args.out.join("demo.mgb");
    crate::atomic::write(&blob_path, &report.blob)?;
    super::build::print_report(&report);
    println!("wrote {}", blob_path.display());

    let blob = Blob::open(&report.blob).map_err(|e| anyhow::anyhow!("{e}"))?;
    let take = query::load_canonical(&held_out, &blob, None)?;
    let j = blob.joints();
    let frames_in_take = take.len() / j;
    let name = held_out.file_name().unwrap_or_default().to_string_lossy();

    // Completion: 4 seconds between two poses of the unseen take.
    let (a, b) = (frames_in_take / 5, frames_in_take / 5 + 120);
    let b = b.min(frames_in_take - 1);
    let start = &take[a * j..(a + 1) * j];
    let end = &take[b * j..(b + 1) * j];
    let frames = 121;
    let (options, restore) = (CompletionOptions::default(), RestoreOptions::default());
    let done = query::complete(&blob, start, end, frames, 5, options, restore)?;
    println!(
        "\ncompletion {name}@{a} -> {name}@{b} in {:.1} s: {} results",
        (frames - 1) as f32 / blob.fps(),
        done.len()
    );
    for (i, m) in done.iter().enumerate() {
        println!("  result {}: {}", i + 1, m.summary(frames));
    }
    let doc = output::to_json(
        &blob,
        QueryJson {
            kind: "complete".into(),
            start: start.to_vec(),
            end: Some(end.to_vec()),
            frames: frames as usize,
            options: SearchOptionsJson::Completion(options),
            restore,
        },
        &done,
    );
    let path = args.out.join("completion.json");
    output::write(&path, &doc)?;
    let mut wrote = vec!["completion.json"];
    if !doc.results.is_empty() {
        let clips = clips(&doc, 5);
        crate::render::filmstrip(&args.out.join("completion.png"), &clips, &doc.parents, 8)?;
        let fps = blob.fps();
        crate::render::animate(&args.out.join("completion.gif"), &clips, &doc.parents, fps)?;
        wrote.extend(["completion.png", "completion.gif"]);
        // The bundled takes carry rotations: the results play on a character too.
        if blob.rotations().is_some() {
            let best = done.get(..1).unwrap_or(&[]);
            output::write_results(&args.out.join("completion.bvh"), &blob, &doc, best)?;
            output::write_results(&args.out.join("completion.glb"), &blob, &doc, best)?;
            wrote.extend(["completion.bvh", "completion.glb"]);
        }
    }

    // Prediction: 2 seconds after 10 observed frames.
    let c = (frames_in_take / 2).max(10);
    let history = &take[(c - 10) * j..c * j];
    let options = PredictionOptions::default();
    let futures = query::predict(&blob, history, 60, 10, options, restore)?;
    println!(
        "prediction after {name}@{}: {} futures of 2 s",
        c - 1,
        futures.len()
    );
    let doc = output::to_json(
        &blob,
        QueryJson {
            kind: "predict".into(),
            start: history[9 * j..].to_vec(),
            end: None,
            frames: 61,
            options: SearchOptionsJson::Prediction {
                options,
                observed: 10,
            },
            restore,
        },
        &futures,
    );
    output::write(&args.out.join("prediction.json"), &doc)?;
    wrote.push("prediction.json");
    if !doc.results.is_empty() {
        let clips = clips(&doc, 5);
        crate::render::filmstrip(&args.out.join("prediction.png"), &clips, &doc.parents, 8)?;
        let fps = blob.fps();
        crate::render::animate(&args.out.join("prediction.gif"), &clips, &doc.parents, fps)?;
        wrote.extend(["prediction.png", "prediction.gif"]);
    }
    let dir = args.out.display();
    let files: Vec<String> = wrote.iter().map(|f| format!("{dir}/{f}")).collect();
    println!("wrote {}", files.join(", "));
    Ok(())
}

/// The first `n` results of a document, as the previews draw them.
fn clips(doc: &output::OutputJson, n: usize) -> Vec<Clip<'_>> {
    let results = doc.results.iter().take(n).enumerate();
    results
        .map(|(i, r)| Clip::of_result(i, &r.frames, Some(r.cost), Some(r.jumps)))
        .collect()
}
