//! RGB rendering by ray casting the same scene as the LiDAR ([`crate::bvh::Bvh`]), for the photo
//! set ([`crate::photos`]) and the RGB-D colour camera ([`crate::rgbd`]).
//!
//! ## Cameras and rays
//! A [`View`] wraps a `project::camera::Camera` whose world frame is UTM (what the camera files
//! hold). Pixel `(col, row)` is sampled at its centre `(col + 0.5, row + 0.5)` (COLMAP's
//! convention); its camera-frame direction is `normalize(n.x, n.y, 1)` with
//! `n = cam_from_img(pixel)` (the lens distortion inverted by the camera model itself), computed
//! once per intrinsics and image size ([`pixel_directions`]). The ray in the scene's local frame
//! starts at `C_local = C_utm − utm_origin` with direction `Rᵀ · d_cam` (`R` the rotation of
//! `camera_from_world`). So a world point projected with the written camera lands on the pixel
//! whose ray hit it.
//!
//! ## Shading (8-bit sRGB levels, no tone mapping)
//! `c = albedo · (a · (0.75 + 0.25 n_z) + s · max(0, n·L) · v) + k_s · 255 · max(0, r·e)^p · v`
//! with `a` the sky ambient, `s` the sun (direction `L` from `sun_az_el_deg`), `v` the sun's
//! visibility (0 in a cast shadow, `leaf_transmission` behind a leaf), `r` the mirrored sun
//! direction and `e` the direction to the eye (apples only: waxy skin). Leaves are lit from
//! either side (translucent: half the direct light from behind). Apple albedo mixes the Fuji
//! ground colour and blush by `w = clamp(b + 0.6 · n·u, 0, 1)` with a per-fruit blush share `b`
//! and blush direction `u` (the sun-facing cheek). Sensor noise `N(0, σ)` per channel comes from a
//! stream per (view, row), so renders are identical whatever the thread count.
//!
//! The ground is the plane z = 0 (grass), everything else is sky (a horizon → zenith gradient).
//!
//! ## Labels only ([`render_labels`], `fruitcloud simulate --cameras --masks-only`)
//! The masks need only the nearest surface per pixel, and only where it may be a fruit: a pixel
//! whose ray meets no fruit primitive (`hit_t` within `(1e-6, MAX_RANGE_M)`, the test the
//! hierarchy's leaves use) cannot see one, whatever lies in front. So the labels-only render
//! culls per 32 × 32 pixel block ([`PixelCones`]: the block's rays lie within `β` of its axis
//! `a`; a primitive's bounding sphere `(c, r)` seen from the camera centre `o` subtends
//! `α = asin(r / |c − o|)`, and a ray of the block can meet it only when
//! `∠(a, c − o) ≤ α + β`), tests the candidate primitives per pixel, and traces the primary ray
//! (same order, same hints as [`render`]) only where one is met. Every other pixel keeps
//! [`UNTRACED`]; [`Render::surface`] traces it on demand (the segmenter's false-blob sites, the
//! SfM samples). No shading, no shadow rays, no sensor noise. The fruit labels equal
//! [`render`]'s exactly (both take the nearest hit, up to exact ties in `t`).

use crate::bvh::Bvh;
use crate::config::RenderConfig;
use crate::error::{Error, Result};
use crate::geometry::{Ray, Shape, intersect_ground};
use crate::rng::{Stream, normal, stream};
use crate::scene::{Material, Scene};
use crate::vec3::V3;
use pointcloud::label;
use project::camera::{Camera, Intrinsics};
use rand::Rng;
use rayon::prelude::*;
use std::sync::Arc;

