//! `copaint session`: the study runner for a real participant, against a robot (`--robot HOST`)
//! or the simulator (`--sim`), with the hand from `udp:` or `csv:`.
//!
//! The paper's protocol: first the *static test* (the robot holds the piece still at the start
//! pose for `--static-seconds`), then the PBO runs — before each it prints θ; after it, it asks
//! the operator on the terminal whether the run was better, as good or worse than the best so
//! far, and whether it was feasible — and last the *optimised test* (θ* once more). The hand
//! readings of every executed run are written as a trace (`t,x,y,z,qx,qy,qz,qw`; positions
//! when the source has them): `DIR/static.csv`, `DIR/runs/run-NN.csv`, `DIR/optimized.csv`,
//! the layout `copaint metrics` and `copaint metrics study` read (use `--dir STUDY/ID`); at the
//! end the session prints the ergonomics metrics of the static vs the optimised test.
//!
//! The whole state (GLISp's, the runs so far) is written atomically to `DIR/session.json` after
//! the static test, every answer and the optimised test, so `copaint session` on the same
//! folder resumes where it stopped, whatever stopped it (end of input, Ctrl-C, `kill -9`, a
//! power cut): at worst the runs since the last saved step are repeated (two in the first
//! iteration, which runs θ_1 and θ_2).
//!
//! Between runs — while the operator answers, while θ is checked, while it waits for the
//! hand — the session keeps the robot's control program alive (one idle command per
//! controller cycle), so the controller's 10 Hz watchdog does not stop it.

use crate::hand::{CsvHand, HandSpec, UdpHand};
use crate::runner::{self, HandInput, RunOptions};
use anyhow::{bail, Context};
use dmps::{CartesianDmp, Theta};
use glis::{Answer, Bounds, Glisp, Preference, Settings};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Duration;

/// The static test's default length (s): a run at the middle of the paper's τ̄ range.
const DEFAULT_STATIC_S: f64 = 1.0 / 0.06;

/// Format version of `session.json`.
pub const SESSION_FORMAT_VERSION: u32 = 1;

/// Arguments of `copaint session`.
#[derive(Debug, clap::Args)]
pub struct SessionArgs {
    /// Session folder (`session.json` is written there after every answer).
    #[arg(long)]
    pub dir: PathBuf,
    /// Participant identifier.
    #[arg(long)]
    pub participant: String,
    /// Participant's body height (m).
    #[arg(long)]
    pub height: f64,
    /// Robot controller address (RTDE 30004, script port 30003).
    #[arg(long, conflicts_with = "sim", required_unless_present = "sim")]
    pub robot: Option<String>,
    /// Use an in-process simulator instead of a robot.
    #[arg(long)]
    pub sim: bool,
    /// With --sim: advance the simulator in lockstep (faster than real time) instead of at 500 Hz.
    #[arg(long, requires = "sim")]
    pub lockstep: bool,
    /// Hand source: csv:FILE or udp:HOST:PORT.
    #[arg(long)]
    pub hand: HandSpec,
    /// DMP model (from `copaint dmp learn`); the embedded c-shaped demo when omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Tested parameter sets (N).
    #[arg(long, default_value_t = 15)]
    pub budget: usize,
    /// Initial samples (N̄).
    #[arg(long, default_value_t = 6)]
    pub initial: usize,
    /// GLISp seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Seconds without hand data after which it is stale (udp).
    #[arg(long, default_value_t = 0.2)]
    pub hand_timeout: f64,
    /// Length of the static test (s, 1–600); default 16.7 s, a run at the middle of the
    /// paper's τ̄ range (1/0.06).
    #[arg(long, value_name = "SECONDS")]
    pub static_seconds: Option<f64>,
    /// Height of the robot base frame's origin above the floor (m), for the metrics; saved
    /// with the session (default 0).
    #[arg(long, value_name = "METRES", allow_negative_numbers = true)]
    pub base_height: Option<f64>,
}

