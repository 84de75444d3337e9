//! Criterion micro-benchmarks of the simulator on its own scene generator (`Scene::generate` on a
//! one-tree row, the configuration of the crate's camera tests at a larger size): scene
//! generation, the BVH build, the VLP-16 scanner's packets, one photo rendered in full and as
//! labels only (the `--masks-only` path), and the fruit footprints of a photo.
//!
//! `cargo bench -p sim --bench micro`. Whole-orchard render and scan timings are in
//! `benches/sim/` (results files there).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sim::bvh::Bvh;
use sim::mtls::{PassPlan, PassSpec, Scanner};
use sim::render::{
    PixelCones, View, World, fruit_footprints, pixel_directions, render, render_labels,
};
use sim::rng::Stream;
use sim::{Scene, SimConfig};
use std::hint::black_box;
use std::sync::Arc;

fn config() -> SimConfig {
    let mut c = SimConfig::default();
    c.scene.trees = 1;
    c.cameras.width = 640;
    c.cameras.height = 427;
    c
}

fn benches(c: &mut Criterion) {
    let cfg = config();
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    g.bench_function("scene_generate_1_tree", |b| {
        b.iter(|| Scene::generate(black_box(&cfg)))
    });
    let scene = Scene::generate(&cfg);
    let prims = scene.prims_for(None);
    g.throughput(Throughput::Elements(prims.len() as u64));
    g.bench_function("bvh_build_1_tree", |b| {
        b.iter(|| Bvh::build(black_box(prims.clone())))
    });
    let bvh = Bvh::build(prims);

    // 1000 VLP-16 data packets (384 laser firings each) from the middle of pass h1-e.
    let plan = PassPlan::new(&scene, PassSpec::parse("h1-e").expect("pass"), 1.7e9).expect("plan");
    let scanner = Scanner::new(&scene, &bvh, &plan);
    let first = plan.packets / 2;
    g.throughput(Throughput::Elements(1000));
    g.bench_function("scanner_1000_packets", |b| {
        b.iter(|| {
            (first..first + 1000)
                .map(|k| scanner.packet(k).index)
                .sum::<u64>()
        })
    });

    // One photo of the rig facing the tree (the middle position, pitch 0°).
    let world = World::new(&scene);
    let photos = sim::photos::photo_set(&scene).expect("photo set");
    let photo = &photos[photos.len() / 4];
    let intr = sim::photos::intrinsics(&cfg.cameras).expect("intrinsics");
    let (w, h) = (cfg.cameras.width, cfg.cameras.height);
    let dirs = Arc::new(pixel_directions(&intr, w, h));
    let view = View::new(&scene, photo.camera.clone(), dirs.clone()).expect("view");
    let cones = PixelCones::new(&dirs, w, h);
    g.throughput(Throughput::Elements(u64::from(w * h)));
    g.bench_function("render_photo_640x427", |b| {
        b.iter(|| render(&world, black_box(&view), Stream::Camera, 0))
    });
    g.bench_function("render_labels_photo_640x427", |b| {
        b.iter(|| render_labels(&world, black_box(&view), &cones).expect("renders"))
    });
    g.bench_function("fruit_footprints_photo_640x427", |b| {
        b.iter(|| fruit_footprints(&world, black_box(&view)))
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
