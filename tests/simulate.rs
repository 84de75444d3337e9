//! `fruitcloud simulate`: real formats, reproducible bytes, and the pcap it writes decoded by the
//! velodyne_decoder peer to the expected point count and times.

mod support;

use std::path::Path;
use std::process::Command;

const CONFIG: &str = "[simulate]\nseed = 5\n[simulate.mtls]\nspeed_m_s = 2.0\n";

fn simulate(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let cfg = dir.join("sim.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["simulate", "--trees", "1", "--json", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .expect("run fruitcloud");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn files(summary: &serde_json::Value) -> Vec<String> {
    summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn writes_every_format_and_same_seed_gives_identical_bytes() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let passes = ["--passes", "h1-e,h2-w-af"];
    let sa = simulate(a.path(), &passes);
    let sb = simulate(b.path(), &passes);
    let fa = files(&sa);
    assert_eq!(fa, files(&sb));
    for want in [
        "lidar/h1-e.pcap",
        "lidar/h1-e.mcap",
        "lidar/h2-w-af.pcap",
        "gnss/h1-e.txt",
        "gnss/h2-w-af.nmea",
        "truth/h1-e_points.ply",
        "truth/trajectory_h2-w-af.csv",
        "truth/visibility.csv",
        "gt/field_counts.csv",
        "gt/annotations/Tree01/fruit_0001.txt",
        "scene.json",
    ] {
        assert!(fa.iter().any(|f| f == want), "{want} missing from {fa:?}");
    }
    for f in &fa {
        let x = std::fs::read(a.path().join("out").join(f)).unwrap();
        let y = std::fs::read(b.path().join("out").join(f)).unwrap();
        if f.ends_with(".mcap") {
            // The mcap crate (0.24) writes the summary's schema and channel records in HashMap
            // order, so only the data section (header, chunks, message indexes) is compared byte
            // for byte: it ends where the footer's summary_start points.
            assert_eq!(x.len(), y.len(), "{f}: sizes differ");
            let start = |v: &[u8]| {
                u64::from_le_bytes(v[v.len() - 28..v.len() - 20].try_into().unwrap()) as usize
            };
            assert_eq!(start(&x), start(&y), "{f}: summary offsets differ");
            assert!(
                x[..start(&x)] == y[..start(&y)],
                "{f}: data sections differ"
            );
            continue;
        }
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
    // Counts: 139 fruits (the first field count), one annotation each.
    assert_eq!(sa["fruits"], 139);
    let ann = fa
        .iter()
        .filter(|f| f.starts_with("gt/annotations/Tree01/"))
        .count();
    assert_eq!(ann, 139);
    let fc = pointcloud::FieldCounts::read(&a.path().join("out/gt/field_counts.csv")).unwrap();
    assert_eq!(fc.get("Tree01"), Some(139));
    let gt = pointcloud::gt::read_annotations(&a.path().join("out/gt/annotations/Tree01")).unwrap();
    assert_eq!(gt.len(), 139);
    assert!(
        gt.iter()
            .all(|g| (g.bbox_max[2] - g.bbox_min[2] - 0.08).abs() < 0.03)
    );
    // UTM near Lleida.
    assert!(
        (gt[0].center[0] - 300_500.0).abs() < 5.0 && (gt[0].center[1] - 4_611_000.0).abs() < 5.0
    );
    // GRAP TXT: 6 columns, 20 Hz.
    let txt = std::fs::read_to_string(a.path().join("out/gnss/h1-e.txt")).unwrap();
    let rows: Vec<Vec<f64>> = txt
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.iter().all(|r| r.len() == 6));
    let t = |r: &Vec<f64>| {
        let v = r[0];
        (v / 10000.0).floor() * 3600.0 + ((v / 100.0).floor() % 100.0) * 60.0 + v % 100.0
    };
    assert!((t(&rows[1]) - t(&rows[0]) - 0.05).abs() < 1e-6);
    assert!(
        rows.iter().all(|r| (r[2] - 300_502.4).abs() < 0.2),
        "East pass at E0 + 2.4 m"
    );
    // A different seed changes the packets.
    let c = tempfile::tempdir().unwrap();
    let sc = simulate(c.path(), &["--passes", "h1-e", "--seed", "6"]);
    assert_ne!(
        std::fs::read(a.path().join("out/lidar/h1-e.pcap")).unwrap(),
        std::fs::read(c.path().join("out/lidar/h1-e.pcap")).unwrap()
    );
    assert_eq!(sc["seed"], 6);
}

#[test]
fn unknown_pass_and_cameras_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["simulate", "--passes", "h3-e", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("h3-e") && err.contains("h1-e"), "{err}");
    // --masks-only is a mode of the photo stage: a usage error without --cameras.
    let out = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["simulate", "--masks-only", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--cameras"), "{err}");
    let help = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["simulate", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("--cameras --masks-only --resolution 5184x3456"),
        "{help}"
    );
}

const VD: &str = r#"
import sys, numpy as np, velodyne_decoder as vd
cfg = vd.Config(model=vd.Model.VLP16, min_range=0.1, max_range=200.0)
n = 0; tmin = 1e18; tmax = -1e18; isum = 0.0
for stamp, pts in vd.read_pcap(sys.argv[1], cfg, as_pcl_structs=True):
    t = stamp.device + pts['time'].astype(np.float64)
    n += len(pts); isum += float(pts['intensity'].astype(np.float64).sum())
    if len(pts): tmin = min(tmin, t.min()); tmax = max(tmax, t.max())
print(n, repr(float(tmin)), repr(float(tmax)), repr(float(isum)))
"#;

#[test]
fn pcap_decodes_with_velodyne_decoder_to_the_simulated_points() {
    let Some(py) = support::peer_python(&["velodyne_decoder", "numpy"]) else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let s = simulate(d.path(), &["--passes", "h1-w"]);
    let pcap = d.path().join("out/lidar/h1-w.pcap");
    let got = support::run_python(&py, VD, &[pcap.to_str().unwrap()]);
    let f: Vec<f64> = got.split_whitespace().map(|v| v.parse().unwrap()).collect();
    let returns = s["passes"][0]["stats"]["returns"].as_u64().unwrap();
    assert_eq!(f[0] as u64, returns, "velodyne_decoder point count");
    // Times and intensities against the truth cloud.
    let truth = pointcloud::io::read(&d.path().join("out/truth/h1-w_points.ply"), None).unwrap();
    assert_eq!(truth.len() as u64, returns);
    let times = truth.time.as_ref().unwrap();
    let hour = (times[0] / 3600.0).floor() * 3600.0;
    let (t0, t1) = times
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &t| (a.min(t), b.max(t)));
    // velodyne_decoder stamps are absolute (UTC from the position packets' NMEA) or past the
    // hour depending on what it finds: compare within the hour.
    let (f1, f2) = (f[1].rem_euclid(3600.0), f[2].rem_euclid(3600.0));
    assert!(
        (f1 - (t0 - hour)).abs() < 2e-6,
        "first point time {} vs {}",
        f1,
        t0 - hour
    );
    assert!(
        (f2 - (t1 - hour)).abs() < 2e-6,
        "last point time {} vs {}",
        f2,
        t1 - hour
    );
    let isum: f64 = truth
        .reflectance
        .as_ref()
        .unwrap()
        .iter()
        .map(|&r| f64::from(r))
        .sum();
    assert_eq!(f[3], isum, "sum of intensities");
}

