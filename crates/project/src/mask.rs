//! Instance masks of the 2D detector (Mask R-CNN in P7), one per photo.
//!
//! An [`InstanceMask`] is a label image (`0` = background, `1..` = instance id) plus a score per
//! instance. Sources ([`MaskSource`]):
//! - a directory of 8- or 16-bit grayscale PNG label images, matched to the cameras' image names by
//!   file stem, each with an optional sidecar `STEM.json` `{"detections": [{"id": 1, "score":
//!   0.97}, ...]}` (instances missing from the sidecar, or without one, score 1.0);
//! - a COCO instance JSON (`images`, `annotations` with polygon or RLE `segmentation`, optional
//!   `score` as in detection results): instance ids are the annotations of an image in file order,
//!   from 1;
//! - VIA (VGG Image Annotator) region files, CSV or JSON (VIA 1 and 2, with or without the
//!   `_via_img_metadata` wrapper), as in Fuji-SfM (P3): polygon, rect, circle and ellipse regions;
//!   an optional numeric `score` region attribute.
//!
//! Polygons are rasterised by the even–odd rule at pixel centres (`(col + 0.5, row + 0.5)` inside
//! the polygon, COLMAP's pixel convention); a later instance overwrites an earlier one where they
//! overlap. COCO RLE is column-major run lengths starting with background, either as a list or in
//! COCO's compressed string form.
//!
//! The score threshold (P7: masks with confidence > 0.5 feed the 3D step; reference code ≥ 0.95)
//! is applied by the projection, not here.

use crate::camera::image_stem;
use crate::error::{Error, Location, Result};
use crate::run_mask::{RunMask, png_size, read_png_runs};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// A label image with per-instance scores.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceMask {
    /// Width [pixels].
    pub width: u32,
    /// Height [pixels].
    pub height: u32,
    /// Row-major labels, `0` background.
    pub labels: Vec<u16>,
    /// Score of each instance id that has one (others score 1.0).
    pub scores: BTreeMap<u16, f64>,
}

impl InstanceMask {
    /// An empty (all background) mask.
    pub fn new(width: u32, height: u32) -> Self {
        InstanceMask {
            width,
            height,
            labels: vec![0; width as usize * height as usize],
            scores: BTreeMap::new(),
        }
    }

    /// The label at pixel `(col, row)`.
    #[inline]
    pub fn get(&self, col: u32, row: u32) -> u16 {
        self.labels[row as usize * self.width as usize + col as usize]
    }

    /// The score of instance `id` (1.0 when none was given).
    pub fn score(&self, id: u16) -> f64 {
        self.scores.get(&id).copied().unwrap_or(1.0)
    }

    /// The largest instance id present (0 when empty).
    pub fn max_label(&self) -> u16 {
        self.labels.iter().copied().max().unwrap_or(0)
    }

    /// Per-label scores as a dense table `0..=max_label` (index 0 unused).
    pub fn score_table(&self) -> Vec<f64> {
        let m = self.max_label() as usize;
        (0..=m).map(|i| self.score(i as u16)).collect()
    }