/// One run of the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionRun {
    /// θ = [τ̄, k_s, k_m].
    pub theta: Vec<f64>,
    /// Whether it was executed.
    pub executed: bool,
    /// Why it was not feasible.
    pub infeasible: Option<String>,
    /// Controller cycles missed.
    pub missed_cycles: u64,
    /// Hand datagrams dropped as malformed.
    pub hand_malformed: u64,
    /// Control cycles run on stale hand data.
    pub hand_stale_cycles: u64,
    /// The hand trace of the run, relative to the session folder.
    #[serde(default)]
    pub hand_trace: Option<String>,
}

/// `DIR/session.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionFile {
    /// [`SESSION_FORMAT_VERSION`].
    pub format_version: u32,
    /// Participant identifier.
    pub participant: String,
    /// Body height (m).
    pub height_m: f64,
    /// The optimiser's complete state.
    pub glis: serde_json::Value,
    /// Runs executed or checked, in order.
    pub runs: Vec<SessionRun>,
    /// Answers given so far, in order (`better`, `same`, `worse`).
    pub answers: Vec<Preference>,
    /// Height of the robot base frame's origin above the floor (m).
    #[serde(default)]
    pub base_height_m: f64,
    /// The static test, once done.
    #[serde(default)]
    pub static_test: Option<SessionRun>,
    /// The optimised test (θ* once more), once done.
    #[serde(default)]
    pub optimized_test: Option<SessionRun>,
}

fn load(path: &Path) -> anyhow::Result<Option<SessionFile>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let file: SessionFile = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}:{}: not a copaint session file ({e})",
            path.display(),
            e.line()
        )
    })?;
    if file.format_version != SESSION_FORMAT_VERSION {
        bail!(
            "{}: session format version {} (this copaint reads {})",
            path.display(),
            file.format_version,
            SESSION_FORMAT_VERSION
        );
    }
    Ok(Some(file))
}

fn save(path: &Path, file: &SessionFile) -> anyhow::Result<()> {
    let json = serde_json::to_vec_pretty(file)?;
    crate::fsutil::write_atomic(path, &json)
}

fn load_model(path: Option<&Path>) -> anyhow::Result<CartesianDmp> {
    match path {
        None => crate::study::demo_model(),
        Some(p) => runner::load_model(p),
    }
}

/// Reads one answer line from `input` (lines from a reader thread); `None` at the end of
/// input. `tick` runs while no line has arrived (it keeps the robot alive).
fn prompt(
    input: &Receiver<String>,
    out: &mut dyn Write,
    question: &str,
    choices: &[(&str, &str)],
    tick: &mut dyn FnMut() -> anyhow::Result<()>,
) -> anyhow::Result<Option<String>> {
    loop {
        write!(out, "{question} ")?;
        out.flush()?;
        let line = loop {
            match input.try_recv() {
                Ok(line) => break line,
                Err(TryRecvError::Empty) => tick()?,
                Err(TryRecvError::Disconnected) => return Ok(None),
            }
        };
        let l = line.trim().to_lowercase();
        for (key, value) in choices {
            if l == *key || l == *value || (!l.is_empty() && value.starts_with(&l)) {
                return Ok(Some((*value).to_string()));
            }
        }
        writeln!(
            out,
            "  please answer one of: {}",
            choices.iter().map(|c| c.1).collect::<Vec<_>>().join(", ")
        )?;
    }
}

fn connect(args: &SessionArgs, model: &CartesianDmp) -> anyhow::Result<runner::Robot> {
    if args.sim {
        runner::connect_sim(model, args.lockstep)
    } else {
        let host = args.robot.as_deref().context("--robot HOST or --sim")?;
        runner::connect_robot(host, 30004, 30003, model)
    }
}

/// Runs `copaint session` reading answers from standard input.
pub fn run(args: SessionArgs) -> anyhow::Result<()> {
    let mut out = std::io::stdout();
    run_with(
        &args,
        &lines(std::io::BufReader::new(std::io::stdin())),
        &mut out,
    )
}

