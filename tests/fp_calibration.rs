//! The CI-sized check of the simulator's false-positive calibration (issue 17; the full
//! calibration is `benches/cluster/fp-calibration.sh` → benches/cluster/fp-calibration.md): one
//! 2-tree row scanned from both sides with `--clutter thesis` must show P4 Table 2's pattern
//! within wide bands — a real share of false detections before the P4 false-positive
//! thresholds, far fewer after, most of the fruit kept — while the same row without clutter has
//! almost none.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

fn run(cmd: &mut Command) -> serde_json::Value {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// Simulates two trees (E + W, H1) with the given clutter profile and georeferences them.
fn row(dir: &Path, clutter: &str) -> PathBuf {
    let sim = dir.join(clutter);
    run(bin()
        .args([
            "simulate",
            "--trees",
            "2",
            "--seed",
            "21",
            "--passes",
            "h1-e,h1-w",
            "--clutter",
            clutter,
            "--json",
            "--out",
        ])
        .arg(&sim));
    let las = dir.join(format!("{clutter}.las"));
    run(bin()
        .arg("georef")
        .arg("--lidar")
        .arg(sim.join("lidar/h1-e.pcap"))
        .arg("--lidar")
        .arg(sim.join("lidar/h1-w.pcap"))
        .arg("--gnss")
        .arg(sim.join("gnss/h1-e.txt"))
        .arg("--gnss")
        .arg(sim.join("gnss/h1-w.txt"))
        .args(["--utm-zone", "31N", "--lever-arm", "h1", "--json", "-o"])
        .arg(&las));
    las
}

/// `(Success_L, FDR_L)` of `detect` with `flags`.
fn p4(dir: &Path, las: &Path, gt: &Path, flags: &[&str]) -> (f64, f64) {
    let v = run(bin()
        .arg("detect")
        .arg(las)
        .arg("--gt")
        .arg(gt)
        .args(["--no-cloud", "--json", "-o"])
        .arg(dir.join("dets.json"))
        .args(flags));
    let m = &v["metrics"];
    (
        m["success_l"].as_f64().unwrap(),
        m["fdr_l"].as_f64().unwrap(),
    )
}

#[test]
fn thesis_clutter_gives_the_p4_false_positive_pattern() {
    let tmp = tempfile::tempdir().unwrap();
    let las = row(tmp.path(), "thesis");
    let gt = tmp.path().join("thesis/gt/annotations");
    let (s0, f0) = p4(tmp.path(), &las, &gt, &["--preset", "p4", "--fp", "none"]);
    let (s1, f1) = p4(tmp.path(), &las, &gt, &["--preset", "p4"]);
    eprintln!("P4 with clutter: Success_L {s0:.3} → {s1:.3}, FDR_L {f0:.3} → {f1:.3}");
    // P4 Table 2: FDR_L 15.6 % → 9.8 % at Success_L 87.5 % → 87.5 %. The calibration (three
    // 4-tree rows) gives FDR_L 15.2 % → 6.6 %; this 2-tree row, seed 21, 20.7 % → 9.6 % (the
    // posts beyond the row ends weigh more on 2 trees). The bands are wide: they catch a broken
    // or vanished source, not a drift of a point.
    assert!((0.10..=0.30).contains(&f0), "FDR_L before FPr {f0:.3}");
    assert!(f0 - f1 >= 0.05, "FPr: FDR_L {f0:.3} → {f1:.3}");
    assert!(s0 >= 0.75, "Success_L before FPr {s0:.3}");
    // Not yet P4's "FPr keeps Success_L": it costs 7.9 points on the calibration rows and 11 on
    // this one (benches/cluster/fp-calibration.md says why); it must not get worse.
    assert!(s0 - s1 <= 0.15, "FPr: Success_L {s0:.3} → {s1:.3}");
    // Without clutter the same trees give almost no false detections.
    let clean = row(tmp.path(), "none");
    let gt = tmp.path().join("none/gt/annotations");
    let (_, fc) = p4(tmp.path(), &clean, &gt, &["--preset", "p4", "--fp", "none"]);
    assert!(fc < f0 / 2.0, "FDR_L without clutter {fc:.3}, with {f0:.3}");
}
