//! A curved pass: the platform drives along a circular arc beside a hedge that curves with it
//! (a vertical cylinder wall) over flat ground. The sensor's heading follows the tangent, so one
//! constant attitude for the pass (the reference procedure) puts the hedge centimetres off,
//! while the per-segment heading (`Orientation::Segment`) puts the points back on the true
//! surfaces within the injected GNSS + range noise.

use georef::mount::{Attitude, LEVER_ARM_H1_M, apply};
use georef::time::DAY_S;
use georef::{GeorefConfig, GnssConfig, Orientation, georeference, load_track};
use pointcloud::{Frame, PointCloud, TimeReference};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::{Path, PathBuf};

/// 2018-08-01T08:03:10Z.
const T0: f64 = 1_533_110_590.0;
const SPEED_M_S: f64 = 0.125;
/// Centre of the arc (E, N) [m].
const CENTRE: [f64; 2] = [288_300.0, 4_615_900.0];
/// Radius of the antenna's path [m].
const PATH_R_M: f64 = 12.0;
/// Radius of the hedge face, on the left of travel (towards the centre) [m].
const HEDGE_R_M: f64 = 10.0;
const HEIGHT_M: f64 = 285.0;
const DURATION_S: f64 = 24.0;
const ELEV_DEG: [f64; 16] = [
    -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0,
];

/// Angle of the antenna around the centre at time t (counter-clockwise, from east) [rad].
fn psi(t: f64) -> f64 {
    0.3 + SPEED_M_S / PATH_R_M * (t - T0)
}

fn antenna(t: f64) -> [f64; 3] {
    let (s, c) = psi(t).sin_cos();
    [CENTRE[0] + PATH_R_M * c, CENTRE[1] + PATH_R_M * s, HEIGHT_M]
}

/// Bearing of travel (clockwise from north) at time t [deg]: the tangent (−sin ψ, cos ψ).
fn bearing_deg(t: f64) -> f64 {
    let (s, c) = psi(t).sin_cos();
    (-s).atan2(c).to_degrees().rem_euclid(360.0)
}

struct Sim {
    cloud: PointCloud,
    truth: Vec<[f64; 3]>,
    track: PathBuf,
}

