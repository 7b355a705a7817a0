//! The simulated study of `copaint demo`: for each virtual participant, the static test, the
//! GLISp loop of N runs (each a real execution on the simulated UR5e, answered by the virtual
//! operator from what happened), and the ergonomics metrics of the static vs the optimised test.
//!
//! Algorithm 1 of the paper, with the C-GLISp extension: before a candidate is executed the
//! UR5e kinematics check runs on its nominal rollout; an infeasible candidate is told to GLISp
//! as infeasible (and *worse*) without being executed. A run that breaks a limit while it
//! executes (the operator's hand can push the piece further than the nominal path) is stopped
//! and told as infeasible too.

use crate::operator::{judge, CostWeights, Participant, RunCost, Scene, Verdict, VirtualOperator};
use crate::runner::{self, HandInput, RunOptions, RunRecord};
use anyhow::Context;
use dmps::{CartesianDmp, Theta};
use glis::{Answer, Bounds, Glisp, Preference, Settings};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// The taught c-shaped demonstration shipped with the CLI (8 s at 500 Hz).
pub const DEMO_CSV: &str = include_str!("../data/c_shape_demo.csv");

/// The paper's bounds of θ = [τ̄, k_s, k_m].
pub const PAPER_LOWER: [f64; 3] = [0.02, 0.3, 1.0];
/// The paper's upper bounds of θ.
pub const PAPER_UPPER: [f64; 3] = [0.1, 0.7, 1.5];

/// Settings of a simulated study.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    /// The participants.
    pub participants: Vec<Participant>,
    /// Tested parameter sets per participant (`N`).
    pub budget: usize,
    /// Initial Latin hypercube samples (`N̄`).
    pub initial: usize,
    /// Seed of GLISp and of the answer noise.
    pub seed: u64,
    /// Standard deviation of the answer noise (cost units).
    pub noise: f64,
    /// Indifference band of the answers (cost units).
    pub band: f64,
    /// The scene.
    pub scene: Scene,
    /// The preference weights.
    pub weights: CostWeights,
    /// Give each participant its own GLISp seed (`seed + index`); with `false` all share
    /// `seed`, so that they start from the same initial design.
    pub seed_per_participant: bool,
}

impl StudyConfig {
    /// The demo's defaults for `k` participants.
    pub fn new(k: usize, seed: u64) -> Self {
        StudyConfig {
            participants: Participant::defaults(k),
            budget: 15,
            initial: 6,
            seed,
            noise: 0.0,
            band: 0.01,
            scene: Scene::default(),
            weights: CostWeights::default(),
            seed_per_participant: true,
        }
    }
}

/// One tested parameter set.
#[derive(Debug, Clone, Serialize)]
pub struct IterationReport {
    /// θ = [τ̄, k_s, k_m].
    pub theta: Vec<f64>,
    /// The answer when it was compared with the incumbent (`null` for the first set).
    pub answer: Option<Verdict>,
    /// Whether it was feasible (kinematics check before, and limits during the run).
    pub feasible: bool,
    /// Why it was infeasible.
    pub infeasible_reason: Option<String>,
    /// Whether it was executed on the robot.
    pub executed: bool,
    /// Painted fraction of the run (0 when not executed).
    pub painted_fraction: f64,
    /// The virtual operator's latent cost (lower is better; `null` when not executed).
    pub latent_cost: Option<f64>,
    /// θ* after this answer.
    pub best: Vec<f64>,
    /// Controller cycles the loop missed.
    pub missed_cycles: u64,
}