    /// Paints a polygon (pixel coordinates, COLMAP convention) with `id` by the even–odd rule at
    /// pixel centres.
    pub fn fill_polygon(&mut self, xs: &[f64], ys: &[f64], id: u16) {
        let n = xs.len().min(ys.len());
        if n < 3 {
            return;
        }
        let (ymin, ymax) = ys[..n]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
                (a.min(y), b.max(y))
            });
        if !(ymin.is_finite() && ymax.is_finite()) {
            return;
        }
        let r0 = ((ymin - 0.5).ceil().max(0.0)) as i64;
        let r1 = ((ymax - 0.5).floor()).min(self.height as f64 - 1.0) as i64;
        let mut xing = Vec::new();
        for row in r0..=r1 {
            let yc = row as f64 + 0.5;
            xing.clear();
            for i in 0..n {
                let j = (i + 1) % n;
                let (y0, y1) = (ys[i], ys[j]);
                if (y0 <= yc && yc < y1) || (y1 <= yc && yc < y0) {
                    xing.push(xs[i] + (yc - y0) / (y1 - y0) * (xs[j] - xs[i]));
                }
            }
            xing.sort_by(f64::total_cmp);
            for pair in xing.chunks_exact(2) {
                let c0 = (pair[0] - 0.5).ceil().max(0.0) as i64;
                let c1 = ((pair[1] - 0.5).ceil() as i64).min(self.width as i64);
                for col in c0..c1 {
                    self.labels[row as usize * self.width as usize + col as usize] = id;
                }
            }
        }
    }

    /// Paints a column-major run-length encoding (COCO RLE: background run first) with `id`.
    pub fn fill_rle(&mut self, counts: &[u64], id: u16) -> std::result::Result<(), String> {
        let total: u64 = counts.iter().sum();
        let n = self.width as u64 * self.height as u64;
        if total != n {
            return Err(format!(
                "RLE counts summing to {n} ({}×{}), found {total}",
                self.width, self.height
            ));
        }
        let h = self.height as u64;
        let mut pos = 0u64;
        for (k, &c) in counts.iter().enumerate() {
            if k % 2 == 1 {
                for q in pos..pos + c {
                    let (col, row) = (q / h, q % h);
                    self.labels[(row * self.width as u64 + col) as usize] = id;
                }
            }
            pos += c;
        }
        Ok(())
    }
}

/// Decodes COCO's compressed RLE string (pycocotools `rleFrString`).
pub fn rle_from_string(s: &str) -> std::result::Result<Vec<u64>, String> {
    let b = s.as_bytes();
    let mut cnts: Vec<i64> = Vec::new();
    let mut p = 0;
    while p < b.len() {
        let mut x: i64 = 0;
        let mut k = 0;
        loop {
            if p >= b.len() {
                return Err("a complete RLE string, found a truncated run".into());
            }
            // At most 12 characters (60 bits) per run: a 13th would shift the sign extension
            // below past the i64 (fuzz masks_coco/crash-2f3b…: `attempt to shift left with
            // overflow`); no image needs runs of 2^60 pixels.
            if k == 12 {
                return Err(format!(
                    "RLE runs of at most 12 characters (below 2^60), found a longer run at character {p}"
                ));
            }
            let c = b[p] as i64 - 48;
            if !(0..64).contains(&c) {
                return Err(format!(
                    "RLE characters in '0'..'o', found {:?}",
                    b[p] as char
                ));
            }
            x |= (c & 0x1f) << (5 * k);
            let more = c & 0x20 != 0;
            p += 1;
            k += 1;
            if !more {
                if c & 0x10 != 0 {
                    x |= -1i64 << (5 * k);
                }
                break;
            }
        }
        // Runs after the second are stored as differences to the run two before.
        if cnts.len() > 2 {
            x = x.checked_add(cnts[cnts.len() - 2]).ok_or_else(|| {
                format!("RLE runs below 2^63, found one overflowing at character {p}")
            })?;
        }
        cnts.push(x);
    }
    cnts.into_iter()
        .map(|c| u64::try_from(c).map_err(|_| format!("non-negative RLE runs, found {c}")))
        .collect()
}

/// Reads an 8- or 16-bit grayscale PNG label image and its sidecar `STEM.json` if present.
pub fn read_png(path: &Path) -> Result<InstanceMask> {
    let img = image::ImageReader::open(path)
        .map_err(|e| Error::io(path, e))?
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?
        .decode()
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            source: e,
        })?;
    let (width, height) = (img.width(), img.height());
    let labels: Vec<u16> = match img {
        image::DynamicImage::ImageLuma8(b) => b.into_raw().into_iter().map(u16::from).collect(),
        image::DynamicImage::ImageLuma16(b) => b.into_raw(),
        other => {
            return Err(Error::format(
                path,
                Location::None,
                "an 8- or 16-bit grayscale label image (0 = background)",
                format!("{:?}", other.color()),
            ));
        }
    };
    let mut m = InstanceMask {
        width,
        height,
        labels,
        scores: BTreeMap::new(),
    };
    let side = path.with_extension("json");
    if side.exists() {
        m.scores = read_sidecar(&side)?;
    }
    Ok(m)
}

