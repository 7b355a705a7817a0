//! `copaint pbo init|ask|tell|best|status`: GLISp preference-based optimisation driven one
//! answer at a time through a state file ([`copaint::pbo`]).

use copaint::pbo;
use glis::{Answer, Preference};
use std::path::PathBuf;

/// `copaint pbo` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum PboCommand {
    /// Create a new optimiser state file (refuses to overwrite an existing one).
    Init {
        /// State file to create.
        #[arg(long, value_name = "S.json")]
        state: PathBuf,
        #[command(flatten)]
        settings: pbo::InitSettings,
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

/// Runs a `copaint pbo` subcommand.
pub fn run(cmd: PboCommand) -> anyhow::Result<()> {
    let text = match cmd {
        PboCommand::Init { state, settings } => pbo::init(&state, &settings)?,
        PboCommand::Ask { state, json } => pbo::ask(&state, json)?,
        PboCommand::Tell {
            state,
            answer,
            infeasible,
            unsatisfactory,
            iteration,
        } => {
            let a = Answer {
                preference: answer.into(),
                feasible: Some(!infeasible),
                satisfactory: Some(!unsatisfactory),
            };
            pbo::tell(&state, a, iteration)?
        }
        PboCommand::Best { state, json } => pbo::best(&state, json)?,
        PboCommand::Status { state, json } => pbo::status(&state, json)?,
    };
    crate::cmd::print(&text)
}
