//! The P7 projection on synthetic scenes: spheres in front of a wall, cameras on a line, masks
//! rendered by ray casting the spheres.

use cluster::eval::{EvalConfig, evaluate};
use project::mask::{InstanceMask, MemoryMasks};
use project::multiview::{
    Association, ProjectConfig, ProjectResult, Visibility, default_fp_model, project_masks,
};
use project::scene::{self, Scene, SceneConfig};
use std::collections::BTreeMap;

fn masks(scene: &Scene, keep: &dyn Fn(usize, usize) -> bool) -> MemoryMasks {
    let mut m = MemoryMasks::default();
    for (i, c) in scene.cameras.iter().enumerate() {
        m.masks
            .insert(c.stem().to_string(), scene.render_mask(c, &|k| keep(i, k)));
    }
    m
}

fn run(scene: &Scene, masks: &MemoryMasks, cfg: &ProjectConfig) -> ProjectResult {
    project_masks(&scene.cloud, &scene.cameras, masks, cfg, None, &|_| {}).unwrap()
}

/// Which sphere owns most points of each detection, and that share.
fn owners(scene: &Scene, r: &ProjectResult) -> Vec<(i32, f64)> {
    r.detections
        .iter()
        .map(|d| {
            let mut c: BTreeMap<i32, usize> = BTreeMap::new();
            for &p in &d.point_indices {
                *c.entry(scene.sphere_of_point[p as usize]).or_default() += 1;
            }
            let (&k, &n) = c.iter().max_by_key(|(_, n)| **n).unwrap();
            (k, n as f64 / d.point_indices.len() as f64)
        })
        .collect()
}

#[test]
fn perfect_masks_give_one_pure_detection_per_sphere() {
    let s = scene::build(&SceneConfig::default()).unwrap();
    let m = masks(&s, &|_, _| true);
    for cfg in [ProjectConfig::paper(), ProjectConfig::reference()] {
        let r = run(&s, &m, &cfg);
        assert_eq!(r.detections.len(), s.spheres.len(), "{:?}", r.summary);
        let mut seen: Vec<i32> = owners(&s, &r)
            .iter()
            .map(|&(k, share)| {
                assert!(share > 0.97, "impure detection {share}");
                k
            })
            .collect();
        seen.sort();
        assert_eq!(seen, (0..s.spheres.len() as i32).collect::<Vec<_>>());
        // Every detection was seen by several photos; scores are the masks' (1.0).
        assert!(
            r.detections
                .iter()
                .all(|d| d.n_views >= 3 && (d.score - 1.0).abs() < 1e-12)
        );
        assert!(
            r.detections
                .iter()
                .all(|d| d.provenance.starts_with("sfm:p7-"))
        );
        let met = evaluate(
            |i| s.cloud.position(i as usize),
            &r.detections,
            &s.ground_truth(),
            &EvalConfig::default(),
        );
        assert_eq!(met.recall, 1.0);
        assert_eq!(met.precision, 1.0);
        // Sphere fits recover the radius.
        for (d, (k, _)) in r.detections.iter().zip(owners(&s, &r)) {
            let fit = d.sphere.expect("sphere fitted");
            let r_true = s.spheres[k as usize].radius;
            assert!(
                (fit.diameter / 2.0 - r_true).abs() < 0.004,
                "{} vs {r_true}",
                fit.diameter / 2.0
            );
        }
    }
}

#[test]
fn the_wall_behind_a_mask_is_not_taken_with_the_nearest_group_rule() {
    // Masks dilated by a margin catch wall points around each sphere; the wall group is further
    // away, so the nearest-group rule drops it. With Visibility::All the wall points stay.
    let s = scene::build(&SceneConfig::default()).unwrap();
    let mut m = masks(&s, &|_, _| true);
    for mask in m.masks.values_mut() {
        dilate(mask, 3);
    }
    let near = run(&s, &m, &ProjectConfig::paper());
    for (k, share) in owners(&s, &near) {
        assert!(
            k >= 0 && share > 0.97,
            "nearest group kept wall points: {k} {share}"
        );
    }
    let all = run(
        &s,
        &m,
        &ProjectConfig {
            visibility: Visibility::All,
            ..ProjectConfig::paper()
        },
    );
    assert!(
        owners(&s, &all).iter().any(|&(_, share)| share < 0.9),
        "expected wall contamination"
    );
    let zb = run(
        &s,
        &m,
        &ProjectConfig {
            visibility: Visibility::ZBuffer,
            ..ProjectConfig::paper()
        },
    );
    for (k, share) in owners(&s, &zb) {
        // Cells of the ring around a sphere see only the wall: those wall points stay.
        assert!(
            k >= 0 && share > 0.8,
            "z-buffer kept wall points: {k} {share}"
        );
    }
}

