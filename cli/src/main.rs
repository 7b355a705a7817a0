//! `copaint`: the command-line tool of the copaint workspace.
//!
//! The CLI is thin: argument parsing, files, progress, plots and wiring. Every algorithm lives
//! in a library crate (`dmps`, `glis`, `ergo-metrics`, `ur-rtde`). Each command group has its
//! own module; errors go to stderr with the file, line and field at fault and a non-zero exit
//! code, and `--json` output goes to stdout only.

mod demo;
mod dmp_cmd;
mod fsutil;
mod hand;
mod metrics;
mod operator;
mod pbo;
mod plots;
mod robot;
mod robot_run;
mod runner;
mod session;
mod study;
mod study_plots;
mod trajcsv;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Adaptive human-robot collaborative painting: quaternion DMPs, GLISp preference-based
/// tuning and ergonomics metrics on a UR5e.
#[derive(Debug, Parser)]
#[command(name = "copaint", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the whole study, simulated, with nothing to set up.
    Demo(demo::DemoArgs),
    /// Learn, roll out and check Dynamic Movement Primitives.
    #[command(subcommand)]
    Dmp(dmp_cmd::DmpCommand),
    /// Preference-based optimisation (GLISp) with a state file, one answer at a time.
    #[command(subcommand)]
    Pbo(pbo::PboCommand),
    /// Ergonomics metrics (ξ, λ_z, λ_x) of a static and an optimised test.
    Metrics(metrics::MetricsArgs),
    /// Run the UR5e controller simulator (RTDE 30004, dashboard 29999, script 30003).
    Sim(robot::SimArgs),
    /// Talk to a robot (or the simulator): status, one run of a model.
    #[command(subcommand)]
    Robot(robot::RobotCommand),
    /// The study runner for a real participant (resumable).
    Session(session::SessionArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Dmp(cmd) => dmp_cmd::run(cmd),
        Command::Pbo(cmd) => pbo::run(cmd),
        Command::Metrics(args) => metrics::run(args),
        Command::Sim(args) => robot::run_sim(args),
        Command::Robot(cmd) => robot::run(cmd),
        Command::Session(args) => session::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