/// The ergonomics of one participant (static vs optimised test).
#[derive(Debug, Clone, Serialize)]
pub struct ParticipantReport {
    /// Identifier.
    pub id: String,
    /// Body height (m).
    pub height_m: f64,
    /// Preferred pace (s per run).
    pub pace_s: f64,
    /// One entry per tested parameter set.
    pub iterations: Vec<IterationReport>,
    /// The optimised θ*.
    pub theta_star: Vec<f64>,
    /// λ_x.
    pub lambda_x: f64,
    /// λ_z.
    pub lambda_z: f64,
    /// ξ summaries.
    pub xi: ergo_metrics::XiPair,
    /// The two clusters of the optimised x.
    pub clusters: Vec<ergo_metrics::ClusterSummary>,
    /// λ_x > 0.
    pub lateral_improved: bool,
    /// λ_z > 0 and the hand below the shoulder.
    pub overhead_improved: bool,
    /// Latent cost of the static test.
    pub static_cost: RunCost,
    /// Latent cost of the optimised test (θ* executed once more).
    pub optimized_cost: RunCost,
    /// Latent cost of the best of the initial samples.
    pub best_initial_cost: f64,
    /// Painted fraction of the optimised test.
    pub painted_fraction: f64,
    /// Wall-clock time of this participant (s).
    pub wall_s: f64,
    /// Hand x of the static test (for the plots).
    #[serde(skip)]
    pub static_x: Vec<f64>,
    /// Hand x of the optimised test.
    #[serde(skip)]
    pub opt_x: Vec<f64>,
    /// ξ of the static test.
    #[serde(skip)]
    pub static_xi: Vec<f64>,
    /// ξ of the optimised test.
    #[serde(skip)]
    pub opt_xi: Vec<f64>,
    /// The robot trajectory of the optimised test.
    #[serde(skip)]
    pub trajectory: Vec<runner::TrajSample>,
}

/// The whole study.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    /// Per participant.
    pub participants: Vec<ParticipantReport>,
    /// Tested sets per participant.
    pub budget: usize,
    /// Initial samples.
    pub initial: usize,
    /// Seed.
    pub seed: u64,
    /// Runs executed on the simulated robot.
    pub runs_executed: usize,
    /// Simulated robot time (s).
    pub robot_time_s: f64,
    /// Wall-clock time (s).
    pub wall_s: f64,
}

/// Where the demo places the taught path in the UR5e's workspace: a translation of the
/// demonstration (m, base frame). The shared c-shaped demonstration starts at
/// (0.712, 0.4, 0.712), beyond the UR5e's reach with that orientation, and elsewhere its path
/// grazes the wrist and elbow singularities. This translation was chosen by a grid search
/// (0.1 m steps) over the analytic IK: the whole path, and the path tilted by ±0.5 rad about
/// the base x and z axes (what the hand can ask for), stays reachable, and at the fastest
/// θ (T = 10 s) the peak joint speed and acceleration stay below 17 % of the UR5e limits.
pub const DEMO_PLACEMENT_M: [f64; 3] = [-0.7, 0.3, -0.2];

/// Learns the embedded demonstration, placed by [`DEMO_PLACEMENT_M`], with the default fit.
pub fn demo_model() -> anyhow::Result<CartesianDmp> {
    let traj = crate::trajcsv::parse_trajectory(
        std::path::Path::new("c_shape_demo.csv"),
        DEMO_CSV.as_bytes(),
    )?;
    let mut pos = traj.pos.context("the embedded demo has no positions")?;
    for p in &mut pos {
        for (v, d) in p.iter_mut().zip(DEMO_PLACEMENT_M) {
            *v += d;
        }
    }
    let quat = traj.quat.context("the embedded demo has no quaternions")?;
    let demo = dmps::Demonstration::from_xyzw(&traj.t, &pos, &quat)?;
    Ok(CartesianDmp::learn(
        &demo,
        &dmps::LearnSettings::default(),
        dmps::DmpSettings::default(),
    )?)
}

/// What a progress display is told.
pub trait Progress {
    /// A participant starts (`runs` executions planned).
    fn participant(&mut self, id: &str, runs: usize);
    /// One run (or check) finished.
    fn run_done(&mut self, message: &str);
    /// The participant is done.
    fn participant_done(&mut self, message: &str);
}

/// No progress display.
#[cfg(test)]
pub struct Silent;

#[cfg(test)]
impl Progress for Silent {
    fn participant(&mut self, _id: &str, _runs: usize) {}
    fn run_done(&mut self, _message: &str) {}
    fn participant_done(&mut self, _message: &str) {}
}

struct Executed {
    cost: RunCost,
    record: RunRecord,
    operator: VirtualOperator,
}

