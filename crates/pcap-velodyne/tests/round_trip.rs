//! Encoder round trips: firings → packets → pcap / MCAP → decoder gives the encoded ranges back
//! at the positions `Calibration::ray` predicts, for every model, single and dual return, across
//! an hour rollover, with UTC from the position packets' NMEA.
#![allow(clippy::needless_range_loop)] // slot/channel indices mirror the packet layout

#[path = "../../../tests/support/mod.rs"]
mod support;

use pcap_velodyne::encode::{self, BlockData, ChannelReturn, McapWriter, NavSatFix, PcapWriter};
use pcap_velodyne::types::{BLOCKS_PER_PACKET, CHANNELS_PER_BLOCK};
use pcap_velodyne::{
    AzimuthInterpolation, Calibration, DecodeConfig, Model, PpsStatus, ReturnMode, decode_file,
    decode_reader, firing_azimuths, to_unix_utc,
};
use pointcloud::TimeReference;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// A deterministic "scene": range [m] seen by `laser` at azimuth `a` [°] (0 = no return).
fn scene_range(laser: usize, a: f64, salt: u32) -> f32 {
    let h = (laser as u32).wrapping_mul(2_654_435_761)
        ^ ((a * 100.0) as u32).wrapping_mul(40_503)
        ^ salt;
    if h.is_multiple_of(17) {
        return 0.0;
    }
    (2.0 + 30.0 * (0.5 + 0.5 * (a.to_radians() * 3.0 + laser as f64).sin())
        + f64::from(h % 1000) * 1e-3) as f32
}

/// One expected point.
#[derive(Debug, Clone, Copy)]
struct Expect {
    xyz: [f32; 3],
    t_us: f64,
    laser: u8,
    refl: u8,
    rt: u8,
}

struct Capture {
    packets: Vec<(f64, [u8; 1206])>,
    expected: Vec<Expect>,
}

/// Synthesises `n` packets of `model` in `mode` starting at `t0_us` past the hour (the sensor
/// clock) at 10 Hz, and what the decoder must return for them.
fn synth(model: Model, mode: ReturnMode, n: usize, t0_us: u64, capture_t0: f64) -> Capture {
    let calib = Calibration::for_model(model);
    let unit = model.distance_unit_m();
    let slots = if mode == ReturnMode::Dual { 6 } else { 12 };
    let t_block = model.block_duration_us();
    // 10 Hz: 36000 centidegrees per 100 ms.
    let cdeg_per_us = 36000.0 / 100_000.0;
    let mut packets = Vec::new();
    let mut expected = Vec::new();
    let mut t_us = t0_us as f64;
    for k in 0..n {
        let mut blocks = [BlockData::default(); 12];
        let mut az = [0u16; 12];
        for s in 0..slots {
            let a = ((t_us + s as f64 * t_block) * cdeg_per_us).round() as u64 % 36000;
            for b in 0..(12 / slots) {
                az[s * (12 / slots) + b] = a as u16;
            }
        }
        let ok = [true; 12];
        let azs = firing_azimuths(model, mode, &az, &ok, AzimuthInterpolation::PacketRate);
        for s in 0..slots {
            for c in 0..CHANNELS_PER_BLOCK {
                let laser = c % model.lasers();
                let a = azs[s][c];
                // The packet carries whole microseconds.
                let t = t_us.floor() + s as f64 * t_block + model.channel_offset_us(c);
                let r_last = scene_range(laser, a, k as u32);
                let refl = ((laser * 7 + c + k) % 256) as u8;
                let mut push = |r: f32, refl: u8, rt: u8| {
                    if r == 0.0 {
                        return;
                    }
                    let q = f64::from(encode::raw_distance(r, model)) * unit;
                    let p = calib.point(laser, a, q, true);
                    expected.push(Expect {
                        xyz: p.map(|v| v as f32),
                        t_us: t,
                        laser: laser as u8,
                        refl,
                        rt,
                    });
                };
                if mode == ReturnMode::Dual {
                    // Every third channel: strongest = last (one "both" point).
                    let r_strong = if c % 3 == 0 {
                        r_last
                    } else {
                        scene_range(laser, a + 7.0, 99)
                    };
                    blocks[2 * s].azimuth_centideg = az[2 * s];
                    blocks[2 * s + 1].azimuth_centideg = az[2 * s];
                    blocks[2 * s].channels[c] = ChannelReturn {
                        distance_m: r_last,
                        reflectivity: refl,
                    };
                    blocks[2 * s + 1].channels[c] = ChannelReturn {
                        distance_m: r_strong,
                        reflectivity: refl / 2,
                    };
                    if r_last != 0.0
                        && encode::raw_distance(r_last, model)
                            == encode::raw_distance(r_strong, model)
                    {
                        push(r_last, refl, 3);
                    } else {
                        push(r_last, refl, 2);
                        push(r_strong, refl / 2, 1);
                    }
                } else {
                    blocks[s].azimuth_centideg = az[s];
                    blocks[s].channels[c] = ChannelReturn {
                        distance_m: r_last,
                        reflectivity: refl,
                    };
                    push(r_last, refl, if mode == ReturnMode::Last { 2 } else { 1 });
                }
            }
        }
        let ts = (t_us as u64 % 3_600_000_000) as u32;
        let pkt = encode::encode_data_packet(&blocks, ts, mode, model);
        packets.push((capture_t0 + (t_us - t0_us as f64) * 1e-6, pkt));
        t_us += model.packet_interval_us(mode);
        let _ = k;
    }
    assert_eq!(BLOCKS_PER_PACKET, 12);
    Capture { packets, expected }
}

