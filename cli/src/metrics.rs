//! `copaint metrics` (one participant: static vs optimised test) and `copaint metrics study`
//! (every participant of a folder): ξ, λ_z, λ_x and the success criteria, as a table or JSON,
//! and optionally the x / ξ dispersion pictures.
//!
//! Study layout: `--participants P.csv` has the columns `id,height_m[,base_height_m]` (header
//! required); the recordings of participant `ID` are `DIR/ID/static.csv` and
//! `DIR/ID/optimized.csv` (hand traces `t,x,y,z`, extra columns ignored).

use crate::plots::{plot_x_dispersion, plot_z_dispersion, XPanel, ZPanel};
use crate::trajcsv::read_trajectory;
use anyhow::{anyhow, bail, Context};
use ergo_metrics::{
    xi_series, HandSample, MetricsError, Participant, Recording, Report, Settings, StudyReport,
    Subject,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `copaint metrics`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct MetricsArgs {
    /// `study`: the metrics of every participant of a folder.
    #[command(subcommand)]
    pub command: Option<MetricsCommand>,
    /// Hand trace of the static test (CSV `t,x,y,z`, base frame, metres).
    #[arg(long = "static", value_name = "S.csv", required = true)]
    pub static_csv: Option<PathBuf>,
    /// Hand trace of the optimised test (CSV `t,x,y,z`).
    #[arg(long, value_name = "O.csv", required = true)]
    pub optimized: Option<PathBuf>,
    /// Participant's body height h_P (m).
    #[arg(long, value_name = "METRES", required = true)]
    pub height: Option<f64>,
    #[command(flatten)]
    pub base: BaseHeightArg,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// `--base-height` (also an option of `copaint session`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct BaseHeightArg {
    /// Height of the robot base frame's origin above the floor (m).
    #[arg(
        long,
        value_name = "METRES",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub base_height: f64,
}

/// Options shared by `metrics` and `metrics study`.
#[derive(Debug, clap::Args)]
pub struct CommonArgs {
    /// Delta degrees of freedom of every σ: 0 = population (the paper's), 1 = sample.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=1))]
    pub ddof: u32,
    /// Head height δ_H (m): shoulder height h_S = h_P − δ_H.
    #[arg(long, value_name = "METRES", default_value_t = ergo_metrics::DEFAULT_HEAD_HEIGHT_M)]
    pub head_height: f64,
    /// Print the report as JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write x_dispersion.{svg,png} and z_dispersion.{svg,png} into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

/// Subcommands of `copaint metrics`.
#[derive(Debug, clap::Subcommand)]
pub enum MetricsCommand {
    /// The metrics of every participant: DIR/ID/static.csv and DIR/ID/optimized.csv.
    Study(StudyArgs),
}

/// Arguments of `copaint metrics study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Participants CSV: `id,height_m[,base_height_m]`.
    #[arg(long, value_name = "P.csv")]
    pub participants: PathBuf,
    /// Folder with one sub-folder per participant id.
    #[arg(long, value_name = "DIR")]
    pub dir: PathBuf,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Runs `copaint metrics` or `copaint metrics study`.
pub fn run(args: MetricsArgs) -> anyhow::Result<()> {
    if let Some(MetricsCommand::Study(study)) = args.command {
        return run_study(study);
    }
    let (Some(s_path), Some(o_path), Some(height)) =
        (&args.static_csv, &args.optimized, args.height)
    else {
        bail!("`copaint metrics` needs --static, --optimized and --height (or the `study` subcommand)");
    };
    let subject = Subject {
        height_m: height,
        head_height_m: args.common.head_height,
        base_height_m: args.base.base_height,
    };
    let settings = Settings {
        ddof: args.common.ddof,
    };
    let (st, op) = (read_hand(s_path)?, read_hand(o_path)?);
    let report =
        Report::compute(&st, &op, &subject, &settings).map_err(|e| locate(e, s_path, o_path))?;
    if let Some(dir) = &args.common.plot {
        let written = plot_participants(dir, &[("participant", &subject, &st, &op, &report)])?;
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    if args.common.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", table(&report, &subject, s_path, o_path));
    }
    Ok(())
}

/// The table of `copaint metrics` for two recorded hand traces with the default settings
/// (population σ, default head height): what `copaint session` prints at its end.
pub fn report_text(
    s_path: &Path,
    o_path: &Path,
    height_m: f64,
    base_height_m: f64,
) -> anyhow::Result<String> {
    let subject = Subject::new(height_m).with_base_height(base_height_m);
    let (st, op) = (read_hand(s_path)?, read_hand(o_path)?);
    let report = Report::compute(&st, &op, &subject, &Settings::default())
        .map_err(|e| locate(e, s_path, o_path))?;
    Ok(table(&report, &subject, s_path, o_path))
}

/// Reads a hand trace (positions required) into samples.
fn read_hand(path: &Path) -> anyhow::Result<Vec<HandSample>> {
    let traj = read_trajectory(path)?;
    let pos = traj
        .pos
        .ok_or_else(|| anyhow!("{}:1: a hand trace needs the columns x,y,z", path.display()))?;
    Ok(traj
        .t
        .iter()
        .zip(&pos)
        .map(|(&t, &p)| HandSample::new(t, p))
        .collect())
}

/// Adds the file (and line, for a sample) to a library error.
fn locate(e: MetricsError, s_path: &Path, o_path: &Path) -> anyhow::Error {
    let file = |r: Recording| match r {
        Recording::Static => s_path,
        Recording::Optimized => o_path,
    };
    match &e {
        MetricsError::NonFiniteSample {
            recording, index, ..
        } => anyhow!("{}:{}: {e}", file(*recording).display(), index + 2),
        MetricsError::TooFewSamples { what, .. } if what.starts_with("static") => {
            anyhow!("{}: {e}", s_path.display())
        }
        MetricsError::TooFewSamples { what, .. } if what.starts_with("optimized") => {
            anyhow!("{}: {e}", o_path.display())
        }
        MetricsError::ZeroStaticVariance { .. } => anyhow!("{}: {e}", s_path.display()),
        MetricsError::ClusterTooSmall { .. } | MetricsError::TooFewDistinct { .. } => {
            anyhow!("{}: {e}", o_path.display())
        }
        _ => anyhow!("{e}"),
    }
}

fn pct(v: f64) -> String {
    format!("{:+.1} %", 100.0 * v)
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "improved"
    } else {
        "NOT improved"
    }
}

/// The human-readable report of one participant.
fn table(r: &Report, subject: &Subject, s_path: &Path, o_path: &Path) -> String {
    let mut out = String::new();
    let sigma = if r.ddof == 0 { "population" } else { "sample" };
    let _ = writeln!(
        out,
        "static:    {} ({} samples)\noptimized: {} ({} samples)",
        s_path.display(),
        r.samples.static_,
        o_path.display(),
        r.samples.optimized
    );
    let _ = writeln!(
        out,
        "h_P = {:.3} m, delta_H = {:.3} m, h_S = {:.3} m, base height {:.3} m; sigma: {sigma} (ddof = {})\n",
        subject.height_m, subject.head_height_m, r.shoulder_height_m, subject.base_height_m, r.ddof
    );
    let _ = writeln!(out, "{:<22}{:>12}{:>12}", "", "static", "optimized");
    let (s, o) = (r.xi.static_, r.xi.optimized);
    for (name, a, b) in [
        ("xi mean", s.mean, o.mean),
        ("xi std", s.std, o.std),
        ("xi max", s.max, o.max),
        (
            "xi >= 1 (fraction)",
            s.frac_at_or_above_1,
            o.frac_at_or_above_1,
        ),
    ] {
        let _ = writeln!(out, "{name:<22}{a:>12.4}{b:>12.4}");
    }
    let _ = writeln!(
        out,
        "{:<22}{:>12.4}{:>12}",
        "x std (m)", r.x_static.std, "(clusters)"
    );
    for (j, c) in r.clusters.iter().enumerate() {
        let _ = writeln!(
            out,
            "  cluster {}: n = {:<6} mean x = {:+.4} m, std = {:.4} m, wcss = {:.4e} m^2",
            j + 1,
            c.size,
            c.mean,
            c.std,
            c.wcss
        );
    }
    let _ = writeln!(
        out,
        "\nlambda_x = {:>9}  lateral ergonomics {} (lambda_x > 0)",
        pct(r.lambda_x),
        yes_no(r.lateral_improved)
    );
    let _ = writeln!(
        out,
        "lambda_z = {:>9}  overhead ergonomics {} (lambda_z > 0 and xi < 1 throughout; {:.1} % of optimised samples at or above the shoulder)",
        pct(r.lambda_z),
        yes_no(r.overhead_improved),
        100.0 * o.frac_at_or_above_1
    );
    out
}

/// One participant's data for the pictures.
type PlotRow<'a> = (
    &'a str,
    &'a Subject,
    &'a [HandSample],
    &'a [HandSample],
    &'a Report,
);

