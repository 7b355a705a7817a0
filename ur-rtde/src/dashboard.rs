//! Dashboard server client (port 29999): a line protocol with one reply line per command.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// The longest reply line a [`DashboardClient`] accepts (PolyScope's are under 200 bytes).
pub const MAX_REPLY_LINE: usize = 4096;

/// `robotmode` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RobotMode {
    /// NO_CONTROLLER.
    NoController,
    /// DISCONNECTED.
    Disconnected,
    /// CONFIRM_SAFETY.
    ConfirmSafety,
    /// BOOTING.
    Booting,
    /// POWER_OFF.
    PowerOff,
    /// POWER_ON.
    PowerOn,
    /// IDLE.
    Idle,
    /// BACKDRIVE.
    Backdrive,
    /// RUNNING.
    Running,
    /// UPDATING_FIRMWARE.
    UpdatingFirmware,
}

impl RobotMode {
    fn parse(s: &str) -> Option<RobotMode> {
        Some(match s {
            "NO_CONTROLLER" => RobotMode::NoController,
            "DISCONNECTED" => RobotMode::Disconnected,
            "CONFIRM_SAFETY" => RobotMode::ConfirmSafety,
            "BOOTING" => RobotMode::Booting,
            "POWER_OFF" => RobotMode::PowerOff,
            "POWER_ON" => RobotMode::PowerOn,
            "IDLE" => RobotMode::Idle,
            "BACKDRIVE" => RobotMode::Backdrive,
            "RUNNING" => RobotMode::Running,
            "UPDATING_FIRMWARE" => RobotMode::UpdatingFirmware,
            _ => return None,
        })
    }
}

/// `safetystatus` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SafetyStatus {
    /// NORMAL.
    Normal,
    /// REDUCED.
    Reduced,
    /// PROTECTIVE_STOP.
    ProtectiveStop,
    /// RECOVERY.
    Recovery,
    /// SAFEGUARD_STOP.
    SafeguardStop,
    /// SYSTEM_EMERGENCY_STOP.
    SystemEmergencyStop,
    /// ROBOT_EMERGENCY_STOP.
    RobotEmergencyStop,
    /// VIOLATION.
    Violation,
    /// FAULT.
    Fault,
    /// AUTOMATIC_MODE_SAFEGUARD_STOP.
    AutomaticModeSafeguardStop,
    /// SYSTEM_THREE_POSITION_ENABLING_STOP.
    SystemThreePositionEnablingStop,
}

impl SafetyStatus {
    fn parse(s: &str) -> Option<SafetyStatus> {
        Some(match s {
            "NORMAL" => SafetyStatus::Normal,
            "REDUCED" => SafetyStatus::Reduced,
            "PROTECTIVE_STOP" => SafetyStatus::ProtectiveStop,
            "RECOVERY" => SafetyStatus::Recovery,
            "SAFEGUARD_STOP" => SafetyStatus::SafeguardStop,
            "SYSTEM_EMERGENCY_STOP" => SafetyStatus::SystemEmergencyStop,
            "ROBOT_EMERGENCY_STOP" => SafetyStatus::RobotEmergencyStop,
            "VIOLATION" => SafetyStatus::Violation,
            "FAULT" => SafetyStatus::Fault,
            "AUTOMATIC_MODE_SAFEGUARD_STOP" => SafetyStatus::AutomaticModeSafeguardStop,
            "SYSTEM_THREE_POSITION_ENABLING_STOP" => SafetyStatus::SystemThreePositionEnablingStop,
            _ => return None,
        })
    }
}

/// `programState` program states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgramRunState {
    /// STOPPED.
    Stopped,
    /// PLAYING.
    Playing,
    /// PAUSED.
    Paused,
}

/// Reply of `programState`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProgramState {
    /// State.
    pub state: ProgramRunState,
    /// Loaded program name.
    pub program: String,
}

/// Reply of `PolyscopeVersion`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolyscopeVersion {
    /// Major, minor, bugfix, build.
    pub numbers: [u32; 4],
    /// The whole line.
    pub text: String,
}

