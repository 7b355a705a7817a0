//! Reproduction of the shared c-shaped demonstration (8 s at 500 Hz, 50 kernels): with a still
//! hand and τ̄ = 1/8 s⁻¹ the rollout must reproduce the demonstration better than
//! movement_primitives 0.9.1 does (0.42 mm position RMSE, 0.22 mrad orientation RMSE).

mod common;

use common::{read_demo, rmse, shared_demo_path};
use dmps::{CartesianDmp, DmpSettings, Fit, LearnSettings, Theta};
use nalgebra::UnitQuaternion;

fn reproduce(fit: Fit) -> (f64, f64) {
    let demo = read_demo(&shared_demo_path());
    let learn = LearnSettings {
        fit,
        ..LearnSettings::default()
    };
    let mut model = CartesianDmp::learn(&demo, &learn, DmpSettings::default()).unwrap();
    model
        .set_theta(Theta {
            tau_bar: 1.0 / 8.0,
            k_s: 0.0,
            k_m: 1.0,
        })
        .unwrap();
    let still = UnitQuaternion::identity();
    let n = model.steps_to_end(0.002).unwrap();
    assert_eq!(n, 4000);
    let run = model.rollout(&still, 0.002, n, |_| still).unwrap();
    let e = rmse(&demo, &run.samples);
    eprintln!(
        "{fit:?}: position RMSE {:.4} mm, orientation RMSE {:.4} mrad",
        e.0 * 1e3,
        e.1 * 1e3
    );
    e
}

#[test]
fn default_fit_beats_movement_primitives() {
    let (p, o) = reproduce(LearnSettings::default().fit);
    assert!(p < 0.42e-3, "position RMSE {p} m");
    assert!(o < 0.22e-3, "orientation RMSE {o} rad");
}

#[test]
fn both_fits_reproduce_the_demo() {
    let lwr = reproduce(Fit::Lwr);
    let ridge = reproduce(Fit::Ridge);
    // the default is the more accurate of the two
    assert!(
        ridge.0 <= lwr.0 && ridge.1 <= lwr.1,
        "lwr {lwr:?} ridge {ridge:?}"
    );
}
