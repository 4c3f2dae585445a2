//! The `actor` command line: one sub-module per sub-command.

use clap::{Parser, Subcommand};

mod demos;
mod episode;
mod farm_args;
mod flow;
mod lut;
mod serve_env;
mod simulate;
mod status;
mod steady;
mod turbulence_box;

/// Command line of the `actor` binary.
#[derive(Debug, Parser)]
#[command(
    name = "actor",
    version,
    about = "Wind-farm simulation actor for the RL learner"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The sub-commands of `actor`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Ask a learner for its status.
    Status(status::StatusArgs),
    /// Run the DWM farm at fixed yaw angles and report mean powers.
    Simulate(simulate::SimulateArgs),
    /// Draw a hub-height flow-field snapshot of the DWM farm to PNG.
    Flow(flow::FlowArgs),
    /// Steady-state farm model: farm power at given yaws, optimal yaws.
    Steady(steady::SteadyArgs),
    /// Yaw look-up table: build it, query it.
    Lut(lut::LutArgs),
    /// Run one environment episode with a controller; report the gain versus the baseline farm.
    Episode(episode::EpisodeArgs),
    /// Write expert demonstrations on sampled training conditions.
    Demos(demos::DemosArgs),
    /// Work for a learner: pull tasks, run episodes, stream transitions.
    Work(crate::worker::WorkerArgs),
    /// Serve the environment over gRPC for other programs (e.g. the `windfarm_gym` Python package).
    ServeEnv(serve_env::ServeEnvArgs),
    /// Mann turbulence boxes: generate one, print its statistics.
    #[command(name = "box")]
    TurbulenceBox(turbulence_box::BoxArgs),
}

/// Runs the parsed command line; the error is printed as one line by `main`.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Status(args) => status::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Flow(args) => flow::run(args),
        Command::Steady(args) => steady::run(args),
        Command::Lut(args) => lut::run(args),
        Command::Episode(args) => episode::run(args),
        Command::Demos(args) => demos::run(args),
        Command::Work(args) => crate::worker::run(args),
        Command::ServeEnv(args) => serve_env::run(args),
        Command::TurbulenceBox(args) => turbulence_box::run(args),
    }
}