/// Unix time of the top of the hour the synthetic sensor clock counts from.
const HOUR0: f64 = 1_533_110_400.0; // 2018-08-01T08:00:00Z

fn write_pcap(cap: &Capture, t0_us: u64, with_position: bool) -> Vec<u8> {
    let mut w = PcapWriter::new(Vec::new()).unwrap();
    let mut next_pos = 0.0;
    for (i, (t, pkt)) in cap.packets.iter().enumerate() {
        if with_position && *t >= next_pos {
            // One position packet a second-ish, stamped with the sensor clock.
            let sensor_s = t0_us as f64 * 1e-6 + (*t - cap.packets[0].0);
            let nmea = encode::nmea_gprmc(HOUR0 + sensor_s.floor(), 41.6669, 0.4575);
            let ts = ((sensor_s * 1e6) as u64 % 3_600_000_000) as u32;
            let p = encode::encode_position_packet(ts, PpsStatus::Locked, &nmea);
            w.write_udp(*t, 8308, &p).unwrap();
            next_pos = *t + 0.25;
        }
        w.write_udp(*t, 2368, pkt).unwrap();
        let _ = i;
    }
    w.finish().unwrap()
}

fn check(decoded: &pcap_velodyne::Decoded, cap: &Capture, t0_us: u64) {
    let c = &decoded.cloud;
    assert_eq!(c.len(), cap.expected.len(), "point count");
    assert_eq!(c.time_reference, TimeReference::PastHour);
    let t = c.time.as_ref().unwrap();
    let laser = c.laser_id.as_ref().unwrap();
    let refl = c.reflectance.as_ref().unwrap();
    let rt = c.return_type.as_ref().unwrap();
    // Unwrapped past-hour time: the synthetic clock counts from t0_us in the first hour.
    let hour_base = (t0_us / 3_600_000_000) as f64 * 3600.0;
    for (i, e) in cap.expected.iter().enumerate() {
        assert_eq!(c.xyz[i], e.xyz, "position of point {i}");
        assert!(
            (t[i] + hour_base - e.t_us * 1e-6).abs() < 1e-9,
            "time of point {i}: {} vs {}",
            t[i],
            e.t_us * 1e-6
        );
        assert_eq!(
            (laser[i], refl[i] as u8, rt[i]),
            (e.laser, e.refl, e.rt),
            "point {i}"
        );
    }
}

