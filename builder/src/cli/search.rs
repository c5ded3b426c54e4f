//! `mograph search --graph G --pose FILE@FRAME [-k K] [--exact]`

use crate::cli::inspect::read_blob;
use crate::query::{self, FrameRef};
use clap::Args;
use mograph_runtime::search::{PoseMatch, PoseSearchJob, SearchMode};
use mograph_runtime::{Arena, Blob};
use std::path::PathBuf;

/// Most matches `search` prints.
const MAX_K: usize = 1024;

/// Arguments of `mograph search`.
#[derive(Args, Debug)]
pub struct SearchArgs {
    /// The graph blob.
    #[arg(long)]
    pub graph: PathBuf,
    /// The query pose, FILE@FRAME (any motion file the ingestion reads).
    #[arg(long)]
    pub pose: FrameRef,
    /// Matches to print (1 to 1024).
    #[arg(short, long, default_value_t = 10)]
    pub k: usize,
    /// Compare with every frame instead of the hashed index.
    #[arg(long)]
    pub exact: bool,
    /// Map pose files of a rig no built-in table knows onto the canonical joints (the
    /// `--joint-map` the graph was built with).
    #[arg(long, value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
}

/// Runs `mograph search`.
pub fn run(a: SearchArgs) -> anyhow::Result<()> {
    anyhow::ensure!((1..=MAX_K).contains(&a.k), "-k must be 1..={MAX_K}");
    let bytes = read_blob(&a.graph)?;
    let blob = Blob::open(&bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let map = query::read_joint_map(a.joint_map.as_deref())?;
    let pose = query::load_frames(&a.pose, &blob, 1, map.as_ref())?;
    let mode = match SearchMode::DEFAULT_HASHED {
        // The hashed search re-ranks at least as many candidates as it returns.
        SearchMode::Hashed { probes, rerank } if !a.exact && blob.index().is_some() => {
            SearchMode::Hashed {
                probes,
                rerank: rerank.max(u16::try_from(a.k).unwrap_or(u16::MAX)),
            }
        }
        _ => SearchMode::Exact,
    };
    let mut out = vec![PoseMatch::default(); a.k];
    let mut arena = vec![0u8; PoseSearchJob::arena_bytes(mode)];
    let n = PoseSearchJob {
        blob: &blob,
        pose: &pose,
        mode,
        out: &mut out,
    }
    .run(&mut Arena::new(&mut arena))
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    println!("rank  distance_mm  take@frame");
    for (i, m) in out.iter().take(n).enumerate() {
        let s = blob.sequence_of_frame(m.frame);
        let (name, f) = s
            .map(|s| {
                (
                    blob.sequence_name(s.index as usize).unwrap_or("?"),
                    m.frame - s.first_frame,
                )
            })
            .unwrap_or(("?", m.frame));
        println!(
            "{:>4}  {:>11.1}  {}@{}",
            i + 1,
            m.distance * 1000.0,
            name,
            f
        );
    }
    Ok(())
}