/// A small photo set: 1 tree, 2 pitches, a position every 0.5 m, 320×213.
const CAM_CONFIG: &str = "[simulate]\nseed = 5\n[simulate.cameras]\nspacing_m = 0.5\n\
pitches_deg = [-5.0, 20.0]\n[simulate.scene.canopy]\nleaves_per_tree = 6000\n";

fn simulate_cameras(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let cfg = dir.join("sim.toml");
    std::fs::write(&cfg, CAM_CONFIG).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args([
            "simulate",
            "--trees",
            "1",
            "--cameras",
            "--resolution",
            "320x213",
            "--json",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .expect("run fruitcloud");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

const PYCOLMAP_PROJECT: &str = r#"
import sys, json, numpy as np, pycolmap
rec = pycolmap.Reconstruction(sys.argv[1])
pts = np.array(json.loads(open(sys.argv[2]).read()), dtype=np.float64)
out = {}
for iid in sorted(rec.images):
    img = rec.images[iid]
    cam = rec.cameras[img.camera_id]
    pc = img.cam_from_world() * pts
    px = [cam.img_from_cam(p) for p in pc]
    out[img.name] = {"w": cam.width, "h": cam.height, "model": cam.model.name,
                     "px": [None if p is None else [float(p[0]), float(p[1])] for p in px]}
print(json.dumps({"images": out, "points": len(rec.points3D)}))
"#;

/// The photo path: contract files, identical bytes per seed, masks and sidecars readable by the
/// project crate; the COLMAP model (text and binary) read by pycolmap projects the true fruit
/// centres onto the fruit in the truth masks; the Metashape and Bundler files read back by the
/// project readers give the same projections.
#[test]
fn cameras_write_a_photo_set_that_pycolmap_and_our_readers_agree_on() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = simulate_cameras(a.path(), &[]);
    // One thread against the default pool: the bytes must not depend on the thread count.
    let sb = simulate_cameras(b.path(), &["--threads", "1"]);
    let fa = files(&sa);
    assert_eq!(fa, files(&sb));
    assert!(
        sa["passes"].as_array().unwrap().is_empty(),
        "--cameras alone: no LiDAR pass"
    );
    for want in [
        "photos/E_0001_p1.png",
        "masks/E_0001_p1.png",
        "masks/E_0001_p1.json",
        "truth/masks/W_0001_p2.png",
        "cameras/colmap/cameras.txt",
        "cameras/colmap/images.txt",
        "cameras/colmap/points3D.txt",
        "cameras/colmap_bin/cameras.bin",
        "cameras/colmap_bin/images.bin",
        "cameras/colmap_bin/points3D.bin",
        "cameras/metashape.xml",
        "cameras/bundler.out",
        "cameras/bundler_list.txt",
        "sfm/cloud.ply",
        "truth/visibility.csv",
        "truth/visibility_photos.csv",
        "gt/field_counts.csv",
        "gt/annotations/Tree01/fruit_0001.txt",
    ] {
        assert!(fa.iter().any(|f| f == want), "{want} missing");
    }
    for f in &fa {
        let x = std::fs::read(a.path().join("out").join(f)).unwrap();
        let y = std::fs::read(b.path().join("out").join(f)).unwrap();
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
    let out = a.path().join("out");
    let photos = sa["photos"]["photos"].as_u64().unwrap() as usize;
    assert!(photos >= 16, "{photos} photos");
    // Masks: 16-bit PNG + sidecar scores for every instance.
    let m = project::mask::read_png(&out.join("masks/E_0002_p1.png")).unwrap();
    assert_eq!((m.width, m.height), (320, 213));
    for l in 1..=m.max_label() {
        assert!(m.scores.contains_key(&l), "instance {l} has a score");
    }
    let raw = std::fs::read(out.join("truth/masks/E_0002_p1.png")).unwrap();
    assert_eq!(raw[24], 16, "truth masks are 16-bit PNG");
    let truth =
        |stem: &str| project::mask::read_png(&out.join(format!("truth/masks/{stem}.png"))).unwrap();
    // Fruit centres (UTM) from the GRAP annotations.
    let gt = pointcloud::gt::read_annotations(&out.join("gt/annotations/Tree01")).unwrap();
    let mut ids = Vec::new();
    let mut centres = Vec::new();
    for g in &gt {
        ids.push(g.name.trim_start_matches("fruit_").parse::<u16>().unwrap());
        centres.push(g.center);
    }
    // Nearly unoccluded (photo, fruit) pairs from truth/visibility_photos.csv.
    let vis = std::fs::read_to_string(out.join("truth/visibility_photos.csv")).unwrap();
    let mut clear: Vec<(String, u16)> = Vec::new();
    for l in vis.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (fp, share): (u32, f64) = (f[4].parse().unwrap(), f[5].parse().unwrap());
        if share >= 0.95 && fp >= 12 {
            clear.push((f[0].to_string(), f[1].parse().unwrap()));
        }
    }
    assert!(clear.len() >= 20, "{} clear views", clear.len());
    let list = out.join("cameras/bundler_list.txt");
    let cams =
        |p: &str| project::camera::read(&out.join(p), Some(&list), &|_| Some((320, 213))).unwrap();
    let meta = cams("cameras/metashape.xml");
    let bundler = cams("cameras/bundler.out");
    let ours = cams("cameras/colmap");
    assert_eq!(ours.cameras.len(), photos);
    assert_eq!(meta.cameras.len(), photos);
    assert_eq!(bundler.cameras.len(), photos);
    let find = |set: &project::camera::CameraSet, name: &str| {
        set.cameras
            .iter()
            .find(|c| c.image_name == name || c.stem() == project::camera::image_stem(name))
            .cloned()
            .unwrap()
    };
    let Some(py) = support::peer_python(&["pycolmap", "numpy"]) else {
        return;
    };
    let pts = a.path().join("centres.json");
    std::fs::write(&pts, serde_json::to_string(&centres).unwrap()).unwrap();
    for model in ["cameras/colmap", "cameras/colmap_bin"] {
        let got = support::run_python(
            &py,
            PYCOLMAP_PROJECT,
            &[out.join(model).to_str().unwrap(), pts.to_str().unwrap()],
        );
        let v: serde_json::Value = serde_json::from_str(&got).unwrap();
        let images = v["images"].as_object().unwrap();
        assert_eq!(images.len(), photos);
        assert!(v["points"].as_u64().unwrap() > 100, "sparse points");
        let mut checked = 0;
        for (stem, id) in &clear {
            let name = format!("{stem}.png");
            let e = &images[&name];
            assert_eq!((e["w"].as_u64(), e["h"].as_u64()), (Some(320), Some(213)));
            assert_eq!(e["model"], "SIMPLE_RADIAL");
            let k = ids.iter().position(|x| x == id).unwrap();
            let px = &e["px"][k];
            let uv = [px[0].as_f64().unwrap(), px[1].as_f64().unwrap()];
            // Label at the projected centre = that fruit.
            let tm = truth(stem);
            assert_eq!(
                tm.get(uv[0] as u32, uv[1] as u32),
                *id,
                "{model} {name}: centre of fruit {id} at {uv:?}"
            );
            // Metashape and Bundler read back by the project readers project alike.
            for (what, set) in [
                ("colmap", &ours),
                ("metashape", &meta),
                ("bundler", &bundler),
            ] {
                let c = find(set, &name);
                let q = c.project(centres[k]).unwrap();
                let err = ((q[0] - uv[0]).powi(2) + (q[1] - uv[1]).powi(2)).sqrt();
                // Bundler's translation holds UTM-sized numbers in its own frame: 1e-6 px of
                // round-off there; COLMAP and Metashape agree to 1e-6 px.
                let tol = if what == "bundler" { 1e-4 } else { 1e-6 };
                assert!(err < tol, "{what} {name}: {q:?} vs pycolmap {uv:?}");
            }
            checked += 1;
        }
        assert!(checked >= 20);
    }
    // The SfM-like cloud: x y z rgb label, fruit points on the fruit surfaces.
    let cloud = pointcloud::io::read(&out.join("sfm/cloud.ply"), None).unwrap();
    assert!(cloud.rgb.is_some() && cloud.label.is_some());
    let labels = cloud.label.as_ref().unwrap();
    let mut on = 0usize;
    let mut fruit_pts = 0usize;
    for (i, &l) in labels.iter().enumerate() {
        if l >= 1 {
            fruit_pts += 1;
            let k = ids.iter().position(|x| i32::from(*x) == l).unwrap();
            let p = cloud.position(i);
            let c = centres[k];
            let r = gt[k].bbox_max[0] - c[0];
            let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
            if (d - r).abs() < 0.008 {
                on += 1;
            }
        }
    }
    assert!(fruit_pts > 1000, "{fruit_pts} fruit points");
    assert!(
        on as f64 > 0.99 * fruit_pts as f64,
        "{on} of {fruit_pts} on the surface"
    );
}

/// `--cameras --masks-only` (issue 7, the P7 speed input): the same masks, sidecars, truth masks,
/// visibility and camera poses, byte for byte, as the full photo render of the same scene and
/// seed (with false blobs, whose sites the masks-only render traces on demand), no photos/, and
/// the SfM cloud with the same positions and labels but no colour. One thread against the
/// default pool for the masks-only run.
#[test]
fn masks_only_writes_the_full_renders_masks_byte_for_byte() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let blobs = ["--false-blobs", "3"];
    let sa = simulate_cameras(a.path(), &blobs);
    let sb = simulate_cameras(
        b.path(),
        &[&blobs[..], &["--masks-only", "--threads", "1"]].concat(),
    );
    let (fa, fb) = (files(&sa), files(&sb));
    let expected: Vec<&String> = fa.iter().filter(|f| !f.starts_with("photos/")).collect();
    assert_eq!(fb.iter().collect::<Vec<_>>(), expected, "masks-only files");
    assert!(fa.iter().any(|f| f.starts_with("photos/")));
    let (pa, pb) = (&sa["photos"], &sb["photos"]);
    assert_eq!(pb["masks_only"], true);
    assert_eq!(pa["masks_only"], false);
    for k in [
        "photos",
        "fruits_visible",
        "detections_fruit",
        "detections_merged",
        "detections_false_blob",
        "missed_views",
        "sfm_points",
        "sfm_fruit_points",
    ] {
        assert_eq!(pa[k], pb[k], "summary {k}");
    }
    assert!(pb["detections_false_blob"].as_u64().unwrap() >= 10);
    let (ra, rb) = (
        pa["primary_rays"].as_u64().unwrap(),
        pb["primary_rays"].as_u64().unwrap(),
    );
    assert!(rb * 2 < ra, "masks-only traced {rb} of {ra} primary rays");
    let (oa, ob) = (a.path().join("out"), b.path().join("out"));
    let mut same = 0;
    for f in &fb {
        let (x, y) = (
            std::fs::read(oa.join(f)).unwrap(),
            std::fs::read(ob.join(f)).unwrap(),
        );
        // Colours: the SfM cloud and the sparse points of the camera files; scene.json holds
        // the config (masks_only).
        let coloured = f.starts_with("sfm/")
            || f.ends_with("points3D.txt")
            || f.ends_with("points3D.bin")
            || f.ends_with("bundler.out")
            || f == "scene.json";
        if coloured {
            continue;
        }
        assert!(
            x == y,
            "{f} differs between the full and the masks-only render"
        );
        same += 1;
    }
    assert!(
        same >= 3 * pa["photos"].as_u64().unwrap() as usize,
        "{same} files compared"
    );
    let ca = pointcloud::io::read(&oa.join("sfm/cloud.ply"), None).unwrap();
    let cb = pointcloud::io::read(&ob.join("sfm/cloud.ply"), None).unwrap();
    assert!(ca.rgb.is_some() && cb.rgb.is_none());
    assert_eq!(ca.len(), cb.len());
    assert!(ca.origin == cb.origin && ca.xyz == cb.xyz && ca.label == cb.label);
    // The COLMAP sparse points: same ids and positions, no colour.
    let pts = |o: &Path| {
        let t = std::fs::read_to_string(o.join("cameras/colmap/points3D.txt")).unwrap();
        t.lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split(' ').take(4).collect::<Vec<_>>().join(" "))
            .collect::<Vec<_>>()
    };
    assert_eq!(pts(&oa), pts(&ob));
}