/// Writes DIR/x_dispersion.{svg,png} and DIR/z_dispersion.{svg,png}, one panel a participant.
fn plot_participants(dir: &Path, rows: &[PlotRow<'_>]) -> anyhow::Result<Vec<PathBuf>> {
    let mut xs = Vec::with_capacity(rows.len());
    let mut xis = Vec::with_capacity(rows.len());
    for (_, subject, st, op, _) in rows {
        let x = |v: &[HandSample]| v.iter().map(|h| h.x_m).collect::<Vec<f64>>();
        xs.push((x(st), x(op)));
        xis.push((
            xi_series(st, Recording::Static, subject)?,
            xi_series(op, Recording::Optimized, subject)?,
        ));
    }
    let x_panels: Vec<XPanel<'_>> = rows
        .iter()
        .zip(&xs)
        .map(|((label, .., report), (s, o))| XPanel {
            label,
            static_x: s,
            opt_x: o,
            clusters: &report.clusters,
        })
        .collect();
    let z_panels: Vec<ZPanel<'_>> = rows
        .iter()
        .zip(&xis)
        .map(|((label, ..), (s, o))| ZPanel {
            label,
            static_xi: s,
            opt_xi: o,
        })
        .collect();
    let mut written = plot_x_dispersion(dir, "x_dispersion", &x_panels)?;
    written.extend(plot_z_dispersion(dir, "z_dispersion", &z_panels)?);
    Ok(written)
}

/// One row of the participants file.
struct ParticipantRow {
    id: String,
    height_m: f64,
    base_height_m: f64,
}

/// Reads `id,height_m[,base_height_m]`; errors name the file, line and column.
fn read_participants(path: &Path) -> anyhow::Result<Vec<ParticipantRow>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let header = rdr
        .headers()
        .with_context(|| format!("{}:1: reading the header", path.display()))?
        .clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let id_c =
        col("id").ok_or_else(|| anyhow!("{}:1: header has no column `id`", path.display()))?;
    let h_c = col("height_m")
        .ok_or_else(|| anyhow!("{}:1: header has no column `height_m`", path.display()))?;
    let b_c = col("base_height_m");
    let mut rows: Vec<ParticipantRow> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            anyhow!("{}:{line}: {e}", path.display())
        })?;
        let line = rec.position().map_or(0, csv::Position::line);
        let num = |c: usize| -> anyhow::Result<f64> {
            let raw = rec.get(c).unwrap_or("");
            let v: f64 = raw.parse().map_err(|_| {
                anyhow!(
                    "{}:{line}: column {} (`{}`): {raw:?} is not a number",
                    path.display(),
                    c + 1,
                    header.get(c).unwrap_or("?")
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{}:{line}: column {} (`{}`): {raw:?} is not finite",
                    path.display(),
                    c + 1,
                    header.get(c).unwrap_or("?")
                );
            }
            Ok(v)
        };
        let id = rec.get(id_c).unwrap_or("").to_string();
        if id.is_empty() || id == "." || id == ".." || id.contains(['/', '\\']) {
            bail!(
                "{}:{line}: column {} (`id`): {id:?} is not usable as a folder name",
                path.display(),
                id_c + 1
            );
        }
        if rows.iter().any(|r| r.id == id) {
            bail!(
                "{}:{line}: column {} (`id`): {id:?} appears twice",
                path.display(),
                id_c + 1
            );
        }
        let base_height_m = match b_c {
            Some(c) if !rec.get(c).unwrap_or("").is_empty() => num(c)?,
            _ => 0.0,
        };
        rows.push(ParticipantRow {
            id,
            height_m: num(h_c)?,
            base_height_m,
        });
    }
    if rows.is_empty() {
        bail!("{}: no participants after the header", path.display());
    }
    Ok(rows)
}

