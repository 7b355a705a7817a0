//! Helpers shared by the integration tests: a tiny CSV reader and error measures.
#![allow(dead_code)]

use dmps::{quat, CartesianSample, Demonstration};
use std::path::{Path, PathBuf};

/// The workspace's c-shaped demonstration (500 Hz, 8 s; the one copy, in `cli/data/`).
pub fn shared_demo_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/data/c_shape_demo.csv")
}

/// The fixture shipped with the crate: the same demonstration at 100 Hz.
pub fn fixture_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/c_shape_demo_100hz.csv")
}

/// Reads `t,x,y,z,qx,qy,qz,qw` (header first).
pub fn read_demo(path: &Path) -> Demonstration {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (mut t, mut p, mut q) = (vec![], vec![], vec![]);
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        t.push(v[0]);
        p.push([v[1], v[2], v[3]]);
        q.push([v[4], v[5], v[6], v[7]]);
    }
    Demonstration::from_xyzw(&t, &p, &q).unwrap()
}

/// Position RMSE (m) and orientation RMSE (rad) of a rollout against the demo, sample by sample.
pub fn rmse(demo: &Demonstration, run: &[CartesianSample]) -> (f64, f64) {
    assert_eq!(demo.len(), run.len());
    let n = run.len() as f64;
    let mut ep = 0.0;
    let mut eo = 0.0;
    for (k, s) in run.iter().enumerate() {
        ep += (s.position - demo.positions()[k]).norm_squared();
        eo += quat::distance(&s.orientation, &demo.orientations()[k]).powi(2);
    }
    ((ep / n).sqrt(), (eo / n).sqrt())
}
