//! Times exact 2-means on the raw little-endian f64 values of a file, for the side-by-side
//! comparison with the Python reference implementations (`benches/compare.py` runs it on the
//! same data in the same session).
//!
//! `cargo run --release -p ergo-metrics --example time_kmeans -- DATA.f64 [REPEATS]`
//! prints one JSON line: `{"n":…, "best_s":…, "median_s":…, "wcss":…, "sizes":[…]}`.

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: time_kmeans DATA.f64 [REPEATS]")?;
    let repeats: usize = args.next().map(|r| r.parse()).transpose()?.unwrap_or(7);
    let bytes = std::fs::read(&path)?;
    if bytes.len() % 8 != 0 {
        return Err(format!("{path}: {} bytes is not a whole number of f64", bytes.len()).into());
    }
    let x: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            f64::from_le_bytes(b)
        })
        .collect();
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let c = ergo_metrics::two_means(&x)?;
        times.push(t0.elapsed().as_secs_f64());
        last = Some(c);
    }
    times.sort_by(f64::total_cmp);
    let c = last.ok_or("no run")?;
    println!(
        "{{\"n\":{},\"best_s\":{},\"median_s\":{},\"wcss\":{},\"sizes\":[{},{}]}}",
        x.len(),
        times[0],
        times[times.len() / 2],
        c.wcss,
        c.clusters[0].size,
        c.clusters[1].size
    );
    Ok(())
}
