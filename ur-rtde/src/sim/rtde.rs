//! The RTDE server side of one connection: setup replies, input ownership, streaming.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::robot::{Snapshot, Source, DT_S};
use super::{Shared, Subscriber};
use crate::protocol::{
    data_frame_into, input_field_type, output_field_type, FieldType, FrameBuffer, MessageLevel,
    Reply, Request, SetupType, TextMessage, Value, Version,
};
use crate::ProtocolError;

/// The output recipe as the server needs it: where each value comes from.
pub(crate) struct ServerOutputs {
    pub id: u8,
    pub period_ticks: u64,
    pub sources: Vec<Source>,
}

impl ServerOutputs {
    /// One data package frame, written in one pass into `out` (cleared first).
    pub fn encode(
        &self,
        snap: &Snapshot,
        version: Version,
        out: &mut Vec<u8>,
    ) -> Result<(), ProtocolError> {
        out.clear();
        let id = (version == Version::V2).then_some(self.id);
        data_frame_into(id, out, |out| {
            for s in &self.sources {
                s.value(snap).encode(out);
            }
            Ok::<(), ProtocolError>(())
        })
    }
}

struct InputSetup {
    id: u8,
    names: Vec<String>,
    types: Vec<FieldType>,
}

struct Conn {
    id: u64,
    shared: Arc<Shared>,
    writer: Arc<Mutex<TcpStream>>,
    version: Version,
    outputs: Arc<Mutex<Option<ServerOutputs>>>,
    next_output_id: u8,
    inputs: Vec<InputSetup>,
    next_input_id: u8,
    streaming: Option<(Arc<Subscriber>, std::thread::JoinHandle<()>)>,
    /// Between an accepted `S` and the next `P`: inputs are applied only then.
    started: bool,
}

pub(crate) fn serve(stream: TcpStream, shared: Arc<Shared>) {
    let Ok(wstream) = stream.try_clone() else {
        return;
    };
    let _ = stream.set_read_timeout(Some(Duration::from_millis(50)));
    // A client that stops reading is dropped instead of stalling the stream.
    let _ = wstream.set_write_timeout(Some(Duration::from_secs(1)));
    shared.clients.fetch_add(1, Ordering::Relaxed);
    let mut conn = Conn {
        id: shared.next_conn.fetch_add(1, Ordering::Relaxed),
        shared: shared.clone(),
        writer: Arc::new(Mutex::new(wstream)),
        version: Version::V1,
        outputs: Arc::new(Mutex::new(None)),
        next_output_id: 1,
        inputs: Vec::new(),
        next_input_id: 1,
        streaming: None,
        started: false,
    };
    conn.run(stream);
    conn.stop_streaming();
    let mut r = shared.robot();
    r.owners.retain(|_, owner| *owner != conn.id);
    drop(r);
    shared.clients.fetch_sub(1, Ordering::Relaxed);
}

