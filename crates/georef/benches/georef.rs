//! Georeferencing throughput (decode excluded): a synthetic 10 Hz VLP-16-like capture of
//! `GEOREF_BENCH_POINTS` points (default 20 M) on a 20 Hz track, per-point and per-chunk
//! interpolation, blocks of `stream_chunk_points`. Prints points/s per run and the median.
//!
//! `cargo bench -p georef --bench georef` (threads: `RAYON_NUM_THREADS`).

#[path = "gen/mod.rs"]
mod generator;

use georef::{GeorefConfig, Georeferencer, Interpolation};
use std::time::Instant;

/// CPU time of this process (user + system) [s], from /proc/self/stat (Linux; 0 elsewhere): on a
/// shared machine, points per CPU-second is the meaningful rate.
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // fields 14 and 15 of the file (utime, stime) are 12 and 13 after the command name
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let n: usize = std::env::var("GEOREF_BENCH_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000_000);
    let (cloud, track, report) = generator::capture(n);
    let span = georef::time_span(&cloud).unwrap();
    println!(
        "georef bench: {n} points, {} threads",
        rayon::current_num_threads()
    );
    for mode in [Interpolation::Point, Interpolation::Chunk] {
        let cfg = GeorefConfig {
            interpolation: mode,
            ..Default::default()
        };
        // Pre-cut blocks, as a streaming reader would hand them over.
        let blocks = generator::blocks(&cloud, cfg.stream_chunk_points);
        let mut rates = Vec::new();
        let mut cpu_rates = Vec::new();
        for _ in 0..5 {
            let mut g = Georeferencer::new(track.clone(), report.clone(), span, &cfg).unwrap();
            let t = Instant::now();
            let c0 = cpu_s();
            let mut out = 0usize;
            for b in &blocks {
                out += g.process(b).unwrap().len();
            }
            out += g.finish().unwrap().len();
            let dt = t.elapsed().as_secs_f64();
            rates.push(n as f64 / dt);
            cpu_rates.push(n as f64 / (cpu_s() - c0).max(1e-3));
            std::hint::black_box(out);
        }
        rates.sort_by(f64::total_cmp);
        cpu_rates.sort_by(f64::total_cmp);
        println!(
            "{mode:?}: median {:.1} M points/s (runs: {})",
            rates[rates.len() / 2] / 1e6,
            rates
                .iter()
                .map(|r| format!("{:.1}", r / 1e6))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "{mode:?}: median {:.1} M points per CPU-second (2 uncontended cores ≈ {:.1} M points/s)",
            cpu_rates[2] / 1e6,
            2.0 * cpu_rates[2] / 1e6
        );
    }
}
