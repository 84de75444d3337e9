//! Criterion micro-benchmarks of the photo path on the crate's shared scene generator
//! (`project::scene`, the spheres-before-a-wall scene of the multi-view tests): camera
//! projection and back-projection, the P7 multi-view projection (paper and reference variants),
//! instance-mask PNG write/read (full and as runs), the P7 tiling cut + stitch of a full-size
//! 5184 × 3456 mask, and the visibility DBSCAN of one candidate.
//!
//! `cargo bench -p project --bench micro`. The 582-photo side-by-side against the numpy
//! implementation is `benches/project/` (README and results files there).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use project::mask::{MemoryMasks, read_png, write_png};
use project::multiview::{ProjectConfig, project_masks};
use project::run_mask::read_png_runs;
use project::scene::{self, SceneConfig};
use project::small_dbscan::small_dbscan;
use project::tile::{TilingConfig, cut_mask, stitch_masks};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    // 60 apples before a wall, 20 photos of 1280 × 960: ~150k points.
    let s = scene::build(&SceneConfig {
        nx: 12,
        nz: 5,
        n_cameras: 20,
        width: 1280,
        height: 960,
        ..Default::default()
    })
    .expect("scene");
    let mut masks = MemoryMasks::default();
    for cam in &s.cameras {
        masks
            .masks
            .insert(cam.stem().to_string(), s.render_mask(cam, &|_| true));
    }
    let n = s.cloud.len();
    let pts = s.cloud.positions();
    let cam = &s.cameras[s.cameras.len() / 2];

    let mut g = c.benchmark_group("project");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function(format!("camera_project_{}k", n / 1000), |b| {
        b.iter(|| {
            black_box(&pts)
                .iter()
                .filter_map(|p| cam.project(*p))
                .count()
        })
    });
    let pixels: Vec<[f64; 2]> = (0..100_000)
        .map(|k| {
            [
                (k % 1280) as f64 + 0.5,
                ((k / 1280) * 12 % 960) as f64 + 0.5,
            ]
        })
        .collect();
    g.throughput(Throughput::Elements(pixels.len() as u64));
    g.bench_function("camera_ray_100k", |b| {
        b.iter(|| {
            black_box(&pixels)
                .iter()
                .filter_map(|p| cam.ray(*p))
                .count()
        })
    });
    g.throughput(Throughput::Elements(s.cameras.len() as u64));
    for (name, cfg) in [
        ("paper", ProjectConfig::paper()),
        ("reference", ProjectConfig::reference()),
    ] {
        g.bench_function(format!("project_masks_{name}_20_photos"), |b| {
            b.iter(|| {
                project_masks(&s.cloud, &s.cameras, &masks, &cfg, None, &|_| {}).expect("projects")
            })
        });
    }

    // One full-size (5184 × 3456) mask of the same scene: PNG, runs, the P7 tiling.
    let big = scene::build(&SceneConfig {
        nx: 12,
        nz: 5,
        n_cameras: 1,
        width: 5184,
        height: 3456,
        ..Default::default()
    })
    .expect("scene");
    let mask = big.render_mask(&big.cameras[0], &|_| true);
    let dir = tempfile::tempdir().expect("temp dir");
    let png = dir.path().join("IMG_0000.png");
    g.throughput(Throughput::Elements(mask.labels.len() as u64));
    g.bench_function("mask_png_write_5184x3456", |b| {
        b.iter(|| write_png(&png, black_box(&mask)).expect("writes"))
    });
    write_png(&png, &mask).expect("writes");
    g.bench_function("mask_png_read_5184x3456", |b| {
        b.iter(|| read_png(black_box(&png)).expect("reads"))
    });
    g.bench_function("mask_png_read_runs_5184x3456", |b| {
        b.iter(|| read_png_runs(black_box(&png)).expect("reads"))
    });
    let tiling = TilingConfig::p7();
    let tiles = tiling.tiles(mask.width, mask.height).expect("tiles");
    g.bench_function("tile_cut_stitch_p7_5184x3456", |b| {
        b.iter(|| {
            let cut = cut_mask(black_box(&mask), &tiles);
            let pairs: Vec<_> = tiles.iter().copied().zip(cut).collect();
            stitch_masks(&pairs, mask.width, mask.height, tiling.merge_threshold).expect("stitches")
        })
    });

    // The visibility rule's DBSCAN on one candidate: the points of one apple and the wall
    // behind it.
    let candidate: Vec<[f32; 3]> = pts
        .iter()
        .filter(|p| p[0].abs() < 0.12 && (p[2] - 1.3).abs() < 0.12)
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    g.throughput(Throughput::Elements(candidate.len() as u64));
    let paper = ProjectConfig::paper();
    let vis = cluster::dbscan::DbscanConfig {
        eps: paper.dbscan_eps,
        min_samples: paper.dbscan_min_samples,
    };
    g.bench_function("visibility_dbscan_one_candidate", |b| {
        b.iter(|| small_dbscan(black_box(&candidate), &vis))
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
