//! `copaint session` (issue: the end-to-end study). Not implemented yet.

/// Arguments of `copaint session`.
#[derive(Debug, clap::Args)]
pub struct SessionArgs {}

/// Runs `copaint session`.
pub fn run(_args: SessionArgs) -> anyhow::Result<()> {
    anyhow::bail!("`copaint session` is not implemented yet")
}
