//! One execution of a DMP model with a θ on a robot or the simulator: the 500 Hz control loop
//! that the demo, `copaint session` and `copaint robot run` share.
//!
//! Each cycle: read the hand (still, CSV replay, UDP, or the virtual operator looking at the
//! piece as the robot actually presents it), step the DMP with it, turn the pose into joint
//! targets by analytic IK nearest to the previous target, check the joint speed against the
//! UR5e limits, and stream the target with `servo_j`, which returns the robot's next state
//! (in lockstep the simulator's clock advances one 2 ms cycle per target). An unreachable pose
//! or a joint speed beyond the limit ends the run as *infeasible* (the robot is stopped) with
//! the first violation; a missed controller cycle is counted (deadline misses).

use crate::hand::{CsvHand, HandStats, UdpHand};
use crate::operator::VirtualOperator;
use anyhow::{bail, Context};
use dmps::{CartesianDmp, Theta};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::time::Instant;
use ur_rtde::control::{ControlConfig, RobotControl, ServoParams};
use ur_rtde::kinematics::{self, JointLimits, Joints};

/// Where the hand comes from during a run.
pub enum HandInput<'a> {
    /// A trace replayed at its time stamps.
    Csv(&'a mut CsvHand),
    /// Live datagrams.
    Udp(&'a mut UdpHand),
    /// The virtual operator.
    Virtual(&'a mut VirtualOperator),
}

/// Settings of one run.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Control rate (Hz), 500 for the UR5e.
    pub rate_hz: f64,
    /// `servoj` parameters.
    pub servo: ServoParams,
    /// Record one trajectory sample every this many cycles.
    pub record_every: usize,
    /// Joint limits the targets are checked against.
    pub limits: JointLimits,
    /// Hold the start pose (the static test) instead of running the DMP, for this long (s).
    pub hold_s: Option<f64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            rate_hz: 500.0,
            servo: ServoParams::default(),
            record_every: 10,
            limits: JointLimits::ur5e(),
            hold_s: None,
        }
    }
}

/// One recorded sample of the robot.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct TrajSample {
    /// Time since the start of the run (s).
    pub t: f64,
    /// Commanded flange position (m).
    pub commanded: [f64; 3],
    /// Actual flange position from the robot (m).
    pub actual: [f64; 3],
    /// Actual flange orientation `[qx, qy, qz, qw]`.
    pub actual_quat: [f64; 4],
}

/// One hand reading of a replayed or live source, as the run received it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTraceSample {
    /// Time since the start of the run (s) at which the reading arrived (was current).
    pub t: f64,
    /// Orientation `[qx, qy, qz, qw]` in the base frame.
    pub quat: [f64; 4],
    /// Position `[x, y, z]` (m) in the base frame, when the source has it.
    pub pos: Option<[f64; 3]>,
}

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunRecord {
    /// θ = [τ̄, k_s, k_m] (the static test's τ̄ is 1/hold).
    pub theta: [f64; 3],
    /// Planned duration (s).
    pub duration_s: f64,
    /// Control cycles run.
    pub cycles: usize,
    /// Whether the run went to its end.
    pub completed: bool,
    /// Why the run was stopped early (the first kinematic violation), if it was.
    pub infeasible: Option<String>,
    /// Controller cycles missed by the loop (deadline misses).
    pub missed_cycles: u64,
    /// Largest gap between two robot states (s).
    pub max_gap_s: f64,
    /// DMP steps with an active saturation limit.
    pub saturated_steps: usize,
    /// Largest joint speed commanded (rad/s).
    pub peak_joint_speed: f64,
    /// Live hand source counters.
    pub hand: Option<HandStats>,
    /// Wall-clock time of the run (s).
    pub wall_s: f64,
    /// The robot trajectory, decimated.
    #[serde(skip)]
    pub trajectory: Vec<TrajSample>,
    /// Every new hand reading of a CSV or UDP source (each trace sample or valid datagram
    /// once, when it arrived; stale cycles add none): the painter's hand for the metrics.
    #[serde(skip)]
    pub hand_trace: Vec<HandTraceSample>,
}

impl RunRecord {
    /// The hand trace as a trajectory file (`t,x,y,z,qx,qy,qz,qw`): if any reading has a
    /// position, the readings that have one (the metrics need positions); otherwise every
    /// reading, orientations only.
    pub fn hand_trajectory(&self) -> crate::trajcsv::Trajectory {
        let with_pos: Vec<&HandTraceSample> =
            self.hand_trace.iter().filter(|s| s.pos.is_some()).collect();
        if with_pos.is_empty() {
            return crate::trajcsv::Trajectory {
                t: self.hand_trace.iter().map(|s| s.t).collect(),
                pos: None,
                quat: Some(self.hand_trace.iter().map(|s| s.quat).collect()),
            };
        }
        crate::trajcsv::Trajectory {
            t: with_pos.iter().map(|s| s.t).collect(),
            pos: Some(with_pos.iter().filter_map(|s| s.pos).collect()),
            quat: Some(with_pos.iter().map(|s| s.quat).collect()),
        }
    }
}