#[test]
fn every_model_round_trips_single_and_dual() {
    // The VLS-128's banked blocks have their own round trip (`vls128_round_trips_...`).
    for model in Model::ALL.into_iter().filter(|m| !m.is_banked()) {
        for mode in [ReturnMode::Strongest, ReturnMode::Last, ReturnMode::Dual] {
            let t0 = 1_000_000_000u64;
            let cap = synth(model, mode, 120, t0, HOUR0 + 1000.0 + 3.0);
            let bytes = write_pcap(&cap, t0, true);
            // The VLP-32A and VLP-32B share a product id: the model must be given.
            let shared = Model::ALL
                .iter()
                .filter(|m| m.product_id() == model.product_id())
                .count()
                > 1;
            let cfg = DecodeConfig {
                model: shared.then_some(model),
                ..DecodeConfig::default()
            };
            let d = decode_reader(Cursor::new(bytes), Path::new("synthetic.pcap"), &cfg).unwrap();
            assert_eq!(
                d.summary.model,
                Some(model),
                "{model} {mode:?}: {:?}",
                d.summary.warnings
            );
            assert!(d.summary.warnings.is_empty(), "{:?}", d.summary.warnings);
            assert_eq!(d.summary.return_mode, Some(mode));
            assert_eq!(d.summary.corrupt_blocks, 0);
            check(&d, &cap, t0);
            if mode == ReturnMode::Dual {
                assert!(
                    d.cloud.return_type.as_ref().unwrap().contains(&3),
                    "some returns are both"
                );
            }
            // UTC from the NMEA, and the capture clock's 3 s lead measured.
            assert_eq!(d.summary.hour_source.as_deref(), Some("nmea-rmc"));
            assert_eq!(d.summary.hour_start_unix_s, Some(HOUR0));
            let off = d.summary.capture_minus_sensor_s.unwrap();
            assert!((off - 3.0).abs() < 2e-6, "capture offset {off}");
            let mut utc = d.cloud.clone();
            to_unix_utc(&mut utc, &d.summary).unwrap();
            assert_eq!(utc.time_reference, TimeReference::UnixUtc);
            let first = cap.expected[0].t_us * 1e-6 + HOUR0;
            assert!((utc.time.as_ref().unwrap()[0] - first).abs() < 1e-6);
        }
    }
}

#[test]
fn hour_rollover_keeps_time_monotonic_and_utc_right() {
    let model = Model::Vlp16;
    // Start 50 ms before the top of the hour 08:59:59.95; 150 packets ≈ 0.2 s.
    let t0 = 3_599_950_000u64;
    let cap = synth(model, ReturnMode::Strongest, 150, t0, HOUR0 + 3599.95);
    let bytes = write_pcap(&cap, t0, true);
    let d = decode_reader(
        Cursor::new(bytes),
        Path::new("rollover.pcap"),
        &DecodeConfig::default(),
    )
    .unwrap();
    assert_eq!(d.summary.hour_rollovers, 1);
    check(&d, &cap, t0);
    let t = d.cloud.time.as_ref().unwrap();
    assert!(
        t.windows(2).all(|w| w[1] >= w[0] - 1e-4),
        "time stays monotonic per firing order"
    );
    assert!(
        *t.last().unwrap() > 3600.0,
        "times past the rollover continue past 3600 s"
    );
    let mut utc = d.cloud.clone();
    to_unix_utc(&mut utc, &d.summary).unwrap();
    assert_eq!(d.summary.hour_start_unix_s, Some(HOUR0));
    let last = utc.time.as_ref().unwrap().last().copied().unwrap();
    assert!(last > HOUR0 + 3600.0 && last < HOUR0 + 3600.2, "{last}");
}

