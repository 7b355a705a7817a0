//! `copaint pbo init|ask|tell|best|status`: GLISp preference-based optimisation driven one
//! answer at a time through a state file.
//!
//! The state file is JSON `{"format_version": 1, "names": [...], "glis": <glis state>}`,
//! written atomically (temporary file, fsync, rename) after every command that changes it.
//! A command that fails leaves the file byte-identical.

use crate::fsutil::write_atomic;
use anyhow::{anyhow, bail, Context};
use glis::{Answer, Bounds, Glisp, Preference, Query, Settings};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Version of the CLI's state file.
pub const STATE_FORMAT_VERSION: u64 = 1;

/// The paper's bounds of θ = [τ̄, k_s, k_m].
const PAPER_BOUNDS: &str = "0.02:0.1,0.3:0.7,1.0:1.5";

/// `copaint pbo` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum PboCommand {
    /// Create a new optimiser state file (refuses to overwrite an existing one).
    Init {
        /// State file to create.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        /// Box bounds LO:HI per parameter, comma separated.
        #[arg(long, default_value = PAPER_BOUNDS, allow_hyphen_values = true)]
        bounds: String,
        /// Parameter names, comma separated.
        #[arg(long, default_value = "tau,ks,km")]
        names: String,
        /// N: number of parameter sets to test (N − 1 answers).
        #[arg(long, default_value_t = 15)]
        budget: usize,
        /// N̄: number of initial Latin hypercube samples.
        #[arg(long, default_value_t = 6)]
        initial: usize,
        /// δ_E: exploration weight.
        #[arg(long, default_value_t = 0.5)]
        delta: f64,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Print the next parameter set to test and the incumbent to compare it with.
    Ask {
        /// State file.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Answer the last query: was the candidate better, the same or worse than the incumbent?
    Tell {
        /// State file.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        /// The answer.
        #[arg(value_enum)]
        answer: AnswerArg,
        /// The candidate was infeasible (e.g. rejected by the kinematics check).
        #[arg(long)]
        infeasible: bool,
        /// The candidate was unsatisfactory.
        #[arg(long)]
        unsatisfactory: bool,
    },
    /// Print the best parameter set so far.
    Best {
        /// State file.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Print the optimiser's status.
    Status {
        /// State file.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        /// Print JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

/// The answer of `pbo tell`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum AnswerArg {
    /// The candidate was better than the incumbent.
    Better,
    /// As good as the incumbent.
    Same,
    /// Worse than the incumbent.
    Worse,
}

impl From<AnswerArg> for Preference {
    fn from(a: AnswerArg) -> Self {
        match a {
            AnswerArg::Better => Preference::Better,
            AnswerArg::Same => Preference::Same,
            AnswerArg::Worse => Preference::Worse,
        }
    }
}

/// An optimiser with its parameter names, as stored in the state file.
struct PboState {
    names: Vec<String>,
    glisp: Glisp,
}

/// Parses `LO:HI,LO:HI,...`.
fn parse_bounds(s: &str) -> anyhow::Result<Bounds> {
    let mut lo = Vec::new();
    let mut hi = Vec::new();
    for (i, item) in s.split(',').enumerate() {
        let (a, b) = item
            .split_once(':')
            .ok_or_else(|| anyhow!("--bounds: item {} `{item}` is not LO:HI", i + 1))?;
        let parse = |v: &str, what: &str| {
            v.trim().parse::<f64>().with_context(|| {
                format!(
                    "--bounds: item {} `{item}`: {what} `{v}` is not a number",
                    i + 1
                )
            })
        };
        lo.push(parse(a, "LO")?);
        hi.push(parse(b, "HI")?);
    }
    Bounds::new(lo, hi).context("--bounds")
}

fn save(path: &Path, st: &PboState) -> anyhow::Result<()> {
    let doc = json!({
        "format_version": STATE_FORMAT_VERSION,
        "names": st.names,
        "glis": st.glisp.state(),
    });
    let mut bytes = serde_json::to_vec_pretty(&doc).context("serialising the state")?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

fn load(path: &Path) -> anyhow::Result<PboState> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
            "{}: no such state file (create it with `copaint pbo init --state {}`)",
            path.display(),
            path.display()
        ),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let doc: Value = serde_json::from_str(&text).map_err(|e| {
        anyhow!(
            "{}:{}:{}: not a valid state file (corrupted or truncated?): {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })?;
    let version = doc
        .get("format_version")
        .and_then(Value::as_u64)
        .ok_or_else(|| {
            anyhow!(
                "{}: field `format_version` missing or not an integer",
                path.display()
            )
        })?;
    if version != STATE_FORMAT_VERSION {
        bail!(
            "{}: field `format_version` is {version}, this copaint reads version {STATE_FORMAT_VERSION}",
            path.display()
        );
    }
    let names: Vec<String> = doc
        .get("names")
        .cloned()
        .map(serde_json::from_value)
        .transpose()
        .map_err(|e| anyhow!("{}: field `names`: {e}", path.display()))?
        .ok_or_else(|| anyhow!("{}: field `names` missing", path.display()))?;
    let inner = doc
        .get("glis")
        .cloned()
        .ok_or_else(|| anyhow!("{}: field `glis` missing", path.display()))?;
    let glisp =
        Glisp::from_value(inner).with_context(|| format!("{}: field `glis`", path.display()))?;
    if names.len() != glisp.bounds().dim() {
        bail!(
            "{}: field `names` has {} entries for {} parameters",
            path.display(),
            names.len(),
            glisp.bounds().dim()
        );
    }
    Ok(PboState { names, glisp })
}

fn fmt_theta(names: &[String], theta: &[f64]) -> String {
    names
        .iter()
        .zip(theta)
        .map(|(n, v)| format!("{n}={v:.6}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn query_json(names: &[String], q: &Query) -> Value {
    json!({
        "iteration": q.iteration,
        "phase": q.phase,
        "candidate": q.candidate,
        "incumbent": q.incumbent,
        "names": names,
        "done": false,
    })
}

/// Runs a `copaint pbo` subcommand.
pub fn run(cmd: PboCommand) -> anyhow::Result<()> {
    match cmd {
        PboCommand::Init {
            state,
            bounds,
            names,
            budget,
            initial,
            delta,
            seed,
        } => {
            let bounds = parse_bounds(&bounds)?;
            let names: Vec<String> = names.split(',').map(|s| s.trim().to_owned()).collect();
            if names.len() != bounds.dim() || names.iter().any(String::is_empty) {
                bail!(
                    "--names: {} names `{}` for {} bounds",
                    names.len(),
                    names.join(","),
                    bounds.dim()
                );
            }
            if state.exists() {
                bail!(
                    "{}: state file exists already; remove it first to start a new optimisation",
                    state.display()
                );
            }
            let settings = Settings {
                budget,
                initial: Some(initial),
                delta_e: delta,
                seed,
                ..Settings::default()
            };
            let glisp = Glisp::new(bounds, settings).context("pbo init")?;
            save(&state, &PboState { names, glisp })?;
            println!(
                "created {} (budget {budget}, initial {initial}, delta {delta}, seed {seed})",
                state.display()
            );
            Ok(())
        }
        PboCommand::Ask { state, json } => {
            let mut st = load(&state)?;
            if st.glisp.is_done() {
                let best = st.glisp.best().map(<[f64]>::to_vec);
                if json {
                    println!(
                        "{}",
                        json!({"iteration": st.glisp.samples().len(), "phase": "active",
                            "candidate": best, "incumbent": null, "names": st.names, "done": true})
                    );
                } else {
                    println!(
                        "done: all {} parameter sets tested; best {}",
                        st.glisp.settings().budget,
                        fmt_theta(&st.names, &best.unwrap_or_default())
                    );
                }
                return Ok(());
            }
            let was_pending = st.glisp.is_pending();
            let q = st
                .glisp
                .ask()
                .with_context(|| format!("{}: pbo ask", state.display()))?;
            if !was_pending {
                save(&state, &st)?;
            }
            if json {
                println!("{}", query_json(&st.names, &q));
            } else {
                let phase = match q.phase {
                    glis::Phase::Initial => "initial",
                    glis::Phase::Active => "active",
                };
                println!(
                    "iteration {} of {} ({phase}): test   {}\ncompare with the incumbent: {}",
                    q.iteration,
                    st.glisp.settings().budget,
                    fmt_theta(&st.names, &q.candidate),
                    fmt_theta(&st.names, &q.incumbent)
                );
            }
            Ok(())
        }
        PboCommand::Tell {
            state,
            answer,
            infeasible,
            unsatisfactory,
        } => {
            let mut st = load(&state)?;
            let a = Answer {
                preference: answer.into(),
                feasible: Some(!infeasible),
                satisfactory: Some(!unsatisfactory),
            };
            st.glisp
                .tell(a)
                .with_context(|| format!("{}: pbo tell", state.display()))?;
            save(&state, &st)?;
            println!(
                "answer {} of {} recorded; best {}",
                st.glisp.answers().len(),
                st.glisp.settings().budget - 1,
                fmt_theta(&st.names, st.glisp.best().unwrap_or_default())
            );
            Ok(())
        }
        PboCommand::Best { state, json } => {
            let st = load(&state)?;
            let best = st.glisp.best();
            if json {
                println!(
                    "{}",
                    json!({"best": best, "names": st.names, "answers": st.glisp.answers().len()})
                );
            } else {
                match best {
                    Some(b) => println!(
                        "best after {} answers: {}",
                        st.glisp.answers().len(),
                        fmt_theta(&st.names, b)
                    ),
                    None => println!("no parameter set tested yet (run `copaint pbo ask`)"),
                }
            }
            Ok(())
        }
        PboCommand::Status { state, json } => {
            let st = load(&state)?;
            let g = &st.glisp;
            let s = g.settings();
            let dim = g.bounds().dim();
            let bounds: Vec<[f64; 2]> = (0..dim)
                .map(|i| [g.bounds().lower()[i], g.bounds().upper()[i]])
                .collect();
            let recal: Vec<Value> = g
                .recalibrations()
                .iter()
                .map(|r| json!({"samples": r.samples, "epsilon": r.epsilon_after}))
                .collect();
            let v = json!({
                "names": st.names,
                "bounds": bounds,
                "budget": s.budget,
                "initial": s.initial_samples(dim),
                "delta": s.delta_e,
                "seed": s.seed,
                "samples": g.samples().len(),
                "answers": g.answers().len(),
                "pending": g.is_pending(),
                "done": g.is_done(),
                "epsilon": g.epsilon(),
                "recalibrations": recal,
                "best": g.best(),
                "history": g.history(),
            });
            if json {
                println!("{v}");
            } else {
                println!(
                    "{}: {} of {} answers, {} samples, pending query: {}, done: {}, epsilon {:.4}",
                    state.display(),
                    g.answers().len(),
                    s.budget - 1,
                    g.samples().len(),
                    g.is_pending(),
                    g.is_done(),
                    g.epsilon()
                );
                for h in g.history() {
                    println!(
                        "  {:>2}: {} -> {:?}{}",
                        h.iteration,
                        fmt_theta(&st.names, &h.candidate),
                        h.preference,
                        if h.feasible { "" } else { " (infeasible)" }
                    );
                }
                if let Some(b) = g.best() {
                    println!("best: {}", fmt_theta(&st.names, b));
                }
            }
            Ok(())
        }
    }
}
