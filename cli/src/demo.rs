//! `copaint demo` (issue: the end-to-end study). Not implemented yet.

/// Arguments of `copaint demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {}

/// Runs `copaint demo`.
pub fn run(_args: DemoArgs) -> anyhow::Result<()> {
    anyhow::bail!("`copaint demo` is not implemented yet")
}
