//! The photo set, like Fuji-SfM (P3, P7; METHODS §4): a Canon EOS 60D-like camera (APS-C,
//! 18 mm) hand-held `distance_from_row_m` = 3 m from the row centre, a position every
//! `spacing_m` = 0.22 m along each side, and at each position a vertical sweep of
//! `pitches_deg` (6 pitches, −20° … +30°).
//!
//! ## Camera model
//! `f_px = focal_mm / sensor_width_mm · width` (square pixels; 4184.5 px at 5184 px wide,
//! 516.6 px at 640), principal point at the image centre `(w/2, h/2)` (so Bundler, which stores
//! only `f, k1, k2`, represents it exactly), radial distortion `radial_k` on the normalised
//! radius: COLMAP `RADIAL` (`SIMPLE_RADIAL` when `k2 = 0`, `SIMPLE_PINHOLE` without
//! distortion).
//!
//! ## Poses (world = UTM)
//! East photos stand at local `x = +d`, looking west (−x), taken walking north; West photos at
//! `x = −d` looking east, walking south. Pitch `p` tilts the viewing direction to
//! `(∓cos p, 0, sin p)`; the image's up is as close to +z as possible (no roll).
//! Names: `E_0001_p1.png` — side, position (from 1, in walking order), pitch (from 1, in
//! `pitches_deg` order).

use crate::config::CameraConfig;
use crate::error::{Error, Result};
use crate::output::Files;
use crate::render::{
    PixelCones, UNTRACED, View, World, fruit_footprints, label_areas, pixel_directions, png_gray16,
    png_rgb8, render, render_labels,
};
use crate::rng::{Stream, stream};
use crate::scene::Scene;
use crate::segmenter::{DetectionKind, segment};
use crate::sfm::{PhotoSamples, SfmBuilder};
use crate::vec3::V3;
use pointcloud::atomic;
use project::camera::metashape::Similarity;
use project::camera::{Camera, CameraModel, CameraSet, Intrinsics, SparsePoint};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// One photo of the set.
#[derive(Debug, Clone)]
pub struct Photo {
    /// File stem (`E_0001_p1`).
    pub stem: String,
    /// `'E'` or `'W'`.
    pub side: char,
    /// Position index along the side, from 1.
    pub position: u32,
    /// Pitch index, from 1.
    pub pitch: u32,
    /// The camera (image name `STEM.png`, world = UTM).
    pub camera: Camera,
}

/// The intrinsics of the configured camera at its configured size.
pub fn intrinsics(cfg: &CameraConfig) -> Result<Intrinsics> {
    if cfg.width == 0 || cfg.height == 0 || cfg.sensor_width_mm <= 0.0 || cfg.focal_mm <= 0.0 {
        return Err(Error::Config(format!(
            "cameras: width {}, height {}, sensor_width_mm {} and focal_mm {} must be positive",
            cfg.width, cfg.height, cfg.sensor_width_mm, cfg.focal_mm
        )));
    }
    let f = cfg.focal_mm / cfg.sensor_width_mm * f64::from(cfg.width);
    let (cx, cy) = (f64::from(cfg.width) / 2.0, f64::from(cfg.height) / 2.0);
    let [k1, k2] = cfg.radial_k;
    let (model, params) = if k1 == 0.0 && k2 == 0.0 {
        (CameraModel::SimplePinhole, vec![f, cx, cy])
    } else if k2 == 0.0 {
        (CameraModel::SimpleRadial, vec![f, cx, cy, k1])
    } else {
        (CameraModel::Radial, vec![f, cx, cy, k1, k2])
    };
    Intrinsics::new(model, params).map_err(|e| Error::Config(format!("cameras: {e}")))
}

/// Parses a side name `E` / `W` (case-insensitive).
pub fn parse_side(s: &str, what: &str) -> Result<char> {
    match s.trim().to_ascii_uppercase().as_str() {
        "E" => Ok('E'),
        "W" => Ok('W'),
        o => Err(Error::Config(format!(
            "{what}: side {o:?}, expected E or W"
        ))),
    }
}

