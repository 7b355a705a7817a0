//! Our side of the comparison with the authors' `glis` 2.0.2 (driven by `bench/compare.py`,
//! which runs both in one go): the spec's benchmark suite with synthetic preferences over
//! several seeds. Prints one JSON object per (problem, seed) with the final gap
//! `f(θ*) − f*`, the time of each active `ask`+`tell` and of each recalibrating one.
//!
//! `cargo run --release -p glis --example glis_compare -- [SEEDS] [PROBLEM] [FIRST_SEED]`

use glis::{Answer, Bounds, Glisp, Preference, Settings};
use std::f64::consts::PI;
use std::time::Instant;

/// A benchmark problem: f, box, f*, budget N, initial N̄.
struct Problem {
    name: &'static str,
    f: fn(&[f64]) -> f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    f_star: f64,
    budget: usize,
    initial: usize,
}

fn camel(x: &[f64]) -> f64 {
    let (a, b) = (x[0], x[1]);
    (4.0 - 2.1 * a * a + a.powi(4) / 3.0) * a * a + a * b + (-4.0 + 4.0 * b * b) * b * b
}

fn branin(x: &[f64]) -> f64 {
    let (a, b) = (x[0], x[1]);
    let (bb, c, r, s, t) = (5.1 / (4.0 * PI * PI), 5.0 / PI, 6.0, 10.0, 1.0 / (8.0 * PI));
    (b - bb * a * a + c * a - r).powi(2) + s * (1.0 - t) * a.cos() + s
}

/// Hartman's family `−Σᵢ cᵢ exp(−Σⱼ a_ij (x_j − p_ij)²)` with the standard `c`.
fn hartman<const D: usize>(a: &[[f64; D]; 4], p: &[[f64; D]; 4], x: &[f64]) -> f64 {
    const C: [f64; 4] = [1.0, 1.2, 3.0, 3.2];
    -(0..4)
        .map(|i| {
            let e: f64 = (0..D).map(|j| a[i][j] * (x[j] - p[i][j]).powi(2)).sum();
            C[i] * (-e).exp()
        })
        .sum::<f64>()
}

fn hartman3(x: &[f64]) -> f64 {
    const A: [[f64; 3]; 4] = [
        [3.0, 10.0, 30.0],
        [0.1, 10.0, 35.0],
        [3.0, 10.0, 30.0],
        [0.1, 10.0, 35.0],
    ];
    const P: [[f64; 3]; 4] = [
        [0.3689, 0.1170, 0.2673],
        [0.4699, 0.4387, 0.7470],
        [0.1091, 0.8732, 0.5547],
        [0.0381, 0.5743, 0.8828],
    ];
    hartman(&A, &P, x)
}

fn one_d(x: &[f64]) -> f64 {
    let x = x[0];
    (1.0 + x * (2.0 * x).sin() * (3.0 * x).cos() / (1.0 + x * x)).powi(2) + x * x / 12.0 + x / 10.0
}

/// Smooth 3-D function on the paper's box θ = [τ̄, k_s, k_m]; minimum 0 at (0.045, 0.55, 1.15).
fn paper3(t: &[f64]) -> f64 {
    let u = (t[0] - 0.045) / 0.04;
    let v = (t[1] - 0.55) / 0.2;
    let w = (t[2] - 1.15) / 0.25;
    u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w
}

/// Levy in `d` dimensions (separable): minimum 0 at `x = 1`.
fn levy(x: &[f64]) -> f64 {
    let w = |v: f64| 1.0 + (v - 1.0) / 4.0;
    let d = x.len();
    let (w1, wd) = (w(x[0]), w(x[d - 1]));
    let mid: f64 = x[..d - 1]
        .iter()
        .map(|&v| {
            let wi = w(v);
            (wi - 1.0).powi(2) * (1.0 + 10.0 * (PI * wi + 1.0).sin().powi(2))
        })
        .sum();
    (PI * w1).sin().powi(2) + mid + (wd - 1.0).powi(2) * (1.0 + (2.0 * PI * wd).sin().powi(2))
}

/// Shekel with `m = 10` terms on `[0, 10]⁴`: minimum −10.5364 near `(4, 4, 4, 4)`.
fn shekel(x: &[f64]) -> f64 {
    const A: [[f64; 4]; 10] = [
        [4.0, 4.0, 4.0, 4.0],
        [1.0, 1.0, 1.0, 1.0],
        [8.0, 8.0, 8.0, 8.0],
        [6.0, 6.0, 6.0, 6.0],
        [3.0, 7.0, 3.0, 7.0],
        [2.0, 9.0, 2.0, 9.0],
        [5.0, 5.0, 3.0, 3.0],
        [8.0, 1.0, 8.0, 1.0],
        [6.0, 2.0, 6.0, 2.0],
        [7.0, 3.6, 7.0, 3.6],
    ];
    const C: [f64; 10] = [0.1, 0.2, 0.2, 0.4, 0.4, 0.6, 0.3, 0.7, 0.5, 0.5];
    -(0..10)
        .map(|i| {
            let s: f64 = (0..4).map(|j| (x[j] - A[i][j]).powi(2)).sum();
            1.0 / (s + C[i])
        })
        .sum::<f64>()
}

