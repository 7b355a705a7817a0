//! `Settings::restart_from_dim`: the coordinate restart (`Restart::COORDINATES`) is the default
//! from 4 dimensions on; up to 3 the paper's configuration (no restart) is kept, and a state
//! saved without the field continues without it.

use glis::{Answer, Bounds, Glisp, Preference, Restart, Settings};

fn settings(restart: Option<Restart>, from_dim: Option<usize>, seed: u64) -> Settings {
    Settings {
        budget: 30,
        initial: Some(8),
        seed,
        threads: 1,
        restart,
        restart_from_dim: from_dim,
        ..Default::default()
    }
}

/// A multi-modal function on `[−1, 1]^d` (a Rastrigin-like ripple on a bowl).
fn ripple(t: &[f64]) -> f64 {
    t.iter()
        .map(|v| (v - 0.3).powi(2) + 0.1 * (1.0 - (8.0 * (v - 0.3)).cos()))
        .sum()
}

fn answer(q: &glis::Query) -> Answer {
    Answer::new(Preference::from_values(
        ripple(&q.candidate),
        ripple(&q.incumbent),
        1e-4,
    ))
}

/// A sample count at which the state is saved, edited and loaded again.
type Cut<'a> = Option<(usize, &'a dyn Fn(&mut serde_json::Value))>;

/// Every candidate's bits of a run in `[−1, 1]^dim`; with `cut`, the state is saved as JSON
/// when it has `cut` samples, passed through `edit` and loaded again.
fn run(s: Settings, dim: usize, cut: Cut<'_>) -> Vec<Vec<u64>> {
    let b = Bounds::new(vec![-1.0; dim], vec![1.0; dim]).unwrap();
    let mut g = Glisp::new(b, s).unwrap();
    let mut out = Vec::new();
    while !g.is_done() {
        if let Some((n, edit)) = cut {
            if g.samples().len() == n {
                let mut v: serde_json::Value = serde_json::from_str(&g.to_json().unwrap()).unwrap();
                edit(&mut v);
                g = Glisp::from_value(v).unwrap();
            }
        }
        let q = g.ask().unwrap();
        out.push(q.candidate.iter().map(|v| v.to_bits()).collect());
        g.tell(answer(&q)).unwrap();
    }
    out
}

#[test]
fn the_default_restarts_along_the_axes_from_four_dimensions_on() {
    let d = Settings::default();
    assert_eq!(d.restart_from_dim, Some(4));
    assert_eq!(d.restart, None);
    for dim in 1..=3 {
        assert_eq!(d.restart_for(dim), None, "{dim}-D");
    }
    for dim in 4..=8 {
        assert_eq!(d.restart_for(dim), Some(&Restart::COORDINATES), "{dim}-D");
    }
    // An explicit restart takes precedence in every dimension, `None` turns it off.
    let ball = Restart {
        along_axes: false,
        ..Restart::COORDINATES
    };
    let s = settings(Some(ball.clone()), Some(4), 0);
    assert_eq!(s.restart_for(2), Some(&ball));
    assert_eq!(s.restart_for(6), Some(&ball));
    assert_eq!(settings(None, None, 0).restart_for(6), None);
    assert_eq!(
        settings(None, Some(1), 0).restart_for(1),
        Some(&Restart::COORDINATES)
    );
}

#[test]
fn zero_is_rejected_naming_the_field() {
    let s = settings(None, Some(0), 0);
    match s.validate(4) {
        Err(glis::GlispError::InvalidSetting { field, .. }) => {
            assert_eq!(field, "restart_from_dim")
        }
        other => panic!("{other:?}"),
    }
    let b = Bounds::new(vec![0.0; 4], vec![1.0; 4]).unwrap();
    assert!(Glisp::new(b, s).is_err());
    assert!(settings(None, Some(1), 0).validate(4).is_ok());
    assert!(settings(None, None, 0).validate(4).is_ok());
    // A saved state with the field 0 is refused on loading, naming it.
    let b = Bounds::new(vec![0.0; 4], vec![1.0; 4]).unwrap();
    let g = Glisp::new(b, settings(None, Some(4), 0)).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&g.to_json().unwrap()).unwrap();
    v["settings"]["restart_from_dim"] = serde_json::json!(0);
    for loaded in [
        Glisp::from_json(&v.to_string()),
        Glisp::from_value(v.clone()),
    ] {
        match loaded {
            Err(glis::GlispError::InvalidSetting { field, .. }) => {
                assert_eq!(field, "restart_from_dim")
            }
            other => panic!("{:?}", other.map(|_| ())),
        }
    }
}