/// A dashboard connection.
///
/// # Examples
/// ```
/// # #[cfg(feature = "sim")] {
/// use std::time::Duration;
/// use ur_rtde::dashboard::{DashboardClient, RobotMode, ProgramRunState};
/// use ur_rtde::sim::{SimConfig, Simulator};
/// let sim = Simulator::start(SimConfig::ephemeral())?;
/// let mut d = DashboardClient::connect("127.0.0.1", sim.dashboard_addr().port(), Duration::from_secs(1))?;
/// assert_eq!(d.robot_mode()?, RobotMode::Running);
/// assert_eq!(d.polyscope_version()?.numbers[0], 5);
/// d.load("paint.urp")?;
/// d.play()?;
/// assert_eq!(d.program_state()?.state, ProgramRunState::Playing);
/// d.stop()?;
/// assert!(d.is_in_remote_control()?);
/// # }
/// # Ok::<(), ur_rtde::Error>(())
/// ```
#[derive(Debug)]
pub struct DashboardClient {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
    timeout: Duration,
    context: String,
}

impl DashboardClient {
    /// Connects and reads the banner line.
    pub fn connect(host: &str, port: u16, timeout: Duration) -> Result<DashboardClient> {
        let context = format!("dashboard {host}:{port}");
        let addr = (host, port)
            .to_socket_addrs()
            .map_err(|e| Error::io(context.clone(), e, timeout))?
            .next()
            .ok_or_else(|| {
                Error::io(
                    context.clone(),
                    std::io::Error::other("no address"),
                    timeout,
                )
            })?;
        let stream = TcpStream::connect_timeout(&addr, timeout)
            .map_err(|e| Error::io(format!("connect {context}"), e, timeout))?;
        stream
            .set_read_timeout(Some(timeout))
            .map_err(|e| Error::io(context.clone(), e, timeout))?;
        stream
            .set_write_timeout(Some(timeout))
            .map_err(|e| Error::io(context.clone(), e, timeout))?;
        let writer = stream
            .try_clone()
            .map_err(|e| Error::io(context.clone(), e, timeout))?;
        let mut d = DashboardClient {
            reader: BufReader::new(stream),
            writer,
            timeout,
            context,
        };
        let banner = d.read_line("banner")?;
        if !banner.starts_with("Connected: Universal Robots Dashboard Server") {
            return Err(Error::Dashboard {
                command: "<connect>".into(),
                reply: banner,
            });
        }
        Ok(d)
    }

