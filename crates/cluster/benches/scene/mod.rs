//! Synthetic orchard rows for the cluster benchmarks and tests (the real simulator lives in
//! `crates/sim`; this is a self-contained stand-in with the properties the pipeline sees).
//!
//! Row along x, trees every 1.1 m, canopy 1.2 m (x) × 1.0 m (y, cross-row) × 0.6-3.0 m (z),
//! scanned from both sides (or the −y side only). Apples: spheres of radius N(38, 4) mm near the scanner-facing canopy
//! surface, sampled on the visible cap (normal·view > 0.2) at one point per `spacing²`
//! (2.5 mm → 0.16 pt/mm², ~1100 points per apple), radial noise 1 mm, R ~ N(66, 5) % (or, with
//! `incidence_reflectance`, the physical model R = ρ·cos α + N(0, 3) of METHODS §6).
//! Leaves: discs of radius 2.5 cm with random orientation at 3 mm spacing, R ~ N(38, 6) %;
//! trunks (R ~ N(42, 6) %) and ground (R ~ N(30, 6) %). Total points ≈ `target_points`.
#![allow(dead_code)]

use pointcloud::{Frame, GtFruit, PointCloud};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Scene parameters.
#[derive(Debug, Clone)]
pub struct SceneConfig {
    /// Trees in the row.
    pub trees: usize,
    /// Apples per tree.
    pub apples_per_tree: usize,
    /// Point spacing on apples [m].
    pub apple_spacing: f64,
    /// Approximate total number of points.
    pub target_points: usize,
    /// RNG seed.
    pub seed: u64,
    /// Scanned from both sides (E+W passes merged, as P4/P5's H1,(E+W)); else from −y only.
    pub both_sides: bool,
    /// Apple reflectance from the physical model of METHODS §6 (R = ρ·cos α + N(0, 3),
    /// ρ ~ N(66.7, 3) per fruit, α the incidence angle from the scanner side): only the part of
    /// an apple facing the scanner passes R ≥ 60, as in real scans (~2 % of all points kept).
    /// Otherwise R ~ N(66, 5) % on the whole apple.
    pub incidence_reflectance: bool,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            trees: 11,
            apples_per_tree: 130,
            apple_spacing: 0.0025,
            target_points: 5_000_000,
            seed: 1,
            both_sides: true,
            incidence_reflectance: false,
        }
    }
}

/// A generated row: the cloud (with reflectance and a `label` column: fruit id ≥ 1, −1 leaf,
/// −2 wood, −3 ground) and the ground-truth boxes.
pub struct Scene {
    /// The cloud.
    pub cloud: PointCloud,
    /// One box per apple.
    pub gt: Vec<GtFruit>,
    /// True radii [m].
    pub radii: Vec<f64>,
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-12);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn unit(rng: &mut ChaCha8Rng) -> [f64; 3] {
    loop {
        let v = [
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
        ];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n > 1e-3 && n <= 1.0 {
            return [v[0] / n, v[1] / n, v[2] / n];
        }
    }
}

