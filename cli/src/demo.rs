//! `copaint demo`: the whole study, simulated, with nothing to set up — see [`crate::study`]
//! for what runs and [`crate::operator`] for the virtual participants. Writes
//! `DIR/report.md`, `DIR/report.json` and the pictures.

use crate::study::{run_study, Progress, StudyConfig, StudyReport};
use anyhow::Context;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
    let mut bars = Bars::new(args.participants, args.quiet);
    let report = run_study(&cfg, &mut bars)?;
    bars.total.finish();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let pictures = if args.no_plots {
        Vec::new()
    } else {
        write_pictures(&args.out, &report)?
    };
    let json = serde_json::to_string_pretty(&report)?;
    crate::fsutil::write_atomic(&args.out.join("report.json"), json.as_bytes())?;
    let md = markdown(&report, &pictures);
    crate::fsutil::write_atomic(&args.out.join("report.md"), md.as_bytes())?;
    println!("{}", summary_table(&report));
    println!(
        "{} runs on the simulated UR5e ({:.0} s of robot time) in {:.1} s; report in {}",
        report.runs_executed,
        report.robot_time_s,
        report.wall_s,
        args.out.join("report.md").display()
    );
    Ok(())
}

fn write_pictures(dir: &Path, report: &StudyReport) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let x_panels: Vec<_> = report
        .participants
        .iter()
        .map(|p| crate::plots::XPanel {
            label: &p.id,
            static_x: &p.static_x,
            opt_x: &p.opt_x,
            clusters: &p.clusters,
        })
        .collect();
    out.extend(crate::plots::plot_x_dispersion(
        dir,
        "lateral_ergonomics",
        &x_panels,
    )?);
    let z_panels: Vec<_> = report
        .participants
        .iter()
        .map(|p| crate::plots::ZPanel {
            label: &p.id,
            static_xi: &p.static_xi,
            opt_xi: &p.opt_xi,
        })
        .collect();
    out.extend(crate::plots::plot_z_dispersion(
        dir,
        "Gaussians_z",
        &z_panels,
    )?);
    out.extend(crate::study_plots::plot_theta_trends(
        dir,
        "PBO_iterations",
        report,
    )?);
    out.extend(crate::study_plots::plot_trajectories(
        dir,
        "robot_trajectory",
        report,
    )?);
    Ok(out)
}

/// The per-participant summary table (also the head of report.md).
pub fn summary_table(report: &StudyReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| participant | height (m) | pace (s) | θ* = [τ̄, k_s, k_m] | λ_x | λ_z | ξ_opt max | painted | cost static → θ* |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for p in &report.participants {
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.0} | [{:.3}, {:.2}, {:.2}] | {:.1} % | {:.1} % | {:.2} | {:.0} % | {:.3} → {:.3} |",
            p.id,
            p.height_m,
            p.pace_s,
            p.theta_star[0],
            p.theta_star[1],
            p.theta_star[2],
            100.0 * p.lambda_x,
            100.0 * p.lambda_z,
            p.xi.optimized.max,
            100.0 * p.painted_fraction,
            p.static_cost.total,
            p.optimized_cost.total
        );
    }
    s
}

fn markdown(report: &StudyReport, pictures: &[PathBuf]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# copaint demo: a simulated study\n");
    let _ = writeln!(
        s,
        "{} virtual participants, N = {} tested parameter sets each (N̄ = {} initial), seed {}. \
         Every run is the `dmps` DMP stepped at 500 Hz with the corrective terms, commanding the \
         simulated UR5e over RTDE in lockstep while the virtual operator paints and answers.\n",
        report.participants.len(),
        report.budget,
        report.initial,
        report.seed
    );
    s.push_str(&summary_table(report));
    let _ = writeln!(
        s,
        "\n{} runs executed ({:.0} s of robot time) in {:.1} s of wall-clock time.\n",
        report.runs_executed, report.robot_time_s, report.wall_s
    );
    for p in &report.participants {
        let _ = writeln!(
            s,
            "## {} (height {:.2} m, pace {:.0} s)\n",
            p.id, p.height_m, p.pace_s
        );
        let _ = writeln!(
            s,
            "| # | τ̄ | k_s | k_m | answer | feasible | painted | latent cost | θ* after |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
        for (k, it) in p.iterations.iter().enumerate() {
            let answer = match it.answer {
                Some(v) => format!("{v:?}").to_lowercase(),
                None => "—".into(),
            };
            let feasible = match (&it.infeasible_reason, it.feasible) {
                (_, true) => "yes".to_string(),
                (Some(r), false) => format!("no ({r})"),
                (None, false) => "no".to_string(),
            };
            let _ = writeln!(
                s,
                "| {} | {:.4} | {:.3} | {:.3} | {} | {} | {:.0} % | {} | [{}] |",
                k + 1,
                it.theta[0],
                it.theta[1],
                it.theta[2],
                answer,
                feasible,
                100.0 * it.painted_fraction,
                it.latent_cost.map_or("—".into(), |c| format!("{c:.3}")),
                it.best
                    .iter()
                    .map(|v| format!("{v:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let _ = writeln!(
            s,
            "\nStatic test: hand σ(x)+σ(z) = {:.3} m, painted {:.0} %, cost {:.3}. \
             Optimised test (θ*): {:.3} m, painted {:.0} %, cost {:.3}; best initial sample {:.3}.\n",
            p.static_cost.hand_dispersion_m,
            100.0 * p.static_cost.painted_fraction,
            p.static_cost.total,
            p.optimized_cost.hand_dispersion_m,
            100.0 * p.optimized_cost.painted_fraction,
            p.optimized_cost.total,
            p.best_initial_cost
        );
        let _ = writeln!(
            s,
            "Ergonomics: λ_x = {:.1} % (lateral {}), λ_z = {:.1} % (overhead {}), ξ static mean {:.3} / max {:.3}, optimised mean {:.3} / max {:.3}, fraction at or above the shoulder {:.1} %.\n",
            100.0 * p.lambda_x,
            if p.lateral_improved { "improved" } else { "not improved" },
            100.0 * p.lambda_z,
            if p.overhead_improved { "improved" } else { "not improved" },
            p.xi.static_.mean,
            p.xi.static_.max,
            p.xi.optimized.mean,
            p.xi.optimized.max,
            100.0 * p.xi.optimized.frac_at_or_above_1
        );
    }
    if !pictures.is_empty() {
        let _ = writeln!(s, "## Pictures\n");
        for p in pictures
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        {
            if let Some(name) = p.file_name().and_then(|n| n.to_str()) {
                let _ = writeln!(s, "![{name}]({name})\n");
            }
        }
    }
    s
}
