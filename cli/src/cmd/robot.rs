//! `copaint robot status` and `copaint robot run` (one execution of a model with θ and a
//! hand source against a robot or the simulator).

use anyhow::Context;
use ur_rtde::client::{ClientConfig, RtdeClient};
use ur_rtde::dashboard::DashboardClient;

/// `copaint robot` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// Print the robot's state (dashboard + RTDE).
    Status {
        /// Robot (or simulator) address.
        #[arg(long)]
        host: String,
        /// RTDE port.
        #[arg(long, default_value_t = 30004)]
        rtde_port: u16,
        /// Dashboard port.
        #[arg(long, default_value_t = 29999)]
        dashboard_port: u16,
        /// Timeout of each connection and reply, in seconds.
        #[arg(long, default_value_t = 2.0)]
        timeout: f64,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// One execution of a model with θ and a hand source.
    Run(RunArgs),
}

fn status(
    host: &str,
    rtde_port: u16,
    dashboard_port: u16,
    timeout: f64,
    json: bool,
) -> anyhow::Result<()> {
    let timeout = crate::cmd::seconds("--timeout", timeout, 0.01, 600.0)?;
    let mut d = DashboardClient::connect(host, dashboard_port, timeout)
        .with_context(|| format!("dashboard {host}:{dashboard_port}"))?;
    let polyscope = d.polyscope_version()?.text;
    let robot_mode = format!("{:?}", d.robot_mode()?);
    let safety = format!("{:?}", d.safety_status()?);
    let program = d.program_state()?;
    let cfg = ClientConfig {
        connect_timeout: timeout,
        timeout,
    };
    let mut c = RtdeClient::connect(host, rtde_port, cfg)
        .with_context(|| format!("RTDE {host}:{rtde_port}"))?;
    let v = c.controller_version();
    c.setup_outputs(
        &[
            "timestamp",
            "actual_q",
            "actual_TCP_pose",
            "robot_mode",
            "safety_mode",
            "runtime_state",
        ],
        10.0,
    )?;
    c.start()?;
    let st = c.receive()?;
    let q = st.vector6("actual_q")?;
    let pose = st.vector6("actual_TCP_pose")?;
    let out = serde_json::json!({
        "host": host,
        "polyscope": polyscope,
        "controller_version": [v.major, v.minor, v.bugfix, v.build],
        "protocol_version": c.version().number(),
        "robot_mode": robot_mode,
        "safety_status": safety,
        "program_state": format!("{:?}", program.state),
        "program": program.program,
        "timestamp_s": st.f64("timestamp")?,
        "runtime_state": st.u32("runtime_state")?,
        "actual_q_rad": q,
        "actual_tcp_pose": pose,
    });
    c.disconnect()?;
    if json {
        return crate::cmd::print(&out.to_string());
    }
    crate::cmd::print(&format!(
        "{host}: {polyscope} (controller {}.{}.{}.{})\n  robot mode {robot_mode}, safety {safety}, program {:?} {}\n  controller time {:.3} s\n  q [rad]   {}\n  TCP pose  {}",
        v.major,
        v.minor,
        v.bugfix,
        v.build,
        program.state,
        program.program,
        st.f64("timestamp")?,
        fmt6(&q),
        fmt6(&pose)
    ))
}

