//! The text tables of the metrics: one participant, and a study.

use ergo_metrics::{Report, StudyReport, Subject};
use std::fmt::Write as _;
use std::path::Path;

/// The table of `copaint metrics` for two recorded hand traces with the default settings
/// (population σ, default head height): what `copaint session` prints at its end.
pub fn report_text(
    s_path: &Path,
    o_path: &Path,
    height_m: f64,
    base_height_m: f64,
) -> anyhow::Result<String> {
    let subject = Subject::new(height_m).with_base_height(base_height_m);
    let (report, ..) = copaint::metrics::participant(
        s_path,
        o_path,
        &subject,
        &ergo_metrics::Settings::default(),
    )?;
    Ok(participant(&report, &subject, s_path, o_path))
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
pub fn participant(r: &Report, subject: &Subject, s_path: &Path, o_path: &Path) -> String {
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

/// The table of a study.
pub fn study(s: &StudyReport) -> String {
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
