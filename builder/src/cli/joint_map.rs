//! `mograph joint-map FILE [--out rig.map]`: a draft `--joint-map` file for a rig.

use crate::ingest::{self, canonical, guess, LoadOptions};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `mograph joint-map`.
#[derive(Args, Debug)]
pub struct JointMapArgs {
    /// A motion file of the rig (any format the ingestion reads).
    pub file: PathBuf,
    /// Write the draft here (default: print it).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// Runs `mograph joint-map`.
pub fn run(a: JointMapArgs) -> anyhow::Result<()> {
    let m = ingest::load_file(&a.file, &LoadOptions::default())?;
    let mut text = String::new();
    if let Some(table) = canonical::mapping_name(&m) {
        text += &format!(
            "# The built-in {table} table already maps this rig: `mograph build` needs no map\n\
             # (one only changes what the table picks).\n"
        );
    }
    text += &guess::template(&m.skeleton, &a.file.display().to_string());
    match &a.out {
        Some(out) => {
            crate::atomic::write(out, text.as_bytes())?;
            let open = text.lines().filter(|l| l.contains("= ?")).count();
            eprintln!(
                "wrote {} ({} of {} canonical joints guessed; check them all, then `mograph \
                 build ... --joint-map {}`)",
                out.display(),
                canonical::JOINTS.len() - open,
                canonical::JOINTS.len(),
                out.display()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}
