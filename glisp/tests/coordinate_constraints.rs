//! The coordinate restart (the default from 4 dimensions) with known constraints, and with
//! unknown-constraint labels: every candidate respects the known constraints, a restart
//! whose coordinate lines give no feasible candidate falls back to the ball around the best
//! (and moves more than one coordinate), and labelled runs are deterministic.

use glis::{Answer, Bounds, Glisp, LinearConstraints, Phase, Preference, Settings};

const DIM: usize = 4;

fn settings(seed: u64) -> Settings {
    Settings {
        budget: 30,
        initial: Some(8),
        seed,
        threads: 1,
        ..Default::default()
    }
}

/// A bowl whose minimum (0.6, …, 0.6) lies outside the constraints below.
fn bowl(t: &[f64]) -> f64 {
    t.iter().map(|v| (v - 0.6).powi(2)).sum()
}

/// `|t|² ≤ 0.5`.
fn disc(t: &[f64]) -> f64 {
    t.iter().map(|v| v * v).sum::<f64>() - 0.5
}

/// Squared distance from the diagonal `(1, …, 1)` minus `0.15²`: a thin tube that no line
/// parallel to an axis stays in for long (a step `s` along an axis moves `s √(3/4)` away
/// from the diagonal).
fn tube(t: &[f64]) -> f64 {
    let m = t.iter().sum::<f64>() / t.len() as f64;
    t.iter().map(|v| (v - m).powi(2)).sum::<f64>() - 0.15 * 0.15
}

/// Per restarting step (the last sample an active near-copy of the best, at `after: 1`,
/// `near: 0.01` of [`glis::Restart::COORDINATES`]) how many coordinates of the best the
/// candidate moves, and every candidate.
fn run(mut g: Glisp) -> (Vec<usize>, Vec<Vec<f64>>) {
    let (mut moves, mut candidates) = (Vec::new(), Vec::new());
    while !g.is_done() {
        let n = g.samples().len();
        let best = g.best_index().map(|i| g.samples()[i].scaled.clone());
        let q = g.ask().unwrap();
        if q.phase == Phase::Active {
            let best = best.unwrap();
            let s = 2.0 * (n as f64).powf(-1.0 / DIM as f64);
            let last = &g.samples()[n - 1];
            let d = last
                .scaled
                .iter()
                .zip(&best)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            if last.phase == Phase::Active && d <= 0.01 * s {
                let x = &g.samples()[n].scaled;
                moves.push(
                    x.iter()
                        .zip(&best)
                        .filter(|(a, b)| a.to_bits() != b.to_bits())
                        .count(),
                );
            }
        }
        candidates.push(q.candidate.clone());
        let pref = Preference::from_values(bowl(&q.candidate), bowl(&q.incumbent), 1e-4);
        g.tell(Answer::new(pref)).unwrap();
    }
    (moves, candidates)
}

fn cube() -> Bounds {
    Bounds::new(vec![-1.0; DIM], vec![1.0; DIM]).unwrap()
}

#[test]
fn with_a_nonlinear_constraint_every_candidate_is_feasible_and_blocked_lines_fall_back() {
    let mut restarts = 0;
    for seed in 0..3 {
        let g = Glisp::new(cube(), settings(seed))
            .unwrap()
            .with_nonlinear_constraint(Box::new(|t: &[f64]| vec![disc(t)]));
        let (moves, candidates) = run(g);
        restarts += moves.len();
        for c in &candidates {
            assert!(disc(c) <= 1e-9, "seed {seed}: {c:?}");
        }
    }
    assert!(restarts >= 1, "the disc runs never restarted");
    // In the tube no coordinate line through the best has a feasible point far enough from
    // it: the restart falls back to the ball and moves several coordinates.
    let mut fallbacks = 0;
    for seed in 0..3 {
        let g = Glisp::new(cube(), settings(seed))
            .unwrap()
            .with_nonlinear_constraint(Box::new(|t: &[f64]| vec![tube(t)]));
        let (moves, candidates) = run(g);
        fallbacks += moves.iter().filter(|&&m| m > 1).count();
        for c in &candidates {
            assert!(tube(c) <= 1e-9, "seed {seed}: {c:?}");
        }
    }
    assert!(fallbacks >= 1, "no restart fell back to the ball");
}

#[test]
fn with_a_linear_constraint_every_candidate_is_feasible() {
    // θ₁ + θ₂ + θ₃ + θ₄ ≤ 0.4 (the bowl's minimum has 2.4).
    let lin = LinearConstraints::new(vec![vec![1.0; DIM]], vec![0.4], DIM).unwrap();
    let mut restarts = 0;
    for seed in 0..3 {
        let s = Settings {
            linear: Some(lin.clone()),
            ..settings(seed)
        };
        let (moves, candidates) = run(Glisp::new(cube(), s).unwrap());
        restarts += moves.len();
        for c in &candidates {
            assert!(c.iter().sum::<f64>() <= 0.4 + 1e-9, "seed {seed}: {c:?}");
        }
    }
    assert!(restarts >= 1, "the constrained runs never restarted");
}

#[test]
fn with_unknown_constraint_labels_runs_end_deterministically() {
    let labelled = |seed: u64| {
        let mut g = Glisp::new(cube(), settings(seed)).unwrap();
        let mut bits = Vec::new();
        while !g.is_done() {
            let q = g.ask().unwrap();
            bits.push(q.candidate.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            let pref = Preference::from_values(bowl(&q.candidate), bowl(&q.incumbent), 1e-4);
            // Unknown to the optimiser: the candidates with θ₁ > 0.5 are infeasible.
            let a = if q.candidate[0] > 0.5 {
                Answer::new(pref).infeasible()
            } else {
                Answer::new(pref)
            };
            g.tell(a).unwrap();
        }
        (bits, g.samples().len())
    };
    for seed in 0..2 {
        let (a, n) = labelled(seed);
        assert_eq!(n, 30, "seed {seed}");
        assert_eq!(a, labelled(seed).0, "seed {seed}");
    }
}
