//! Cameras, renders, segmenter and RGB-D of the simulator: the photo rig's geometry, truth masks
//! against projected fruit centres, the segmenter's error kinds, determinism across thread
//! counts, and the Kinect range/intensity model against hand-computed values.

use pointcloud::label;
use sim::bvh::Prim;
use sim::config::SegmenterConfig;
use sim::geometry::Shape;
use sim::render::{View, World, fruit_footprints, label_areas, pixel_directions, render};
use sim::rng::{Stream, stream};
use sim::scene::{Fruit, Material, Object};
use sim::segmenter::{DetectionKind, segment};
use sim::vec3::V3;
use sim::{Scene, SimConfig};
use std::sync::Arc;

fn small_cfg() -> SimConfig {
    let mut c = SimConfig::default();
    c.scene.trees = 1;
    c.scene.fruit.counts = vec![60];
    c.scene.canopy.leaves_per_tree = 3000;
    c.cameras.width = 240;
    c.cameras.height = 160;
    c.cameras.spacing_m = 0.5;
    c.cameras.pitches_deg = vec![-10.0, 15.0];
    c
}

#[test]
fn photo_rig_follows_fuji_sfm() {
    let mut cfg = SimConfig::default();
    cfg.scene.trees = 2;
    let scene = Scene::generate(&cfg);
    let photos = sim::photos::photo_set(&scene).unwrap();
    let per_side = photos.iter().filter(|p| p.side == 'E').count();
    assert_eq!(per_side * 2, photos.len());
    assert_eq!(per_side % 6, 0, "6 pitches per position");
    let o = cfg.scene.utm_origin;
    let east: Vec<_> = photos
        .iter()
        .filter(|p| p.side == 'E' && p.pitch == 3)
        .collect();
    for w in east.windows(2) {
        let (a, b) = (w[0].camera.center(), w[1].camera.center());
        assert!((b[1] - a[1] - 0.22).abs() < 1e-6, "0.22 m along the row");
        assert!((a[0] - o[0] - 3.0).abs() < 1e-6, "3 m from the row");
        assert!((a[2] - o[2] - 1.6).abs() < 1e-6);
    }
    assert_eq!(photos[0].stem, "E_0001_p1");
    assert_eq!(photos[0].camera.image_name, "E_0001_p1.png");
    // Canon EOS 60D, 18 mm at APS-C: f = 18 / 22.3 · width; barrel distortion.
    let c = &photos[0].camera;
    assert_eq!(c.intrinsics.model, project::CameraModel::SimpleRadial);
    assert!((c.intrinsics.params[0] - 18.0 / 22.3 * 640.0).abs() < 1e-9);
    // Pitch 3 (0°) looks straight across the row: the fruit-free centre of the row projects
    // to the image centre column.
    let p = &east[3].camera;
    let cc = p.center();
    let px = p.project([cc[0] - 3.0, cc[1], cc[2]]).unwrap();
    assert!(
        (px[0] - 320.0).abs() < 1e-4 && (px[1] - 213.5).abs() < 1e-4,
        "{px:?}"
    );
    // Full resolution scales the focal length.
    cfg.cameras.width = 5184;
    cfg.cameras.height = 3456;
    let i = sim::photos::intrinsics(&cfg.cameras).unwrap();
    assert!((i.params[0] - 18.0 / 22.3 * 5184.0).abs() < 1e-9);
}

