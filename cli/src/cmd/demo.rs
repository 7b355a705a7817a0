//! `copaint demo`: the whole study, simulated, with nothing to set up — see
//! [`copaint::study`] for what runs and [`copaint::operator`] for the virtual participants.
//! Writes `DIR/report.md`, `DIR/report.json` and the pictures.

use copaint::study::{run_study, Progress, StudyConfig};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `copaint demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Output folder for report.md, report.json and the pictures.
    #[arg(long, default_value = "copaint-demo")]
    pub out: PathBuf,
    /// Number of virtual participants (of different heights and paces).
    #[arg(long, default_value_t = 3)]
    pub participants: usize,
    /// Seed of GLISp and of the answer noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Tested parameter sets per participant (the paper's N).
    #[arg(long, default_value_t = 15)]
    pub budget: usize,
    /// Initial Latin hypercube samples (the paper's N̄).
    #[arg(long, default_value_t = 6)]
    pub initial: usize,
    /// Standard deviation of the virtual operators' answer noise (latent-cost units).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Skip the pictures.
    #[arg(long)]
    pub no_plots: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

struct Bars {
    multi: MultiProgress,
    total: ProgressBar,
    current: Option<ProgressBar>,
}

impl Bars {
    fn new(participants: usize, quiet: bool) -> Self {
        let multi = MultiProgress::new();
        if quiet {
            multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        let total = multi.add(ProgressBar::new(participants as u64));
        total.set_style(
            ProgressStyle::with_template(
                "study       [{bar:30}] {pos}/{len} participants {elapsed}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Bars {
            multi,
            total,
            current: None,
        }
    }
}

impl Progress for Bars {
    fn participant(&mut self, id: &str, runs: usize) {
        let bar = self.multi.add(ProgressBar::new(runs as u64));
        bar.set_style(
            ProgressStyle::with_template("{prefix:<11} [{bar:30}] {pos}/{len} runs  {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(id.to_string());
        self.current = Some(bar);
    }

    fn run_done(&mut self, message: &str) {
        if let Some(b) = &self.current {
            b.inc(1);
            b.set_message(message.to_string());
        }
    }

    fn participant_done(&mut self, message: &str) {
        if let Some(b) = self.current.take() {
            b.finish_with_message(message.to_string());
        }
        self.total.inc(1);
    }
}

/// Runs `copaint demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    if args.participants == 0 {
        anyhow::bail!("--participants must be at least 1");
    }
    let mut cfg = StudyConfig::new(args.participants, args.seed);
    cfg.budget = args.budget;
    cfg.initial = args.initial;
    cfg.noise = args.noise;
    copaint::files::create_dir_all(&args.out)?;
    let mut bars = Bars::new(args.participants, args.quiet);
    let report = run_study(&cfg, &mut bars)?;
    bars.total.finish();
    crate::report::markdown::write_demo(&args.out, &report, !args.no_plots)?;
    crate::cmd::print(&crate::report::markdown::summary_table(&report))?;
    crate::cmd::print(&format!(
        "{} runs on the simulated UR5e ({:.0} s of robot time) in {:.1} s; report in {}",
        report.runs_executed,
        report.robot_time_s,
        report.wall_s,
        args.out.join("report.md").display()
    ))
}