fn trace_sample(t: f64, r: &crate::hand::HandReading) -> HandTraceSample {
    HandTraceSample {
        t,
        quat: [r.quat.i, r.quat.j, r.quat.k, r.quat.w],
        pos: r.pos.map(|p| [p.x, p.y, p.z]),
    }
}

/// The pose of a DMP state.
fn dmp_pose(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(*p), *q)
}

/// The joints the robot is at now (waits for one state).
pub fn current_joints(ctrl: &mut RobotControl) -> anyhow::Result<Joints> {
    ctrl.idle()?;
    let s = ctrl.state()?;
    s.actual_q.context("the robot's state has no actual_q")
}

/// Moves the robot in joint space to `target` with a smooth (cosine) profile whose peak joint
/// speed is at most `max_speed` rad/s, streaming `servo_j` at the control rate.
pub fn move_to(
    ctrl: &mut RobotControl,
    target: &Joints,
    max_speed: f64,
    opts: &RunOptions,
) -> anyhow::Result<()> {
    opts.limits.check_position("start pose", target)?;
    // Start from rest: a servo stream that begins while the arm still moves (after a
    // stopped run) implies an instant stop, which ur-rtde refuses.
    let mut from = current_joints(ctrl)?;
    for _ in 0..(5.0 * opts.rate_hz) as usize {
        if ctrl
            .last_state()
            .and_then(|s| s.actual_qd)
            .is_some_and(|qd| qd.iter().all(|v| v.abs() < 1e-3))
        {
            break;
        }
        from = current_joints(ctrl)?;
    }
    let dist = from
        .iter()
        .zip(target)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dt = 1.0 / opts.rate_hz;
    // Cosine profile: peak speed = π/2 · dist / T.
    let duration = (std::f64::consts::FRAC_PI_2 * dist / max_speed).max(0.2);
    let n = (duration / dt).ceil() as usize;
    for k in 1..=n {
        let s = 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / n as f64).cos();
        let mut q = from;
        for j in 0..6 {
            q[j] = from[j] + s * (target[j] - from[j]);
        }
        ctrl.step_servo_j(&q, &opts.servo)?;
    }
    // Settle: hold the target until the joints are there.
    for _ in 0..(opts.rate_hz as usize) {
        let s = ctrl.step_servo_j(target, &opts.servo)?;
        if let Some(q) = s.actual_q {
            if q.iter().zip(target).all(|(a, b)| (a - b).abs() < 1e-4) {
                return Ok(());
            }
        }
    }
    Ok(())
}

/// The joint configuration for the model's start pose nearest to `seed`.
pub fn start_joints(
    model: &CartesianDmp,
    seed: &Joints,
    limits: &JointLimits,
) -> anyhow::Result<Joints> {
    let (p0, _) = model.start_goal_position();
    let (q0, _) = model.start_goal_orientation();
    kinematics::ik_nearest(&dmp_pose(&p0, &q0), seed, limits)
        .context("the model's start pose is not reachable by the UR5e")
}

/// Keeps the robot's control program alive — one `idle` command and one state per controller
/// cycle, so the controller's watchdog (10 Hz) does not stop it — while `work` runs on
/// another thread (a feasibility check, a long computation). Returns `work`'s result.
pub fn while_fed<T: Send>(
    ctrl: &mut RobotControl,
    work: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    std::thread::scope(|scope| {
        let job = scope.spawn(work);
        while !job.is_finished() {
            keep_alive(ctrl)?;
        }
        job.join()
            .map_err(|_| anyhow::anyhow!("the background computation panicked"))
    })
}

/// One controller cycle without a new target: the watchdog is fed, the state read (blocks
/// until the next state, 2 ms on a robot).
pub fn keep_alive(ctrl: &mut RobotControl) -> anyhow::Result<()> {
    ctrl.idle()?;
    ctrl.state()?;
    Ok(())
}