/// Reads a sidecar `{"detections": [{"id": 1, "score": 0.97}, ...]}`.
pub fn read_sidecar(path: &Path) -> Result<BTreeMap<u16, f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::format(path, Location::Line(e.line() as u64), "JSON", e.to_string()))?;
    let dets = v
        .get("detections")
        .and_then(Value::as_array)
        .ok_or_else(|| {
            Error::format(
                path,
                Location::None,
                "a {\"detections\": [...]} object",
                "no detections array",
            )
        })?;
    let mut out = BTreeMap::new();
    for (i, d) in dets.iter().enumerate() {
        let id = d
            .get("id")
            .and_then(Value::as_u64)
            .filter(|&v| (1..=65535).contains(&v));
        let score = d
            .get("score")
            .and_then(Value::as_f64)
            .filter(|s| s.is_finite());
        match (id, score) {
            (Some(id), Some(s)) => {
                out.insert(id as u16, s);
            }
            _ => {
                return Err(Error::format(
                    path,
                    Location::None,
                    format!(
                        "detections[{i}] with an integer \"id\" in 1..65535 and a finite \"score\""
                    ),
                    d.to_string(),
                ));
            }
        }
    }
    Ok(out)
}

/// Writes a label image as a 16-bit (or 8-bit when every label fits) grayscale PNG, and the
/// sidecar `STEM.json` with the scores, atomically.
pub fn write_png(path: &Path, mask: &InstanceMask) -> Result<()> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    );
    let res = if mask.max_label() <= 255 {
        let raw: Vec<u8> = mask.labels.iter().map(|&v| v as u8).collect();
        enc.write_image(&raw, mask.width, mask.height, image::ExtendedColorType::L8)
    } else {
        let raw: Vec<u8> = mask.labels.iter().flat_map(|v| v.to_ne_bytes()).collect(); // the encoder writes big-endian
        enc.write_image(&raw, mask.width, mask.height, image::ExtendedColorType::L16)
    };
    res.map_err(|e| Error::Image {
        path: path.to_path_buf(),
        source: e,
    })?;
    pointcloud::atomic::write_bytes(path, &bytes)?;
    let dets: Vec<Value> = mask
        .scores
        .iter()
        .map(|(id, s)| serde_json::json!({"id": id, "score": s}))
        .collect();
    let side = serde_json::to_vec(&serde_json::json!({ "detections": dets })).unwrap();
    pointcloud::atomic::write_bytes(path.with_extension("json"), &side)?;
    Ok(())
}

/// Where the masks of a photo set come from.
pub trait MaskSource: Sync {
    /// Stems of every photo that has a mask, sorted.
    fn stems(&self) -> Vec<String>;
    /// The mask of the photo with file stem `stem`, for an image of `width × height`
    /// (`Ok(None)` when there is none; an error when the mask's size differs).
    fn load(&self, stem: &str, width: u32, height: u32) -> Result<Option<InstanceMask>>;
    /// The image size of `stem` when the source knows it without the camera (PNG dimensions,
    /// COCO image sizes) — how Bundler cameras, which store none, get theirs.
    fn size(&self, _stem: &str) -> Option<(u32, u32)> {
        None
    }
    /// The mask of `stem` as run-length rows ([`crate::run_mask`]), what the projection reads;
    /// same contract as [`MaskSource::load`]. Sources that can decode straight to runs override it.
    fn load_runs(&self, stem: &str, width: u32, height: u32) -> Result<Option<RunMask>> {
        Ok(self
            .load(stem, width, height)?
            .map(|m| RunMask::from_mask(&m)))
    }
}

fn size_check(path: &Path, m: &InstanceMask, width: u32, height: u32) -> Result<()> {
    if (m.width, m.height) != (width, height) {
        return Err(Error::Invalid(format!(
            "{}: mask is {}×{} but its camera's image is {width}×{height}",
            path.display(),
            m.width,
            m.height
        )));
    }
    Ok(())
}

/// A directory of PNG label images (+ sidecars), by file stem.
#[derive(Debug, Clone)]
pub struct PngDir {
    files: BTreeMap<String, PathBuf>,
}

impl PngDir {
    /// Lists the `*.png` files of `dir`.
    pub fn open(dir: &Path) -> Result<Self> {
        let mut files = BTreeMap::new();
        for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
            let e = e.map_err(|e| Error::io(dir, e))?;
            let p = e.path();
            if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")) {
                let stem = image_stem(&p.to_string_lossy()).to_string();
                files.insert(stem, p);
            }
        }
        Ok(PngDir { files })
    }
}

