//! The script port (30003): receives URScript text and recognises the two control programs
//! the simulator emulates (ours, ur_rtde's `rtde_control`). Nothing is interpreted.

use std::io::Read;
use std::net::TcpStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::robot::{Program, Watchdog, WatchdogAction};
use super::Shared;
use crate::control::script as ours;
use crate::protocol::Register;

/// Largest script accepted (ur_rtde's is ≈ 42 kB).
const MAX_SCRIPT: usize = 1 << 20;

/// What a complete script text is.
pub(crate) fn recognise(text: &str) -> Option<(Program, Option<f64>)> {
    if text.contains(ours::PROGRAM_HEADER) {
        return Some((Program::Copaint, ours::watchdog_hz_of(text)));
    }
    if text.contains("def rtde_control():") {
        let offset = text
            .split("reg_offset_int =")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|n| n.parse::<usize>().ok())
            .filter(|n| *n == 0 || *n == 24)
            .unwrap_or(0);
        return Some((
            Program::UrRtde {
                offset,
                executing: false,
                waiting_done: false,
            },
            None,
        ));
    }
    None
}

fn run(shared: &Shared, text: &str) {
    let mut r = shared.robot();
    start(&mut r, text);
    shared.refresh_latest(&r.s);
}

fn start(r: &mut super::robot::Robot, text: &str) {
    r.advance_modes(std::time::Instant::now());
    if let Err(why) = r.program_gate(true) {
        r.counters.programs_refused += 1;
        r.log(format!("script port: program not started: {why}"));
        return;
    }
    match recognise(text) {
        Some((program, watchdog)) => {
            r.start_program(program);
            if let Some(hz) = watchdog.filter(|h| h.is_finite() && *h > 0.0) {
                r.watchdog = Some(Watchdog {
                    register: Register::InputInt(ours::REG_CMD),
                    min_hz: hz,
                    action: WatchdogAction::Stop,
                    armed_tick: r.s.tick,
                });
            }
        }
        None => {
            r.counters.unknown_scripts += 1;
            let first = text
                .lines()
                .next()
                .unwrap_or_default()
                .chars()
                .take(60)
                .collect::<String>();
            r.log(format!(
                "script port: not a recognised program ({first:?}); ignored"
            ));
        }
    }
}

/// A script is complete when no byte arrived for 30 ms, or at close.
pub(crate) fn serve(mut stream: TcpStream, shared: Arc<Shared>) {
    let _ = stream.set_read_timeout(Some(Duration::from_millis(10)));
    let mut text: Vec<u8> = Vec::new();
    let mut last = Instant::now();
    let mut buf = [0u8; 16384];
    while !shared.stopped() {
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                if text.len() + n <= MAX_SCRIPT {
                    text.extend_from_slice(buf.get(..n).unwrap_or_default());
                }
                last = Instant::now();
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if !text.is_empty() && last.elapsed() >= Duration::from_millis(30) {
                    run(&shared, &String::from_utf8_lossy(&text));
                    text.clear();
                }
            }
            Err(_) => break,
        }
    }
    if !text.is_empty() {
        run(&shared, &String::from_utf8_lossy(&text));
    }
}