/// Positions along the row, in walking order for `side` (East walks north, West south): every
/// `spacing` from the row's start to its end, extended by `run_in` [m].
pub fn positions_along(scene: &Scene, side: char, spacing: f64, run_in: f64) -> Result<Vec<f64>> {
    if spacing.is_nan() || spacing <= 0.0 {
        return Err(Error::Config(format!("spacing {spacing} m must be > 0")));
    }
    let [y0, y1] = scene.row_extent_y();
    let (a, b) = (y0 - run_in, y1 + run_in);
    let n = ((b - a) / spacing).floor() as usize + 1;
    // Centre the positions on the row.
    let start = a + ((b - a) - (n - 1) as f64 * spacing) / 2.0;
    let mut v: Vec<f64> = (0..n).map(|i| start + i as f64 * spacing).collect();
    if side == 'W' {
        v.reverse();
    }
    Ok(v)
}

/// The photo set of `scene` (East side first, then West; by position, then pitch).
pub fn photo_set(scene: &Scene) -> Result<Vec<Photo>> {
    let cfg = &scene.config.cameras;
    let intr = intrinsics(cfg)?;
    if cfg.pitches_deg.is_empty() {
        return Err(Error::Config("cameras.pitches_deg is empty".into()));
    }
    if let Some(p) = cfg
        .pitches_deg
        .iter()
        .find(|p| p.is_nan() || p.abs() >= 85.0)
    {
        return Err(Error::Config(format!(
            "cameras.pitches_deg: {p}° must lie within ±85°"
        )));
    }
    let mut out = Vec::new();
    for s in &cfg.sides {
        let side = parse_side(s, "cameras.sides")?;
        let sign = if side == 'E' { 1.0 } else { -1.0 };
        let ys = positions_along(scene, side, cfg.spacing_m, cfg.run_in_m)?;
        for (i, y) in ys.iter().enumerate() {
            for (k, p) in cfg.pitches_deg.iter().enumerate() {
                let stem = format!("{side}_{:04}_p{}", i + 1, k + 1);
                let eye = V3::new(sign * cfg.distance_from_row_m, *y, cfg.height_m);
                let pr = p.to_radians();
                let dir = V3::new(-sign * pr.cos(), 0.0, pr.sin());
                let camera = Camera::look_at(
                    format!("{stem}.png"),
                    cfg.width,
                    cfg.height,
                    intr.clone(),
                    scene.to_utm(eye),
                    scene.to_utm(eye + dir),
                    [0.0, 0.0, 1.0],
                )
                .map_err(|e| Error::Config(format!("camera {stem}: {e}")))?;
                out.push(Photo {
                    stem,
                    side,
                    position: i as u32 + 1,
                    pitch: k as u32 + 1,
                    camera,
                });
            }
        }
    }
    Ok(out)
}

/// Per-photo visibility of one fruit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FruitView {
    /// Photo index in the set.
    pub photo: u32,
    /// Fruit id.
    pub fruit: u32,
    /// Pixels where the fruit is the nearest surface.
    pub visible_px: u32,
    /// Pixels its sphere covers, whatever lies in front (the unoccluded footprint).
    pub footprint_px: u32,
}

impl FruitView {
    /// `visible / footprint`.
    pub fn share(&self) -> f64 {
        if self.footprint_px == 0 {
            0.0
        } else {
            f64::from(self.visible_px) / f64::from(self.footprint_px)
        }
    }
}

