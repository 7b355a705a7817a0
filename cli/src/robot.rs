//! `copaint sim` (the UR5e controller simulator of `ur-rtde`) and `copaint robot status`;
//! `copaint robot run` is in [`crate::robot_run`].

use std::net::IpAddr;
use std::time::Duration;

use anyhow::Context;
use ur_rtde::client::{ClientConfig, RtdeClient};
use ur_rtde::dashboard::DashboardClient;
use ur_rtde::sim::{SimConfig, Simulator};

/// Arguments of `copaint sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Address to bind (a loopback address; several simulators can run on 127.0.0.x).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Stop after this many seconds (runs until killed without it).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Advance the clock one 2 ms cycle per input package (faster than real time).
    #[arg(long)]
    pub lockstep: bool,
    /// RTDE port (0 = any free port).
    #[arg(long, default_value_t = 30004)]
    pub rtde_port: u16,
    /// Dashboard port (0 = any free port).
    #[arg(long, default_value_t = 29999)]
    pub dashboard_port: u16,
    /// Script port (0 = any free port).
    #[arg(long, default_value_t = 30003)]
    pub script_port: u16,
}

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
    Run(crate::robot_run::RunArgs),
}

/// Runs `copaint sim`.
pub fn run_sim(args: SimArgs) -> anyhow::Result<()> {
    let duration = match args.duration {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => anyhow::bail!("--duration {s}: must be a positive number of seconds"),
    };
    let sim = Simulator::start(SimConfig {
        host: args.host,
        rtde_port: args.rtde_port,
        dashboard_port: args.dashboard_port,
        script_port: args.script_port,
        lockstep: args.lockstep,
        duration,
        ..SimConfig::default()
    })
    .context("starting the simulator")?;
    println!(
        "copaint sim: RTDE {} dashboard {} script {}{}",
        sim.rtde_addr(),
        sim.dashboard_addr(),
        sim.script_addr(),
        if args.lockstep { " (lockstep)" } else { "" }
    );
    sim.wait();
    let c = sim.counters();
    eprintln!(
        "copaint sim: stopped; watchdog trips {}, protocol errors {}, skipped cycles {}",
        c.watchdog_trips, c.protocol_errors, c.skipped_cycles
    );
    Ok(())
}

fn timeout_of(seconds: f64) -> anyhow::Result<Duration> {
    if seconds.is_finite() && seconds > 0.0 {
        Ok(Duration::from_secs_f64(seconds))
    } else {
        anyhow::bail!("--timeout {seconds}: must be a positive number of seconds")
    }
}

fn status(
    host: &str,
    rtde_port: u16,
    dashboard_port: u16,
    timeout: f64,
    json: bool,
) -> anyhow::Result<()> {
    let timeout = timeout_of(timeout)?;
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
        println!("{out}");
    } else {
        println!(
            "{host}: {polyscope} (controller {}.{}.{}.{})",
            v.major, v.minor, v.bugfix, v.build
        );
        println!(
            "  robot mode {robot_mode}, safety {safety}, program {:?} {}",
            program.state, program.program
        );
        println!("  controller time {:.3} s", st.f64("timestamp")?);
        println!("  q [rad]   {}", fmt6(&q));
        println!("  TCP pose  {}", fmt6(&pose));
    }
    Ok(())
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
        RobotCommand::Run(args) => crate::robot_run::run(args),
    }
}
