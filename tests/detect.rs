//! `fruitcloud detect` and `fruitcloud train` end to end: real files in, detections + cluster
//! cloud out, metrics against ground truth, byte-identical results with 1 and 2 threads, the
//! P5 path with trained models, and clear errors on bad input.

mod support;

use pointcloud::{Frame, GtFruit, PointCloud};
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

/// A small two-sided row: `n` apples (Fibonacci spheres, r 4 cm, R 66-72 %, some touching in
/// pairs), leaves as sparse low-reflectance points, a few bright leaf points.
fn scene(n: usize, seed: u64) -> (PointCloud, Vec<GtFruit>) {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut xyz, mut refl, mut gt) = (Vec::new(), Vec::new(), Vec::new());
    let ga = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for a in 0..n {
        let r = 0.036 + 0.008 * rnd();
        let mut c = [(a / 2) as f64 * 0.2, 0.0, 1.0 + (a % 2) as f64 * 0.4];
        if a % 7 == 1 {
            // touching the previous apple: a double cluster
            c = [c[0] - 0.2 + 2.0 * r + 0.001, 0.0, c[2] - 0.4];
        }
        let m = 900;
        for i in 0..m {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / m as f64;
            let rr = (1.0 - z * z).sqrt();
            let (sn, cs) = (ga * i as f64).sin_cos();
            let u = [rr * cs, rr * sn, z];
            if u[1].abs() < 0.05 {
                continue;
            }
            let d = r + 0.001 * (rnd() - 0.5);
            xyz.push([
                (c[0] + d * u[0]) as f32,
                (c[1] + d * u[1]) as f32,
                (c[2] + d * u[2]) as f32,
            ]);
            refl.push((66.0 + 6.0 * rnd()) as f32);
        }
        let h = r + 0.005;
        gt.push(GtFruit {
            name: format!("apple_{a:03}"),
            center: c,
            bbox_min: [c[0] - h, c[1] - h, c[2] - h],
            bbox_max: [c[0] + h, c[1] + h, c[2] + h],
        });
    }
    // Bright flat patches (sign boards, wet leaves): clusters that are not fruit.
    for b in 0..n / 4 {
        let c = [(b * 2) as f64 * 0.2 + 0.1, 0.3, 1.7];
        for i in 0..400 {
            let (rad, ang) = (0.04 * ((i as f64 + 0.5) / 400.0).sqrt(), ga * i as f64);
            xyz.push([
                (c[0] + rad * ang.cos()) as f32,
                c[1] as f32,
                (c[2] + rad * ang.sin()) as f32,
            ]);
            refl.push((63.0 + 4.0 * rnd()) as f32);
        }
    }
    let len = (n / 2) as f64 * 0.2 + 0.2;
    for i in 0..40_000 {
        xyz.push([
            (rnd() * len - 0.1) as f32,
            (rnd() - 0.5) as f32,
            (0.6 + rnd() * 1.4) as f32,
        ]);
        refl.push(if i % 50 == 0 {
            61.0 + 5.0 * rnd() as f32
        } else {
            30.0 + 15.0 * rnd() as f32
        });
    }
    let mut cloud = PointCloud::from_xyz(Frame::Local, xyz);
    cloud.reflectance = Some(refl);
    (cloud, gt)
}

fn write_scene(
    dir: &Path,
    name: &str,
    n: usize,
    seed: u64,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let (cloud, gt) = scene(n, seed);
    let cp = dir.join(format!("{name}.ply"));
    pointcloud::io::write(&cp, &cloud, None).unwrap();
    let gd = dir.join(format!("{name}_gt"));
    std::fs::create_dir_all(&gd).unwrap();
    for f in &gt {
        pointcloud::gt::write_annotation(&gd.join(format!("{}.txt", f.name)), f).unwrap();
    }
    (cp, gd)
}

