//! `fruitcloud project` and `fruitcloud rgbd prepare|locate` end to end on generated scenes
//! (project::scene: spheres before a wall, cameras on a line, masks ray cast), written to disk in
//! the real formats (COLMAP text and binary, Metashape XML, Bundler .out, 8/16-bit label PNGs with
//! sidecar scores, PLY cloud, GRAP annotation TXT ground truth).

mod support;

use pointcloud::PointCloud;
use project::camera::{CameraSet, bundler, colmap, metashape};
use project::mask::write_png;
use project::scene::{self, Scene, SceneConfig};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

/// A scene written to `dir`: cloud.ply, masks/, cameras in four formats, gt/.
/// `score(photo, sphere)` gives each instance's score; `None` leaves the sphere unlabelled.
fn write_scene(
    dir: &Path,
    cfg: &SceneConfig,
    score: &dyn Fn(usize, usize) -> Option<f64>,
) -> Scene {
    let s = scene::build(cfg).unwrap();
    pointcloud::io::write(&dir.join("cloud.ply"), &s.cloud, None).unwrap();
    std::fs::create_dir_all(dir.join("masks")).unwrap();
    for (i, cam) in s.cameras.iter().enumerate() {
        let mut m = s.render_mask(cam, &|k| score(i, k).is_some());
        for k in 0..s.spheres.len() {
            if let Some(sc) = score(i, k) {
                m.scores.insert(k as u16 + 1, sc);
            }
        }
        write_png(&dir.join("masks").join(format!("{}.png", cam.stem())), &m).unwrap();
    }
    let set = CameraSet {
        cameras: s.cameras.clone(),
        points: vec![],
        skipped: vec![],
    };
    colmap::write_text(&dir.join("colmap"), &set).unwrap();
    colmap::write_binary(&dir.join("colmap_bin"), &set).unwrap();
    metashape::write_xml(
        &dir.join("metashape.xml"),
        &s.cameras,
        &metashape::Similarity::default(),
    )
    .unwrap();
    bundler::write_out(
        &dir.join("bundler.out"),
        &dir.join("bundler_list.txt"),
        &s.cameras,
        &[],
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("gt")).unwrap();
    for g in s.ground_truth() {
        pointcloud::gt::write_annotation(&dir.join("gt").join(format!("{}.txt", g.name)), &g)
            .unwrap();
    }
    s
}

fn run(dir: &Path, cameras: &str, extra: &[&str]) -> Output {
    let mut c = bin();
    c.current_dir(dir).args([
        "project",
        "--cameras",
        cameras,
        "--masks",
        "masks",
        "--cloud",
        "cloud.ply",
        "--json",
    ]);
    if cameras == "bundler.out" {
        c.args(["--bundler-list", "bundler_list.txt"]);
    }
    c.args(extra).output().unwrap()
}

fn ok_json(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "exit {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "one JSON object on stdout: {e}\n{}",
            String::from_utf8_lossy(&o.stdout)
        )
    })
}

fn err_text(o: &Output) -> String {
    assert!(!o.status.success(), "expected a failure");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: PathBuf) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn all(_: usize, _: usize) -> Option<f64> {
    Some(0.97)
}