/// Checks before a run that θ is feasible on the UR5e: the nominal rollout (still hand) at the
/// control rate, IK along the path from `seed`, joint positions, speeds and accelerations.
/// Returns the first violation as text, or `None` when feasible.
pub fn preflight(
    model: &CartesianDmp,
    theta: Theta,
    seed: &Joints,
    opts: &RunOptions,
) -> anyhow::Result<Option<String>> {
    let mut m = model.clone();
    m.set_theta(theta)?;
    let dt = 1.0 / opts.rate_hz;
    let n = m.steps_to_end(dt)?;
    let (q_start, _) = m.start_goal_orientation();
    let roll = m.rollout(&q_start, dt, n, |_| q_start)?;
    let poses: Vec<_> = roll
        .samples
        .iter()
        .map(|s| dmp_pose(&s.position, &s.orientation))
        .collect();
    let check = kinematics::check_trajectory(&poses, dt, seed, &opts.limits)?;
    Ok(check.status.violation().map(|v| v.to_string()))
}

/// Runs `model` with `theta` on the robot behind `ctrl`, which must already be at the start
/// pose (see [`move_to`]). `q0_hand` is the hand's orientation at the start.
pub fn execute(
    model: &CartesianDmp,
    theta: Theta,
    ctrl: &mut RobotControl,
    mut hand: HandInput<'_>,
    q0_hand: &UnitQuaternion<f64>,
    opts: &RunOptions,
) -> anyhow::Result<RunRecord> {
    let wall = Instant::now();
    let mut m = model.clone();
    let dt = 1.0 / opts.rate_hz;
    let (n, duration_s, theta_out) = match opts.hold_s {
        Some(hold) => {
            let n = (hold / dt).round() as usize;
            (n, hold, [1.0 / hold, 0.0, 1.0])
        }
        None => {
            m.set_theta(theta)?;
            (
                m.steps_to_end(dt)?,
                m.duration_s(),
                [theta.tau_bar, theta.k_s, theta.k_m],
            )
        }
    };
    let mut state = m.start(q0_hand)?;
    let stats0 = ctrl.stats();
    let mut q_prev = current_joints(ctrl)?;
    let mut actual = ctrl
        .last_state()
        .and_then(|s| s.actual_tcp_pose)
        .map(|v| kinematics::vector_to_pose(&v))
        .context("the robot's state has no actual_TCP_pose")?;
    let mut hand_q = *q0_hand;
    let record_every = opts.record_every.max(1);
    let mut record = RunRecord {
        theta: theta_out,
        duration_s,
        cycles: 0,
        completed: false,
        infeasible: None,
        missed_cycles: 0,
        max_gap_s: 0.0,
        saturated_steps: 0,
        peak_joint_speed: 0.0,
        hand: None,
        wall_s: 0.0,
        trajectory: Vec::with_capacity(n / record_every + 2),
        hand_trace: Vec::new(),
    };
    let mut next_look = 0.0;
    // Which reading was recorded last (trace index, or datagrams received).
    let mut last_reading = None;
    for k in 0..n {
        let t = k as f64 * dt;
        // 1. The hand.
        match &mut hand {
            HandInput::Csv(h) => {
                let r = h.at(t);
                hand_q = r.quat;
                if last_reading != Some(h.index()) {
                    last_reading = Some(h.index());
                    record.hand_trace.push(trace_sample(t, &r));
                }
            }
            HandInput::Udp(h) => {
                // Stale data holds the last valid orientation: the last goal.
                if let (Some(r), _fresh) = h.poll(Instant::now()) {
                    hand_q = r.quat;
                    let received = h.stats().received;
                    if last_reading != Some(received as usize) {
                        last_reading = Some(received as usize);
                        record.hand_trace.push(trace_sample(t, &r));
                    }
                }
            }
            HandInput::Virtual(op) => {
                if t >= next_look {
                    hand_q = op.observe(t, &actual).quat;
                    next_look += op.period_s();
                }
            }
        }
        // 2. The DMP (or the held start pose).
        if opts.hold_s.is_none() {
            let rep = m
                .step(&mut state, &hand_q, dt)
                .with_context(|| format!("cycle {k}, t = {t:.3} s: DMP step"))?;
            record.saturated_steps += usize::from(rep.saturation.any());
        }
        let target_pose = dmp_pose(&state.position, &state.orientation);
        // 3. IK and the speed check.
        let q = match kinematics::ik_nearest(&target_pose, &q_prev, &opts.limits) {
            Ok(q) => q,
            Err(e) => {
                record.infeasible = Some(format!("t = {t:.3} s: {e}"));
                break;
            }
        };
        let mut over = None;
        for j in 0..6 {
            let v = (q[j] - q_prev[j]) / dt;
            record.peak_joint_speed = record.peak_joint_speed.max(v.abs());
            if v.abs() > opts.limits.vel_max[j] && over.is_none() {
                over = Some((j, v));
            }
        }
        if let Some((j, v)) = over {
            record.infeasible = Some(format!(
                "t = {t:.3} s: joint {j} speed {v:.3} rad/s beyond the limit {:.3} rad/s",
                opts.limits.vel_max[j]
            ));
            break;
        }
        // 4. Stream the target; the robot's next state comes back.
        // ur-rtde refuses a target beyond the speed/acceleration limits before sending it.
        let s = match ctrl.step_servo_j(&q, &opts.servo) {
            Err(ur_rtde::Error::Infeasible(v)) => {
                record.infeasible = Some(format!("t = {t:.3} s: {v}"));
                break;
            }
            r => r.with_context(|| format!("cycle {k}, t = {t:.3} s: servo_j"))?,
        };
        if let Some(v) = s.actual_tcp_pose {
            actual = kinematics::vector_to_pose(&v);
        }
        q_prev = q;
        record.cycles += 1;
        if k % record_every == 0 {
            let a = actual.translation.vector;
            let aq = actual.rotation;
            record.trajectory.push(TrajSample {
                t,
                commanded: [
                    target_pose.translation.x,
                    target_pose.translation.y,
                    target_pose.translation.z,
                ],
                actual: [a.x, a.y, a.z],
                actual_quat: [aq.i, aq.j, aq.k, aq.w],
            });
        }
    }
    record.completed = record.infeasible.is_none() && record.cycles == n;
    if record.infeasible.is_some() {
        // Stop at once, then keep the watchdog fed while decelerating.
        ctrl.stop_j(opts.limits.acc_max[0].min(10.0))?;
        for _ in 0..(opts.rate_hz as usize / 2) {
            ctrl.idle()?;
            ctrl.state()?;
        }
    }
    let stats = ctrl.stats();
    record.missed_cycles = stats.missed_cycles - stats0.missed_cycles;
    record.max_gap_s = stats.max_gap_s;
    if let HandInput::Udp(h) = &hand {
        record.hand = Some(h.stats());
    }
    record.wall_s = wall.elapsed().as_secs_f64();
    if record.cycles == 0 && n > 0 && record.infeasible.is_none() {
        bail!("the run did not execute a single cycle");
    }
    Ok(record)
}

