//! Out-of-core detection: [`pipeline::detect`] on cloud files of any size, holding only the
//! points that pass the reflectance threshold.
//!
//! The threshold (P4 step 1) is a per-point test, so it runs while the input files stream past in
//! chunks ([`pointcloud::io::CloudReader`]); only the points that pass are kept (3.7 % of a
//! simulated orchard row at R ≥ 60 %), each with its index in the merged input, and the rest of
//! the pipeline runs on them. Because every later stage sees exactly the points, positions and
//! order it would see in the merged cloud, the result equals [`pipeline::detect`] on the files
//! merged by [`PointCloud::concat`] (pass ids 0, 1, … when there are several): the same
//! detections with the same point indices, and the same summary counts. [`write_labelled`] then
//! streams the inputs a second time to write the merged cloud with its `cluster_id` and
//! `detection_id` columns, byte-identical to writing the merged cloud in one piece.
//!
//! Memory: one chunk of input plus the kept points (and, for the labelled cloud, one chunk of
//! output and up to three chunks of input decoded ahead by a second thread); no stage holds a neighbour matrix (SOR and DBSCAN query a k-d tree / grid per point).

use crate::filter::{FilterConfig, ReflectanceHistogram, ThresholdMode, reflectance_mask};
use crate::pipeline::{self, DetectConfig, DetectOutput};
use crate::svm::Models;
use crate::{Error, Result};
use pointcloud::PointCloud;
use pointcloud::io::{self, CloudReader, WriteOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Points read per chunk by default (about 3 MB of chunk for x y z + reflectance + time).
pub const CHUNK_POINTS: usize = 1 << 16;

/// The points of a set of cloud files that passed the reflectance threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Prefiltered {
    /// The files, in merge order.
    pub paths: Vec<PathBuf>,
    /// The kept points, merged as [`PointCloud::concat`] merges the files (first file's origin;
    /// pass ids 0, 1, … when there are several files).
    pub cloud: PointCloud,
    /// Index in the merged input of each point of `cloud` (ascending).
    pub index: Vec<u32>,
    /// Points per file.
    pub file_points: Vec<u64>,
    /// Seconds spent reading and thresholding.
    pub seconds: f64,
    /// Reflectance histogram of every input point (adaptive threshold only; empty otherwise).
    pub histogram: ReflectanceHistogram,
}

impl Prefiltered {
    /// Points in all files.
    pub fn n_input(&self) -> u64 {
        self.file_points.iter().sum()
    }
}

fn open(path: &Path) -> Result<Box<dyn CloudReader>> {
    Ok(io::open_reader(path, None)?)
}

fn in_file(path: &Path, e: pointcloud::Error) -> Error {
    Error::Parameter(format!("{}: {e}", path.display()))
}

/// Reads `paths` chunk by chunk (`chunk_points` per chunk), keeping the points that pass
/// `filter`; calls `progress(points_read)` after every chunk.
pub fn prefilter(
    paths: &[PathBuf],
    filter: &FilterConfig,
    chunk_points: usize,
    mut progress: impl FnMut(u64),
) -> Result<Prefiltered> {
    let t = Instant::now();
    let chunk_points = chunk_points.max(1);
    // An adaptive threshold is known only once every point was seen: keep what its loosest value
    // keeps, and count the histogram it is resolved from.
    let adaptive = filter.mode == ThresholdMode::Adaptive;
    let filter = &filter.floor();
    let mut histogram = ReflectanceHistogram::default();
    let mut kept_files: Vec<PointCloud> = Vec::with_capacity(paths.len());
    let mut local_index: Vec<Vec<u64>> = Vec::with_capacity(paths.len());
    let mut file_points = Vec::with_capacity(paths.len());
    let mut read = 0u64;
    for path in paths {
        let mut reader = open(path)?;
        let mut kept: Option<PointCloud> = None;
        let mut idx = Vec::new();
        let mut n = 0u64;
        loop {
            let chunk = reader.read_chunk(chunk_points)?;
            let last = chunk.is_empty();
            let refl = match (&chunk.reflectance, last) {
                (Some(r), _) => r.as_slice(),
                (None, true) => &[],
                (None, false) => {
                    return Err(Error::Parameter(format!(
                        "{}: the cloud has no reflectance column: the reflectance threshold \
                         needs R [%] per point (LAS intensity, PLY/TXT 4th column)",
                        path.display()
                    )));
                }
            };
            chunk.validate().map_err(|e| in_file(path, e))?;
            if adaptive {
                histogram.add(refl);
            }
            let mask = reflectance_mask(refl, filter);
            idx.extend(
                mask.iter()
                    .enumerate()
                    .filter(|(_, k)| **k)
                    .map(|(i, _)| n + i as u64),
            );
            n += chunk.len() as u64;
            let part = chunk.filter(&mask);
            match kept.as_mut() {
                None => kept = Some(part),
                Some(k) => io::columns::append(k, part),
            }
            read += chunk.len() as u64;
            progress(read);
            if last {
                break;
            }
        }
        kept_files.push(kept.unwrap_or_default());
        local_index.push(idx);
        file_points.push(n);
    }
    let total: u64 = file_points.iter().sum();
    if total > u64::from(u32::MAX) {
        return Err(Error::Parameter(format!(
            "{total} points in the inputs: detections index points with 32 bits (at most {}); \
             split the row into several runs",
            u32::MAX
        )));
    }
    let mut index = Vec::with_capacity(local_index.iter().map(Vec::len).sum());
    let mut base = 0u64;
    for (li, n) in local_index.iter().zip(&file_points) {
        index.extend(li.iter().map(|&i| (base + i) as u32));
        base += n;
    }
    let cloud = if kept_files.len() == 1 {
        kept_files.pop().unwrap_or_default()
    } else {
        let ids: Vec<u16> = (0..kept_files.len() as u16).collect();
        PointCloud::concat(&kept_files, Some(&ids))?
    };
    Ok(Prefiltered {
        paths: paths.to_vec(),
        cloud,
        index,
        file_points,
        seconds: t.elapsed().as_secs_f64(),
        histogram,
    })
}