fn run_json(cmd: &mut Command) -> serde_json::Value {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

#[test]
fn detect_writes_detections_cloud_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let (cp, gd) = write_scene(dir.path(), "tree", 40, 1);
    let dets = dir.path().join("dets.json");
    let v = run_json(bin().args([
        "detect",
        cp.to_str().unwrap(),
        "--gt",
        gd.to_str().unwrap(),
        "--field-count",
        "45",
        "-o",
        dets.to_str().unwrap(),
        "--json",
        // Whole synthetic spheres (no scanner): the paper's preset; the transfer default is
        // scored on simulated scans in tests/transfer.rs.
        "--preset",
        "p4",
    ]));
    assert_eq!(v["provenance"], "lidar:p4-m2+fp-thresholds");
    let m = &v["metrics"];
    support::assert_has_keys(m, support::METRIC_KEYS);
    support::assert_has_keys(m, support::P4_METRIC_KEYS);
    assert_eq!(m["fruits"], 40);
    assert!(m["recall"].as_f64().unwrap() > 0.8, "{m}");
    assert!(m["precision"].as_f64().unwrap() > 0.8, "{m}");
    assert_eq!(v["field_metrics"]["fruits"], 45);
    let d = pointcloud::detection::read_json(&dets).unwrap();
    assert_eq!(d.len() as u64, v["detections"].as_u64().unwrap());
    // Mass (issue 19 item 3): every fruit-sized sphere fit has m = ρ·k·(π/6)·d³ (Fuji defaults),
    // the others none.
    let model = cluster::mass::MassModel::new(&Default::default()).unwrap();
    let mut weighed = 0;
    for x in &d {
        let want = x.sphere.and_then(|s| model.mass_g(s.diameter));
        assert_eq!(x.mass_g, want, "detection {}", x.id);
        if let (Some(m), Some(s)) = (x.mass_g, x.sphere) {
            let cm = s.diameter * 100.0;
            assert!((m - 0.86 * std::f64::consts::PI / 6.0 * cm.powi(3)).abs() < 1e-9);
            weighed += 1;
        }
    }
    // (Most of this scene's clusters are refused by the sphere fit; the fitted ones weigh.)
    assert!(weighed > 0, "none of {} weighed", d.len());
    let cloud = pointcloud::io::read(&dir.path().join("dets.clusters.ply"), None).unwrap();
    let ids = cloud.cluster_id.expect("cluster_id column");
    assert!(ids.iter().any(|&i| i >= 0) && ids.iter().any(|&i| i < 0));
    // CSV output and the thread-count independence of the bytes.
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    for (p, t) in [(&a, "1"), (&b, "2")] {
        let st = bin()
            .args([
                "detect",
                cp.to_str().unwrap(),
                "--threads",
                t,
                "--preset",
                "p4",
                "--no-cloud",
                "-o",
                p.to_str().unwrap(),
            ])
            .status()
            .unwrap();
        assert!(st.success());
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The CSV adds a mass_g column after the existing ones, filled where a mass was computed.
    let text = std::fs::read_to_string(&a).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(",diameter_m,fit_residual_m,visible_share,provenance,mass_g"));
    let masses = text
        .lines()
        .skip(1)
        .filter(|l| {
            l.rsplit(',')
                .next()
                .is_some_and(|m| m.parse::<f64>().is_ok())
        })
        .count();
    assert_eq!(masses, weighed);
}

/// `--cloud-points kept` writes the rows of the full labelled cloud whose points passed the
/// reflectance threshold, each with its `input_index`; every other row of the full cloud reads
/// −1 / −1.
#[test]
fn detect_cloud_points_kept_is_the_labelled_cloud_without_the_filtered_points() {
    let dir = tempfile::tempdir().unwrap();
    let (cp, _) = write_scene(dir.path(), "tree", 30, 4);
    let (all, kept) = (dir.path().join("all.json"), dir.path().join("kept.json"));
    for (o, mode) in [(&all, "all"), (&kept, "kept")] {
        run_json(bin().args([
            "detect",
            cp.to_str().unwrap(),
            "--preset",
            "p4",
            "--cloud-points",
            mode,
            "--json",
            "-o",
            o.to_str().unwrap(),
        ]));
    }
    assert_eq!(std::fs::read(&all).unwrap(), std::fs::read(&kept).unwrap());
    let a = pointcloud::io::read(&dir.path().join("all.clusters.ply"), None).unwrap();
    let k = pointcloud::io::read(&dir.path().join("kept.clusters.ply"), None).unwrap();
    let idx: Vec<usize> = k
        .extra("input_index")
        .unwrap()
        .iter()
        .map(|&i| i as usize)
        .collect();
    assert!(
        !idx.is_empty() && idx.len() < a.len(),
        "{} of {}",
        idx.len(),
        a.len()
    );
    assert!(idx.windows(2).all(|w| w[0] < w[1]));
    let (ac, kc) = (a.cluster_id.clone().unwrap(), k.cluster_id.clone().unwrap());
    let (ad, kd) = (
        a.extra("detection_id").unwrap(),
        k.extra("detection_id").unwrap(),
    );
    let mut in_kept = vec![false; a.len()];
    for (j, &i) in idx.iter().enumerate() {
        in_kept[i] = true;
        assert_eq!(a.xyz[i], k.xyz[j], "point {i}");
        assert_eq!((ac[i], ad[i]), (kc[j], kd[j]), "point {i}");
    }
    assert!(kc.iter().any(|&c| c >= 0));
    for i in (0..a.len()).filter(|&i| !in_kept[i]) {
        assert_eq!(
            (ac[i], ad[i]),
            (-1, -1.0),
            "point {i} is not in the kept cloud"
        );
    }
    let e = bin()
        .args([
            "detect",
            cp.to_str().unwrap(),
            "--cloud-points",
            "some",
            "-o",
        ])
        .arg(dir.path().join("x.json"))
        .output()
        .unwrap();
    assert!(!e.status.success());
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(msg.contains("possible values: all, kept"), "{msg}");
}