fn dilate(m: &mut InstanceMask, r: i64) {
    let src = m.labels.clone();
    let (w, h) = (m.width as i64, m.height as i64);
    for y in 0..h {
        for x in 0..w {
            if src[(y * w + x) as usize] != 0 {
                continue;
            }
            'n: for dy in -r..=r {
                for dx in -r..=r {
                    let (xx, yy) = (x + dx, y + dy);
                    if xx >= 0 && yy >= 0 && xx < w && yy < h && src[(yy * w + xx) as usize] != 0 {
                        m.labels[(y * w + x) as usize] = src[(yy * w + xx) as usize];
                        break 'n;
                    }
                }
            }
        }
    }
}

#[test]
fn result_does_not_depend_on_threads_or_batches() {
    let s = scene::build(&SceneConfig {
        n_cameras: 7,
        ..SceneConfig::default()
    })
    .unwrap();
    let m = masks(&s, &|i, k| (i + k) % 4 != 0); // each photo misses some fruit
    let cfg = ProjectConfig::paper();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let a = one.install(|| {
        run(
            &s,
            &m,
            &ProjectConfig {
                batch: 1,
                ..cfg.clone()
            },
        )
    });
    let b = three.install(|| {
        run(
            &s,
            &m,
            &ProjectConfig {
                batch: 5,
                ..cfg.clone()
            },
        )
    });
    let c = three.install(|| run(&s, &m, &cfg));
    assert_eq!(a.detections, b.detections);
    assert_eq!(a.detections, c.detections);
    assert_eq!(a.point_score, c.point_score);
    assert_eq!(a.summary, c.summary);
}

#[test]
fn score_threshold_and_running_mean_scores() {
    let s = scene::build(&SceneConfig {
        nx: 2,
        nz: 1,
        n_cameras: 3,
        ..SceneConfig::default()
    })
    .unwrap();
    let mut m = masks(&s, &|_, _| true);
    // Photo 0 scores its instances 0.6, the others 0.96.
    for (i, c) in s.cameras.iter().enumerate() {
        let mask = m.masks.get_mut(c.stem()).unwrap();
        let sc = if i == 0 { 0.6 } else { 0.96 };
        for l in 1..=2u16 {
            mask.scores.insert(l, sc);
        }
    }
    let paper = run(&s, &m, &ProjectConfig::paper());
    assert_eq!(paper.detections.len(), 2);
    // Points seen in all three photos have mean (0.6 + 0.96 + 0.96)/3.
    let full = paper
        .point_detections
        .iter()
        .zip(&paper.point_score)
        .filter(|(n, _)| **n == 3)
        .map(|(_, s)| *s)
        .collect::<Vec<_>>();
    assert!(!full.is_empty());
    assert!(full.iter().all(|&v| (v as f64 - 0.84).abs() < 1e-6));
    let reference = run(&s, &m, &ProjectConfig::reference());
    assert_eq!(reference.summary.instances_below_score, 2);
    assert!(reference.point_detections.iter().all(|&n| n <= 2));
    assert!(reference.detections.iter().all(|d| d.n_views == 2));
}

#[test]
fn a_fruit_split_in_two_masks_is_unified_by_a_later_full_view() {
    // Photo 0 sees each sphere cut into a left and a right instance; the other photos see it
    // whole. Intersection over either unifies the halves; IoU (0.5 each) makes a new detection
    // that takes the points of both halves. Either way one detection per sphere remains.
    let s = scene::build(&SceneConfig {
        nx: 2,
        nz: 1,
        n_cameras: 3,
        ..SceneConfig::default()
    })
    .unwrap();
    let mut m = masks(&s, &|_, _| true);
    let c0 = s.cameras[0].stem().to_string();
    let mask = m.masks.get_mut(&c0).unwrap();
    let w = mask.width as usize;
    // Split each label by its median column.
    let mut cols: BTreeMap<u16, Vec<usize>> = BTreeMap::new();
    for (i, &l) in mask.labels.iter().enumerate() {
        if l > 0 {
            cols.entry(l).or_default().push(i % w);
        }
    }
    let med: BTreeMap<u16, usize> = cols
        .into_iter()
        .map(|(l, mut c)| {
            c.sort();
            (l, c[c.len() / 2])
        })
        .collect();
    for (i, l) in mask.labels.iter_mut().enumerate() {
        if *l > 0 && i % w >= med[l] {
            *l += 100;
        }
    }
    let either = run(
        &s,
        &m,
        &ProjectConfig {
            association: Association::Either,
            ..ProjectConfig::paper()
        },
    );
    assert_eq!(either.detections.len(), 2, "{:?}", either.summary);
    assert_eq!(either.summary.unified, 2);
    // IoU: each half has IoU < 0.5 with the whole, so the whole becomes a new detection and
    // takes the halves' points seen by the later photos; what only photo 0 saw stays behind as
    // small fragments (the reference code's `either` rule exists for this).
    let iou = run(&s, &m, &ProjectConfig::paper());
    assert_eq!(iou.summary.unified, 0);
    let big: Vec<_> = iou.detections.iter().filter(|d| d.n_points > 100).collect();
    assert_eq!(big.len(), 2, "{:?}", iou.summary);
    assert!(
        iou.detections
            .iter()
            .all(|d| d.n_points > 100 || d.n_points < 40)
    );
    for (_, share) in owners(&s, &either).into_iter().chain(owners(&s, &iou)) {
        assert!(share > 0.97);
    }
}