#[test]
fn an_explicit_diversify_opts_out_of_the_dimension_default() {
    let d = glis::Diversification {
        after: 3,
        radius: 0.25,
        until: 1.0,
    };
    let s = Settings {
        diversify: Some(d.clone()),
        ..settings(None, Some(4), 0)
    };
    for dim in 1..=8 {
        assert_eq!(s.restart_for(dim), None, "{dim}-D");
    }
    // An explicit restart is still used with it.
    let both = Settings {
        restart: Some(Restart::COORDINATES),
        ..s.clone()
    };
    assert_eq!(both.restart_for(6), Some(&Restart::COORDINATES));
    // The 4-D run with diversify is the same with and without the dimension default, and
    // differs from diversify with the coordinate restart.
    for seed in 0..2 {
        let with = |restart, from_dim| Settings {
            diversify: Some(d.clone()),
            ..settings(restart, from_dim, seed)
        };
        let default = run(with(None, Some(4)), 4, None);
        assert_eq!(default, run(with(None, None), 4, None), "seed {seed}");
        assert_ne!(
            default,
            run(with(Some(Restart::COORDINATES), None), 4, None),
            "seed {seed}"
        );
    }
}

#[test]
fn up_to_three_dimensions_the_default_run_is_the_papers() {
    for dim in 1..=3 {
        let on = run(settings(None, Some(4), 1), dim, None);
        assert_eq!(on, run(settings(None, None, 1), dim, None), "{dim}-D");
    }
}

#[test]
fn in_four_dimensions_the_default_run_is_the_coordinate_restarts() {
    for seed in 0..2 {
        let default = run(settings(None, Some(4), seed), 4, None);
        let explicit = run(settings(Some(Restart::COORDINATES), None, seed), 4, None);
        assert_eq!(default, explicit, "seed {seed}");
        // ... and not the paper's configuration.
        assert_ne!(
            default,
            run(settings(None, None, seed), 4, None),
            "seed {seed}"
        );
    }
    // From 5 on with `Some(5)`: 4-D is then the paper's run.
    let five = run(settings(None, Some(5), 0), 4, None);
    assert_eq!(five, run(settings(None, None, 0), 4, None));
}

#[test]
fn a_state_without_the_field_continues_as_before() {
    // A state saved by the previous version has no `restart_from_dim`: saved after the
    // initial design (where nothing has differed yet) and loaded without the field, the
    // 4-D run continues as the run without the restart, not as the new default's.
    let strip = |v: &mut serde_json::Value| {
        let s = v["settings"].as_object_mut().unwrap();
        assert_eq!(s.remove("restart_from_dim"), Some(serde_json::json!(4)));
    };
    let old = run(settings(None, None, 0), 4, None);
    let new = run(settings(None, Some(4), 0), 4, None);
    assert_ne!(old, new);
    assert_eq!(run(settings(None, Some(4), 0), 4, Some((8, &strip))), old);
    // The same, later in a run of the old behaviour: its states have no field at all.
    let untouched = |v: &mut serde_json::Value| {
        assert!(v["settings"].get("restart_from_dim").is_none());
    };
    for cut in [12, 20, 27] {
        assert_eq!(
            run(settings(None, None, 0), 4, Some((cut, &untouched))),
            old,
            "resumed at {cut} samples"
        );
    }
}

#[test]
fn a_default_four_dimensional_state_round_trips_bit_for_bit() {
    let s = settings(None, Some(4), 3);
    let whole = run(s.clone(), 4, None);
    let kept = |v: &mut serde_json::Value| {
        assert_eq!(v["settings"]["restart_from_dim"], serde_json::json!(4));
    };
    for cut in [8, 16, 25] {
        assert_eq!(
            whole,
            run(s.clone(), 4, Some((cut, &kept))),
            "resumed at {cut} samples"
        );
    }
    let b = Bounds::new(vec![-1.0; 4], vec![1.0; 4]).unwrap();
    let g = Glisp::new(b, s.clone()).unwrap();
    let loaded = Glisp::from_json(&g.to_json().unwrap()).unwrap();
    assert_eq!(loaded.settings(), &s);
}
