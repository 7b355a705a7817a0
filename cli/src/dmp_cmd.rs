//! `copaint dmp learn|rollout|check`: learn a Cartesian DMP from a demonstration CSV into a
//! JSON model, and roll a model out to a trajectory CSV (optionally driven by a hand trace).

use crate::hand::CsvHand;
use anyhow::{anyhow, bail};
use dmps::{CartesianDmp, Demonstration, DmpError, DmpSettings, Fit, LearnSettings, Theta};
use nalgebra::UnitQuaternion;
use std::path::{Path, PathBuf};

/// `copaint dmp` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum DmpCommand {
    /// Learn a DMP model from a demonstration CSV (`t,x,y,z,qx,qy,qz,qw`).
    Learn {
        /// The demonstration CSV.
        #[arg(long, value_name = "DEMO.csv")]
        demo: PathBuf,
        /// Gaussian basis functions per dimension.
        #[arg(long, default_value_t = 50)]
        basis: usize,
        /// How the forcing weights are fitted.
        #[arg(long, value_enum, default_value_t = FitArg::Ridge)]
        fit: FitArg,
        /// The model JSON to write (atomically).
        #[arg(short = 'o', long = "out", value_name = "MODEL.json")]
        out: PathBuf,
    },
    /// Roll a model out to a trajectory CSV, from t = 0 every 1/rate s until T = 1/τ̄.
    Rollout {
        /// The model JSON.
        #[arg(long, value_name = "MODEL.json")]
        model: PathBuf,
        /// θ = τ̄,k_s,k_m (default: 1/T_demo,0,1, which reproduces the demonstration).
        #[arg(long, value_name = "TAU,KS,KM")]
        theta: Option<String>,
        /// A hand orientation trace (`t,qx,qy,qz,qw`), replayed at its time stamps (latest
        /// sample at or before each step); without it the hand is still.
        #[arg(long, value_name = "HAND.csv")]
        hand: Option<PathBuf>,
        /// Control rate (Hz).
        #[arg(long, default_value_t = 500.0)]
        rate: f64,
        /// The trajectory CSV to write (atomically).
        #[arg(short = 'o', long = "out", value_name = "TRAJ.csv")]
        out: PathBuf,
    },
    /// Check the UR5e feasibility of a θ on a model: IK along the rollout at 500 Hz, joint
    /// positions, speeds and accelerations; the first violation is printed.
    Check {
        /// DMP model (JSON from `dmp learn`).
        #[arg(long)]
        model: PathBuf,
        /// θ = τ̄,k_s,k_m.
        #[arg(long)]
        theta: String,
        /// Hand orientation trace driving the rollout (CSV `t,qx,qy,qz,qw`); still hand without.
        #[arg(long)]
        hand: Option<PathBuf>,
    },
}

/// The `--fit` choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FitArg {
    /// Locally weighted regression (the paper's).
    Lwr,
    /// Ridge least squares over all kernels (more accurate on the shared demo).
    Ridge,
}

impl From<FitArg> for Fit {
    fn from(f: FitArg) -> Self {
        match f {
            FitArg::Lwr => Fit::Lwr,
            FitArg::Ridge => Fit::Ridge,
        }
    }
}

/// Runs a `copaint dmp` subcommand.
pub fn run(cmd: DmpCommand) -> anyhow::Result<()> {
    match cmd {
        DmpCommand::Learn {
            demo,
            basis,
            fit,
            out,
        } => learn(&demo, basis, fit.into(), &out),
        DmpCommand::Rollout {
            model,
            theta,
            hand,
            rate,
            out,
        } => rollout(&model, theta.as_deref(), hand.as_deref(), rate, &out),
        DmpCommand::Check { model, theta, hand } => {
            crate::robot_run::check(&model, &theta, hand.as_deref())
        }
    }
}

/// Reads and validates a demonstration CSV; semantic errors name the file, line and column.
pub fn read_demonstration(path: &Path) -> anyhow::Result<Demonstration> {
    let traj = crate::trajcsv::read_trajectory(path)?;
    let pos = traj.pos.as_ref().ok_or_else(|| {
        anyhow!(
            "{}:1: a demonstration needs the columns x,y,z",
            path.display()
        )
    })?;
    let quat = traj.quat.as_ref().ok_or_else(|| {
        anyhow!(
            "{}:1: a demonstration needs the columns qx,qy,qz,qw",
            path.display()
        )
    })?;
    Demonstration::from_xyzw(&traj.t, pos, quat).map_err(|e| located(path, &e))
}