/// The lines of `reader`, read on a thread of their own (so that the session can keep the
/// robot alive while it waits); the channel closes at the end of input or on a read error.
pub fn lines(reader: impl BufRead + Send + 'static) -> Receiver<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in reader.lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// The session loop with explicit input and output (tests drive it with scripted answers).
pub fn run_with(
    args: &SessionArgs,
    input: &Receiver<String>,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    if !(args.height.is_finite() && args.height > 0.3) {
        bail!(
            "--height {}: must be a body height in metres, above 0.3",
            args.height
        );
    }
    if matches!(args.hand, HandSpec::Virtual) {
        bail!("--hand virtual is the demo's operator; a session needs csv:FILE or udp:HOST:PORT");
    }
    let static_s = args.static_seconds.unwrap_or(DEFAULT_STATIC_S);
    if !(static_s.is_finite() && (1.0..=600.0).contains(&static_s)) {
        bail!("--static-seconds {static_s}: must be in [1, 600]");
    }
    std::fs::create_dir_all(&args.dir)
        .with_context(|| format!("creating {}", args.dir.display()))?;
    let path = args.dir.join("session.json");
    let model = load_model(args.model.as_deref())?;
    let (mut file, mut opt) = match load(&path)? {
        Some(f) => {
            if f.participant != args.participant {
                bail!(
                    "{} belongs to participant {:?}, not {:?}",
                    path.display(),
                    f.participant,
                    args.participant
                );
            }
            if f.height_m != args.height {
                bail!(
                    "{} was started with --height {}, not {}",
                    path.display(),
                    f.height_m,
                    args.height
                );
            }
            if let Some(b) = args.base_height.filter(|b| *b != f.base_height_m) {
                bail!(
                    "{} was started with --base-height {}, not {b}",
                    path.display(),
                    f.base_height_m
                );
            }
            let opt = Glisp::from_value(f.glis.clone())
                .with_context(|| format!("{}: the optimiser state", path.display()))?;
            writeln!(
                out,
                "resuming {} after {} answers",
                path.display(),
                f.answers.len()
            )?;
            (f, opt)
        }
        None => {
            let bounds = Bounds::new(
                crate::study::PAPER_LOWER.to_vec(),
                crate::study::PAPER_UPPER.to_vec(),
            )?;
            let opt = Glisp::new(
                bounds,
                Settings {
                    budget: args.budget,
                    initial: Some(args.initial),
                    seed: args.seed,
                    ..Settings::default()
                },
            )?;
            let f = SessionFile {
                format_version: SESSION_FORMAT_VERSION,
                participant: args.participant.clone(),
                height_m: args.height,
                glis: serde_json::to_value(opt.state())?,
                runs: Vec::new(),
                answers: Vec::new(),
                base_height_m: args.base_height.unwrap_or(0.0),
                static_test: None,
                optimized_test: None,
            };
            save(&path, &f)?;
            (f, opt)
        }
    };
    // A session file from before the static test existed, already under way: it goes on
    // without the static and optimised tests.
    let protocol = file.static_test.is_some() || file.runs.is_empty();
    if opt.is_done() && (file.optimized_test.is_some() || !protocol) {
        writeln!(out, "the session is complete")?;
        print_best(out, &opt)?;
        print_metrics(out, args, &file)?;
        return Ok(());
    }
    if !protocol {
        writeln!(
            out,
            "this session started without a static test: no static / optimised test, no metrics"
        )?;
    }
    let mut robot = connect(args, &model)?;
    let mut hand = match &args.hand {
        HandSpec::Csv(p) => LiveHand::Csv(CsvHand::read(p)?),
        HandSpec::Udp(a) => LiveHand::Udp(UdpHand::bind(
            a,
            Duration::from_secs_f64(args.hand_timeout),
        )?),
        HandSpec::Virtual => bail!("no hand source"),
    };
    let opts = RunOptions::default();
    let mut ctx = RunContext {
        dir: &args.dir,
        model: &model,
        robot: &mut robot,
        hand: &mut hand,
        opts: &opts,
        lockstep: args.lockstep,
    };
    if protocol && file.static_test.is_none() {
        writeln!(
            out,
            "static test: the robot holds the piece still for {static_s:.1} s (paint as usual)"
        )?;
        let run = ctx.execute(None, Some(static_s), "static.csv", out)?;
        file.static_test = Some(run);
        save(&path, &file)?;
    }
    while !opt.is_done() {
        let q = opt.ask()?;
        let first = opt.answers().is_empty();
        let mut thetas = Vec::new();
        if first {
            thetas.push(q.incumbent.clone());
        }
        thetas.push(q.candidate.clone());
        let mut candidate_feasible = true;
        for (i, th) in thetas.iter().enumerate() {
            let label = if first && i == 0 { 1 } else { q.iteration };
            writeln!(
                out,
                "run {label}/{}: θ = [τ̄ {:.4}, k_s {:.3}, k_m {:.3}] ({:.1} s)",
                args.budget,
                th[0],
                th[1],
                th[2],
                1.0 / th[0]
            )?;
            let trace = format!("runs/run-{:02}.csv", file.runs.len() + 1);
            let run = ctx.execute(Some(th), None, &trace, out)?;
            if i + 1 == thetas.len() {
                candidate_feasible = run.infeasible.is_none();
            } else if run.infeasible.is_some() {
                // θ_1, the first incumbent, was stopped: GLISp learns it is infeasible.
                opt.mark_incumbent_infeasible()?;
            }
            file.runs.push(run);
        }
        // θ* is still θ_1, which was stopped as infeasible.
        let incumbent_infeasible = !best_is_feasible(&opt);
        let answer = if !candidate_feasible {
            writeln!(out, "  told GLISp: infeasible (worse)")?;
            Answer::new(Preference::Worse).infeasible()
        } else if incumbent_infeasible {
            // As in the demo: a feasible run is better than an infeasible incumbent.
            writeln!(
                out,
                "  told GLISp: better (the best so far, θ_1, was infeasible)"
            )?;
            Answer::new(Preference::Better)
        } else {
            let mut tick = || ctx.keep_alive();
            let asked = match prompt(
                input,
                out,
                "Was this run better, as good as, or worse than the best so far? [b/s/w]",
                &[("b", "better"), ("s", "same"), ("w", "worse")],
                &mut tick,
            )? {
                Some(pref) => prompt(
                    input,
                    out,
                    "Was it feasible (could you paint)? [y/n]",
                    &[("y", "yes"), ("n", "no")],
                    &mut tick,
                )?
                .map(|feasible| (pref, feasible)),
                None => None,
            };
            let Some((pref, feasible)) = asked else {
                writeln!(
                    out,
                    "\nend of input: stopped after {} answers; run the same command to resume",
                    file.answers.len()
                )?;
                return Ok(());
            };
            let preference = match pref.as_str() {
                "better" => Preference::Better,
                "same" => Preference::Same,
                _ => Preference::Worse,
            };
            let a = Answer::new(preference);
            if feasible == "no" {
                a.infeasible()
            } else {
                a
            }
        };
        opt.tell(answer)?;
        file.answers.push(answer.preference);
        file.glis = serde_json::to_value(opt.state())?;
        save(&path, &file)?;
    }
    if !protocol {
        writeln!(out, "the session is complete")?;
        return print_best(out, &opt);
    }
    let best = opt
        .best()
        .context("the session ended without a θ* for the optimised test")?
        .to_vec();
    if !best_is_feasible(&opt) {
        // Nothing beat θ_1 and θ_1 was infeasible: there is no θ* to test.
        writeln!(
            out,
            "no optimised test: every run was infeasible, θ* = θ_1 was stopped too"
        )?;
        file.optimized_test = Some(SessionRun {
            theta: best,
            executed: false,
            infeasible: Some("θ* (θ_1) was infeasible: not run".into()),
            missed_cycles: 0,
            hand_malformed: 0,
            hand_stale_cycles: 0,
            hand_trace: None,
        });
        save(&path, &file)?;
        writeln!(out, "the session is complete")?;
        return Ok(());
    }
    writeln!(
        out,
        "optimised test: θ* = [τ̄ {:.4}, k_s {:.3}, k_m {:.3}] ({:.1} s)",
        best[0],
        best[1],
        best[2],
        1.0 / best[0]
    )?;
    let run = ctx.execute(Some(&best), None, "optimized.csv", out)?;
    file.optimized_test = Some(run);
    save(&path, &file)?;
    writeln!(out, "the session is complete")?;
    print_best(out, &opt)?;
    print_metrics(out, args, &file)?;
    Ok(())
}

/// Whether `θ*` is feasible (it is not while it is a `θ_1` marked infeasible).
fn best_is_feasible(opt: &Glisp) -> bool {
    opt.best_index()
        .and_then(|i| opt.samples().get(i))
        .is_some_and(|s| s.feasible)
}

/// The session's hand source.
enum LiveHand {
    Csv(CsvHand),
    Udp(UdpHand),
}

/// What every run of a session needs.
struct RunContext<'a> {
    dir: &'a Path,
    model: &'a CartesianDmp,
    robot: &'a mut runner::Robot,
    hand: &'a mut LiveHand,
    opts: &'a RunOptions,
    /// The simulator runs in lockstep: keeping it alive needs no 500 Hz loop.
    lockstep: bool,
}

