//! A Kinect v2-like RGB-D sensor (KFuji, P2/P6; METHODS §3): a time-of-flight depth + IR camera
//! and a colour camera beside it, on a platform along both sides of the row.
//!
//! ## Model
//! - Depth camera: `depth_size` (512 × 424), COLMAP `PINHOLE` `depth_intrinsics`, at
//!   `(±distance_from_row_m, y, height)` looking across the row, no roll. Colour camera:
//!   `color_size` (1920 × 1080), same orientation, centre at `color_offset_m` in the depth
//!   camera's frame (x right, y down, z forward).
//! - Per depth pixel (ray through its centre), the nearest surface at range `R` (from the camera
//!   centre, where the ToF illuminator sits) and camera-frame depth `z`:
//!   `E = ir_gain · (ρ/100) · cos θ / R² + N(0, ir_noise_sd)` raw counts (ρ the object's intrinsic
//!   reflectance [%], θ the incidence angle), clamped to 0..65535; the depth is valid when
//!   `range_m[0] ≤ z ≤ range_m[1]` and `E ≥ min_ir`, and reads `z + N(0, a + b·z²)`. Invalid
//!   pixels read 0 (depth and IR of the sky read 0). So the range-corrected intensity of P6,
//!   `S = E·R²`, is `ir_gain · ρ cos θ / 100` up to noise.
//! - The cloud: every valid depth pixel back-projected along its ray from the measured depth, in
//!   UTM, coloured by the colour image at its projection (registered like Kinect's
//!   depth-to-colour mapping, no occlusion test), with `reflectance = E` and the truth `label`.
//!
//! ## Files (under `rgbd/`; capture `NAME = K_E_0001_h1`: side, position from 1, height from 1)
//! ```text
//! rgbd/color/NAME_color.png      8-bit RGB, 1920 × 1080
//! rgbd/depth/NAME_depth.png      16-bit depth z [mm], 0 = invalid, 512 × 424
//! rgbd/ir/NAME_ir.png            16-bit IR intensity E [counts]
//! rgbd/cloud/NAME.ply            binary PLY: x y z (UTM, double), red green blue, reflectance = E, label
//! rgbd/boxes/NAME_color.csv      KFuji CSV ground-truth boxes in colour pixels (label 1 = apple)
//! rgbd/truth/masks/NAME_color.png  16-bit fruit ids of the colour image (error-free)
//! rgbd/cameras/colmap/*.txt, colmap_bin/*.bin, metashape.xml, bundler.out, bundler_list.txt
//!                                cameras NAME_depth.png and NAME_color.png (world = UTM)
//! rgbd/captures.csv              name, side, position, height, depth and colour centres (UTM)
//! rgbd/visibility.csv            capture, fruit, visible_px, footprint_px, share (colour image)
//! ```
//! `fruitcloud rgbd prepare --cloud rgbd/cloud/NAME.ply --cameras rgbd/cameras/colmap
//! --image NAME_color.png --boxes rgbd/boxes/NAME_color.csv --rgb rgbd/color/NAME_color.png`
//! turns a capture into P6 training tiles.

use crate::config::RgbdConfig;
use crate::error::{Error, Result};
use crate::output::Files;
use crate::photos::{parse_side, positions_along, write_camera_files};
use crate::render::{
    NONE, View, World, fruit_footprints, label_areas, pixel_directions, png_gray16, png_rgb8,
    render,
};
use crate::rng::{Stream, normal, stream};
use crate::scene::Scene;
use crate::vec3::V3;
use pointcloud::{Frame, PointCloud, atomic};
use project::camera::{Camera, CameraSet, Intrinsics};
use project::rgbd::BoxLabel;
use project::tile::Box2;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// One RGB-D capture: the depth/IR camera and the colour camera.
#[derive(Debug, Clone)]
pub struct Capture {
    /// `K_E_0001_h1`.
    pub name: String,
    /// `'E'` or `'W'`.
    pub side: char,
    /// Position index from 1.
    pub position: u32,
    /// Height index from 1.
    pub height: u32,
    /// Depth/IR camera (image `NAME_depth.png`).
    pub depth: Camera,
    /// Colour camera (image `NAME_color.png`).
    pub color: Camera,
}

fn pinhole(p: [f64; 4], what: &str) -> Result<Intrinsics> {
    Intrinsics::new(project::CameraModel::Pinhole, p.to_vec())
        .map_err(|e| Error::Config(format!("rgbd.{what}: {e}")))
}