fn run_study(args: StudyArgs) -> anyhow::Result<()> {
    let rows = read_participants(&args.participants)?;
    let mut people = Vec::with_capacity(rows.len());
    let mut paths = Vec::with_capacity(rows.len());
    for r in &rows {
        let s_path = args.dir.join(&r.id).join("static.csv");
        let o_path = args.dir.join(&r.id).join("optimized.csv");
        people.push(Participant {
            id: r.id.clone(),
            subject: Subject {
                height_m: r.height_m,
                head_height_m: args.common.head_height,
                base_height_m: r.base_height_m,
            },
            static_samples: read_hand(&s_path)?,
            optimized_samples: read_hand(&o_path)?,
        });
        paths.push((s_path, o_path));
    }
    let settings = Settings {
        ddof: args.common.ddof,
    };
    let study = StudyReport::compute(&people, &settings).map_err(|e| match e {
        MetricsError::Participant { id, source } => {
            let (s, o) = people
                .iter()
                .position(|p| p.id == id)
                .and_then(|i| paths.get(i))
                .map_or(
                    (Path::new("static.csv"), Path::new("optimized.csv")),
                    |(s, o)| (s.as_path(), o.as_path()),
                );
            anyhow!("participant {id:?}: {:#}", locate(*source, s, o))
        }
        e => anyhow!("{e}"),
    })?;
    if let Some(dir) = &args.common.plot {
        let plot_rows: Vec<PlotRow<'_>> = people
            .iter()
            .zip(&study.participants)
            .map(|(p, r)| {
                (
                    p.id.as_str(),
                    &p.subject,
                    p.static_samples.as_slice(),
                    p.optimized_samples.as_slice(),
                    &r.report,
                )
            })
            .collect();
        for p in plot_participants(dir, &plot_rows)? {
            eprintln!("wrote {}", p.display());
        }
    }
    if args.common.json {
        println!("{}", serde_json::to_string_pretty(&study)?);
    } else {
        print!("{}", study_table(&study));
    }
    Ok(())
}

