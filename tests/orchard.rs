//! `fruitcloud simulate --rows` + `fruitcloud orchard` (issue 19 items 1-2, Must show): the
//! chain from a simulated orchard to its files, the GeoPackage read back by GDAL (pyogrio), the
//! resumable steps (a rerun does no work, a deleted output or a killed step's leftovers rerun
//! only what is needed, `--force` redoes all — always the same bytes, whatever the thread
//! count), a run SIGKILLed at several points and resumed (every file, step folders included,
//! byte-identical to a clean run's), the orchard map of `report.html` in headless Chromium, and
//! the manifest's errors.

#[path = "browser/mod.rs"]
mod browser;
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// A short scene: 1 tree per row, fewer leaves, a faster platform.
const SIM_CONFIG: &str = "[simulate]\n[simulate.mtls]\nspeed_m_s = 2.0\n\
    [simulate.scene.canopy]\nleaves_per_tree = 4000\ntop_height_m = 2.6\n\
    [simulate.scene.fruit]\ncounts = [40, 35]\n";

/// The orchard's files compared byte for byte (run.json holds the run's times).
const FILES: [&str; 6] = [
    "trees.csv",
    "orchard.json",
    "orchard.gpkg",
    "fruit.geojson",
    "trees.geojson",
    "report.html",
];

fn fruitcloud(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(args)
        .output()
        .expect("run fruitcloud")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "fruitcloud failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `simulate --rows 2 --trees 1 --seed 9` once for every test of this file.
fn orchard_sim() -> &'static Path {
    static SIM: OnceLock<PathBuf> = OnceLock::new();
    SIM.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let cfg = dir.join("sim.toml");
        std::fs::write(&cfg, SIM_CONFIG).unwrap();
        let out = dir.join("O");
        ok(fruitcloud(&[
            "simulate",
            "--rows",
            "2",
            "--trees",
            "1",
            "--seed",
            "9",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        out
    })
}

fn run_orchard(manifest: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "orchard",
        manifest.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = ok(fruitcloud(&args));
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

fn read_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    FILES
        .iter()
        .map(|f| {
            let p = dir.join(f);
            (
                f.to_string(),
                std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
            )
        })
        .collect()
}

fn assert_same(a: &[(String, Vec<u8>)], b: &[(String, Vec<u8>)], what: &str) {
    for ((name, x), (_, y)) in a.iter().zip(b) {
        assert!(x == y, "{what}: {name} differs");
    }
}

#[test]
fn simulate_rows_writes_offset_rows_and_a_manifest() {
    let o = orchard_sim();
    let manifest = std::fs::read_to_string(o.join("orchard.toml")).unwrap();
    assert!(manifest.contains("id = \"row_1\"") && manifest.contains("id = \"row_2\""));
    assert!(
        manifest.contains("capture = \"row_2/lidar/h1-w.pcap\""),
        "{manifest}"
    );
    let scene = |r: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(o.join(r).join("scene.json")).unwrap())
            .unwrap()
    };
    let (a, b) = (scene("row_1"), scene("row_2"));
    let e = |s: &serde_json::Value| s["config"]["scene"]["utm_origin"][0].as_f64().unwrap();
    // Default spacing: twice the scanner's 2.4 m distance from the row.
    assert!((e(&b) - e(&a) - 4.8).abs() < 1e-9, "{} {}", e(&a), e(&b));
    assert_ne!(a["config"]["seed"], b["config"]["seed"]);
    assert_ne!(
        std::fs::read(o.join("row_1/lidar/h1-e.pcap")).unwrap(),
        std::fs::read(o.join("row_2/lidar/h1-e.pcap")).unwrap()
    );
}