impl RunContext<'_> {
    /// One controller cycle without a target (in lockstep, also a short sleep: the simulated
    /// clock need not race while a person thinks).
    fn keep_alive(&mut self) -> anyhow::Result<()> {
        runner::keep_alive(&mut self.robot.ctrl)?;
        if self.lockstep {
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    }

    /// Checks and executes one run (θ, or the static test's hold of the start pose for
    /// `hold_s`) and writes its hand trace to `DIR/trace`.
    fn execute(
        &mut self,
        theta: Option<&[f64]>,
        hold_s: Option<f64>,
        trace: &str,
        out: &mut dyn Write,
    ) -> anyhow::Result<SessionRun> {
        let (th, theta) = match theta {
            Some(th) => (th.to_vec(), Theta::from_slice(th)?),
            // The hold ignores θ; the record says τ̄ = 1/hold.
            None => (Vec::new(), Theta::from_slice(&crate::study::PAPER_LOWER)?),
        };
        let mut run = SessionRun {
            theta: th,
            executed: false,
            infeasible: None,
            missed_cycles: 0,
            hand_malformed: 0,
            hand_stale_cycles: 0,
            hand_trace: None,
        };
        if hold_s.is_none() {
            let (model, start, opts) = (self.model, self.robot.start_q, self.opts);
            let check = runner::while_fed(&mut self.robot.ctrl, || {
                runner::preflight(model, theta, &start, opts)
            })?;
            if let Some(v) = check? {
                writeln!(out, "  infeasible on the UR5e, not executed: {v}")?;
                run.infeasible = Some(v);
                return Ok(run);
            }
        }
        runner::move_to(&mut self.robot.ctrl, &self.robot.start_q, 0.5, self.opts)?;
        let (hand, q0) = match self.hand {
            LiveHand::Csv(h) => {
                let q0 = h.first();
                (HandInput::Csv(h), q0)
            }
            LiveHand::Udp(h) => {
                writeln!(out, "  waiting for the hand (align it with the piece)…")?;
                let ctrl = &mut self.robot.ctrl;
                let q0 = h
                    .wait_first(Duration::from_secs(30), &mut || runner::keep_alive(ctrl))?
                    .quat;
                (HandInput::Udp(h), q0)
            }
        };
        let opts = RunOptions {
            hold_s,
            ..*self.opts
        };
        let rec = runner::execute(self.model, theta, &mut self.robot.ctrl, hand, &q0, &opts)?;
        if run.theta.is_empty() {
            run.theta = rec.theta.to_vec();
        }
        run.executed = true;
        run.missed_cycles = rec.missed_cycles;
        if let Some(h) = rec.hand {
            run.hand_malformed = h.malformed;
            run.hand_stale_cycles = h.stale_cycles;
            if h.malformed > 0 || h.stale_cycles > 0 {
                writeln!(
                    out,
                    "  hand: {} malformed datagrams, {} cycles on stale data (last goal held)",
                    h.malformed, h.stale_cycles
                )?;
            }
        }
        if rec.missed_cycles > 0 {
            writeln!(out, "  control loop: {} missed cycles", rec.missed_cycles)?;
        }
        if let Some(why) = &rec.infeasible {
            writeln!(out, "  stopped: {why}")?;
            run.infeasible = Some(why.clone());
        }
        // A trace that cannot be written is reported, not fatal: the run's answer still counts.
        let path = self.dir.join(trace);
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .map_err(anyhow::Error::from)
            .and_then(|()| crate::trajcsv::write_trajectory(&path, &rec.hand_trajectory()));
        match written {
            Ok(()) => run.hand_trace = Some(trace.to_string()),
            Err(e) => writeln!(
                out,
                "  could not write the hand trace {}: {e:#}",
                path.display()
            )?,
        }
        Ok(run)
    }
}

