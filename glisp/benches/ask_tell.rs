//! Cost of one `ask` + `tell` (criterion): an active iteration and a recalibrating one on the
//! paper's 3-D problem (N = 15, N̄ = 6), and an active one with 40 samples (Hartman-3 budget).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use glis::{Answer, Bounds, Glisp, Preference, Settings};

fn f(t: &[f64]) -> f64 {
    let u = (t[0] - 0.045) / 0.04;
    let v = (t[1] - 0.55) / 0.2;
    let w = (t[2] - 1.15) / 0.25;
    u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w
}

fn answer(q: &glis::Query) -> Answer {
    Answer::new(Preference::from_values(
        f(&q.candidate),
        f(&q.incumbent),
        1e-4,
    ))
}

/// An optimiser state (JSON) with `samples` answered samples.
fn prepared(budget: usize, initial: usize, samples: usize) -> String {
    let b = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5]).unwrap();
    let s = Settings {
        budget,
        initial: Some(initial),
        ..Default::default()
    };
    let mut g = Glisp::new(b, s).unwrap();
    while g.samples().len() < samples {
        let q = g.ask().unwrap();
        g.tell(answer(&q)).unwrap();
    }
    g.to_json().unwrap()
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("active ask+tell, paper 3-D, 9 samples", prepared(15, 6, 9)),
        (
            "recalibrating ask+tell, paper 3-D, 12 samples",
            prepared(15, 6, 12),
        ),
        ("active ask+tell, 3-D, 40 samples", prepared(50, 15, 40)),
    ];
    for (name, json) in cases {
        c.bench_function(name, |bch| {
            bch.iter_batched(
                || Glisp::from_json(&json).unwrap(),
                |mut g| {
                    let q = g.ask().unwrap();
                    g.tell(answer(&q)).unwrap();
                    g
                },
                BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
