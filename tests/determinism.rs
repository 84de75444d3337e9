//! Determinism of every output, across runs and thread counts, with the real binary:
//! `fruitcloud demo` with `--threads 1`, `--threads 2` and a second `--threads 2` run fills
//! byte-identical run folders; `simulate`, `decode`, `georef` and `detect` on the demo's inputs
//! write byte-identical files and `--json` summaries with 1 and 2 threads.
//!
//! What is normalised before comparing, and only that:
//! - wall-clock timings: JSON keys named `seconds` (the `stages` of `run.json` and of the demo
//!   summary, the summaries of decode/simulate/georef) are removed, and the `<section
//!   id="timings">`, the "pipeline time" card and the `seconds` of the stage summaries shown
//!   in `report.html` are cut out;
//! - the run folder's own path (each run writes to its own folder, and summaries name their
//!   files) is replaced by a placeholder. The folders share their last name (`…/t1/run`,
//!   `…/t2/run`): the report shows it, and it is not normalised.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

/// Runs `cmd`, asserting success; returns stdout.
fn run(cmd: &mut Command) -> Vec<u8> {
    let o = cmd.output().expect("spawn fruitcloud");
    assert!(
        o.status.success(),
        "{:?} failed:\n{}",
        cmd,
        String::from_utf8_lossy(&o.stderr)
    );
    o.stdout
}

/// JSON keys holding wall-clock times.
const TIMING_KEYS: &[&str] = &["seconds"];

fn strip_timings(v: &mut Value) {
    match v {
        Value::Object(m) => {
            for k in TIMING_KEYS {
                m.remove(*k);
            }
            m.values_mut().for_each(strip_timings);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_timings),
        _ => {}
    }
}

/// The bytes of a file as compared: JSON without timings, HTML without the timings section,
/// `root` replaced by `<RUN>` in text files.
fn normalised(path: &Path, root: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let text_like = matches!(ext, "json" | "html" | "csv" | "txt" | "toml" | "md");
    if !text_like {
        return bytes;
    }
    let Ok(text) = String::from_utf8(bytes.clone()) else {
        return bytes;
    };
    let mut text = text.replace(root.to_str().unwrap(), "<RUN>");
    if ext == "json"
        && let Ok(mut v) = serde_json::from_str::<Value>(&text)
    {
        strip_timings(&mut v);
        return serde_json::to_vec_pretty(&v).unwrap();
    }
    if ext == "html" {
        if let Some(a) = text.find("<section id=\"timings\">") {
            let b = text[a..]
                .find("</section>")
                .map(|i| a + i + "</section>".len())
                .unwrap_or(text.len());
            text.replace_range(a..b, "<section id=\"timings\">(timings removed)</section>");
        }
        let card = "</div><div class=\"k\">pipeline time</div>";
        if let Some(end) = text.find(card) {
            let start = text[..end].rfind('>').map_or(end, |i| i + 1);
            text.replace_range(start..end, "(time removed)");
        }
        // The stage summaries section shows each summary's JSON, `seconds` included.
        let key = "&quot;seconds&quot;: ";
        let mut from = 0;
        while let Some(i) = text[from..].find(key) {
            let v = from + i + key.len();
            let n = text[v..]
                .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                .unwrap_or(text.len() - v);
            text.replace_range(v..v + n, "0");
            from = v;
        }
    }
    text.into_bytes()
}

fn files(root: &Path) -> BTreeMap<PathBuf, PathBuf> {
    fn walk(dir: &Path, root: &Path, out: &mut BTreeMap<PathBuf, PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, root, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), p);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// Asserts two output folders hold the same files with the same (normalised) bytes.
fn assert_same_tree(a: &Path, b: &Path, what: &str) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "{what}: the same files"
    );
    assert!(!fa.is_empty(), "{what}: no output");
    let mut differ = Vec::new();
    for (rel, pa) in &fa {
        if normalised(pa, a) != normalised(&fb[rel], b) {
            differ.push(rel.display().to_string());
        }
    }
    assert!(differ.is_empty(), "{what}: files differ: {differ:?}");
}

