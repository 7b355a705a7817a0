//! `copaint sim` and `copaint robot status|run`. Not implemented yet.

/// Arguments of `copaint sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {}

/// `copaint robot` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// Print the robot's state (dashboard + RTDE).
    Status {},
    /// One execution of a model with θ and a hand source.
    Run {},
}

/// Runs `copaint sim`.
pub fn run_sim(_args: SimArgs) -> anyhow::Result<()> {
    anyhow::bail!("`copaint sim` is not implemented yet")
}

/// Runs a `copaint robot` subcommand.
pub fn run(_cmd: RobotCommand) -> anyhow::Result<()> {
    anyhow::bail!("`copaint robot` is not implemented yet")
}
