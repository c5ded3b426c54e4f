//! `mograph render OUT.json --out preview.png` (a filmstrip) or `--out preview.gif` (an
//! animation).

use crate::render::Clip;
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `mograph render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A result file written by `complete` or `predict` (.json).
    pub input: PathBuf,
    /// The picture to write: `.png`, a filmstrip (a row of stick figures per result), or
    /// `.gif`, an animation (the results side by side, playing at their frame rate).
    #[arg(long, short, default_value = "preview.png")]
    pub out: PathBuf,
    /// Results to draw (rows of the filmstrip, cells of the animation).
    #[arg(long, default_value_t = 5)]
    pub rows: usize,
    /// Frames per row (filmstrip).
    #[arg(long, default_value_t = 8)]
    pub columns: usize,
}

#[derive(serde::Deserialize)]
struct Doc {
    #[serde(default)]
    fps: Option<f32>,
    parents: Vec<i32>,
    results: Vec<Res>,
}
#[derive(serde::Deserialize)]
struct Res {
    frames: Vec<Vec<[f32; 3]>>,
    #[serde(default)]
    cost: Option<f32>,
    #[serde(default)]
    jumps: Option<u32>,
}

/// What the output's extension asks for.
enum Picture {
    Filmstrip,
    Animation,
}

fn picture(out: &std::path::Path) -> anyhow::Result<Picture> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(Picture::Filmstrip),
        Some("gif") => Ok(Picture::Animation),
        _ => anyhow::bail!(
            "{}: write a .png (filmstrip) or a .gif (animation)",
            out.display()
        ),
    }
}

/// Runs `mograph render`.
pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.input)
        .with_context(|| format!("cannot read {}", a.input.display()))?;
    let doc: Doc = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a mograph result file", a.input.display()))?;
    anyhow::ensure!(
        !doc.results.is_empty(),
        "{}: no results to draw",
        a.input.display()
    );
    let kind = picture(&a.out)?;
    let results: Vec<Res> = doc.results.into_iter().take(a.rows.max(1)).collect();
    let clips: Vec<_> = results
        .iter()
        .enumerate()
        .map(|(i, r)| Clip::of_result(i, &r.frames, r.cost, r.jumps))
        .collect();
    match kind {
        Picture::Filmstrip => {
            crate::render::filmstrip(&a.out, &clips, &doc.parents, a.columns.clamp(1, 32))?;
            println!("wrote {}", a.out.display());
        }
        Picture::Animation => {
            let fps = doc.fps.with_context(|| {
                format!("{}: no frame rate (`fps`) to play at", a.input.display())
            })?;
            let n = crate::render::animate(&a.out, &clips, &doc.parents, fps)?;
            println!("wrote {} ({n} frames)", a.out.display());
        }
    }
    Ok(())
}