impl MaskSource for PngDir {
    fn stems(&self) -> Vec<String> {
        self.files.keys().cloned().collect()
    }
    fn size(&self, stem: &str) -> Option<(u32, u32)> {
        image::image_dimensions(self.files.get(stem)?).ok()
    }
    fn load(&self, stem: &str, width: u32, height: u32) -> Result<Option<InstanceMask>> {
        let Some(p) = self.files.get(stem) else {
            return Ok(None);
        };
        let (w, h) = image::image_dimensions(p).map_err(|e| Error::Image {
            path: p.clone(),
            source: e,
        })?;
        if (w, h) != (width, height) {
            return Err(Error::Invalid(format!(
                "{}: mask is {w}×{h} but its camera's image is {width}×{height}",
                p.display()
            )));
        }
        let m = read_png(p)?;
        size_check(p, &m, width, height)?;
        Ok(Some(m))
    }
    fn load_runs(&self, stem: &str, width: u32, height: u32) -> Result<Option<RunMask>> {
        let Some(p) = self.files.get(stem) else {
            return Ok(None);
        };
        let (w, h) = png_size(p)?;
        if (w, h) != (width, height) {
            return Err(Error::Invalid(format!(
                "{}: mask is {w}×{h} but its camera's image is {width}×{height}",
                p.display()
            )));
        }
        Ok(Some(read_png_runs(p)?))
    }
}

/// One region of a polygon-style annotation.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Polygon vertices (pixel coordinates).
    Polygon(Vec<f64>, Vec<f64>),
    /// A COCO RLE (column-major counts) of an image of the given `(height, width)`.
    Rle(u32, u32, Vec<u64>),
}

/// An instance from a COCO or VIA file: its shapes (unioned) and score.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// The shapes painted with this instance's id.
    pub shapes: Vec<Shape>,
    /// Detector confidence (1.0 when the file has none).
    pub score: f64,
}

/// The regions of one image and its size when the file gives it.
pub type ImageRegions = (Option<(u32, u32)>, Vec<Region>);

/// Masks given as polygons/RLE per image (COCO or VIA), rasterised on demand.
#[derive(Debug, Clone, Default)]
pub struct RegionMasks {
    /// The file they came from.
    pub path: PathBuf,
    /// Regions per image stem, in file order; image sizes when the file gives them.
    pub images: BTreeMap<String, ImageRegions>,
}

impl RegionMasks {
    /// Rasterises the regions of `stem` into a label image (instance ids 1.. in file order).
    pub fn rasterize(&self, stem: &str, width: u32, height: u32) -> Result<Option<InstanceMask>> {
        let Some((size, regions)) = self.images.get(stem) else {
            return Ok(None);
        };
        if let Some((w, h)) = size
            && (*w, *h) != (width, height)
        {
            return Err(Error::Invalid(format!(
                "{}: image {stem:?} is {w}×{h} in the annotation file but its camera's image is {width}×{height}",
                self.path.display()
            )));
        }
        if regions.len() > 65535 {
            return Err(Error::Invalid(format!(
                "{}: image {stem:?} has more than 65535 instances",
                self.path.display()
            )));
        }
        let mut m = InstanceMask::new(width, height);
        for (k, r) in regions.iter().enumerate() {
            let id = k as u16 + 1;
            for s in &r.shapes {
                match s {
                    Shape::Polygon(xs, ys) => m.fill_polygon(xs, ys, id),
                    Shape::Rle(h, w, counts) => {
                        if (*w, *h) != (width, height) {
                            return Err(Error::Invalid(format!(
                                "{}: RLE of {stem:?} is {w}×{h} but its camera's image is {width}×{height}",
                                self.path.display()
                            )));
                        }
                        m.fill_rle(counts, id).map_err(|e| {
                            Error::format(
                                &self.path,
                                Location::None,
                                e,
                                format!("image {stem:?} instance {id}"),
                            )
                        })?;
                    }
                }
            }
            m.scores.insert(id, r.score);
        }
        Ok(Some(m))
    }