/// Michalewicz (`m = 10`, separable) on `[0, π]ᵈ`.
fn michalewicz(x: &[f64]) -> f64 {
    -x.iter()
        .enumerate()
        .map(|(i, &v)| v.sin() * ((i + 1) as f64 * v * v / PI).sin().powi(20))
        .sum::<f64>()
}

/// Hartman-6 on `[0, 1]⁶`: minimum −3.32237.
fn hartman6(x: &[f64]) -> f64 {
    const A: [[f64; 6]; 4] = [
        [10.0, 3.0, 17.0, 3.5, 1.7, 8.0],
        [0.05, 10.0, 17.0, 0.1, 8.0, 14.0],
        [3.0, 3.5, 1.7, 10.0, 17.0, 8.0],
        [17.0, 8.0, 0.05, 10.0, 0.1, 14.0],
    ];
    const P: [[f64; 6]; 4] = [
        [0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886],
        [0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991],
        [0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650],
        [0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381],
    ];
    hartman(&A, &P, x)
}

fn problems() -> Vec<Problem> {
    // f* of the 1-D function: dense grid plus golden-section refinement.
    let mut x0 = -3.0;
    let mut best = f64::INFINITY;
    for i in 0..=600_000 {
        let x = -3.0 + 6.0 * i as f64 / 600_000.0;
        let v = one_d(&[x]);
        if v < best {
            best = v;
            x0 = x;
        }
    }
    vec![
        Problem {
            name: "camel",
            f: camel,
            lower: vec![-2.0, -1.0],
            upper: vec![2.0, 1.0],
            f_star: -1.031_628_453_489_877,
            budget: 40,
            initial: 10,
        },
        Problem {
            name: "branin",
            f: branin,
            lower: vec![-5.0, 0.0],
            upper: vec![10.0, 15.0],
            f_star: 0.397_887_357_729_738,
            budget: 40,
            initial: 10,
        },
        Problem {
            name: "hartman3",
            f: hartman3,
            lower: vec![0.0; 3],
            upper: vec![1.0; 3],
            f_star: -3.862_782_147_820_755,
            budget: 50,
            initial: 15,
        },
        Problem {
            name: "one_d",
            f: one_d,
            lower: vec![-3.0],
            upper: vec![3.0],
            f_star: one_d(&[x0]),
            budget: 25,
            initial: 10,
        },
        Problem {
            name: "paper3",
            f: paper3,
            lower: vec![0.02, 0.3, 1.0],
            upper: vec![0.1, 0.7, 1.5],
            f_star: 0.0,
            budget: 15,
            initial: 6,
        },
        Problem {
            name: "levy4",
            f: levy,
            lower: vec![-10.0; 4],
            upper: vec![10.0; 4],
            f_star: 0.0,
            budget: 60,
            initial: 15,
        },
        Problem {
            name: "shekel4",
            f: shekel,
            lower: vec![0.0; 4],
            upper: vec![10.0; 4],
            f_star: -10.536_409_816_692_05,
            budget: 60,
            initial: 15,
        },
        Problem {
            name: "michalewicz5",
            f: michalewicz,
            lower: vec![0.0; 5],
            upper: vec![PI; 5],
            f_star: -4.687_658_179_087_82,
            budget: 60,
            initial: 15,
        },
        Problem {
            name: "hartman6",
            f: hartman6,
            lower: vec![0.0; 6],
            upper: vec![1.0; 6],
            f_star: -3.322_368_011_415_515,
            budget: 60,
            initial: 15,
        },
    ]
}