/// Counts of the photo set in the `--json` summary.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PhotoSummary {
    /// Photos written.
    pub photos: usize,
    /// Image size [pixels].
    pub resolution: [u32; 2],
    /// COLMAP model name and parameters.
    pub camera_model: String,
    /// Camera parameters (COLMAP order).
    pub camera_params: Vec<f64>,
    /// Fruits visible (≥ 1 pixel) in at least one photo.
    pub fruits_visible: usize,
    /// Fruits visible in at least 2 photos.
    pub fruits_visible_2: usize,
    /// Instances in the (erroneous) masks, by kind.
    pub detections_fruit: usize,
    /// Merged instances.
    pub detections_merged: usize,
    /// False blobs.
    pub detections_false_blob: usize,
    /// Visible fruit views missed by the segmenter.
    pub missed_views: usize,
    /// Points of the SfM-like cloud.
    pub sfm_points: usize,
    /// SfM points on fruit.
    pub sfm_fruit_points: usize,
    /// Pixel stride of the SfM samples.
    pub sfm_pixel_stride: usize,
    /// Render time [s] (all photos).
    pub render_s: f64,
    /// Masks only (`[simulate.cameras] masks_only`): no photos, no colour in the SfM cloud.
    pub masks_only: bool,
    /// Primary rays the renders traced (every pixel of every photo, or in masks-only mode
    /// those that may see a fruit; the rays traced later on demand not counted).
    pub primary_rays: u64,
}

#[derive(Serialize)]
struct SidecarDet<'a> {
    id: u16,
    score: f64,
    kind: DetectionKind,
    fruits: &'a [u32],
    pixels: u32,
}

/// Renders and writes the photo set (see the crate docs for the layout): photos, masks with
/// segmenter errors and their sidecars, error-free masks, camera files (COLMAP text and binary,
/// Metashape XML, Bundler), the SfM-like cloud. Returns the per-photo fruit visibility (for
/// `truth/visibility.csv`), the photo stems and the counts.
///
/// With `cameras.masks_only` the photos are rendered as labels only
/// ([`crate::render::render_labels`]): no `photos/`, and an SfM cloud without colour; the masks,
/// sidecars, truth masks, visibility, camera poses and SfM positions and labels are the same
/// bytes as the full render's.
pub fn write_photo_set(
    scene: &Scene,
    files: &mut Files,
    progress: &dyn Fn(&str, u64, u64),
) -> Result<(Vec<FruitView>, Vec<String>, PhotoSummary)> {
    let t0 = std::time::Instant::now();
    let cfg = &scene.config;
    let photos = photo_set(scene)?;
    let world = World::new(scene);
    let intr = intrinsics(&cfg.cameras)?;
    let dirs = Arc::new(pixel_directions(
        &intr,
        cfg.cameras.width,
        cfg.cameras.height,
    ));
    let f_px = intr.params[0];
    let masks_only = cfg.cameras.masks_only;
    let cones = masks_only.then(|| PixelCones::new(&dirs, cfg.cameras.width, cfg.cameras.height));
    let mut sfm = SfmBuilder::new(&cfg.sfm, f_px, cfg.cameras.distance_from_row_m)?;
    if masks_only {
        sfm = sfm.without_colour();
    }
    let mut views = Vec::new();
    let mut summary = PhotoSummary {
        photos: photos.len(),
        resolution: [cfg.cameras.width, cfg.cameras.height],
        camera_model: intr.model.name().to_string(),
        camera_params: intr.params.clone(),
        sfm_pixel_stride: sfm.stride(),
        masks_only,
        ..Default::default()
    };
    let n = photos.len() as u64;
    // Photos are processed in parallel batches (render, footprints, segmenter, PNG encoding,
    // SfM samples), then written and accumulated in photo order: the bytes do not depend on the
    // thread count. A batch holds a few photos so memory stays bounded at full resolution.
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut done = 0u64;
    for chunk in photos.chunks(batch) {
        progress("photos", done, n);
        let base = done as usize;
        let outs: Vec<Result<PhotoOut>> = chunk
            .par_iter()
            .enumerate()
            .map(|(k, ph)| {
                let c = cones.as_ref();
                process_photo(scene, &world, &dirs, c, &sfm, f_px, base + k, ph)
            })
            .collect();
        for out in outs {
            let out = out?;
            views.extend(out.views);
            for (rel, bytes) in &out.files {
                atomic::write_bytes(files.path(rel)?, bytes)?;
                files.done(rel);
            }
            summary.detections_fruit += out.counts[0];
            summary.detections_merged += out.counts[1];
            summary.detections_false_blob += out.counts[2];
            summary.missed_views += out.counts[3];
            summary.primary_rays += out.primary_rays;
            sfm.add_samples(out.sfm);
        }
        done += chunk.len() as u64;
    }
    progress("photos", n, n);
    summary.render_s = t0.elapsed().as_secs_f64();
    let mut per_fruit: BTreeMap<u32, usize> = BTreeMap::new();
    for v in &views {
        *per_fruit.entry(v.fruit).or_default() += 1;
    }
    summary.fruits_visible = per_fruit.len();
    summary.fruits_visible_2 = per_fruit.values().filter(|&&c| c >= 2).count();
    // The SfM-like cloud.
    let sc = &cfg.scene;
    let cloud = sfm.finish(cfg.seed, sc.utm_origin, sc.utm_zone);
    summary.sfm_points = cloud.len();
    summary.sfm_fruit_points = cloud
        .label
        .as_ref()
        .map_or(0, |l| l.iter().filter(|&&v| v >= 1).count());
    let rel = "sfm/cloud.ply";
    pointcloud::io::write(&files.path(rel)?, &cloud, Some(pointcloud::io::Format::Ply))?;
    files.done(rel);
    if cfg.sfm.write_txt {
        let rel = "sfm/cloud.txt";
        crate::sfm::write_txt(&files.path(rel)?, &cloud)?;
        files.done(rel);
    }
    // Camera files, with a sparse subsample of the cloud as their points.
    let step = (cloud.len() / 20_000).max(1);
    let rgb = cloud.rgb.as_deref().unwrap_or(&[]);
    let points: Vec<SparsePoint> = (0..cloud.len())
        .step_by(step)
        .enumerate()
        .map(|(k, i)| SparsePoint {
            id: k as u64 + 1,
            xyz: cloud.position(i),
            rgb: rgb.get(i).copied().unwrap_or([0; 3]),
            error: 0.0,
        })
        .collect();
    let set = CameraSet {
        cameras: photos.iter().map(|p| p.camera.clone()).collect(),
        points,
        skipped: Vec::new(),
    };
    write_camera_files(scene, &set, "cameras", files)?;
    let stems = photos.iter().map(|p| p.stem.clone()).collect();
    Ok((views, stems, summary))
}