    /// Reads a COCO instance JSON (ground truth or detection results with `score`).
    pub fn read_coco(path: &Path) -> Result<Self> {
        let v = read_json(path)?;
        let fmt = |what: &str, found: String| {
            Error::format(path, Location::None, what.to_string(), found)
        };
        let imgs = v
            .get("images")
            .and_then(Value::as_array)
            .ok_or_else(|| fmt("a COCO \"images\" array", "none".into()))?;
        let anns = v
            .get("annotations")
            .and_then(Value::as_array)
            .ok_or_else(|| fmt("a COCO \"annotations\" array", "none".into()))?;
        let mut by_id: HashMap<u64, String> = HashMap::new();
        let mut out = RegionMasks {
            path: path.to_path_buf(),
            images: BTreeMap::new(),
        };
        for (i, im) in imgs.iter().enumerate() {
            let id = im
                .get("id")
                .and_then(Value::as_u64)
                .ok_or_else(|| fmt(&format!("images[{i}].id (integer)"), im.to_string()))?;
            let name = im
                .get("file_name")
                .and_then(Value::as_str)
                .ok_or_else(|| fmt(&format!("images[{i}].file_name"), im.to_string()))?;
            let w = im.get("width").and_then(Value::as_u64).map(|v| v as u32);
            let h = im.get("height").and_then(Value::as_u64).map(|v| v as u32);
            let stem = image_stem(name).to_string();
            by_id.insert(id, stem.clone());
            out.images.insert(stem, (w.zip(h), Vec::new()));
        }
        for (i, a) in anns.iter().enumerate() {
            let iid = a.get("image_id").and_then(Value::as_u64).ok_or_else(|| {
                fmt(
                    &format!("annotations[{i}].image_id (integer)"),
                    "none".into(),
                )
            })?;
            let stem = by_id.get(&iid).ok_or_else(|| {
                fmt(
                    &format!("annotations[{i}].image_id listed in \"images\""),
                    iid.to_string(),
                )
            })?;
            let seg = a
                .get("segmentation")
                .ok_or_else(|| fmt(&format!("annotations[{i}].segmentation"), "none".into()))?;
            let mut shapes = Vec::new();
            match seg {
                Value::Array(polys) => {
                    for p in polys {
                        let c: Vec<f64> = p
                            .as_array()
                            .map(|a| a.iter().filter_map(Value::as_f64).collect())
                            .unwrap_or_default();
                        if c.len() < 6 || !c.len().is_multiple_of(2) {
                            return Err(fmt(
                                &format!(
                                    "annotations[{i}].segmentation polygons of ≥ 3 (x, y) pairs"
                                ),
                                p.to_string(),
                            ));
                        }
                        let xs = c.iter().step_by(2).copied().collect();
                        let ys = c.iter().skip(1).step_by(2).copied().collect();
                        shapes.push(Shape::Polygon(xs, ys));
                    }
                }
                Value::Object(o) => {
                    let size: Vec<u64> = o
                        .get("size")
                        .and_then(Value::as_array)
                        .map(|a| a.iter().filter_map(Value::as_u64).collect())
                        .unwrap_or_default();
                    if size.len() != 2 {
                        return Err(fmt(
                            &format!("annotations[{i}].segmentation.size [height, width]"),
                            seg.to_string(),
                        ));
                    }
                    let counts = match o.get("counts") {
                        Some(Value::String(s)) => rle_from_string(s).map_err(|e| {
                            fmt(
                                &format!("annotations[{i}].segmentation.counts: {e}"),
                                s.chars().take(40).collect(),
                            )
                        })?,
                        Some(Value::Array(c)) => c
                            .iter()
                            .map(|v| {
                                v.as_u64().ok_or_else(|| {
                                    fmt(
                                        &format!("annotations[{i}].segmentation.counts integers"),
                                        v.to_string(),
                                    )
                                })
                            })
                            .collect::<Result<_>>()?,
                        _ => {
                            return Err(fmt(
                                &format!("annotations[{i}].segmentation.counts"),
                                "none".into(),
                            ));
                        }
                    };
                    shapes.push(Shape::Rle(size[0] as u32, size[1] as u32, counts));
                }
                other => {
                    return Err(fmt(
                        &format!("annotations[{i}].segmentation as polygons or RLE"),
                        other.to_string(),
                    ));
                }
            }
            let score = a.get("score").and_then(Value::as_f64).unwrap_or(1.0);
            out.images
                .get_mut(stem)
                .unwrap()
                .1
                .push(Region { shapes, score });
        }
        Ok(out)
    }