#[test]
fn false_positive_masks_and_the_filter() {
    // Inject a false mask on the wall in every photo (a segmenter error on leaves); the wall
    // patch becomes a flat detection. A model on psi (flat → 0) removes it, the fruit stay.
    let s = scene::build(&SceneConfig::default()).unwrap();
    let mut m = masks(&s, &|_, _| true);
    let target = [0.0, 0.2, 0.88];
    for c in &s.cameras {
        let px = c.project(target).unwrap();
        let mask = m.masks.get_mut(c.stem()).unwrap();
        for row in (px[1] as i64 - 6)..(px[1] as i64 + 6) {
            for col in (px[0] as i64 - 10)..(px[0] as i64 + 10) {
                if row >= 0 && col >= 0 && (row as u32) < mask.height && (col as u32) < mask.width {
                    let i = row as usize * mask.width as usize + col as usize;
                    if mask.labels[i] == 0 {
                        mask.labels[i] = 999;
                    }
                }
            }
        }
        mask.scores.insert(999, 0.9);
    }
    let before = run(&s, &m, &ProjectConfig::paper());
    assert_eq!(before.detections.len(), s.spheres.len() + 1);
    let gt = s.ground_truth();
    let pos = |i: u32| s.cloud.position(i as usize);
    let p_before = evaluate(pos, &before.detections, &gt, &EvalConfig::default()).precision;
    let model = cluster::svm::LinearModel {
        feature_names: vec!["psi".into()],
        mean: vec![0.0],
        std: vec![1.0],
        beta: vec![1.0],
        bias: -0.6,
        provenance: Default::default(),
    };
    let after = project_masks(
        &s.cloud,
        &s.cameras,
        &m,
        &ProjectConfig::paper(),
        Some(&model),
        &|_| {},
    )
    .unwrap();
    assert_eq!(after.detections.len(), s.spheres.len());
    assert_eq!(after.summary.fp_removed, 1);
    let p_after = evaluate(pos, &after.detections, &gt, &EvalConfig::default()).precision;
    assert!(p_before < 1.0 && p_after == 1.0, "{p_before} → {p_after}");
    // The shipped 6-feature model loads and applies.
    let m6 = default_fp_model();
    assert_eq!(m6.feature_names.len(), 6);
    project_masks(
        &s.cloud,
        &s.cameras,
        &m,
        &ProjectConfig::paper(),
        Some(&m6),
        &|_| {},
    )
    .unwrap();
}

#[test]
fn skips_are_listed_and_nan_points_ignored() {
    let mut s = scene::build(&SceneConfig {
        nx: 2,
        nz: 1,
        n_cameras: 4,
        ..SceneConfig::default()
    })
    .unwrap();
    let mut m = masks(&s, &|_, _| true);
    // Camera 1 has no mask; camera 2's mask has the wrong size; a mask with no camera.
    m.masks.remove(s.cameras[1].stem());
    m.masks
        .insert(s.cameras[2].stem().to_string(), InstanceMask::new(10, 10));
    m.masks.insert("ORPHAN".into(), InstanceMask::new(10, 10));
    s.cloud.xyz[0] = [f32::NAN, 0.0, 0.0];
    let r = run(&s, &m, &ProjectConfig::paper());
    assert_eq!(r.summary.nonfinite_points, 1);
    assert_eq!(r.summary.photos_used, 2);
    let reasons: Vec<(String, String)> = r
        .summary
        .skipped
        .iter()
        .map(|k| (k.image.clone(), k.reason.clone()))
        .collect();
    assert!(
        reasons
            .iter()
            .any(|(i, why)| i == "ORPHAN" && why.contains("without a camera")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(i, why)| i == "IMG_0001.JPG" && why.contains("without a mask")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(i, why)| i == "IMG_0002.JPG" && why.contains("10×10")),
        "{reasons:?}"
    );
    assert!(r.detections.iter().all(|d| !d.point_indices.contains(&0)));
    assert_eq!(r.detections.len(), 2);
}