#[test]
fn mcap_from_the_encoder_decodes_to_exactly_the_pcap_points() {
    let dir = tempfile::tempdir().unwrap();
    for mode in [ReturnMode::Strongest, ReturnMode::Dual] {
        let t0 = 2_000_000_000u64;
        let cap = synth(Model::Vlp16, mode, 300, t0, HOUR0 + 2000.0);
        let pcap = dir.path().join("a.pcap");
        std::fs::write(&pcap, write_pcap(&cap, t0, false)).unwrap();
        let mcap = dir.path().join("a.mcap");
        let f = std::fs::File::create(&mcap).unwrap();
        let mut w =
            McapWriter::new(std::io::BufWriter::new(f), "/velodyne_packets", "/gnss/fix").unwrap();
        for chunk in cap.packets.chunks(76) {
            w.write_scan(chunk.last().unwrap().0, "velodyne", chunk)
                .unwrap();
        }
        for i in 0..5 {
            let fix = NavSatFix {
                stamp_unix_s: HOUR0 + 2000.0 + f64::from(i) * 0.2,
                status: 2,
                service: 1,
                latitude_deg: 41.6669,
                longitude_deg: 0.4575,
                altitude_m: 250.0,
                position_covariance: [0.0; 9],
                position_covariance_type: 0,
            };
            w.write_navsatfix(&fix, "gnss").unwrap();
        }
        w.finish().unwrap();
        let cfg = DecodeConfig::default();
        let a = decode_file(&pcap, &cfg).unwrap();
        let b = decode_file(&mcap, &cfg).unwrap();
        check(&a, &cap, t0);
        assert_eq!(
            a.cloud, b.cloud,
            "MCAP and pcap clouds identical ({mode:?})"
        );
        assert_eq!(
            b.summary.mcap_messages,
            Some(cap.packets.len().div_ceil(76) as u64)
        );
        assert_eq!(b.summary.mcap_other_topics.get("/gnss/fix"), Some(&5));
        // A wrong topic is a clear error naming the topics present.
        let e = decode_file(
            &mcap,
            &DecodeConfig {
                mcap_topic: "/points".into(),
                ..cfg.clone()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("/velodyne_packets") && e.contains("/points"),
            "{e}"
        );
    }
}

#[test]
fn block_gap_interpolation_also_round_trips() {
    // The manuals' per-block formula through the same shared function.
    let model = Model::Vlp32c;
    let calib = Calibration::for_model(model);
    let mut blocks = [BlockData::default(); 12];
    let mut az = [0u16; 12];
    for (b, blk) in blocks.iter_mut().enumerate() {
        az[b] = (35_900 + 20 * b as u32 % 36000) as u16 % 36000;
        blk.azimuth_centideg = az[b];
        for c in 0..32 {
            blk.channels[c] = ChannelReturn {
                distance_m: 10.0 + c as f32,
                reflectivity: 50,
            };
        }
    }
    let pkt = encode::encode_data_packet(&blocks, 1234, ReturnMode::Strongest, model);
    let mut w = PcapWriter::new(Vec::new()).unwrap();
    w.write_udp(1.0, 2368, &pkt).unwrap();
    let cfg = DecodeConfig {
        azimuth_interpolation: AzimuthInterpolation::BlockGap,
        model: Some(model),
        ..Default::default()
    };
    let d = decode_reader(
        Cursor::new(w.finish().unwrap()),
        Path::new("one.pcap"),
        &cfg,
    )
    .unwrap();
    let azs = firing_azimuths(
        model,
        ReturnMode::Strongest,
        &az,
        &[true; 12],
        AzimuthInterpolation::BlockGap,
    );
    let got_az = d.cloud.extra("azimuth_deg").unwrap();
    assert_eq!(d.cloud.len(), 12 * 32);
    for s in 0..12 {
        for c in 0..32 {
            let i = s * 32 + c;
            assert_eq!(got_az[i], azs[s][c]);
            let p = calib.point(
                c,
                azs[s][c],
                f64::from(encode::raw_distance(10.0 + c as f32, model)) * 0.004,
                true,
            );
            assert_eq!(d.cloud.xyz[i], p.map(|v| v as f32));
        }
    }
    // The azimuth wraps through 0 inside the packet.
    assert!(got_az.iter().any(|&a| a > 359.0) && got_az.iter().any(|&a| a < 1.0));
}

#[test]
fn mcap_bytes_are_identical_across_writes() {
    // The mcap crate keeps the summary's schemas and channels in HashMaps (a new random order
    // per map); McapWriter::finish sorts them, so every write gives the same bytes.
    let t0 = 2_000_000_000u64;
    let cap = synth(Model::Vlp16, ReturnMode::Strongest, 40, t0, HOUR0 + 2000.0);
    let write = || {
        let mut w = McapWriter::new(
            std::io::Cursor::new(Vec::new()),
            "/velodyne_packets",
            "/gnss/fix",
        )
        .unwrap();
        for chunk in cap.packets.chunks(10) {
            w.write_scan(chunk.last().unwrap().0, "velodyne", chunk)
                .unwrap();
        }
        let fix = NavSatFix {
            stamp_unix_s: HOUR0 + 2000.0,
            status: 2,
            service: 1,
            latitude_deg: 41.6669,
            longitude_deg: 0.4575,
            altitude_m: 250.0,
            position_covariance: [0.0; 9],
            position_covariance_type: 0,
        };
        w.write_navsatfix(&fix, "gnss").unwrap();
        w.finish().unwrap().into_inner()
    };
    let first = write();
    for _ in 0..12 {
        assert!(write() == first, "MCAP bytes differ between two writes");
    }
    // Still a valid MCAP: the mcap crate reads its summary (CRC checked) and every message.
    let summary = mcap::Summary::read(&first).unwrap().expect("a summary");
    assert_eq!(summary.channels.len(), 2);
    assert_eq!(summary.schemas.len(), 2);
    assert_eq!(summary.stats.as_ref().unwrap().message_count, 5);
    let mut n = 0;
    for m in mcap::MessageStream::new(&first).unwrap() {
        m.unwrap();
        n += 1;
    }
    assert_eq!(n, 5);
    // The channels sit in id order in the summary section.
    let start = u64::from_le_bytes(
        first[first.len() - 28..first.len() - 20]
            .try_into()
            .unwrap(),
    );
    let ids: Vec<u16> = {
        let mut o = start as usize;
        let mut ids = Vec::new();
        while first[o] != 0x02 {
            let len = u64::from_le_bytes(first[o + 1..o + 9].try_into().unwrap()) as usize;
            if first[o] == 0x04 {
                ids.push(u16::from_le_bytes([first[o + 9], first[o + 10]]));
            }
            o += 9 + len;
        }
        ids
    };
    assert!(ids.len() == 2 && ids[0] < ids[1], "{ids:?}");
}

/// Frame windows the scan tests decode with.
const FRAME_WINDOWS: [Option<[u32; 2]>; 3] = [None, Some([3, 6]), Some([0, 1])];

/// The real GRAP sample and a synthetic dual-return VLP-16 capture written into `dir`.
fn scan_inputs(dir: &Path) -> [PathBuf; 2] {
    let grap = support::shared_data("real/GRAP-UdL-AT_MTLS_velodyne_data_20frames_sample.pcap");
    let t0 = 2_000_000_000u64;
    let dual = dir.join("dual.pcap");
    let cap = synth(Model::Vlp16, ReturnMode::Dual, 400, t0, HOUR0 + 2000.0);
    std::fs::write(&dual, write_pcap(&cap, t0, true)).unwrap();
    [grap, dual]
}

#[test]
fn column_scans_equal_struct_scans_whole_and_windowed() {
    let dir = tempfile::tempdir().unwrap();
    for path in scan_inputs(dir.path()) {
        for frames in FRAME_WINDOWS {
            let cfg = DecodeConfig {
                frames,
                ..DecodeConfig::default()
            };
            let a: Vec<pcap_velodyne::Scan> = pcap_velodyne::Scans::open(&path, &cfg)
                .unwrap()
                .map(|s| s.unwrap())
                .collect();
            let mut cols = pcap_velodyne::Scans::open_columns(&path, &cfg).unwrap();
            let b: Vec<pcap_velodyne::Scan<pcap_velodyne::PointColumns>> =
                (&mut cols).map(|s| s.unwrap()).collect();
            assert_eq!(a.len(), b.len(), "{} {frames:?}: scans", path.display());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.frame, y.frame);
                assert!(!x.points.is_empty());
                assert!(x.points.iter().all(|p| p.frame == x.frame));
                let ys: Vec<pcap_velodyne::Point> = y.points.iter().collect();
                assert_eq!(x.points, ys, "{} frame {}", path.display(), x.frame);
            }
            if let Some([lo, hi]) = frames {
                let f: Vec<u32> = a.iter().map(|s| s.frame).collect();
                // Consecutive frames inside the window (a short capture may end before `hi`).
                assert!(f.iter().all(|x| (lo..hi).contains(x)), "{f:?}");
                assert!(f.windows(2).all(|w| w[1] == w[0] + 1), "{f:?}");
                assert!(f.first().is_none_or(|&x| x == lo), "{f:?}");
            }
            // The whole-file decode is the concatenation of the scans.
            let d = decode_file(&path, &cfg).unwrap();
            let n: usize = a.iter().map(|s| s.points.len()).sum();
            assert_eq!(d.cloud.len(), n);
            assert_eq!(d.summary.points, n as u64);
            assert_eq!(d.summary.frames, a.len() as u64);
            let summary = cols.summary();
            assert_eq!(summary.points, n as u64);
        }
    }
}

