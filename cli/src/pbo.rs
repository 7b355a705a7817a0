//! `copaint pbo init|ask|tell|best|status`. Not implemented yet.

/// `copaint pbo` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum PboCommand {
    /// Create a new optimiser state file.
    Init {},
    /// Print the next parameter set to test.
    Ask {},
    /// Answer the last query.
    Tell {},
    /// Print the best parameter set so far.
    Best {},
    /// Print the optimiser's status.
    Status {},
}

/// Runs a `copaint pbo` subcommand.
pub fn run(_cmd: PboCommand) -> anyhow::Result<()> {
    anyhow::bail!("`copaint pbo` is not implemented yet")
}
