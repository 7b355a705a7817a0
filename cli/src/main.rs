//! `copaint`: the command line of the study engine (the `copaint` library). Each command
//! parses its arguments, reads its files, calls one library function and prints; errors go to
//! stderr once, with the file, line and field at fault.
//!
//! Exit codes: 0 success; 2 usage (a flag or value the command line refuses); 3 bad input
//! (a file's content, a value out of range, a resume that does not match, a lock held by
//! another process); 4 a failure at run time (the robot, its connection, the hand, the disk;
//! a run stopped at a limit); 5 a session that stopped before its end (resume it).

mod cmd;
mod report;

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
    Demo(cmd::demo::DemoArgs),
    /// Learn, roll out and check Dynamic Movement Primitives.
    #[command(subcommand)]
    Dmp(cmd::dmp::DmpCommand),
    /// Preference-based optimisation (GLISp) with a state file, one answer at a time.
    #[command(subcommand)]
    Pbo(cmd::pbo::PboCommand),
    /// Ergonomics metrics (ξ, λ_z, λ_x) of a static and an optimised test.
    Metrics(cmd::metrics::MetricsArgs),
    /// Run the UR5e controller simulator (RTDE 30004, dashboard 29999, script 30003).
    Sim(cmd::sim::SimArgs),
    /// Talk to a robot (or the simulator): status, one run of a model.
    #[command(subcommand)]
    Robot(cmd::robot::RobotCommand),
    /// The study runner for a real participant (resumable).
    Session(cmd::session::SessionArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cmd::init_tracing();
    let result = match cli.command {
        Command::Demo(args) => cmd::demo::run(args),
        Command::Dmp(c) => cmd::dmp::run(c),
        Command::Pbo(c) => cmd::pbo::run(c),
        Command::Metrics(args) => cmd::metrics::run(args),
        Command::Sim(args) => cmd::sim::run(args),
        Command::Robot(c) => cmd::robot::run(c),
        Command::Session(args) => cmd::session::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => cmd::exit(&err),
    }
}
