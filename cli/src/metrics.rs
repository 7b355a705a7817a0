//! `copaint metrics` and `copaint metrics study`. Not implemented yet.

/// Arguments of `copaint metrics`.
#[derive(Debug, clap::Args)]
pub struct MetricsArgs {}

/// Runs `copaint metrics`.
pub fn run(_args: MetricsArgs) -> anyhow::Result<()> {
    anyhow::bail!("`copaint metrics` is not implemented yet")
}