/// Renders every photo of a 1-tree scene once: fruit centres projected by the written camera
/// model land on the fruit in the truth mask when the fruit is (nearly) unoccluded, footprints
/// bound the visible areas, and the error-free segmenter reproduces the truth.
#[test]
fn truth_masks_agree_with_projected_centres_and_segmenter_errors_behave() {
    let cfg = small_cfg();
    let scene = Scene::generate(&cfg);
    let world = World::new(&scene);
    let photos = sim::photos::photo_set(&scene).unwrap();
    let intr = sim::photos::intrinsics(&cfg.cameras).unwrap();
    let dirs = Arc::new(pixel_directions(&intr, 240, 160));
    let mut checked = 0;
    let mut errors = SegmenterConfig {
        miss_rate: 0.0,
        miss_occluded: 0.0,
        min_visible_share: 0.0,
        min_pixels: 1,
        merge_rate: 0.0,
        false_blobs_per_photo: 0.0,
        border_sd: 0.0,
        border_flip: 0.0,
        ..Default::default()
    };
    let (mut merged, mut blobs, mut dets_err, mut dets_exact) = (0, 0, 0, 0);
    for (i, ph) in photos.iter().enumerate() {
        let view = View::new(&scene, ph.camera.clone(), dirs.clone()).unwrap();
        let r = render(&world, &view, Stream::Camera, i as u64);
        let foot = fruit_footprints(&world, &view);
        let vis = label_areas(&r.fruit);
        for &(id, px) in &vis {
            let fp = foot.iter().find(|f| f.0 == id).map_or(0, |f| f.1);
            assert!(px <= fp, "fruit {id}: {px} visible > {fp} footprint");
            if f64::from(px) >= 0.95 * f64::from(fp) && fp >= 20 {
                let f = &scene.fruits[id as usize - 1];
                let uv = ph.camera.project(scene.to_utm(f.center)).unwrap();
                let (c, rr) = (uv[0].floor() as usize, uv[1].floor() as usize);
                assert_eq!(
                    u32::from(r.fruit[rr * 240 + c]),
                    id,
                    "{}: centre of fruit {id} at {uv:?}",
                    ph.stem
                );
                checked += 1;
            }
        }
        // Error-free segmenter = the truth, renumbered.
        let mut rng = stream(1, Stream::Segmenter, i as u64, 0);
        let seg = segment(&world, &view, &r, &foot, intr.params[0], &errors, &mut rng);
        assert_eq!(seg.detections.len(), vis.len());
        assert!(seg.missed.is_empty());
        for d in &seg.detections {
            assert_eq!(d.kind, DetectionKind::Fruit);
            let f = d.fruits[0] as u16;
            let same = r
                .fruit
                .iter()
                .zip(&seg.labels)
                .all(|(&t, &s)| (t == f) == (s == d.id));
            assert!(same, "instance {} is exactly fruit {f}", d.id);
        }
        dets_exact += seg.detections.len();
        // With errors: merges, blobs, misses.
        errors.merge_rate = 1.0;
        errors.false_blobs_per_photo = 2.0;
        errors.miss_rate = 0.2;
        errors.border_sd = 0.1;
        errors.border_flip = 0.2;
        let seg = segment(&world, &view, &r, &foot, intr.params[0], &errors, &mut rng);
        errors = SegmenterConfig {
            merge_rate: 0.0,
            false_blobs_per_photo: 0.0,
            miss_rate: 0.0,
            border_sd: 0.0,
            border_flip: 0.0,
            ..errors
        };
        for d in &seg.detections {
            assert!((0.05..=0.999).contains(&d.score));
            assert_eq!(
                seg.labels.iter().filter(|&&l| l == d.id).count() as u32,
                d.pixels
            );
            match d.kind {
                DetectionKind::Merged => {
                    merged += 1;
                    assert!(d.fruits.len() >= 2)
                }
                DetectionKind::FalseBlob => {
                    blobs += 1;
                    assert!(d.fruits.is_empty())
                }
                DetectionKind::Fruit => assert_eq!(d.fruits.len(), 1),
            }
        }
        dets_err += seg.detections.len();
    }
    assert!(checked >= 20, "only {checked} fruit centres checked");
    assert!(merged > 0 && blobs > 0, "merged {merged}, blobs {blobs}");
    assert!(
        dets_err < dets_exact + blobs,
        "misses and merges remove instances"
    );
}