impl Conn {
    fn run(&mut self, mut stream: TcpStream) {
        let mut fb = FrameBuffer::default();
        let mut buf = vec![0u8; 65536];
        while !self.shared.stopped() {
            let n = match stream.read(&mut buf) {
                Ok(0) => return,
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    if self.writer_dead() {
                        return;
                    }
                    continue;
                }
                Err(_) => return,
            };
            fb.push(buf.get(..n).unwrap_or_default());
            loop {
                // The frame's type is kept so that a malformed setup still gets its reply.
                let mut setup_type = None;
                let next = match fb.next_frame() {
                    Ok(None) => Ok(None),
                    Ok(Some((t, p))) => {
                        setup_type = Some(t);
                        Request::decode_frame(t, p, self.version).map(Some)
                    }
                    Err(e) => Err(e),
                };
                match next {
                    Ok(None) => break,
                    Ok(Some(req)) => {
                        if !self.handle(req) {
                            return;
                        }
                    }
                    Err(e) => {
                        // A setup the controller cannot take still gets a failure reply (a
                        // client waits for it; UR's client fails on a text message instead).
                        if !self.refuse_setup(setup_type) {
                            return;
                        }
                        self.shared.robot().counters.protocol_errors += 1;
                        let fatal = matches!(e, ProtocolError::FrameTooShort { .. });
                        let msg = format!(
                            "{}{e}",
                            if fatal {
                                "closing connection: "
                            } else {
                                "package ignored: "
                            }
                        );
                        self.shared.robot().log(format!("RTDE: {msg}"));
                        if !self.text(MessageLevel::Error, &msg) || fatal {
                            return;
                        }
                    }
                }
            }
        }
    }

    /// The failure reply to a setup request that could not be decoded (names too long, not
    /// ASCII): recipe id 0 and one NOT_FOUND. `true` unless the write failed.
    fn refuse_setup(&self, ptype: Option<u8>) -> bool {
        let types = vec![SetupType::NotFound];
        match ptype {
            Some(crate::protocol::ptype::SETUP_OUTPUTS) => self.send(&Reply::SetupOutputs {
                recipe_id: (self.version == Version::V2).then_some(0),
                types,
            }),
            Some(crate::protocol::ptype::SETUP_INPUTS) => self.send(&Reply::SetupInputs {
                recipe_id: 0,
                types,
            }),
            _ => true,
        }
    }

    fn writer_dead(&self) -> bool {
        self.streaming
            .as_ref()
            .is_some_and(|(s, _)| !s.alive.load(Ordering::Relaxed))
    }

    fn send(&self, reply: &Reply) -> bool {
        let Ok(bytes) = reply.to_bytes(self.version) else {
            return false;
        };
        let mut w = self.writer.lock().unwrap_or_else(|p| p.into_inner());
        w.write_all(&bytes).is_ok()
    }

    fn text(&self, level: MessageLevel, msg: &str) -> bool {
        if level != MessageLevel::Error {
            // Errors are logged by the caller with their context.
            self.shared
                .robot()
                .log(format!("RTDE {level:?} sent: {msg}"));
        }
        let mut message = msg.to_owned();
        message.truncate(250);
        self.send(&Reply::TextMessage(TextMessage {
            level,
            message,
            source: "RTDE".into(),
        }))
    }

    /// Handles one request; `false` closes the connection.
    fn handle(&mut self, req: Request) -> bool {
        match req {
            Request::RequestProtocolVersion(v) => {
                let ok = Version::from_number(v);
                let sent = self.send(&Reply::ProtocolVersion {
                    accepted: ok.is_some(),
                });
                if let Some(v) = ok {
                    self.version = v;
                }
                sent
            }
            Request::GetUrcontrolVersion => {
                self.send(&Reply::UrcontrolVersion(self.shared.version))
            }
            Request::TextMessage(m) => {
                self.shared
                    .robot()
                    .log(format!("client message [{}]: {}", m.source, m.message));
                true
            }
            Request::SetupOutputs {
                frequency_hz,
                names,
            } => self.setup_outputs(frequency_hz, &names),
            Request::SetupInputs { names } => self.setup_inputs(&names),
            Request::Start => {
                let has_outputs = self.outputs.lock().map(|o| o.is_some()).unwrap_or(false);
                let accepted = has_outputs || !self.inputs.is_empty();
                if !self.send(&Reply::Start { accepted }) {
                    return false;
                }
                self.started |= accepted;
                if accepted && has_outputs && self.streaming.is_none() {
                    self.start_streaming();
                }
                true
            }
            Request::Pause => {
                self.started = false;
                self.stop_streaming();
                self.send(&Reply::Pause { accepted: true })
            }
            Request::DataPackage { recipe_id, payload } => self.inputs_package(recipe_id, &payload),
        }
    }

    fn setup_outputs(&mut self, frequency_hz: Option<f64>, names: &[String]) -> bool {
        let types: Vec<SetupType> = names
            .iter()
            .map(|n| output_field_type(n).map_or(SetupType::NotFound, SetupType::Type))
            .collect();
        let mut valid = !names.is_empty() && types.iter().all(|t| matches!(t, SetupType::Type(_)));
        let mut warn = None;
        let f = match frequency_hz {
            None => 500.0,
            Some(f) if f.is_finite() && f > 0.0 && f <= 500.0 => f,
            Some(f) => {
                // Refused, not clamped: recipe id 0, the text says why.
                warn = Some(format!(
                    "output frequency {f} Hz outside (0, 500]: setup refused"
                ));
                valid = false;
                500.0
            }
        };
        // The data package must fit a frame (u16 length).
        let payload: usize = types
            .iter()
            .map(|t| match t {
                SetupType::Type(t) => t.size(),
                _ => 0,
            })
            .sum();
        if payload + 4 > usize::from(u16::MAX) {
            warn = Some(format!(
                "a {payload}-byte data package does not fit a frame: setup refused"
            ));
            valid = false;
        }
        let id = if valid { self.next_output_id } else { 0 };
        if valid {
            self.next_output_id = self.next_output_id.checked_add(1).unwrap_or(1);
            let sources = names
                .iter()
                .zip(&types)
                .map(|(n, t)| match t {
                    SetupType::Type(t) => Source::resolve(n, *t),
                    _ => Source::Const(Value::Int32(0)),
                })
                .collect();
            let period_ticks = ((1.0 / (f * DT_S)).round() as u64).max(1);
            if let Ok(mut o) = self.outputs.lock() {
                *o = Some(ServerOutputs {
                    id,
                    period_ticks,
                    sources,
                });
            }
        }
        let reply = Reply::SetupOutputs {
            recipe_id: (self.version == Version::V2).then_some(id),
            types,
        };
        if !self.send(&reply) {
            return false;
        }
        match warn {
            Some(w) => self.text(MessageLevel::Warning, &w),
            None => true,
        }
    }

    fn setup_inputs(&mut self, names: &[String]) -> bool {
        let mut types = Vec::with_capacity(names.len());
        let mut claimed = Vec::new();
        {
            let mut r = self.shared.robot();
            for n in names {
                let t = match input_field_type(n) {
                    None => SetupType::NotFound,
                    Some(t) => match r.owners.get(n) {
                        Some(owner) if *owner != self.id => SetupType::InUse,
                        Some(_) => SetupType::Type(t),
                        None => {
                            r.owners.insert(n.clone(), self.id);
                            claimed.push(n.clone());
                            SetupType::Type(t)
                        }
                    },
                };
                types.push(t);
            }
            let valid = !names.is_empty() && types.iter().all(|t| matches!(t, SetupType::Type(_)));
            if !valid {
                for n in &claimed {
                    r.owners.remove(n);
                }
            }
        }
        let valid = !names.is_empty() && types.iter().all(|t| matches!(t, SetupType::Type(_)));
        let id = if valid && self.next_input_id != 0 {
            let id = self.next_input_id;
            self.next_input_id = self.next_input_id.wrapping_add(1);
            self.inputs.push(InputSetup {
                id,
                names: names.to_vec(),
                types: types
                    .iter()
                    .filter_map(|t| match t {
                        SetupType::Type(t) => Some(*t),
                        _ => None,
                    })
                    .collect(),
            });
            id
        } else {
            0
        };
        if id == 0 {
            self.shared
                .robot()
                .log(format!("RTDE: input setup refused: {names:?} -> {types:?}"));
        }
        self.send(&Reply::SetupInputs {
            recipe_id: id,
            types,
        })
    }

    fn inputs_package(&mut self, recipe_id: u8, payload: &[u8]) -> bool {
        if !self.started {
            self.shared.robot().counters.protocol_errors += 1;
            return self.text(
                MessageLevel::Warning,
                "data package received while not started (send S first): ignored",
            );
        }
        let Some(setup) = self.inputs.iter().find(|s| s.id == recipe_id) else {
            self.shared.robot().counters.protocol_errors += 1;
            return self.text(
                MessageLevel::Warning,
                &format!("data package for unknown input recipe id {recipe_id} ignored"),
            );
        };
        let need: usize = setup.types.iter().map(|t| t.size()).sum();
        if payload.len() > need {
            // ur_rtde 1.6.5 sends getForwardKinematics(q, tcp) — 12 doubles — on a recipe of
            // 6: the recipe's fields are read from the front, the rest is logged, not sent
            // back (an M in the stream makes ur_rtde skip its reply).
            let mut r = self.shared.robot();
            r.counters.protocol_errors += 1;
            r.log(format!(
                "RTDE: data package for input recipe {recipe_id}: {} bytes, recipe needs {need}; the rest ignored",
                payload.len()
            ));
        } else if payload.len() != need {
            self.shared.robot().counters.protocol_errors += 1;
            return self.text(
                MessageLevel::Warning,
                &format!(
                    "data package for input recipe {recipe_id}: {} bytes, recipe needs {need}; ignored",
                    payload.len()
                ),
            );
        }
        {
            let mut r = self.shared.robot();
            r.inputs_since_tick = r.inputs_since_tick.saturating_add(1);
            let mut off = 0;
            for (n, t) in setup.names.iter().zip(&setup.types) {
                if let Some(v) = payload.get(off..).and_then(|b| Value::decode(*t, b)) {
                    r.write_input(n, v);
                }
                off += t.size();
            }
        }
        self.shared.request_step();
        true
    }

    fn start_streaming(&mut self) {
        let sub = self.shared.subscribe();
        let (s2, w, o, v, shared) = (
            sub.clone(),
            self.writer.clone(),
            self.outputs.clone(),
            self.version,
            self.shared.clone(),
        );
        if let Ok(h) = std::thread::Builder::new()
            .name("sim-rtde-out".into())
            .spawn(move || stream_out(s2, w, o, v, shared))
        {
            self.streaming = Some((sub, h));
        }
    }

    fn stop_streaming(&mut self) {
        if let Some((sub, h)) = self.streaming.take() {
            sub.alive.store(false, Ordering::Relaxed);
            sub.cv.notify_all();
            let _ = h.join();
        }
    }
}

