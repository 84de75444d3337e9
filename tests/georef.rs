//! `fruitcloud georef` on the real GRAP capture and track (the library-level comparisons with the
//! MATLAB procedure live in crates/georef/tests/real_grap.rs).

mod support;

use std::process::Command;

const PCAP: &str = "real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap";
const TRACK: &str = "real/GNSS_Track_data_sample.txt";

#[test]
fn cli_georeferences_the_real_capture_with_sensor_clock() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("row.las");
    let o = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(support::shared_data(TRACK))
        .args(["--preset", "grap-mtls", "--json", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&j).unwrap());
    assert_eq!(j["lidar"]["start_utc"], "2018-08-01T08:03:10.258Z");
    // Sensor clock: 08:03:10.258 → 08:03:12.269..270 (the capture clock would say 08:03:13.25).
    let end = j["lidar"]["end_utc"].as_str().unwrap();
    assert!(
        end == "2018-08-01T08:03:12.269Z" || end == "2018-08-01T08:03:12.270Z",
        "{end}"
    );
    assert!((j["overlap"]["duration_s"].as_f64().unwrap() - 2.011).abs() < 0.002);
    let bearing = j["travel"]["bearing_deg"].as_f64().unwrap();
    assert!((180.0..200.0).contains(&bearing), "{bearing}");
    let from = j["travel"]["moving_from_utc"].as_str().unwrap();
    assert!(from.starts_with("2018-08-01T08:03:12."), "{from}");
    assert!(j["points"]["output"].as_u64().unwrap() > 200_000);
    assert_eq!(j["epsg"], 32631);
    let cloud = pointcloud::io::read(&out, None).unwrap();
    assert_eq!(cloud.len() as u64, j["points"]["output"].as_u64().unwrap());
    assert!(
        cloud
            .crs_wkt
            .as_deref()
            .unwrap_or("")
            .contains("UTM zone 31N")
    );
    // The capture clock (2.992 s ahead) would need an offset; the sensor clock does not.
    let o = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(support::shared_data(TRACK))
        .args(["--preset", "grap-mtls", "--time-offset", "-86400", "-o"])
        .arg(dir.path().join("x.las"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no time overlap"), "{err}");
}

#[test]
fn cli_names_the_bad_gnss_line() {
    let dir = tempfile::tempdir().unwrap();
    let track = dir.path().join("t.txt");
    std::fs::write(
        &track,
        "80310.00 0 288334.5 4615913.7 283.9 0\n80310.20 0 288334.5 4615913.7 283.9 0\n\
         80310.40 0 288334.5 nope 283.9 0\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(&track)
        .args(["--preset", "grap-mtls", "-o"])
        .arg(dir.path().join("x.las"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("t.txt, line 3") && err.contains("northing"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// Streaming: the CLI reads the capture again instead of holding it (georef::stream).

use georef::split::{RowAxis, auto_boundaries, split, tree_file_name};
use georef::{GeorefConfig, GeorefSummary, georeference, load_track, merge_passes};
use pcap_velodyne::encode::{BlockData, ChannelReturn, PcapWriter, encode_data_packet};
use pcap_velodyne::encode::{encode_position_packet, nmea_gprmc};
use pcap_velodyne::{DecodeConfig, Model, PpsStatus, ReturnMode};
use pointcloud::PointCloud;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

fn fruitcloud() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
}

/// The in-memory path the CLI used before streaming: decode the whole capture, date it,
/// georeference it, merge the passes (pass ids 0, 1...).
fn in_memory(
    lidars: &[PathBuf],
    gnss: &Path,
    cfg: &GeorefConfig,
) -> (PointCloud, Vec<GeorefSummary>) {
    let (mut clouds, mut sums) = (Vec::new(), Vec::new());
    for (i, l) in lidars.iter().enumerate() {
        let mut d = pcap_velodyne::decode_file(l, &DecodeConfig::default()).unwrap();
        pcap_velodyne::to_unix_utc(&mut d.cloud, &d.summary).unwrap();
        let span = georef::time_span(&d.cloud).unwrap();
        let (track, report) = load_track(gnss, &cfg.gnss, span.start).unwrap();
        let mut pcfg = cfg.clone();
        if lidars.len() > 1 {
            pcfg.pass_id = Some(i as u16);
        }
        let (out, s) = georeference(&d.cloud, track, report, &pcfg).unwrap();
        clouds.push(out);
        sums.push(s);
    }
    let row = if clouds.len() == 1 {
        clouds.pop().unwrap()
    } else {
        merge_passes(&clouds, None).unwrap()
    };
    (row, sums)
}

fn same_bytes(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(
        x == y,
        "{} ({} B) differs from {} ({} B)",
        a.display(),
        x.len(),
        b.display(),
        y.len()
    );
}

/// A config file with small streaming blocks, so the real capture (403,495 points) goes through
/// dozens of blocks.
fn small_blocks(dir: &Path, points: usize) -> PathBuf {
    let p = dir.join("stream.toml");
    std::fs::write(&p, format!("[georef]\nstream_chunk_points = {points}\n")).unwrap();
    p
}

#[test]
fn streamed_cli_writes_the_in_memory_row_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let conf = small_blocks(dir.path(), 7_001);
    let (pcap, track) = (support::shared_data(PCAP), support::shared_data(TRACK));
    for (interp, ext) in [("point", "las"), ("chunk", "ply"), ("point", "npy")] {
        let out = dir.path().join(format!("row_{interp}.{ext}"));
        let o = fruitcloud()
            .args(["georef", "--lidar"])
            .arg(&pcap)
            .arg("--gnss")
            .arg(&track)
            .args([
                "--preset",
                "grap-mtls",
                "--interpolation",
                interp,
                "--json",
                "--config",
            ])
            .arg(&conf)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let mut cfg = GeorefConfig::preset("grap-mtls").unwrap();
        cfg.interpolation = if interp == "chunk" {
            georef::Interpolation::Chunk
        } else {
            georef::Interpolation::Point
        };
        let (row, sums) = in_memory(std::slice::from_ref(&pcap), &track, &cfg);
        let want = dir.path().join(format!("want_{interp}.{ext}"));
        pointcloud::io::write(&want, &row, None).unwrap();
        same_bytes(&out, &want);
        // The summary is the in-memory one, key for key, plus the CLI's own keys.
        let s = serde_json::to_value(&sums[0]).unwrap();
        for (k, v) in s.as_object().unwrap() {
            assert_eq!(&j[k], v, "{interp}: key {k}");
        }
        assert_eq!(j["output_points"].as_u64().unwrap(), row.len() as u64);
        assert_eq!(j["decode"]["points"], 403_495);
    }
}

#[test]
fn streamed_cli_merges_passes_and_splits_trees_like_in_memory() {
    let dir = tempfile::tempdir().unwrap();
    let conf = small_blocks(dir.path(), 50_000);
    let (pcap, track) = (support::shared_data(PCAP), support::shared_data(TRACK));
    // The same capture twice stands in for two passes (E + W); PLY needs a counting read.
    for ext in ["las", "ply"] {
        let out = dir.path().join(format!("H1_n_E.{ext}"));
        let o = fruitcloud()
            .args(["georef", "--lidar"])
            .arg(&pcap)
            .arg("--lidar")
            .arg(&pcap)
            .arg("--gnss")
            .arg(&track)
            .args([
                "--preset",
                "grap-mtls",
                "--split-trees",
                "auto",
                "--json",
                "--config",
            ])
            .arg(&conf)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let cfg = GeorefConfig::preset("grap-mtls").unwrap();
        let (row, sums) = in_memory(&[pcap.clone(), pcap.clone()], &track, &cfg);
        assert_eq!(row.pass_id.as_ref().unwrap().last(), Some(&1));
        let want = dir.path().join(format!("want.{ext}"));
        pointcloud::io::write(&want, &row, None).unwrap();
        same_bytes(&out, &want);
        assert_eq!(j["passes"].as_array().unwrap().len(), 2);
        assert_eq!(j["passes"][1], serde_json::to_value(&sums[1]).unwrap());
        let axis = RowAxis::from_bearing(
            [sums[0].origin[0], sums[0].origin[1]],
            sums[0].attitude.bearing_deg,
        );
        let (_, b) = auto_boundaries(&row, &axis, &cfg.split);
        let trees = split(&row, &axis, &b);
        let listed = j["trees"].as_array().unwrap();
        assert_eq!(listed.len(), trees.len());
        assert!(!trees.is_empty());
        for (i, t) in trees.iter().enumerate() {
            let name = tree_file_name(i + 1, "H1_n_E", ext);
            assert_eq!(listed[i]["points"], t.len() as u64, "tree {}", i + 1);
            assert!(listed[i]["file"].as_str().unwrap().ends_with(&name));
            let want = dir.path().join(format!("want_{name}"));
            pointcloud::io::write(&want, t, None).unwrap();
            same_bytes(&dir.path().join(&name), &want);
        }
    }
}

/// 2018-08-01T08:05:00Z.
const GEN_T0: f64 = 1_533_110_700.0;
/// One VLP-16 packet: 12 blocks × 2 firing sequences × 55.296 µs.
const GEN_PACKET_US: f64 = 1327.104;

/// Writes a synthetic VLP-16 capture of `seconds` (strongest return, 10 Hz, a PPS-locked
/// `$GPRMC` every 100 packets) and its 20 Hz GRAP TXT track (north at 0.125 m/s), streaming
/// (constant memory). Every firing returns at `range_m`: the lateral band −4 < X < 4 m and the
/// floor cut keep the azimuths within asin(4/range) of straight up, so the output is a known
/// fraction of the input.
fn write_capture(dir: &Path, seconds: f64, range_m: f32) -> (PathBuf, PathBuf, u64) {
    let pcap = dir.join("long.pcap");
    let mut w = PcapWriter::new(BufWriter::with_capacity(
        1 << 20,
        std::fs::File::create(&pcap).unwrap(),
    ))
    .unwrap();
    let packets = (seconds * 1e6 / GEN_PACKET_US) as u64;
    let hour = (GEN_T0 / 3600.0).floor() * 3600.0;
    let block_us = GEN_PACKET_US / 12.0;
    let mut blocks = [BlockData::default(); 12];
    for k in 0..packets {
        let t_us = (GEN_T0 - hour) * 1e6 + k as f64 * GEN_PACKET_US;
        for (b, blk) in blocks.iter_mut().enumerate() {
            let tb = k as f64 * GEN_PACKET_US + b as f64 * block_us;
            blk.azimuth_centideg = ((tb * 1e-6 * 3600.0 * 100.0).round() as u64 % 36000) as u16;
            for (c, ch) in blk.channels.iter_mut().enumerate() {
                *ch = ChannelReturn {
                    distance_m: range_m,
                    reflectivity: ((k as usize + c) % 100) as u8,
                };
            }
        }
        let cap = hour + t_us * 1e-6;
        let p = encode_data_packet(
            &blocks,
            t_us.round() as u32,
            ReturnMode::Strongest,
            Model::Vlp16,
        );
        w.write_udp(cap, 2368, &p).unwrap();
        if k % 100 == 0 {
            let nmea = nmea_gprmc(cap, 41.667, 0.4575);
            let p = encode_position_packet(t_us.round() as u32, PpsStatus::Locked, &nmea);
            w.write_udp(cap, 8308, &p).unwrap();
        }
    }
    w.finish().unwrap();
    let track = dir.join("long_track.txt");
    let mut t = BufWriter::new(std::fs::File::create(&track).unwrap());
    let day0 = (GEN_T0 / 86_400.0).floor() * 86_400.0;
    for i in 0..((seconds + 10.0) * 20.0) as i64 {
        let ts = GEN_T0 - 5.0 + i as f64 * 0.05;
        let sod = ts - day0;
        let hhmmss = (sod / 3600.0).floor() * 10_000.0
            + ((sod % 3600.0) / 60.0).floor() * 100.0
            + sod % 60.0;
        use std::io::Write;
        writeln!(
            t,
            "{hhmmss:.2} 0 288330.000 {:.4} 285.000 0",
            4_615_900.0 + 0.125 * (ts - GEN_T0)
        )
        .unwrap();
    }
    drop(t);
    (pcap, track, packets * 384)
}

/// Runs `cmd` and samples the child's peak resident set (VmHWM, Linux) until it exits:
/// (output, peak kB; 0 where /proc is missing).
fn run_measuring_peak(cmd: &mut Command) -> (std::process::Output, u64) {
    use std::io::Read;
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status_path = format!("/proc/{}/status", child.id());
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out_t = std::thread::spawn(move || {
        let mut v = Vec::new();
        stdout.read_to_end(&mut v).unwrap();
        v
    });
    let err_t = std::thread::spawn(move || {
        let mut v = Vec::new();
        stderr.read_to_end(&mut v).unwrap();
        v
    });
    let mut peak = 0u64;
    let status = loop {
        if let Ok(s) = std::fs::read_to_string(&status_path) {
            for l in s.lines() {
                if let Some(v) = l.strip_prefix("VmHWM:") {
                    let kb = v
                        .trim()
                        .trim_end_matches("kB")
                        .trim()
                        .parse::<u64>()
                        .unwrap_or(0);
                    peak = peak.max(kb);
                }
            }
        }
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    let out = std::process::Output {
        status,
        stdout: out_t.join().unwrap(),
        stderr: err_t.join().unwrap(),
    };
    (out, peak)
}

/// Georeferences a generated capture with `--config` blocks of `block` points and returns the
/// summary, the peak RSS [kB] and the capture size [B].
fn georef_generated(
    dir: &Path,
    seconds: f64,
    range_m: f32,
    block: usize,
    ext: &str,
) -> (serde_json::Value, u64, u64, PathBuf, PathBuf) {
    let (pcap, track, points) = write_capture(dir, seconds, range_m);
    let conf = small_blocks(dir, block);
    let out = dir.join(format!("long_row.{ext}"));
    let bin = std::env::var_os("FRUITCLOUD_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| env!("CARGO_BIN_EXE_fruitcloud").into());
    let t = std::time::Instant::now();
    let (o, peak_kb) = run_measuring_peak(
        Command::new(bin)
            .args(["georef", "--lidar"])
            .arg(&pcap)
            .arg("--gnss")
            .arg(&track)
            .args([
                "--utm-zone",
                "31N",
                "--lever-arm",
                "h1",
                "--json",
                "--config",
            ])
            .arg(&conf)
            .arg("-o")
            .arg(&out),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let size = std::fs::metadata(&pcap).unwrap().len();
    eprintln!(
        "generated capture: {seconds} s, {size} B, {points} points → {} points in {:.1} s, peak RSS {:.1} MiB",
        j["output_points"],
        t.elapsed().as_secs_f64(),
        peak_kb as f64 / 1024.0
    );
    assert_eq!(j["decode"]["points"].as_u64().unwrap(), points);
    assert_eq!(j["points"]["input"].as_u64().unwrap(), points);
    (j, peak_kb, size, pcap, out)
}

#[test]
fn cli_georef_streams_a_capture_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    // 10 s of VLP-16: 2.9 M points, 9.5 MB of pcap; decoded whole it would take ≥ 130 MB
    // (46 B per point), plus the output.
    let (j, peak_kb, size, pcap, out) = georef_generated(dir.path(), 10.0, 20.0, 65_536, "las");
    let n_in = j["points"]["input"].as_u64().unwrap();
    assert!(n_in > 2_800_000, "{n_in}");
    // The lateral band keeps |α| < asin(4/20) = 11.5° around straight up: 6.4 %.
    let kept = j["output_points"].as_u64().unwrap() as f64 / n_in as f64;
    assert!((kept - 0.064).abs() < 0.01, "{kept}");
    assert!(size > 9_000_000, "{size}");
    if peak_kb > 0 {
        assert!(
            peak_kb < 64 * 1024,
            "peak RSS {} MiB for a {} MB capture: not streaming",
            peak_kb / 1024,
            size / 1_000_000
        );
    }
    // Byte for byte what the in-memory path writes.
    let cfg = GeorefConfig {
        lever_arm_m: georef::mount::LEVER_ARM_H1_M,
        gnss: georef::GnssConfig {
            utm_zone: Some("31N".into()),
            ..Default::default()
        },
        ..Default::default()
    };
    let (row, _) = in_memory(&[pcap], &dir.path().join("long_track.txt"), &cfg);
    let want = dir.path().join("want.las");
    pointcloud::io::write(&want, &row, None).unwrap();
    same_bytes(&out, &want);
}

/// The bounded-memory proof on a capture far larger than the bound (and than RAM when decoded
/// whole): `GEOREF_STREAM_SECONDS` of VLP-16 (default 2400 s: 2.1 GB of pcap, 694 M points, which
/// decoded whole need ≥ 32 GB). Run by `benches/georef/streaming.sh` with a release binary
/// (`FRUITCLOUD_BIN`).
#[test]
#[ignore = "writes a 2 GB capture; run by benches/georef/streaming.sh"]
fn cli_georef_streams_a_capture_larger_than_memory() {
    let seconds: f64 = std::env::var("GEOREF_STREAM_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2400.0);
    let base = std::env::var_os("GEOREF_STREAM_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let dir = tempfile::tempdir_in(base).unwrap();
    // Range 60 m: the band keeps |α| < 3.8° around straight up, 2.1 % (a 1 GB LAS row).
    let (j, peak_kb, size, _, _) = georef_generated(
        dir.path(),
        seconds,
        60.0,
        GeorefConfig::default().stream_chunk_points,
        "las",
    );
    println!(
        "STREAM capture_bytes={size} input_points={} output_points={} peak_rss_mib={:.1}",
        j["points"]["input"],
        j["output_points"],
        peak_kb as f64 / 1024.0
    );
    assert!(
        peak_kb > 0 && peak_kb < 256 * 1024,
        "peak RSS {} MiB",
        peak_kb / 1024
    );
}

/// Issue 19, item 6: `georef -o row.csv` wrote 10 unnamed columns (read back as col_5…col_10);
/// its CSV now starts with a header row naming them, and they read back by name.
#[test]
fn cli_georef_csv_has_a_header_row() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("row.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(support::shared_data(TRACK))
        .args(["--preset", "grap-mtls", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    let cloud = pointcloud::io::read(&out, None).unwrap();
    let names = cloud.column_names();
    assert_eq!(header, names.join(","));
    assert!(names.len() >= 10, "{names:?}");
    assert!(!names.iter().any(|n| n.starts_with("col_")), "{names:?}");
    for n in ["x", "y", "z", "reflectance", "time", "laser_id"] {
        assert!(names.iter().any(|c| c == n), "{n} in {names:?}");
    }
    // The rows below it are numbers only.
    let row = text.lines().nth(1).unwrap();
    assert!(row.split(',').all(|f| f.parse::<f64>().is_ok()), "{row}");
}

// ---------------------------------------------------------------------------------------------
// Bad GNSS input through the CLI (the library-level tests are in crates/georef).

/// A 5 Hz GRAP TXT track around the real capture (08:03:10.258 → 08:03:12.270 UTC) moving south
/// at 0.1 m/s; `edit` may drop or change the rows (index, hhmmss, line).
fn grap_track(dir: &Path, name: &str, edit: &dyn Fn(usize, f64, String) -> Vec<String>) -> PathBuf {
    let mut txt = String::new();
    for i in 0..125 {
        let sod = 8.0 * 3600.0 + 3.0 * 60.0 + i as f64 * 0.2;
        let hhmmss = 80_300.0 + i as f64 * 0.2;
        let line = format!(
            "{hhmmss:.2} 0 288334.500 {:.4} 283.900 0",
            4_615_913.7 - 0.1 * (sod - 8.0 * 3600.0 - 180.0)
        );
        for l in edit(i, hhmmss, line) {
            txt.push_str(&l);
            txt.push('\n');
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, txt).unwrap();
    p
}

fn georef_with_track(dir: &Path, track: &Path) -> std::process::Output {
    fruitcloud()
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(track)
        .args(["--preset", "grap-mtls", "--json", "-o"])
        .arg(dir.join("row.las"))
        .output()
        .unwrap()
}

#[test]
fn cli_refuses_gnss_rows_out_of_order_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    // Rows 60 and 61 swapped: line 62 (1-based) goes back in time.
    let track = grap_track(dir.path(), "swapped.txt", &|i, _, l| match i {
        60 => vec![],
        61 => vec![
            l.clone(),
            format!("{:.2}{}", 80_300.0 + 60.0 * 0.2, &l[8..]),
        ],
        _ => vec![l],
    });
    let o = georef_with_track(dir.path(), &track);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("swapped.txt, line 62") && err.contains("earlier than"),
        "{err}"
    );
    // With gnss.reorder the same file is sorted and the moved rows reported.
    let conf = dir.path().join("reorder.toml");
    std::fs::write(&conf, "[georef.gnss]\nreorder = true\n").unwrap();
    let o = fruitcloud()
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(&track)
        .args(["--preset", "grap-mtls", "--json", "--config"])
        .arg(&conf)
        .arg("-o")
        .arg(dir.path().join("sorted.las"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["track"]["reordered"], 2);
}

#[test]
fn cli_drops_and_counts_duplicated_gnss_rows() {
    let dir = tempfile::tempdir().unwrap();
    let track = grap_track(dir.path(), "dups.txt", &|i, _, l| {
        if i % 10 == 3 {
            vec![l.clone(), l]
        } else {
            vec![l]
        }
    });
    let o = georef_with_track(dir.path(), &track);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["track"]["duplicates_dropped"], 13);
    assert_eq!(j["track"]["samples"], 125);
    let w = j["warnings"].to_string();
    assert!(w.contains("13 duplicated GNSS sample(s) dropped"), "{w}");
}

#[test]
fn cli_drops_and_counts_points_in_gnss_gaps() {
    let dir = tempfile::tempdir().unwrap();
    // No sample in 08:03:10.8 < t < 08:03:12.0: a 1.2 s gap (> max_gap_s = 1 s) inside the
    // LiDAR span. Smoothing is off so the gap stays where it is.
    let track = grap_track(dir.path(), "gap.txt", &|_, hms, l| {
        if hms > 80_310.81 && hms < 80_311.99 {
            vec![]
        } else {
            vec![l]
        }
    });
    let o = fruitcloud()
        .args(["georef", "--lidar"])
        .arg(support::shared_data(PCAP))
        .arg("--gnss")
        .arg(&track)
        .args(["--preset", "grap-mtls", "--smooth", "1", "--json", "-o"])
        .arg(dir.path().join("row.las"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &j["points"];
    let gap = p["dropped_gap"].as_u64().unwrap();
    // 1.2 s of the 2.01 s capture, less the filtered points: well over 100k points.
    assert!(gap > 100_000, "{p}");
    let removed: u64 = [
        "removed_range",
        "removed_lateral",
        "removed_platform",
        "removed_floor",
    ]
    .iter()
    .map(|k| p[*k].as_u64().unwrap())
    .sum();
    assert_eq!(
        p["input"].as_u64().unwrap(),
        removed
            + gap
            + p["dropped_outside_track"].as_u64().unwrap()
            + p["output"].as_u64().unwrap(),
        "{p}"
    );
    assert_eq!(
        j["track"]["max_interval_s"]
            .as_f64()
            .map(|x| (x * 10.0).round()),
        Some(12.0)
    );
    let w = j["warnings"].to_string();
    assert!(
        w.contains(&format!("{gap} point(s) fell in GNSS gaps")),
        "{w}"
    );
    // Every written point has a time outside the gap (nothing extrapolated across it).
    let cloud = pointcloud::io::read(&dir.path().join("row.las"), None).unwrap();
    let hour = 1_533_110_580.0; // 2018-08-01T08:03:00Z
    for &t in cloud.time.as_ref().unwrap() {
        let s = t - hour;
        assert!(
            !(s > 10.8 + 1e-6 && s < 12.0 - 1e-6),
            "point at {s} s in the gap"
        );
    }
}

#[test]
fn cli_refuses_a_track_that_misses_the_capture_with_both_spans() {
    let dir = tempfile::tempdir().unwrap();
    // The same track an hour later.
    let track = grap_track(dir.path(), "later.txt", &|_, _, l| {
        vec![format!("9{}", &l[1..])]
    });
    let o = georef_with_track(dir.path(), &track);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no time overlap")
            && err.contains("2018-08-01T08:03:10.258Z")
            && err.contains("2018-08-01T09:03:0")
            && err.contains("later.txt"),
        "{err}"
    );
    assert!(!dir.path().join("row.las").exists());
}

/// `--split-trees auto` on a simulated row cuts as many trees as were planted, each boundary
/// near the middle between two planted trunks. (The simulator's low canopy fills the trunk
/// band between the trunks: the minimum spacing alone cut such rows into 1.5-2× their trees.)
#[test]
fn auto_split_of_a_simulated_row_finds_the_planted_trees() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("S");
    let o = fruitcloud()
        .args([
            "simulate", "--trees", "5", "--seed", "5", "--passes", "h1-e", "--out",
        ])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = fruitcloud()
        .arg("georef")
        .arg("--lidar")
        .arg(sim.join("lidar/h1-e.pcap"))
        .arg("--gnss")
        .arg(sim.join("gnss/h1-e.nmea"))
        .args(["--lever-arm", "h1", "--split-trees", "auto", "--json", "-o"])
        .arg(dir.path().join("row.las"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let scene: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("scene.json")).unwrap()).unwrap();
    let origin: Vec<f64> = serde_json::from_value(j["origin"].clone()).unwrap();
    let axis = RowAxis::from_bearing(
        [origin[0], origin[1]],
        j["attitude"]["bearing_deg"].as_f64().unwrap(),
    );
    let mut trunks: Vec<f64> = scene["trees"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            axis.s(
                t["base_utm"][0].as_f64().unwrap(),
                t["base_utm"][1].as_f64().unwrap(),
            )
        })
        .collect();
    trunks.sort_by(f64::total_cmp);
    let trees = j["trees"].as_array().unwrap();
    assert_eq!(trees.len(), trunks.len(), "{trees:?} for trunks {trunks:?}");
    for (k, w) in trunks.windows(2).enumerate() {
        let cut = trees[k]["s_m"][1].as_f64().unwrap();
        let mid = (w[0] + w[1]) / 2.0;
        assert!(
            (cut - mid).abs() < 0.25,
            "boundary {k}: {cut} for trunks {trunks:?}"
        );
    }
}