/// What one photo produced, before it is written.
struct PhotoOut {
    views: Vec<FruitView>,
    /// `(relative path, bytes)` in writing order.
    files: Vec<(String, Vec<u8>)>,
    /// Fruit, merged and false-blob instances, missed views.
    counts: [usize; 4],
    sfm: PhotoSamples,
    primary_rays: u64,
}

/// Renders photo `i` and prepares everything it writes (pure: photos run in parallel); with
/// `cones` (masks-only mode) as labels only.
#[allow(clippy::too_many_arguments)]
fn process_photo(
    scene: &Scene,
    world: &World,
    dirs: &Arc<Vec<[f32; 3]>>,
    cones: Option<&PixelCones>,
    sfm: &SfmBuilder,
    f_px: f64,
    i: usize,
    ph: &Photo,
) -> Result<PhotoOut> {
    let cfg = &scene.config;
    let view = View::new(scene, ph.camera.clone(), dirs.clone())?;
    let r = match cones {
        Some(c) => render_labels(world, &view, c)?,
        None => render(world, &view, Stream::Camera, i as u64),
    };
    let primary_rays = r.object.iter().filter(|&&o| o != UNTRACED).count() as u64;
    let foot = fruit_footprints(world, &view);
    let vis = label_areas(&r.fruit);
    let fm: BTreeMap<u32, u32> = foot.iter().copied().collect();
    let views = vis
        .iter()
        .map(|&(id, px)| FruitView {
            photo: i as u32,
            fruit: id,
            visible_px: px,
            footprint_px: fm.get(&id).copied().unwrap_or(px).max(px),
        })
        .collect();
    let (w, h) = (r.width, r.height);
    let mut files = Vec::with_capacity(4);
    if !r.labels_only() {
        let rel = format!("photos/{}.png", ph.stem);
        let png = png_rgb8(&r.rgb, w, h).map_err(|e| Error::Image(rel.clone(), e))?;
        files.push((rel, png));
    }
    let rel = format!("truth/masks/{}.png", ph.stem);
    let png = png_gray16(&r.fruit, w, h).map_err(|e| Error::Image(rel.clone(), e))?;
    files.push((rel, png));
    let mut rng = stream(cfg.seed, Stream::Segmenter, i as u64, 0);
    let seg = segment(world, &view, &r, &foot, f_px, &cfg.segmenter, &mut rng);
    let rel = format!("masks/{}.png", ph.stem);
    let png = png_gray16(&seg.labels, w, h).map_err(|e| Error::Image(rel.clone(), e))?;
    files.push((rel, png));
    let dets: Vec<SidecarDet> = seg
        .detections
        .iter()
        .map(|d| SidecarDet {
            id: d.id,
            score: (d.score * 1e4).round() / 1e4,
            kind: d.kind,
            fruits: &d.fruits,
            pixels: d.pixels,
        })
        .collect();
    let json = serde_json::to_vec(&serde_json::json!({
        "image": ph.camera.image_name,
        "detections": dets,
        "missed": seg.missed,
    }))
    .map_err(|e| Error::Config(e.to_string()))?;
    files.push((format!("masks/{}.json", ph.stem), json));
    let mut counts = [0usize; 4];
    for d in &seg.detections {
        match d.kind {
            DetectionKind::Fruit => counts[0] += 1,
            DetectionKind::Merged => counts[1] += 1,
            DetectionKind::FalseBlob => counts[2] += 1,
        }
    }
    counts[3] = seg.missed.len();
    let samples = sfm.photo_samples(world, &view, &r);
    Ok(PhotoOut {
        views,
        files,
        counts,
        sfm: samples,
        primary_rays,
    })
}