#[test]
fn train_then_detect_with_svms() {
    let dir = tempfile::tempdir().unwrap();
    let (c1, g1) = write_scene(dir.path(), "t1", 40, 2);
    let (c2, g2) = write_scene(dir.path(), "t2", 40, 3);
    let (c3, g3) = write_scene(dir.path(), "t3", 40, 4);
    let models = dir.path().join("models.json");
    let v = run_json(bin().args([
        "train",
        "--cloud",
        c1.to_str().unwrap(),
        "--gt",
        g1.to_str().unwrap(),
        "--cloud",
        c2.to_str().unwrap(),
        "--gt",
        g2.to_str().unwrap(),
        "-o",
        models.to_str().unwrap(),
        "--json",
    ]));
    assert!(v["report"]["parts"].as_u64().unwrap() > 50, "{v}");
    let dets = dir.path().join("p5.json");
    let v = run_json(bin().args([
        "detect",
        c3.to_str().unwrap(),
        "--preset",
        "p5",
        "--split",
        "svm",
        "--fp",
        "svm",
        "--model",
        models.to_str().unwrap(),
        "--gt",
        g3.to_str().unwrap(),
        "--no-cloud",
        "-o",
        dets.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["provenance"], "lidar:p5-svm+fp-svm");
    assert!(
        v["metrics"]["f1"].as_f64().unwrap() > 0.7,
        "{}",
        v["metrics"]
    );
}

#[test]
fn bad_input_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let (cp, _) = write_scene(dir.path(), "x", 2, 5);
    let out = bin()
        .args([
            "detect",
            cp.to_str().unwrap(),
            "--split",
            "svm",
            "-o",
            dir.path().join("d.json").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--model"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = bin()
        .args([
            "detect",
            cp.to_str().unwrap(),
            "-o",
            dir.path().join("d.xyz").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let bad = dir.path().join("m.json");
    std::fs::write(&bad, "{not json").unwrap();
    let out = bin()
        .args([
            "detect",
            cp.to_str().unwrap(),
            "--model",
            bad.to_str().unwrap(),
            "-o",
            dir.path().join("d.json").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("m.json"));
}

/// The CLI streams its inputs (cluster::stream: chunks, only the points above the reflectance
/// threshold held); its detections, metrics and labelled cloud must equal the whole-cloud
/// pipeline on the merged files, byte for byte, whatever the chunk size.
#[test]
fn streamed_detect_equals_the_whole_cloud_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let (c1, g1) = write_scene(dir.path(), "e", 30, 7);
    // The second pass as LAS, 120 m away (another origin), with an extra column.
    let (mut cloud2, _) = scene(20, 8);
    cloud2.origin = [120.0, -40.0, 3.0];
    let n2 = cloud2.len();
    cloud2.set_extra("range", (0..n2).map(|i| (i % 97) as f64 * 0.25).collect());
    let c2 = dir.path().join("w.las");
    pointcloud::io::write(&c2, &cloud2, None).unwrap();

    let merged = {
        let a = pointcloud::io::read(&c1, None).unwrap();
        let b = pointcloud::io::read(&c2, None).unwrap();
        PointCloud::concat(&[a, b], Some(&[0, 1])).unwrap()
    };
    let cfg = cluster::pipeline::DetectConfig::default();
    let want = cluster::pipeline::detect(&merged, &cfg, None).unwrap();
    assert!(want.detections.len() > 20, "{}", want.detections.len());
    let want_json = dir.path().join("want.json");
    pointcloud::detection::write_json(&want_json, &want.detections).unwrap();
    let gt = pointcloud::gt::read_annotations(&g1).unwrap();
    let want_m = cluster::eval::evaluate_cloud(&merged, &want.detections, &gt, &Default::default())
        .unwrap()
        .metrics;
    let mut labelled = merged.clone();
    labelled.cluster_id = Some(want.cluster_ids.clone());
    labelled.set_extra(
        "detection_id",
        want.detection_ids.iter().map(|&d| f64::from(d)).collect(),
    );

    for (chunk, out_ext) in [("777", "ply"), ("100000", "las")] {
        let want_cloud = dir.path().join(format!("want.{out_ext}"));
        pointcloud::io::write(&want_cloud, &labelled, None).unwrap();
        let got_cloud = dir.path().join(format!("got{chunk}.{out_ext}"));
        let v = run_json(bin().args([
            "detect",
            c1.to_str().unwrap(),
            c2.to_str().unwrap(),
            "--chunk-points",
            chunk,
            "--gt",
            g1.to_str().unwrap(),
            "-o",
            got_cloud.to_str().unwrap(),
            "--json",
        ]));
        let got_json = got_cloud.with_extension("json");
        assert_eq!(
            std::fs::read(&got_json).unwrap(),
            std::fs::read(&want_json).unwrap(),
            "detections, chunk {chunk}"
        );
        assert_eq!(
            std::fs::read(&got_cloud).unwrap(),
            std::fs::read(&want_cloud).unwrap(),
            "labelled cloud, chunk {chunk}"
        );
        assert_eq!(v["summary"]["n_input"], merged.len(), "{v}");
        assert_eq!(v["summary"]["n_reflectance"], want.summary.n_reflectance);
        assert_eq!(v["summary"]["n_sor"], want.summary.n_sor);
        assert_eq!(v["summary"]["n_clusters"], want.summary.n_clusters);
        assert_eq!(v["metrics"], serde_json::to_value(&want_m).unwrap());
    }
}
