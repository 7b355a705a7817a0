//! Cost of one `ask` + `tell` (criterion): an active iteration and a recalibrating one on the
//! paper's 3-D problem (N = 15, N̄ = 6), an active one with 40 samples and a recalibrating one
//! with 32 samples (Hartman-3 budget, N = 50, N̄ = 15); the last two also with every QP solved
//! by clarabel (`QpSolver::Clarabel`) for the ratio; and the largest iterations of the
//! multi-modal suite: an active one with 59 samples and a recalibrating one with 48 samples
//! in 6-D (Hartman-6 budget, N = 60, N̄ = 15); and a restarting active one in 6-D (the
//! default coordinate restart from 4 dimensions: the state just after an active "better",
//! whose next ask moves one coordinate of the new best).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use glis::{Answer, Bounds, Glisp, Preference, QpSolver, Settings};

/// The paper's smooth 3-D function, extended by `Σ (θ_j − 0.3)²` beyond the third coordinate.
fn f(t: &[f64]) -> f64 {
    let u = (t[0] - 0.045) / 0.04;
    let v = (t[1] - 0.55) / 0.2;
    let w = (t[2] - 1.15) / 0.25;
    let rest: f64 = t[3..].iter().map(|x| (x - 0.3).powi(2)).sum();
    u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w + rest
}

fn answer(q: &glis::Query) -> Answer {
    Answer::new(Preference::from_values(
        f(&q.candidate),
        f(&q.incumbent),
        1e-4,
    ))
}

/// An optimiser state (JSON) with `samples` answered samples.
fn prepared(
    dim: usize,
    budget: usize,
    initial: usize,
    samples: usize,
    qp_solver: QpSolver,
) -> String {
    let (mut lower, mut upper) = (vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]);
    lower.resize(dim, 0.0);
    upper.resize(dim, 1.0);
    let b = Bounds::new(lower, upper).unwrap();
    let s = Settings {
        budget,
        initial: Some(initial),
        qp_solver,
        ..Default::default()
    };
    let mut g = Glisp::new(b, s).unwrap();
    while g.samples().len() < samples {
        let q = g.ask().unwrap();
        g.tell(answer(&q)).unwrap();
    }
    g.to_json().unwrap()
}

/// A 6-D state (N = 60, N̄ = 15) of at least 40 samples whose last sample is an active new
/// best and whose next ask does not recalibrate, so the next ask restarts (the default
/// [`glis::Restart::COORDINATES`] has `after: 1`), with its sample count.
fn restarting() -> (String, usize) {
    let (mut lower, mut upper) = (vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]);
    lower.resize(6, 0.0);
    upper.resize(6, 1.0);
    let b = Bounds::new(lower, upper).unwrap();
    let s = Settings {
        budget: 60,
        initial: Some(15),
        ..Default::default()
    };
    let recalibrating = s.recalibration_points(6);
    let mut g = Glisp::new(b, s).unwrap();
    while !g.is_done() {
        let n = g.samples().len();
        let last_is_new_best =
            g.best_index() == Some(n - 1) && g.samples()[n - 1].phase == glis::Phase::Active;
        if n >= 40 && last_is_new_best && !recalibrating.contains(&n) {
            return (g.to_json().unwrap(), n);
        }
        let q = g.ask().unwrap();
        g.tell(answer(&q)).unwrap();
    }
    panic!("no active new best after 40 samples");
}

fn bench(c: &mut Criterion) {
    let (act, ipm) = (QpSolver::ActiveSet, QpSolver::Clarabel);
    let cases = [
        ("active ask+tell, paper 3-D, 9 samples", 3, 15, 6, 9, act),
        (
            "recalibrating ask+tell, paper 3-D, 12 samples",
            3,
            15,
            6,
            12,
            act,
        ),
        ("active ask+tell, 3-D, 40 samples", 3, 50, 15, 40, act),
        (
            "active ask+tell, 3-D, 40 samples, clarabel",
            3,
            50,
            15,
            40,
            ipm,
        ),
        (
            "recalibrating ask+tell, 3-D, 32 samples",
            3,
            50,
            15,
            32,
            act,
        ),
        (
            "recalibrating ask+tell, 3-D, 32 samples, clarabel",
            3,
            50,
            15,
            32,
            ipm,
        ),
        ("active ask+tell, 6-D, 59 samples", 6, 60, 15, 59, act),
        (
            "recalibrating ask+tell, 6-D, 48 samples",
            6,
            60,
            15,
            48,
            act,
        ),
    ]
    .map(|(name, dim, budget, initial, samples, solver)| {
        (name, prepared(dim, budget, initial, samples, solver))
    });
    let (json, n) = restarting();
    let name = format!("restarting active ask+tell, 6-D, {n} samples (coordinate restart)");
    let cases = cases.map(|(name, json)| (name.to_string(), json));
    for (name, json) in cases.into_iter().chain([(name, json)]) {
        c.bench_function(&name, |bch| {
            bch.iter_batched(
                || Glisp::from_json(&json).unwrap(),
                |mut g| {
                    let q = g.ask().unwrap();
                    g.tell(answer(&q)).unwrap();
                    g
                },
                BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
