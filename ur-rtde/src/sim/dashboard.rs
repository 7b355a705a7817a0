//! The dashboard server (29999): a line protocol, one reply line per command.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::Duration;

use super::robot::{mode, runtime, Program};
use super::Shared;

/// PolyScope version line the simulator reports.
pub(crate) const POLYSCOPE_VERSION: &str = "URSoftware 5.21.0.1215 (Dec 01 2024)";

fn mode_name(m: i32) -> &'static str {
    match m {
        -1 => "NO_CONTROLLER",
        0 => "DISCONNECTED",
        1 => "CONFIRM_SAFETY",
        2 => "BOOTING",
        3 => "POWER_OFF",
        4 => "POWER_ON",
        5 => "IDLE",
        6 => "BACKDRIVE",
        7 => "RUNNING",
        _ => "UPDATING_FIRMWARE",
    }
}

fn state_name(s: u32) -> &'static str {
    match s {
        0 => "STOPPING",
        1 => "STOPPED",
        2 => "PLAYING",
        3 => "PAUSING",
        4 => "PAUSED",
        _ => "RESUMING",
    }
}

/// The reply to one command line; `None` closes the connection after `quit`.
pub(crate) fn reply(shared: &Shared, line: &str) -> (String, bool) {
    let cmd = line.trim();
    let mut r = shared.robot();
    let name = r.loaded.clone().unwrap_or_else(|| "<unnamed>".into());
    let out = match cmd {
        "power on" => {
            if r.s.robot_mode == mode::POWER_OFF {
                r.s.robot_mode = mode::IDLE;
            }
            "Powering on".to_owned()
        }
        "power off" => {
            r.stop_program();
            r.s.robot_mode = mode::POWER_OFF;
            "Powering off".to_owned()
        }
        "brake release" => {
            if r.s.robot_mode >= mode::IDLE {
                r.s.robot_mode = mode::RUNNING;
            }
            "Brake releasing".to_owned()
        }
        "play" => {
            if r.loaded.is_none() {
                "Failed to execute: play".to_owned()
            } else if r.s.robot_mode != mode::RUNNING {
                "Failed to execute: play (robot is not running)".to_owned()
            } else {
                r.start_program(Program::Loaded);
                "Starting program".to_owned()
            }
        }
        "stop" => {
            if r.s.runtime_state == runtime::STOPPED {
                "Failed to execute: stop".to_owned()
            } else {
                r.stop_program();
                "Stopped".to_owned()
            }
        }
        "pause" => {
            if r.s.runtime_state == runtime::PLAYING {
                r.s.runtime_state = runtime::PAUSED;
                "Pausing program".to_owned()
            } else {
                "Failed to execute: pause".to_owned()
            }
        }
        "robotmode" => format!("Robotmode: {}", mode_name(r.s.robot_mode)),
        "safetystatus" => "Safetystatus: NORMAL".to_owned(),
        "safetymode" => "Safetymode: NORMAL".to_owned(),
        "programState" => format!("{} {}", state_name(r.s.runtime_state), name),
        "running" => format!("Program running: {}", r.s.runtime_state == runtime::PLAYING),
        "PolyscopeVersion" => POLYSCOPE_VERSION.to_owned(),
        "get serial number" => "20215300001".to_owned(),
        "get robot model" => "UR5".to_owned(),
        "is in remote control" => "true".to_owned(),
        "get loaded program" => match &r.loaded {
            Some(p) => format!("Loaded program: {p}"),
            None => "No program loaded".to_owned(),
        },
        "unlock protective stop" => "Protective stop releasing".to_owned(),
        "close safety popup" => "closing safety popup".to_owned(),
        "close popup" => "closing popup".to_owned(),
        "restart safety" => "Restarting safety".to_owned(),
        "quit" => return ("Disconnected".to_owned(), true),
        c if c.starts_with("load ") => {
            let file = c.trim_start_matches("load ").trim().to_owned();
            r.loaded = Some(file.clone());
            format!("Loading program: {file}")
        }
        c => format!("could not understand: '{c}'"),
    };
    (out, false)
}

pub(crate) fn serve(stream: TcpStream, shared: Arc<Shared>) {
    let _ = stream.set_read_timeout(Some(Duration::from_millis(100)));
    let Ok(mut w) = stream.try_clone() else {
        return;
    };
    if w.write_all(b"Connected: Universal Robots Dashboard Server\n")
        .is_err()
    {
        return;
    }
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    while !shared.stopped() {
        match reader.read_line(&mut line) {
            Ok(0) => return,
            Ok(_) => {
                if !line.ends_with('\n') {
                    continue;
                }
                if line.len() > 4096 {
                    line.clear();
                    continue;
                }
                let (out, quit) = reply(&shared, &line);
                line.clear();
                if w.write_all(format!("{out}\n").as_bytes()).is_err() || quit {
                    return;
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if line.len() > 4096 {
                    line.clear();
                }
            }
            Err(_) => {
                // Not UTF-8 or reset: answer once and drop the line.
                line.clear();
                if w.write_all(b"could not understand: '<binary>'\n").is_err() {
                    return;
                }
            }
        }
    }
}
