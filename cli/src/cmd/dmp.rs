//! `copaint dmp learn|rollout|check`: learn a Cartesian DMP from a demonstration CSV into a
//! JSON model, roll a model out to a trajectory CSV, and check a θ's UR5e feasibility.

use anyhow::Context;
use copaint::hand::{CsvHand, HandSpec};
use dmps::{CartesianDmp, DmpSettings, Fit, LearnSettings, Theta};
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
        /// Translate the demonstration by DX,DY,DZ (m, base frame) before learning; default
        /// 0,0,0, and for the shipped c-shaped demo the demo's placement in the UR5e's reach.
        #[arg(long, value_name = "DX,DY,DZ", allow_hyphen_values = true)]
        place: Option<String>,
        /// The model JSON to write (atomically).
        #[arg(short = 'o', long = "out", value_name = "MODEL.json")]
        out: PathBuf,
    },
    /// Roll a model out to a trajectory CSV, from t = 0 every 1/rate s until T = 1/τ̄.
    Rollout {
        /// The model JSON.
        #[arg(long, value_name = "MODEL.json")]
        model: PathBuf,
        /// θ = TAU,KS,KM (default: 1/T_demo,0,1, which reproduces the demonstration).
        #[arg(long, value_name = "TAU,KS,KM")]
        theta: Option<String>,
        /// The hand: csv:FILE (`t,qx,qy,qz,qw`, replayed at its time stamps); still without.
        #[arg(long, value_name = "SOURCE")]
        hand: Option<HandSpec>,
        /// Control rate (Hz), 1–10000.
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
        /// θ = TAU,KS,KM.
        #[arg(long)]
        theta: String,
        /// The hand driving the rollout: csv:FILE; still without.
        #[arg(long, value_name = "SOURCE")]
        hand: Option<HandSpec>,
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

/// Runs a `copaint dmp` subcommand.
pub fn run(cmd: DmpCommand) -> anyhow::Result<()> {
    match cmd {
        DmpCommand::Learn {
            demo,
            basis,
            fit,
            place,
            out,
        } => {
            let fit = match fit {
                FitArg::Lwr => Fit::Lwr,
                FitArg::Ridge => Fit::Ridge,
            };
            learn(&demo, basis, fit, place.as_deref(), &out)
        }
        DmpCommand::Rollout {
            model,
            theta,
            hand,
            rate,
            out,
        } => rollout(&model, theta.as_deref(), hand.as_ref(), rate, &out),
        DmpCommand::Check { model, theta, hand } => check(&model, &theta, hand.as_ref()),
    }
}

fn csv_hand(hand: Option<&HandSpec>) -> anyhow::Result<Option<CsvHand>> {
    match hand {
        None => Ok(None),
        Some(HandSpec::Csv(p)) => Ok(Some(CsvHand::read(p)?)),
        Some(_) => anyhow::bail!("--hand: an offline rollout replays a recorded hand, csv:FILE"),
    }
}

fn learn(
    demo_path: &Path,
    basis: usize,
    fit: Fit,
    place: Option<&str>,
    out: &Path,
) -> anyhow::Result<()> {
    copaint::files::check_output(out, &[demo_path])?;
    let bytes =
        std::fs::read(demo_path).with_context(|| format!("reading {}", demo_path.display()))?;
    let shipped = bytes == copaint::model::DEMO_CSV.as_bytes();
    let place = match place {
        Some(p) => copaint::model::parse_place(p)?,
        None if shipped => copaint::model::DEMO_PLACEMENT_M,
        None => [0.0; 3],
    };
    let traj = copaint::trace::parse_trajectory(demo_path, bytes.as_slice())?;
    let demo = copaint::model::demonstration(demo_path, &traj, place)?;
    let learn = LearnSettings {
        n_basis: basis,
        fit,
        ..LearnSettings::default()
    };
    let model = CartesianDmp::learn(&demo, &learn, DmpSettings::default())
        .map_err(|e| copaint::Error::dmp(demo_path.display().to_string(), e))?;
    copaint::files::write_atomic(out, &serde_json::to_vec_pretty(&model)?)?;
    crate::cmd::print(&format!(
        "learned {basis} kernels ({fit:?}) from {} samples over {} s, placed by {}{} -> {}",
        demo.len(),
        demo.duration_s(),
        copaint::theta::format(&place),
        if shipped {
            " (the shipped demo's placement in the UR5e's reach)"
        } else {
            ""
        },
        out.display()
    ))
}

fn rollout(
    model_path: &Path,
    theta: Option<&str>,
    hand: Option<&HandSpec>,
    rate: f64,
    out: &Path,
) -> anyhow::Result<()> {
    copaint::session::check_range("--rate", rate, 1.0, 10_000.0, " Hz")?;
    let mut inputs = vec![model_path];
    if let Some(HandSpec::Csv(p)) = hand {
        inputs.push(p);
    }
    copaint::files::check_output(out, &inputs)?;
    let mut model = copaint::model::load_model(model_path)?;
    let theta = match theta {
        Some(s) => copaint::theta::parse(s)?,
        None => Theta {
            tau_bar: 1.0 / model.demo_duration_s(),
            k_s: 0.0,
            k_m: 1.0,
        },
    };
    model
        .set_theta(theta)
        .map_err(|e| copaint::Error::dmp("--theta", e))?;
    let mut hand = csv_hand(hand)?;
    let q0 = hand
        .as_ref()
        .map_or_else(UnitQuaternion::identity, CsvHand::first);
    let dt = 1.0 / rate;
    let n = model
        .steps_to_end(dt)
        .map_err(|e| copaint::Error::dmp("--rate", e))?;
    let run = model
        .rollout(&q0, dt, n, |t| hand.as_mut().map_or(q0, |h| h.at(t).quat))
        .map_err(|e| copaint::Error::dmp("the rollout", e))?;
    let traj = copaint::trace::Trajectory {
        t: (0..=n).map(|k| k as f64 / rate).collect(),
        pos: Some(run.samples.iter().map(|s| s.position.into()).collect()),
        quat: Some(
            run.samples
                .iter()
                .map(|s| dmps::quat::to_xyzw(&s.orientation))
                .collect(),
        ),
    };
    copaint::trace::write_trajectory(out, &traj)?;
    crate::cmd::print(&format!(
        "rolled out {} rows ({} s at {rate} Hz, θ = {}{}) -> {}",
        n + 1,
        n as f64 / rate,
        copaint::theta::format(&copaint::theta::to_array(theta)),
        if run.saturated_steps > 0 {
            format!(", {} saturated steps", run.saturated_steps)
        } else {
            String::new()
        },
        out.display()
    ))
}

/// `copaint dmp check`: the UR5e feasibility of θ on a model (nominal rollout, or the rollout
/// driven by a hand trace), first violation printed. Returns an error when infeasible.
fn check(model_path: &Path, theta: &str, hand: Option<&HandSpec>) -> anyhow::Result<()> {
    let mut model = copaint::model::load_model(model_path)?;
    let theta = copaint::theta::parse(theta)?;
    let limits = ur_rtde::kinematics::JointLimits::ur5e();
    let home = ur_rtde::sim::SimConfig::default().initial_q;
    let start_q = copaint::cell::start_joints(&model, &home, &limits)?;
    model
        .set_theta(theta)
        .map_err(|e| copaint::Error::dmp("--theta", e))?;
    let dt = 0.002;
    let poses = match csv_hand(hand)? {
        None => copaint::feasibility::nominal_poses(&mut model, theta, dt)?,
        Some(h) => copaint::feasibility::hand_poses(&mut model, theta, dt, h)?,
    };
    match copaint::feasibility::check_poses(&poses, dt, &start_q, &limits)? {
        copaint::feasibility::Feasibility::Feasible => crate::cmd::print(&format!(
            "feasible: {} samples over {:.1} s",
            poses.len(),
            1.0 / theta.tau_bar
        )),
        copaint::feasibility::Feasibility::Infeasible(v) => Err(crate::cmd::Unfinished {
            message: format!("infeasible: {v}"),
            code: 4,
        }
        .into()),
    }
}