fn run_virtual(
    robot: &mut runner::Robot,
    model: &CartesianDmp,
    theta: Theta,
    p: &Participant,
    cfg: &StudyConfig,
    hold_s: Option<f64>,
) -> anyhow::Result<Executed> {
    let opts = RunOptions {
        hold_s,
        ..RunOptions::default()
    };
    runner::move_to(&mut robot.ctrl, &robot.start_q, 1.0, &opts)?;
    let duration = hold_s.unwrap_or(1.0 / theta.tau_bar);
    let (p0, _) = model.start_goal_position();
    let (q0, _) = model.start_goal_orientation();
    let start = Isometry3::from_parts(p0.into(), q0);
    let mut op = VirtualOperator::new(p.clone(), cfg.scene, cfg.weights, &start, duration);
    let q0_hand = op.initial_hand();
    let record = runner::execute(
        model,
        theta,
        &mut robot.ctrl,
        HandInput::Virtual(&mut op),
        &q0_hand,
        &opts,
    )?;
    Ok(Executed {
        cost: op.cost(),
        record,
        operator: op,
    })
}

fn to_metrics(op: &VirtualOperator) -> Vec<ergo_metrics::HandSample> {
    op.samples()
        .iter()
        .map(|s| ergo_metrics::HandSample::new(s.t, [s.pos.x, s.pos.y, s.pos.z]))
        .collect()
}