#[test]
fn large_detections_are_split_and_small_dropped() {
    let s = scene::build(&SceneConfig {
        nx: 2,
        nz: 1,
        n_cameras: 3,
        point_spacing: 0.003,
        wall_y: None,
        ..SceneConfig::default()
    })
    .unwrap();
    let mut m = masks(&s, &|_, _| true);
    // One instance covering both spheres in every photo: a two-apple cluster.
    for mask in m.masks.values_mut() {
        for l in mask.labels.iter_mut() {
            if *l > 0 {
                *l = 1;
            }
        }
    }
    let n = |k| s.sphere_of_point.iter().filter(|&&o| o == k).count();
    let cfg = ProjectConfig {
        split_above: (n(0).max(n(1)) + 10) as u32,
        dbscan_eps: 0.2,
        ..ProjectConfig::paper()
    };
    let r = run(&s, &m, &cfg);
    assert_eq!(r.summary.split, 1, "{:?}", r.summary);
    assert_eq!(r.detections.len(), 2);
    for (_, share) in owners(&s, &r) {
        assert!(share > 0.95, "K-means split mixed the spheres: {share}");
    }
    let r = run(
        &s,
        &m,
        &ProjectConfig {
            min_points: 1_000_000,
            ..cfg
        },
    );
    assert_eq!(r.detections.len(), 0);
    assert_eq!(r.summary.dropped_small, 1);
}

#[test]
fn transfer_preset_keeps_touching_fruit_of_a_merged_mask_apart() {
    // Two touching spheres; photo 0 segments them as one instance (a merged mask, the
    // segmenter error of issue 18), the other photos see them apart. Intersection over either
    // without guards keeps the merged detection (the later views each match it); the transfer
    // preset's fruit-size guards give each sphere its own detection.
    let s = scene::build(&SceneConfig {
        nx: 2,
        nz: 1,
        spacing: 0.085,
        wall_y: None,
        n_cameras: 6,
        ..SceneConfig::default()
    })
    .unwrap();
    let mut m = masks(&s, &|_, _| true);
    let c0 = s.cameras[0].stem().to_string();
    let mask = m.masks.get_mut(&c0).unwrap();
    for l in mask.labels.iter_mut() {
        if *l == 2 {
            *l = 1;
        }
    }
    mask.scores.remove(&2);
    let either = run(
        &s,
        &m,
        &ProjectConfig {
            association: Association::Either,
            ..ProjectConfig::paper()
        },
    );
    let pure = |r: &ProjectResult| {
        let mut k: Vec<i32> = owners(&s, r)
            .into_iter()
            .filter(|&(k, share)| k >= 0 && share > 0.9)
            .map(|(k, _)| k)
            .collect();
        k.sort();
        k.dedup();
        k
    };
    assert!(pure(&either).len() < 2, "{:?}", owners(&s, &either));
    let cfg = ProjectConfig {
        min_view_share: 0.0,
        ..ProjectConfig::transfer()
    };
    let t = run(&s, &m, &cfg);
    assert_eq!(pure(&t), vec![0, 1], "{:?} {:?}", owners(&s, &t), t.summary);
    assert_eq!(ProjectConfig::transfer().variant(), "transfer");
    assert_eq!(cfg.variant(), "transfer");
    let custom = ProjectConfig {
        join_radius_m: 0.0,
        ..ProjectConfig::transfer()
    };
    assert_eq!(custom.variant(), "custom");
    assert!(
        run(&s, &m, &ProjectConfig::transfer())
            .detections
            .iter()
            .all(|d| d.provenance == "sfm:p7-transfer")
    );
}

