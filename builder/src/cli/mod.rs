//! The `mograph` command line: one file per subcommand.

pub mod bench;
pub mod build;
pub mod complete;
pub mod demo;
pub mod eval;
pub mod inspect;
pub mod predict;
pub mod render;
pub mod search;

use clap::{Parser, Subcommand, ValueEnum};
use mograph_runtime::restore::{RestoreOptions, Transition};

/// `--transition`: how a result's jumps are bridged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum TransitionArg {
    /// The blob's transition network when it has one, else the blend.
    #[default]
    Auto,
    /// The transition network (an error when the blob has none).
    Network,
    /// The offset blend (the baseline).
    Blend,
}

impl TransitionArg {
    /// Restore options with this transition, foot locking on unless `no_foot_lock`, the
    /// rotations' feet locked too with `lock_rotations`.
    pub fn restore_options(self, no_foot_lock: bool, lock_rotations: bool) -> RestoreOptions {
        RestoreOptions {
            foot_lock: !no_foot_lock,
            foot_lock_rotations: lock_rotations,
            transition: match self {
                TransitionArg::Auto => Transition::Auto,
                TransitionArg::Network => Transition::Network,
                TransitionArg::Blend => Transition::Blend,
            },
            ..RestoreOptions::default()
        }
    }
}

/// mograph: synthesize human motion by searching a motion graph built from real mocap.
#[derive(Parser, Debug)]
#[command(name = "mograph", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Read mocap files or folders and write a graph blob (.mgb).
    Build(build::BuildArgs),
    /// Print what a graph blob holds.
    Inspect(inspect::InspectArgs),
    /// Find the database frames most like a pose.
    Search(search::SearchArgs),
    /// Motions from a start pose to an end pose in a given time.
    Complete(complete::CompleteArgs),
    /// Futures for observed frames.
    Predict(predict::PredictArgs),
    /// Draw a result file as a filmstrip PNG.
    Render(render::RenderArgs),
    /// Speed and quality figures on real data with held-out takes.
    Bench(bench::BenchArgs),
    /// Build a graph from the bundled CMU data and show what it can do.
    Demo(demo::DemoArgs),
    /// The paper's prediction, completion and pose-search tables on held-out data.
    Eval(Box<eval::EvalArgs>),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Build(a) => build::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Search(a) => search::run(a),
        Command::Complete(a) => complete::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Render(a) => render::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => eval::run(*a),
    }
}