    /// Reads VIA region annotations (CSV export, or VIA 1/2 JSON).
    pub fn read_via(path: &Path) -> Result<Self> {
        let is_csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let mut out = RegionMasks {
            path: path.to_path_buf(),
            images: BTreeMap::new(),
        };
        if is_csv {
            let mut rdr = csv::ReaderBuilder::new()
                .has_headers(true)
                .flexible(true)
                .from_path(path)
                .map_err(|e| {
                    Error::format(path, Location::None, "a VIA CSV file", e.to_string())
                })?;
            let headers = rdr
                .headers()
                .map_err(|e| {
                    Error::format(path, Location::Line(1), "a VIA CSV header", e.to_string())
                })?
                .clone();
            let col = |name: &str| {
                headers
                    .iter()
                    .position(|h| h.trim_start_matches('#') == name)
            };
            let (Some(cf), Some(cs)) = (col("filename"), col("region_shape_attributes")) else {
                return Err(Error::format(
                    path,
                    Location::Line(1),
                    "VIA CSV columns filename and region_shape_attributes",
                    headers.iter().collect::<Vec<_>>().join(","),
                ));
            };
            let ca = col("region_attributes");
            for (i, rec) in rdr.records().enumerate() {
                let line = i as u64 + 2;
                let rec = rec.map_err(|e| {
                    Error::format(path, Location::Line(line), "a VIA CSV row", e.to_string())
                })?;
                let name = rec.get(cf).unwrap_or("");
                let entry = out
                    .images
                    .entry(image_stem(name).to_string())
                    .or_insert((None, Vec::new()));
                let shape_s = rec.get(cs).unwrap_or("{}");
                let shape: Value = serde_json::from_str(shape_s).map_err(|e| {
                    Error::format(
                        path,
                        Location::Line(line),
                        "JSON region_shape_attributes",
                        e.to_string(),
                    )
                })?;
                if shape.as_object().is_none_or(|o| o.is_empty()) {
                    continue; // an image without regions
                }
                let attrs: Value = ca
                    .and_then(|c| rec.get(c))
                    .and_then(|s| serde_json::from_str(s).ok())
                    .unwrap_or(Value::Null);
                let region = via_region(&shape, &attrs).map_err(|e| {
                    Error::format(path, Location::Line(line), e, shape_s.to_string())
                })?;
                entry.1.push(region);
            }
        } else {
            let mut v = read_json(path)?;
            if let Some(m) = v.get_mut("_via_img_metadata") {
                v = m.take();
            }
            let obj = v.as_object().ok_or_else(|| {
                Error::format(
                    path,
                    Location::None,
                    "a VIA JSON object keyed by image",
                    "another JSON value",
                )
            })?;
            for (key, img) in obj {
                let name = img.get("filename").and_then(Value::as_str).unwrap_or(key);
                let entry = out
                    .images
                    .entry(image_stem(name).to_string())
                    .or_insert((None, Vec::new()));
                let regions: Vec<&Value> = match img.get("regions") {
                    Some(Value::Array(a)) => a.iter().collect(),
                    Some(Value::Object(o)) => o.values().collect(),
                    _ => Vec::new(),
                };
                for r in regions {
                    let shape = r.get("shape_attributes").cloned().unwrap_or(Value::Null);
                    let attrs = r.get("region_attributes").cloned().unwrap_or(Value::Null);
                    let region = via_region(&shape, &attrs).map_err(|e| {
                        Error::format(
                            path,
                            Location::None,
                            format!("{key}: {e}"),
                            shape.to_string(),
                        )
                    })?;
                    entry.1.push(region);
                }
            }
        }
        Ok(out)
    }
}

