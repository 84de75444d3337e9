//! Synthetic passes along a hedgerow with a known trajectory and known surfaces: the
//! georeferenced points must land on the true surfaces within the injected noise, per pass and
//! with East + West merged; streaming, chunking, gaps and non-overlap behave as documented.

#![allow(clippy::needless_range_loop)] // index loops over parallel columns read best here

use georef::mount::{Attitude, LEVER_ARM_H1_M, apply};
use georef::time::DAY_S;
use georef::{GeorefConfig, GnssConfig, Interpolation, georeference, load_track, merge_passes};
use pointcloud::{Frame, PointCloud, TimeReference};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::{Path, PathBuf};

/// 2018-08-01T08:03:10Z.
const T0: f64 = 1_533_110_590.0;
const ROW_N: f64 = 4_615_900.0;
const SPEED: f64 = 0.125;
const ELEV_DEG: [f64; 16] = [
    -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0,
];

struct Pass {
    start: [f64; 3],
    bearing_deg: f64,
    duration_s: f64,
    face_n: f64,
    gnss_noise_m: f64,
    range_noise_m: f64,
}

struct Sim {
    cloud: PointCloud,
    truth: Vec<[f64; 3]>,
    track_path: PathBuf,
}

fn antenna(p: &Pass, t: f64) -> [f64; 3] {
    let (s, c) = p.bearing_deg.to_radians().sin_cos();
    let d = SPEED * (t - T0);
    [p.start[0] + s * d, p.start[1] + c * d, p.start[2]]
}

/// Simulates a VLP-16 (10 Hz, 2° azimuth steps) on its side and a 20 Hz RTK track written as a
/// GRAP TXT file. Surfaces: the vertical face N = face_n and the ground 1.8 m below the sensor.
fn simulate(dir: &Path, name: &str, p: &Pass, seed: u64) -> Sim {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tau = LEVER_ARM_H1_M;
    let att = Attitude::from_bearing(p.bearing_deg, 0.0);
    let r = att.rotation();
    let ground_h = p.start[2] - tau[1] - 1.8;
    let range_noise = Normal::new(0.0, p.range_noise_m.max(1e-12)).unwrap();
    let (mut xyz, mut time, mut laser, mut scan, mut truth) =
        (vec![], vec![], vec![], vec![], vec![]);
    let frames = (p.duration_s * 10.0) as u32;
    for f in 0..frames {
        for step in 0..180 {
            let az = (step as f64 * 2.0).to_radians();
            for (j, e) in ELEV_DEG.iter().enumerate() {
                let t = T0 + f as f64 * 0.1 + step as f64 * (0.1 / 180.0) + j as f64 * 2.304e-6;
                let om = e.to_radians();
                let d = [om.cos() * az.sin(), om.cos() * az.cos(), om.sin()];
                let a = antenna(p, t);
                // Sensor origin in the world: R·(0 − τ) + a.
                let s = apply(&r, [0.0; 3], tau, a);
                let wd = apply(&r, d, [0.0; 3], [0.0; 3]);
                let mut lam = f64::INFINITY;
                if wd[1].abs() > 1e-9 {
                    let l = (p.face_n - s[1]) / wd[1];
                    if l > 0.0 {
                        lam = lam.min(l);
                    }
                }
                if wd[2] < -1e-9 {
                    lam = lam.min((ground_h - s[2]) / wd[2]);
                }
                if lam.is_nan() || lam >= 10.0 {
                    continue;
                }
                let w = [s[0] + lam * wd[0], s[1] + lam * wd[1], s[2] + lam * wd[2]];
                let m = lam + range_noise.sample(&mut rng) * (p.range_noise_m > 0.0) as u8 as f64;
                xyz.push([(m * d[0]) as f32, (m * d[1]) as f32, (m * d[2]) as f32]);
                time.push(t);
                laser.push(j as u8);
                scan.push(f);
                truth.push(w);
            }
        }
    }
    let mut cloud = PointCloud::from_xyz(Frame::Sensor, xyz);
    cloud.time = Some(time);
    cloud.time_reference = TimeReference::UnixUtc;
    cloud.laser_id = Some(laser);
    cloud.scan_id = Some(scan);
    cloud.set_extra("truth_index", (0..truth.len()).map(|i| i as f64).collect());
    // The 20 Hz track, ±5 s around the capture, GRAP TXT (time of day only).
    let gnoise = Normal::new(0.0, p.gnss_noise_m.max(1e-12)).unwrap();
    let on = (p.gnss_noise_m > 0.0) as u8 as f64;
    let mut txt = String::new();
    let day0 = (T0 / DAY_S).floor() * DAY_S;
    for k in 0..((p.duration_s + 10.0) * 20.0) as i64 {
        let t = T0 - 5.0 + k as f64 * 0.05;
        let a = antenna(p, t);
        let sod = t - day0;
        let (h, m, s) = (
            (sod / 3600.0).floor(),
            ((sod % 3600.0) / 60.0).floor(),
            sod % 60.0,
        );
        txt.push_str(&format!(
            "{:.2}\t0\t{:.6}\t{:.6}\t{:.6}\t0\n",
            h * 10_000.0 + m * 100.0 + s,
            a[0] + on * gnoise.sample(&mut rng),
            a[1] + on * gnoise.sample(&mut rng),
            a[2] + on * gnoise.sample(&mut rng),
        ));
    }
    let track_path = dir.join(format!("{name}.txt"));
    std::fs::write(&track_path, txt).unwrap();
    Sim {
        cloud,
        truth,
        track_path,
    }
}

