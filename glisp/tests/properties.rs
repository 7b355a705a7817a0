//! Property tests of the public API (issue item 8) and the save/load continuation.

use glis::{Answer, Bounds, Glisp, GlispError, LinearConstraints, Preference, Settings};
use proptest::prelude::*;

fn bowl(t: &[f64]) -> f64 {
    t.iter()
        .enumerate()
        .map(|(i, v)| (v - 0.1 * (i as f64 + 1.0)).powi(2))
        .sum()
}

fn pref(q: &glis::Query, f: fn(&[f64]) -> f64) -> Answer {
    Answer::new(Preference::from_values(
        f(&q.candidate),
        f(&q.incumbent),
        1e-4,
    ))
}

fn small(budget: usize, seed: u64) -> Settings {
    Settings {
        budget,
        initial: Some(4),
        seed,
        ..Default::default()
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn run_all(mut g: Glisp) -> Vec<Vec<u64>> {
    let mut out = Vec::new();
    while !g.is_done() {
        let q = g.ask().unwrap();
        out.push(bits(&q.candidate));
        g.tell(pref(&q, bowl)).unwrap();
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(32).min(32), ..ProptestConfig::default() })]

    #[test]
    fn scaling_round_trip(
        lo in proptest::collection::vec(-1e3f64..1e3, 1..5),
        w in proptest::collection::vec(1e-3f64..1e3, 5),
        u in proptest::collection::vec(0.0f64..=1.0, 5),
    ) {
        let hi: Vec<f64> = lo.iter().zip(&w).map(|(l, w)| l + w).collect();
        let b = Bounds::new(lo.clone(), hi.clone()).unwrap();
        let theta: Vec<f64> = lo.iter().zip(&w).zip(&u).map(|((l, w), u)| l + w * u).collect();
        let x = b.scale(&theta).unwrap();
        prop_assert!(x.iter().all(|v| (-1.0 - 1e-12..=1.0 + 1e-12).contains(v)));
        let back = b.unscale(&x).unwrap();
        for (i, (t, r)) in theta.iter().zip(&back).enumerate() {
            prop_assert!((t - r).abs() <= 1e-12 * (1.0 + t.abs() + w[i]), "{t} vs {r}");
        }
        prop_assert!(b.contains(&back));
    }

    /// Candidates lie in the box and satisfy the known linear constraint; the best is
    /// never dominated by a feasible sample in an answer; infeasible samples never become best.
    #[test]
    fn candidates_feasible_and_best_consistent(
        seed in 0u64..1000,
        infeasible_mask in proptest::collection::vec(any::<bool>(), 10),
    ) {
        let bounds = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]).unwrap();
        // τ̄ + k_s ≤ 0.7
        let lin = LinearConstraints::new(vec![vec![1.0, 1.0, 0.0]], vec![0.7], 3).unwrap();
        let s = Settings { linear: Some(lin.clone()), ..small(10, seed) };
        let mut g = Glisp::new(bounds.clone(), s).unwrap();
        while !g.is_done() {
            let q = g.ask().unwrap();
            prop_assert!(bounds.contains(&q.candidate), "{:?}", q.candidate);
            prop_assert_eq!(lin.violation(&q.candidate), 0.0);
            let mut a = pref(&q, bowl);
            if infeasible_mask[q.iteration - 1] { a = a.infeasible(); }
            g.tell(a).unwrap();
            let bi = g.best_index().unwrap();
            prop_assert!(g.samples()[bi].feasible || bi == 0);
        }
        let bi = g.best_index().unwrap();
        for c in g.answers() {
            let cand_feasible = g.samples()[c.candidate].feasible;
            if c.incumbent == bi && cand_feasible {
                prop_assert!(c.preference != Preference::Better, "best dominated: {c:?}");
            }
            if c.candidate == bi {
                prop_assert!(c.preference == Preference::Better || bi == 0 || c.incumbent == bi);
            }
        }
        // The best's value is the lowest among feasible samples reached by strict improvements.
        let hist = g.history();
        prop_assert_eq!(hist.last().unwrap().best.clone(), g.best().unwrap().to_vec());
    }

    #[test]
    fn deterministic_for_a_seed_and_save_load_is_bit_identical(seed in 0u64..1000, cut in 0usize..18) {
        let b = Bounds::new(vec![-2.0, -1.0], vec![2.0, 1.0]).unwrap();
        let a = run_all(Glisp::new(b.clone(), small(10, seed)).unwrap());
        let again = run_all(Glisp::new(b.clone(), small(10, seed)).unwrap());
        prop_assert_eq!(&a, &again);
        // Save after `cut` half-steps (ask or tell), load, continue.
        let mut g = Glisp::new(b, small(10, seed)).unwrap();
        let mut out = Vec::new();
        let mut steps = 0;
        while !g.is_done() {
            if steps == cut {
                g = Glisp::from_json(&g.to_json().unwrap()).unwrap();
            }
            let q = g.ask().unwrap();
            out.push(bits(&q.candidate));
            steps += 1;
            if steps == cut {
                g = Glisp::from_json(&g.to_json().unwrap()).unwrap();
            }
            g.tell(pref(&q, bowl)).unwrap();
            steps += 1;
        }
        prop_assert_eq!(a, out);
    }
}