    /// One reply line, bounded in length ([`MAX_REPLY_LINE`] bytes) and in time (the whole
    /// line within the timeout, however slowly the bytes trickle in).
    fn read_line(&mut self, what: &str) -> Result<String> {
        let deadline = Instant::now() + self.timeout;
        let ctx = || format!("{}: reply to {what}", self.context);
        let mut line: Vec<u8> = Vec::new();
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Err(Error::Timeout {
                    waiting_for: ctx(),
                    timeout_s: self.timeout.as_secs_f64(),
                });
            }
            self.reader
                .get_ref()
                .set_read_timeout(Some((deadline - now).max(Duration::from_millis(1))))
                .map_err(|e| Error::io(ctx(), e, self.timeout))?;
            let buf = match self.reader.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(Error::io(ctx(), e, self.timeout)),
            };
            if buf.is_empty() {
                return Err(Error::Closed {
                    context: format!("{}: waiting for the reply to {what}", self.context),
                });
            }
            let (chunk, done) = match buf.iter().position(|&b| b == b'\n') {
                Some(i) => (&buf[..=i], true),
                None => (buf, false),
            };
            if line.len() + chunk.len() > MAX_REPLY_LINE {
                return Err(Error::Dashboard {
                    command: what.to_owned(),
                    reply: format!("a reply line longer than {MAX_REPLY_LINE} bytes"),
                });
            }
            line.extend_from_slice(chunk);
            let used = chunk.len();
            self.reader.consume(used);
            if done {
                let text = String::from_utf8_lossy(&line);
                return Ok(text.trim_end_matches(['\r', '\n']).to_owned());
            }
        }
    }

    /// Sends one command line and returns the reply line.
    pub fn command(&mut self, command: &str) -> Result<String> {
        if command.contains('\n') {
            return Err(Error::Dashboard {
                command: command.to_owned(),
                reply: "<not sent: command contains a newline>".into(),
            });
        }
        self.writer
            .write_all(format!("{command}\n").as_bytes())
            .map_err(|e| {
                Error::io(
                    format!("{}: send {command:?}", self.context),
                    e,
                    self.timeout,
                )
            })?;
        self.read_line(command)
    }

    fn expect(&mut self, command: &str, prefix: &str) -> Result<String> {
        let reply = self.command(command)?;
        if reply.starts_with(prefix) {
            Ok(reply)
        } else {
            Err(Error::Dashboard {
                command: command.to_owned(),
                reply,
            })
        }
    }

    /// `power on`.
    pub fn power_on(&mut self) -> Result<()> {
        self.expect("power on", "Powering on").map(drop)
    }

    /// `power off`.
    pub fn power_off(&mut self) -> Result<()> {
        self.expect("power off", "Powering off").map(drop)
    }

    /// `brake release`.
    pub fn brake_release(&mut self) -> Result<()> {
        self.expect("brake release", "Brake releasing").map(drop)
    }

    /// `play`.
    pub fn play(&mut self) -> Result<()> {
        self.expect("play", "Starting program").map(drop)
    }

    /// `stop`.
    pub fn stop(&mut self) -> Result<()> {
        self.expect("stop", "Stopped").map(drop)
    }

    /// `pause`.
    pub fn pause(&mut self) -> Result<()> {
        self.expect("pause", "Pausing program").map(drop)
    }

    /// `load <program>`.
    pub fn load(&mut self, program: &str) -> Result<()> {
        self.expect(&format!("load {program}"), "Loading program:")
            .map(drop)
    }

    /// `unlock protective stop`.
    pub fn unlock_protective_stop(&mut self) -> Result<()> {
        self.expect("unlock protective stop", "Protective stop releasing")
            .map(drop)
    }

    /// `robotmode`.
    pub fn robot_mode(&mut self) -> Result<RobotMode> {
        let r = self.expect("robotmode", "Robotmode: ")?;
        RobotMode::parse(r.trim_start_matches("Robotmode: ").trim()).ok_or(Error::Dashboard {
            command: "robotmode".into(),
            reply: r,
        })
    }

    /// `safetystatus`.
    pub fn safety_status(&mut self) -> Result<SafetyStatus> {
        let r = self.expect("safetystatus", "Safetystatus: ")?;
        SafetyStatus::parse(r.trim_start_matches("Safetystatus: ").trim()).ok_or(Error::Dashboard {
            command: "safetystatus".into(),
            reply: r,
        })
    }

    /// `programState`.
    pub fn program_state(&mut self) -> Result<ProgramState> {
        let r = self.command("programState")?;
        let (state, program) = r.split_once(' ').unwrap_or((r.as_str(), ""));
        let state = match state {
            "STOPPED" => ProgramRunState::Stopped,
            "PLAYING" => ProgramRunState::Playing,
            "PAUSED" => ProgramRunState::Paused,
            _ => {
                return Err(Error::Dashboard {
                    command: "programState".into(),
                    reply: r.clone(),
                })
            }
        };
        Ok(ProgramState {
            state,
            program: program.to_owned(),
        })
    }

    /// `running`.
    pub fn running(&mut self) -> Result<bool> {
        let r = self.expect("running", "Program running: ")?;
        parse_bool("running", &r, r.trim_start_matches("Program running: "))
    }

    /// `PolyscopeVersion`.
    pub fn polyscope_version(&mut self) -> Result<PolyscopeVersion> {
        let r = self.expect("PolyscopeVersion", "URSoftware ")?;
        let nums: Vec<u32> = r
            .trim_start_matches("URSoftware ")
            .split_whitespace()
            .next()
            .unwrap_or_default()
            .split(['.', '-'])
            .filter_map(|x| x.parse().ok())
            .collect();
        if nums.len() < 3 {
            return Err(Error::Dashboard {
                command: "PolyscopeVersion".into(),
                reply: r,
            });
        }
        let mut numbers = [0u32; 4];
        for (n, v) in numbers.iter_mut().zip(&nums) {
            *n = *v;
        }
        Ok(PolyscopeVersion { numbers, text: r })
    }

    /// `is in remote control`.
    pub fn is_in_remote_control(&mut self) -> Result<bool> {
        let r = self.command("is in remote control")?;
        parse_bool("is in remote control", &r, &r)
    }

    /// `quit`: the server closes the connection.
    pub fn quit(mut self) -> Result<()> {
        self.expect("quit", "Disconnected").map(drop)
    }
}

fn parse_bool(command: &str, reply: &str, word: &str) -> Result<bool> {
    match word.trim() {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(Error::Dashboard {
            command: command.to_owned(),
            reply: reply.to_owned(),
        }),
    }
}
