//! `fruitcloud live` (issue 20 item 4, Must show): a simulated pass — LiDAR data + position
//! packets and its GNSS track as NMEA, sent over loopback UDP by `fruitcloud replay --speed 4` —
//! through `fruitcloud live` gives `cloud.las` and `detections.json` byte-identical to offline
//! `fruitcloud georef` + `fruitcloud detect --no-cloud` on the spooled packets and on the
//! original capture, one provisional line per tree while the packets arrive, and zero loss in
//! the counters. The NMEA may also come over TCP. Every run binds port 0 on 127.0.0.1, stops by
//! its idle timeout and is killed past a deadline.

mod support;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

const DEADLINE: Duration = Duration::from_secs(240);

/// A short, sparse row driven at 1 m/s: a CI-sized pass.
const SIM_CONFIG: &str = "[simulate]\n[simulate.mtls]\nspeed_m_s = 1.0\n\
    [simulate.scene.canopy]\nleaves_per_tree = 4000\ntop_height_m = 2.6\n\
    [simulate.scene.fruit]\ncounts = [40, 35]\n";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn ok(o: Output, what: &str) -> Output {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Waits for `child` until the deadline, killing it past that.
fn wait(child: Child, what: &str) -> Output {
    support::wait_until(child, what, DEADLINE)
}

/// `simulate --trees 2 --passes h1-e` once for every test of this file.
fn sim() -> &'static Path {
    static SIM: OnceLock<PathBuf> = OnceLock::new();
    SIM.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let cfg = dir.join("sim.toml");
        std::fs::write(&cfg, SIM_CONFIG).unwrap();
        let out = dir.join("S");
        ok(
            bin()
                .args([
                    "simulate", "--trees", "2", "--seed", "5", "--passes", "h1-e",
                ])
                .args(["--config", p(&cfg), "--out", p(&out)])
                .output()
                .unwrap(),
            "simulate",
        );
        out
    })
}

/// A running `fruitcloud live` and the addresses it bound.
struct Live {
    child: Child,
    data: String,
    position: String,
    gnss: String,
    stderr: std::thread::JoinHandle<String>,
}

