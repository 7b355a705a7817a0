//! Pictures of a study, as SVG and PNG: the θ tested at each iteration and θ* after it (the
//! paper's Fig. "PBO_iterations"), and the robot's flange path in the x–z plane in the
//! optimised test (commanded vs actual).

use anyhow::anyhow;
use copaint::study::StudyReport;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 90, 200),
    RGBColor(214, 39, 40),
    RGBColor(46, 160, 67),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// The legend box of a chart's labelled series.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

fn theta_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &StudyReport,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let names = ["τ̄ (1/s)", "k_s", "k_m"];
    let bounds = [
        (copaint::theta::LOWER[0], copaint::theta::UPPER[0]),
        (copaint::theta::LOWER[1], copaint::theta::UPPER[1]),
        (copaint::theta::LOWER[2], copaint::theta::UPPER[2]),
    ];
    let n = report.budget.max(2) as f64;
    let areas = root.split_evenly((3, 1));
    for (d, area) in areas.iter().enumerate() {
        let (lo, hi) = bounds[d];
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .caption(
                format!("{}: tested (dots) and θ* (line) per iteration", names[d]),
                ("sans-serif", 15),
            )
            .build_cartesian_2d(0.5..n + 0.5, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for (i, p) in report.participants.iter().enumerate() {
            let c = color(i);
            let tested = p
                .iterations
                .iter()
                .enumerate()
                .map(|(k, it)| ((k + 1) as f64, it.theta[d], it.feasible));
            chart
                .draw_series(tested.map(|(x, y, feasible)| {
                    if feasible {
                        Circle::new((x, y), 3, c.filled())
                    } else {
                        Circle::new((x, y), 4, c.stroke_width(1))
                    }
                }))
                .map_err(err)?;
            let best: Vec<(f64, f64)> = p
                .iterations
                .iter()
                .enumerate()
                .filter_map(|(k, it)| it.best.get(d).map(|v| ((k + 1) as f64, *v)))
                .collect();
            chart
                .draw_series(LineSeries::new(best, c.stroke_width(2)))
                .map_err(err)?
                .label(p.id.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                });
        }
        if d == 0 {
            draw_legend(&mut chart)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

fn trajectory_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &StudyReport,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let all = report.participants.iter().flat_map(|p| p.trajectory.iter());
    let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in all {
        for v in [s.commanded, s.actual] {
            x0 = x0.min(v[0]);
            x1 = x1.max(v[0]);
            z0 = z0.min(v[2]);
            z1 = z1.max(v[2]);
        }
    }
    if x0 > x1 {
        (x0, x1, z0, z1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = 0.05 * ((x1 - x0).max(z1 - z0)).max(0.01);
    let mut chart = ChartBuilder::on(root)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(48)
        .caption(
            "flange path in the optimised test (x–z, base frame): commanded (thin), actual (thick)",
            ("sans-serif", 15),
        )
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (z0 - pad)..(z1 + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("z (m)")
        .draw()
        .map_err(err)?;
    for (i, p) in report.participants.iter().enumerate() {
        let c = color(i);
        chart
            .draw_series(LineSeries::new(
                p.trajectory
                    .iter()
                    .map(|s| (s.commanded[0], s.commanded[2])),
                c.mix(0.5).stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                p.trajectory.iter().map(|s| (s.actual[0], s.actual[2])),
                c.stroke_width(3),
            ))
            .map_err(err)?
            .label(p.id.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(3)));
    }
    draw_legend(&mut chart)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Draws `$draw` into `DIR/STEM.svg` and `DIR/STEM.png` (a macro: the drawing function is
/// generic over the backend, whose lifetime a function pointer cannot abstract over).
macro_rules! write_both {
    ($dir:expr, $stem:expr, $size:expr, $report:expr, $draw:ident) => {{
        super::plots::register_font()?;
        let svg = $dir.join(format!("{}.svg", $stem));
        {
            let root = SVGBackend::new(&svg, $size).into_drawing_area();
            $draw(&root, $report)?;
        }
        let png = $dir.join(format!("{}.png", $stem));
        {
            let root = BitMapBackend::new(&png, $size).into_drawing_area();
            $draw(&root, $report)?;
        }
        Ok(vec![svg, png])
    }};
}

/// Writes `DIR/STEM.svg` and `.png`: θ tested per iteration and θ* after it, per participant.
pub fn plot_theta_trends(
    dir: &Path,
    stem: &str,
    report: &StudyReport,
) -> anyhow::Result<Vec<PathBuf>> {
    write_both!(dir, stem, (760, 760), report, theta_panels)
}

/// Writes `DIR/STEM.svg` and `.png`: the flange path of each participant's optimised test.
pub fn plot_trajectories(
    dir: &Path,
    stem: &str,
    report: &StudyReport,
) -> anyhow::Result<Vec<PathBuf>> {
    write_both!(dir, stem, (720, 560), report, trajectory_panel)
}