/// Writes `set` under `dir`: `colmap/{cameras,images,points3D}.txt`, `colmap_bin/*.bin`,
/// `metashape.xml` (chunk = the scene's local frame, `world = chunk + utm_origin`),
/// `bundler.out` + `bundler_list.txt` — all through `project::camera`'s writers.
pub fn write_camera_files(
    scene: &Scene,
    set: &CameraSet,
    dir: &str,
    files: &mut Files,
) -> Result<()> {
    let colmap = files.path(&format!("{dir}/colmap/cameras.txt"))?;
    project::camera::colmap::write_text(colmap.parent().expect("dir"), set)?;
    for f in ["cameras.txt", "images.txt", "points3D.txt"] {
        files.done(&format!("{dir}/colmap/{f}"));
    }
    let bin = files.path(&format!("{dir}/colmap_bin/cameras.bin"))?;
    project::camera::colmap::write_binary(bin.parent().expect("dir"), set)?;
    for f in ["cameras.bin", "images.bin", "points3D.bin"] {
        files.done(&format!("{dir}/colmap_bin/{f}"));
    }
    let rel = format!("{dir}/metashape.xml");
    let chunk = Similarity {
        translation: scene.config.scene.utm_origin,
        ..Default::default()
    };
    project::camera::metashape::write_xml(&files.path(&rel)?, &set.cameras, &chunk)?;
    files.done(&rel);
    let out = format!("{dir}/bundler.out");
    let list = format!("{dir}/bundler_list.txt");
    project::camera::bundler::write_out(
        &files.path(&out)?,
        &files.path(&list)?,
        &set.cameras,
        &set.points,
    )?;
    files.done(&out);
    files.done(&list);
    Ok(())
}
