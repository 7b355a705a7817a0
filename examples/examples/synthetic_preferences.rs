//! GLISp on synthetic preferences: a known smooth 3-D function on the paper's box
//! θ = [τ̄, k_s, k_m] ∈ [0.02, 0.1] × [0.3, 0.7] × [1.0, 1.5], with the paper's budget
//! (N = 15 tested sets, N̄ = 6 initial, δ_E = 0.5). Prints every query, the answer and the
//! trajectory of θ*.
//!
//! `cargo run --example synthetic_preferences [-- SEED]`

use glis::{Answer, Bounds, Glisp, Preference, Settings};

/// The hidden cost: minimum 0 at θ = (0.045, 0.55, 1.15).
fn cost(t: &[f64]) -> f64 {
    let u = (t[0] - 0.045) / 0.04;
    let v = (t[1] - 0.55) / 0.2;
    let w = (t[2] - 1.15) / 0.25;
    u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w
}

fn main() -> anyhow::Result<()> {
    let seed: u64 = std::env::args().nth(1).map_or(Ok(0), |s| s.parse())?;
    let bounds = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5])?;
    let settings = Settings {
        budget: 15,
        initial: Some(6),
        delta_e: 0.5,
        seed,
        ..Default::default()
    };
    let mut opt = Glisp::new(bounds, settings)?;
    println!("iter  phase    candidate [tau, ks, km]        J(cand)  answer  theta* [tau, ks, km]           J(theta*)");
    while !opt.is_done() {
        let q = opt.ask()?;
        if q.iteration == 2 {
            let t = &q.incumbent;
            println!("   1  initial  [{:.4}, {:.4}, {:.4}]  {:>8.4}  -       [{:.4}, {:.4}, {:.4}]  {:>8.4}", t[0], t[1], t[2], cost(t), t[0], t[1], t[2], cost(t));
        }
        let preference = Preference::from_values(cost(&q.candidate), cost(&q.incumbent), 1e-4);
        opt.tell(Answer::new(preference))?;
        let best = opt.best().unwrap_or_default();
        println!(
            "{:>4}  {:<7}  [{:.4}, {:.4}, {:.4}]  {:>8.4}  {:<6}  [{:.4}, {:.4}, {:.4}]  {:>8.4}",
            q.iteration,
            format!("{:?}", q.phase).to_lowercase(),
            q.candidate[0],
            q.candidate[1],
            q.candidate[2],
            cost(&q.candidate),
            format!("{preference:?}").to_lowercase(),
            best[0],
            best[1],
            best[2],
            cost(best),
        );
    }
    for r in opt.recalibrations() {
        println!(
            "epsilon recalibrated at {} samples: {:.4} -> {:.4}",
            r.samples, r.epsilon_before, r.epsilon_after
        );
    }
    let best = opt.best().unwrap_or_default();
    println!(
        "theta* = [{:.4}, {:.4}, {:.4}], J(theta*) = {:.5} (minimum 0 at [0.045, 0.55, 1.15])",
        best[0],
        best[1],
        best[2],
        cost(best)
    );
    Ok(())
}