/// A VLP-16 on its side (10 Hz, 2° steps) and a 20 Hz GRAP TXT track, ±12 s (1.5 m) around
/// the capture, so every per-segment heading has its full 2 m of track centred on it (at the
/// track's ends the window is one-sided and the chord leans off the tangent on a curve).
fn simulate(dir: &Path, gnss_noise_m: f64, range_noise_m: f64, seed: u64) -> Sim {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tau = LEVER_ARM_H1_M;
    let ground_h = HEIGHT_M - tau[1] - 1.8;
    let rn = Normal::new(0.0, range_noise_m.max(1e-12)).unwrap();
    let (mut xyz, mut time, mut scan, mut truth) = (vec![], vec![], vec![], vec![]);
    for f in 0..(DURATION_S * 10.0) as u32 {
        for step in 0..180 {
            let az = (step as f64 * 2.0).to_radians();
            for (j, e) in ELEV_DEG.iter().enumerate() {
                let t = T0 + f as f64 * 0.1 + step as f64 * (0.1 / 180.0) + j as f64 * 2.304e-6;
                let r = Attitude::from_bearing(bearing_deg(t), 0.0).rotation();
                let om = e.to_radians();
                let d = [om.cos() * az.sin(), om.cos() * az.cos(), om.sin()];
                let s = apply(&r, [0.0; 3], tau, antenna(t));
                let wd = apply(&r, d, [0.0; 3], [0.0; 3]);
                // Nearest hit: the hedge cylinder |p − centre| = HEDGE_R (from outside), the
                // ground.
                let mut lam = f64::INFINITY;
                let (ox, oy) = (s[0] - CENTRE[0], s[1] - CENTRE[1]);
                let a = wd[0] * wd[0] + wd[1] * wd[1];
                let b = 2.0 * (ox * wd[0] + oy * wd[1]);
                let c = ox * ox + oy * oy - HEDGE_R_M * HEDGE_R_M;
                let disc = b * b - 4.0 * a * c;
                if a > 1e-12 && disc >= 0.0 {
                    let l = (-b - disc.sqrt()) / (2.0 * a);
                    if l > 0.0 {
                        lam = l;
                    }
                }
                if wd[2] < -1e-9 {
                    lam = lam.min((ground_h - s[2]) / wd[2]);
                }
                if lam.is_nan() || lam >= 8.0 {
                    continue;
                }
                let w = [s[0] + lam * wd[0], s[1] + lam * wd[1], s[2] + lam * wd[2]];
                let m = lam
                    + if range_noise_m > 0.0 {
                        rn.sample(&mut rng)
                    } else {
                        0.0
                    };
                xyz.push([(m * d[0]) as f32, (m * d[1]) as f32, (m * d[2]) as f32]);
                time.push(t);
                scan.push(f);
                truth.push(w);
            }
        }
    }
    let mut cloud = PointCloud::from_xyz(Frame::Sensor, xyz);
    cloud.time = Some(time);
    cloud.time_reference = TimeReference::UnixUtc;
    cloud.scan_id = Some(scan);
    cloud.set_extra("truth_index", (0..truth.len()).map(|i| i as f64).collect());
    let gn = Normal::new(0.0, gnss_noise_m.max(1e-12)).unwrap();
    let mut noise = || {
        if gnss_noise_m > 0.0 {
            gn.sample(&mut rng)
        } else {
            0.0
        }
    };
    let day0 = (T0 / DAY_S).floor() * DAY_S;
    let mut txt = String::new();
    for k in 0..((DURATION_S + 24.0) * 20.0) as i64 {
        let t = T0 - 12.0 + k as f64 * 0.05;
        let a = antenna(t);
        let sod = t - day0;
        let hhmmss = (sod / 3600.0).floor() * 10_000.0
            + ((sod % 3600.0) / 60.0).floor() * 100.0
            + sod % 60.0;
        txt.push_str(&format!(
            "{hhmmss:.2} 0 {:.6} {:.6} {:.6} 0\n",
            a[0] + noise(),
            a[1] + noise(),
            a[2] + noise()
        ));
    }
    let track = dir.join("curved.txt");
    std::fs::write(&track, txt).unwrap();
    Sim {
        cloud,
        truth,
        track,
    }
}

fn cfg(orientation: Orientation) -> GeorefConfig {
    GeorefConfig {
        gnss: GnssConfig {
            utm_zone: Some("31N".into()),
            ..Default::default()
        },
        lever_arm_m: LEVER_ARM_H1_M,
        orientation,
        ..Default::default()
    }
}

/// Per output point: the 3-D error against the truth, and the distance to the true surface it
/// was cast on (hedge cylinder or ground).
struct Errors {
    median_m: f64,
    p95_m: f64,
    surface_p95_m: f64,
}

fn errors(out: &PointCloud, sim: &Sim) -> Errors {
    let idx = out.extra("truth_index").unwrap();
    let ground_h = HEIGHT_M - LEVER_ARM_H1_M[1] - 1.8;
    let (mut d, mut s) = (Vec::new(), Vec::new());
    for (i, &k) in idx.iter().enumerate() {
        let p = out.position(i);
        let w = sim.truth[k as usize];
        d.push(((p[0] - w[0]).powi(2) + (p[1] - w[1]).powi(2) + (p[2] - w[2]).powi(2)).sqrt());
        let on_ground = (w[2] - ground_h).abs() < 1e-6;
        s.push(if on_ground {
            (p[2] - ground_h).abs()
        } else {
            ((p[0] - CENTRE[0]).hypot(p[1] - CENTRE[1]) - HEDGE_R_M).abs()
        });
    }
    let q = |v: &mut Vec<f64>, f: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * f) as usize]
    };
    Errors {
        median_m: q(&mut d, 0.5),
        p95_m: q(&mut d, 0.95),
        surface_p95_m: q(&mut s, 0.95),
    }
}