#[test]
fn misuse_is_a_typed_error_that_changes_nothing() {
    let b = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut g = Glisp::new(b, small(5, 3)).unwrap();
    let before = g.to_json().unwrap();
    assert!(matches!(
        g.tell(Answer::new(Preference::Better)),
        Err(GlispError::NoPendingQuery { answers: 0 })
    ));
    assert_eq!(g.to_json().unwrap(), before);
    let q = g.ask().unwrap();
    assert_eq!(q.iteration, 2);
    // Asking again returns the same query and changes nothing.
    let snapshot = g.to_json().unwrap();
    assert_eq!(g.ask().unwrap(), q);
    assert_eq!(g.to_json().unwrap(), snapshot);
    g.tell(Answer::new(Preference::Worse)).unwrap();
    let after = g.to_json().unwrap();
    assert!(matches!(
        g.tell(Answer::new(Preference::Better)),
        Err(GlispError::AlreadyAnswered { iteration: 2 })
    ));
    assert_eq!(g.to_json().unwrap(), after);
    // Answer for a different (stale) query.
    let q3 = g.ask().unwrap();
    let pending = g.to_json().unwrap();
    assert!(matches!(
        g.tell_query(&q, Answer::new(Preference::Better)),
        Err(GlispError::WrongQuery {
            expected: 3,
            got: 2
        })
    ));
    assert_eq!(g.to_json().unwrap(), pending);
    g.tell_query(&q3, Answer::new(Preference::Better)).unwrap();
    while !g.is_done() {
        g.ask().unwrap();
        g.tell(Answer::new(Preference::Same)).unwrap();
    }
    let done = g.to_json().unwrap();
    assert!(matches!(
        g.ask(),
        Err(GlispError::BudgetExhausted {
            budget: 5,
            answers: 4
        })
    ));
    assert!(matches!(
        g.tell(Answer::new(Preference::Better)),
        Err(GlispError::BudgetExhausted { .. })
    ));
    assert_eq!(g.to_json().unwrap(), done);
}

