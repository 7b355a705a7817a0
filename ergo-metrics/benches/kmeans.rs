//! Criterion benchmarks: exact 1-D 2-means, Ckmeans with k = 2, and the full λ_x/λ_z report,
//! on 10³, 10⁵ and 10⁶ samples of two-group hand x data.
//!
//! `cargo bench -p ergo-metrics --bench kmeans`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use ergo_metrics::{ckmeans, two_means, HandSample, Report, Settings, Subject};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two groups of hand x (m) around ±0.2 m, roughly Gaussian (sum of 4 uniforms).
fn hand_x(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..n)
        .map(|_| {
            let c = if rng.random::<bool>() { -0.2 } else { 0.2 };
            c + (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * 0.05
        })
        .collect()
}

fn samples(n: usize, spread: f64, rng: &mut ChaCha8Rng) -> Vec<HandSample> {
    hand_x(n, rng)
        .into_iter()
        .enumerate()
        .map(|(i, x)| {
            let z = 1.2 + spread * (rng.random::<f64>() - 0.5);
            HandSample::new(i as f64 / 30.0, [x * spread * 4.0, 0.6, z])
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut g = c.benchmark_group("two_means");
    for n in [1_000usize, 100_000, 1_000_000] {
        let x = hand_x(n, &mut rng);
        if n >= 1_000_000 {
            g.sample_size(20);
        }
        g.bench_with_input(BenchmarkId::from_parameter(n), &x, |b, x| {
            b.iter(|| two_means(black_box(x)))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("ckmeans_k2");
    for n in [1_000usize, 100_000, 1_000_000] {
        let x = hand_x(n, &mut rng);
        if n >= 1_000_000 {
            g.sample_size(10);
        }
        g.bench_with_input(BenchmarkId::from_parameter(n), &x, |b, x| {
            b.iter(|| ckmeans(black_box(x), 2))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("report");
    let subject = Subject::new(1.8);
    for n in [1_000usize, 100_000, 1_000_000] {
        let s = samples(n, 0.3, &mut rng);
        let o = samples(n, 0.1, &mut rng);
        if n >= 1_000_000 {
            g.sample_size(10);
        }
        g.bench_with_input(BenchmarkId::from_parameter(n), &(s, o), |b, (s, o)| {
            b.iter(|| Report::compute(black_box(s), black_box(o), &subject, &Settings::default()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
