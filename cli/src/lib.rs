//! # copaint: the study engine
//!
//! The layer that turns the workspace's libraries (`dmps`, `glis`, `ergo-metrics`, `ur-rtde`)
//! into the paper's study: the protocol once ([`protocol`]), driven by an answerer (a person
//! at a terminal, or the virtual operator of [`operator`]), on a work cell ([`cell`]: the
//! robot or the simulator, the model and the 500 Hz loop), with the hand from a
//! [`hand::HandSource`], θ in one form ([`theta`]), feasibility as data ([`feasibility`]),
//! one run record and the resumable session record ([`record`]), and the one trajectory CSV
//! reader/writer ([`trace`]). The `copaint` binary only parses arguments, reads files, calls
//! one function of this crate and prints.
//!
//! ```
//! // The embedded model's first θ check, as the protocol does before a run.
//! let model = copaint::model::demo_model()?;
//! let limits = ur_rtde::kinematics::JointLimits::ur5e();
//! let seed = copaint::feasibility::start_joints(&model, &ur_rtde::sim::SimConfig::default().initial_q, &limits)?;
//! let f = copaint::feasibility::check_theta(&model, copaint::theta::parse("0.04,0.5,1.2")?, 0.002, &seed, &limits)?;
//! assert!(f.is_feasible());
//! # Ok::<(), copaint::Error>(())
//! ```

#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod cell;
pub mod cohort;
mod error;
pub mod explain;
pub mod feasibility;
pub mod figures;
pub mod files;
pub mod hand;
pub mod metrics;
pub mod model;
pub mod operator;
pub mod pbo;
pub mod protocol;
pub mod record;
pub mod session;
pub mod study;
pub mod summary;
pub mod theta;
pub mod trace;
pub mod units;
pub mod whatif;

pub use error::{Error, ErrorClass, Result};