fn run(sim: &Sim, c: &GeorefConfig) -> (PointCloud, georef::GeorefSummary) {
    let (track, rep) = load_track(&sim.track, &c.gnss, T0).unwrap();
    georeference(&sim.cloud, track, rep, c).unwrap()
}

#[test]
fn per_segment_heading_follows_a_curved_pass_noise_free() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), 0.0, 0.0, 1);
    assert!(sim.cloud.len() > 300_000, "{}", sim.cloud.len());
    let (seg, s) = run(&sim, &cfg(Orientation::Segment));
    let (con, _) = run(&sim, &cfg(Orientation::Constant));
    let (es, ec) = (errors(&seg, &sim), errors(&con, &sim));
    eprintln!(
        "segment: median {:.2} mm p95 {:.2} mm; constant: median {:.1} mm p95 {:.1} mm",
        es.median_m * 1e3,
        es.p95_m * 1e3,
        ec.median_m * 1e3,
        ec.p95_m * 1e3
    );
    // The heading turns by 24 s × 0.125 m/s / 12 m = 14.3° over the pass.
    let [lo, hi] = s.attitude.segment_bearing_range_deg.unwrap();
    // Counter-clockwise: the bearing falls from 342.8° to 328.5°.
    let (b0, b1) = (bearing_deg(T0 + DURATION_S), bearing_deg(T0));
    assert!(
        (lo - b0).abs() < 0.5 && (hi - b1).abs() < 0.5,
        "{lo} {hi} {b0} {b1}"
    );
    // Per segment: on the surfaces to the millimetre (the 15-sample smoothing of a 12 m circle
    // and the 2 m heading chord are both below 0.1 mm here; f32 offsets and the per-interval
    // rotation step are the rest).
    assert!(
        es.median_m < 1e-3 && es.p95_m < 2e-3,
        "segment median {} p95 {}",
        es.median_m,
        es.p95_m
    );
    // One constant attitude is up to ±7° off at the ends: centimetres on the hedge.
    assert!(ec.p95_m > 0.05, "constant p95 {}", ec.p95_m);
    assert!(ec.p95_m > 20.0 * es.p95_m);
}

#[test]
fn per_segment_heading_lands_within_the_injected_noise_on_a_curve() {
    let dir = tempfile::tempdir().unwrap();
    // RTK-like 10 mm per axis per sample, 3 mm range noise.
    let sim = simulate(dir.path(), 0.010, 0.003, 7);
    let (seg, s) = run(&sim, &cfg(Orientation::Segment));
    let (con, _) = run(&sim, &cfg(Orientation::Constant));
    let (es, ec) = (errors(&seg, &sim), errors(&con, &sim));
    eprintln!(
        "noisy: segment median {:.1} mm p95 {:.1} mm surface p95 {:.1} mm; constant surface p95 {:.1} mm; warnings {:?}",
        es.median_m * 1e3,
        es.p95_m * 1e3,
        es.surface_p95_m * 1e3,
        ec.surface_p95_m * 1e3,
        s.warnings
    );
    // Expected: GNSS noise averaged over 15 samples ≈ 10/√15 = 2.6 mm per axis, a heading
    // wobble of a few mrad on the 2 m chord (≈ 2-5 mm at 2-4 m range), 3 mm range: ~5-8 mm.
    assert!(es.median_m < 0.012, "segment median {}", es.median_m);
    assert!(
        es.surface_p95_m < 0.02,
        "segment surface p95 {}",
        es.surface_p95_m
    );
    assert!(
        ec.surface_p95_m > 2.0 * es.surface_p95_m,
        "constant {} segment {}",
        ec.surface_p95_m,
        es.surface_p95_m
    );
}
