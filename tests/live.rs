//! Live sensors over loopback UDP: `fruitcloud replay` of the real GRAP capture into
//! `fruitcloud decode --listen` gives the offline decode's CSV byte for byte at 1×, 10× and max
//! speed, with the packet counters at zero; a capture edited to drop, duplicate and swap one data
//! packet each is counted exactly so (and still decodes as offline); the GNSS track sent as NMEA
//! reads back as the track. Every run binds port 0 on 127.0.0.1, stops by its idle timeout and is
//! killed past a deadline.

mod support;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const GRAP: &str = "real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap";
const GRAP_TRACK: &str = "real/GNSS_Track_data_sample.txt";
const DEADLINE: Duration = Duration::from_secs(60);

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn json(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).expect("one JSON object on stdout")
}

/// Waits for `child` until the deadline, killing it past that.
fn wait(child: Child, what: &str) -> std::process::Output {
    support::wait_until(child, what, DEADLINE)
}

/// A running `decode --listen` and the addresses it bound.
struct Listener {
    child: Child,
    data: String,
    position: String,
    stderr: std::thread::JoinHandle<String>,
}

/// Starts `fruitcloud decode --listen 127.0.0.1:0 --position-listen 127.0.0.1:0 -o OUT --json`.
fn listen(out: &Path) -> Listener {
    let mut child = bin()
        .args([
            "decode",
            "--listen",
            "127.0.0.1:0",
            "--position-listen",
            "127.0.0.1:0",
        ])
        .args(["--idle-timeout", "1", "--json", "-o", p(out)])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines.next().expect("a first line").unwrap();
    // "listening on 127.0.0.1:P (data) and 127.0.0.1:Q (position); ..."
    let words: Vec<&str> = first.split_whitespace().collect();
    assert_eq!(&words[..2], ["listening", "on"], "{first}");
    let (data, position) = (words[2].to_string(), words[5].to_string());
    assert_eq!(words[6], "(position);", "{first}");
    let stderr =
        std::thread::spawn(move || lines.map_while(|l| l.ok()).collect::<Vec<_>>().join("\n"));
    Listener {
        child,
        data,
        position,
        stderr,
    }
}