/// Object index of the ground plane in render buffers.
pub const GROUND: u32 = u32::MAX - 1;
/// Object index of "nothing hit" (sky) in render buffers.
pub const NONE: u32 = u32::MAX;
/// Farthest surface a camera ray may hit [m].
pub const MAX_RANGE_M: f64 = 80.0;
/// Object index of a pixel a labels-only render did not trace ([`render_labels`]; resolve it
/// with [`Render::surface`]).
pub const UNTRACED: u32 = u32::MAX - 2;
/// Edge of the pixel blocks of [`PixelCones`] [pixels].
pub const CONE_BLOCK_PX: u32 = 32;
/// Angular safety margin of the block culling [rad] (a tenth of a full-size pixel).
const CONE_MARGIN_RAD: f64 = 2e-5;

/// How one object looks.
#[derive(Debug, Clone, Copy)]
struct Look {
    albedo: [f64; 3],
    /// Apples: blush share and direction.
    blush: f64,
    blush_dir: V3,
}

/// The scene prepared for rendering: the calm scene's hierarchy and every object's colours.
pub struct World<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Hierarchy over the calm scene's primitives.
    pub bvh: Bvh,
    looks: Vec<Look>,
    sun: V3,
    cfg: RenderConfig,
    /// Primitives whose object is a fruit: (index, bounding-sphere centre, radius), local frame.
    fruit_prims: Vec<(u32, V3, f64)>,
}

/// The nearest surface on a ray.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceHit {
    /// Range along the (unit) ray [m].
    pub t: f64,
    /// Unit normal facing the ray.
    pub n: V3,
    /// Object index ([`GROUND`] for the ground).
    pub object: u32,
}

impl<'a> World<'a> {
    /// Prepares `scene` (the calm scene, no air displacement).
    pub fn new(scene: &'a Scene) -> World<'a> {
        let cfg = scene.config.render.clone();
        let mut rng = stream(scene.config.seed, Stream::Colour, 0, 0);
        let fruit_centres: Vec<V3> = scene.fruits.iter().map(|f| f.center).collect();
        let looks = scene
            .objects
            .iter()
            .map(|o| match o.material {
                Material::Apple => {
                    let [b0, b1] = cfg.apple_blush;
                    let blush = b0 + (b1 - b0).max(0.0) * rng.random::<f64>();
                    // The blushed cheek faces out of the row and up, with some scatter.
                    let c = fruit_centres
                        .get((o.label - 1).max(0) as usize)
                        .copied()
                        .unwrap_or_default();
                    let out = V3::new(c.x.signum(), 0.0, 0.6);
                    let jitter = V3::new(
                        normal(&mut rng, 0.0, 0.6),
                        normal(&mut rng, 0.0, 0.6),
                        normal(&mut rng, 0.0, 0.6),
                    );
                    Look {
                        albedo: cfg.apple_ground_rgb,
                        blush,
                        blush_dir: (out + jitter).normalize(),
                    }
                }
                Material::Leaf => {
                    let s = cfg.leaf_spread;
                    let k = 1.0 + s * (2.0 * rng.random::<f64>() - 1.0);
                    let yellow = 1.0 + 0.3 * s * (2.0 * rng.random::<f64>() - 1.0);
                    let [r, g, b] = cfg.leaf_rgb;
                    Look {
                        albedo: [r * k * yellow, g * k, b * k],
                        blush: 0.0,
                        blush_dir: V3::default(),
                    }
                }
                Material::Wood | Material::Ground | Material::Hardware | Material::Retro => {
                    let k = 0.85 + 0.3 * rng.random::<f64>();
                    // Hardware (`[simulate.clutter]`): grey steel and concrete, white tags.
                    let base = match o.material {
                        Material::Wood => cfg.wood_rgb,
                        Material::Hardware => [150.0, 150.0, 145.0],
                        Material::Retro => [235.0, 235.0, 225.0],
                        _ => cfg.ground_rgb,
                    };
                    Look {
                        albedo: base.map(|v| v * k),
                        blush: 0.0,
                        blush_dir: V3::default(),
                    }
                }
            })
            .collect();
        let [az, el] = cfg.sun_az_el_deg.map(f64::to_radians);
        let sun = V3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin()).normalize();
        let bvh = Bvh::build(scene.prims_for(None));
        let fruit_prims = bvh
            .prims()
            .iter()
            .enumerate()
            .filter(|(_, p)| scene.objects[p.object as usize].label >= 1)
            .map(|(i, p)| {
                let (c, r) = match p.shape {
                    Shape::Sphere { c, r } => (c, r),
                    ref other => {
                        let (lo, hi) = other.bounds();
                        ((lo + hi) * 0.5, (hi - lo).norm() * 0.5)
                    }
                };
                (i as u32, c, r)
            })
            .collect();
        World {
            scene,
            bvh,
            looks,
            sun,
            cfg,
            fruit_prims,
        }
    }