fn study_table(s: &StudyReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<10}{:>8}{:>7}{:>11}{:>11}{:>10}{:>9}  {:<13}{:<13}",
        "id", "h_P (m)", "n", "lambda_x", "lambda_z", "xi max", "xi>=1", "lateral", "overhead"
    );
    for p in &s.participants {
        let r = &p.report;
        let _ = writeln!(
            out,
            "{:<10}{:>8.3}{:>7}{:>11}{:>11}{:>10.3}{:>8.1}%  {:<13}{:<13}",
            p.id,
            p.height_m,
            r.samples.optimized,
            pct(r.lambda_x),
            pct(r.lambda_z),
            r.xi.optimized.max,
            100.0 * r.xi.optimized.frac_at_or_above_1,
            yes_no(r.lateral_improved),
            yes_no(r.overhead_improved)
        );
    }
    let m = &s.summary;
    let spread = |sp: &ergo_metrics::Spread| {
        format!(
            "mean {} (std {:.1} %, min {}, max {})",
            pct(sp.mean),
            100.0 * sp.std,
            pct(sp.min),
            pct(sp.max)
        )
    };
    let n = m.participants;
    let _ = writeln!(out, "\n{n} participant(s); sigma with ddof = {}", s.ddof);
    let _ = writeln!(
        out,
        "lambda_x: {}; lateral improved for {}/{n}",
        spread(&m.lambda_x),
        m.lateral_improved
    );
    let _ = writeln!(
        out,
        "lambda_z: {}; overhead improved for {}/{n}; optimised hand at or above the shoulder for {}",
        spread(&m.lambda_z),
        m.overhead_improved,
        m.above_shoulder_optimized
    );
    out
}
