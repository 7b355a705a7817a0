#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod canonical;
pub mod cartesian;
pub mod coupling;
pub mod demo;
pub mod error;
pub mod forcing;
pub mod position;
pub mod quat;
pub mod settings;

pub use canonical::CanonicalSystem;
pub use cartesian::{
    CartesianDmp, CartesianSample, CartesianState, Rollout, Saturation, StepReport, FORMAT_VERSION,
};
pub use demo::Demonstration;
pub use error::DmpError;
pub use forcing::{Fit, ForcingTerm, GaussianBasis};
pub use position::{PositionDmp, PositionState};
pub use settings::{DmpSettings, GoalReference, LearnSettings, Limits, Theta};