fn via_region(shape: &Value, attrs: &Value) -> std::result::Result<Region, String> {
    let num = |k: &str| {
        shape
            .get(k)
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("a numeric {k:?} in the region"))
    };
    let name = shape.get("name").and_then(Value::as_str).unwrap_or("");
    let shapes = match name {
        "polygon" | "polyline" => {
            let arr = |k: &str| -> std::result::Result<Vec<f64>, String> {
                shape
                    .get(k)
                    .and_then(Value::as_array)
                    .map(|a| a.iter().filter_map(Value::as_f64).collect())
                    .ok_or_else(|| format!("an {k:?} array"))
            };
            let (xs, ys) = (arr("all_points_x")?, arr("all_points_y")?);
            if xs.len() != ys.len() || xs.len() < 3 {
                return Err("polygon with ≥ 3 points and as many x as y".into());
            }
            vec![Shape::Polygon(xs, ys)]
        }
        "rect" => {
            let (x, y, w, h) = (num("x")?, num("y")?, num("width")?, num("height")?);
            vec![Shape::Polygon(
                vec![x, x + w, x + w, x],
                vec![y, y, y + h, y + h],
            )]
        }
        "circle" | "ellipse" => {
            let (cx, cy) = (num("cx")?, num("cy")?);
            let (rx, ry, th) = if name == "circle" {
                let r = num("r")?;
                (r, r, 0.0)
            } else {
                (
                    num("rx")?,
                    num("ry")?,
                    shape.get("theta").and_then(Value::as_f64).unwrap_or(0.0),
                )
            };
            let n = 64;
            let (mut xs, mut ys) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for k in 0..n {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                let (ex, ey) = (rx * a.cos(), ry * a.sin());
                xs.push(cx + ex * th.cos() - ey * th.sin());
                ys.push(cy + ex * th.sin() + ey * th.cos());
            }
            vec![Shape::Polygon(xs, ys)]
        }
        other => {
            return Err(format!(
                "a polygon, rect, circle or ellipse region, found {other:?}"
            ));
        }
    };
    let score = match attrs.get("score") {
        Some(Value::Number(n)) => n.as_f64().unwrap_or(1.0),
        Some(Value::String(s)) => s.parse().unwrap_or(1.0),
        _ => 1.0,
    };
    Ok(Region { shapes, score })
}

fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| Error::format(path, Location::Line(e.line() as u64), "JSON", e.to_string()))
}

impl MaskSource for RegionMasks {
    fn stems(&self) -> Vec<String> {
        self.images.keys().cloned().collect()
    }
    fn size(&self, stem: &str) -> Option<(u32, u32)> {
        self.images.get(stem)?.0
    }
    fn load(&self, stem: &str, width: u32, height: u32) -> Result<Option<InstanceMask>> {
        self.rasterize(stem, width, height)
    }
}

/// Masks held in memory (or generated), by stem.
#[derive(Debug, Clone, Default)]
pub struct MemoryMasks {
    /// The masks.
    pub masks: BTreeMap<String, InstanceMask>,
}

impl MaskSource for MemoryMasks {
    fn stems(&self) -> Vec<String> {
        self.masks.keys().cloned().collect()
    }
    fn size(&self, stem: &str) -> Option<(u32, u32)> {
        self.masks.get(stem).map(|m| (m.width, m.height))
    }
    fn load(&self, stem: &str, width: u32, height: u32) -> Result<Option<InstanceMask>> {
        match self.masks.get(stem) {
            None => Ok(None),
            Some(m) => {
                size_check(Path::new(stem), m, width, height)?;
                Ok(Some(m.clone()))
            }
        }
    }
}

/// Opens masks at `path`: a directory of PNG label images, a COCO JSON (has `annotations`), a VIA
/// JSON, or a VIA CSV.
pub fn open(path: &Path) -> Result<Box<dyn MaskSource>> {
    if path.is_dir() {
        return Ok(Box::new(PngDir::open(path)?));
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "csv" => Ok(Box::new(RegionMasks::read_via(path)?)),
        "json" => {
            let v = read_json(path)?;
            if v.get("annotations").is_some() && v.get("images").is_some() {
                Ok(Box::new(RegionMasks::read_coco(path)?))
            } else {
                Ok(Box::new(RegionMasks::read_via(path)?))
            }
        }
        _ => Err(Error::unsupported(
            path,
            "masks must be a directory of PNG label images, a COCO JSON, or a VIA CSV/JSON",
        )),
    }
}