/// Runs the pipeline on the kept points. Point indices of the detections, clusters and parts
/// refer to the merged input; `cluster_ids` / `detection_ids` are per kept point (parallel to
/// `pre.index`); the summary counts the whole input and the threshold stage includes the reading.
pub fn detect_prefiltered(
    pre: &Prefiltered,
    cfg: &DetectConfig,
    models: Option<&Models>,
) -> Result<DetectOutput> {
    let mut out = pipeline::detect_with_histogram(&pre.cloud, cfg, models, Some(&pre.histogram))?;
    let map = |v: &mut Vec<u32>| {
        for i in v.iter_mut() {
            *i = pre.index[*i as usize];
        }
    };
    for d in &mut out.detections {
        map(&mut d.point_indices);
    }
    for c in &mut out.clusters {
        map(&mut c.indices);
    }
    for p in &mut out.parts {
        map(&mut p.indices);
    }
    let n_input = pre.n_input() as usize;
    let s = &mut out.summary;
    s.n_input = n_input;
    if let Some(st) = s.stages.iter_mut().find(|st| st.stage == "reflectance") {
        st.n_in = n_input;
        st.seconds += pre.seconds;
    }
    s.seconds += pre.seconds;
    Ok(out)
}

/// [`prefilter`] then [`detect_prefiltered`].
pub fn detect_files(
    paths: &[PathBuf],
    cfg: &DetectConfig,
    models: Option<&Models>,
    chunk_points: usize,
    progress: impl FnMut(u64),
) -> Result<(Prefiltered, DetectOutput)> {
    let pre = prefilter(paths, &cfg.reflectance, chunk_points, progress)?;
    let out = detect_prefiltered(&pre, cfg, models)?;
    Ok((pre, out))
}

/// Re-expresses a chunk of file `file` in the merged cloud's schema: `schema`'s origin, columns
/// (those every non-empty file has) and extra-column order, the file's pass id when merging.
fn conform(mut c: PointCloud, schema: &PointCloud, pass: Option<u16>) -> PointCloud {
    c.set_origin(schema.origin);
    macro_rules! like {
        ($($f:ident),*) => {$(
            if schema.$f.is_none() {
                c.$f = None;
            }
        )*};
    }
    like!(
        reflectance,
        rgb,
        time,
        laser_id,
        return_type,
        scan_id,
        label
    );
    if let Some(p) = pass {
        c.pass_id = Some(vec![p; c.len()]);
    } else if schema.pass_id.is_none() {
        c.pass_id = None;
    }
    let mut extra = Vec::with_capacity(schema.extra.len());
    for col in &schema.extra {
        if let Some(i) = c.extra.iter().position(|e| e.name == col.name) {
            extra.push(c.extra.swap_remove(i));
        }
    }
    c.extra = extra;
    c.frame = schema.frame.clone();
    c.crs_wkt = schema.crs_wkt.clone();
    c.time_reference = schema.time_reference;
    c
}