/// A robot (or an in-process simulator) under our control program, with the joints of the
/// model's start pose.
pub struct Robot {
    /// The in-process simulator, when there is one (kept alive here: dropping it stops it).
    pub _sim: Option<ur_rtde::sim::SimHandle>,
    /// Our control program's connection.
    pub ctrl: RobotControl,
    /// Joints of the model's start pose (IK nearest to where the robot is).
    pub start_q: Joints,
}

/// Starts an in-process simulator on free loopback ports, already at the model's start pose,
/// and connects to it (`lockstep`: one 2 ms cycle per command, faster than real time).
pub fn connect_sim(model: &CartesianDmp, lockstep: bool) -> anyhow::Result<Robot> {
    let limits = JointLimits::ur5e();
    let seed = ur_rtde::sim::SimConfig::default().initial_q;
    let start_q = start_joints(model, &seed, &limits)?;
    let sim = ur_rtde::sim::Simulator::start(ur_rtde::sim::SimConfig {
        lockstep,
        initial_q: start_q,
        ..ur_rtde::sim::SimConfig::ephemeral()
    })?;
    let ctrl = RobotControl::connect(
        &sim.rtde_addr().ip().to_string(),
        sim.rtde_addr().port(),
        ControlConfig {
            script_port: sim.script_addr().port(),
            ..ControlConfig::default()
        },
    )?;
    Ok(Robot {
        _sim: Some(sim),
        ctrl,
        start_q,
    })
}

/// Connects to a robot controller (RTDE `rtde_port`, our program uploaded to `script_port`).
pub fn connect_robot(
    host: &str,
    rtde_port: u16,
    script_port: u16,
    model: &CartesianDmp,
) -> anyhow::Result<Robot> {
    let mut ctrl = RobotControl::connect(
        host,
        rtde_port,
        ControlConfig {
            script_port,
            ..ControlConfig::default()
        },
    )
    .with_context(|| format!("connecting to the robot at {host} (is it in remote control?)"))?;
    let here = current_joints(&mut ctrl)?;
    let start_q = start_joints(model, &here, &JointLimits::ur5e())?;
    Ok(Robot {
        _sim: None,
        ctrl,
        start_q,
    })
}

/// Reads a model written by `copaint dmp learn`; errors name the file and line.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<CartesianDmp> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}:{}: {e}", path.display(), e.line()))
}