#[test]
fn constructor_rejects_bad_input() {
    assert!(matches!(
        Bounds::new(vec![], vec![]),
        Err(GlispError::EmptyBounds)
    ));
    assert!(matches!(
        Bounds::new(vec![0.0], vec![0.0, 1.0]),
        Err(GlispError::BoundsLength { lower: 1, upper: 2 })
    ));
    assert!(matches!(
        Bounds::new(vec![0.0, f64::NAN], vec![1.0, 1.0]),
        Err(GlispError::NonFiniteBound { index: 1, .. })
    ));
    assert!(matches!(
        Bounds::new(vec![0.0, 2.0], vec![1.0, 1.0]),
        Err(GlispError::InvertedBound { index: 1, .. })
    ));
    let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
    for (s, field) in [
        (
            Settings {
                budget: 1,
                ..Default::default()
            },
            "budget",
        ),
        (
            Settings {
                initial: Some(20),
                ..Default::default()
            },
            "initial",
        ),
        (
            Settings {
                delta_e: f64::NAN,
                ..Default::default()
            },
            "delta_e",
        ),
        (
            Settings {
                epsilon: 0.0,
                ..Default::default()
            },
            "epsilon",
        ),
        (
            Settings {
                sigma: Some(-1.0),
                ..Default::default()
            },
            "sigma",
        ),
        (
            Settings {
                qp_max_iter: 0,
                ..Default::default()
            },
            "qp_max_iter",
        ),
    ] {
        match Glisp::new(b.clone(), s) {
            Err(GlispError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(matches!(
        LinearConstraints::new(vec![vec![1.0, 2.0]], vec![1.0], 1),
        Err(GlispError::LinearConstraintShape {
            row: 0,
            got: 2,
            expected: 1,
            ..
        })
    ));
    assert!(matches!(
        LinearConstraints::new(vec![vec![1.0]], vec![f64::INFINITY], 1),
        Err(GlispError::NonFiniteConstraint { row: 0, col: 1, .. })
    ));
    assert!(matches!(
        b.scale(&[0.5, 0.5]),
        Err(GlispError::DimensionMismatch {
            expected: 1,
            got: 2,
            ..
        })
    ));
}

#[test]
fn loading_refuses_other_versions_and_bad_json() {
    let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
    let mut g = Glisp::new(b, small(6, 0)).unwrap();
    g.ask().unwrap();
    let json = g.to_json().unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["format_version"] = serde_json::json!(2);
    assert!(matches!(
        Glisp::from_value(v.clone()),
        Err(GlispError::FormatVersion {
            found: 2,
            expected: 1
        })
    ));
    assert!(matches!(
        Glisp::from_json(&json[..json.len() / 2]),
        Err(GlispError::StateJson { .. })
    ));
    v["format_version"] = serde_json::json!(1);
    v["best"] = serde_json::json!(7);
    assert!(matches!(
        Glisp::from_value(v),
        Err(GlispError::StateInconsistent { field: "best", .. })
    ));
}

#[test]
fn nonlinear_constraint_must_be_reattached_and_is_respected() {
    let b = Bounds::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    let disc = || -> glis::NonlinearConstraint {
        Box::new(|t: &[f64]| vec![t[0] * t[0] + t[1] * t[1] - 0.5])
    };
    let mut g = Glisp::new(b, small(8, 2))
        .unwrap()
        .with_nonlinear_constraint(disc());
    let q = g.ask().unwrap();
    assert!(q.candidate[0].powi(2) + q.candidate[1].powi(2) <= 0.5);
    g.tell(pref(&q, bowl)).unwrap();
    let mut loaded = Glisp::from_json(&g.to_json().unwrap()).unwrap();
    assert!(matches!(
        loaded.ask(),
        Err(GlispError::MissingNonlinearConstraint)
    ));
    let mut loaded = loaded.with_nonlinear_constraint(disc());
    while !loaded.is_done() {
        let q = loaded.ask().unwrap();
        assert!(
            q.candidate[0].powi(2) + q.candidate[1].powi(2) <= 0.5 + 1e-12,
            "{:?}",
            q.candidate
        );
        loaded.tell(pref(&q, bowl)).unwrap();
    }
}

#[test]
fn recalibration_runs_at_the_papers_sample_counts() {
    let b = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]).unwrap();
    let s = Settings {
        budget: 15,
        initial: Some(6),
        ..Default::default()
    };
    assert_eq!(s.recalibration_points(3), vec![6, 8, 10, 12]);
    let mut g = Glisp::new(b, s).unwrap();
    g.minimize(|q| pref(q, bowl)).unwrap();
    let at: Vec<usize> = g.recalibrations().iter().map(|r| r.samples).collect();
    assert_eq!(at, vec![6, 8, 10, 12]);
    for r in g.recalibrations() {
        let ratio = r.epsilon_after / r.epsilon_before;
        assert!(glis::alpha_grid().iter().any(|a| (a - ratio).abs() < 1e-12));
        assert_eq!(r.errors.len(), 10);
    }
    assert_eq!(
        g.epsilon(),
        g.recalibrations().last().unwrap().epsilon_after
    );
    let phases: Vec<glis::Phase> = g.samples().iter().map(|s| s.phase).collect();
    assert_eq!(
        phases
            .iter()
            .filter(|p| **p == glis::Phase::Initial)
            .count(),
        6
    );
    assert_eq!(g.samples().len(), 15);
}

#[test]
fn c_glisp_steers_away_from_an_infeasible_region() {
    // Unknown constraint: θ₀ > 0.5 is infeasible; the optimum of the bowl-like f is inside it.
    let f = |t: &[f64]| (t[0] - 0.9).powi(2) + (t[1] - 0.5).powi(2);
    let b = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut g = Glisp::new(b, small(20, 5)).unwrap();
    let best = g
        .minimize(|q| {
            // As a person (or a kinematics check) would: an infeasible run is worse.
            let feasible = q.candidate[0] <= 0.5;
            let p = if feasible {
                Preference::from_values(f(&q.candidate), f(&q.incumbent), 1e-4)
            } else {
                Preference::Worse
            };
            Answer {
                preference: p,
                feasible: Some(feasible),
                satisfactory: None,
            }
        })
        .unwrap();
    assert!(best[0] <= 0.5, "infeasible best {best:?}");
    let infeasible_active = g
        .samples()
        .iter()
        .filter(|s| s.phase == glis::Phase::Active && !s.feasible)
        .count();
    let active = g
        .samples()
        .iter()
        .filter(|s| s.phase == glis::Phase::Active)
        .count();
    assert!(
        infeasible_active * 2 < active,
        "{infeasible_active} of {active} active samples infeasible"
    );
}

#[test]
fn finds_a_good_point_of_a_smooth_function() {
    let b = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]).unwrap();
    let f = |t: &[f64]| {
        ((t[0] - 0.05) / 0.08).powi(2)
            + ((t[1] - 0.55) / 0.4).powi(2)
            + ((t[2] - 1.2) / 0.5).powi(2)
    };
    let mut worst_initial = 0.0f64;
    let mut g = Glisp::new(
        b,
        Settings {
            budget: 25,
            ..Default::default()
        },
    )
    .unwrap();
    let best = g
        .minimize(|q| {
            Answer::new(Preference::from_values(
                f(&q.candidate),
                f(&q.incumbent),
                1e-4,
            ))
        })
        .unwrap();
    for s in g
        .samples()
        .iter()
        .filter(|s| s.phase == glis::Phase::Initial)
    {
        worst_initial = worst_initial.max(f(&s.theta));
    }
    let best_initial = g
        .samples()
        .iter()
        .filter(|s| s.phase == glis::Phase::Initial)
        .map(|s| f(&s.theta))
        .fold(f64::INFINITY, f64::min);
    assert!(f(&best) <= best_initial, "{} > {}", f(&best), best_initial);
    assert!(f(&best) < 0.05, "f(best) = {}", f(&best));
}