/// Streams the inputs of `pre` again and writes the merged cloud with the `cluster_id` (−1:
/// filtered out or noise) and `detection_id` (−1: none) columns of `out` to `dst` (format by
/// extension, written atomically), calling `progress(points_written)` after every chunk.
pub fn write_labelled(
    pre: &Prefiltered,
    out: &DetectOutput,
    dst: &Path,
    options: &WriteOptions,
    chunk_points: usize,
    mut progress: impl FnMut(u64),
) -> Result<()> {
    let chunk_points = chunk_points.max(1);
    if out.cluster_ids.len() != pre.index.len() || out.detection_ids.len() != pre.index.len() {
        return Err(Error::Parameter(format!(
            "{} cluster ids for {} kept points: not the output of detect_prefiltered on these inputs",
            out.cluster_ids.len(),
            pre.index.len()
        )));
    }
    // The merged schema: PointCloud::concat of one (first) chunk per file keeps the columns every
    // non-empty file has, the first file's origin and the first non-empty file's extra order.
    let mut firsts = Vec::with_capacity(pre.paths.len());
    for p in &pre.paths {
        let mut r = open(p)?;
        let c = r.read_chunk(1)?;
        firsts.push(c);
    }
    let several = pre.paths.len() > 1;
    let ids: Vec<u16> = (0..pre.paths.len() as u16).collect();
    let mut schema = PointCloud::concat(&firsts, several.then_some(ids.as_slice()))?;
    drop(firsts);
    schema.cluster_id = Some(vec![-1; schema.len()]);
    let ones = vec![-1.0; schema.len()];
    schema.set_extra("detection_id", ones);
    let mut writer = io::create_writer(dst, None, &schema, pre.n_input(), options)?;
    let mut k = 0usize; // next kept point
    let mut base = 0u64;
    let mut written = 0u64;
    for (f, p) in pre.paths.iter().enumerate() {
        let mut n_file = 0u64;
        // The next chunks are decoded while this one is labelled, encoded and written.
        io::read_ahead(
            || io::open_reader(p, None),
            |_| chunk_points,
            |_, chunk| {
                if chunk.is_empty() {
                    return Ok(());
                }
                let n = chunk.len();
                let start = base + n_file;
                let mut cid = vec![-1i32; n];
                let mut did = vec![-1.0f64; n];
                while k < pre.index.len() && u64::from(pre.index[k]) < start + n as u64 {
                    let j = (u64::from(pre.index[k]) - start) as usize;
                    cid[j] = out.cluster_ids[k];
                    did[j] = f64::from(out.detection_ids[k]);
                    k += 1;
                }
                let mut c = conform(chunk, &schema, several.then_some(f as u16));
                c.cluster_id = Some(cid);
                c.set_extra("detection_id", did);
                writer.write_chunk(&c)?;
                n_file += n as u64;
                written += n as u64;
                progress(written);
                Ok::<(), Error>(())
            },
        )?;
        if n_file != pre.file_points[f] {
            return Err(Error::Parameter(format!(
                "{}: {} points now, {} when it was first read (changed during the run?)",
                p.display(),
                n_file,
                pre.file_points[f]
            )));
        }
        base += n_file;
    }
    writer.finish()?;
    Ok(())
}

/// Writes the points of `pre` that passed the reflectance threshold (the loosest value of an
/// adaptive one: every point the pipeline saw) with the `cluster_id` and `detection_id` columns
/// of `out` and an `input_index` column (the point's index in the merged input, which joins it
/// back to the input files) to `dst` (format by extension, written atomically). The points that
/// fail the threshold would all read −1 / −1 in [`write_labelled`]'s cloud: this is that cloud
/// without them (15 % of the bytes on the simulated 11-tree row), from memory, no second read.
pub fn write_labelled_kept(
    pre: &Prefiltered,
    out: &DetectOutput,
    dst: &Path,
    options: &WriteOptions,
) -> Result<()> {
    if out.cluster_ids.len() != pre.index.len() || out.detection_ids.len() != pre.index.len() {
        return Err(Error::Parameter(format!(
            "{} cluster ids for {} kept points: not the output of detect_prefiltered on these inputs",
            out.cluster_ids.len(),
            pre.index.len()
        )));
    }
    let mut c = pre.cloud.clone();
    c.cluster_id = Some(out.cluster_ids.clone());
    c.set_extra(
        "detection_id",
        out.detection_ids.iter().map(|&d| f64::from(d)).collect(),
    );
    c.set_extra(
        "input_index",
        pre.index.iter().map(|&i| f64::from(i)).collect(),
    );
    io::write_with_options(dst, &c, None, options)?;
    Ok(())
}

/// [`crate::eval::evaluate_cloud`] for detections of [`detect_prefiltered`]: their points are
/// among the kept points, found by their index in the merged input.
pub fn evaluate(
    pre: &Prefiltered,
    detections: &[pointcloud::Detection],
    gt: &[pointcloud::GtFruit],
    cfg: &crate::eval::EvalConfig,
) -> Result<crate::eval::Evaluation> {
    cfg.validate()?;
    for d in detections {
        if let Some(&bad) = d
            .point_indices
            .iter()
            .find(|&&i| pre.index.binary_search(&i).is_err())
        {
            return Err(Error::Parameter(format!(
                "detection {} refers to point {bad}, which is not among the {} points of the \
                 inputs that passed the reflectance threshold",
                d.id,
                pre.index.len()
            )));
        }
    }
    let local = |i: u32| pre.index.binary_search(&i).unwrap_or_default();
    Ok(crate::eval::evaluate_detailed(
        |i| pre.cloud.position(local(i)),
        detections,
        gt,
        cfg,
    ))
}