fn assert_same_json(a: &[u8], b: &[u8], ra: &Path, rb: &Path, what: &str) {
    let norm = |bytes: &[u8], root: &Path| {
        let text = String::from_utf8(bytes.to_vec())
            .unwrap()
            .replace(root.to_str().unwrap(), "<RUN>");
        let mut v: Value = serde_json::from_str(&text).expect("one JSON object on stdout");
        strip_timings(&mut v);
        v
    };
    assert_eq!(norm(a, ra), norm(b, rb), "{what}: --json summaries");
}

#[test]
fn demo_run_folders_are_identical_across_runs_and_thread_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let runs: Vec<(PathBuf, Vec<u8>)> = [("t1", "1"), ("t2", "2"), ("t2-again", "2")]
        .iter()
        .map(|(name, threads)| {
            let out = tmp.path().join(name).join("run");
            let stdout = run(bin()
                .args(["demo", "--json", "--threads", threads, "--out"])
                .arg(&out));
            (out, stdout)
        })
        .collect();
    for (other, label) in [
        (&runs[1], "--threads 1 vs 2"),
        (&runs[2], "two runs with --threads 2"),
    ] {
        assert_same_tree(&runs[0].0, &other.0, &format!("demo {label}"));
        assert_same_json(
            &runs[0].1,
            &other.1,
            &runs[0].0,
            &other.0,
            &format!("demo {label}"),
        );
    }
    // The normalisation removes only timings: the detections themselves are compared raw.
    for f in [
        "detections.json",
        "detections.csv",
        "cloud.ply",
        "per_tree.csv",
    ] {
        assert_eq!(
            std::fs::read(runs[0].0.join(f)).unwrap(),
            std::fs::read(runs[1].0.join(f)).unwrap(),
            "{f} byte-identical without any normalisation"
        );
    }
}

/// Runs `args` (with `{OUT}` replaced by the output folder) with 1 and 2 threads in two folders
/// and compares the folders and the `--json` summaries.
fn same_with_1_and_2_threads(name: &str, args: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = tmp.path().join(format!("{name}-{threads}"));
        std::fs::create_dir_all(&out).unwrap();
        let o = out.to_str().unwrap().to_string();
        let argv: Vec<String> = args.iter().map(|a| a.replace("{OUT}", &o)).collect();
        let stdout = run(bin().args(&argv).args(["--json", "--threads", threads]));
        outs.push((out, stdout));
    }
    assert_same_tree(&outs[0].0, &outs[1].0, name);
    assert_same_json(&outs[0].1, &outs[1].1, &outs[0].0, &outs[1].0, name);
}

#[test]
fn simulate_decode_georef_detect_are_identical_with_1_and_2_threads() {
    let tmp = tempfile::tempdir().unwrap();
    // Inputs: one simulated pass (itself checked below).
    let sim = tmp.path().join("sim");
    run(bin()
        .args(["simulate", "--trees", "1", "--passes", "h1-e", "--out"])
        .arg(&sim));
    same_with_1_and_2_threads(
        "simulate",
        &[
            "simulate",
            "--trees",
            "1",
            "--passes",
            "h1-e",
            "--out",
            "{OUT}/sim",
        ],
    );
    let pcap = sim.join("lidar/h1-e.pcap");
    let gnss = sim.join("gnss/h1-e.txt");
    let (pcap, gnss) = (pcap.to_str().unwrap(), gnss.to_str().unwrap());
    for ext in ["csv", "las", "ply"] {
        same_with_1_and_2_threads(
            &format!("decode to {ext}"),
            &["decode", pcap, "-o", &format!("{{OUT}}/points.{ext}")],
        );
    }
    same_with_1_and_2_threads(
        "georef",
        &[
            "georef",
            "--lidar",
            pcap,
            "--gnss",
            gnss,
            "--utm-zone",
            "31N",
            "-o",
            "{OUT}/row.ply",
        ],
    );
    let row = tmp.path().join("row.ply");
    run(bin()
        .args([
            "georef",
            "--lidar",
            pcap,
            "--gnss",
            gnss,
            "--utm-zone",
            "31N",
            "-o",
        ])
        .arg(&row));
    let row = row.to_str().unwrap();
    let gt = sim.join("gt/annotations/Tree01");
    same_with_1_and_2_threads(
        "detect",
        &[
            "detect",
            row,
            "--gt",
            gt.to_str().unwrap(),
            "-o",
            "{OUT}/detections.json",
        ],
    );
}