#[test]
fn an_infeasible_first_sample_is_labelled_and_beaten_by_the_first_feasible_one() {
    let b = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut g = Glisp::new(b, small(8, 5)).unwrap();
    // Only while the first query is pending; otherwise an error that changes nothing.
    let fresh = g.to_json().unwrap();
    assert!(matches!(
        g.mark_incumbent_infeasible(),
        Err(GlispError::NotFirstComparison {
            answers: 0,
            pending: false
        })
    ));
    assert_eq!(g.to_json().unwrap(), fresh);
    g.ask().unwrap();
    g.mark_incumbent_infeasible().unwrap();
    g.mark_incumbent_infeasible().unwrap(); // idempotent
    assert!(!g.samples()[0].feasible);
    // Saved and loaded with the label.
    let mut g = Glisp::from_json(&g.to_json().unwrap()).unwrap();
    assert!(!g.samples()[0].feasible);
    // θ_2 infeasible too: θ* stays θ_1 (nothing feasible yet).
    g.tell(Answer::new(Preference::Worse).infeasible()).unwrap();
    assert_eq!(g.best_index(), Some(0));
    let answered = g.to_json().unwrap();
    assert!(matches!(
        g.mark_incumbent_infeasible(),
        Err(GlispError::NotFirstComparison {
            answers: 1,
            pending: false
        })
    ));
    assert_eq!(g.to_json().unwrap(), answered);
    g.ask().unwrap();
    let pending = g.to_json().unwrap();
    assert!(g.mark_incumbent_infeasible().is_err());
    assert_eq!(g.to_json().unwrap(), pending);
    // θ_3 feasible, answered "worse": it still becomes θ* (θ_1 is infeasible) …
    g.tell(Answer::new(Preference::Worse)).unwrap();
    assert_eq!(g.best_index(), Some(2));
    // … and afterwards only a strict "better" of a feasible candidate moves θ*.
    g.ask().unwrap();
    g.tell(Answer::new(Preference::Worse)).unwrap();
    assert_eq!(g.best_index(), Some(2));
    // The history agrees with best().
    let hist = g.history();
    assert_eq!(hist[0].best, g.samples()[0].theta);
    assert_eq!(hist[1].best, g.samples()[2].theta);
    assert_eq!(hist.last().unwrap().best, g.best().unwrap().to_vec());
}