#[test]
fn orchard_chain_reruns_nothing_and_force_redoes_all() {
    let o = orchard_sim();
    let r = tempfile::tempdir().unwrap();
    let out = r.path().join("R");
    let first = run_orchard(&o.join("orchard.toml"), &out, &[]);
    assert_eq!(first["steps_run"], 7, "{first:#}");
    assert_eq!(first["steps_reused"], 0);
    assert_eq!(first["rows"], 2);
    assert_eq!(first["trees"], 2);
    let detections = first["detections"].as_u64().unwrap();
    assert!(detections > 10, "{first:#}");
    let csv = std::fs::read_to_string(out.join("trees.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines.next().unwrap().starts_with(
            "row,tree,name,detections,predicted_yield,mean_diameter_mm,mass_kg_detected,\
             mass_kg_count_corrected,canopy_height_m,canopy_width_m,canopy_area_m2"
        ),
        "{csv}"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let csv_det: u64 = rows.iter().map(|r| r[3].parse::<u64>().unwrap()).sum();
    assert!(csv_det <= detections && csv_det > 0);
    for r in &rows {
        let kg: f64 = r[6].parse().unwrap();
        // 35-40 apples of ~80 mm at 0.86 g/cm³ weigh ~9 kg; the detected share is less.
        assert!(kg > 0.2 && kg < 12.0, "{r:?}");
        let d: f64 = r[5].parse().unwrap();
        assert!(d > 50.0 && d < 110.0, "{r:?}");
    }
    let files = read_files(&out);

    // The GeoPackage and the GeoJSON through GDAL.
    if let Some(py) = support::peer_python(&["pyogrio"]) {
        let script = "import sys, json, pyogrio, pyogrio.raw\n\
            g = sys.argv[1]\n\
            layers = sorted(l[0] for l in pyogrio.list_layers(g))\n\
            out = {'layers': layers}\n\
            for l in layers:\n\
            \x20   info = pyogrio.read_info(g, layer=l)\n\
            \x20   meta, _, _, cols = pyogrio.raw.read(g, layer=l)\n\
            \x20   d = dict(zip(meta['fields'], cols))\n\
            \x20   out[l] = {'n': int(info['features']), 'crs': info['crs'], 'fields': list(info['fields']),\n\
            \x20             'k': int(d['k'].sum()) if 'k' in d else None,\n\
            \x20             'detections': int(d['detections'].sum()) if 'detections' in d else None}\n\
            for f in ('fruit', 'trees'):\n\
            \x20   info = pyogrio.read_info(sys.argv[2] + '/' + f + '.geojson')\n\
            \x20   out[f + '_geojson'] = {'n': int(info['features']), 'crs': info['crs']}\n\
            print(json.dumps(out))\n";
        let text = support::run_python(
            &py,
            script,
            &[
                out.join("orchard.gpkg").to_str().unwrap(),
                out.to_str().unwrap(),
            ],
        );
        let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!(
            v["layers"],
            serde_json::json!(["fruit", "rows", "trees"]),
            "{v}"
        );
        assert_eq!(v["trees"]["n"], 2, "{v}");
        assert_eq!(v["rows"]["n"], 2, "{v}");
        // One point per detection (k fruits each): Σk of the fruit layer = the detections, and
        // so do the trees' and the rows' detection counts.
        assert_eq!(v["fruit"]["k"].as_u64(), Some(detections), "{v}");
        assert_eq!(v["rows"]["detections"].as_u64(), Some(detections), "{v}");
        assert_eq!(v["trees"]["detections"].as_u64(), Some(csv_det), "{v}");
        let n_fruit = v["fruit"]["n"].as_u64().unwrap();
        assert!(n_fruit > 0 && n_fruit <= detections, "{v}");
        for l in ["fruit", "trees", "rows"] {
            assert_eq!(v[l]["crs"], "EPSG:32631", "{v}");
        }
        for f in ["row", "tree", "passes", "diameter_mm", "mass_g", "score"] {
            assert!(
                v["fruit"]["fields"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|x| x == f),
                "fruit field {f}: {v}"
            );
        }
        assert_eq!(v["fruit_geojson"]["n"].as_u64(), Some(n_fruit));
        // WGS84 longitude/latitude (+ ellipsoidal height for the fruit points: EPSG:4979).
        for l in ["fruit_geojson", "trees_geojson"] {
            let crs = v[l]["crs"].as_str().unwrap();
            assert!(crs == "EPSG:4326" || crs == "EPSG:4979", "{v}");
        }
        assert_eq!(v["trees_geojson"]["n"], 2);
    }

    // Nothing changed: no work, the same bytes.
    let second = run_orchard(&o.join("orchard.toml"), &out, &[]);
    assert_eq!(second["steps_run"], 0, "{second:#}");
    assert_eq!(second["steps_reused"], 7);
    assert!(
        second["notes"][0]
            .as_str()
            .unwrap()
            .contains("nothing changed"),
        "{second:#}"
    );
    assert_same(&files, &read_files(&out), "rerun");

    // --force: every step again, the same bytes.
    let forced = run_orchard(&o.join("orchard.toml"), &out, &["--force"]);
    assert_eq!(forced["steps_run"], 7);
    assert_same(&files, &read_files(&out), "--force");
}

#[test]
fn deleted_outputs_and_killed_steps_rerun_only_what_is_needed() {
    let o = orchard_sim();
    let r = tempfile::tempdir().unwrap();
    let (a, b) = (r.path().join("A"), r.path().join("B"));
    run_orchard(&o.join("orchard.toml"), &a, &["--threads", "2"]);
    let clean = read_files(&a);
    // Another thread count: the same bytes.
    run_orchard(&o.join("orchard.toml"), &b, &["--threads", "1"]);
    assert_same(&clean, &read_files(&b), "--threads 1 vs 2");

    // One output of a finished step deleted; a step killed while writing (its complete folder
    // gone, a half-written temporary one left by a process that is gone); a final file deleted.
    std::fs::remove_file(a.join("steps/row_1/detect/fruit.json")).unwrap();
    std::fs::remove_dir_all(a.join("steps/row_2/canopy")).unwrap();
    let host = orchard::steps::host();
    let leftover = a.join(format!("steps/row_2/.canopy.tmp-{host}-{}-0", i32::MAX));
    std::fs::create_dir_all(&leftover).unwrap();
    std::fs::write(leftover.join("canopy.json"), b"[{\"poi").unwrap();
    std::fs::remove_file(a.join("trees.geojson")).unwrap();
    let again = run_orchard(&o.join("orchard.toml"), &a, &[]);
    let ran: Vec<String> = again["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["reused"] == false)
        .map(|s| {
            format!(
                "{}/{}",
                s["row"].as_str().unwrap(),
                s["step"].as_str().unwrap()
            )
        })
        .collect();
    assert_eq!(ran, ["row_1/detect", "row_2/canopy"], "{again:#}");
    if cfg!(target_os = "linux") {
        assert!(!leftover.exists(), "the gone process's temporary folder");
    }
    assert_same(&clean, &read_files(&a), "resumed");

    // A changed detection configuration reruns detect and the orchard step only.
    let changed = o.join("changed_mass.toml");
    let text = std::fs::read_to_string(o.join("orchard.toml"))
        .unwrap()
        .replace(
            "[georef.gnss]",
            "[detect.mass]\ncultivar = \"golab\"\n\n[georef.gnss]",
        );
    std::fs::write(&changed, text).unwrap();
    let c = run_orchard(&changed, &a, &[]);
    let ran: Vec<String> = c["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["reused"] == false)
        .map(|s| {
            format!(
                "{}/{}",
                s["row"].as_str().unwrap(),
                s["step"].as_str().unwrap()
            )
        })
        .collect();
    assert_eq!(
        ran,
        ["row_1/detect", "row_2/detect", "_orchard/orchard"],
        "{c:#}"
    );
}

#[test]
fn bad_manifests_name_the_file_and_the_key() {
    let o = orchard_sim();
    let r = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(o.join("orchard.toml")).unwrap();
    let check = |name: &str, text: String, want: &[&str]| {
        // Beside the simulated rows, so the relative paths resolve.
        let m = o.join(name);
        std::fs::write(&m, text).unwrap();
        let out = fruitcloud(&[
            "orchard",
            m.to_str().unwrap(),
            "-o",
            r.path().join("X").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name), "{name}: {err}");
        for w in want {
            assert!(err.contains(w), "{name}: want {w:?} in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    };
    check(
        "unknown_key.toml",
        base.replacen("side = \"E\"", "side = \"E\"\nlever = 3", 1),
        &["unknown field", "lever", "line"],
    );
    check(
        "unknown_stage_key.toml",
        base.replace("utm_zone = ", "smoth = 3\nutm_zone = "),
        &["[georef]", "smoth", "line"],
    );
    check(
        "missing_file.toml",
        base.replacen("row_1/lidar/h1-e.pcap", "row_1/lidar/gone.pcap", 1),
        &["capture", "gone.pcap", "no such file", "line"],
    );
    check(
        "bad_trees.toml",
        base.replacen(
            "trees = \"row_1/trees.txt\"",
            "trees = \"row_1/nope.txt\"",
            1,
        ),
        &["trees", "nope.txt"],
    );
}

/// Every file under `dir` (step folders included) with its bytes, but `run.json` (this run's
/// times and reused flags), sorted by path.
fn all_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                if rel != "run.json" {
                    out.push((rel, std::fs::read(&p).unwrap()));
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Complete step folders under `out/steps` (renamed in whole, so a visible one is complete).
fn complete_steps(out: &Path) -> usize {
    let Ok(groups) = std::fs::read_dir(out.join("steps")) else {
        return 0;
    };
    groups
        .flatten()
        .filter_map(|g| std::fs::read_dir(g.path()).ok())
        .flatten()
        .flatten()
        .filter(|s| {
            !s.file_name().to_string_lossy().starts_with('.') && s.path().join("key").exists()
        })
        .count()
}

/// Starts `fruitcloud orchard manifest -o out`, SIGKILLs it once `when` says so; returns whether
/// the kill landed (the run had not finished on its own).
fn kill_orchard_when(
    manifest: &Path,
    out: &Path,
    when: &dyn Fn(std::time::Duration) -> bool,
) -> bool {
    use std::os::unix::process::ExitStatusExt;
    let mut child = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args([
            "orchard",
            manifest.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn fruitcloud");
    let t0 = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "the run failed on its own: {status}");
            return false;
        }
        if when(t0.elapsed()) {
            child.kill().expect("SIGKILL");
            return child.wait().unwrap().signal() == Some(9);
        }
        assert!(
            t0.elapsed().as_secs() < 600,
            "the run neither ended nor reached its kill point"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

#[test]
fn a_run_killed_at_several_points_resumes_to_the_bytes_of_a_clean_run() {
    let o = orchard_sim();
    let manifest = o.join("orchard.toml");
    let r = tempfile::tempdir().unwrap();
    let (clean, killed) = (r.path().join("clean"), r.path().join("killed"));
    let t0 = std::time::Instant::now();
    run_orchard(&manifest, &clean, &[]);
    let clean_time = t0.elapsed();
    let want = all_files(&clean);
    assert!(
        want.iter()
            .any(|(p, _)| p.starts_with("steps/row_2/detect/"))
    );

    // 1. As the first step's folder appears; 2. in the resumed run, as a second one appears
    // (killed inside a later step); 3. in the next resumed run, after a seeded pseudo-random
    // delay (5-60 % of a clean run).
    assert!(
        kill_orchard_when(&manifest, &killed, &|_| complete_steps(&killed) >= 1),
        "the first kill came after the run ended"
    );
    let after_first = complete_steps(&killed);
    assert!((1..7).contains(&after_first), "{after_first} steps");
    assert!(
        kill_orchard_when(&manifest, &killed, &|_| complete_steps(&killed)
            > after_first),
        "the second kill came after the run ended"
    );
    let mut x: u64 = 19;
    x = x
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    let frac = 0.05 + 0.55 * ((x >> 11) as f64 / (1u64 << 53) as f64);
    let delay = clean_time.mul_f64(frac);
    let landed = kill_orchard_when(&manifest, &killed, &|t| t >= delay);
    eprintln!("third kill after {delay:?} ({frac:.2} of a clean run): landed {landed}");

    // The rerun finishes what is missing, reuses what was done, and gives the clean bytes.
    let done = complete_steps(&killed);
    let s = run_orchard(&manifest, &killed, &[]);
    assert_eq!(s["steps_reused"].as_u64().unwrap(), done as u64, "{s:#}");
    assert_eq!(
        s["steps_run"].as_u64().unwrap() + s["steps_reused"].as_u64().unwrap(),
        7
    );
    let got = all_files(&killed);
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&got),
        names(&want),
        "the same files (no leftover temporary folder)"
    );
    for ((name, a), (_, b)) in want.iter().zip(&got) {
        assert!(a == b, "{name} differs from the clean run's");
    }
}

#[test]
fn the_orchard_map_of_report_html_in_headless_chromium() {
    let Some(chromium) = browser::chromium() else {
        return;
    };
    let o = orchard_sim();
    let r = tempfile::tempdir().unwrap();
    let out = r.path().join("R");
    run_orchard(&o.join("orchard.toml"), &out, &[]);
    let shot = r.path().join("report.png");
    let run = browser::run_page(&chromium, &out.join("report.html"), &shot);
    let errors = browser::console_errors(&run.log);
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
    let dom = &run.dom;

    // One tree shape per tree and one dot per detection (the fruit layer's points), on each of
    // the two maps (count and mass).
    let csv = std::fs::read_to_string(out.join("trees.csv")).unwrap();
    let trees: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let fruit: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("fruit.geojson")).unwrap()).unwrap();
    let n_fruit = fruit["features"].as_array().unwrap().len();
    assert!(
        n_fruit > 10 && trees.len() == 2,
        "{n_fruit} fruit, {} trees",
        trees.len()
    );
    let maps = dom.matches("<svg class=\"orchard-map\"").count();
    assert_eq!(maps, 2, "two maps (count, mass)");
    assert_eq!(
        dom.matches("<polygon class=\"tree\"").count(),
        maps * trees.len()
    );
    assert_eq!(dom.matches("<circle ").count(), maps * n_fruit);

    // Hover titles with each tree's values, as the CSV has them.
    for t in &trees {
        let (row, tree, det) = (&t[0], &t[1], &t[3]);
        let head = format!("<title>row {row} · tree {tree}\ndetections {det}\n");
        let at = dom
            .find(&head)
            .unwrap_or_else(|| panic!("no hover title {head:?}"));
        let title = &dom[at + 7..at + dom[at..].find("</title>").unwrap()];
        let mass: f64 = title
            .lines()
            .find_map(|l| l.strip_prefix("mass ")?.strip_suffix(" kg")?.parse().ok())
            .unwrap_or_else(|| panic!("no mass in {title:?}"));
        // The map shows the count-corrected mass where there is a yield model.
        let csv_mass: f64 = if t[7].is_empty() { &t[6] } else { &t[7] }.parse().unwrap();
        assert!(
            (mass - csv_mass).abs() < 0.006,
            "{title:?} vs CSV {csv_mass}"
        );
        assert!(mass > 0.2, "{title:?}");
    }
    assert!(
        dom.contains(&format!(">{}</text>", trees[0][0])),
        "row label"
    );
}