#[test]
fn gathered_scans_and_the_summary_only_decode_equal_the_rotations() {
    // Issue 21's fast paths: rotations gathered into blocks (`Scans::gather`) are the
    // concatenation of the rotations, in blocks cut where the rotations reach the size;
    // `summarize_file` reports the summary of the full decode field for field.
    let dir = tempfile::tempdir().unwrap();
    for path in scan_inputs(dir.path()) {
        for frames in FRAME_WINDOWS {
            let cfg = DecodeConfig {
                frames,
                ..DecodeConfig::default()
            };
            let mut one = pcap_velodyne::Scans::open_columns(&path, &cfg).unwrap();
            let rotations: Vec<pcap_velodyne::Scan<pcap_velodyne::PointColumns>> =
                (&mut one).map(|s| s.unwrap()).collect();
            let summary = one.summary();
            assert_eq!(
                pcap_velodyne::summarize_file(&path, &cfg).unwrap(),
                summary,
                "{} {frames:?}",
                path.display()
            );
            let n: usize = rotations.iter().map(|s| s.points.len()).sum();
            for min in [1, 5000, 12_345, usize::MAX] {
                // The blocks of the gathering rule, from the rotations.
                let mut want: Vec<(u32, usize)> = Vec::new();
                let mut open: Option<(u32, usize)> = None;
                for r in &rotations {
                    let o = open.get_or_insert((r.frame, 0));
                    o.1 += r.points.len();
                    if o.1 >= min {
                        want.push(open.take().unwrap());
                    }
                }
                want.extend(open);
                let mut g = pcap_velodyne::Scans::open_columns(&path, &cfg)
                    .unwrap()
                    .gather(min, 1000);
                let blocks: Vec<pcap_velodyne::Scan<pcap_velodyne::PointColumns>> =
                    (&mut g).map(|s| s.unwrap()).collect();
                let got: Vec<(u32, usize)> =
                    blocks.iter().map(|b| (b.frame, b.points.len())).collect();
                assert_eq!(got, want, "{} {frames:?} min {min}", path.display());
                let all: Vec<pcap_velodyne::Point> =
                    blocks.iter().flat_map(|b| b.points.iter()).collect();
                let expect: Vec<pcap_velodyne::Point> =
                    rotations.iter().flat_map(|r| r.points.iter()).collect();
                assert_eq!(all.len(), n);
                assert!(all == expect, "{} {frames:?} min {min}", path.display());
                assert_eq!(
                    g.summary(),
                    summary,
                    "{} {frames:?} min {min}",
                    path.display()
                );
            }
            let (cols, s) = pcap_velodyne::decode_columns(&path, &cfg).unwrap();
            assert_eq!(cols.len(), n);
            assert_eq!(s, summary);
        }
    }
}

