//! `ur-rtde-sim`: runs the UR5e controller simulator until killed or `--duration` passes.
//!
//! ```text
//! ur-rtde-sim [--host 127.0.0.1] [--rtde-port 30004] [--dashboard-port 29999]
//!             [--script-port 30003] [--duration SECONDS] [--lockstep] [--ready]
//!             [--local-control]
//! ```

use std::process::ExitCode;
use std::time::Duration;
use ur_rtde::sim::{SimConfig, Simulator};

const USAGE: &str = "usage: ur-rtde-sim [--host IP] [--rtde-port P] [--dashboard-port P] [--script-port P] [--duration S] [--lockstep] [--ready] [--local-control]

A UR5e controller simulator: RTDE (30004), dashboard (29999) and script port (30003) on
127.0.0.1 by default, until killed or --duration seconds have passed. It boots as a UR5e
does, POWER_OFF with the brakes engaged: dashboard `power on`, then `brake release`, before a
program runs. --ready starts RUNNING instead; --local-control refuses remote commands and
programs as a pendant in local mode does.";

/// What the command line asks for.
enum Command {
    Run(Box<SimConfig>),
    Help,
}

fn parse(args: &[String]) -> Result<Command, String> {
    let mut cfg = SimConfig::strict();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        let port =
            |name: &str, v: String| v.parse::<u16>().map_err(|e| format!("{name} {v:?}: {e}"));
        match a.as_str() {
            "--host" => {
                let v = val("--host")?;
                cfg.host = v.parse().map_err(|e| format!("--host {v:?}: {e}"))?;
            }
            "--rtde-port" => cfg.rtde_port = port(a, val(a)?)?,
            "--dashboard-port" => cfg.dashboard_port = port(a, val(a)?)?,
            "--script-port" => cfg.script_port = port(a, val(a)?)?,
            "--duration" => {
                let v = val(a)?;
                let s: f64 = v.parse().map_err(|e| format!("--duration {v:?}: {e}"))?;
                if !(s.is_finite() && s > 0.0) {
                    return Err(format!(
                        "--duration {s} must be a positive number of seconds"
                    ));
                }
                cfg.duration = Some(Duration::from_secs_f64(s));
            }
            "--lockstep" => cfg.lockstep = true,
            "--ready" => cfg.ready = true,
            "--local-control" => cfg.remote_control = false,
            "-h" | "--help" => return Ok(Command::Help),
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    Ok(Command::Run(Box::new(cfg)))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg = match parse(&args) {
        Ok(Command::Run(c)) => *c,
        Ok(Command::Help) => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let ready = cfg.ready;
    match Simulator::start(cfg) {
        Ok(sim) => {
            println!(
                "ur-rtde-sim: RTDE {} dashboard {} script {} ({})",
                sim.rtde_addr(),
                sim.dashboard_addr(),
                sim.script_addr(),
                if ready {
                    "ready: RUNNING"
                } else {
                    "POWER_OFF: power on, then brake release"
                }
            );
            sim.wait();
            // The controller log (programs refused, protective stops, malformed packages).
            for line in sim.log() {
                eprintln!("ur-rtde-sim log: {line}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
