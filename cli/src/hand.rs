//! Hand sources: where the painter's hand orientation (and position) comes from during a run.
//!
//! `SOURCE` on the command line is one of
//! - `csv:FILE`: a hand trace (`t,qx,qy,qz,qw[,x,y,z]`) replayed at its time stamps (the
//!   latest sample at or before the run time);
//! - `udp:HOST:PORT`: one JSON object per datagram, `{"t":…, "q":[qx,qy,qz,qw], "p":[x,y,z]}`
//!   (`p` optional), e.g. from the camera's hand tracker. Malformed datagrams (bad JSON,
//!   non-finite numbers, quaternions far from unit norm) are counted and dropped; when no valid
//!   datagram has arrived for longer than the timeout the data is *stale*: the last valid
//!   orientation is held (so the robot keeps its last goal) and the stale time is reported;
//! - `virtual`: the virtual operator of `copaint demo` (handled by the runner).

use anyhow::{bail, Context};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::net::UdpSocket;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A parsed `SOURCE` argument.
#[derive(Debug, Clone, PartialEq)]
pub enum HandSpec {
    /// `csv:FILE`.
    Csv(PathBuf),
    /// `udp:HOST:PORT` (the address to bind and listen on).
    Udp(String),
    /// `virtual`.
    Virtual,
}

impl std::str::FromStr for HandSpec {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> anyhow::Result<Self> {
        if let Some(path) = s.strip_prefix("csv:") {
            if path.is_empty() {
                bail!("hand source `csv:` needs a file, e.g. csv:hand.csv");
            }
            Ok(HandSpec::Csv(PathBuf::from(path)))
        } else if let Some(addr) = s.strip_prefix("udp:") {
            if !addr.contains(':') {
                bail!("hand source `udp:{addr}` needs HOST:PORT, e.g. udp:0.0.0.0:5005");
            }
            Ok(HandSpec::Udp(addr.to_string()))
        } else if s == "virtual" {
            Ok(HandSpec::Virtual)
        } else {
            bail!("unknown hand source `{s}`: expected csv:FILE, udp:HOST:PORT or virtual")
        }
    }
}

/// One reading of the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandReading {
    /// Orientation in the base frame.
    pub quat: UnitQuaternion<f64>,
    /// Position in the base frame, when the source has it.
    pub pos: Option<Vector3<f64>>,
}

/// Counters of a live source, reported after a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct HandStats {
    /// Valid readings received.
    pub received: u64,
    /// Datagrams dropped as malformed.
    pub malformed: u64,
    /// Times the data went stale (transitions fresh → stale).
    pub stale_events: u64,
    /// Control cycles run on stale data (the last goal held).
    pub stale_cycles: u64,
}

/// A hand trace replayed at its time stamps.
#[derive(Debug, Clone)]
pub struct CsvHand {
    t: Vec<f64>,
    quat: Vec<UnitQuaternion<f64>>,
    pos: Option<Vec<Vector3<f64>>>,
    cursor: usize,
}

impl CsvHand {
    /// Reads `t,qx,qy,qz,qw[,x,y,z]`; time must increase and quaternions be unit (±1e-6 is
    /// normalised, beyond that an error naming the line).
    pub fn read(path: &std::path::Path) -> anyhow::Result<Self> {
        let traj = crate::trajcsv::read_trajectory(path)?;
        let Some(q) = traj.quat else {
            bail!(
                "{}: a hand trace needs the columns qx,qy,qz,qw",
                path.display()
            );
        };
        let mut quat = Vec::with_capacity(q.len());
        for (k, [x, y, z, w]) in q.into_iter().enumerate() {
            let line = k + 2;
            let raw = Quaternion::new(w, x, y, z);
            let n = raw.norm();
            if (n - 1.0).abs() > 1e-6 {
                bail!(
                    "{}:{line}: quaternion ({x}, {y}, {z}, {w}) has norm {n}, not 1",
                    path.display()
                );
            }
            quat.push(UnitQuaternion::from_quaternion(raw));
        }
        for k in 1..traj.t.len() {
            if traj.t[k] <= traj.t[k - 1] {
                bail!(
                    "{}:{}: time {} does not increase (previous {})",
                    path.display(),
                    k + 2,
                    traj.t[k],
                    traj.t[k - 1]
                );
            }
        }
        let pos = traj.pos.map(|p| {
            p.into_iter()
                .map(|[x, y, z]| Vector3::new(x, y, z))
                .collect()
        });
        Ok(CsvHand {
            t: traj.t,
            quat,
            pos,
            cursor: 0,
        })
    }

    /// The latest sample at or before `t` seconds after the trace's first time stamp.
    pub fn at(&mut self, t: f64) -> HandReading {
        // A sample stamped at t counts as arrived at t despite rounding in k·dt.
        let t_abs = self.t[0] + t + 1e-9;
        if self.cursor > 0 && self.t[self.cursor] > t_abs {
            self.cursor = 0;
        }
        while self.cursor + 1 < self.t.len() && self.t[self.cursor + 1] <= t_abs {
            self.cursor += 1;
        }
        HandReading {
            quat: self.quat[self.cursor],
            pos: self.pos.as_ref().map(|p| p[self.cursor]),
        }
    }