fn cfg() -> GeorefConfig {
    GeorefConfig {
        gnss: GnssConfig {
            utm_zone: Some("31N".into()),
            ..Default::default()
        },
        lever_arm_m: LEVER_ARM_H1_M,
        ..Default::default()
    }
}

fn run(sim: &Sim, c: &GeorefConfig) -> (PointCloud, georef::GeorefSummary) {
    let t0 = sim.cloud.time.as_ref().unwrap()[0];
    let (track, rep) = load_track(&sim.track_path, &c.gnss, t0).unwrap();
    georeference(&sim.cloud, track, rep, c).unwrap()
}

/// (median, max) 3-D error against the truth and the face-distance p95.
fn errors(out: &PointCloud, sim: &Sim, face_n: f64) -> (f64, f64, f64) {
    let idx = out.extra("truth_index").unwrap();
    let mut d: Vec<f64> = Vec::with_capacity(out.len());
    let mut f: Vec<f64> = Vec::with_capacity(out.len());
    for i in 0..out.len() {
        let p = out.position(i);
        let w = sim.truth[idx[i] as usize];
        d.push(((p[0] - w[0]).powi(2) + (p[1] - w[1]).powi(2) + (p[2] - w[2]).powi(2)).sqrt());
        f.push((p[1] - face_n).abs());
    }
    d.sort_by(f64::total_cmp);
    f.sort_by(f64::total_cmp);
    (d[d.len() / 2], d[d.len() - 1], f[f.len() * 95 / 100])
}

fn east(noise: bool) -> Pass {
    Pass {
        start: [288_330.0, ROW_N - 2.4, 285.0],
        bearing_deg: 90.0,
        duration_s: 16.0,
        face_n: ROW_N - 0.4,
        gnss_noise_m: if noise { 0.01 } else { 0.0 },
        range_noise_m: if noise { 0.003 } else { 0.0 },
    }
}

fn west(noise: bool) -> Pass {
    Pass {
        start: [288_332.0, ROW_N + 2.4, 285.0],
        bearing_deg: 270.0,
        duration_s: 16.0,
        face_n: ROW_N + 0.4,
        gnss_noise_m: if noise { 0.01 } else { 0.0 },
        range_noise_m: if noise { 0.003 } else { 0.0 },
    }
}

#[test]
fn noise_free_pass_is_recovered_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let p = east(false);
    let sim = simulate(dir.path(), "e", &p, 1);
    let (out, s) = run(&sim, &cfg());
    let (med, max, _) = errors(&out, &sim, p.face_n);
    eprintln!(
        "noise-free: median {med:.2e} m, max {max:.2e} m, {} points",
        out.len()
    );
    assert!(max < 5e-4, "max error {max}");
    assert!((s.attitude.bearing_deg - 90.0).abs() < 1e-6);
    assert!((s.attitude.pitch_deg - 90.0).abs() < 1e-6);
    assert!((s.travel.mean_speed_m_s - SPEED).abs() < 1e-3);
    assert!(s.track.date_from_lidar);
    assert!(
        s.points.removed_floor > 0,
        "ground points are removed by the floor filter"
    );
    assert_eq!(
        s.points.input,
        s.points.removed_floor
            + s.points.removed_lateral
            + s.points.removed_platform
            + s.points.removed_range
            + s.points.dropped_gap
            + s.points.dropped_outside_track
            + s.points.output
    );
    assert_eq!(
        out.frame,
        Frame::Utm {
            zone: 31,
            north: true
        }
    );
    assert!(out.crs_wkt.as_deref().unwrap().contains("UTM zone 31N"));
}

