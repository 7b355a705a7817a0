//! `copaint pbo init|ask|tell|best|status`: GLISp preference-based optimisation driven one
//! answer at a time through a state file ([`copaint::pbo`]).

use crate::cmd::print;
use anyhow::{bail, Context};
use copaint::pbo::{parse_bounds, PboState};
use glis::{Answer, Glisp, Preference, Query, Settings};
use serde_json::{json, Value};
use std::path::PathBuf;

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
        /// Refuse the answer unless the pending query is this iteration (what `pbo ask`
        /// printed): an answer meant for another query changes nothing.
        #[arg(long, value_name = "K")]
        iteration: Option<usize>,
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

/// θ in the one format (`--theta` accepts it), with the names.
fn fmt_theta(names: &[String], theta: &[f64]) -> String {
    format!("{} ({})", copaint::theta::format(theta), names.join(","))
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
            let _lock = copaint::files::Lock::acquire(&state)?;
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
            PboState { names, glisp }.save(&state)?;
            print(&format!(
                "created {} (budget {budget}, initial {initial}, delta {delta}, seed {seed})",
                state.display()
            ))?;
            Ok(())
        }
        PboCommand::Ask { state, json } => {
            let _lock = copaint::files::Lock::acquire(&state)?;
            let mut st = PboState::load(&state)?;
            if st.glisp.is_done() {
                let best = st.glisp.best().map(<[f64]>::to_vec);
                if json {
                    print(&format!(
                        "{}",
                        json!({"iteration": st.glisp.samples().len(), "phase": "active",
                            "candidate": best, "incumbent": null, "names": st.names, "done": true})
                    ))?;
                } else {
                    print(&format!(
                        "done: all {} parameter sets tested; best {}",
                        st.glisp.settings().budget,
                        fmt_theta(&st.names, &best.unwrap_or_default())
                    ))?;
                }
                return Ok(());
            }
            let was_pending = st.glisp.is_pending();
            let q = st
                .glisp
                .ask()
                .with_context(|| format!("{}: pbo ask", state.display()))?;
            if !was_pending {
                st.save(&state)?;
            }
            if json {
                print(&query_json(&st.names, &q).to_string())?;
            } else {
                let phase = match q.phase {
                    glis::Phase::Initial => "initial",
                    glis::Phase::Active => "active",
                };
                print(&format!(
                    "iteration {} of {} ({phase}): test   {}\ncompare with the incumbent: {}",
                    q.iteration,
                    st.glisp.settings().budget,
                    fmt_theta(&st.names, &q.candidate),
                    fmt_theta(&st.names, &q.incumbent)
                ))?;
            }
            Ok(())
        }
        PboCommand::Tell {
            state,
            answer,
            infeasible,
            unsatisfactory,
            iteration,
        } => {
            let _lock = copaint::files::Lock::acquire(&state)?;
            let mut st = PboState::load(&state)?;
            if let Some(k) = iteration {
                let pending = st.glisp.is_pending().then(|| st.glisp.ask()).transpose()?;
                match pending {
                    Some(q) if q.iteration == k => {}
                    Some(q) => bail!(
                        "--iteration {k}: the pending query is iteration {} (run `copaint pbo ask`); nothing was recorded",
                        q.iteration
                    ),
                    None => bail!("--iteration {k}: no query is pending (run `copaint pbo ask`); nothing was recorded"),
                }
            }
            let a = Answer {
                preference: answer.into(),
                feasible: Some(!infeasible),
                satisfactory: Some(!unsatisfactory),
            };
            st.glisp
                .tell(a)
                .with_context(|| format!("{}: pbo tell", state.display()))?;
            st.save(&state)?;
            print(&format!(
                "answer {} of {} recorded; best {}",
                st.glisp.answers().len(),
                st.glisp.settings().budget - 1,
                fmt_theta(&st.names, st.glisp.best().unwrap_or_default())
            ))?;
            Ok(())
        }
        PboCommand::Best { state, json } => {
            let st = PboState::load(&state)?;
            let best = st.glisp.best();
            if json {
                print(&format!(
                    "{}",
                    json!({"best": best, "names": st.names, "answers": st.glisp.answers().len()})
                ))?;
            } else {
                match best {
                    Some(b) => print(&format!(
                        "best after {} answers: {}",
                        st.glisp.answers().len(),
                        fmt_theta(&st.names, b)
                    ))?,
                    None => print("no parameter set tested yet (run `copaint pbo ask`)")?,
                }
            }
            Ok(())
        }
        PboCommand::Status { state, json } => {
            let st = PboState::load(&state)?;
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
                print(&format!("{v}"))?;
            } else {
                print(&format!(
                    "{}: {} of {} answers, {} samples, pending query: {}, done: {}, epsilon {:.4}",
                    state.display(),
                    g.answers().len(),
                    s.budget - 1,
                    g.samples().len(),
                    g.is_pending(),
                    g.is_done(),
                    g.epsilon()
                ))?;
                for h in g.history() {
                    print(&format!(
                        "  {:>2}: {} -> {:?}{}",
                        h.iteration,
                        fmt_theta(&st.names, &h.candidate),
                        h.preference,
                        if h.feasible { "" } else { " (infeasible)" }
                    ))?;
                }
                if let Some(b) = g.best() {
                    print(&format!("best: {}", fmt_theta(&st.names, b)))?;
                }
            }
            Ok(())
        }
    }
}