#[test]
fn renders_do_not_depend_on_the_thread_count() {
    let cfg = small_cfg();
    let scene = Scene::generate(&cfg);
    let world = World::new(&scene);
    let ph = &sim::photos::photo_set(&scene).unwrap()[3];
    let intr = sim::photos::intrinsics(&cfg.cameras).unwrap();
    let dirs = Arc::new(pixel_directions(&intr, 240, 160));
    let view = View::new(&scene, ph.camera.clone(), dirs).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render(&world, &view, Stream::Camera, 3));
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| render(&world, &view, Stream::Camera, 3));
    assert_eq!(one.rgb, three.rgb);
    assert_eq!(one.fruit, three.fruit);
    assert!(one.fruit.iter().any(|&l| l > 0), "some fruit in view");
    // Apples are redder than leaves on average.
    let mean = |want: &dyn Fn(usize) -> bool| {
        let (mut s, mut n) = ([0f64; 3], 0f64);
        for k in 0..one.fruit.len() {
            if want(k) {
                for (c, acc) in s.iter_mut().enumerate() {
                    *acc += f64::from(one.rgb[3 * k + c]);
                }
                n += 1.0;
            }
        }
        s.map(|v| v / n.max(1.0))
    };
    let apple = mean(&|k| one.fruit[k] > 0);
    let leaf = mean(&|k| world.material(one.object[k]) == Some(Material::Leaf));
    assert!(
        apple[0] > apple[1] && leaf[1] > leaf[0],
        "apple {apple:?} leaf {leaf:?}"
    );
}

/// A hand-built scene: a flat wall of ρ = 50 % facing the sensor 2 m away, and a second wall
/// tilted by 60°. Depth, IR intensity and range follow `E = gain·ρ·cos θ / R²` exactly.
#[test]
fn rgbd_range_and_intensity_match_hand_computed_values() {
    let mut cfg = SimConfig::default();
    cfg.rgbd.ir_noise_sd = 0.0;
    cfg.rgbd.depth_noise = [0.0, 0.0];
    cfg.rgbd.min_ir = 0.0;
    cfg.scene.trees = 1;
    cfg.scene.fruit.counts = vec![1];
    // Depth camera at the origin looking +y (the row direction is irrelevant here).
    let wall = |c: V3, n: V3| Prim {
        shape: Shape::Disc {
            c,
            n,
            r: 3.0,
            bend: 0.0,
        },
        object: 0,
    };
    let obj = |rho: f32| Object {
        material: Material::Leaf,
        rho,
        label: label::LEAF,
        tree: 0,
        lobe: 0.0,
    };
    let (s60, c60) = (60f64.to_radians().sin(), 60f64.to_radians().cos());
    let mut tilted = wall(V3::new(0.0, 2.0, 0.0), V3::new(s60, -c60, 0.0));
    tilted.object = 1;
    for (prims, objects) in [
        (
            vec![wall(V3::new(0.0, 2.0, 0.0), V3::new(0.0, -1.0, 0.0))],
            vec![obj(50.0)],
        ),
        (vec![tilted], vec![obj(50.0), obj(80.0)]),
    ] {
        let scene = Scene {
            config: cfg.clone(),
            trees: Vec::new(),
            fruits: vec![Fruit {
                id: 1,
                tree: 0,
                center: V3::new(50.0, 50.0, 50.0),
                radius: 0.04,
                group: 1,
            }],
            objects,
            prims,
        };
        let o = cfg.scene.utm_origin;
        let intr = project::Intrinsics::pinhole(365.0, 365.0, 256.0, 212.0);
        let cam = project::Camera::look_at(
            "d.png",
            512,
            424,
            intr.clone(),
            [o[0], o[1], o[2] + 10.0],
            [o[0], o[1] + 1.0, o[2] + 10.0],
            [0.0, 0.0, 1.0],
        )
        .unwrap();
        // Lift the walls to the camera height.
        let mut scene = scene;
        for p in &mut scene.prims {
            if let Shape::Disc { c, .. } = &mut p.shape {
                c.z += 10.0;
            }
        }
        let world2 = World::new(&scene);
        let dirs = Arc::new(pixel_directions(&intr, 512, 424));
        let view = View::new(&scene, cam, dirs).unwrap();
        let f = sim::rgbd::depth_frame(&world2, &view, 0);
        let tilted = scene.objects.len() == 2;
        let rho = f64::from(scene.objects[usize::from(tilted)].rho) / 100.0;
        for (col, row) in [(256u32, 212u32), (0, 0), (100, 300), (0, 423), (200, 50)] {
            let k = (row * 512 + col) as usize;
            // The pixel's ray (x right, y down, z forward) in the camera frame.
            let (x, y) = (
                (col as f64 + 0.5 - 256.0) / 365.0,
                (row as f64 + 0.5 - 212.0) / 365.0,
            );
            let d = V3::new(x, y, 1.0).normalize();
            // World: camera x = east (+x), camera z = +y (north), camera y = down (−z).
            let dw = V3::new(d.x, d.z, -d.y);
            let n = if tilted {
                V3::new(s60, -c60, 0.0)
            } else {
                V3::new(0.0, -1.0, 0.0)
            };
            // Plane through (0, 2, ·) with normal n: t = ((0,2,0)·n) / (d·n).
            let t = (2.0 * n.y) / dw.dot(n);
            let z = t * d.z;
            let cos = dw.dot(n).abs();
            let e = 30_000.0 * rho * cos / (t * t);
            assert!(
                (f.ir[k] - e).abs() < 1e-6 * e,
                "pixel ({col}, {row}): E {} vs {e}",
                f.ir[k]
            );
            assert!(
                (f.depth_m[k] - z).abs() < 1e-6,
                "depth {} vs {z}",
                f.depth_m[k]
            );
            assert_eq!(f.depth_mm[k], (z * 1000.0).round() as u16);
            // S = E·R² = gain·ρ·cos θ: the range correction of P6.
            let s = f.ir[k] * t * t;
            assert!((s - 30_000.0 * rho * cos).abs() < 1e-6 * s);
        }
        if !tilted {
            // Facing wall, centre pixel: R ≈ 2 m, E ≈ 30000·0.5/4 = 3750 counts.
            assert!((f.ir[212 * 512 + 256] - 3750.0).abs() < 0.1);
            assert_eq!(f.depth_mm[212 * 512 + 256], 2000);
        }
    }
    assert_eq!(
        sim::rgbd::ir_intensity(&cfg.rgbd, 100.0, 1.0, 1.0),
        30_000.0
    );
    assert_eq!(sim::rgbd::ir_intensity(&cfg.rgbd, 50.0, 0.5, 2.0), 1875.0);
}

