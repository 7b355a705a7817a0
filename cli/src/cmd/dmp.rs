//! `copaint dmp learn|rollout|check`: learn a Cartesian DMP from a demonstration CSV into a
//! JSON model, roll a model out to a trajectory CSV, and check a θ's UR5e feasibility.

use copaint::hand::HandSpec;
use dmps::Fit;
use std::path::PathBuf;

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
            crate::cmd::print(&copaint::model::learn_file(
                &demo,
                basis,
                fit,
                place.as_deref(),
                &out,
            )?)
        }
        DmpCommand::Rollout {
            model,
            theta,
            hand,
            rate,
            out,
        } => crate::cmd::print(&copaint::model::rollout_file(
            &model,
            theta.as_deref(),
            hand.as_ref(),
            rate,
            &out,
        )?),
        DmpCommand::Check { model, theta, hand } => {
            match copaint::model::check_file(&model, &theta, hand.as_ref())? {
                (copaint::feasibility::Feasibility::Feasible, text) => crate::cmd::print(&text),
                (_, text) => Err(crate::cmd::Unfinished {
                    message: text,
                    code: 4,
                }
                .into()),
            }
        }
    }
}