    /// The nearest surface on `ray` (local frame), the ground plane z = 0 included.
    pub fn trace(&self, ray: &Ray) -> Option<SurfaceHit> {
        self.trace_hint(ray, &mut None)
    }

    /// [`World::trace`] for a run of neighbouring rays: `hint` holds the primitive the previous
    /// ray hit (tested first, [`Bvh::trace_hint`]) and is updated.
    pub fn trace_hint(&self, ray: &Ray, hint: &mut Option<u32>) -> Option<SurfaceHit> {
        let h = self.bvh.trace_hint(ray, 1e-6, MAX_RANGE_M, *hint);
        *hint = h.map(|h| h.prim);
        let mut best = h.map(|h| SurfaceHit {
            t: h.hit.t,
            n: h.hit.n,
            object: self.bvh.prims()[h.prim as usize].object,
        });
        let t_far = best.map_or(MAX_RANGE_M, |b| b.t);
        if let Some(g) = intersect_ground(ray, 0.0, f64::INFINITY, t_far) {
            best = Some(SurfaceHit {
                t: g.t,
                n: g.n,
                object: GROUND,
            });
        }
        best
    }

    /// The truth label of an object index ([`pointcloud::label`]; ground = `OTHER`).
    pub fn label(&self, object: u32) -> i32 {
        match object {
            GROUND | NONE => label::OTHER,
            o => self.scene.objects[o as usize].label,
        }
    }

    /// The material of an object index (`None` for the sky).
    pub fn material(&self, object: u32) -> Option<Material> {
        match object {
            NONE => None,
            GROUND => Some(Material::Ground),
            o => Some(self.scene.objects[o as usize].material),
        }
    }

    /// The intrinsic reflectance ρ of an object index [%] (ground: the ground material's mean).
    pub fn rho(&self, object: u32) -> f64 {
        match object {
            NONE => 0.0,
            GROUND => self.scene.config.reflectance.ground.rho_mean,
            o => f64::from(self.scene.objects[o as usize].rho),
        }
    }

    /// The sky colour along `d`.
    pub fn sky(&self, d: V3) -> [f64; 3] {
        let [h, z] = self.cfg.sky_rgb;
        let w = d.z.clamp(0.0, 1.0).sqrt();
        [0, 1, 2].map(|k| h[k] + (z[k] - h[k]) * w)
    }

    /// The shaded colour of a hit seen along `ray` (8-bit levels, unclamped).
    pub fn shade(&self, ray: &Ray, hit: &SurfaceHit) -> [f64; 3] {
        self.shade_hint(ray, hit, &mut None)
    }

