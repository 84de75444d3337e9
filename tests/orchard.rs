//! `fruitcloud simulate --rows` + `fruitcloud orchard` (issue 19 items 1-2, Must show): the
//! chain from a simulated orchard to its files, the GeoPackage read back by GDAL (pyogrio), the
//! resumable steps (a rerun does no work, a deleted output or a killed step's leftovers rerun
//! only what is needed, `--force` redoes all — always the same bytes, whatever the thread
//! count), and the manifest's errors.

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
    // gone, a half-written temporary one left); a final file deleted.
    std::fs::remove_file(a.join("steps/row_1/detect/fruit.json")).unwrap();
    std::fs::remove_dir_all(a.join("steps/row_2/canopy")).unwrap();
    std::fs::create_dir_all(a.join("steps/row_2/.canopy.tmp")).unwrap();
    std::fs::write(a.join("steps/row_2/.canopy.tmp/canopy.json"), b"[{\"poi").unwrap();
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
    assert!(!a.join("steps/row_2/.canopy.tmp").exists());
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
