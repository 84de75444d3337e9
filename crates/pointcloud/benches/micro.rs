//! Criterion micro-benchmarks of the cloud formats and column operations on the shared orchard
//! row generator (`crates/cluster/benches/scene`, the row the cluster benchmarks use: 2 trees,
//! ~300k points with reflectance and labels): write + read of binary PLY, LAS 1.4, NPY and MAT,
//! chunked reading, `concat` and `filter`.
//!
//! `cargo bench -p pointcloud --bench micro` (`benches/io.rs` gives M points/s at 2M points).

#[path = "../../cluster/benches/scene/mod.rs"]
mod scene;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use pointcloud::PointCloud;
use pointcloud::io::{self, Format};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let s = scene::generate(&scene::SceneConfig {
        trees: 2,
        target_points: 300_000,
        ..Default::default()
    });
    let cloud = s.cloud;
    let n = cloud.len();
    let dir = tempfile::tempdir().expect("temp dir");
    let mut g = c.benchmark_group("pointcloud");
    g.throughput(Throughput::Elements(n as u64));
    for (name, format) in [
        ("ply", Format::Ply),
        ("las", Format::Las),
        ("npy", Format::Npy),
        ("mat", Format::Mat),
    ] {
        let path = dir.path().join(format!("row.{name}"));
        g.bench_function(format!("write_{name}_300k"), |b| {
            b.iter(|| io::write(&path, black_box(&cloud), Some(format)).expect("writes"))
        });
        io::write(&path, &cloud, Some(format)).expect("writes");
        g.bench_function(format!("read_{name}_300k"), |b| {
            b.iter(|| io::read(black_box(&path), Some(format)).expect("reads"))
        });
    }
    let ply = dir.path().join("row.ply");
    g.bench_function("read_ply_chunks_64k_300k", |b| {
        b.iter(|| {
            let mut r = io::open_reader(&ply, None).expect("opens");
            let mut total = 0;
            loop {
                let chunk = r.read_chunk(1 << 16).expect("reads");
                if chunk.is_empty() {
                    break total;
                }
                total += chunk.len();
            }
        })
    });
    let mask: Vec<bool> = cloud
        .reflectance
        .as_deref()
        .expect("reflectance")
        .iter()
        .map(|&r| r >= 60.0)
        .collect();
    g.bench_function("filter_300k", |b| b.iter(|| cloud.filter(black_box(&mask))));
    let (left, right) = (
        cloud.select(&(0..n / 2).collect::<Vec<_>>()),
        cloud.select(&(n / 2..n).collect::<Vec<_>>()),
    );
    g.bench_function("concat_2x150k", |b| {
        b.iter_batched(
            || [left.clone(), right.clone()],
            |parts| PointCloud::concat(black_box(&parts), Some(&[0, 1])).expect("concat"),
            BatchSize::LargeInput,
        )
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