/// The captures of `scene` (East side first, by position, then height).
pub fn captures(scene: &Scene) -> Result<Vec<Capture>> {
    let cfg = &scene.config.rgbd;
    let di = pinhole(cfg.depth_intrinsics, "depth_intrinsics")?;
    let ci = pinhole(cfg.color_intrinsics, "color_intrinsics")?;
    let mut out = Vec::new();
    for s in &cfg.sides {
        let side = parse_side(s, "rgbd.sides")?;
        let sign = if side == 'E' { 1.0 } else { -1.0 };
        for (i, y) in positions_along(scene, side, cfg.spacing_m, 0.0)?
            .into_iter()
            .enumerate()
        {
            for (k, h) in cfg.heights_m.iter().enumerate() {
                let name = format!("K_{side}_{:04}_h{}", i + 1, k + 1);
                let eye = V3::new(sign * cfg.distance_from_row_m, y, *h);
                let dir = V3::new(-sign, 0.0, 0.0);
                let mk = |img: String, size: [u32; 2], intr: &Intrinsics, e: V3| {
                    Camera::look_at(
                        img,
                        size[0],
                        size[1],
                        intr.clone(),
                        scene.to_utm(e),
                        scene.to_utm(e + dir),
                        [0.0, 0.0, 1.0],
                    )
                    .map_err(|e| Error::Config(format!("capture {name}: {e}")))
                };
                let depth = mk(format!("{name}_depth.png"), cfg.depth_size, &di, eye)?;
                // Colour centre: the offset rotated from the depth camera frame to the world.
                let r = depth.rotation_matrix();
                let o = cfg.color_offset_m;
                let off = V3::new(
                    r[0][0] * o[0] + r[1][0] * o[1] + r[2][0] * o[2],
                    r[0][1] * o[0] + r[1][1] * o[1] + r[2][1] * o[2],
                    r[0][2] * o[0] + r[1][2] * o[1] + r[2][2] * o[2],
                );
                let color = mk(format!("{name}_color.png"), cfg.color_size, &ci, eye + off)?;
                out.push(Capture {
                    name,
                    side,
                    position: i as u32 + 1,
                    height: k as u32 + 1,
                    depth,
                    color,
                });
            }
        }
    }
    Ok(out)
}

/// `E = gain · (ρ/100) · cos θ / R²` [counts], noise-free (ρ [%], R [m]).
pub fn ir_intensity(cfg: &RgbdConfig, rho_percent: f64, cos_incidence: f64, range_m: f64) -> f64 {
    cfg.ir_gain * rho_percent / 100.0 * cos_incidence.clamp(0.0, 1.0) / (range_m * range_m)
}

/// One depth/IR frame.
#[derive(Debug, Clone)]
pub struct DepthFrame {
    /// Width [pixels].
    pub width: u32,
    /// Height [pixels].
    pub height: u32,
    /// Measured depth z [mm], 0 = invalid.
    pub depth_mm: Vec<u16>,
    /// Measured depth z [m], NaN = invalid (unquantised).
    pub depth_m: Vec<f64>,
    /// IR intensity E [counts], unclamped and unquantised (0 for the sky).
    pub ir: Vec<f64>,
    /// Object index of the surface seen ([`crate::render::NONE`] for the sky).
    pub object: Vec<u32>,
}

/// Simulates the depth/IR camera `view`; noise from the streams `(seed, Rgbd, key, row)`.
pub fn depth_frame(world: &World, view: &View, key: u64) -> DepthFrame {
    let cfg = &world.scene.config.rgbd;
    let (w, h) = (view.width(), view.height());
    let n = w as usize * h as usize;
    let mut depth_mm = vec![0u16; n];
    let mut depth_m = vec![f64::NAN; n];
    let mut ir = vec![0f64; n];
    let mut object = vec![NONE; n];
    let seed = world.scene.config.seed;
    depth_mm
        .par_chunks_mut(w as usize)
        .zip(depth_m.par_chunks_mut(w as usize))
        .zip(ir.par_chunks_mut(w as usize))
        .zip(object.par_chunks_mut(w as usize))
        .enumerate()
        .for_each(|(row, (((dmm, dm), e), obj))| {
            let mut rng = stream(seed, Stream::Rgbd, key, row as u64);
            let mut hint = None;
            for col in 0..w as usize {
                let Some(ray) = view.ray(col as u32, row as u32) else {
                    continue;
                };
                let Some(hit) = world.trace_hint(&ray, &mut hint) else {
                    continue;
                };
                obj[col] = hit.object;
                let cos = hit.n.dot(ray.d).abs();
                let ei = ir_intensity(cfg, world.rho(hit.object), cos, hit.t)
                    + normal(&mut rng, 0.0, cfg.ir_noise_sd);
                e[col] = ei.max(0.0);
                let z = view.depth_of(col as u32, row as u32, hit.t);
                let zn = z + normal(
                    &mut rng,
                    0.0,
                    cfg.depth_noise[0] + cfg.depth_noise[1] * z * z,
                );
                if z >= cfg.range_m[0] && z <= cfg.range_m[1] && ei >= cfg.min_ir {
                    dm[col] = zn;
                    dmm[col] = (zn * 1000.0).round().clamp(1.0, 65535.0) as u16;
                }
            }
        });
    DepthFrame {
        width: w,
        height: h,
        depth_mm,
        depth_m,
        ir,
        object,
    }
}

