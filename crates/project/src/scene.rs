//! Small synthetic scenes for tests and benchmarks of the multi-view projection: spheres
//! ("apples") in front of a wall ("canopy"), their surface points as the SfM cloud, cameras on a
//! line facing them, and instance masks rendered by ray casting the spheres (nearest hit wins, so
//! occlusion between spheres is exact). The full orchard simulator lives in `sim`; this module
//! only needs this crate's camera models.
//!
//! Frame: x along the row, y away from the cameras (depth), z up; metres.

use crate::camera::{Camera, Intrinsics};
use crate::error::Result;
use crate::mask::InstanceMask;
use pointcloud::{Frame, GtFruit, PointCloud};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre [m].
    pub center: [f64; 3],
    /// Radius [m].
    pub radius: f64,
}

/// A scene: spheres, the cloud sampled on them and on a wall, and cameras.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The spheres.
    pub spheres: Vec<Sphere>,
    /// The cloud.
    pub cloud: PointCloud,
    /// For each point, the sphere it lies on (−1: the wall).
    pub sphere_of_point: Vec<i32>,
    /// The cameras.
    pub cameras: Vec<Camera>,
}

/// Scene parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneConfig {
    /// Spheres along x.
    pub nx: usize,
    /// Spheres along z.
    pub nz: usize,
    /// Spacing of the sphere grid [m].
    pub spacing: f64,
    /// Sphere radius [m] (±10 % jitter).
    pub radius: f64,
    /// Mean spacing of the surface points [m].
    pub point_spacing: f64,
    /// Depth of the wall behind the spheres (y) [m]; `None`: no wall.
    pub wall_y: Option<f64>,
    /// Number of cameras.
    pub n_cameras: usize,
    /// Camera distance from the sphere plane [m].
    pub distance: f64,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Horizontal field of view [degrees].
    pub fov_deg: f64,
    /// RNG seed.
    pub seed: u64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            nx: 5,
            nz: 3,
            spacing: 0.15,
            radius: 0.04,
            point_spacing: 0.006,
            wall_y: Some(0.2),
            n_cameras: 5,
            distance: 1.2,
            width: 320,
            height: 240,
            fov_deg: 60.0,
            seed: 7,
        }
    }
}

/// Points on a sphere by a Fibonacci lattice.
fn sphere_points(s: &Sphere, spacing: f64) -> Vec<[f64; 3]> {
    let n =
        ((4.0 * std::f64::consts::PI * s.radius * s.radius) / (spacing * spacing)).ceil() as usize;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [
                s.center[0] + s.radius * r * a.cos(),
                s.center[1] + s.radius * r * a.sin(),
                s.center[2] + s.radius * z,
            ]
        })
        .collect()
}

