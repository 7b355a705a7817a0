//! `copaint robot run` (one execution of a model with θ and a hand source against a robot or
//! the simulator, with the control loop's deadline misses reported) and `copaint dmp check`
//! (UR5e feasibility of a θ on a model, first violation printed).

use crate::hand::{CsvHand, HandSpec, UdpHand};
use crate::operator::{CostWeights, Participant, Scene, VirtualOperator};
use crate::runner::{self, HandInput, RunOptions};
use anyhow::{bail, Context};
use dmps::Theta;
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};
use std::time::Duration;
use ur_rtde::kinematics::JointLimits;

/// Arguments of `copaint robot run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Robot controller (or `copaint sim`) address.
    #[arg(long, conflicts_with = "sim", required_unless_present = "sim")]
    pub host: Option<String>,
    /// Run against an in-process simulator instead.
    #[arg(long)]
    pub sim: bool,
    /// With --sim: lockstep (faster than real time) instead of real time.
    #[arg(long, requires = "sim")]
    pub lockstep: bool,
    /// RTDE port of --host.
    #[arg(long, default_value_t = 30004)]
    pub rtde_port: u16,
    /// Script port of --host.
    #[arg(long, default_value_t = 30003)]
    pub script_port: u16,
    /// DMP model (from `copaint dmp learn`).
    #[arg(long)]
    pub model: PathBuf,
    /// θ = τ̄,k_s,k_m.
    #[arg(long, value_parser = parse_theta)]
    pub theta: Theta,
    /// Hand source: csv:FILE, udp:HOST:PORT or virtual.
    #[arg(long)]
    pub hand: HandSpec,
    /// Seconds without hand data after which it is stale (udp).
    #[arg(long, default_value_t = 0.2)]
    pub hand_timeout: f64,
    /// Write the robot's actual flange trajectory (decimated to 50 Hz) to this CSV.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Write the hand readings of the run (csv or udp source; each once, as received) to this
    /// CSV (`t,x,y,z,qx,qy,qz,qw`, positions when the source has them).
    #[arg(long, value_name = "FILE")]
    pub hand_out: Option<PathBuf>,
    /// Print the run's record as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

use crate::dmp_cmd::parse_theta;