    /// [`World::shade`] for a run of neighbouring rays: `occluder` holds the primitive that
    /// shadowed the previous one (tried first by the shadow ray) and is updated.
    pub fn shade_hint(&self, ray: &Ray, hit: &SurfaceHit, occluder: &mut Option<u32>) -> [f64; 3] {
        let p = ray.o + ray.d * hit.t;
        let n = hit.n;
        let mat = self.material(hit.object).unwrap_or(Material::Ground);
        let look = match hit.object {
            GROUND => Look {
                albedo: self.cfg.ground_rgb,
                blush: 0.0,
                blush_dir: V3::default(),
            },
            o => self.looks[o as usize],
        };
        let albedo = if mat == Material::Apple {
            let w = (look.blush + 0.6 * n.dot(look.blush_dir)).clamp(0.0, 1.0);
            let (g, b) = (self.cfg.apple_ground_rgb, self.cfg.apple_blush_rgb);
            [0, 1, 2].map(|k| g[k] + (b[k] - g[k]) * w)
        } else {
            look.albedo
        };
        let ndl = n.dot(self.sun);
        let direct = match mat {
            Material::Leaf if ndl < 0.0 => -0.5 * ndl,
            _ => ndl.max(0.0),
        };
        let vis = if direct > 0.0 && self.cfg.shadows {
            self.sun_visibility(p + n * 1e-5, occluder)
        } else {
            1.0
        };
        let amb = self.cfg.ambient * (0.75 + 0.25 * n.z);
        let light = amb + self.cfg.direct * direct * vis;
        let mut c = albedo.map(|a| a * light);
        if mat == Material::Apple && ndl > 0.0 {
            let [ks, e] = self.cfg.apple_specular;
            let r = n * (2.0 * ndl) - self.sun;
            let s = ks * 255.0 * (-ray.d).dot(r).max(0.0).powf(e) * vis;
            c = c.map(|v| v + s);
        }
        c
    }

    /// Share of sunlight reaching `p`: 1 in the open, `leaf_transmission` when the first
    /// occluder found (trying `hint` first, then nearest first) is a leaf, 0 otherwise.
    fn sun_visibility(&self, p: V3, hint: &mut Option<u32>) -> f64 {
        let r = Ray { o: p, d: self.sun };
        let found = self
            .bvh
            .first_hit_hint(&r, 1e-6, MAX_RANGE_M, *hint, |_| true);
        if found.is_some() {
            *hint = found;
        }
        match found {
            None => 1.0,
            Some(i) => {
                let o = self.bvh.prims()[i as usize].object as usize;
                if self.scene.objects[o].material == Material::Leaf {
                    self.cfg.leaf_transmission
                } else {
                    0.0
                }
            }
        }
    }
}

/// Camera-frame unit directions of every pixel centre (row-major), NaN where the lens model
/// cannot be inverted.
pub fn pixel_directions(intr: &Intrinsics, width: u32, height: u32) -> Vec<[f32; 3]> {
    let mut out = vec![[0f32; 3]; width as usize * height as usize];
    out.par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(row, line)| {
            for (col, d) in line.iter_mut().enumerate() {
                let px = [col as f64 + 0.5, row as f64 + 0.5];
                *d = match intr.cam_from_img(px, width, height) {
                    Some(n) => {
                        let v = V3::new(n[0], n[1], 1.0).normalize();
                        [v.x as f32, v.y as f32, v.z as f32]
                    }
                    None => [f32::NAN; 3],
                };
            }
        });
    out
}

/// One camera ready to cast rays into the scene's local frame.
#[derive(Debug, Clone)]
pub struct View {
    /// The camera (world = UTM).
    pub camera: Camera,
    /// Camera centre, local frame [m].
    pub origin: V3,
    /// World from camera rotation `Rᵀ` (rows).
    world_from_cam: [[f64; 3]; 3],
    dirs: Arc<Vec<[f32; 3]>>,
}

impl View {
    /// A view of `camera` over `scene`, with the pixel directions `dirs` of its intrinsics and
    /// size (see [`pixel_directions`]).
    pub fn new(scene: &Scene, camera: Camera, dirs: Arc<Vec<[f32; 3]>>) -> Result<View> {
        if dirs.len() != camera.width as usize * camera.height as usize {
            return Err(Error::Config(format!(
                "camera {}: {} pixel directions for {}×{} pixels",
                camera.image_name,
                dirs.len(),
                camera.width,
                camera.height
            )));
        }
        let c = camera.center();
        let o = scene.config.scene.utm_origin;
        let r = camera.rotation_matrix();
        let world_from_cam = [
            [r[0][0], r[1][0], r[2][0]],
            [r[0][1], r[1][1], r[2][1]],
            [r[0][2], r[1][2], r[2][2]],
        ];
        Ok(View {
            origin: V3::new(c[0] - o[0], c[1] - o[1], c[2] - o[2]),
            camera,
            world_from_cam,
            dirs,
        })
    }

