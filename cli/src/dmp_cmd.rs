//! `copaint dmp learn|rollout|check`. Not implemented yet.

/// `copaint dmp` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum DmpCommand {
    /// Learn a DMP model from a demonstration CSV.
    Learn {},
    /// Roll a model out to a trajectory CSV.
    Rollout {},
    /// Check the UR5e feasibility of a θ on a model.
    Check {},
}

/// Runs a `copaint dmp` subcommand.
pub fn run(_cmd: DmpCommand) -> anyhow::Result<()> {
    anyhow::bail!("`copaint dmp` is not implemented yet")
}
