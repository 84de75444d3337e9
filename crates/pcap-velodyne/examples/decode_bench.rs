//! Times the library decode of a capture: `decode_bench FILE [RUNS] [columns|scans|cloud]`.
//!
//! `columns` streams [`pcap_velodyne::Scans::open_columns`] (one rotation at a time in
//! [`pcap_velodyne::PointColumns`], bounded memory; the default), `scans` the same as
//! `Vec<Point>`; `cloud` builds the whole [`pointcloud::PointCloud`] with [`pcap_velodyne::decode_file`].
//! Prints one JSON object: points, frames, per-run seconds, median seconds and points/s.
//! Single-threaded (the decoder uses one thread).
use std::time::Instant;

/// CPU time of this thread [s] (Linux `/proc/thread-self/schedstat`, ns), NaN elsewhere. The
/// machine is shared: CPU time is steadier than wall time when other jobs compete for cores.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: decode_bench FILE [RUNS] [columns|scans|cloud]");
        std::process::exit(2);
    };
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mode = args.get(3).map_or("columns", String::as_str);
    let path = std::path::Path::new(path);
    let cfg = pcap_velodyne::DecodeConfig::default();
    let mut secs = Vec::new();
    let mut cpu = Vec::new();
    let (mut points, mut frames) = (0u64, 0u64);
    for _ in 0..runs {
        let t = Instant::now();
        let c0 = thread_cpu_s();
        let result = match mode {
            "columns" => (|| {
                let mut scans = pcap_velodyne::Scans::open_columns(path, &cfg)?;
                let mut n = 0u64;
                for s in &mut scans {
                    let s = s?;
                    n += s.points.len() as u64;
                    std::hint::black_box(&s);
                }
                Ok((n, scans.summary().frames))
            })(),
            "cloud" => pcap_velodyne::decode_file(path, &cfg).map(|d| {
                std::hint::black_box(&d.cloud);
                (d.cloud.len() as u64, d.summary.frames)
            }),
            _ => (|| {
                let mut scans = pcap_velodyne::Scans::open(path, &cfg)?;
                let mut n = 0u64;
                for s in &mut scans {
                    let s = s?;
                    n += s.points.len() as u64;
                    std::hint::black_box(&s);
                }
                Ok((n, scans.summary().frames))
            })(),
        };
        match result {
            Ok((p, f)) => (points, frames) = (p, f),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
        secs.push(t.elapsed().as_secs_f64());
        cpu.push(thread_cpu_s() - c0);
    }
    let (median, median_cpu) = (median(&secs), median(&cpu));
    println!(
        "{}",
        serde_json::json!({
            "file": path.display().to_string(),
            "mode": mode,
            "points": points,
            "frames": frames,
            "runs_s": secs,
            "median_s": median,
            "points_per_s": points as f64 / median,
            "cpu_s": cpu,
            "median_cpu_s": median_cpu,
            "points_per_cpu_s": points as f64 / median_cpu,
        })
    );
}