/// Knobs for choosing the PSO termination by benchmark: `GLIS_PSO_ITERS`, `GLIS_PSO_STALL`,
/// `GLIS_PSO_PARTICLES`, `GLIS_PSO_MINFUNC` (pyswarm's rule, × ΔĴ), `GLIS_PSO_POLISH` (0/1), `GLIS_RECALIBRATE` (0/1), `GLIS_DIVERSIFY` (`AFTER,RADIUS[,UNTIL]`), `GLIS_RESTART` (`AFTER,NEAR,RADIUS[,axes]`), `GLIS_SCALE_DELTA` (`M`: C-GLISp's scaled exploration when the budget exceeds `M`; 0 for every budget), `GLIS_LAMBDA`, `GLIS_DELTA_E`, `GLIS_THREADS`, `GLIS_LHS`.
fn tune(s: &mut Settings) -> Result<(), Box<dyn std::error::Error>> {
    let var = |k: &str| std::env::var(k).ok();
    if let Some(v) = var("GLIS_PSO_ITERS") {
        s.pso.max_iterations = v.parse()?;
    }
    if let Some(v) = var("GLIS_PSO_STALL") {
        s.pso.stall_iterations = v.parse()?;
    }
    if let Some(v) = var("GLIS_MIN_DIST") {
        s.min_distance = v.parse()?;
    }
    if let Some(v) = var("GLIS_PSO_TOL") {
        s.pso.stall_tolerance = v.parse()?;
    }
    if let Some(v) = var("GLIS_PSO_MINFUNC") {
        s.pso.min_improvement = v.parse()?;
    }
    if let Some(v) = var("GLIS_PSO_PARTICLES") {
        s.pso.particles = v.parse()?;
    }
    if let Some(v) = var("GLIS_PSO_POLISH") {
        s.pso.polish = v == "1";
    }
    if let Some(v) = var("GLIS_LAMBDA") {
        s.lambda = v.parse()?;
    }
    if let Some(v) = var("GLIS_DELTA_E") {
        s.delta_e = v.parse()?;
    }
    if let Some(v) = var("GLIS_LHS") {
        s.lhs_designs = v.parse()?;
    }
    if let Some(v) = var("GLIS_THREADS") {
        s.threads = v.parse()?;
    }
    if let Some(v) = var("GLIS_RECALIBRATE") {
        s.recalibrate = v == "1";
    }
    if let Some(v) = var("GLIS_SCALE_DELTA") {
        s.scale_delta = s.budget > v.parse::<usize>()?;
    }
    if let Some(v) = var("GLIS_RESTART") {
        // "AFTER,NEAR,RADIUS[,axes]", e.g. "1,0.01,0.25" or "1,0.01,0.25,axes"
        let w: Vec<&str> = v.split(',').collect();
        let (&[after, near, radius], axes) = match w[..] {
            [a, n, r] => (&[a, n, r], false),
            [a, n, r, "axes"] => (&[a, n, r], true),
            _ => return Err("GLIS_RESTART=AFTER,NEAR,RADIUS[,axes]".into()),
        };
        s.restart = Some(glis::Restart {
            after: after.parse()?,
            near: near.parse()?,
            radius: radius.parse()?,
            along_axes: axes,
        });
    }
    if let Some(v) = var("GLIS_RESTART_FROM_DIM") {
        // "off" (the paper's configuration in every dimension) or the first dimension
        s.restart_from_dim = match v.as_str() {
            "off" => None,
            m => Some(m.parse()?),
        };
    }
    if let Some(v) = var("GLIS_DIVERSIFY") {
        // "AFTER,RADIUS[,UNTIL]", e.g. "5,0.25" or "5,0.25,0.75"
        let parts: Vec<&str> = v.split(',').collect();
        if !(2..=3).contains(&parts.len()) {
            return Err("GLIS_DIVERSIFY=AFTER,RADIUS[,UNTIL]".into());
        }
        s.diversify = Some(glis::Diversification {
            after: parts[0].parse()?,
            radius: parts[1].parse()?,
            until: parts.get(2).map_or(Ok(1.0), |e| e.parse())?,
        });
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args.get(1).map_or(Ok(20), |s| s.parse())?;
    let only = args.get(2).cloned().filter(|p| p != "all");
    let first: u64 = args.get(3).map_or(Ok(0), |s| s.parse())?;
    for p in problems() {
        if only.as_deref().is_some_and(|o| o != p.name) {
            continue;
        }
        for seed in first..first + seeds {
            let mut settings = Settings {
                budget: p.budget,
                initial: Some(p.initial),
                seed,
                ..Default::default()
            };
            tune(&mut settings)?;
            let mut opt = Glisp::new(Bounds::new(p.lower.clone(), p.upper.clone())?, settings)?;
            let (mut active_s, mut recal_s) = (Vec::new(), Vec::new());
            while !opt.is_done() {
                let recals = opt.recalibrations().len();
                let t0 = Instant::now();
                let q = opt.ask()?;
                let pref = Preference::from_values((p.f)(&q.candidate), (p.f)(&q.incumbent), 1e-4);
                opt.tell(Answer::new(pref))?;
                let dt = t0.elapsed().as_secs_f64();
                if opt.recalibrations().len() > recals {
                    recal_s.push(dt);
                } else if q.phase == glis::Phase::Active {
                    active_s.push(dt);
                }
            }
            let best = opt.best().ok_or("no best")?;
            let gap = (p.f)(best) - p.f_star;
            println!(
                "{}",
                serde_json::json!({"impl": "rust", "problem": p.name, "seed": seed, "gap": gap,
                    "best": best, "best_index": opt.best_index(),
                    "scaled": opt.samples().iter().map(|s| s.scaled.clone()).collect::<Vec<_>>(),
                    "f_star": p.f_star, "active_s": active_s, "recal_s": recal_s,
                    "epsilons": opt.recalibrations().iter().map(|r| r.epsilon_after).collect::<Vec<_>>()})
            );
        }
    }
    Ok(())
}