/// Replays `capture` into a fresh `decode --listen` at `speed`; returns the listener's and the
/// replay's JSON summaries (the CSV is at `out`).
fn round_trip(capture: &Path, speed: &str, out: &Path) -> (serde_json::Value, serde_json::Value) {
    let l = listen(out);
    let rep = bin()
        .args([
            "replay",
            p(capture),
            "--to",
            &l.data,
            "--position-to",
            &l.position,
        ])
        .args(["--speed", speed, "--json"])
        .stderr(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let rep = wait(rep, "replay");
    assert!(
        rep.status.success(),
        "replay: {}",
        String::from_utf8_lossy(&rep.stderr)
    );
    let dec = wait(l.child, "decode --listen");
    let err = l.stderr.join().unwrap();
    assert!(dec.status.success(), "decode --listen: {err}");
    (json(&dec.stdout), json(&rep.stdout))
}

/// `fruitcloud decode CAPTURE -o OUT` (asserting success).
fn offline(capture: &Path, out: &Path) {
    let o = bin()
        .args(["decode", p(capture), "-o", p(out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn grap() -> Option<PathBuf> {
    let g = support::shared_data(GRAP);
    if g.exists() {
        Some(g)
    } else {
        eprintln!("skipping: {} not found", g.display());
        None
    }
}

fn counters(live: &serde_json::Value) -> [u64; 4] {
    let d = &live["live"]["data"];
    ["lost", "duplicated", "reordered", "corrupt"].map(|k| d[k].as_u64().unwrap())
}

#[test]
fn grap_replayed_at_1x_10x_and_max_decodes_to_the_offline_csv() {
    let Some(g) = grap() else { return };
    let dir = tempfile::tempdir().unwrap();
    let off = dir.path().join("offline.csv");
    offline(&g, &off);
    let want = std::fs::read(&off).unwrap();
    for speed in ["1", "10", "max"] {
        let out = dir.path().join(format!("live-{speed}.csv"));
        let (live, rep) = round_trip(&g, speed, &out);
        assert_eq!(rep["data"]["packets"], 1516, "{rep}");
        assert_eq!(rep["position"]["packets"], 291, "{rep}");
        let l = &live["live"];
        let got = l["data"]["packets"].as_u64().unwrap();
        let lost = l["data"]["lost"].as_u64().unwrap();
        if speed != "max" || got == 1516 {
            assert_eq!(counters(&live), [0; 4], "{speed}×: {l}");
            assert_eq!(got, 1516, "{speed}×: {l}");
            assert_eq!(l["position"]["packets"], 291, "{speed}×: {l}");
            assert_eq!(live["data_packets"], 1516);
            assert!(
                std::fs::read(&out).unwrap() == want,
                "{speed}×: the live CSV differs from the offline one"
            );
        } else {
            // At max speed the OS may drop packets when its buffer is capped: each one dropped
            // shows up as lost.
            assert_eq!(got + lost, 1516, "max: {l}");
        }
        assert_eq!(l["stopped_by"], "idle");
        if speed == "1" {
            // 1×: the replay lasts as long as the capture (2.011 s of record times).
            let (d, c) = (
                rep["duration_s"].as_f64().unwrap(),
                rep["capture_duration_s"].as_f64().unwrap(),
            );
            assert!((c - 2.011).abs() < 0.01, "{rep}");
            assert!((d - c).abs() < 0.05, "1×: took {d} s for {c} s");
        }
        if speed == "10" {
            let d = rep["duration_s"].as_f64().unwrap();
            assert!((d - 0.2011).abs() < 0.05, "10×: took {d} s");
        }
    }
}

/// The records of a classic little-endian µs pcap: (header, frame) byte ranges.
fn pcap_records(bytes: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut o = 24;
    while o + 16 <= bytes.len() {
        let incl = u32::from_le_bytes(bytes[o + 8..o + 12].try_into().unwrap()) as usize;
        out.push(&bytes[o..o + 16 + incl]);
        o += 16 + incl;
    }
    assert_eq!(o, bytes.len());
    out
}

#[test]
fn one_dropped_one_duplicated_one_reordered_packet_are_counted_exactly() {
    let Some(g) = grap() else { return };
    let bytes = std::fs::read(&g).unwrap();
    let recs = pcap_records(&bytes);
    // Data records are Ethernet + IPv4 + UDP + 1206 bytes.
    let data: Vec<usize> = (0..recs.len())
        .filter(|&i| recs[i].len() == 16 + 42 + 1206)
        .collect();
    assert_eq!(data.len(), 1516);
    let (drop, dup, swap) = (data[300], data[700], (data[1100], data[1101]));
    let mut order: Vec<usize> = Vec::new();
    for i in 0..recs.len() {
        if i == drop {
            continue;
        }
        let j = if i == swap.0 {
            swap.1
        } else if i == swap.1 {
            swap.0
        } else {
            i
        };
        order.push(j);
        if i == dup {
            order.push(i);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let edited = dir.path().join("edited.pcap");
    let mut out = bytes[..24].to_vec();
    for i in order {
        out.extend_from_slice(recs[i]);
    }
    std::fs::write(&edited, out).unwrap();
    let off = dir.path().join("offline.csv");
    offline(&edited, &off);
    let live_csv = dir.path().join("live.csv");
    let (live, rep) = round_trip(&edited, "4", &live_csv);
    assert_eq!(rep["data"]["packets"], 1516); // one fewer, one more
    assert_eq!(counters(&live), [1, 1, 1, 0], "{}", live["live"]);
    assert_eq!(live["live"]["data"]["packets"], 1516);
    assert!(
        std::fs::read(&live_csv).unwrap() == std::fs::read(&off).unwrap(),
        "the live CSV of the edited capture differs from its offline decode"
    );
}

#[test]
fn nmea_sent_with_the_capture_reads_back_as_the_track() {
    let Some(g) = grap() else { return };
    let track = support::shared_data(GRAP_TRACK);
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let gnss = UdpSocket::bind("127.0.0.1:0").unwrap();
    gnss.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let gnss_to = gnss.local_addr().unwrap().to_string();
    let mut rep = bin()
        .args([
            "replay",
            p(&g),
            "--to",
            &sink.local_addr().unwrap().to_string(),
        ])
        .args([
            "--gnss",
            p(&track),
            "--utm-zone",
            "31N",
            "--gnss-to",
            &gnss_to,
        ])
        .args(["--speed", "4", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let mut got: Vec<(f64, String)> = Vec::new();
    let mut buf = [0u8; 2048];
    loop {
        match gnss.recv(&mut buf) {
            Ok(n) => got.push((
                t0.elapsed().as_secs_f64(),
                String::from_utf8(buf[..n].to_vec()).unwrap(),
            )),
            // Nothing for 200 ms: done once the replay has exited.
            Err(_) if rep.try_wait().unwrap().is_some() || t0.elapsed() > DEADLINE => break,
            Err(_) => {}
        }
    }
    let rep = wait(rep, "replay");
    assert!(
        rep.status.success(),
        "{}",
        String::from_utf8_lossy(&rep.stderr)
    );
    let rep = json(&rep.stdout);
    let fixes = rep["gnss_fixes"].as_u64().unwrap() as usize;
    // 08:03:09.26 → 08:03:13.27 UTC of a 5 Hz track.
    assert!((19..=21).contains(&fixes), "{rep}");
    assert_eq!(got.len(), 2 * fixes, "{rep}");
    for (_, s) in &got {
        let body = s.trim_end().strip_prefix('$').unwrap();
        let (b, sum) = body.split_once('*').unwrap();
        assert_eq!(
            u8::from_str_radix(sum, 16).unwrap(),
            pointcloud::nmea::checksum(b),
            "{s}"
        );
    }
    // GGA then RMC per fix, in time order; 1/4 of the track's 0.2 s spacing apart on arrival.
    assert!(got.iter().step_by(2).all(|(_, s)| s.starts_with("$GPGGA")));
    let spread = got.last().unwrap().0 - got[0].0;
    let span_s = (fixes - 1) as f64 * 0.2 / 4.0;
    assert!(
        (spread - span_s).abs() < 0.1,
        "arrivals over {spread} s, track {span_s} s at 4×"
    );
    // Read back with the NMEA reader georef uses, and compare with the track itself.
    let dir = tempfile::tempdir().unwrap();
    let nmea = dir.path().join("sent.nmea");
    std::fs::write(
        &nmea,
        got.iter().map(|(_, s)| s.as_str()).collect::<String>(),
    )
    .unwrap();
    let anchor = 1_533_110_590.0;
    let cfg = georef::GnssConfig {
        utm_zone: Some("31N".into()),
        ..Default::default()
    };
    let (back, _) = georef::load_track(&nmea, &cfg, anchor).unwrap();
    let (orig, _) = georef::load_track(&track, &cfg, anchor).unwrap();
    let k0 = orig
        .t
        .iter()
        .position(|&t| (t - back.t[0]).abs() < 1e-3)
        .expect("the first fix sent is on the track");
    assert_eq!(back.t.len(), fixes);
    for k in 0..fixes {
        assert!((back.t[k] - orig.t[k0 + k]).abs() < 1e-3, "time of fix {k}");
        for c in 0..3 {
            let d = (back.p[k][c] - orig.p[k0 + k][c]).abs();
            assert!(d < 2e-3, "fix {k} axis {c}: {d} m off");
        }
    }
    // The fixes sent are those of the capture's time (sensor clock 08:03:10.26 → 08:03:12.27 ± 1 s).
    let first = back.t[0] - 1_533_110_400.0; // s past 2018-08-01T08:00Z
    assert!(
        (first - 189.26).abs() < 0.21,
        "first fix {first} s past 08:00"
    );
}
