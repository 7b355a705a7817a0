//! Client-side cost of receiving ur_rtde's default 58-field recipe at 500 Hz from a running
//! simulator or controller, for the side-by-side comparison with ur_rtde
//! (`bench/compare_ur_rtde.py` runs it). CPU time is this thread's time on the CPU from
//! `/proc/thread-self/schedstat` (Linux), the same counter the script reads for ur_rtde.
//!
//! ```text
//! client_cost HOST SECONDS         # receive only; receive + robot_state; receive + all values
//! client_cost HOST SECONDS servo   # wall time of servo_j calls, one per 500 Hz state
//! client_cost - N lockstep          # N step_servo_j round trips to an in-process lockstep simulator
//! ```
//! Prints one JSON object per line.

use std::time::Instant;

use ur_rtde::client::{ClientConfig, RtdeClient};
use ur_rtde::control::{ControlConfig, RobotControl, ServoParams};
use ur_rtde::protocol::UR_RTDE_DEFAULT_RECIPE;
use ur_rtde::sim::{SimConfig, Simulator};

fn cpu_ns() -> Result<u64, String> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").map_err(|e| e.to_string())?;
    s.split_whitespace()
        .next()
        .and_then(|x| x.parse().ok())
        .ok_or_else(|| format!("unexpected schedstat {s:?}"))
}

fn receive_run(host: &str, seconds: f64, work: &str) -> Result<(), Box<dyn std::error::Error>> {
    let mut c = RtdeClient::connect(host, 30004, ClientConfig::default())?;
    c.setup_outputs(UR_RTDE_DEFAULT_RECIPE, 500.0)?;
    c.start()?;
    // Settle: the first packages after start.
    for _ in 0..50 {
        c.receive()?;
    }
    let (t0, cpu0) = (Instant::now(), cpu_ns()?);
    let ts0 = c.receive()?.f64("timestamp")?;
    let (mut n, mut ts1, mut sink) = (1u64, ts0, 0.0);
    while t0.elapsed().as_secs_f64() < seconds {
        let s = c.receive()?;
        n += 1;
        ts1 = s.f64("timestamp")?;
        match work {
            "robot_state" => sink += s.robot_state().actual_q.map_or(0.0, |q| q[0]),
            "all_values" => sink += s.values().len() as f64,
            _ => {}
        }
    }
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_ns()? - cpu0);
    println!(
        "{{\"client\":\"ours\",\"what\":\"receive+{work}\",\"wall_s\":{wall:.3},\"cpu_ns\":{cpu},\"packages\":{n},\"timestamp_span_s\":{:.6},\"sink\":{sink}}}",
        ts1 - ts0
    );
    c.disconnect()?;
    Ok(())
}

fn servo_calls(host: &str, seconds: f64) -> Result<(), Box<dyn std::error::Error>> {
    let mut robot = RobotControl::connect(host, 30004, ControlConfig::default())?;
    let mut q = robot
        .last_state()
        .and_then(|s| s.actual_q)
        .ok_or("no actual_q")?;
    let q0 = q[0];
    let p = ServoParams::default();
    let mut lat = Vec::new();
    let t0 = Instant::now();
    let mut k = 0u64;
    while t0.elapsed().as_secs_f64() < seconds {
        k += 1;
        q[0] = q0 + 0.01 * (1.0 - (k as f64 * std::f64::consts::TAU / 400.0).cos());
        let t = Instant::now();
        robot.servo_j(&q, &p)?;
        lat.push(t.elapsed().as_nanos() as u64);
        // One command per 500 Hz state.
        robot.state()?;
    }
    if lat.is_empty() {
        return Err("no command in the time given".into());
    }
    lat.sort_unstable();
    let pct = |f: f64| lat[((lat.len() - 1) as f64 * f) as usize];
    println!(
        "{{\"client\":\"ours\",\"what\":\"servo_j call\",\"n\":{},\"p50_ns\":{},\"p99_ns\":{}}}",
        lat.len(),
        pct(0.5),
        pct(0.99)
    );
    robot.stop_script()?;
    Ok(())
}

fn lockstep_round_trips(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let sim = Simulator::start(SimConfig {
        lockstep: true,
        ..SimConfig::ephemeral()
    })?;
    let cfg = ControlConfig {
        script_port: sim.script_addr().port(),
        ..ControlConfig::default()
    };
    let mut robot = RobotControl::connect("127.0.0.1", sim.rtde_addr().port(), cfg)?;
    let mut q = robot
        .last_state()
        .and_then(|s| s.actual_q)
        .ok_or("no actual_q")?;
    let (q0, p) = (q[0], ServoParams::default());
    let mut lat = Vec::with_capacity(n);
    for k in 0..n + 1000 {
        q[0] = q0 + 0.1 * (1.0 - ((k as f64) * 0.002).cos());
        let t = Instant::now();
        robot.step_servo_j(&q, &p)?;
        if k >= 1000 {
            lat.push(t.elapsed().as_nanos() as u64);
        }
    }
    if lat.is_empty() {
        return Err("no round trip".into());
    }
    lat.sort_unstable();
    let pct = |f: f64| lat[((lat.len() - 1) as f64 * f) as usize];
    println!(
        "{{\"client\":\"ours\",\"what\":\"lockstep step_servo_j round trip\",\"n\":{},\"p50_ns\":{},\"p99_ns\":{}}}",
        lat.len(),
        pct(0.5),
        pct(0.99)
    );
    robot.stop_script()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let host = args.first().map_or("127.0.0.1", String::as_str);
    let seconds: f64 = args.get(1).map_or(Ok(5.0), |s| s.parse())?;
    match args.get(2).map(String::as_str) {
        Some("servo") => return servo_calls(host, seconds),
        Some("lockstep") => return lockstep_round_trips(seconds as usize),
        _ => {}
    }
    for work in ["none", "robot_state", "all_values"] {
        receive_run(host, seconds, work)?;
    }
    Ok(())
}