fn fmt6(v: &[f64; 6]) -> String {
    v.iter()
        .map(|x| format!("{x:+.4}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs a `copaint robot` subcommand.
pub fn run(cmd: RobotCommand) -> anyhow::Result<()> {
    match cmd {
        RobotCommand::Status {
            host,
            rtde_port,
            dashboard_port,
            timeout,
            json,
        } => status(&host, rtde_port, dashboard_port, timeout, json),
        RobotCommand::Run(args) => run_once(args),
    }
}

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
    /// θ = TAU,KS,KM.
    #[arg(long)]
    pub theta: String,
    /// Hand source: csv:FILE, udp:HOST:PORT[,from=ADDR] or virtual.
    #[arg(long)]
    pub hand: HandSpec,
    /// Seconds without hand data after which it is stale (udp), 0.001–60.
    #[arg(long, default_value_t = 0.2)]
    pub hand_timeout: f64,
    /// Write the robot's actual flange trajectory (decimated to 50 Hz) to this CSV.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Write the hand readings of the run (each once, as received) to this CSV
    /// (`t,x,y,z,qx,qy,qz,qw`, positions when the source has them).
    #[arg(long, value_name = "FILE")]
    pub hand_out: Option<PathBuf>,
    /// Print the run's record as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

use copaint::cell::{Cell, CellConfig, RunPlan};
use copaint::hand::{CsvHand, HandSource, HandSpec, UdpHand};
use std::path::PathBuf;

/// Checks before anything moves that an output file can be written: its folder exists and
/// it is not one of the inputs.
fn check_writable(out: &std::path::Path, inputs: &[&std::path::Path]) -> anyhow::Result<()> {
    copaint::files::check_output(out, inputs)?;
    copaint::files::check_target(out)?;
    Ok(())
}

/// Runs `copaint robot run`.
fn run_once(args: RunArgs) -> anyhow::Result<()> {
    if args.hand_out.is_some() && matches!(args.hand, HandSpec::Virtual) {
        anyhow::bail!("--hand-out records a csv or udp hand, not the virtual operator");
    }
    let theta = copaint::theta::parse(&args.theta)?;
    let timeout = crate::cmd::seconds("--hand-timeout", args.hand_timeout, 0.001, 60.0)?;
    let mut inputs = vec![args.model.as_path()];
    if let HandSpec::Csv(p) = &args.hand {
        inputs.push(p);
    }
    for out in args.out.iter().chain(&args.hand_out) {
        check_writable(out, &inputs)?;
    }
    let mut model = copaint::model::load_model(&args.model)?;
    model
        .set_theta(theta)
        .map_err(|e| copaint::Error::dmp("--theta", e))?;
    let cfg = CellConfig::default();
    let mut cell = match &args.host {
        None => Cell::simulated(model, args.lockstep, cfg)?,
        Some(h) => Cell::robot(h, args.rtde_port, args.script_port, model, cfg)?,
    };
    // The check takes up to ≈ 0.1 s for a long θ: the control program is kept alive meanwhile.
    if let copaint::feasibility::Feasibility::Infeasible(v) = cell.check(theta)? {
        return Err(crate::cmd::Unfinished {
            message: format!("θ is infeasible on the UR5e (nothing was executed): {v}"),
            code: 4,
        }
        .into());
    }
    // The hand is opened once the check has passed, just before the run.
    let mut hand: Box<dyn HandSource> = match &args.hand {
        HandSpec::Csv(p) => Box::new(CsvHand::read(p)?),
        HandSpec::Udp { bind, from } => Box::new(UdpHand::bind(
            bind,
            *from,
            timeout,
            std::time::Duration::from_secs(30),
        )?),
        HandSpec::Virtual => Box::new(copaint::operator::VirtualHand::new(
            copaint::operator::Participant::defaults(1).remove(0),
            copaint::operator::Scene::default(),
            copaint::operator::CostWeights::default(),
        )),
    };
    if hand.is_live() {
        eprintln!("moving to the start pose, then waiting for the hand (align it with the piece)…");
    } else {
        eprintln!("moving to the start pose…");
    }
    let record = cell.execute(RunPlan::Dmp(theta), hand.as_mut())?;
    if let Some(out) = &args.out {
        copaint::trace::write_trajectory(out, &record.robot_trajectory())?;
    }
    if let Some(path) = &args.hand_out {
        copaint::trace::write_trajectory(path, &record.hand_trajectory())?;
    }
    if args.json {
        crate::cmd::print(&serde_json::to_string_pretty(&record)?)?;
    } else {
        let mut text = format!(
            "{} cycles of {:.3} s ({:.1} s), {} missed controller cycles (largest gap {:.1} ms), peak joint speed {:.3} rad/s, {} saturated DMP steps",
            record.cycles,
            1.0 / cfg.rate_hz,
            record.duration_s,
            record.missed_cycles,
            1000.0 * record.max_gap_s,
            record.peak_joint_speed,
            record.saturated_steps
        );
        if let Some(h) = record.hand {
            text += &format!(
                "\nhand: {} datagrams, {} malformed, {} from other senders, {} with t going backwards, {} times stale ({} cycles on the last goal)",
                h.received, h.malformed, h.foreign, h.backwards, h.stale_events, h.stale_cycles
            );
        }
        text += &match record.feasibility.violation() {
            Some(v) => format!("\nstopped: {v}"),
            None => "\ncompleted".to_string(),
        };
        crate::cmd::print(&text)?;
    }
    if !record.is_feasible() {
        return Err(crate::cmd::Unfinished {
            message: "the run was stopped before its end".into(),
            code: 4,
        }
        .into());
    }
    Ok(())
}