/// Runs `copaint robot run`.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    if args.hand_out.is_some() && matches!(args.hand, HandSpec::Virtual) {
        bail!("--hand-out records a csv or udp hand, not the virtual operator");
    }
    let model = runner::load_model(&args.model)?;
    let mut m = model.clone();
    m.set_theta(args.theta)
        .map_err(|e| anyhow::anyhow!("--theta: {e}"))?;
    let mut robot = if args.sim {
        runner::connect_sim(&model, args.lockstep)?
    } else {
        let host = args.host.as_deref().context("--host HOST or --sim")?;
        runner::connect_robot(host, args.rtde_port, args.script_port, &model)?
    };
    let ctrl = &mut robot.ctrl;
    let start_q = robot.start_q;
    let opts = RunOptions::default();
    // The check takes up to ≈ 0.1 s for a long θ: the control program is kept alive meanwhile.
    let check = runner::while_fed(ctrl, || {
        runner::preflight(&model, args.theta, &start_q, &opts)
    })?;
    if let Some(v) = check? {
        bail!("θ is infeasible on the UR5e (nothing was executed): {v}");
    }
    eprintln!("moving to the start pose…");
    runner::move_to(ctrl, &start_q, 0.5, &opts)?;
    let record = match &args.hand {
        HandSpec::Csv(p) => {
            let mut h = CsvHand::read(p)?;
            let q0 = h.first();
            runner::execute(&model, args.theta, ctrl, HandInput::Csv(&mut h), &q0, &opts)?
        }
        HandSpec::Udp(addr) => {
            let mut h = UdpHand::bind(addr, Duration::from_secs_f64(args.hand_timeout))?;
            eprintln!("waiting for the hand on udp:{addr} (align it with the piece)…");
            let q0 = h
                .wait_first(Duration::from_secs(30), &mut || runner::keep_alive(ctrl))?
                .quat;
            runner::execute(&model, args.theta, ctrl, HandInput::Udp(&mut h), &q0, &opts)?
        }
        HandSpec::Virtual => {
            let (p0, _) = model.start_goal_position();
            let (q0, _) = model.start_goal_orientation();
            let start = Isometry3::from_parts(p0.into(), q0);
            let p = Participant::defaults(1).remove(0);
            let mut op = VirtualOperator::new(
                p,
                Scene::default(),
                CostWeights::default(),
                &start,
                m.duration_s(),
            );
            let q0h = op.initial_hand();
            runner::execute(
                &model,
                args.theta,
                ctrl,
                HandInput::Virtual(&mut op),
                &q0h,
                &opts,
            )?
        }
    };
    if let Some(out) = &args.out {
        let traj = crate::trajcsv::Trajectory {
            t: record.trajectory.iter().map(|s| s.t).collect(),
            pos: Some(record.trajectory.iter().map(|s| s.actual).collect()),
            quat: Some(record.trajectory.iter().map(|s| s.actual_quat).collect()),
        };
        crate::trajcsv::write_trajectory(out, &traj)?;
    }
    if let Some(path) = &args.hand_out {
        crate::trajcsv::write_trajectory(path, &record.hand_trajectory())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&record)?);
    } else {
        println!(
            "{} cycles of {:.3} s ({:.1} s), {} missed controller cycles (largest gap {:.1} ms), peak joint speed {:.3} rad/s, {} saturated DMP steps",
            record.cycles,
            1.0 / opts.rate_hz,
            record.duration_s,
            record.missed_cycles,
            1000.0 * record.max_gap_s,
            record.peak_joint_speed,
            record.saturated_steps
        );
        if let Some(h) = record.hand {
            println!(
                "hand: {} datagrams, {} malformed, {} times stale ({} cycles on the last goal)",
                h.received, h.malformed, h.stale_events, h.stale_cycles
            );
        }
        match &record.infeasible {
            Some(why) => println!("stopped: {why}"),
            None => println!("completed"),
        }
    }
    if record.infeasible.is_some() {
        bail!("the run was stopped before its end");
    }
    Ok(())
}

/// `copaint dmp check`: the UR5e feasibility of θ on a model (nominal rollout, or the rollout
/// driven by a hand trace), first violation printed. Returns an error when infeasible.
pub fn check(model_path: &Path, theta: &str, hand: Option<&Path>) -> anyhow::Result<()> {
    let model = runner::load_model(model_path)?;
    let theta = parse_theta(theta)?;
    let mut m = model.clone();
    m.set_theta(theta)
        .map_err(|e| anyhow::anyhow!("--theta: {e}"))?;
    let limits = JointLimits::ur5e();
    let home = ur_rtde::sim::SimConfig::default().initial_q;
    let start_q = runner::start_joints(&model, &home, &limits)?;
    let dt = 1.0 / RunOptions::default().rate_hz;
    let n = m.steps_to_end(dt)?;
    let roll = match hand {
        None => {
            let (q0, _) = m.start_goal_orientation();
            m.rollout(&q0, dt, n, |_| q0)?
        }
        Some(p) => {
            let mut h = CsvHand::read(p)?;
            let q0 = h.first();
            m.rollout(&q0, dt, n, |t| h.at(t).quat)?
        }
    };
    let poses: Vec<_> = roll
        .samples
        .iter()
        .map(|s| Isometry3::from_parts(s.position.into(), s.orientation))
        .collect();
    let check = ur_rtde::kinematics::check_trajectory(&poses, dt, &start_q, &limits)?;
    match check.status {
        ur_rtde::kinematics::Feasibility::Feasible => {
            let traj = check.trajectory;
            println!(
                "feasible: {} samples over {:.1} s; peak joint speed {} rad/s; peak acceleration {} rad/s²",
                poses.len(),
                m.duration_s(),
                fmt(&traj.peak_velocity),
                fmt(&traj.peak_acceleration)
            );
            Ok(())
        }
        ur_rtde::kinematics::Feasibility::Infeasible(v) => bail!("infeasible: {v}"),
    }
}

fn fmt(v: &[f64; 6]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
    format!("[{}]", parts.join(", "))
}