/// Runs the whole simulated study.
pub fn run_study(cfg: &StudyConfig, progress: &mut dyn Progress) -> anyhow::Result<StudyReport> {
    let wall = std::time::Instant::now();
    let model = demo_model()?;
    let mut robot = runner::connect_sim(&model, true)?;
    let bounds = Bounds::new(PAPER_LOWER.to_vec(), PAPER_UPPER.to_vec())?;
    let mut participants = Vec::new();
    let mut runs_executed = 0;
    let mut robot_time_s = 0.0;
    let mut noise_rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed);
    for (pi, p) in cfg.participants.iter().enumerate() {
        let t_part = std::time::Instant::now();
        progress.participant(&p.id, cfg.budget + 2);
        let still = Theta {
            tau_bar: 1.0 / p.pace_s,
            k_s: 0.0,
            k_m: 1.0,
        };
        let static_run = run_virtual(&mut robot, &model, still, p, cfg, Some(p.pace_s))?;
        runs_executed += 1;
        robot_time_s += static_run.record.duration_s;
        progress.run_done("static test");

        let settings = Settings {
            budget: cfg.budget,
            initial: Some(cfg.initial),
            seed: if cfg.seed_per_participant {
                cfg.seed.wrapping_add(pi as u64)
            } else {
                cfg.seed
            },
            ..Settings::default()
        };
        let mut opt = Glisp::new(bounds.clone(), settings)?;
        // Latent cost of every tested sample (None: infeasible, not executed or stopped).
        let mut costs: Vec<Option<(f64, f64)>> = Vec::new();
        let mut iterations: Vec<IterationReport> = Vec::new();
        let evaluate = |theta_v: &[f64],
                        robot: &mut runner::Robot,
                        progress: &mut dyn Progress|
         -> anyhow::Result<(IterationReport, Option<(f64, f64)>)> {
            let theta = Theta::from_slice(theta_v)?;
            let mut it = IterationReport {
                theta: theta_v.to_vec(),
                answer: None,
                feasible: true,
                infeasible_reason: None,
                executed: false,
                painted_fraction: 0.0,
                latent_cost: None,
                best: Vec::new(),
                missed_cycles: 0,
            };
            let opts = RunOptions::default();
            if let Some(v) = runner::preflight(&model, theta, &robot.start_q, &opts)? {
                it.feasible = false;
                it.infeasible_reason = Some(format!("kinematics check: {v}"));
                progress.run_done("infeasible (not executed)");
                return Ok((it, None));
            }
            let ex = run_virtual(robot, &model, theta, p, cfg, None)?;
            it.executed = true;
            it.missed_cycles = ex.record.missed_cycles;
            it.painted_fraction = ex.cost.painted_fraction;
            if let Some(why) = &ex.record.infeasible {
                it.feasible = false;
                it.infeasible_reason = Some(format!("stopped during the run: {why}"));
                progress.run_done("stopped: limit reached");
                return Ok((it, None));
            }
            it.latent_cost = Some(ex.cost.total);
            progress.run_done(&format!(
                "θ = [{:.3}, {:.2}, {:.2}] cost {:.3}",
                theta_v[0], theta_v[1], theta_v[2], ex.cost.total
            ));
            Ok((it, Some((ex.cost.total, ex.record.duration_s))))
        };
        while !opt.is_done() {
            let q = opt.ask()?;
            if costs.is_empty() {
                // The first comparison is θ1 vs θ2: run the incumbent θ1 first.
                let (it, c) = evaluate(&q.incumbent, &mut robot, progress)?;
                if c.is_none() {
                    opt.mark_incumbent_infeasible()?;
                }
                iterations.push(it);
                costs.push(c);
            }
            let (mut it, c) = evaluate(&q.candidate, &mut robot, progress)?;
            let inc_cost = opt
                .best_index()
                .and_then(|i| costs.get(i).copied().flatten())
                .or_else(|| costs.first().copied().flatten());
            let (verdict, answer) = match (c, inc_cost) {
                (None, _) => (Verdict::Worse, Answer::new(Preference::Worse).infeasible()),
                (Some((cc, _)), Some((ic, _))) => {
                    let noise = if cfg.noise > 0.0 {
                        cfg.noise * gaussian(&mut noise_rng)
                    } else {
                        0.0
                    };
                    let v = judge(cc, ic, cfg.band, noise);
                    (v, Answer::new(verdict_to_pref(v)))
                }
                // The incumbent was infeasible: any feasible run is better.
                (Some(_), None) => (Verdict::Better, Answer::new(Preference::Better)),
            };
            opt.tell(answer)?;
            it.answer = Some(verdict);
            if let Some(c) = c {
                robot_time_s += c.1;
                runs_executed += 1;
            }
            costs.push(c);
            it.best = opt.best().map(<[f64]>::to_vec).unwrap_or_default();
            iterations.push(it);
        }
        if let (Some(first), Some(best)) = (iterations.first_mut(), opt.history().first()) {
            first.best = best.incumbent.clone();
        }
        let theta_star = opt
            .best()
            .map(<[f64]>::to_vec)
            .context("GLISp has no best")?;
        // The optimised test: θ* once more, recorded for the metrics.
        let opt_run = run_virtual(
            &mut robot,
            &model,
            Theta::from_slice(&theta_star)?,
            p,
            cfg,
            None,
        )?;
        runs_executed += 1;
        robot_time_s += opt_run.record.duration_s;
        progress.run_done("optimised test");

        let subject =
            ergo_metrics::Subject::new(p.height_m).with_base_height(cfg.scene.base_height_m);
        let static_s = to_metrics(&static_run.operator);
        let opt_s = to_metrics(&opt_run.operator);
        let report = ergo_metrics::Report::compute(
            &static_s,
            &opt_s,
            &subject,
            &ergo_metrics::Settings::default(),
        )
        .with_context(|| format!("ergonomics metrics of {}", p.id))?;
        let h_s = report.shoulder_height_m;
        let xi = |s: &[ergo_metrics::HandSample]| -> Vec<f64> {
            s.iter()
                .map(|s| (s.z_m + cfg.scene.base_height_m) / h_s)
                .collect()
        };
        let n_init = cfg.initial.min(costs.len());
        let best_initial_cost = costs[..n_init]
            .iter()
            .flatten()
            .map(|c| c.0)
            .fold(f64::INFINITY, f64::min);
        progress.participant_done(&format!(
            "{}: θ* = [{:.3}, {:.2}, {:.2}], λx = {:.0} %, λz = {:.0} %",
            p.id,
            theta_star[0],
            theta_star[1],
            theta_star[2],
            100.0 * report.lambda_x,
            100.0 * report.lambda_z
        ));
        participants.push(ParticipantReport {
            id: p.id.clone(),
            height_m: p.height_m,
            pace_s: p.pace_s,
            iterations,
            theta_star,
            lambda_x: report.lambda_x,
            lambda_z: report.lambda_z,
            xi: report.xi,
            clusters: report.clusters.clone(),
            lateral_improved: report.lateral_improved,
            overhead_improved: report.overhead_improved,
            static_cost: static_run.cost,
            optimized_cost: opt_run.cost,
            best_initial_cost,
            painted_fraction: opt_run.cost.painted_fraction,
            wall_s: t_part.elapsed().as_secs_f64(),
            static_x: static_s.iter().map(|s| s.x_m).collect(),
            opt_x: opt_s.iter().map(|s| s.x_m).collect(),
            static_xi: xi(&static_s),
            opt_xi: xi(&opt_s),
            trajectory: opt_run.record.trajectory,
        });
    }
    Ok(StudyReport {
        participants,
        budget: cfg.budget,
        initial: cfg.initial,
        seed: cfg.seed,
        runs_executed,
        robot_time_s,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

fn verdict_to_pref(v: Verdict) -> Preference {
    match v {
        Verdict::Better => Preference::Better,
        Verdict::Same => Preference::Same,
        Verdict::Worse => Preference::Worse,
    }
}

/// A standard normal sample (Box–Muller).
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feasible_initial_mean(p: &ParticipantReport, initial: usize) -> f64 {
        let c: Vec<f64> = p.iterations[..initial]
            .iter()
            .filter_map(|it| it.latent_cost)
            .collect();
        c.iter().sum::<f64>() / c.len() as f64
    }

    /// θ* ends better than the initial design, in the virtual operator's own latent cost, for
    /// most seeds (the answers come from the simulated runs, not from θ).
    #[test]
    fn optimised_theta_improves_the_latent_cost_for_most_seeds() {
        let seeds = [1u64, 2, 3];
        let mut improved = 0;
        for seed in seeds {
            let mut cfg = StudyConfig::new(1, seed);
            cfg.budget = 9;
            let r = run_study(&cfg, &mut Silent).unwrap();
            let p = &r.participants[0];
            assert_eq!(p.iterations.len(), 9, "one entry per tested set");
            let mean = feasible_initial_mean(p, cfg.initial);
            // The optimised test re-runs θ*: it must beat the initial samples on average and be
            // no worse than the best of them (an answer moves θ* only on a strict "better").
            if p.optimized_cost.total < mean
                && p.optimized_cost.total <= p.best_initial_cost + cfg.band
            {
                improved += 1;
            }
            assert!(p.lambda_x.is_finite() && p.lambda_x <= 1.0);
        }
        assert!(
            improved >= 2,
            "θ* improved the latent cost for only {improved} of 3 seeds"
        );
    }

    /// Two participants who differ only in height, from the same initial design, end with
    /// different θ*.
    #[test]
    fn participants_of_different_heights_end_with_different_theta() {
        let mut cfg = StudyConfig::new(2, 7);
        cfg.budget = 15;
        cfg.seed_per_participant = false;
        let mut short = cfg.participants[0].clone();
        short.height_m = 1.55;
        let mut tall = short.clone();
        tall.id = "P2".into();
        tall.height_m = 2.0;
        cfg.participants = vec![short, tall];
        let r = run_study(&cfg, &mut Silent).unwrap();
        let (a, b) = (&r.participants[0], &r.participants[1]);
        // Same initial design …
        assert_eq!(a.iterations[0].theta, b.iterations[0].theta);
        // … different people, different answers and a different optimum.
        let answers =
            |p: &ParticipantReport| p.iterations.iter().map(|i| i.answer).collect::<Vec<_>>();
        let costs = |p: &ParticipantReport| {
            p.iterations
                .iter()
                .map(|i| i.latent_cost)
                .collect::<Vec<_>>()
        };
        assert_ne!(
            a.theta_star,
            b.theta_star,
            "answers {:?} vs {:?}, costs {:?} vs {:?}",
            answers(a),
            answers(b),
            costs(a),
            costs(b)
        );
    }
}