/// Builds a scene.
pub fn build(cfg: &SceneConfig) -> Result<Scene> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut spheres = Vec::new();
    for iz in 0..cfg.nz {
        for ix in 0..cfg.nx {
            let j = |rng: &mut ChaCha8Rng| rng.random_range(-0.2..0.2) * cfg.spacing;
            spheres.push(Sphere {
                center: [
                    (ix as f64 - (cfg.nx as f64 - 1.0) / 2.0) * cfg.spacing + j(&mut rng),
                    rng.random_range(-0.03..0.03),
                    1.0 + iz as f64 * cfg.spacing + j(&mut rng),
                ],
                radius: cfg.radius * rng.random_range(0.9..1.1),
            });
        }
    }
    let mut pos = Vec::new();
    let mut owner = Vec::new();
    for (k, s) in spheres.iter().enumerate() {
        for p in sphere_points(s, cfg.point_spacing) {
            pos.push(p);
            owner.push(k as i32);
        }
    }
    if let Some(wy) = cfg.wall_y {
        let half_x = cfg.nx as f64 * cfg.spacing / 2.0 + 0.1;
        let (z0, z1) = (0.85, 1.15 + cfg.nz as f64 * cfg.spacing);
        let step = cfg.point_spacing * 2.0;
        let mut x = -half_x;
        while x <= half_x {
            let mut z = z0;
            while z <= z1 {
                pos.push([
                    x + rng.random_range(-0.3..0.3) * step,
                    wy + rng.random_range(-0.005..0.005),
                    z,
                ]);
                owner.push(-1);
                z += step;
            }
            x += step;
        }
    }
    let cloud = PointCloud::from_positions(Frame::Local, &pos);
    let f = cfg.width as f64 / 2.0 / (cfg.fov_deg.to_radians() / 2.0).tan();
    let intr = Intrinsics::pinhole(f, f, cfg.width as f64 / 2.0, cfg.height as f64 / 2.0);
    let zc = 1.0 + (cfg.nz as f64 - 1.0) * cfg.spacing / 2.0;
    let span = (cfg.nx as f64 - 1.0) * cfg.spacing;
    let cameras = (0..cfg.n_cameras)
        .map(|i| {
            let x = if cfg.n_cameras == 1 {
                0.0
            } else {
                (i as f64 / (cfg.n_cameras as f64 - 1.0) - 0.5) * span
            };
            Camera::look_at(
                format!("IMG_{i:04}.JPG"),
                cfg.width,
                cfg.height,
                intr.clone(),
                [x, -cfg.distance, zc + 0.05 * ((i % 3) as f64 - 1.0)],
                [x * 0.5, 0.0, zc],
                [0.0, 0.0, 1.0],
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Scene {
        spheres,
        cloud,
        sphere_of_point: owner,
        cameras,
    })
}

/// Ray–sphere: the distance along a unit ray to the first hit, if any.
fn hit(o: [f64; 3], d: [f64; 3], s: &Sphere) -> Option<f64> {
    let oc = [o[0] - s.center[0], o[1] - s.center[1], o[2] - s.center[2]];
    let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let c = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - s.radius * s.radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

impl Scene {
    /// Renders the instance mask of camera `cam`: pixel centres ray cast against the spheres,
    /// label = sphere index + 1 of the nearest hit; only spheres for which `keep(index)` holds
    /// are labelled (the others still occlude). Scores 1.0.
    pub fn render_mask(&self, cam: &Camera, keep: &dyn Fn(usize) -> bool) -> InstanceMask {
        let mut m = InstanceMask::new(cam.width, cam.height);
        let mut depth = vec![f64::INFINITY; m.labels.len()];
        for (k, s) in self.spheres.iter().enumerate() {
            // Pixel box of the sphere (project the centre ± a radius-sized margin).
            let Some(c) = cam.project(s.center) else {
                continue;
            };
            let pc = cam.to_camera(s.center);
            let fx = cam.intrinsics.params[0];
            let rpx = (fx * s.radius / (pc[2] - s.radius).max(1e-3)).ceil() + 2.0;
            let (c0, c1) = (
                (c[0] - rpx).max(0.0) as u32,
                ((c[0] + rpx).max(0.0) as u32).min(cam.width),
            );
            let (r0, r1) = (
                (c[1] - rpx).max(0.0) as u32,
                ((c[1] + rpx).max(0.0) as u32).min(cam.height),
            );
            for row in r0..r1 {
                for col in c0..c1 {
                    let Some((o, d)) = cam.ray([col as f64 + 0.5, row as f64 + 0.5]) else {
                        continue;
                    };
                    if let Some(t) = hit(o, d, s) {
                        let i = (row * cam.width + col) as usize;
                        if t < depth[i] {
                            depth[i] = t;
                            m.labels[i] = if keep(k) { k as u16 + 1 } else { 0 };
                        }
                    }
                }
            }
        }
        m
    }

    /// Ground truth: the boxes of the spheres (centre and axis-aligned cube around it).
    pub fn ground_truth(&self) -> Vec<GtFruit> {
        self.spheres
            .iter()
            .enumerate()
            .map(|(k, s)| GtFruit {
                name: format!("apple_{k:03}"),
                center: s.center,
                bbox_min: s.center.map(|c| c - s.radius * 1.001),
                bbox_max: s.center.map(|c| c + s.radius * 1.001),
            })
            .collect()
    }
}

/// Errors of a 2D segmenter injected into rendered masks (what P7's Mask R-CNN gets wrong: missed
/// fruit, false positives on leaves and background, scores spread below 1). Deterministic per
/// `seed` and photo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmenterErrors {
    /// Probability that a visible sphere is not segmented in a photo.
    pub miss_rate: f64,
    /// Mean number of false-positive blobs per photo (each photo gets `⌊m⌋` or `⌈m⌉`).
    pub fp_per_photo: f64,
    /// Radius range of a false-positive blob [pixels].
    pub fp_radius_px: (f64, f64),
    /// Score range of the false positives.
    pub fp_score: (f64, f64),
    /// Score range of the true instances.
    pub tp_score: (f64, f64),
    /// RNG seed.
    pub seed: u64,
}

impl Default for SegmenterErrors {
    fn default() -> Self {
        SegmenterErrors {
            miss_rate: 0.1,
            fp_per_photo: 3.0,
            fp_radius_px: (6.0, 14.0),
            fp_score: (0.5, 0.99),
            tp_score: (0.85, 1.0),
            seed: 11,
        }
    }
}

/// Instance ids of the masks of [`Scene::render_masks_with_errors`]: sphere `k` is `k + 1`;
/// false positives take the ids from `first_fp_id(scene)` on.
pub fn first_fp_id(scene: &Scene) -> u16 {
    scene.spheres.len() as u16 + 1
}

impl Scene {
    /// The masks of every camera with segmenter errors: spheres missed with `miss_rate`, true
    /// instances scored in `tp_score`, and false-positive discs painted over background pixels
    /// (ids from [`first_fp_id`], scores in `fp_score`).
    pub fn render_masks_with_errors(&self, e: &SegmenterErrors) -> Vec<InstanceMask> {
        self.cameras
            .iter()
            .enumerate()
            .map(|(i, cam)| {
                let mut rng = ChaCha8Rng::seed_from_u64(e.seed ^ (0x5EED_0000 + i as u64));
                let miss: Vec<bool> = (0..self.spheres.len())
                    .map(|_| rng.random_bool(e.miss_rate.clamp(0.0, 1.0)))
                    .collect();
                let mut m = self.render_mask(cam, &|k| !miss[k]);
                for (k, &missed) in miss.iter().enumerate() {
                    if !missed {
                        m.scores
                            .insert(k as u16 + 1, rng.random_range(e.tp_score.0..=e.tp_score.1));
                    }
                }
                let base = e.fp_per_photo.max(0.0).floor();
                let n_fp = base as usize + usize::from(rng.random_bool(e.fp_per_photo - base));
                let (w, h) = (cam.width as f64, cam.height as f64);
                for j in 0..n_fp {
                    let id = first_fp_id(self) + j as u16;
                    let (cx, cy) = (rng.random_range(0.0..w), rng.random_range(0.0..h));
                    let r = rng.random_range(e.fp_radius_px.0..=e.fp_radius_px.1);
                    let mut painted = false;
                    let (r0, r1) = (
                        (cy - r).max(0.0) as u32,
                        ((cy + r).ceil() as u32).min(cam.height),
                    );
                    let (c0, c1) = (
                        (cx - r).max(0.0) as u32,
                        ((cx + r).ceil() as u32).min(cam.width),
                    );
                    for row in r0..r1 {
                        for col in c0..c1 {
                            let (dx, dy) = (col as f64 + 0.5 - cx, row as f64 + 0.5 - cy);
                            let px = (row * cam.width + col) as usize;
                            if dx * dx + dy * dy <= r * r && m.labels[px] == 0 {
                                m.labels[px] = id;
                                painted = true;
                            }
                        }
                    }
                    if painted {
                        m.scores
                            .insert(id, rng.random_range(e.fp_score.0..=e.fp_score.1));
                    }
                }
                m
            })
            .collect()
    }
}
