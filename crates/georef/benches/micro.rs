//! Criterion micro-benchmarks of georeferencing on the shared synthetic capture (`gen/mod.rs`,
//! the generator of `georef.rs`; here 1M points): the streaming georeferencer with per-point and
//! per-chunk (reference-code) interpolation, the track's 15-sample smoothing, and one pose lookup.
//!
//! `cargo bench -p georef --bench micro` (`georef.rs` measures M points/s at 20M points).

#[path = "gen/mod.rs"]
mod generator;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use georef::{GeorefConfig, Georeferencer, Interpolation};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let n = 1_000_000;
    let (cloud, track, report) = generator::capture(n);
    let span = georef::time_span(&cloud).expect("timed points");
    let mut g = c.benchmark_group("georef");
    g.throughput(Throughput::Elements(n as u64));
    for (name, mode) in [
        ("point", Interpolation::Point),
        ("chunk", Interpolation::Chunk),
    ] {
        let cfg = GeorefConfig {
            interpolation: mode,
            ..Default::default()
        };
        let blocks = generator::blocks(&cloud, cfg.stream_chunk_points);
        g.bench_function(format!("georeference_1M_{name}"), |b| {
            b.iter(|| {
                let mut geo = Georeferencer::new(track.clone(), report.clone(), span, &cfg)
                    .expect("georeferencer");
                let mut out = 0usize;
                for blk in &blocks {
                    out += geo.process(black_box(blk)).expect("georeferences").len();
                }
                out + geo.finish().expect("finishes").len()
            })
        });
    }
    g.throughput(Throughput::Elements(track.len() as u64));
    g.bench_function("track_smooth_15", |b| {
        b.iter(|| black_box(&track).smoothed(15))
    });
    let t_mid = 0.5 * (track.t[0] + track.t[track.len() - 1]);
    g.throughput(Throughput::Elements(1));
    g.bench_function("track_position_at", |b| {
        b.iter(|| black_box(&track).position_at(black_box(t_mid), 1.0))
    });
    g.finish();
}

criterion_group! {
    name = micro;
    config = Criterion::default()
        .sample_size(10)
        .measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(micro);