    /// Index of the sample the last [`CsvHand::at`] returned.
    pub fn index(&self) -> usize {
        self.cursor
    }

    /// The first orientation of the trace (the hand's `q_0`).
    pub fn first(&self) -> UnitQuaternion<f64> {
        self.quat[0]
    }
}

/// Parses one datagram `{"t":…, "q":[qx,qy,qz,qw], "p":[x,y,z]}`.
pub fn parse_datagram(bytes: &[u8]) -> anyhow::Result<(f64, HandReading)> {
    #[derive(serde::Deserialize)]
    struct Wire {
        t: f64,
        q: [f64; 4],
        #[serde(default)]
        p: Option<[f64; 3]>,
    }
    let w: Wire = serde_json::from_slice(bytes).context("not a hand datagram")?;
    if !w.t.is_finite() || w.q.iter().any(|v| !v.is_finite()) {
        bail!("non-finite value in a hand datagram");
    }
    let [x, y, z, qw] = w.q;
    let raw = Quaternion::new(qw, x, y, z);
    if (raw.norm() - 1.0).abs() > 1e-3 {
        bail!("hand quaternion norm {} is not 1", raw.norm());
    }
    let pos = match w.p {
        Some(p) if p.iter().all(|v| v.is_finite()) => Some(Vector3::from(p)),
        Some(_) => bail!("non-finite position in a hand datagram"),
        None => None,
    };
    Ok((
        w.t,
        HandReading {
            quat: UnitQuaternion::from_quaternion(raw),
            pos,
        },
    ))
}

/// A live hand over UDP.
#[derive(Debug)]
pub struct UdpHand {
    socket: UdpSocket,
    last: Option<HandReading>,
    last_at: Option<Instant>,
    timeout: Duration,
    stale: bool,
    stats: HandStats,
    buf: Vec<u8>,
    /// Why the last malformed datagram was dropped.
    last_error: Option<String>,
}

impl UdpHand {
    /// Binds `addr` (non-blocking); data older than `timeout` is stale.
    pub fn bind(addr: &str, timeout: Duration) -> anyhow::Result<Self> {
        let socket = UdpSocket::bind(addr).with_context(|| format!("binding udp:{addr}"))?;
        socket.set_nonblocking(true)?;
        Ok(UdpHand {
            socket,
            last: None,
            last_at: None,
            timeout,
            stale: false,
            stats: HandStats::default(),
            buf: vec![0; 2048],
            last_error: None,
        })
    }

    /// The bound address (useful with port 0).
    #[cfg(test)]
    pub fn local_addr(&self) -> anyhow::Result<std::net::SocketAddr> {
        Ok(self.socket.local_addr()?)
    }

    /// Drains every datagram that has arrived; returns the latest valid reading and whether it
    /// is fresh. Never blocks.
    pub fn poll(&mut self, now: Instant) -> (Option<HandReading>, bool) {
        loop {
            match self.socket.recv(&mut self.buf) {
                Ok(n) => match self.buf.get(..n).map(parse_datagram) {
                    Some(Ok((_, reading))) => {
                        self.last = Some(reading);
                        self.last_at = Some(now);
                        self.stats.received += 1;
                    }
                    Some(Err(e)) => {
                        self.stats.malformed += 1;
                        self.last_error = Some(format!("{e:#}"));
                    }
                    None => self.stats.malformed += 1,
                },
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(_) => {
                    self.stats.malformed += 1;
                    break;
                }
            }
        }
        let fresh = self
            .last_at
            .is_some_and(|at| now.duration_since(at) <= self.timeout);
        if !fresh {
            if !self.stale && self.last.is_some() {
                self.stats.stale_events += 1;
            }
            self.stale = true;
            self.stats.stale_cycles += 1;
        } else {
            self.stale = false;
        }
        (self.last, fresh)
    }

    /// Waits up to `wait` for the first valid reading that arrives from now on (the hand's
    /// `q_0`): what queued up before (the socket buffer keeps the *oldest* datagrams once it
    /// is full, seconds old after a pause) is discarded. `tick` runs between polls (it keeps a
    /// robot's watchdog fed, or sleeps).
    pub fn wait_first(
        &mut self,
        wait: Duration,
        tick: &mut dyn FnMut() -> anyhow::Result<()>,
    ) -> anyhow::Result<HandReading> {
        let received = self.drain();
        let deadline = Instant::now() + wait;
        loop {
            if let (Some(r), true) = self.poll(Instant::now()) {
                if self.stats.received > received {
                    return Ok(r);
                }
            }
            if Instant::now() > deadline {
                bail!(
                    "no valid hand datagram within {:?} ({} malformed{})",
                    wait,
                    self.stats.malformed,
                    self.last_error
                        .as_deref()
                        .map(|e| format!(", the last: {e}"))
                        .unwrap_or_default()
                );
            }
            tick()?;
        }
    }