/// The ergonomics metrics of the static vs the optimised test, when both traces have hand
/// positions (otherwise a note that says why: reported, not fatal).
fn print_metrics(
    out: &mut dyn Write,
    args: &SessionArgs,
    file: &SessionFile,
) -> anyhow::Result<()> {
    let trace = |r: &Option<SessionRun>| {
        r.as_ref()
            .and_then(|r| r.hand_trace.as_ref())
            .map(|t| args.dir.join(t))
    };
    let (Some(s), Some(o)) = (trace(&file.static_test), trace(&file.optimized_test)) else {
        writeln!(
            out,
            "no ergonomics metrics: the static or the optimised test has no hand trace"
        )?;
        return Ok(());
    };
    // Its errors name the file (no x,y,z columns, too few readings).
    match crate::metrics::report_text(&s, &o, file.height_m, file.base_height_m) {
        Ok(text) => write!(out, "\nergonomics, static vs optimised test:\n{text}")?,
        Err(e) => writeln!(out, "no ergonomics metrics: {e:#}")?,
    }
    Ok(())
}

fn print_best(out: &mut dyn Write, opt: &Glisp) -> anyhow::Result<()> {
    if let Some(b) = opt.best() {
        writeln!(
            out,
            "θ* = [τ̄ {:.4}, k_s {:.3}, k_m {:.3}]",
            b[0], b[1], b[2]
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Against the real-time simulator (its watchdog stops the program after 100 ms without
    /// commands): unfed, the program stops; a slow check under `while_fed` and a late answer
    /// under `prompt` keep it running.
    #[test]
    fn the_robot_is_kept_alive_while_the_session_waits() {
        let model = crate::study::demo_model().unwrap();
        let mut robot = runner::connect_sim(&model, false).unwrap();
        runner::keep_alive(&mut robot.ctrl).unwrap();

        let slow = runner::while_fed(&mut robot.ctrl, || {
            std::thread::sleep(Duration::from_millis(400));
            7
        })
        .unwrap();
        assert_eq!(slow, 7);
        // 300 cycles: past any state queued while the program still ran.
        let alive = |ctrl: &mut ur_rtde::control::RobotControl| {
            (0..300).all(|_| runner::keep_alive(ctrl).is_ok())
        };
        assert!(alive(&mut robot.ctrl), "stopped during a fed 0.4 s check");

        let (tx, rx) = std::sync::mpsc::channel();
        let answer = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(400));
            tx.send("b".to_string()).unwrap();
        });
        let mut out = Vec::new();
        let t0 = Instant::now();
        let mut tick = || runner::keep_alive(&mut robot.ctrl);
        let got = prompt(&rx, &mut out, "?", &[("b", "better")], &mut tick).unwrap();
        answer.join().unwrap();
        assert_eq!(got.as_deref(), Some("better"));
        assert!(t0.elapsed() >= Duration::from_millis(350));
        // The channel closed: end of input.
        assert_eq!(
            prompt(&rx, &mut out, "?", &[("b", "better")], &mut tick).unwrap(),
            None
        );
        assert!(alive(&mut robot.ctrl), "stopped during a 0.4 s question");

        // Unfed for 0.4 s, the watchdog stops the program.
        std::thread::sleep(Duration::from_millis(400));
        // (States queued while it still ran come first.)
        let stopped = (0..1000).any(|_| runner::keep_alive(&mut robot.ctrl).is_err());
        assert!(stopped, "the watchdog did not stop the program");
    }
}