/// Maps a sample-indexed [`DmpError`] to `FILE:LINE: column …` (the header is line 1).
fn located(path: &Path, e: &DmpError) -> anyhow::Error {
    let at = |index: usize| format!("{}:{}", path.display(), index + 2);
    match e {
        DmpError::NonIncreasingTime { index, .. } => anyhow!("{}: column `t`: {e}", at(*index)),
        DmpError::NonUnitQuaternion { index, .. } => {
            anyhow!("{}: columns `qx,qy,qz,qw`: {e}", at(*index))
        }
        DmpError::NonFinite { field, index, .. } => {
            anyhow!("{}: column `{field}`: {e}", at(*index))
        }
        _ => anyhow!("{}: {e}", path.display()),
    }
}

fn learn(demo_path: &Path, basis: usize, fit: Fit, out: &Path) -> anyhow::Result<()> {
    let demo = read_demonstration(demo_path)?;
    let learn = LearnSettings {
        n_basis: basis,
        fit,
        ..LearnSettings::default()
    };
    let model = CartesianDmp::learn(&demo, &learn, DmpSettings::default())
        .map_err(|e| anyhow!("{}: {e}", demo_path.display()))?;
    let json = serde_json::to_vec_pretty(&model)?;
    crate::fsutil::write_atomic(out, &json)?;
    println!(
        "learned {} kernels ({:?}) from {} samples over {} s -> {}",
        basis,
        fit,
        demo.len(),
        demo.duration_s(),
        out.display()
    );
    Ok(())
}

/// Parses `--theta TAU,KS,KM` (also the `robot` commands' θ).
pub(crate) fn parse_theta(s: &str) -> anyhow::Result<Theta> {
    let v = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| anyhow!("--theta {s:?}: {x:?} is not a number"))
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    Theta::from_slice(&v).map_err(|_| {
        anyhow!(
            "--theta {s:?}: expected three values TAU,KS,KM, got {}",
            v.len()
        )
    })
}

fn rollout(
    model_path: &Path,
    theta: Option<&str>,
    hand: Option<&Path>,
    rate: f64,
    out: &Path,
) -> anyhow::Result<()> {
    if !(rate.is_finite() && rate > 0.0) {
        bail!("--rate {rate}: must be a positive number of Hz");
    }
    let mut model = crate::runner::load_model(model_path)?;
    let theta = match theta {
        Some(s) => parse_theta(s)?,
        None => Theta {
            tau_bar: 1.0 / model.demo_duration_s(),
            k_s: 0.0,
            k_m: 1.0,
        },
    };
    model
        .set_theta(theta)
        .map_err(|e| anyhow!("--theta: {e}"))?;
    // The robot commands' reader: strictly increasing time, unit quaternions, errors naming
    // the file and line; a zero-order hold of the latest sample at or before t.
    let mut hand = hand.map(CsvHand::read).transpose()?;
    let q0 = hand
        .as_ref()
        .map_or_else(UnitQuaternion::identity, CsvHand::first);
    let dt = 1.0 / rate;
    let n = model.steps_to_end(dt)?;
    let run = model.rollout(&q0, dt, n, |t| hand.as_mut().map_or(q0, |h| h.at(t).quat))?;
    let traj = crate::trajcsv::Trajectory {
        t: (0..=n).map(|k| k as f64 / rate).collect(),
        pos: Some(
            run.samples
                .iter()
                .map(|s| [s.position.x, s.position.y, s.position.z])
                .collect(),
        ),
        quat: Some(
            run.samples
                .iter()
                .map(|s| dmps::quat::to_xyzw(&s.orientation))
                .collect(),
        ),
    };
    crate::trajcsv::write_trajectory(out, &traj)?;
    println!(
        "rolled out {} rows ({} s at {} Hz, θ = [{}, {}, {}]{}) -> {}",
        n + 1,
        n as f64 / rate,
        rate,
        theta.tau_bar,
        theta.k_s,
        theta.k_m,
        if run.saturated_steps > 0 {
            format!(", {} saturated steps", run.saturated_steps)
        } else {
            String::new()
        },
        out.display()
    );
    Ok(())
}
