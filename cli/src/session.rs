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
//! power cut): at worst the run in progress is repeated.

use crate::hand::{CsvHand, HandSpec, UdpHand};
use crate::runner::{self, HandInput, RunOptions};
use anyhow::{bail, Context};
use dmps::{CartesianDmp, Theta};
use glis::{Answer, Bounds, Glisp, Preference, Settings};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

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
    /// Length of the static test (s); the demonstration's duration when omitted.
    #[arg(long, value_name = "SECONDS")]
    pub static_seconds: Option<f64>,
    /// For the metrics at the end.
    #[command(flatten)]
    pub base: crate::metrics::BaseHeightArg,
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

/// Reads one answer line; `None` at the end of input.
fn prompt(
    input: &mut dyn BufRead,
    out: &mut dyn Write,
    question: &str,
    choices: &[(&str, &str)],
) -> anyhow::Result<Option<String>> {
    loop {
        write!(out, "{question} ")?;
        out.flush()?;
        let mut line = String::new();
        if input.read_line(&mut line)? == 0 {
            return Ok(None);
        }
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
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut out = std::io::stdout();
    run_with(&args, &mut input, &mut out)
}

/// The session loop with explicit input and output (tests drive it with scripted answers).
pub fn run_with(
    args: &SessionArgs,
    input: &mut dyn BufRead,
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
                static_test: None,
                optimized_test: None,
            };
            save(&path, &f)?;
            (f, opt)
        }
    };
    if opt.is_done() && file.optimized_test.is_some() {
        writeln!(out, "the session is complete")?;
        print_best(out, &opt)?;
        print_metrics(out, args, &file)?;
        return Ok(());
    }
    let static_s = match args.static_seconds {
        Some(s) if !(s.is_finite() && s > 0.0 && s <= 600.0) => {
            bail!("--static-seconds {s}: must be in (0, 600]")
        }
        Some(s) => s,
        None => model.demo_duration_s(),
    };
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
    };
    if file.static_test.is_none() {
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
            }
            file.runs.push(run);
        }
        let answer = if !candidate_feasible {
            writeln!(out, "  told GLISp: infeasible (worse)")?;
            Answer::new(Preference::Worse).infeasible()
        } else {
            let asked = match prompt(
                input,
                out,
                "Was this run better, as good as, or worse than the best so far? [b/s/w]",
                &[("b", "better"), ("s", "same"), ("w", "worse")],
            )? {
                Some(pref) => prompt(
                    input,
                    out,
                    "Was it feasible (could you paint)? [y/n]",
                    &[("y", "yes"), ("n", "no")],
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
    let best = opt
        .best()
        .context("the session ended without a feasible θ* for the optimised test")?
        .to_vec();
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
}

impl RunContext<'_> {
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
            if let Some(v) = runner::preflight(self.model, theta, &self.robot.start_q, self.opts)? {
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
                let q0 = h.wait_first(Duration::from_secs(30))?.quat;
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
        let path = self.dir.join(trace);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        crate::trajcsv::write_trajectory(&path, &rec.hand_trajectory())
            .with_context(|| format!("writing the hand trace {}", path.display()))?;
        run.hand_trace = Some(trace.to_string());
        Ok(run)
    }
}

/// The ergonomics metrics of the static vs the optimised test, when both traces have hand
/// positions (a note otherwise; a failure to compute them is reported, not fatal).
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
    let has_pos = |p: &Path| {
        crate::trajcsv::read_trajectory(p).is_ok_and(|t| t.pos.is_some() && !t.t.is_empty())
    };
    if !(has_pos(&s) && has_pos(&o)) {
        writeln!(
            out,
            "no ergonomics metrics: the hand source gave no positions (the metrics need x,y,z)"
        )?;
        return Ok(());
    }
    match crate::metrics::report_text(&s, &o, file.height_m, args.base.base_height) {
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