#[test]
fn view_share_filter_drops_the_detections_under_its_threshold() {
    // Photo 0 misses sphere 0, photos 1.. see every sphere: view shares differ. A threshold
    // between the smallest and the largest share removes exactly the detections under it, and
    // the removed ones are listed with their features.
    let s = scene::build(&SceneConfig::default()).unwrap();
    let m = masks(&s, &|i, k| !(k == 0 && i > 0));
    let cfg = ProjectConfig {
        min_view_share: 0.0,
        ..ProjectConfig::transfer()
    };
    let all = run(&s, &m, &cfg);
    assert_eq!(all.detections.len(), s.spheres.len(), "{:?}", all.summary);
    let mut shares: Vec<f64> = all.features.iter().map(|f| f.view_share).collect();
    shares.sort_by(f64::total_cmp);
    let (lo, hi) = (shares[0], shares[shares.len() - 1]);
    assert!(lo < hi && lo > 0.0 && hi <= 1.0, "{shares:?}");
    assert!(all.features.iter().all(|f| f.photos_seeing >= 1.0));
    let t = (lo + hi) / 2.0;
    let filtered = run(
        &s,
        &m,
        &ProjectConfig {
            min_view_share: t,
            ..cfg.clone()
        },
    );
    let under = shares.iter().filter(|&&v| v < t).count();
    assert_eq!(filtered.detections.len(), s.spheres.len() - under);
    assert_eq!(filtered.summary.fp_removed, under);
    assert!(filtered.features.iter().all(|f| f.view_share >= t));
    assert!(filtered.removed.iter().all(|(_, f)| f.view_share < t));
}

/// FNV-1a over the bytes.
fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// The paper and reference presets and the published 6-feature SVM are fixed methods that the
/// transfer work (issue 18) must leave as they were: on a fixed scene with segmenter errors
/// (misses, false blobs, spread scores), each preset with and without the published SVM gives
/// the pinned counts and digest (every detection's points, views and score, and its six SVM
/// features to 9 significant digits), pinned from main at cd516ba; the model file is pinned by
/// its bytes. A change of these pins is a change of the published methods: say so.
#[test]
fn paper_and_reference_presets_and_the_published_svm_are_pinned() {
    let s = scene::build(&SceneConfig {
        nx: 6,
        nz: 4,
        n_cameras: 9,
        seed: 3,
        ..SceneConfig::default()
    })
    .unwrap();
    let e = scene::SegmenterErrors {
        miss_rate: 0.15,
        fp_per_photo: 4.0,
        ..scene::SegmenterErrors::default()
    };
    let mut m = MemoryMasks::default();
    for (c, mask) in s.cameras.iter().zip(s.render_masks_with_errors(&e)) {
        m.masks.insert(c.stem().to_string(), mask);
    }
    let m6 = default_fp_model();
    let mut got = Vec::new();
    for (name, cfg) in [
        ("paper", ProjectConfig::paper()),
        ("reference", ProjectConfig::reference()),
    ] {
        for (fp, model) in [("none", None), ("published", Some(&m6))] {
            let r = project_masks(&s.cloud, &s.cameras, &m, &cfg, model, &|_| {}).unwrap();
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            for (d, f) in r.detections.iter().zip(&r.features) {
                for &p in &d.point_indices {
                    fnv(&mut h, &p.to_le_bytes());
                }
                fnv(&mut h, &d.n_views.to_le_bytes());
                for x in [
                    d.score,
                    f.p,
                    f.v,
                    f.psi,
                    f.max_score,
                    f.mean_detections,
                    f.v_per_p,
                ] {
                    fnv(&mut h, format!("{x:.8e} ").as_bytes());
                }
            }
            let sm = &r.summary;
            got.push(format!(
                "{name}/{fp}: instances {} below {} new {} merged {} unified {} small {} split {} \
                 before_fp {} detections {} digest {h:016x}",
                sm.instances,
                sm.instances_below_score,
                sm.new_detections,
                sm.merged,
                sm.unified,
                sm.dropped_small,
                sm.split,
                sm.before_fp,
                sm.detections
            ));
        }
    }
    let mut hm = 0xcbf2_9ce4_8422_2325u64;
    fnv(&mut hm, include_bytes!("../src/models/p7_fp_svm6.json"));
    got.push(format!("p7_fp_svm6.json {hm:016x}"));
    assert_eq!(got, PINNED, "{got:#?}");
}

/// The pins of [`paper_and_reference_presets_and_the_published_svm_are_pinned`].
const PINNED: [&str; 5] = [
    "paper/none: instances 216 below 0 new 43 merged 157 unified 0 small 3 split 0 before_fp 36 \
     detections 36 digest 3776296987526f7e",
    "paper/published: instances 216 below 0 new 43 merged 157 unified 0 small 3 split 0 \
     before_fp 36 detections 24 digest cbd2f0b5d5b70d8d",
    "reference/none: instances 216 below 159 new 22 merged 34 unified 0 small 0 split 0 \
     before_fp 22 detections 22 digest 320ea8ccef51c88c",
    "reference/published: instances 216 below 159 new 22 merged 34 unified 0 small 0 split 0 \
     before_fp 22 detections 15 digest 129ca0cf0e3d333a",
    "p7_fp_svm6.json 2f22cf20eb360c64",
];