/// Generates a row.
pub fn generate(cfg: &SceneConfig) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut xyz: Vec<[f32; 3]> = Vec::with_capacity(cfg.target_points + 1000);
    let mut refl: Vec<f32> = Vec::with_capacity(cfg.target_points + 1000);
    let mut label: Vec<i32> = Vec::with_capacity(cfg.target_points + 1000);
    let mut gt = Vec::new();
    let mut radii = Vec::new();
    let r_of =
        |rng: &mut ChaCha8Rng, m: f64, s: f64| (m + s * normal(rng)).clamp(0.0, 100.0) as f32;
    let view = [0.0, -1.0, 0.0]; // towards the scanner
    // Apples.
    let mut centres: Vec<[f64; 3]> = Vec::new();
    for t in 0..cfg.trees {
        let tx = t as f64 * 1.1;
        let mut placed = 0;
        let mut tries = 0;
        while placed < cfg.apples_per_tree && tries < cfg.apples_per_tree * 50 {
            tries += 1;
            let r = (0.038 + 0.004 * normal(&mut rng)).clamp(0.028, 0.05);
            let c = [
                tx + (rng.random::<f64>() - 0.5) * 1.1,
                if cfg.both_sides {
                    -0.45 + rng.random::<f64>() * 0.9
                } else {
                    -0.45 + rng.random::<f64>() * 0.4
                },
                0.7 + rng.random::<f64>() * 2.1,
            ];
            // No interpenetration (touching allowed: doubles form one DBSCAN cluster).
            if centres.iter().rev().take(400).any(|o| {
                let d =
                    ((o[0] - c[0]).powi(2) + (o[1] - c[1]).powi(2) + (o[2] - c[2]).powi(2)).sqrt();
                d < 2.0 * r + 0.002
            }) {
                continue;
            }
            centres.push(c);
            placed += 1;
            let id = gt.len() as i32 + 1;
            let sides = if cfg.both_sides { 2.0 } else { 1.0 };
            let area = sides * 2.0 * std::f64::consts::PI * r * r * 0.8;
            let n = (area / (cfg.apple_spacing * cfg.apple_spacing)) as usize;
            let rho = if cfg.incidence_reflectance {
                66.7 + 3.0 * normal(&mut rng)
            } else {
                0.0
            };
            for _ in 0..n {
                let mut u = unit(&mut rng);
                let dot = u[0] * view[0] + u[1] * view[1] + u[2] * view[2];
                if cfg.both_sides {
                    if dot.abs() < 0.05 {
                        continue;
                    }
                } else if dot < 0.2 {
                    u = [u[0], -u[1], u[2]];
                    if u[0] * view[0] + u[1] * view[1] + u[2] * view[2] < 0.2 {
                        continue;
                    }
                }
                let rr = r + 0.001 * normal(&mut rng);
                xyz.push([
                    (c[0] + rr * u[0]) as f32,
                    (c[1] + rr * u[1]) as f32,
                    (c[2] + rr * u[2]) as f32,
                ]);
                if cfg.incidence_reflectance {
                    let cos = (u[0] * view[0] + u[1] * view[1] + u[2] * view[2]).abs();
                    refl.push(r_of(&mut rng, rho * cos, 3.0));
                } else {
                    refl.push(r_of(&mut rng, 66.0, 5.0));
                }
                label.push(id);
            }
            let m = r + 0.005;
            gt.push(GtFruit {
                name: format!("apple_{id:05}"),
                center: c,
                bbox_min: [c[0] - m, c[1] - m, c[2] - m],
                bbox_max: [c[0] + m, c[1] + m, c[2] + m],
            });
            radii.push(r);
        }
    }
    let rest = cfg.target_points.saturating_sub(xyz.len());
    let n_ground = rest / 5;
    let n_wood = rest / 10;
    let n_leaf = rest - n_ground - n_wood;
    let len_x = cfg.trees as f64 * 1.1;
    // Leaves: discs near the canopy surface.
    let mut left = n_leaf;
    while left > 0 {
        let t = rng.random_range(0..cfg.trees.max(1));
        let c = [
            t as f64 * 1.1 + (rng.random::<f64>() - 0.5) * 1.2,
            if cfg.both_sides {
                (rng.random::<f64>() - 0.5) * 1.0
            } else {
                -0.5 + rng.random::<f64>().powi(2) * 1.0
            },
            0.6 + rng.random::<f64>() * 2.4,
        ];
        let nrm = unit(&mut rng);
        let a = if nrm[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let e1 = {
            let v = [
                nrm[1] * a[2] - nrm[2] * a[1],
                nrm[2] * a[0] - nrm[0] * a[2],
                nrm[0] * a[1] - nrm[1] * a[0],
            ];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let e2 = [
            nrm[1] * e1[2] - nrm[2] * e1[1],
            nrm[2] * e1[0] - nrm[0] * e1[2],
            nrm[0] * e1[1] - nrm[1] * e1[0],
        ];
        let n = 218.min(left);
        let bright = rng.random::<f64>() < 0.03;
        for _ in 0..n {
            let (rad, ang) = (
                0.025 * rng.random::<f64>().sqrt(),
                rng.random::<f64>() * std::f64::consts::TAU,
            );
            let (s, co) = ang.sin_cos();
            xyz.push([
                (c[0] + rad * (co * e1[0] + s * e2[0])) as f32,
                (c[1] + rad * (co * e1[1] + s * e2[1])) as f32,
                (c[2] + rad * (co * e1[2] + s * e2[2])) as f32,
            ]);
            refl.push(if bright {
                r_of(&mut rng, 58.0, 6.0)
            } else {
                r_of(&mut rng, 38.0, 6.0)
            });
            label.push(-1);
        }
        left -= n;
    }
    for _ in 0..n_wood {
        let t = rng.random_range(0..cfg.trees.max(1));
        let ang = rng.random::<f64>() * std::f64::consts::TAU;
        let (s, co) = ang.sin_cos();
        xyz.push([
            (t as f64 * 1.1 + 0.05 * co) as f32,
            (0.05 * s) as f32,
            (rng.random::<f64>() * 1.6) as f32,
        ]);
        refl.push(r_of(&mut rng, 42.0, 6.0));
        label.push(-2);
    }
    for _ in 0..n_ground {
        xyz.push([
            (rng.random::<f64>() * (len_x + 1.0) - 0.5) as f32,
            (rng.random::<f64>() * 3.0 - 1.5) as f32,
            (0.01 * normal(&mut rng)) as f32,
        ]);
        refl.push(r_of(&mut rng, 30.0, 6.0));
        label.push(-3);
    }
    let mut cloud = PointCloud::from_xyz(Frame::Local, xyz);
    cloud.reflectance = Some(refl);
    cloud.label = Some(label);
    Scene { cloud, gt, radii }
}

/// A real K-means splitting case: two touching apples (r 4 cm, centres 7.5 cm apart), 250 points
/// each on the caps facing the scanner, 3 mm noise, in UTM-like coordinates (deterministic).
pub fn apple_pair() -> Vec<[f64; 3]> {
    let mut state = 12345u64;
    let mut u = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / (1u64 << 53) as f64
    };
    let mut pair: Vec<[f64; 3]> = Vec::with_capacity(500);
    for a in 0..2 {
        let c = [300_500.0 + 0.075 * a as f64, 4_611_000.0, 251.5];
        for _ in 0..250 {
            let cz = 1.0 - u() * 0.6;
            let sn = (1.0 - cz * cz).sqrt();
            let ph = u() * std::f64::consts::TAU;
            let d = [sn * ph.cos(), -cz, sn * ph.sin()];
            pair.push([0, 1, 2].map(|k| c[k] + 0.04 * d[k] + 0.003 * (u() - 0.5)));
        }
    }
    pair
}