    /// The ray of pixel `(col, row)`, local frame; `None` outside the lens model's field.
    #[inline]
    pub fn ray(&self, col: u32, row: u32) -> Option<Ray> {
        let d = self.dirs[row as usize * self.camera.width as usize + col as usize];
        if d[0].is_nan() {
            return None;
        }
        let (x, y, z) = (f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
        let m = &self.world_from_cam;
        Some(Ray {
            o: self.origin,
            d: V3::new(
                m[0][0] * x + m[0][1] * y + m[0][2] * z,
                m[1][0] * x + m[1][1] * y + m[1][2] * z,
                m[2][0] * x + m[2][1] * y + m[2][2] * z,
            ),
        })
    }

    /// The camera-frame depth `z` of a point at range `t` along pixel `(col, row)`'s ray [m].
    #[inline]
    pub fn depth_of(&self, col: u32, row: u32, t: f64) -> f64 {
        let d = self.dirs[row as usize * self.camera.width as usize + col as usize];
        t * f64::from(d[2])
    }

    /// Image width [pixels].
    pub fn width(&self) -> u32 {
        self.camera.width
    }

    /// Image height [pixels].
    pub fn height(&self) -> u32 {
        self.camera.height
    }
}

/// A rendered view: colour and per-pixel truth.
#[derive(Debug, Clone)]
pub struct Render {
    /// Width [pixels].
    pub width: u32,
    /// Height [pixels].
    pub height: u32,
    /// Interleaved 8-bit RGB, row-major.
    pub rgb: Vec<u8>,
    /// Object index per pixel ([`GROUND`], [`NONE`] for the sky).
    pub object: Vec<u32>,
    /// Range along the pixel's ray [m] (infinite for the sky).
    pub t: Vec<f32>,
    /// Truth instance label per pixel: the fruit id, 0 elsewhere.
    pub fruit: Vec<u16>,
}

/// Records a primary ray's nearest surface in a pixel: object, range and fruit label (0 unless
/// a fruit). Shared by [`render`] and [`render_labels`], whose labels must agree.
fn store_hit(world: &World, hit: &SurfaceHit, object: &mut u32, t: &mut f32, fruit: &mut u16) {
    *object = hit.object;
    *t = hit.t as f32;
    let l = world.label(hit.object);
    if l >= 1 {
        *fruit = l.min(i32::from(u16::MAX)) as u16;
    }
}

/// Renders `view`; the sensor noise comes from the streams `(seed, purpose, view_key, row)`.
pub fn render(world: &World, view: &View, purpose: Stream, view_key: u64) -> Render {
    let (w, h) = (view.width(), view.height());
    let n = w as usize * h as usize;
    let mut rgb = vec![0u8; n * 3];
    let mut object = vec![NONE; n];
    let mut t = vec![f32::INFINITY; n];
    let mut fruit = vec![0u16; n];
    let seed = world.scene.config.seed;
    let sd = world.cfg.noise_sd;
    rgb.par_chunks_mut(w as usize * 3)
        .zip(object.par_chunks_mut(w as usize))
        .zip(t.par_chunks_mut(w as usize))
        .zip(fruit.par_chunks_mut(w as usize))
        .enumerate()
        .for_each(|(row, (((rgb, obj), tt), fr))| {
            let mut rng = stream(seed, purpose, view_key, row as u64);
            // Neighbouring pixels mostly hit, and are shadowed by, the same primitives.
            let (mut hint, mut occluder) = (None, None);
            for col in 0..w as usize {
                let Some(ray) = view.ray(col as u32, row as u32) else {
                    continue;
                };
                let c = match world.trace_hint(&ray, &mut hint) {
                    Some(hit) => {
                        store_hit(world, &hit, &mut obj[col], &mut tt[col], &mut fr[col]);
                        world.shade_hint(&ray, &hit, &mut occluder)
                    }
                    None => world.sky(ray.d),
                };
                for k in 0..3 {
                    let v = c[k]
                        + if sd > 0.0 {
                            normal(&mut rng, 0.0, sd)
                        } else {
                            0.0
                        };
                    rgb[col * 3 + k] = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        });
    Render {
        width: w,
        height: h,
        rgb,
        object,
        t,
        fruit,
    }
}

impl Render {
    /// The nearest surface of pixel `k` (row-major) as `(object index, range [m])`: the stored
    /// one, or, for an [`UNTRACED`] pixel of a labels-only render, its primary ray traced now
    /// ([`NONE`] and infinity for the sky or a pixel without a ray).
    pub fn surface(&self, world: &World, view: &View, k: usize) -> (u32, f32) {
        let o = self.object[k];
        if o != UNTRACED {
            return (o, self.t[k]);
        }
        let w = self.width as usize;
        let Some(ray) = view.ray((k % w) as u32, (k / w) as u32) else {
            return (NONE, f32::INFINITY);
        };
        match world.trace(&ray) {
            Some(hit) => (hit.object, hit.t as f32),
            None => (NONE, f32::INFINITY),
        }
    }

    /// True for a labels-only render (no colour).
    pub fn labels_only(&self) -> bool {
        self.rgb.is_empty()
    }
}

/// The direction cones of an image's 32 × 32 pixel blocks ([`CONE_BLOCK_PX`]), camera frame:
/// per block the unit axis `a` (the normalised mean of its pixel directions) and the half-angle
/// `β` holding every pixel direction of the block. Computed once per intrinsics and size.
#[derive(Debug, Clone)]
pub struct PixelCones {
    width: u32,
    height: u32,
    cols: u32,
    /// Per block: axis (camera frame), `cos β`, `sin β`; a NaN axis when no pixel has a ray.
    axis: Vec<[f64; 3]>,
    cos_b: Vec<f64>,
    sin_b: Vec<f64>,
}

impl PixelCones {
    /// The cones of `dirs` ([`pixel_directions`] of a `width × height` image).
    pub fn new(dirs: &[[f32; 3]], width: u32, height: u32) -> PixelCones {
        let b = CONE_BLOCK_PX;
        let (cols, rows) = (width.div_ceil(b), height.div_ceil(b));
        let cones: Vec<([f64; 3], f64)> = (0..cols * rows)
            .into_par_iter()
            .map(|k| {
                let (bc, br) = (k % cols, k / cols);
                let pixels = || {
                    (br * b..((br + 1) * b).min(height)).flat_map(move |r| {
                        (bc * b..((bc + 1) * b).min(width))
                            .map(move |c| dirs[r as usize * width as usize + c as usize])
                    })
                };
                let mut sum = V3::default();
                for d in pixels().filter(|d| !d[0].is_nan()) {
                    sum = sum + V3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
                }
                if sum.norm() == 0.0 {
                    return ([f64::NAN; 3], 0.0);
                }
                let a = sum.normalize();
                let half = pixels()
                    .filter(|d| !d[0].is_nan())
                    .map(|d| {
                        let v = V3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
                        (a.dot(v) / v.norm()).clamp(-1.0, 1.0).acos()
                    })
                    .fold(0.0, f64::max);
                (a.to_array(), half + CONE_MARGIN_RAD)
            })
            .collect();
        PixelCones {
            width,
            height,
            cols,
            axis: cones.iter().map(|c| c.0).collect(),
            cos_b: cones.iter().map(|c| c.1.cos()).collect(),
            sin_b: cones.iter().map(|c| c.1.sin()).collect(),
        }
    }

    /// The fruit primitives each block may see in `view`, as (block, primitive) pairs sorted by
    /// block, then primitive.
    fn candidates(&self, world: &World, view: &View) -> Vec<(u32, u32)> {
        let m = &view.world_from_cam;
        let mut out: Vec<(u32, u32)> = world
            .fruit_prims
            .par_iter()
            .flat_map_iter(|&(p, c, r)| {
                // Centre in the camera frame: d_cam = (world_from_cam)ᵀ · (c − o).
                let v = c - view.origin;
                let cc = [0, 1, 2].map(|j| m[0][j] * v.x + m[1][j] * v.y + m[2][j] * v.z);
                let dist = (cc[0] * cc[0] + cc[1] * cc[1] + cc[2] * cc[2]).sqrt();
                let inside = dist <= r * (1.0 + 1e-9) + 1e-9;
                let u = cc.map(|x| x / dist.max(f64::MIN_POSITIVE));
                let sin_a = if inside { 1.0 } else { r / dist };
                let cos_a = (1.0 - sin_a * sin_a).max(0.0).sqrt();
                // Every pixel ray points forward (z > 0): a primitive wholly behind the camera
                // plane is never met.
                let blocks = if cc[2] < -r { 0 } else { self.axis.len() };
                (0..blocks).filter_map(move |k| {
                    let a = self.axis[k];
                    if a[0].is_nan() {
                        return None;
                    }
                    if inside {
                        return Some((k as u32, p));
                    }
                    // ∠(a, u) ≤ α + β  ⇔  a·u ≥ cos(α + β) (α + β < π), always when ≥ π.
                    let (cb, sb) = (self.cos_b[k], self.sin_b[k]);
                    let cos_ab = cos_a * cb - sin_a * sb;
                    let sin_ab = sin_a * cb + cos_a * sb;
                    let wide = sin_ab < 0.0; // α + β > π
                    let dot = a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
                    (wide || dot >= cos_ab - 1e-12).then_some((k as u32, p))
                })
            })
            .collect();
        out.sort_unstable();
        out
    }
}

/// The error-free instance labels of `view` without colour ([`render`] less shading, shadows
/// and noise; see the module docs): `rgb` is empty, `object` is [`UNTRACED`] (and `t` NaN)
/// where no fruit primitive can be seen, `fruit` is complete and equals [`render`]'s.
/// `cones` are the [`PixelCones`] of the view's intrinsics and size.
pub fn render_labels(world: &World, view: &View, cones: &PixelCones) -> Result<Render> {
    let (w, h) = (view.width(), view.height());
    if (cones.width, cones.height) != (w, h) {
        return Err(Error::Config(format!(
            "camera {}: pixel cones of {}×{} for a {w}×{h} image",
            view.camera.image_name, cones.width, cones.height
        )));
    }
    let n = w as usize * h as usize;
    let mut object = vec![UNTRACED; n];
    let mut t = vec![f32::NAN; n];
    let mut fruit = vec![0u16; n];
    let pairs = cones.candidates(world, view);
    // Candidate primitives per block (CSR).
    let blocks = cones.axis.len();
    let mut start = vec![0usize; blocks + 1];
    for &(k, _) in &pairs {
        start[k as usize + 1] += 1;
    }
    for k in 0..blocks {
        start[k + 1] += start[k];
    }
    let prims = world.bvh.prims();
    let b = CONE_BLOCK_PX as usize;
    object
        .par_chunks_mut(w as usize)
        .zip(t.par_chunks_mut(w as usize))
        .zip(fruit.par_chunks_mut(w as usize))
        .enumerate()
        .for_each(|(row, ((obj, tt), fr))| {
            let block_row = row / b * cones.cols as usize;
            let mut hint = None;
            for col in 0..w as usize {
                let k = block_row + col / b;
                let cand = &pairs[start[k]..start[k + 1]];
                if cand.is_empty() {
                    continue;
                }
                let Some(ray) = view.ray(col as u32, row as u32) else {
                    obj[col] = NONE;
                    tt[col] = f32::INFINITY;
                    continue;
                };
                let may_see_fruit = cand.iter().any(|&(_, p)| {
                    prims[p as usize]
                        .shape
                        .hit_t(&ray, 1e-6, MAX_RANGE_M)
                        .is_some()
                });
                if !may_see_fruit {
                    continue;
                }
                match world.trace_hint(&ray, &mut hint) {
                    Some(hit) => store_hit(world, &hit, &mut obj[col], &mut tt[col], &mut fr[col]),
                    None => {
                        obj[col] = NONE;
                        tt[col] = f32::INFINITY;
                    }
                }
            }
        });
    Ok(Render {
        width: w,
        height: h,
        rgb: Vec::new(),
        object,
        t,
        fruit,
    })
}

/// Every fruit's unoccluded footprint in `view`: the pixels whose ray meets its sphere whatever
/// lies in front, as `(fruit id, pixels)` sorted by id (only fruit with at least one pixel).
pub fn fruit_footprints(world: &World, view: &View) -> Vec<(u32, u32)> {
    let scene = world.scene;
    let (w, h) = (view.width() as i64, view.height() as i64);
    scene
        .fruits
        .par_iter()
        .filter_map(|f| {
            // Pixel bounds of the sphere's bounding cube (conservative enough for the mild
            // distortion of the lens models used here; one pixel of margin).
            let (mut c0, mut r0, mut c1, mut r1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
            for k in 0..8 {
                let s = |b: usize| if k & b != 0 { 1.0 } else { -1.0 };
                let p = f.center + V3::new(s(1), s(2), s(4)) * f.radius;
                let pc = view.camera.to_camera(scene.to_utm(p));
                if pc[2] < 0.05 {
                    return None;
                }
                let px = view.camera.project(scene.to_utm(p))?;
                c0 = c0.min(px[0].floor() as i64 - 1);
                r0 = r0.min(px[1].floor() as i64 - 1);
                c1 = c1.max(px[0].floor() as i64 + 1);
                r1 = r1.max(px[1].floor() as i64 + 1);
            }
            let (c0, r0, c1, r1) = (c0.max(0), r0.max(0), c1.min(w - 1), r1.min(h - 1));
            if c0 > c1 || r0 > r1 {
                return None;
            }
            let sphere = crate::geometry::Shape::Sphere {
                c: f.center,
                r: f.radius,
            };
            let mut count = 0u32;
            for row in r0..=r1 {
                for col in c0..=c1 {
                    if let Some(ray) = view.ray(col as u32, row as u32)
                        && sphere.intersect(&ray, 1e-6, MAX_RANGE_M).is_some()
                    {
                        count += 1;
                    }
                }
            }
            (count > 0).then_some((f.id, count))
        })
        .collect()
}

/// Pixels per fruit id in a label image, sorted by id.
pub fn label_areas(labels: &[u16]) -> Vec<(u32, u32)> {
    let mut m = std::collections::BTreeMap::<u16, u32>::new();
    for &l in labels {
        if l > 0 {
            *m.entry(l).or_default() += 1;
        }
    }
    m.into_iter().map(|(k, v)| (u32::from(k), v)).collect()
}

/// Encodes interleaved 8-bit RGB as PNG bytes (fast compression, deterministic).
pub fn png_rgb8(rgb: &[u8], width: u32, height: u32) -> std::result::Result<Vec<u8>, String> {
    encode_png(rgb, width, height, image::ExtendedColorType::Rgb8)
}

/// Encodes a 16-bit grayscale image (labels, depth in mm, IR counts) as PNG bytes.
pub fn png_gray16(v: &[u16], width: u32, height: u32) -> std::result::Result<Vec<u8>, String> {
    // The encoder takes native-endian samples and writes PNG's big-endian.
    let raw: Vec<u8> = v.iter().flat_map(|x| x.to_ne_bytes()).collect();
    encode_png(&raw, width, height, image::ExtendedColorType::L16)
}

fn encode_png(
    raw: &[u8],
    width: u32,
    height: u32,
    ty: image::ExtendedColorType,
) -> std::result::Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(raw, width, height, ty)
    .map_err(|e| e.to_string())?;
    Ok(bytes)
}