#[test]
fn noisy_passes_land_on_the_surfaces_separately_and_merged() {
    let dir = tempfile::tempdir().unwrap();
    let sigma = (0.003f64.powi(2) + 0.01f64.powi(2)).sqrt();
    let (pe, pw) = (east(true), west(true));
    let se = simulate(dir.path(), "e", &pe, 2);
    let sw = simulate(dir.path(), "w", &pw, 3);
    let (oe, sume) = run(&se, &cfg());
    let (ow, sumw) = run(&sw, &cfg());
    for (name, out, sim, p) in [("E", &oe, &se, &pe), ("W", &ow, &sw, &pw)] {
        let (med, max, f95) = errors(out, sim, p.face_n);
        eprintln!("pass {name}: median {med:.4} m, max {max:.4} m, face p95 {f95:.4} m");
        assert!(med < sigma, "{name}: median {med}");
        assert!(f95 < 2.0 * sigma, "{name}: face p95 {f95}");
    }
    assert!((sume.attitude.bearing_deg - 90.0).abs() < 0.5);
    assert!((sumw.attitude.bearing_deg - 270.0).abs() < 0.5);
    let merged = merge_passes(&[oe.clone(), ow.clone()], Some(&[1, 2])).unwrap();
    assert_eq!(merged.len(), oe.len() + ow.len());
    let ids = merged.pass_id.as_ref().unwrap();
    let mut f: Vec<f64> = (0..merged.len())
        .map(|i| {
            let face = if ids[i] == 1 { pe.face_n } else { pw.face_n };
            (merged.position(i)[1] - face).abs()
        })
        .collect();
    f.sort_by(f64::total_cmp);
    let f95 = f[f.len() * 95 / 100];
    eprintln!(
        "merged E+W: face p95 {f95:.4} m over {} points",
        merged.len()
    );
    assert!(f95 < 2.0 * sigma);
    // The row between the faces is 0.8 m thick in the merged cloud.
    let (lo, hi) = merged.bounds().unwrap();
    assert!(lo[1] < ROW_N - 0.35 && hi[1] > ROW_N + 0.35);
    // Sensitivity: a wrong clock (1 s) or a wrong lever arm moves the points off the truth.
    let mut bad = cfg();
    bad.time_offset_s = 1.0;
    let (ob, _) = run(&se, &bad);
    let (med, _, _) = errors(&ob, &se, pe.face_n);
    assert!(med > 0.1, "a 1 s clock error must show: {med}");
    let mut bad = cfg();
    bad.lever_arm_m = georef::mount::LEVER_ARM_H2_M;
    let (ob, _) = run(&se, &bad);
    let (med, _, _) = errors(&ob, &se, pe.face_n);
    assert!(med > 0.5, "a wrong lever arm must show: {med}");
}