/// One RGB-D capture of one tree, noise off so the range model is checked exactly.
const RGBD_CONFIG: &str = "[simulate]\nseed = 5\n[simulate.rgbd]\nsides = [\"E\"]\n\
heights_m = [1.2]\nspacing_m = 5.0\ndepth_noise = [0.0, 0.0]\nir_noise_sd = 0.0\n";

fn simulate_rgbd(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let cfg = dir.join("sim.toml");
    std::fs::write(&cfg, RGBD_CONFIG).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["simulate", "--trees", "1", "--rgbd", "--json", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .expect("run fruitcloud");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// `simulate --rgbd`: every listed file exists with its size, same bytes whatever the thread
/// count; the depth PNG is 16-bit 512×424 in mm and, on ground pixels, equals the range model
/// `z = h / ((row + 0.5 − cy) / fy)` of a level camera at height `h` over the plane z = 0, and
/// the IR PNG `E = gain · ρ_ground/100 · cos θ / R²`; the cloud holds one point per valid depth
/// pixel, at that depth.
#[test]
fn rgbd_writes_kinect_like_captures_that_follow_the_range_model() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = simulate_rgbd(a.path(), &[]);
    let sb = simulate_rgbd(b.path(), &["--threads", "1"]);
    let fa = files(&sa);
    assert_eq!(fa, files(&sb));
    let out = a.path().join("out");
    for f in sa["files"].as_array().unwrap() {
        let p = f["path"].as_str().unwrap();
        let len = std::fs::metadata(out.join(p)).unwrap().len();
        assert_eq!(
            len,
            f["bytes"].as_u64().unwrap(),
            "{p}: size in the summary"
        );
        let x = std::fs::read(out.join(p)).unwrap();
        let y = std::fs::read(b.path().join("out").join(p)).unwrap();
        assert!(x == y, "{p} differs between 1 thread and the default pool");
    }
    assert!(sa["passes"].as_array().unwrap().is_empty());
    assert_eq!(sa["rgbd"]["captures"], 1);
    assert_eq!(sa["rgbd"]["depth_size"], serde_json::json!([512, 424]));
    assert_eq!(sa["rgbd"]["color_size"], serde_json::json!([1920, 1080]));
    let name = "K_E_0001_h1";
    for want in [
        format!("rgbd/color/{name}_color.png"),
        format!("rgbd/depth/{name}_depth.png"),
        format!("rgbd/ir/{name}_ir.png"),
        format!("rgbd/cloud/{name}.ply"),
        format!("rgbd/boxes/{name}_color.csv"),
        format!("rgbd/truth/masks/{name}_color.png"),
        "rgbd/cameras/colmap/cameras.txt".into(),
        "rgbd/cameras/colmap_bin/images.bin".into(),
        "rgbd/cameras/metashape.xml".into(),
        "rgbd/cameras/bundler.out".into(),
        "rgbd/captures.csv".into(),
        "rgbd/visibility.csv".into(),
        "scene.json".into(),
    ] {
        assert!(fa.contains(&want), "{want} missing from {fa:?}");
    }
    // Images: 16-bit depth and IR at 512×424, 8-bit colour at 1920×1080.
    let open = |p: String| image::open(out.join(p)).unwrap();
    let depth = open(format!("rgbd/depth/{name}_depth.png"));
    assert!(matches!(depth, image::DynamicImage::ImageLuma16(_)));
    let depth = depth.into_luma16();
    assert_eq!(depth.dimensions(), (512, 424));
    let ir = open(format!("rgbd/ir/{name}_ir.png"));
    assert!(matches!(ir, image::DynamicImage::ImageLuma16(_)));
    let ir = ir.into_luma16();
    let color = open(format!("rgbd/color/{name}_color.png"));
    assert!(matches!(color, image::DynamicImage::ImageRgb8(_)));
    assert_eq!((color.width(), color.height()), (1920, 1080));
    // The parameters come from the run's own scene.json (defaults live in the Rust config).
    let scene: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap();
    let rc = &scene["config"]["rgbd"];
    let k: Vec<f64> = serde_json::from_value(rc["depth_intrinsics"].clone()).unwrap();
    let (fx, fy, cx, cy) = (k[0], k[1], k[2], k[3]);
    let h = rc["heights_m"][0].as_f64().unwrap();
    let gain = rc["ir_gain"].as_f64().unwrap();
    let rho_g = scene["config"]["reflectance"]["ground"]["rho_mean"]
        .as_f64()
        .unwrap();
    let range: Vec<f64> = serde_json::from_value(rc["range_m"].clone()).unwrap();
    // The cloud: one point per valid depth pixel, in row-major order, with its label.
    let cloud = pointcloud::io::read(&out.join(format!("rgbd/cloud/{name}.ply")), None).unwrap();
    let valid: Vec<(u32, u32)> = (0..424)
        .flat_map(|r| (0..512).map(move |c| (c, r)))
        .filter(|&(c, r)| depth.get_pixel(c, r)[0] > 0)
        .collect();
    assert_eq!(
        cloud.len(),
        valid.len(),
        "one cloud point per valid depth pixel"
    );
    assert!(valid.len() > 512 * 424 / 4, "{} valid pixels", valid.len());
    let labels = cloud.label.as_ref().expect("label column");
    let refl = cloud.reflectance.as_ref().expect("reflectance = IR");
    let origin = scene["config"]["scene"]["utm_origin"][2].as_f64().unwrap();
    let mut ground = 0;
    for (i, &(c, r)) in valid.iter().enumerate() {
        let d_mm = f64::from(depth.get_pixel(c, r)[0]);
        assert!(
            (range[0] * 1000.0 - 1.0..=range[1] * 1000.0 + 1.0).contains(&d_mm),
            "pixel ({c}, {r}): {d_mm} mm outside the range window"
        );
        if labels[i] != pointcloud::label::OTHER {
            continue;
        }
        // Ground (z = 0) seen by a level camera at height h: z_cam = h / yn.
        let (xn, yn) = (
            (f64::from(c) + 0.5 - cx) / fx,
            (f64::from(r) + 0.5 - cy) / fy,
        );
        assert!(yn > 0.0, "ground below the horizon at row {r}");
        let z = h / yn;
        assert!(
            (d_mm - (z * 1000.0).round()).abs() <= 1.0,
            "pixel ({c}, {r}): depth {d_mm} mm, range model {:.1} mm",
            z * 1000.0
        );
        let norm = (xn * xn + yn * yn + 1.0).sqrt();
        let (range_m, cos) = (z * norm, yn / norm);
        let e = gain * rho_g / 100.0 * cos / (range_m * range_m);
        let got = f64::from(ir.get_pixel(c, r)[0]);
        assert!(
            (got - e).abs() <= 1.0 + 1e-6 * e,
            "pixel ({c}, {r}): IR {got}, model {e:.1}"
        );
        assert!((f64::from(refl[i]) - e).abs() <= 1e-3 * e + 0.5);
        // The cloud point lies on the ground, at the camera's depth.
        let p = cloud.position(i);
        assert!(
            (p[2] - origin).abs() < 0.005,
            "ground point at h = {}",
            p[2]
        );
        ground += 1;
    }
    assert!(ground > 1000, "{ground} ground pixels checked");
}