/// The labels-only render of the masks-only photo stage: its fruit labels equal the full
/// render's at every pixel of every photo, it traces fewer primary rays, and every pixel's
/// surface (stored or traced on demand) is the full render's nearest surface.
#[test]
fn labels_only_render_equals_the_full_render() {
    let cfg = small_cfg();
    let scene = Scene::generate(&cfg);
    let world = World::new(&scene);
    let photos = sim::photos::photo_set(&scene).unwrap();
    let intr = sim::photos::intrinsics(&cfg.cameras).unwrap();
    let dirs = Arc::new(pixel_directions(&intr, 240, 160));
    let cones = sim::render::PixelCones::new(&dirs, 240, 160);
    let (mut traced, mut total, mut fruit_px) = (0usize, 0usize, 0usize);
    for (i, ph) in photos.iter().enumerate() {
        let view = View::new(&scene, ph.camera.clone(), dirs.clone()).unwrap();
        let full = render(&world, &view, Stream::Camera, i as u64);
        let lab = sim::render::render_labels(&world, &view, &cones).unwrap();
        assert!(lab.labels_only() && lab.rgb.is_empty());
        assert!(lab.fruit == full.fruit, "{}: fruit labels differ", ph.stem);
        fruit_px += full.fruit.iter().filter(|&&f| f > 0).count();
        for k in 0..full.object.len() {
            let (o, t) = lab.surface(&world, &view, k);
            assert_eq!(o, full.object[k], "{} pixel {k}: object", ph.stem);
            assert!(
                t == full.t[k] || (t.is_infinite() && full.t[k].is_infinite()),
                "{} pixel {k}: range {t} vs {}",
                ph.stem,
                full.t[k]
            );
            if lab.object[k] != sim::render::UNTRACED {
                traced += 1;
            }
        }
        total += full.object.len();
    }
    assert!(fruit_px > 1000, "{fruit_px} fruit pixels");
    assert!(
        traced < total / 2,
        "labels only traced {traced} of {total} primary rays"
    );
    // A cone set of another size is refused.
    let view = View::new(&scene, photos[0].camera.clone(), dirs.clone()).unwrap();
    let other = sim::render::PixelCones::new(&dirs[..120 * 80], 120, 80);
    assert!(sim::render::render_labels(&world, &view, &other).is_err());
}
