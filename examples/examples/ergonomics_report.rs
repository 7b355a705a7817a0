//! Ergonomics metrics of a small synthetic study with `ergo-metrics`: per participant ξ, λ_x
//! (exact 2-means of the optimised x) and λ_z, the batch report as JSON, and questionnaire
//! trends with a missing answer.
//!
//! `cargo run -p copaint-examples --example ergonomics_report`
//!
//! The hand traces are made up here (30 Hz, seeded): in the static test the hand sweeps the
//! whole piece; in the optimised one it stays in two smaller regions while the robot turns
//! the piece, and lower.

use ergo_metrics::{
    question_trends, Answer, HandSample, Participant, Settings, StudyReport, Subject,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 20 s hand trace: x over `±sweep` (or two groups at `±split`), z around `z_m`.
fn trace(
    rng: &mut ChaCha8Rng,
    sweep: f64,
    split: Option<f64>,
    z_m: f64,
    z_sd: f64,
) -> Vec<HandSample> {
    (0..600)
        .map(|i| {
            let t = f64::from(i) / 30.0;
            let noise = |rng: &mut ChaCha8Rng, sd: f64| {
                (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * sd
            };
            let x = match split {
                Some(c) => (if t < 10.0 { -c } else { c }) + noise(rng, 0.06),
                None => sweep * (t * 0.6).sin() + noise(rng, 0.02),
            };
            HandSample::new(t, [x, 0.55, z_m + noise(rng, z_sd)])
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let people: Vec<Participant> = [("P1", 1.80, 1.42), ("P2", 1.65, 1.20), ("P3", 1.92, 1.55)]
        .into_iter()
        .map(|(id, height_m, z)| Participant {
            id: id.into(),
            subject: Subject::new(height_m),
            static_samples: trace(&mut rng, 0.35, None, z, 0.25),
            optimized_samples: trace(&mut rng, 0.0, Some(0.17), z - 0.15, 0.12),
        })
        .collect();
    let study = StudyReport::compute(&people, &Settings::default())?;
    println!("id   lambda_x  lambda_z  xi_opt max  lateral  overhead");
    for p in &study.participants {
        let r = &p.report;
        println!(
            "{:<4} {:>7.1} % {:>7.1} %  {:>9.3}  {:<8} {}",
            p.id,
            100.0 * r.lambda_x,
            100.0 * r.lambda_z,
            r.xi.optimized.max,
            r.lateral_improved,
            r.overhead_improved
        );
        assert!(r.lambda_x <= 1.0 && r.lambda_z <= 1.0);
    }
    println!(
        "mean lambda_x {:.1} %, mean lambda_z {:.1} % (sigma: ddof = {})",
        100.0 * study.summary.lambda_x.mean,
        100.0 * study.summary.lambda_z.mean,
        study.ddof
    );

    // Questionnaire: Q1..Q3 after two iterations; P3 skipped Q2 in the second.
    let mut answers = Vec::new();
    for (p, scores) in [
        ("P1", [[3, 2, 3], [4, 4, 5]]),
        ("P2", [[2, 3, 2], [4, 5, 4]]),
        ("P3", [[3, 3, 3], [5, 0, 5]]),
    ] {
        for (k, row) in scores.iter().enumerate() {
            for (q, &s) in row.iter().enumerate() {
                let score = (s > 0).then_some(s);
                answers.push(Answer {
                    participant: p.into(),
                    iteration: k,
                    question: q,
                    score,
                });
            }
        }
    }
    let trends = question_trends(&answers, 3, 2)?;
    for (q, row) in trends.points.iter().enumerate() {
        let cells: Vec<String> = row
            .iter()
            .map(|p| match (p.mean, p.sem) {
                (Some(m), Some(s)) => format!("{m:.2} ± {s:.2} (n = {})", p.answered),
                (Some(m), None) => format!("{m:.2} (n = {})", p.answered),
                _ => "no answers".into(),
            })
            .collect();
        println!("Q{}: {}", q + 1, cells.join("  ->  "));
    }
    println!(
        "\n{}",
        serde_json::to_string_pretty(&study.participants[0].report)?
    );
    Ok(())
}
