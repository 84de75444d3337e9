//! Criterion micro-benchmarks of the detection stages on the shared generators: the synthetic
//! orchard row of `scene/mod.rs` (the same generator as `benches/pipeline.rs` and the crate's
//! tests; here 2 trees, ~300k points) and its two-touching-apples K-means case.
//!
//! `cargo bench -p cluster --bench micro`. The side-by-side numbers against scikit-learn and
//! Open3D, at 1.5M-5M points, are `benches/pipeline.rs` and BENCHMARKS.md.

#[path = "scene/mod.rs"]
mod scene;

use cluster::dbscan::{DbscanConfig, dbscan_full};
use cluster::features::{FeatureConfig, compute_features_with};
use cluster::filter::{FilterConfig, reflectance_mask};
use cluster::kmeans::kmeans;
use cluster::pipeline::{DetectConfig, detect};
use cluster::sor::{SorConfig, sor_full};
use cluster::sphere::{SphereConfig, fit_sphere_with};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let s = scene::generate(&scene::SceneConfig {
        trees: 2,
        target_points: 300_000,
        ..Default::default()
    });
    let cloud = &s.cloud;
    let refl = cloud.reflectance.as_deref().expect("reflectance");
    let mask = reflectance_mask(refl, &FilterConfig::default());
    let filtered: Vec<[f32; 3]> = cloud
        .xyz
        .iter()
        .zip(&mask)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let pair = scene::apple_pair();
    let pair_refl = vec![66.0f32; pair.len()];
    let apple: Vec<[f64; 3]> = pair[..250].to_vec();

    let mut g = c.benchmark_group("cluster");
    g.throughput(Throughput::Elements(cloud.len() as u64));
    g.bench_function("reflectance_mask_300k", |b| {
        b.iter(|| reflectance_mask(black_box(refl), &FilterConfig::default()))
    });
    g.bench_function("dbscan_unfiltered_300k", |b| {
        b.iter(|| dbscan_full(black_box(&cloud.xyz), &DbscanConfig::default()))
    });
    g.bench_function("detect_pipeline_300k", |b| {
        b.iter(|| detect(black_box(cloud), &DetectConfig::default(), None).expect("detects"))
    });
    g.throughput(Throughput::Elements(filtered.len() as u64));
    g.bench_function("sor_filtered", |b| {
        b.iter(|| sor_full(black_box(&filtered), &SorConfig::default()))
    });
    g.bench_function("dbscan_filtered", |b| {
        b.iter(|| dbscan_full(black_box(&filtered), &DbscanConfig::default()))
    });
    g.throughput(Throughput::Elements(pair.len() as u64));
    for k in 2..=4 {
        g.bench_function(format!("kmeans_apple_pair_k{k}"), |b| {
            b.iter(|| kmeans(black_box(&pair), k, 1))
        });
    }
    g.bench_function("features_apple_pair", |b| {
        b.iter(|| compute_features_with(black_box(&pair), &pair_refl, &FeatureConfig::default()))
    });
    g.throughput(Throughput::Elements(apple.len() as u64));
    g.bench_function("sphere_fit_one_apple", |b| {
        b.iter(|| fit_sphere_with(black_box(&apple), &SphereConfig::default()))
    });
    g.finish();
}

criterion_group! {
    name = micro;
    config = Criterion::default()
        .sample_size(20)
        .measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(micro);
