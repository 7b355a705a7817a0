//! Runs from the published crate alone: the c-shaped demonstration shipped in `tests/data`
//! (the shared demo subsampled to 100 Hz, 801 samples) is reproduced with a still hand.

mod common;

use common::{fixture_path, read_demo, rmse};
use dmps::{CartesianDmp, DmpSettings, LearnSettings};
use nalgebra::UnitQuaternion;

#[test]
fn fixture_is_reproduced_at_its_own_rate() {
    let demo = read_demo(&fixture_path());
    assert_eq!(demo.len(), 801);
    let model =
        CartesianDmp::learn(&demo, &LearnSettings::default(), DmpSettings::default()).unwrap();
    assert!((model.duration_s() - 8.0).abs() < 1e-12);
    let still = UnitQuaternion::identity();
    let n = model.steps_to_end(0.01).unwrap();
    let run = model.rollout(&still, 0.01, n, |_| still).unwrap();
    let (p, o) = rmse(&demo, &run.samples);
    // 5× coarser steps than the 500 Hz reference: the first-order error grows about 5×
    assert!(p < 0.5e-3 && o < 0.3e-3, "{p} m, {o} rad");
}
