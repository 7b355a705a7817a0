#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

// Every type is exported by one path, the crate root; the two modules of free functions,
// `quat` and `coupling`, are that path for their functions.
mod canonical;
mod cartesian;
pub mod coupling;
mod demo;
mod demo_csv;
mod error;
mod forcing;
mod position;
pub mod quat;
mod settings;

/// The nalgebra this crate's API speaks (`Vector3`, `UnitQuaternion`): name its types through
/// `dmps::nalgebra` and a crate of yours may depend on another nalgebra version.
pub use nalgebra;

pub use canonical::CanonicalSystem;
pub use cartesian::{
    CartesianDmp, CartesianSample, CartesianState, Rollout, Saturation, StepReport, FORMAT_VERSION,
};
pub use demo::Demonstration;
pub use error::DmpError;
pub use forcing::{Fit, ForcingTerm, GaussianBasis};
pub use position::{PositionDmp, PositionState};
pub use settings::{DmpSettings, GoalReference, LearnSettings, Limits, Theta};