    /// Discards every queued datagram and the last reading; returns the valid readings
    /// counted so far.
    fn drain(&mut self) -> u64 {
        self.poll(Instant::now());
        self.last = None;
        self.last_at = None;
        self.stats.received
    }

    /// The counters so far.
    pub fn stats(&self) -> HandStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_reject() {
        assert_eq!(
            "csv:h.csv".parse::<HandSpec>().unwrap(),
            HandSpec::Csv("h.csv".into())
        );
        assert_eq!(
            "udp:127.0.0.1:5005".parse::<HandSpec>().unwrap(),
            HandSpec::Udp("127.0.0.1:5005".into())
        );
        assert_eq!("virtual".parse::<HandSpec>().unwrap(), HandSpec::Virtual);
        for bad in ["csv:", "udp:5005", "tcp:1", ""] {
            assert!(bad.parse::<HandSpec>().is_err(), "{bad}");
        }
    }

    #[test]
    fn datagrams_parse_and_bad_ones_are_rejected() {
        let (t, r) = parse_datagram(br#"{"t":1.5,"q":[0,0,0,1],"p":[1,2,3]}"#).unwrap();
        assert_eq!(t, 1.5);
        assert_eq!(r.pos, Some(Vector3::new(1.0, 2.0, 3.0)));
        assert!(parse_datagram(br#"{"t":1,"q":[0,0,0,2]}"#).is_err());
        assert!(parse_datagram(br#"{"t":1,"q":[0,0,1]}"#).is_err());
        assert!(parse_datagram(b"garbage").is_err());
        assert!(parse_datagram(br#"{"t":1,"q":[0,0,0,1],"p":[1,2]}"#).is_err());
    }

    #[test]
    fn udp_counts_malformed_holds_last_and_reports_stale() {
        let mut hand = UdpHand::bind("127.0.0.1:0", Duration::from_millis(50)).unwrap();
        let addr = hand.local_addr().unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let good = format!(r#"{{"t":0.0,"q":[{},{},{},{}]}}"#, q.i, q.j, q.k, q.w);
        tx.send_to(good.as_bytes(), addr).unwrap();
        tx.send_to(b"{not json", addr).unwrap();
        tx.send_to(br#"{"t":0,"q":[NaN,0,0,1]}"#, addr).unwrap();
        // Queued before the wait: discarded, so the first reading is the next one.
        std::thread::sleep(Duration::from_millis(20));
        let q1 = UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1);
        let next = format!(r#"{{"t":0.1,"q":[{},{},{},{}]}}"#, q1.i, q1.j, q1.k, q1.w);
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            tx.send_to(next.as_bytes(), addr).unwrap();
        });
        let mut ticks = 0;
        let first = hand
            .wait_first(Duration::from_secs(2), &mut || {
                ticks += 1;
                std::thread::sleep(Duration::from_millis(2));
                Ok(())
            })
            .unwrap();
        sender.join().unwrap();
        assert!(
            first.quat.angle_to(&q1) < 1e-12,
            "the queued reading was used"
        );
        assert!(ticks > 5, "{ticks} ticks while waiting");
        assert_eq!(hand.stats().malformed, 2);
        // The last malformed one (NaN is not JSON) is named.
        assert!(hand
            .last_error
            .as_deref()
            .unwrap()
            .contains("not a hand datagram"));
        // No more data: stale, last orientation held.
        let later = Instant::now() + Duration::from_millis(200);
        let (held, fresh) = hand.poll(later);
        assert!(!fresh);
        assert!(held.unwrap().quat.angle_to(&q1) < 1e-12);
        assert_eq!(hand.stats().stale_events, 1);
    }

    #[test]
    fn csv_replays_at_time_stamps_and_checks_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("hand.csv");
        std::fs::write(&p, "t,qx,qy,qz,qw\n10,0,0,0,1\n10.5,0,0,1,0\n").unwrap();
        let mut h = CsvHand::read(&p).unwrap();
        assert_eq!(h.at(0.2).quat, UnitQuaternion::identity());
        assert!(
            h.at(0.5).quat.angle_to(&UnitQuaternion::from_euler_angles(
                0.0,
                0.0,
                std::f64::consts::PI
            )) < 1e-12
        );
        assert!(h.at(3.0).quat.angle() > 3.0);
        std::fs::write(&p, "t,qx,qy,qz,qw\n0,0,0,0,1\n0,0,0,0,1\n").unwrap();
        let e = CsvHand::read(&p).unwrap_err().to_string();
        assert!(e.contains(":3:") && e.contains("does not increase"), "{e}");
        std::fs::write(&p, "t,qx,qy,qz,qw\n0,0,0,0,2\n").unwrap();
        let e = CsvHand::read(&p).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("norm"), "{e}");
    }
}
