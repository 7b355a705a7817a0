//! The simulated UR5e's robot and safety state: power-on sequence (POWER_OFF → POWER_ON → IDLE
//! → RUNNING, with the controller's delays), brakes, remote/local control, protective stops and
//! their 5 s unlock rule, and the gate every program start goes through.

use std::time::{Duration, Instant};

use super::robot::{mode, Motion, Robot};

/// safety_mode values.
pub mod safety {
    /// NORMAL.
    pub const NORMAL: i32 = 1;
    /// PROTECTIVE_STOP.
    pub const PROTECTIVE_STOP: i32 = 3;
}

/// joint_mode values (every joint reports the same).
pub mod joint {
    /// JOINT_POWER_OFF_MODE (brakes engaged, no power).
    pub const POWER_OFF: i32 = 239;
    /// JOINT_MOTOR_INITIALISATION_MODE (brake release in progress).
    pub const MOTOR_INITIALISATION: i32 = 246;
    /// JOINT_BOOTING_MODE (powering on).
    pub const BOOTING: i32 = 247;
    /// JOINT_RUNNING_MODE.
    pub const RUNNING: i32 = 253;
    /// JOINT_IDLE_MODE (powered, brakes engaged).
    pub const IDLE: i32 = 255;
}

/// The controller's delays and start state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ModeConfig {
    pub ready: bool,
    pub remote_control: bool,
    pub power_on: Duration,
    pub brake_release: Duration,
    pub unlock_after: Duration,
}

/// A transition under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Pending {
    /// POWER_ON → IDLE at the instant.
    PoweredOn(Instant),
    /// IDLE → RUNNING at the instant.
    BrakesReleased(Instant),
}

/// The robot and safety state beside the joint state.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Modes {
    pub config: ModeConfig,
    pub pending: Option<Pending>,
    pub protective_since: Option<Instant>,
    pub popup: Option<String>,
}

impl Modes {
    pub fn new(config: ModeConfig) -> Modes {
        Modes {
            config,
            pending: None,
            protective_since: None,
            popup: None,
        }
    }
}

pub(crate) use crate::control::{robot_mode_name as mode_name, safety_mode_name as safety_name};

impl Robot {
    /// Applies the transitions whose delay has passed.
    pub fn advance_modes(&mut self, now: Instant) {
        match self.modes.pending {
            Some(Pending::PoweredOn(at)) if now >= at => {
                self.modes.pending = None;
                self.set_robot_mode(mode::IDLE);
            }
            Some(Pending::BrakesReleased(at)) if now >= at => {
                self.modes.pending = None;
                self.set_robot_mode(mode::RUNNING);
            }
            _ => {}
        }
    }

    fn set_robot_mode(&mut self, m: i32) {
        self.s.robot_mode = m;
        self.s.joint_mode = match m {
            mode::POWER_OFF => joint::POWER_OFF,
            mode::POWER_ON => joint::BOOTING,
            mode::IDLE if matches!(self.modes.pending, Some(Pending::BrakesReleased(_))) => {
                joint::MOTOR_INITIALISATION
            }
            mode::IDLE => joint::IDLE,
            _ => joint::RUNNING,
        };
    }

    /// Dashboard `power on`: POWER_OFF → POWER_ON, IDLE after the power-on delay.
    pub fn power_on(&mut self, now: Instant) {
        if self.s.robot_mode == mode::POWER_OFF {
            self.modes.pending = Some(Pending::PoweredOn(now + self.modes.config.power_on));
            self.set_robot_mode(mode::POWER_ON);
        }
    }

    /// Dashboard `brake release`: IDLE → RUNNING after the brake-release delay.
    pub fn brake_release(&mut self, now: Instant) {
        if self.s.robot_mode == mode::IDLE && self.modes.pending.is_none() {
            self.modes.pending = Some(Pending::BrakesReleased(
                now + self.modes.config.brake_release,
            ));
            self.set_robot_mode(mode::IDLE);
        }
    }

    /// Dashboard `power off` (and `shutdown`): the program stops, the brakes engage at once.
    pub fn power_off(&mut self) {
        self.stop_program();
        self.modes.pending = None;
        self.hold_still();
        self.set_robot_mode(mode::POWER_OFF);
    }

    fn hold_still(&mut self) {
        self.motion = Motion::Idle;
        self.s.qd = [0.0; 6];
        self.s.qdd = [0.0; 6];
    }

    /// Brakes on or no power: the joints cannot move.
    pub fn brakes_engaged(&self) -> bool {
        self.s.robot_mode != mode::RUNNING
    }

    /// Whether a program may start, or the reason it may not (the controller's wording is not
    /// documented; ours names the state and the fix).
    pub fn program_gate(&self, from_remote: bool) -> Result<(), String> {
        if from_remote && !self.modes.config.remote_control {
            return Err(
                "the robot is in local control: enable remote control on the pendant".into(),
            );
        }
        if self.s.robot_mode != mode::RUNNING {
            return Err(format!(
                "robot mode is {}: power on and release the brakes first",
                mode_name(self.s.robot_mode)
            ));
        }
        if self.s.safety_mode != super::modes::safety::NORMAL {
            return Err(format!(
                "safety mode is {}: clear it first",
                safety_name(self.s.safety_mode)
            ));
        }
        Ok(())
    }

    /// A protective stop (safety_mode 3): the program stops, the arm brakes to rest at the
    /// acceleration limit, a popup says why.
    pub fn protective_stop(&mut self, now: Instant, why: String) {
        if self.s.safety_mode == safety::PROTECTIVE_STOP {
            return;
        }
        self.counters.protective_stops += 1;
        self.log(format!("protective stop: {why}"));
        self.stop_program();
        self.s.safety_mode = safety::PROTECTIVE_STOP;
        self.modes.protective_since = Some(now);
        self.modes.popup = Some(why);
    }

    /// Dashboard `unlock protective stop`: allowed 5 s (the controller's rule) after the stop.
    pub fn unlock_protective_stop(&mut self, now: Instant) -> Result<(), &'static str> {
        if self.s.safety_mode != safety::PROTECTIVE_STOP {
            return Ok(());
        }
        let since = self.modes.protective_since.unwrap_or(now);
        if now.duration_since(since) < self.modes.config.unlock_after {
            return Err("Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking");
        }
        self.s.safety_mode = safety::NORMAL;
        self.modes.protective_since = None;
        self.modes.popup = None;
        Ok(())
    }

    /// safety_status_bits: b0 normal, b2 protective stop, b10 stopped due to safety.
    pub fn safety_status_bits(safety_mode: i32) -> u32 {
        match safety_mode {
            safety::NORMAL => 1,
            safety::PROTECTIVE_STOP => (1 << 2) | (1 << 10),
            _ => 1 << 10,
        }
    }
}
