//! The `mograph` command line: one file per subcommand.

pub mod bench;
pub mod build;
pub mod complete;
pub mod demo;
pub mod eval;
pub mod inspect;
pub mod joint_map;
pub mod predict;
pub mod render;
pub mod search;

use clap::{Args, Parser, Subcommand, ValueEnum};
use mograph_runtime::restore::{RestoreOptions, Transition};
use mograph_runtime::search::PredictionOptions;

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
    fn transition(self) -> Transition {
        match self {
            TransitionArg::Auto => Transition::Auto,
            TransitionArg::Network => Transition::Network,
            TransitionArg::Blend => Transition::Blend,
        }
    }
}

/// The foot lock's flags, shared by `complete`, `predict` and `eval`. Unset values keep
/// the runtime's defaults; the runtime checks them (`RestoreOptions`), so a bad value is
/// its `BadOption` error, the same one a C or WASM caller gets.
#[derive(Args, Clone, Debug, Default)]
#[command(next_help_heading = "Foot lock")]
pub struct FootLockArgs {
    /// Leave feet as restored: no foot-contact locking (on by default when the graph has
    /// leg chains).
    #[arg(long)]
    pub no_foot_lock: bool,
    /// Foot-lock contact height: a foot is down within this many metres of its rest height
    /// (default 0.025).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub contact_height: Option<f32>,
    /// Foot-lock contact speed: a down foot is planted below this horizontal speed (m/s;
    /// default 0.5).
    #[arg(long, value_name = "M_PER_S", allow_hyphen_values = true)]
    pub contact_speed: Option<f32>,
    /// Frames over which a lock blends in and out (default 10).
    #[arg(long, value_name = "FRAMES", allow_hyphen_values = true)]
    pub lock_blend: Option<u16>,
    /// Contacts whose lock would move the ankle further than this are left as animated
    /// (m; default 0.2).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub lock_radius: Option<f32>,
    /// Fastest the lock may turn a knee away from its animated bend (rad/s, above 0; `inf`
    /// for no limit; default 2).
    #[arg(long, value_name = "RAD_PER_S", allow_hyphen_values = true)]
    pub knee_rate: Option<f32>,
}

impl FootLockArgs {
    /// `base` with these flags applied.
    pub fn apply(&self, base: RestoreOptions) -> RestoreOptions {
        RestoreOptions {
            foot_lock: base.foot_lock && !self.no_foot_lock,
            contact_height: self.contact_height.unwrap_or(base.contact_height),
            contact_speed: self.contact_speed.unwrap_or(base.contact_speed),
            lock_blend: self.lock_blend.unwrap_or(base.lock_blend),
            lock_radius: self.lock_radius.unwrap_or(base.lock_radius),
            knee_rate: self.knee_rate.unwrap_or(base.knee_rate),
            ..base
        }
    }
}

/// The prediction diversity pass's flags, shared by `predict` and `eval prediction`. Unset
/// values keep the runtime's defaults (`PredictionOptions`), which check them.
#[derive(Args, Clone, Debug, Default)]
#[command(next_help_heading = "Prediction diversity")]
pub struct DiversityArgs {
    /// The diversity pass pools this many times K of each jump level's cheapest futures
    /// and picks the K farthest apart; 0: the K cheapest that do not overlap (less spread,
    /// closer to the search's own ranking; default 8).
    #[arg(long, value_name = "N")]
    pub spread_pool: Option<u16>,
    /// Futures sharing more than this fraction of frames with a picked one are passed over
    /// while others are left (default 0.5).
    #[arg(long, value_name = "FRACTION", allow_hyphen_values = true)]
    pub max_overlap: Option<f32>,
}

impl DiversityArgs {
    /// `base` with these flags applied.
    pub fn apply(&self, base: PredictionOptions) -> PredictionOptions {
        PredictionOptions {
            spread_pool: self.spread_pool.unwrap_or(base.spread_pool),
            max_overlap: self.max_overlap.unwrap_or(base.max_overlap),
            ..base
        }
    }
}

/// How `complete` and `predict` restore their results.
#[derive(Args, Clone, Debug, Default)]
pub struct RestoreArgs {
    /// How jumps are bridged.
    #[arg(long, value_enum, default_value_t = TransitionArg::Auto)]
    pub transition: TransitionArg,
    /// The foot lock.
    #[command(flatten)]
    pub lock: FootLockArgs,
    /// Lock the feet of the rotations too (`.bvh` and the JSON's `rotations`): the hips,
    /// knees and ankles turn to plant the feet as the positions do (off by default: the
    /// IK can turn knees faster than the data near jumps).
    #[arg(long, conflicts_with = "no_foot_lock")]
    pub lock_rotations: bool,
}

impl RestoreArgs {
    /// The runtime's restore options with these flags.
    pub fn options(&self) -> RestoreOptions {
        self.lock.apply(RestoreOptions {
            transition: self.transition.transition(),
            foot_lock_rotations: self.lock_rotations,
            ..RestoreOptions::default()
        })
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
    /// Draft a --joint-map file for a rig no built-in table knows.
    JointMap(joint_map::JointMapArgs),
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
        Command::JointMap(a) => joint_map::run(a),
        Command::Search(a) => search::run(a),
        Command::Complete(a) => complete::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Render(a) => render::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => eval::run(*a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// The defaults the flags' help states are the runtime's.
    #[test]
    fn lock_flag_help_states_the_runtime_defaults() {
        let d = RestoreOptions::default();
        let cli = Cli::command();
        for sub in ["complete", "predict", "eval"] {
            let cmd = cli.find_subcommand(sub).unwrap();
            for (id, default) in [
                ("contact_height", d.contact_height.to_string()),
                ("contact_speed", d.contact_speed.to_string()),
                ("lock_blend", d.lock_blend.to_string()),
                ("lock_radius", d.lock_radius.to_string()),
                ("knee_rate", d.knee_rate.to_string()),
            ] {
                let arg = cmd.get_arguments().find(|a| a.get_id() == id).unwrap();
                let help = arg.get_help().unwrap().to_string();
                assert!(
                    help.contains(&format!("default {default})")),
                    "{sub} --{id}: {help:?} vs {default}"
                );
            }
        }
    }

    /// No flags: the runtime's options; flags land in their fields.
    #[test]
    fn restore_args_map_onto_the_options() {
        assert_eq!(RestoreArgs::default().options(), RestoreOptions::default());
        let a = RestoreArgs {
            transition: TransitionArg::Blend,
            lock: FootLockArgs {
                knee_rate: Some(f32::INFINITY),
                lock_blend: Some(3),
                ..Default::default()
            },
            lock_rotations: true,
        };
        let o = a.options();
        assert_eq!(o.transition, Transition::Blend);
        assert!(o.foot_lock && o.foot_lock_rotations);
        assert_eq!((o.knee_rate, o.lock_blend), (f32::INFINITY, 3));
        let off = FootLockArgs {
            no_foot_lock: true,
            ..Default::default()
        };
        assert!(!off.apply(RestoreOptions::default()).foot_lock);
    }
}