fn start_live(gnss: &str, out: &Path, extra: &[&str]) -> Live {
    let mut child = bin()
        .args([
            "live",
            "--lidar",
            "127.0.0.1:0",
            "--position-listen",
            "127.0.0.1:0",
        ])
        .args([
            "--gnss",
            gnss,
            "--idle-timeout",
            "1.5",
            "--json",
            "-o",
            p(out),
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines.next().expect("a first line").unwrap();
    // "listening on A (data) and B (position), NMEA on C; stops ..."
    // ("(position);" and no NMEA socket for a track file)
    let w: Vec<&str> = first.split_whitespace().collect();
    assert_eq!(&w[..2], ["listening", "on"], "{first}");
    let gnss = if w[6] == "(position)," {
        assert_eq!(&w[7..9], ["NMEA", "on"], "{first}");
        w[9].trim_end_matches(';').to_string()
    } else {
        assert_eq!(w[6], "(position);", "{first}");
        String::new()
    };
    let stderr =
        std::thread::spawn(move || lines.map_while(|l| l.ok()).collect::<Vec<_>>().join("\n"));
    Live {
        child,
        data: w[2].to_string(),
        position: w[5].to_string(),
        gnss,
        stderr,
    }
}

/// The per-tree JSON lines and the summary object of `live --json`'s stdout.
fn parse_stdout(out: &[u8]) -> (Vec<serde_json::Value>, serde_json::Value) {
    let text = String::from_utf8(out.to_vec()).unwrap();
    let mut trees = Vec::new();
    let mut rest = String::new();
    for l in text.lines() {
        if l.starts_with("{\"event\":\"tree\"") {
            trees.push(serde_json::from_str(l).unwrap());
        } else {
            rest.push_str(l);
            rest.push('\n');
        }
    }
    (
        trees,
        serde_json::from_str(&rest).expect("the summary object"),
    )
}

fn replay(live: &Live, speed: &str, gnss_to: Option<&str>) -> serde_json::Value {
    let s = sim();
    let mut cmd = bin();
    cmd.args(["replay", p(&s.join("lidar/h1-e.pcap"))])
        .args(["--to", &live.data, "--position-to", &live.position])
        .args(["--speed", speed, "--json"]);
    if let Some(g) = gnss_to {
        cmd.args(["--gnss", p(&s.join("gnss/h1-e.nmea")), "--gnss-to", g]);
    }
    let rep = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rep = ok(wait(rep, "replay"), "replay");
    serde_json::from_slice(&rep.stdout).unwrap()
}

fn finish(live: Live) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    let out = wait(live.child, "live");
    let err = live.stderr.join().unwrap();
    assert!(out.status.success(), "live: {err}");
    let (t, s) = parse_stdout(&out.stdout);
    (t, s, err)
}

/// `fruitcloud georef --lidar CAPTURE --gnss GNSS --lever-arm h1 --split-trees auto -o DIR/cloud.las`
/// then `fruitcloud detect DIR/cloud.las --no-cloud -o DIR/detections.json`.
fn offline(capture: &Path, gnss: &Path, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    ok(
        bin()
            .args(["georef", "--lidar", p(capture), "--gnss", p(gnss)])
            .args(["--lever-arm", "h1", "--split-trees", "auto"])
            .args(["-o", p(&dir.join("cloud.las"))])
            .output()
            .unwrap(),
        "georef",
    );
    ok(
        bin()
            .args(["detect", p(&dir.join("cloud.las")), "--no-cloud"])
            .args(["-o", p(&dir.join("detections.json"))])
            .output()
            .unwrap(),
        "detect",
    );
}

fn same(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(
        x == y,
        "{} ({} bytes) and {} ({} bytes) differ",
        a.display(),
        x.len(),
        b.display(),
        y.len()
    );
}

/// Every file of the offline run (the cloud, the tree files, the detections) equals the live
/// run's.
fn same_outputs(live: &Path, off: &Path) {
    let mut n = 0;
    for e in std::fs::read_dir(off).unwrap() {
        let name = e.unwrap().file_name();
        same(&live.join(&name), &off.join(&name));
        n += 1;
    }
    assert!(n >= 3, "cloud, trees and detections: {n} files");
}

#[test]
fn simulated_pass_over_udp_gives_the_offline_outputs_and_a_line_per_tree() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let live = start_live(
        "udp://127.0.0.1:0",
        &out,
        &["--lever-arm", "h1", "--split-trees", "auto"],
    );
    let rep = replay(&live, "4", Some(&live.gnss.clone()));
    let (trees, s, err) = finish(live);

    // Identical to offline on the spooled packets, and on the original capture.
    offline(
        &out.join("capture.pcap"),
        &out.join("gnss.nmea"),
        &dir.path().join("off"),
    );
    same_outputs(&out, &dir.path().join("off"));
    offline(
        &sim().join("lidar/h1-e.pcap"),
        &out.join("gnss.nmea"),
        &dir.path().join("orig"),
    );
    same_outputs(&out, &dir.path().join("orig"));

    // The counters: every packet and sentence sent arrived, none lost.
    let d = &s["packets"]["data"];
    assert_eq!(d["packets"], rep["data"]["packets"], "{err}");
    for k in ["lost", "duplicated", "reordered", "corrupt"] {
        assert_eq!(d[k], 0, "data {k}: {d}");
    }
    assert_eq!(
        s["packets"]["position"]["packets"],
        rep["position"]["packets"]
    );
    assert_eq!(s["packets"]["position"]["corrupt"], 0);
    assert_eq!(s["nmea_sentences"], rep["gnss"]["packets"], "{s}");
    assert_eq!(s["nmea"]["rejected"], 0);

    // One line per tree, numbered along the row, with a running total; the final count is that
    // of detections.json.
    assert!(trees.len() >= 2, "{} tree lines: {err}", trees.len());
    assert_eq!(s["trees"].as_u64().unwrap() as usize, trees.len());
    let mut total = 0;
    for (i, t) in trees.iter().enumerate() {
        assert_eq!(t["tree"].as_u64().unwrap() as usize, i + 1, "{t}");
        total += t["detections"].as_u64().unwrap();
        assert_eq!(t["total"].as_u64().unwrap(), total, "{t}");
        assert!(t["latency_s"].as_f64().unwrap() >= 0.0);
        assert!(err.contains(&format!(
            "tree {}: {} detections (total {total})",
            i + 1,
            t["detections"]
        )));
    }
    assert!(total > 0, "no detection online: {err}");
    let dets: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("detections.json")).unwrap()).unwrap();
    let n = dets
        .as_array()
        .or_else(|| dets["detections"].as_array())
        .map(Vec::len)
        .unwrap();
    assert_eq!(s["detections"].as_u64().unwrap() as usize, n);
    assert!(n > 0);
    assert!(s["latency_s_max"].as_f64().unwrap() >= 0.0);
    assert_eq!(s["outputs"]["cloud"], p(&out.join("cloud.las")));
}

#[test]
fn nmea_over_tcp_and_a_track_file_give_the_same_cloud() {
    let dir = tempfile::tempdir().unwrap();
    // TCP: the sentences of the simulated track, written by a client connected to live.
    let out = dir.path().join("tcp");
    let live = start_live("tcp://127.0.0.1:0", &out, &["--lever-arm", "h1"]);
    let track = std::fs::read_to_string(sim().join("gnss/h1-e.nmea")).unwrap();
    let mut c = std::net::TcpStream::connect(&live.gnss).unwrap();
    c.write_all(track.as_bytes()).unwrap();
    c.flush().unwrap();
    drop(c);
    replay(&live, "max", None);
    let (_, s, err) = finish(live);
    assert_eq!(
        s["nmea_sentences"].as_u64().unwrap() as usize,
        track.lines().filter(|l| l.starts_with('$')).count(),
        "{err}"
    );
    // The spooled sentences are the track's lines.
    let spooled = std::fs::read_to_string(out.join("gnss.nmea")).unwrap();
    let want: Vec<&str> = track.lines().map(str::trim_end).collect();
    assert_eq!(spooled.lines().collect::<Vec<_>>(), want);

    // A track file: used as it is, the same cloud as over TCP (same packets, same track).
    let out2 = dir.path().join("file");
    let live = start_live(
        p(&sim().join("gnss/h1-e.nmea")),
        &out2,
        &["--lever-arm", "h1"],
    );
    replay(&live, "max", None);
    let (_, s2, err) = finish(live);
    assert_eq!(
        s2["outputs"]["gnss"],
        p(&sim().join("gnss/h1-e.nmea")),
        "{err}"
    );
    same(&out.join("cloud.las"), &out2.join("cloud.las"));
    same(&out.join("detections.json"), &out2.join("detections.json"));
}