fn stream_out(
    sub: Arc<Subscriber>,
    writer: Arc<Mutex<TcpStream>>,
    outputs: Arc<Mutex<Option<ServerOutputs>>>,
    version: Version,
    shared: Arc<Shared>,
) {
    let mut next_due = 0u64;
    let mut buf = Vec::with_capacity(2048);
    while sub.alive.load(Ordering::Relaxed) && !shared.stopped() {
        let snap = {
            let mut slot = sub.slot.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if let Some(s) = slot.take() {
                    break Some(s);
                }
                if !sub.alive.load(Ordering::Relaxed) || shared.stopped() {
                    break None;
                }
                slot = sub
                    .cv
                    .wait_timeout(slot, Duration::from_millis(50))
                    .map(|(g, _)| g)
                    .unwrap_or_else(|p| p.into_inner().0);
            }
        };
        let Some(snap) = snap else { break };
        {
            let o = outputs.lock().unwrap_or_else(|p| p.into_inner());
            let Some(o) = o.as_ref() else { continue };
            let period = if shared.lockstep { 1 } else { o.period_ticks };
            if snap.tick < next_due {
                continue;
            }
            // A client may ask for any frequency in (0, 500] Hz: a tiny one saturates the
            // period, and the sum must not overflow (it would panic this thread).
            next_due = snap.tick.saturating_add(period);
            // A recipe over the 16-bit size cannot be streamed (its name list is bounded,
            // so this does not happen); nothing malformed is ever sent.
            if o.encode(&snap, version, &mut buf).is_err() {
                continue;
            }
        }
        let mut w = writer.lock().unwrap_or_else(|p| p.into_inner());
        if w.write_all(&buf).is_err() {
            let _ = w.shutdown(std::net::Shutdown::Both);
            break;
        }
    }
    sub.alive.store(false, Ordering::Relaxed);
}