#[test]
fn detections_json_schema_and_gt_metrics() {
    let d = tempfile::tempdir().unwrap();
    let s = write_scene(d.path(), &SceneConfig::default(), &all);
    let v = ok_json(&run(
        d.path(),
        "colmap",
        &["--gt", "gt", "--fp-model", "none", "-o", "dets.json"],
    ));
    let dets = read(d.path().join("dets.json"));
    let obj = dets.as_object().unwrap();
    assert_eq!(obj.keys().collect::<Vec<_>>(), ["detections"]);
    let list = dets["detections"].as_array().unwrap();
    assert_eq!(list.len(), s.spheres.len());
    let n = s.cloud.len() as u64;
    for (k, det) in list.iter().enumerate() {
        for key in [
            "id",
            "point_indices",
            "centroid",
            "bbox_min",
            "bbox_max",
            "n_points",
            "score",
            "n_views",
        ] {
            assert!(det.get(key).is_some(), "detection lacks {key}: {det}");
        }
        assert_eq!(det["id"], k as u64 + 1);
        let idx: Vec<u64> = det["point_indices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        assert_eq!(det["n_points"].as_u64().unwrap(), idx.len() as u64);
        assert!(idx.windows(2).all(|w| w[0] < w[1]) && idx.iter().all(|&i| i < n));
        for key in ["centroid", "bbox_min", "bbox_max"] {
            assert_eq!(det[key].as_array().unwrap().len(), 3);
        }
        // Each point's running mean of the masks' scores, all 0.97.
        assert!((det["score"].as_f64().unwrap() - 0.97).abs() < 1e-9);
        assert!(det["n_views"].as_u64().unwrap() >= 2);
        // The centroid is the mean of the points.
        let mut c = [0.0f64; 3];
        for &i in &idx {
            let p = s.cloud.position(i as usize);
            (0..3).for_each(|a| c[a] += p[a] / idx.len() as f64);
        }
        for (a, ca) in c.iter().enumerate() {
            assert!((det["centroid"][a].as_f64().unwrap() - ca).abs() < 1e-6);
        }
    }
    // The metrics have the keys of `fruitcloud detect`; perfect masks find every fruit once.
    let m = &v["metrics"];
    support::assert_has_keys(m, support::METRIC_KEYS);
    assert_eq!(m["fruits"], s.spheres.len() as u64);
    assert_eq!(m["tp"], s.spheres.len() as u64);
    assert_eq!((m["fp"].as_u64(), m["md"].as_u64()), (Some(0), Some(0)));
    assert_eq!(m["f1"].as_f64(), Some(1.0));
    let sm = &v["summary"];
    assert_eq!(sm["cameras"], 5);
    assert_eq!(sm["photos_used"], 5);
    assert_eq!(sm["fp_removed"], 0);
    assert_eq!(v["detections"], s.spheres.len() as u64);
    // The CLI's default variant (issue 18); `--preset paper` names the P7 paper's.
    assert_eq!(v["provenance"], "sfm:p7-transfer");
    let p = ok_json(&run(
        d.path(),
        "colmap",
        &[
            "--preset",
            "paper",
            "--fp-model",
            "none",
            "--gt",
            "gt",
            "-o",
            "p.json",
        ],
    ));
    assert_eq!(p["provenance"], "sfm:p7-paper");
    assert_eq!(p["metrics"]["f1"].as_f64(), Some(1.0));
}

#[test]
fn four_camera_formats_give_the_same_detections_at_any_thread_count() {
    let d = tempfile::tempdir().unwrap();
    write_scene(d.path(), &SceneConfig::default(), &all);
    let mut outs = Vec::new();
    for (k, cams) in ["colmap", "colmap_bin", "metashape.xml", "bundler.out"]
        .iter()
        .enumerate()
    {
        let out = format!("dets{k}.json");
        ok_json(&run(d.path(), cams, &["-o", &out]));
        outs.push((cams, std::fs::read(d.path().join(&out)).unwrap()));
    }
    for (cams, bytes) in &outs[1..] {
        assert!(bytes == &outs[0].1, "{cams} differs from COLMAP text");
    }
    for t in ["1", "2"] {
        ok_json(&run(d.path(), "colmap", &["--threads", t, "-o", "t.json"]));
        assert!(
            std::fs::read(d.path().join("t.json")).unwrap() == outs[0].1,
            "--threads {t}"
        );
    }
}

#[test]
fn score_min_association_and_fp_model_flags() {
    let d = tempfile::tempdir().unwrap();
    // Sphere 0 is segmented with a low score in every photo.
    let s = write_scene(d.path(), &SceneConfig::default(), &|_, k| {
        Some(if k == 0 { 0.7 } else { 0.97 })
    });
    let n = s.spheres.len() as u64;
    let paper = ok_json(&run(
        d.path(),
        "colmap",
        &["--fp-model", "none", "-o", "a.json"],
    ));
    assert_eq!(paper["detections"], n);
    assert_eq!(paper["summary"]["instances_below_score"], 0);
    let strict = ok_json(&run(
        d.path(),
        "colmap",
        &["--fp-model", "none", "--score-min", "0.95", "-o", "b.json"],
    ));
    assert_eq!(strict["detections"], n - 1);
    assert!(strict["summary"]["instances_below_score"].as_u64().unwrap() >= 3);
    assert_eq!(strict["config"]["score_min"], 0.95);
    // The mean score of the sphere scored 0.7 shows in its detection.
    let a = read(d.path().join("a.json"));
    let low = a["detections"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|x| (x["score"].as_f64().unwrap() - 0.7).abs() < 1e-9)
        .count();
    assert_eq!(low, 1);

    let either = ok_json(&run(
        d.path(),
        "colmap",
        &[
            "--association",
            "either",
            "--fp-model",
            "none",
            "-o",
            "c.json",
        ],
    ));
    assert_eq!(either["config"]["association"], "either");
    assert_eq!(either["detections"], n);
    let e = err_text(&run(
        d.path(),
        "colmap",
        &["--association", "union", "-o", "x.json"],
    ));
    assert!(e.contains("expected iou or either"), "{e}");

    // Default model: the published 6-feature SVM; counts add up.
    let def = ok_json(&run(d.path(), "colmap", &["-o", "d.json"]));
    let sm = &def["summary"];
    assert_eq!(
        sm["before_fp"].as_u64().unwrap(),
        sm["detections"].as_u64().unwrap() + sm["fp_removed"].as_u64().unwrap()
    );
    assert!(def["fp_model"].as_str().unwrap().contains("default"));
    // A model file (cluster's LinearModel JSON): 1 feature, removes everything under 10 000
    // points.
    let mut model = serde_json::to_value(project::multiview::default_fp_model()).unwrap();
    model["feature_names"] = serde_json::json!(["P"]);
    model["mean"] = serde_json::json!([0.0]);
    model["std"] = serde_json::json!([1.0]);
    model["beta"] = serde_json::json!([1.0]);
    model["bias"] = serde_json::json!(-10000.0);
    std::fs::write(d.path().join("m.json"), model.to_string()).unwrap();
    let v = ok_json(&run(
        d.path(),
        "colmap",
        &["--fp-model", "m.json", "-o", "e.json"],
    ));
    assert_eq!(v["detections"], 0);
    assert_eq!(v["summary"]["fp_removed"], n);
    std::fs::write(d.path().join("bad.json"), "{ not json").unwrap();
    let e = err_text(&run(
        d.path(),
        "colmap",
        &["--fp-model", "bad.json", "-o", "f.json"],
    ));
    assert!(e.contains("bad.json"), "{e}");
    // The reference preset: score ≥ 0.95, either.
    let r = ok_json(&run(
        d.path(),
        "colmap",
        &[
            "--preset",
            "reference",
            "--fp-model",
            "none",
            "-o",
            "g.json",
        ],
    ));
    assert_eq!(r["provenance"], "sfm:p7-reference");
    assert_eq!(r["detections"], n - 1);
}

fn skipped(v: &Value) -> Vec<(String, String)> {
    v["skipped"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| {
            (
                k["image"].as_str().unwrap().to_string(),
                k["reason"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

#[test]
fn bad_input_is_reported_or_counted() {
    let d = tempfile::tempdir().unwrap();
    let cfg = SceneConfig {
        n_cameras: 6,
        ..SceneConfig::default()
    };
    let s = write_scene(d.path(), &cfg, &all);
    let masks = d.path().join("masks");
    // A camera with no mask, a mask with no camera, a mask of the wrong size.
    std::fs::remove_file(masks.join("IMG_0001.png")).unwrap();
    std::fs::remove_file(masks.join("IMG_0001.json")).unwrap();
    std::fs::copy(masks.join("IMG_0000.png"), masks.join("ORPHAN.png")).unwrap();
    let mut small = project::mask::InstanceMask::new(100, 80);
    small.labels[0] = 1;
    write_png(&masks.join("IMG_0002.png"), &small).unwrap();
    let v = ok_json(&run(d.path(), "colmap", &["-o", "dets.json"]));
    let sk = skipped(&v);
    let has = |img: &str, why: &str| sk.iter().any(|(i, r)| i.contains(img) && r.contains(why));
    assert!(has("IMG_0001", "camera without a mask"), "{sk:?}");
    assert!(has("ORPHAN", "mask without a camera"), "{sk:?}");
    assert!(has("IMG_0002", "100×80"), "{sk:?}");
    assert_eq!(v["summary"]["photos_used"], 4);
    assert!(v["detections"].as_u64().unwrap() > 0);

    // Unknown camera model: an error naming the file, the line and the supported models.
    let txt = std::fs::read_to_string(d.path().join("colmap/cameras.txt")).unwrap();
    let bad = d.path().join("bad_model");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::copy(d.path().join("colmap/images.txt"), bad.join("images.txt")).unwrap();
    std::fs::write(
        bad.join("cameras.txt"),
        txt.replace("PINHOLE", "FISHEYE_9000"),
    )
    .unwrap();
    let e = err_text(&run(d.path(), "bad_model", &["-o", "x.json"]));
    assert!(
        e.contains("cameras.txt") && e.contains("FISHEYE_9000") && e.contains("line"),
        "{e}"
    );

    // NaN in the cloud: the point is never projected and is counted.
    let mut pts: Vec<[f64; 3]> = (0..s.cloud.len()).map(|i| s.cloud.position(i)).collect();
    pts[5] = [f64::NAN, pts[5][1], pts[5][2]];
    let nan = PointCloud::from_positions(pointcloud::Frame::Local, &pts);
    pointcloud::io::write(&d.path().join("nan.ply"), &nan, None).unwrap();
    let o = bin()
        .current_dir(d.path())
        .args([
            "project",
            "--cameras",
            "colmap",
            "--masks",
            "masks",
            "--cloud",
            "nan.ply",
            "--json",
            "-o",
            "nan.json",
        ])
        .output()
        .unwrap();
    let v = ok_json(&o);
    assert_eq!(v["summary"]["nonfinite_points"], 1);
    let dets = read(d.path().join("nan.json"));
    assert!(dets["detections"].as_array().unwrap().iter().all(|x| {
        !x["point_indices"]
            .as_array()
            .unwrap()
            .contains(&Value::from(5))
    }));

    // A corrupt mask PNG: an error naming the file (not a skip: the data are damaged).
    std::fs::write(masks.join("IMG_0003.png"), b"\x89PNG\r\n\x1a\ngarbage").unwrap();
    let e = err_text(&run(d.path(), "colmap", &["-o", "y.json"]));
    assert!(e.contains("IMG_0003.png"), "{e}");
    // Missing inputs.
    let e = err_text(&run(d.path(), "nowhere", &["-o", "z.json"]));
    assert!(e.contains("nowhere"), "{e}");
}

/// A coloured, intensity-carrying cloud (the scene's spheres and wall) as PLY.
fn rgbd_cloud(s: &Scene, path: &Path) {
    let mut c = s.cloud.clone();
    let n = c.len();
    c.reflectance = Some(
        (0..n)
            .map(|i| {
                if s.sphere_of_point[i] >= 0 {
                    70.0
                } else {
                    35.0
                }
            })
            .collect(),
    );
    c.rgb = Some(
        (0..n)
            .map(|i| {
                if s.sphere_of_point[i] >= 0 {
                    [200, 30, 30]
                } else {
                    [40, 120, 40]
                }
            })
            .collect(),
    );
    pointcloud::io::write(path, &c, None).unwrap();
}

#[test]
fn rgbd_prepare_and_locate() {
    let d = tempfile::tempdir().unwrap();
    let cfg = SceneConfig {
        n_cameras: 1,
        width: 640,
        height: 480,
        ..SceneConfig::default()
    };
    let s = write_scene(d.path(), &cfg, &all);
    rgbd_cloud(&s, &d.path().join("rgbd.ply"));
    // Boxes of the spheres in the camera (projected centre ± projected radius).
    let cam = &s.cameras[0];
    let mut csv = String::from("item,topleft-x,topleft-y,width,height,label\n");
    let mut boxed = Vec::new();
    for (k, sp) in s.spheres.iter().enumerate() {
        let c = cam.project(sp.center).unwrap();
        let r = cam.intrinsics.params[0] * sp.radius / cam.to_camera(sp.center)[2];
        csv += &format!(
            "{},{},{},{},{},1\n",
            k + 1,
            c[0] - r,
            c[1] - r,
            2.0 * r,
            2.0 * r
        );
        boxed.push(k);
    }
    std::fs::write(d.path().join("boxes.csv"), csv).unwrap();
    let o = bin()
        .current_dir(d.path())
        .args([
            "rgbd",
            "prepare",
            "--cloud",
            "rgbd.ply",
            "--cameras",
            "colmap",
            "--boxes",
            "boxes.csv",
            "-o",
            "train",
            "--json",
        ])
        .output()
        .unwrap();
    let v = ok_json(&o);
    assert_eq!(v["tiles"], 9);
    assert_eq!(v["boxes"], s.spheres.len() as u64);
    let stem = cam.stem();
    for suffix in ["_RGB.png", "_S.png", "_D.png", ".npy", ".csv", ".xml"] {
        let p = d.path().join("train").join(format!("{stem}{suffix}"));
        assert!(p.exists(), "{}", p.display());
    }
    // The registered RGB image is 1600×1080 and red where apples are.
    let rgb = image::open(d.path().join("train").join(format!("{stem}_RGB.png")))
        .unwrap()
        .to_rgb8();
    assert_eq!(rgb.dimensions(), (1600, 1080));
    let c = cam.project(s.spheres[7].center).unwrap();
    let (u, v) = (
        (c[0] * 1600.0 / 640.0) as u32,
        (c[1] * 1080.0 / 480.0) as u32,
    );
    let (mut red, mut green) = (0, 0);
    for y in v - 4..=v + 4 {
        for x in u - 4..=u + 4 {
            let px = rgb.get_pixel(x, y);
            red += usize::from(px[0] > 150 && px[1] < 80);
            green += usize::from(px[1] > 100 && px[0] < 80);
        }
    }
    assert!(red > 40 && green == 0, "red {red} green {green} of 81");
    // 5-channel NPY: 1080 × 1600 × 5 uint8.
    let npy = std::fs::read(d.path().join("train").join(format!("{stem}.npy"))).unwrap();
    let head = String::from_utf8_lossy(&npy[..128.min(npy.len())]).to_string();
    assert!(
        head.contains("(1080, 1600, 5)") && head.contains("u1"),
        "{head}"
    );
    for k in 1..=9 {
        assert!(
            d.path()
                .join("train")
                .join(format!("{stem}_{k}.npy"))
                .exists()
        );
    }

    // Locate the boxes in 3D from depth: every sphere found, centroids near the front surface.
    let o = bin()
        .current_dir(d.path())
        .args([
            "rgbd",
            "locate",
            "--cloud",
            "rgbd.ply",
            "--cameras",
            "colmap",
            "--boxes",
            "boxes.csv",
            "--gt",
            "gt",
            "-o",
            "loc.json",
            "--json",
        ])
        .output()
        .unwrap();
    let v = ok_json(&o);
    assert_eq!(v["located"], s.spheres.len() as u64);
    assert_eq!(v["metrics"]["tp"], s.spheres.len() as u64);
    let loc = read(d.path().join("loc.json"));
    for (k, det) in loc["detections"].as_array().unwrap().iter().enumerate() {
        let sp = &s.spheres[k];
        let idx = det["point_indices"].as_array().unwrap();
        let on_sphere = idx
            .iter()
            .filter(|i| s.sphere_of_point[i.as_u64().unwrap() as usize] == k as i32)
            .count();
        assert!(
            on_sphere as f64 >= 0.95 * idx.len() as f64,
            "box {k}: {on_sphere}/{}",
            idx.len()
        );
        let c: Vec<f64> = (0..3)
            .map(|a| det["centroid"][a].as_f64().unwrap())
            .collect();
        let dist = ((c[0] - sp.center[0]).powi(2) + (c[2] - sp.center[2]).powi(2)).sqrt();
        assert!(dist < sp.radius * 0.5, "box {k}: centroid {dist} m off");
    }
}

/// A small photo set from `fruitcloud simulate --cameras` (1 tree, 320×213, 3 pitches, SfM
/// voxels of 7 mm so the cloud stays small): photos, masks with sidecar scores and injected
/// segmenter errors, cameras in four formats, sfm/cloud.ply, gt/annotations.
fn simulate_photo_set(dir: &Path, seed: &str) -> PathBuf {
    let out = dir.join(format!("sim{seed}"));
    let toml = dir.join("sim.toml");
    std::fs::write(
        &toml,
        "[simulate.sfm]\nwrite_txt = false\nspacing_m = 0.007\n\
         [simulate.cameras]\npitches_deg = [-10.0, 5.0, 20.0]\n",
    )
    .unwrap();
    let o = bin()
        .args(["simulate", "--cameras", "--trees", "1", "--seed", seed])
        .args(["--resolution", "320x213", "--false-blobs", "3", "--config"])
        .arg(&toml)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn project_sim(sim: &Path, cameras: &str, extra: &[&str]) -> Value {
    ok_json(
        &bin()
            .current_dir(sim)
            .args(["project", "--cameras", cameras, "--masks", "masks"])
            .args([
                "--cloud",
                "sfm/cloud.ply",
                "--gt",
                "gt/annotations",
                "--json",
            ])
            .args(extra)
            .output()
            .unwrap(),
    )
}

/// The simulator's photo set: its COLMAP text, COLMAP binary, Metashape XML and Bundler camera
/// files (Bundler's image list found beside the .out) give byte-identical detections in both
/// variants, with metrics against the simulator's ground truth; `fruitcloud train --sfm` fits
/// the 4- and 6-feature SVMs on a second simulated orchard, and `--fp-model` uses them.
#[test]
fn simulated_photo_set_camera_formats_metrics_and_train_sfm() {
    let d = tempfile::tempdir().unwrap();
    let test = simulate_photo_set(d.path(), "1");
    let mut metrics = Vec::new();
    for preset in ["paper", "reference"] {
        let mut first: Option<Vec<u8>> = None;
        for cams in [
            "cameras/colmap",
            "cameras/colmap_bin",
            "cameras/metashape.xml",
            "cameras/bundler.out",
        ] {
            let v = project_sim(
                &test,
                cams,
                &["--preset", preset, "--fp-model", "none", "-o", "d.json"],
            );
            let bytes = std::fs::read(test.join("d.json")).unwrap();
            match &first {
                None => {
                    metrics.push(v["metrics"].clone());
                    first = Some(bytes);
                }
                Some(f) => assert!(f == &bytes, "{preset}: {cams} differs from COLMAP text"),
            }
        }
    }
    // Both variants find fruit: real detections against the simulator's boxes, not noise.
    for m in &metrics {
        support::assert_has_keys(m, &["dr", "recall", "precision", "fpr", "mdr", "f1"]);
        assert!(m["tp"].as_u64().unwrap() > 0, "{m}");
        assert!(m["recall"].as_f64().unwrap() > 0.3, "{m}");
    }
    // The reference code's "either" association leaves fewer duplicates than the paper's IoU.
    assert!(
        metrics[1]["md"].as_u64() <= metrics[0]["md"].as_u64(),
        "{metrics:?}"
    );

    // train --sfm on another orchard (seed 2), then project with the fitted models.
    let train = simulate_photo_set(d.path(), "2");
    let fit = |features: &str, preset: Option<&str>, out: &str| {
        let mut cmd = bin();
        cmd.current_dir(&train)
            .args(["train", "--sfm", "--features", features]);
        if let Some(p) = preset {
            cmd.args(["--sfm-preset", p]);
        }
        ok_json(
            &cmd.args([
                "--cloud",
                "sfm/cloud.ply",
                "--cameras",
                "cameras/colmap_bin",
            ])
            .args(["--masks", "masks", "--gt", "gt/annotations", "--json", "-o"])
            .arg(d.path().join(out))
            .output()
            .unwrap(),
        )
    };
    let r4 = fit("paper", Some("paper"), "fp4.json");
    assert_eq!(
        r4["features"],
        serde_json::json!(["P", "V", "V_per_P", "psi"])
    );
    let n = r4["report"]["samples"].as_u64().unwrap();
    let f = r4["report"]["fruits"].as_u64().unwrap();
    assert!(f > 0 && f < n, "{}", r4["report"]);
    let m4 = read(d.path().join("fp4.json"));
    assert_eq!(m4["feature_names"], r4["features"]);
    assert_eq!(m4["provenance"]["n_samples"], n);
    assert_eq!(m4["provenance"]["notes"]["projection_variant"], "paper");
    assert!(
        m4["provenance"]["notes"]["sets"][0]["name"]
            .as_str()
            .unwrap()
            .contains("cloud.ply")
    );
    let r6 = fit("reference", Some("paper"), "fp6.json");
    assert_eq!(r6["features"].as_array().unwrap().len(), 6);
    // Without --sfm-preset the training detections come from the default preset, as the ones
    // `fruitcloud project` finds without --preset.
    let rt = fit("reference", None, "fpt.json");
    let mt = read(d.path().join("fpt.json"));
    assert_eq!(
        mt["provenance"]["notes"]["projection_variant"],
        project::multiview::DEFAULT_PRESET
    );
    assert_eq!(mt["provenance"]["n_samples"], rt["report"]["samples"]);
    for (model, preset) in [
        ("fp4.json", "paper"),
        ("fp6.json", "paper"),
        ("fpt.json", project::multiview::DEFAULT_PRESET),
    ] {
        let p = d.path().join(model);
        let none = project_sim(
            &test,
            "cameras/colmap_bin",
            &["--preset", preset, "--fp-model", "none", "-o", "n.json"],
        );
        let v = project_sim(
            &test,
            "cameras/colmap_bin",
            &[
                "--preset",
                preset,
                "--fp-model",
                p.to_str().unwrap(),
                "-o",
                "m.json",
            ],
        );
        // The filter removes detections, and what it removes is mostly false positives.
        let removed = v["summary"]["fp_removed"].as_u64().unwrap();
        assert!(removed > 0, "{model}: {}", v["summary"]);
        let tp_lost =
            none["metrics"]["tp"].as_u64().unwrap() - v["metrics"]["tp"].as_u64().unwrap();
        let fp_gone =
            none["metrics"]["fp"].as_u64().unwrap() - v["metrics"]["fp"].as_u64().unwrap();
        assert!(fp_gone > tp_lost, "{model}: FP −{fp_gone}, TP −{tp_lost}");
        assert!(
            v["metrics"]["precision"].as_f64() > none["metrics"]["precision"].as_f64(),
            "{model}"
        );
    }
    // Bad input: one --cameras for two --cloud; --count with --sfm; an unknown feature.
    let o = bin()
        .current_dir(&train)
        .args([
            "train",
            "--sfm",
            "--cloud",
            "sfm/cloud.ply",
            "--cloud",
            "sfm/cloud.ply",
        ])
        .args(["--gt", "gt/annotations", "--gt", "gt/annotations"])
        .args([
            "--cameras",
            "cameras/colmap",
            "--masks",
            "masks",
            "-o",
            "x.json",
        ])
        .output()
        .unwrap();
    assert!(err_text(&o).contains("one of each per photo set"));
    let o = bin()
        .current_dir(&train)
        .args([
            "train",
            "--sfm",
            "--features",
            "P,colour",
            "--cloud",
            "sfm/cloud.ply",
        ])
        .args([
            "--gt",
            "gt/annotations",
            "--cameras",
            "cameras/colmap",
            "--masks",
            "masks",
        ])
        .args(["-o", "x.json"])
        .output()
        .unwrap();
    assert!(err_text(&o).contains("colour"));
}

/// `fruitcloud params` prints the `[train_sfm]` section (issue 7): the defaults of
/// `project::fp_train::FpTrainConfig`, and the printed section deserialises back to them.
#[test]
fn params_prints_train_sfm_section() {
    let o = bin()
        .args(["params", "--section", "train_sfm"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err_text(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    let sec = t["train_sfm"].as_table().expect("[train_sfm] table");
    let d = project::fp_train::FpTrainConfig::default();
    assert_eq!(sec["features"].as_str(), Some(d.features.as_str()));
    assert_eq!(sec["c"].as_float(), Some(d.c));
    assert_eq!(sec["min_share"].as_float(), Some(d.min_share));
    let back: project::fp_train::FpTrainConfig = sec.clone().try_into().unwrap();
    assert_eq!(back, d);
    // Every section of the full listing, train_sfm among them.
    let o = bin().arg("params").output().unwrap();
    let all: toml::Table = toml::from_str(&String::from_utf8(o.stdout).unwrap()).unwrap();
    assert!(all.contains_key("train_sfm") && all.contains_key("project"));
}

/// Issue 18, the CI-sized subset of `benches/project/transfer.sh`: a small simulated photo set
/// at shifted settings (320×213, photos 0.33 m apart at 3 pitches, 7 mm SfM voxels, twice the
/// default merged masks, spread-out scores). `--preset transfer` is not worse than the paper
/// and reference variants, with or without the published SVM, by more than 0.05 F1; its
/// provenance and `fp_model` say what ran and the summary has a `warnings` array.
#[test]
fn transfer_preset_holds_on_a_shifted_photo_set() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("shifted");
    let toml = d.path().join("shifted.toml");
    std::fs::write(
        &toml,
        "[simulate.sfm]\nwrite_txt = false\nspacing_m = 0.007\n\
         [simulate.cameras]\npitches_deg = [-10.0, 5.0, 20.0]\nspacing_m = 0.33\n\
         [simulate.segmenter]\nmerge_rate = 0.6\nscore_sd = 0.1\n",
    )
    .unwrap();
    let o = bin()
        .args(["simulate", "--cameras", "--masks-only", "--trees", "1"])
        .args(["--seed", "3", "--resolution", "320x213", "--config"])
        .arg(&toml)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = project_sim(
        &out,
        "cameras/colmap_bin",
        &["--preset", "transfer", "-o", "t.json"],
    );
    assert_eq!(t["provenance"], "sfm:p7-transfer");
    assert!(t["fp_model"].as_str().unwrap().contains("transfer"), "{t}");
    assert!(t["warnings"].is_array() && t["summary"]["warnings"].is_array());
    let tf1 = t["metrics"]["f1"].as_f64().unwrap();
    for preset in ["paper", "reference"] {
        for fp in [None, Some("none")] {
            let mut extra = vec!["--preset", preset, "-o", "v.json"];
            if let Some(f) = fp {
                extra.extend(["--fp-model", f]);
            }
            let v = project_sim(&out, "cameras/colmap_bin", &extra);
            let f1 = v["metrics"]["f1"].as_f64().unwrap();
            assert!(
                tf1 >= f1 - 0.05,
                "transfer F1 {tf1} vs {preset} fp {fp:?} {f1}: {}",
                v["metrics"]
            );
            // The published SVM's warning says what to do when it removes most candidates.
            let s = &v["summary"];
            if fp.is_none()
                && 2 * s["fp_removed"].as_u64().unwrap() > s["before_fp"].as_u64().unwrap()
            {
                let w = v["warnings"].to_string();
                assert!(
                    w.contains("--fp-model none") && w.contains("train --sfm"),
                    "{w}"
                );
            }
        }
    }
}