#[test]
fn streaming_blocks_equal_whole_and_chunk_mode_is_close() {
    let dir = tempfile::tempdir().unwrap();
    let p = east(true);
    let sim = simulate(dir.path(), "e", &p, 4);
    let (whole, sw) = run(&sim, &cfg());
    let mut c = cfg();
    c.stream_chunk_points = 7_777;
    let (streamed, ss) = run(&sim, &c);
    assert_eq!(whole, streamed);
    assert_eq!(sw.points, ss.points);
    c.interpolation = Interpolation::Chunk;
    let (chunked, sc) = run(&sim, &c);
    let mut c2 = c.clone();
    c2.stream_chunk_points = usize::MAX;
    let (chunk_whole, _) = run(&sim, &c2);
    assert_eq!(
        chunked, chunk_whole,
        "chunk mode must not depend on the block size"
    );
    assert_eq!(chunked.len(), whole.len());
    assert_eq!(sc.points.output, sw.points.output);
    let mut d: Vec<f64> = (0..whole.len())
        .map(|i| {
            let (a, b) = (whole.position(i), chunked.position(i));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .collect();
    d.sort_by(f64::total_cmp);
    let (med, max) = (d[d.len() / 2], d[d.len() - 1]);
    eprintln!("point vs chunk: median {med:.2e} m, max {max:.2e} m");
    // At 0.125 m/s the chunks are 1/80 s long: ≤ 0.8 mm of travel.
    assert!(max < 1.0e-3 && med > 0.0);
}

#[test]
fn points_in_gnss_gaps_are_dropped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let p = east(false);
    let sim = simulate(dir.path(), "e", &p, 5);
    // Remove 2 s of track in the middle of the capture.
    let text = std::fs::read_to_string(&sim.track_path).unwrap();
    let day0 = (T0 / DAY_S).floor() * DAY_S;
    let cut = |l: &&str| {
        let v: f64 = l.split('\t').next().unwrap().parse().unwrap();
        let t = day0 + georef::time::parse_hhmmss(&format!("{v}")).unwrap();
        !(t > T0 + 6.0 && t < T0 + 8.0)
    };
    let kept: Vec<&str> = text.lines().filter(cut).collect();
    std::fs::write(&sim.track_path, kept.join("\n")).unwrap();
    let mut c = cfg();
    c.smooth = 1;
    let (out, s) = run(&sim, &c);
    assert!(s.points.dropped_gap > 0);
    let t = out.time.as_ref().unwrap();
    assert!(t.iter().all(|&x| !(x > T0 + 6.0 && x < T0 + 8.0)));
    assert!(s.warnings.iter().any(|w| w.contains("gaps")));
    // With the threshold above the gap, they are interpolated.
    c.max_gap_s = 3.0;
    let (_, s2) = run(&sim, &c);
    assert_eq!(s2.points.dropped_gap, 0);
    assert_eq!(s2.points.output, s.points.output + s.points.dropped_gap);
}

#[test]
fn non_overlapping_spans_are_refused_with_both_spans() {
    let dir = tempfile::tempdir().unwrap();
    let p = east(false);
    let sim = simulate(dir.path(), "e", &p, 6);
    let mut c = cfg();
    c.time_offset_s = 3600.0;
    let t0 = sim.cloud.time.as_ref().unwrap()[0];
    let (track, rep) = load_track(&sim.track_path, &c.gnss, t0).unwrap();
    let e = georeference(&sim.cloud, track, rep, &c).unwrap_err();
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(msg.contains("no time overlap"), "{msg}");
    assert!(msg.contains("2018-08-01T08:03:10.0"), "{msg}");
    assert!(msg.contains("07:03:05.000Z"), "{msg}");
    assert!(msg.contains("e.txt"), "{msg}");
}

#[test]
fn owned_blocks_compacted_in_place_equal_borrowed_blocks() {
    // Issue 21: `process_owned` reuses the block's columns; the output must be `process`'s,
    // bit for bit, with filtered points (compaction) and without, in blocks of any size.
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), "e", &east(true), 4);
    let mut sim_cloud = sim.cloud.clone();
    // An extra column and a pass id travel with the points.
    let n = sim_cloud.len();
    sim_cloud.set_extra("k", (0..n).map(|i| i as f64).collect());
    for filtered in [false, true] {
        let mut c = cfg();
        c.filters.lateral_x_m = None;
        c.filters.platform = None;
        c.filters.floor_y_min_m = None;
        c.filters.range_m = None;
        if filtered {
            c.filters.range_m = Some([2.0, 6.0]);
            c.filters.lateral_x_m = Some([-1.5, 1.5]);
        }
        let t0 = sim_cloud.time.as_ref().unwrap()[0];
        let span = georef::time_span(&sim_cloud).unwrap();
        let make = || {
            let (track, rep) = load_track(&sim.track_path, &c.gnss, t0).unwrap();
            georef::Georeferencer::new(track, rep, span, &c).unwrap()
        };
        for block in [1_000usize, 40_000, usize::MAX] {
            let (mut a, mut b) = (make(), make());
            let mut start = 0;
            while start < n {
                let end = start.saturating_add(block).min(n);
                let idx: Vec<usize> = (start..end).collect();
                let part = sim_cloud.select(&idx);
                let want = a.process(&part).unwrap();
                let got = b.process_owned(part).unwrap();
                assert_eq!(got, want, "filtered {filtered} block {block} at {start}");
                start = end;
            }
            assert_eq!(a.summary(), b.summary());
            let s = b.summary();
            if filtered {
                assert!(s.points.output < s.points.input, "{:?}", s.points);
            }
        }
    }
}