/// Counts of the RGB-D captures in the `--json` summary.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RgbdSummary {
    /// Captures.
    pub captures: usize,
    /// Colour image size.
    pub color_size: [u32; 2],
    /// Depth image size.
    pub depth_size: [u32; 2],
    /// Cloud points (all captures).
    pub points: usize,
    /// Ground-truth boxes (all captures).
    pub boxes: usize,
}

/// Simulates and writes every capture (layout in the module docs).
pub fn write_captures(
    scene: &Scene,
    files: &mut Files,
    progress: &dyn Fn(&str, u64, u64),
) -> Result<RgbdSummary> {
    let cfg = &scene.config.rgbd;
    let caps = captures(scene)?;
    let world = World::new(scene);
    let d0 = caps.first();
    let ddirs = Arc::new(match d0 {
        Some(c) => pixel_directions(&c.depth.intrinsics, c.depth.width, c.depth.height),
        None => Vec::new(),
    });
    let cdirs = Arc::new(match d0 {
        Some(c) => pixel_directions(&c.color.intrinsics, c.color.width, c.color.height),
        None => Vec::new(),
    });
    let mut summary = RgbdSummary {
        captures: caps.len(),
        color_size: cfg.color_size,
        depth_size: cfg.depth_size,
        ..Default::default()
    };
    let sc = &scene.config.scene;
    let mut vis_rows = Vec::new();
    let n = caps.len() as u64;
    for (i, cap) in caps.iter().enumerate() {
        progress("rgbd", i as u64, n);
        let dv = View::new(scene, cap.depth.clone(), ddirs.clone())?;
        let cv = View::new(scene, cap.color.clone(), cdirs.clone())?;
        let frame = depth_frame(&world, &dv, i as u64);
        let color = render(&world, &cv, Stream::Rgbd, (1 << 32) + i as u64);
        let (cw, ch) = (color.width, color.height);
        let name = &cap.name;
        let rel = format!("rgbd/color/{name}_color.png");
        let png = png_rgb8(&color.rgb, cw, ch).map_err(|e| Error::Image(rel.clone(), e))?;
        atomic::write_bytes(files.path(&rel)?, &png)?;
        files.done(&rel);
        let rel = format!("rgbd/truth/masks/{name}_color.png");
        let png = png_gray16(&color.fruit, cw, ch).map_err(|e| Error::Image(rel.clone(), e))?;
        atomic::write_bytes(files.path(&rel)?, &png)?;
        files.done(&rel);
        let rel = format!("rgbd/depth/{name}_depth.png");
        let png = png_gray16(&frame.depth_mm, frame.width, frame.height)
            .map_err(|e| Error::Image(rel.clone(), e))?;
        atomic::write_bytes(files.path(&rel)?, &png)?;
        files.done(&rel);
        let ir16: Vec<u16> = frame
            .ir
            .iter()
            .map(|&e| e.round().clamp(0.0, 65535.0) as u16)
            .collect();
        let rel = format!("rgbd/ir/{name}_ir.png");
        let png = png_gray16(&ir16, frame.width, frame.height)
            .map_err(|e| Error::Image(rel.clone(), e))?;
        atomic::write_bytes(files.path(&rel)?, &png)?;
        files.done(&rel);
        // Boxes of the fruit visible enough in the colour image.
        let foot: BTreeMap<u32, u32> = fruit_footprints(&world, &cv).into_iter().collect();
        let mut bb: BTreeMap<u16, [u32; 4]> = BTreeMap::new();
        for (k, &f) in color.fruit.iter().enumerate() {
            if f == 0 {
                continue;
            }
            let (c, r) = ((k % cw as usize) as u32, (k / cw as usize) as u32);
            let b = bb.entry(f).or_insert([c, r, c, r]);
            *b = [b[0].min(c), b[1].min(r), b[2].max(c), b[3].max(r)];
        }
        let mut boxes = Vec::new();
        for (id, px) in label_areas(&color.fruit) {
            let fp = foot.get(&id).copied().unwrap_or(px).max(px);
            let share = f64::from(px) / f64::from(fp);
            vis_rows.push((name.clone(), id, px, fp, share));
            if share >= cfg.box_min_visible_share {
                let b = bb[&(id as u16)];
                boxes.push(BoxLabel {
                    bbox: Box2 {
                        x0: f64::from(b[0]),
                        y0: f64::from(b[1]),
                        x1: f64::from(b[2] + 1),
                        y1: f64::from(b[3] + 1),
                        score: 1.0,
                    },
                    label: 1,
                });
            }
        }
        summary.boxes += boxes.len();
        let rel = format!("rgbd/boxes/{name}_color.csv");
        project::rgbd::write_kfuji_csv(&files.path(&rel)?, &boxes)?;
        files.done(&rel);
        // The coloured cloud with intensity.
        let mut xyz = Vec::new();
        let mut rgb = Vec::new();
        let mut refl = Vec::new();
        let mut label = Vec::new();
        for row in 0..frame.height {
            for col in 0..frame.width {
                let k = (row * frame.width + col) as usize;
                let z = frame.depth_m[k];
                if z.is_nan() {
                    continue;
                }
                let Some(ray) = dv.ray(col, row) else {
                    continue;
                };
                let t = z / dv.depth_of(col, row, 1.0);
                let p = ray.o + ray.d * t;
                let c = cv
                    .camera
                    .project(scene.to_utm(p))
                    .filter(|px| cv.camera.contains(*px))
                    .map_or([0; 3], |px| {
                        let j = (px[1] as usize * cw as usize + px[0] as usize) * 3;
                        [color.rgb[j], color.rgb[j + 1], color.rgb[j + 2]]
                    });
                xyz.push([p.x as f32, p.y as f32, p.z as f32]);
                rgb.push(c);
                refl.push(frame.ir[k] as f32);
                label.push(world.label(frame.object[k]));
            }
        }
        summary.points += xyz.len();
        let cloud = PointCloud {
            origin: sc.utm_origin,
            xyz,
            frame: Frame::Utm {
                zone: sc.utm_zone,
                north: true,
            },
            rgb: Some(rgb),
            reflectance: Some(refl),
            label: Some(label),
            ..Default::default()
        };
        let rel = format!("rgbd/cloud/{name}.ply");
        pointcloud::io::write(
            &files.path(&rel)?,
            &cloud,
            Some(pointcloud::io::Format::Ply),
        )?;
        files.done(&rel);
    }
    progress("rgbd", n, n);
    let mut cams = Vec::new();
    for c in &caps {
        cams.push(c.depth.clone());
        cams.push(c.color.clone());
    }
    let set = CameraSet {
        cameras: cams,
        points: Vec::new(),
        skipped: Vec::new(),
    };
    write_camera_files(scene, &set, "rgbd/cameras", files)?;
    let rel = "rgbd/captures.csv";
    atomic::write_with(files.path(rel)?, |w| {
        writeln!(
            w,
            "name,side,position,height,depth_e,depth_n,depth_h,color_e,color_n,color_h"
        )?;
        for c in &caps {
            let (d, k) = (c.depth.center(), c.color.center());
            writeln!(
                w,
                "{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                c.name, c.side, c.position, c.height, d[0], d[1], d[2], k[0], k[1], k[2]
            )?;
        }
        Ok(())
    })?;
    files.done(rel);
    let rel = "rgbd/visibility.csv";
    atomic::write_with(files.path(rel)?, |w| {
        writeln!(w, "capture,fruit,visible_px,footprint_px,share")?;
        for (c, id, px, fp, s) in &vis_rows {
            writeln!(w, "{c},{id},{px},{fp},{s:.4}")?;
        }
        Ok(())
    })?;
    files.done(rel);
    Ok(summary)
}