#[test]
fn vls128_round_trips_single_and_dual() {
    use encode::{block_firing, channel_firing};
    let model = Model::Vls128;
    let calib = Calibration::for_model(model);
    let unit = model.distance_unit_m();
    let cdeg_per_us = 36000.0 / 100_000.0; // 10 Hz
    for mode in [ReturnMode::Strongest, ReturnMode::Last, ReturnMode::Dual] {
        let dual = mode == ReturnMode::Dual;
        let t0 = 1_000_000_000u64;
        let mut packets = Vec::new();
        // (laser, time [µs], true firing azimuth [°], range [m], reflectivity, return type)
        let mut expected = Vec::new();
        for k in 0..200usize {
            let t_us = (t0 as f64 + k as f64 * model.packet_interval_us(mode)).floor();
            let mut blocks = [BlockData::default(); 12];
            for b in (0..12).step_by(if dual { 2 } else { 1 }) {
                let Some((laser0, tb)) = block_firing(model, mode, b) else {
                    continue;
                };
                let az = ((t_us + tb) * cdeg_per_us).round() as u64 % 36000;
                blocks[b].azimuth_centideg = az as u16;
                if dual {
                    blocks[b + 1].azimuth_centideg = az as u16;
                }
                for c in 0..CHANNELS_PER_BLOCK {
                    let (laser, dt) = channel_firing(model, laser0, c);
                    let a_true = (az as f64 + dt * cdeg_per_us) * 0.01 % 360.0;
                    let r = scene_range(laser, a_true, k as u32);
                    let refl = ((laser * 3 + k) % 256) as u8;
                    let t = t_us + tb + dt;
                    let q = |r: f32| f64::from(encode::raw_distance(r, model)) * unit;
                    blocks[b].channels[c] = ChannelReturn {
                        distance_m: r,
                        reflectivity: refl,
                    };
                    if !dual {
                        if r != 0.0 {
                            let rt = if mode == ReturnMode::Last { 2 } else { 1 };
                            expected.push((laser, t, a_true, q(r), refl, rt));
                        }
                        continue;
                    }
                    let strong = if c % 3 == 0 { r } else { r * 0.5 };
                    blocks[b + 1].channels[c] = ChannelReturn {
                        distance_m: strong,
                        reflectivity: refl / 2,
                    };
                    if r != 0.0 && c % 3 == 0 {
                        expected.push((laser, t, a_true, q(r), refl, 3));
                    } else if r != 0.0 {
                        expected.push((laser, t, a_true, q(r), refl, 2));
                        expected.push((laser, t, a_true, q(strong), refl / 2, 1));
                    }
                }
            }
            let ts = (t_us as u64 % 3_600_000_000) as u32;
            let pkt = encode::encode_data_packet(&blocks, ts, mode, model);
            assert_eq!(pkt[1205], 0xA1);
            packets.push((HOUR0 + 1000.0 + k as f64 * 1e-4, pkt));
        }
        let cap = Capture {
            packets,
            expected: Vec::new(),
        };
        let d = decode_reader(
            Cursor::new(write_pcap(&cap, t0, false)),
            Path::new("vls128.pcap"),
            &DecodeConfig::default(),
        )
        .unwrap();
        assert_eq!(d.summary.model, Some(model), "{:?}", d.summary.warnings);
        assert_eq!(d.summary.model_source.as_deref(), Some("product-id"));
        assert!(d.summary.warnings.is_empty(), "{:?}", d.summary.warnings);
        assert_eq!(d.summary.corrupt_blocks, 0);
        let c = &d.cloud;
        assert_eq!(c.len(), expected.len(), "{mode:?}: point count");
        let (t, laser, refl, rt) = (
            c.time.as_ref().unwrap(),
            c.laser_id.as_ref().unwrap(),
            c.reflectance.as_ref().unwrap(),
            c.return_type.as_ref().unwrap(),
        );
        let (az, dist) = (
            c.extra("azimuth_deg").unwrap(),
            c.extra("distance_m").unwrap(),
        );
        let mut max_daz: f64 = 0.0;
        for (i, e) in expected.iter().enumerate() {
            assert_eq!(
                (usize::from(laser[i]), refl[i] as u8, rt[i]),
                (e.0, e.4, e.5),
                "{mode:?} point {i}"
            );
            assert!(
                (t[i] * 1e6 - e.1).abs() < 1e-3,
                "time {} vs {}",
                t[i] * 1e6,
                e.1
            );
            assert_eq!(dist[i], e.3, "range of point {i}");
            let daz = ((az[i] - e.2 + 180.0).rem_euclid(360.0) - 180.0).abs();
            max_daz = max_daz.max(daz);
            let p = calib.point(e.0, az[i], e.3, true).map(|v| v as f32);
            let q = c.xyz[i];
            for k in 0..3 {
                assert!((p[k] - q[k]).abs() < 1e-5, "position of point {i}");
            }
        }
        // Whole 0.01° steps, interpolated with the packet's rotation rate (the first dual
        // packet has none: its azimuths are the block azimuths, ≤ 0.21° early).
        let bound = if dual { 0.22 } else { 0.011 };
        assert!(max_daz <= bound, "{mode:?}: azimuth off by {max_daz}°");
        if dual {
            let n0 = expected
                .iter()
                .take_while(|e| e.1 < t0 as f64 + 50.0)
                .count();
            let later = expected[n0..]
                .iter()
                .zip(&az[n0..])
                .map(|(e, a)| ((a - e.2 + 180.0).rem_euclid(360.0) - 180.0).abs())
                .fold(0.0f64, f64::max);
            assert!(later <= 0.011, "dual after the first packet: {later}°");
        }
    }
}
