//! `Settings::restart`: after `after` active samples in a row within `near · s` of `θ*`
//! (`s = 2 n^(−1/d)`), the candidate keeps `radius · s` from `θ*`; off by default and absent
//! from default states.

use glis::{Answer, Bounds, Glisp, Preference, Restart, Settings};

fn settings(restart: Option<Restart>, seed: u64) -> Settings {
    Settings {
        budget: 30,
        initial: Some(6),
        seed,
        threads: 1,
        restart,
        ..Default::default()
    }
}

/// A smooth bowl: the exploitation creeps around `θ*` in tiny steps.
fn bowl(t: &[f64]) -> f64 {
    t.iter().map(|v| (v - 0.3).powi(2)).sum()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn spacing(n: usize, dim: usize) -> f64 {
    2.0 * (n as f64).powf(-1.0 / dim as f64)
}

/// Per active query: (whether the rule's condition held before it, the candidate's distance
/// to `θ*`, `radius · s`), and every candidate's bits.
#[allow(clippy::type_complexity)]
fn run(restart: Option<Restart>, seed: u64) -> (Vec<(bool, f64, f64)>, Vec<Vec<u64>>) {
    let b = Bounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
    let mut g = Glisp::new(b.clone(), settings(restart.clone(), seed)).unwrap();
    let (mut steps, mut bits) = (Vec::new(), Vec::new());
    let r = restart.unwrap_or(Restart {
        after: 1,
        near: 0.01,
        radius: 0.25,
        along_axes: false,
    });
    while !g.is_done() {
        let n = g.samples().len();
        let best = g.best_index().map(|i| g.samples()[i].scaled.clone());
        let q = g.ask().unwrap();
        if q.phase == glis::Phase::Active {
            let best = best.unwrap();
            let s = spacing(n, 2);
            let recent = &g.samples()[n.saturating_sub(r.after)..n];
            let creeping = recent.len() == r.after
                && recent.iter().all(|x| {
                    x.phase == glis::Phase::Active && dist(&x.scaled, &best) <= r.near * s
                });
            let x = b.scale(&q.candidate).unwrap();
            steps.push((creeping, dist(&x, &best), r.radius * s));
        }
        bits.push(q.candidate.iter().map(|v| v.to_bits()).collect());
        let pref = Preference::from_values(bowl(&q.candidate), bowl(&q.incumbent), 1e-4);
        g.tell(Answer::new(pref)).unwrap();
    }
    (steps, bits)
}

/// Every candidate's bits of a run on the bowl in `[−1, 1]^dim`, its state saved and loaded
/// when it has `cut` samples.
fn resumed(r: &Restart, dim: usize, seed: u64, cut: usize) -> Vec<Vec<u64>> {
    let b = Bounds::new(vec![-1.0; dim], vec![1.0; dim]).unwrap();
    let mut g = Glisp::new(b, settings(Some(r.clone()), seed)).unwrap();
    let mut bits = Vec::new();
    while !g.is_done() {
        if g.samples().len() == cut {
            g = Glisp::from_json(&g.to_json().unwrap()).unwrap();
        }
        let q = g.ask().unwrap();
        bits.push(q.candidate.iter().map(|v| v.to_bits()).collect());
        let pref = Preference::from_values(bowl(&q.candidate), bowl(&q.incumbent), 1e-4);
        g.tell(Answer::new(pref)).unwrap();
    }
    bits
}

#[test]
fn after_near_copies_the_candidate_keeps_the_radius_from_the_best() {
    let r = Restart {
        after: 1,
        near: 0.05,
        radius: 0.5,
        along_axes: false,
    };
    let mut restarts = 0;
    for seed in 0..4 {
        let (steps, _) = run(Some(r.clone()), seed);
        for &(creeping, d, rho) in &steps {
            if creeping {
                restarts += 1;
                assert!(d >= 0.99 * rho, "seed {seed}: {d} < {rho}");
            }
        }
    }
    assert!(restarts >= 3, "the rule never triggered ({restarts})");
    // Without it the same runs take a near-copy step after a near-copy at least once, and
    // the sequences differ.
    let mut creeping_steps = 0;
    for seed in 0..4 {
        let (off, off_bits) = run(None, seed);
        let (_, on_bits) = run(Some(r.clone()), seed);
        creeping_steps += off
            .iter()
            .filter(|&&(c, d, _)| c && d < 0.05 * spacing(30, 2))
            .count();
        if seed == 0 {
            assert_ne!(off_bits, on_bits);
        }
    }
    assert!(creeping_steps >= 1);
}

#[test]
fn rejected_settings_name_the_field() {
    let ok = Restart {
        after: 1,
        near: 0.01,
        radius: 0.25,
        along_axes: false,
    };
    for (bad, field) in [
        (
            Restart {
                after: 0,
                ..ok.clone()
            },
            "restart.after",
        ),
        (
            Restart {
                near: 0.0,
                ..ok.clone()
            },
            "restart.near",
        ),
        (
            Restart {
                near: 1.5,
                ..ok.clone()
            },
            "restart.near",
        ),
        (
            Restart {
                near: f64::NAN,
                ..ok.clone()
            },
            "restart.near",
        ),
        (
            Restart {
                radius: 0.0,
                ..ok.clone()
            },
            "restart.radius",
        ),
        (
            Restart {
                radius: 2.0,
                ..ok.clone()
            },
            "restart.radius",
        ),
        (
            Restart {
                radius: f64::INFINITY,
                ..ok.clone()
            },
            "restart.radius",
        ),
    ] {
        let s = Settings {
            restart: Some(bad),
            ..Default::default()
        };
        match s.validate(2) {
            Err(glis::GlispError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
        let b = Bounds::new(vec![0.0; 2], vec![1.0; 2]).unwrap();
        assert!(Glisp::new(b, s).is_err());
    }
    assert!(Settings {
        restart: Some(ok),
        ..Default::default()
    }
    .validate(2)
    .is_ok());
}

#[test]
fn off_by_default_absent_from_default_states_and_resumable() {
    assert!(Settings::default().restart.is_none());
    let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
    let g = Glisp::new(b.clone(), settings(None, 0)).unwrap();
    assert!(!g.to_json().unwrap().contains("\"restart\""));
    let r = Restart {
        after: 1,
        near: 0.05,
        radius: 0.5,
        along_axes: false,
    };
    let g = Glisp::new(b, settings(Some(r.clone()), 0)).unwrap();
    let loaded = Glisp::from_json(&g.to_json().unwrap()).unwrap();
    assert_eq!(loaded.settings().restart, Some(r.clone()));
    // Same seed, same sequence; saved and loaded anywhere, the same continuation.
    let (_, a) = run(Some(r.clone()), 2);
    assert_eq!(a, run(Some(r.clone()), 2).1);
    for cut in [7, 15, 24] {
        assert_eq!(a, resumed(&r, 2, 2, cut), "resumed at {cut} samples");
    }
}

/// Per restarting step of a 3-D run on the bowl: how many coordinates of the candidate differ
/// from `θ*`'s (scaled, bit for bit), the largest change, and `radius · s`.
fn axis_steps(along_axes: bool, seed: u64) -> Vec<(usize, f64, f64)> {
    let r = Restart {
        after: 1,
        near: 0.05,
        radius: 0.5,
        along_axes,
    };
    let b = Bounds::new(vec![-1.0; 3], vec![1.0; 3]).unwrap();
    let mut g = Glisp::new(b, settings(Some(r.clone()), seed)).unwrap();
    let mut out = Vec::new();
    while !g.is_done() {
        let n = g.samples().len();
        let best = g.best_index().map(|i| g.samples()[i].scaled.clone());
        let q = g.ask().unwrap();
        if q.phase == glis::Phase::Active {
            let best = best.unwrap();
            let s = spacing(n, 3);
            let last = &g.samples()[n - 1];
            let creeping =
                last.phase == glis::Phase::Active && dist(&last.scaled, &best) <= r.near * s;
            if creeping {
                let x = &g.samples()[n].scaled;
                let moved = x
                    .iter()
                    .zip(&best)
                    .filter(|(a, b)| a.to_bits() != b.to_bits())
                    .count();
                let step = x
                    .iter()
                    .zip(&best)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                out.push((moved, step, r.radius * s));
            }
        }
        let pref = Preference::from_values(bowl(&q.candidate), bowl(&q.incumbent), 1e-4);
        g.tell(Answer::new(pref)).unwrap();
    }
    out
}

#[test]
fn along_axes_the_restart_moves_one_coordinate_of_the_best() {
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for seed in 0..4 {
        on.extend(axis_steps(true, seed));
        off.extend(axis_steps(false, seed));
    }
    assert!(on.len() >= 3, "the rule never triggered ({})", on.len());
    for &(moved, step, rho) in &on {
        assert_eq!(moved, 1, "{on:?}");
        assert!(step >= 0.99 * rho, "{step} < {rho}");
    }
    // The ball's rule moves several coordinates at once on such steps.
    assert!(off.iter().any(|&(moved, _, _)| moved > 1), "{off:?}");
}

#[test]
fn along_axes_is_absent_from_states_when_off_and_resumed_when_on() {
    let b = Bounds::new(vec![0.0; 2], vec![1.0; 2]).unwrap();
    let r = Restart {
        after: 1,
        near: 0.01,
        radius: 0.25,
        along_axes: false,
    };
    let g = Glisp::new(b.clone(), settings(Some(r.clone()), 0)).unwrap();
    let json = g.to_json().unwrap();
    assert!(json.contains("\"restart\"") && !json.contains("along_axes"));
    let on = Restart {
        along_axes: true,
        ..r
    };
    let g = Glisp::new(b, settings(Some(on.clone()), 0)).unwrap();
    let loaded = Glisp::from_json(&g.to_json().unwrap()).unwrap();
    assert_eq!(loaded.settings().restart, Some(on.clone()));
    // Saved and loaded anywhere, the same continuation as the uninterrupted run, which
    // differs from the run without `along_axes`.
    let whole = resumed(&on, 3, 1, usize::MAX);
    assert_ne!(whole, resumed(&r, 3, 1, usize::MAX));
    for cut in [8, 16, 25] {
        assert_eq!(whole, resumed(&on, 3, 1, cut), "resumed at {cut} samples");
    }
}
