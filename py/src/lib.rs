//! `fruitcloud._native` — the pyo3 module behind the `fruitcloud` Python package. It wraps the
//! Rust crates without re-implementing anything: arrays cross as numpy arrays (moved, not copied,
//! on the way out), heavy work runs with the GIL released, library errors map to Python
//! exceptions (`FileNotFoundError`, `ValueError`, `fruitcloud.FormatError`).

// pyo3 signatures return tuples of typed arrays; naming each would not make them clearer.
#![allow(clippy::type_complexity)]

use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pointcloud::{Frame, PointCloud};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyIOError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

create_exception!(
    _native,
    FormatError,
    PyValueError,
    "A malformed input file (the message names the file, the line or byte offset, and what was expected)."
);

/// Maps a pointcloud error to the matching Python exception.
fn cloud_err(e: pointcloud::Error) -> PyErr {
    match &e {
        pointcloud::Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        pointcloud::Error::Io { .. } => PyIOError::new_err(e.to_string()),
        pointcloud::Error::Format { .. } | pointcloud::Error::Unsupported { .. } => {
            FormatError::new_err(e.to_string())
        }
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn parse_format(format: Option<&str>) -> PyResult<Option<pointcloud::io::Format>> {
    format
        .map(|f| {
            pointcloud::io::Format::from_name(f)
                .ok_or_else(|| PyValueError::new_err(format!("unknown format {f:?}")))
        })
        .transpose()
}

/// Converts a cloud into a dict of numpy arrays (positions as absolute float64 `x`, `y`, `z`).
fn cloud_to_dict<'py>(py: Python<'py>, cloud: PointCloud) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = cloud.len();
    let mut cols = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for i in 0..n {
        let p = cloud.position(i);
        for k in 0..3 {
            cols[k].push(p[k]);
        }
    }
    let [x, y, z] = cols;
    d.set_item("x", x.into_pyarray(py))?;
    d.set_item("y", y.into_pyarray(py))?;
    d.set_item("z", z.into_pyarray(py))?;
    let PointCloud {
        reflectance,
        rgb,
        time,
        laser_id,
        return_type,
        scan_id,
        pass_id,
        cluster_id,
        label,
        extra,
        ..
    } = cloud;
    if let Some(v) = reflectance {
        d.set_item("reflectance", v.into_pyarray(py))?;
    }
    if let Some(v) = rgb {
        let flat: Vec<u8> = v.into_iter().flatten().collect();
        d.set_item("rgb", flat.into_pyarray(py).reshape([n, 3])?)?;
    }
    if let Some(v) = time {
        d.set_item("time", v.into_pyarray(py))?;
    }
    if let Some(v) = laser_id {
        d.set_item("laser_id", v.into_pyarray(py))?;
    }
    if let Some(v) = return_type {
        d.set_item("return_type", v.into_pyarray(py))?;
    }
    if let Some(v) = scan_id {
        d.set_item("scan_id", v.into_pyarray(py))?;
    }
    if let Some(v) = pass_id {
        d.set_item("pass_id", v.into_pyarray(py))?;
    }
    if let Some(v) = cluster_id {
        d.set_item("cluster_id", v.into_pyarray(py))?;
    }
    if let Some(v) = label {
        d.set_item("label", v.into_pyarray(py))?;
    }
    for c in extra {
        d.set_item(c.name, c.values.into_pyarray(py))?;
    }
    Ok(d)
}

fn column<'py, T: numpy::Element + Copy>(
    d: &Bound<'py, PyDict>,
    name: &str,
    n: usize,
) -> PyResult<Option<Vec<T>>> {
    let Some(v) = d.get_item(name)? else {
        return Ok(None);
    };
    let arr: PyReadonlyArray1<T> = v.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "column {name:?} must be a 1-D numpy array of dtype {}",
            std::any::type_name::<T>()
        ))
    })?;
    if arr.len() != n {
        return Err(PyValueError::new_err(format!(
            "column {name:?} has {} values for {n} points",
            arr.len()
        )));
    }
    Ok(Some(arr.as_array().to_vec()))
}

/// Converts a dict of numpy arrays (at least float64 `x`, `y`, `z`) into a cloud.
fn dict_to_cloud(d: &Bound<'_, PyDict>, frame: Frame) -> PyResult<PointCloud> {
    let get = |name: &str| -> PyResult<Vec<f64>> {
        let v = d
            .get_item(name)?
            .ok_or_else(|| PyValueError::new_err(format!("cloud dict lacks {name:?}")))?;
        let a: PyReadonlyArray1<f64> = v
            .extract()
            .map_err(|_| PyValueError::new_err(format!("{name:?} must be a 1-D float64 array")))?;
        Ok(a.as_array().to_vec())
    };
    let (x, y, z) = (get("x")?, get("y")?, get("z")?);
    let n = x.len();
    if y.len() != n || z.len() != n {
        return Err(PyValueError::new_err(format!(
            "x, y, z lengths differ: {}, {}, {}",
            n,
            y.len(),
            z.len()
        )));
    }
    let positions: Vec<[f64; 3]> = (0..n).map(|i| [x[i], y[i], z[i]]).collect();
    let mut c = PointCloud::from_positions(frame, &positions);
    c.reflectance = column(d, "reflectance", n)?;
    c.time = column(d, "time", n)?;
    c.laser_id = column(d, "laser_id", n)?;
    c.return_type = column(d, "return_type", n)?;
    c.scan_id = column(d, "scan_id", n)?;
    c.pass_id = column(d, "pass_id", n)?;
    c.cluster_id = column(d, "cluster_id", n)?;
    c.label = column(d, "label", n)?;
    if let Some(v) = d.get_item("rgb")? {
        let a: numpy::PyReadonlyArray2<u8> = v
            .extract()
            .map_err(|_| PyValueError::new_err("\"rgb\" must be an (n, 3) uint8 array"))?;
        if a.shape() != [n, 3] {
            return Err(PyValueError::new_err(format!(
                "\"rgb\" has shape {:?}, expected ({n}, 3)",
                a.shape()
            )));
        }
        let a = a.as_array();
        c.rgb = Some((0..n).map(|i| [a[[i, 0]], a[[i, 1]], a[[i, 2]]]).collect());
    }
    const KNOWN: [&str; 12] = [
        "x",
        "y",
        "z",
        "reflectance",
        "rgb",
        "time",
        "laser_id",
        "return_type",
        "scan_id",
        "pass_id",
        "cluster_id",
        "label",
    ];
    for (k, v) in d.iter() {
        let name: String = k.extract()?;
        if KNOWN.contains(&name.as_str()) {
            continue;
        }
        let a: PyReadonlyArray1<f64> = v.extract().map_err(|_| {
            PyValueError::new_err(format!("extra column {name:?} must be a 1-D float64 array"))
        })?;
        if a.len() != n {
            return Err(PyValueError::new_err(format!(
                "column {name:?} has {} values for {n} points",
                a.len()
            )));
        }
        c.set_extra(&name, a.as_array().to_vec());
    }
    Ok(c)
}

/// read_cloud(path, format=None) -> dict[str, numpy.ndarray]
///
/// Reads a LAS/LAZ, PLY, MAT, TXT/CSV/XYZ or NPY cloud (format from the extension unless given).
#[pyfunction]
#[pyo3(signature = (path, format=None))]
fn read_cloud<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let format = parse_format(format)?;
    let cloud = py
        .allow_threads(|| pointcloud::io::read(&path, format))
        .map_err(cloud_err)?;
    cloud_to_dict(py, cloud)
}

/// write_cloud(path, cloud, format=None) -> None
///
/// Writes a dict of numpy arrays (float64 `x`, `y`, `z` and optional columns) atomically.
#[pyfunction]
#[pyo3(signature = (path, cloud, format=None))]
fn write_cloud(
    py: Python<'_>,
    path: PathBuf,
    cloud: &Bound<'_, PyDict>,
    format: Option<&str>,
) -> PyResult<()> {
    let format = parse_format(format)?;
    let c = dict_to_cloud(cloud, Frame::Unknown)?;
    py.allow_threads(|| pointcloud::io::write(&path, &c, format))
        .map_err(cloud_err)
}

/// The version of the Rust engine.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

fn cluster_err(e: cluster::Error) -> PyErr {
    match e {
        cluster::Error::Cloud(c) => cloud_err(c),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Rows of an (n, 3) float array as f32 triples: borrowed without a copy when the array is a
/// C-contiguous float32 array, converted otherwise.
enum Xyz<'py> {
    Borrowed(numpy::PyReadonlyArray2<'py, f32>),
    Owned(Vec<[f32; 3]>),
}

impl Xyz<'_> {
    fn rows(&self) -> &[[f32; 3]] {
        match self {
            Xyz::Borrowed(a) => {
                let flat = a.as_slice().expect("checked contiguous");
                // SAFETY: [f32; 3] has the layout of three consecutive f32 and no padding; the
                // slice holds n·3 values of a C-contiguous (n, 3) array.
                unsafe {
                    std::slice::from_raw_parts(flat.as_ptr().cast::<[f32; 3]>(), flat.len() / 3)
                }
            }
            Xyz::Owned(v) => v,
        }
    }
}

fn xyz_view<'py>(xyz: &Bound<'py, PyAny>) -> PyResult<Xyz<'py>> {
    if let Ok(a) = xyz.extract::<numpy::PyReadonlyArray2<'py, f32>>() {
        check_n3(a.shape())?;
        if a.is_c_contiguous() {
            return Ok(Xyz::Borrowed(a));
        }
    }
    Ok(Xyz::Owned(xyz_rows(xyz)?))
}

/// Checks an (n, 3) float array and returns its rows as f32 triples.
fn xyz_rows(xyz: &Bound<'_, PyAny>) -> PyResult<Vec<[f32; 3]>> {
    if let Ok(a) = xyz.extract::<numpy::PyReadonlyArray2<f32>>() {
        check_n3(a.shape())?;
        let a = a.as_array();
        return Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect());
    }
    if let Ok(a) = xyz.extract::<numpy::PyReadonlyArray2<f64>>() {
        check_n3(a.shape())?;
        let a = a.as_array();
        return Ok(a
            .rows()
            .into_iter()
            .map(|r| [r[0] as f32, r[1] as f32, r[2] as f32])
            .collect());
    }
    Err(PyValueError::new_err(
        "xyz must be a 2-D numpy array of shape (n, 3) and dtype float32 or float64",
    ))
}

fn xyz_rows_f64(xyz: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    if let Ok(a) = xyz.extract::<numpy::PyReadonlyArray2<f64>>() {
        check_n3(a.shape())?;
        let a = a.as_array();
        return Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect());
    }
    Ok(xyz_rows(xyz)?
        .into_iter()
        .map(|p| p.map(f64::from))
        .collect())
}

fn check_n3(shape: &[usize]) -> PyResult<()> {
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "xyz must have shape (n, 3), got {shape:?}"
        )));
    }
    Ok(())
}

/// Lays a JSON text over the config's Rust defaults key by key (nested objects merge, as the
/// CLI's `--config` does: `pointcloud::config::overlay`), naming the config in the error.
fn config_from_json<T: serde::de::DeserializeOwned + Default + serde::Serialize>(
    what: &str,
    json: Option<&str>,
) -> PyResult<T> {
    match json {
        None => Ok(T::default()),
        Some(j) => pointcloud::config::overlay_json(j)
            .map_err(|e| PyValueError::new_err(format!("invalid {what} config: {e}"))),
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// statistical_outlier_removal(xyz, k=None, alpha=None) -> numpy.ndarray[bool]
///
/// Sparse outlier removal (METHODS §2.2): keep mask of the points whose mean distance to their
/// k nearest neighbours (themselves excluded) is at most μ + α·σ. Defaults from the Rust config
/// (k = 20, α = 0).
#[pyfunction]
#[pyo3(signature = (xyz, k=None, alpha=None))]
fn statistical_outlier_removal<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    k: Option<usize>,
    alpha: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let view = xyz_view(xyz)?;
    let pts = view.rows();
    let mut cfg = cluster::sor::SorConfig::default();
    if let Some(k) = k {
        cfg.k = k;
    }
    if let Some(a) = alpha {
        cfg.alpha = a;
    }
    cfg.validate().map_err(cluster_err)?;
    let keep = py.allow_threads(|| cluster::sor::statistical_outlier_removal(pts, &cfg));
    Ok(keep.into_pyarray(py))
}

/// dbscan(xyz, eps=None, min_samples=None) -> numpy.ndarray[int64]
///
/// Exact DBSCAN: labels 0.. in the order of each cluster's lowest-index core point, −1 noise.
/// `min_samples` counts the point itself, like scikit-learn (thesis: 15 neighbours + itself = 16).
#[pyfunction]
#[pyo3(signature = (xyz, eps=None, min_samples=None))]
fn dbscan<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    eps: Option<f64>,
    min_samples: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let view = xyz_view(xyz)?;
    let pts = view.rows();
    let mut cfg = cluster::dbscan::DbscanConfig::default();
    if let Some(e) = eps {
        cfg.eps = e;
    }
    if let Some(m) = min_samples {
        cfg.min_samples = m;
    }
    cfg.validate().map_err(cluster_err)?;
    let labels = py.allow_threads(|| cluster::dbscan::dbscan(pts, &cfg));
    Ok(labels
        .into_iter()
        .map(i64::from)
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// kmeans(xyz, k, seed=0) -> (labels int64 (n,), centroids float64 (k, 3))
///
/// K-means with K-means++ initialisation and a fixed seed (deterministic).
#[pyfunction]
#[pyo3(signature = (xyz, k, seed=0))]
fn kmeans<'py>(
    py: Python<'py>,
    xyz: &Bound<'py, PyAny>,
    k: usize,
    seed: u64,
) -> PyResult<(Bound<'py, PyArray1<i64>>, Bound<'py, numpy::PyArray2<f64>>)> {
    let pts = xyz_rows_f64(xyz)?;
    if k == 0 || k > pts.len().max(1) {
        return Err(PyValueError::new_err(format!(
            "k must be in 1..={} (the number of points), got {k}",
            pts.len()
        )));
    }
    let r = py.allow_threads(|| cluster::kmeans::kmeans(&pts, k, seed));
    let labels: Vec<i64> = r.labels.iter().map(|&l| i64::from(l)).collect();
    let kk = r.centroids.len();
    let flat: Vec<f64> = r.centroids.into_iter().flatten().collect();
    Ok((
        labels.into_pyarray(py),
        flat.into_pyarray(py).reshape([kk, 3])?,
    ))
}

/// detect_cloud(cloud, config_json=None, models_path=None, preset=None) -> (detections_json, cluster_ids, summary_json)
///
/// The LiDAR pipeline on a cloud dict (needs `reflectance`): the preset (`transfer`, the default;
/// `p4`; `p5`) with `config_json` laid over it.
#[pyfunction]
#[pyo3(signature = (cloud, config_json=None, models_path=None, preset=None))]
fn detect_cloud<'py>(
    py: Python<'py>,
    cloud: &Bound<'py, PyDict>,
    config_json: Option<&str>,
    models_path: Option<PathBuf>,
    preset: Option<&str>,
) -> PyResult<(String, Bound<'py, PyArray1<i32>>, String)> {
    let c = dict_to_cloud(cloud, Frame::Unknown)?;
    let base = match preset {
        Some(p) => p
            .parse::<cluster::pipeline::Preset>()
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .config(),
        None => cluster::pipeline::DetectConfig::default(),
    };
    let cfg: cluster::pipeline::DetectConfig = match config_json {
        None => base,
        Some(j) => serde_json::from_str(j)
            .and_then(|v| pointcloud::config::overlay_on(&base, v))
            .map_err(|e| PyValueError::new_err(format!("invalid detect config: {e}")))?,
    };
    let models = models_path
        .map(|p| cluster::svm::Models::load(&p))
        .transpose()
        .map_err(cluster_err)?;
    let out = py
        .allow_threads(|| cluster::pipeline::detect(&c, &cfg, models.as_ref()))
        .map_err(cluster_err)?;
    let dets = to_json(&pointcloud::detection::DetectionSet {
        detections: out.detections,
    })?;
    Ok((
        dets,
        out.cluster_ids.into_pyarray(py),
        to_json(&out.summary)?,
    ))
}

/// evaluate_detections(cloud, detections_json, gt_path, config_json=None) -> metrics_json
///
/// Evaluates detections (point indices into `cloud`) against GRAP annotations (a directory or a
/// file) with the paper's definitions (METHODS §2 Evaluation).
#[pyfunction]
#[pyo3(signature = (cloud, detections_json, gt_path, config_json=None))]
fn evaluate_detections(
    py: Python<'_>,
    cloud: &Bound<'_, PyDict>,
    detections_json: &str,
    gt_path: PathBuf,
    config_json: Option<&str>,
) -> PyResult<String> {
    let c = dict_to_cloud(cloud, Frame::Unknown)?;
    let set: pointcloud::detection::DetectionSet =
        serde_json::from_str(detections_json).map_err(|e| {
            PyValueError::new_err(format!(
                "detections: expected {{\"detections\": [...]}}: {e}"
            ))
        })?;
    let gt = pointcloud::gt::read_annotations(&gt_path).map_err(cloud_err)?;
    let cfg: cluster::eval::EvalConfig = config_from_json("eval", config_json)?;
    let ev = py
        .allow_threads(|| cluster::eval::evaluate_cloud(&c, &set.detections, &gt, &cfg))
        .map_err(cluster_err)?;
    to_json(&ev)
}

/// default_config(stage) -> JSON text of a stage's default configuration (the Rust `Default`).
#[pyfunction]
fn default_config(stage: &str) -> PyResult<String> {
    match stage {
        "detect" => to_json(&cluster::pipeline::DetectConfig::default()),
        "eval" => to_json(&cluster::eval::EvalConfig::default()),
        "sor" => to_json(&cluster::sor::SorConfig::default()),
        "dbscan" => to_json(&cluster::dbscan::DbscanConfig::default()),
        "decode" => to_json(&pcap_velodyne::DecodeConfig::default()),
        "georef" => to_json(&georef::GeorefConfig::default()),
        "project" => to_json(&project::multiview::ProjectConfig::default()),
        "simulate" => to_json(&sim::SimConfig::default()),
        other => Err(PyValueError::new_err(format!(
            "no stage {other:?}; stages: decode, georef, project, detect, eval, sor, dbscan, simulate"
        ))),
    }
}

fn pcap_err(e: pcap_velodyne::Error) -> PyErr {
    use pcap_velodyne::Error as E;
    match &e {
        E::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        E::Io { .. } | E::Write { .. } => PyIOError::new_err(e.to_string()),
        E::Format { .. } | E::Text { .. } | E::Unsupported { .. } | E::NoData { .. } => {
            FormatError::new_err(e.to_string())
        }
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The columns of `fruitcloud decode`'s CSV, decoded straight into (a
/// [`pcap_velodyne::ScanBuffer`]: no intermediate columns, no copy; only the time is scaled to
/// µs in place at the end). `time_us` holds seconds past the hour until then.
#[derive(Default)]
struct DecodeColumns {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    intensity: Vec<u8>,
    laser_id: Vec<u8>,
    azimuth_deg: Vec<f64>,
    distance_m: Vec<f64>,
    time_us: Vec<f64>,
    return_type: Vec<u8>,
    frame: Vec<u32>,
}

macro_rules! decode_columns_each {
    ($s:expr, $v:ident => $e:expr) => {{
        {
            let $v = &mut $s.x;
            $e;
        }
        {
            let $v = &mut $s.y;
            $e;
        }
        {
            let $v = &mut $s.z;
            $e;
        }
        {
            let $v = &mut $s.intensity;
            $e;
        }
        {
            let $v = &mut $s.laser_id;
            $e;
        }
        {
            let $v = &mut $s.azimuth_deg;
            $e;
        }
        {
            let $v = &mut $s.distance_m;
            $e;
        }
        {
            let $v = &mut $s.time_us;
            $e;
        }
        {
            let $v = &mut $s.return_type;
            $e;
        }
        {
            let $v = &mut $s.frame;
            $e;
        }
    }};
}

impl pcap_velodyne::PointSink for DecodeColumns {
    #[inline]
    fn push_point(&mut self, p: pcap_velodyne::Point) {
        self.push_points(std::slice::from_ref(&p));
    }
    fn push_points(&mut self, points: &[pcap_velodyne::Point]) {
        self.x.extend(points.iter().map(|p| p.xyz[0]));
        self.y.extend(points.iter().map(|p| p.xyz[1]));
        self.z.extend(points.iter().map(|p| p.xyz[2]));
        self.intensity.extend(points.iter().map(|p| p.reflectivity));
        self.laser_id.extend(points.iter().map(|p| p.laser_id));
        self.azimuth_deg
            .extend(points.iter().map(|p| p.azimuth_deg));
        self.distance_m.extend(points.iter().map(|p| p.distance_m));
        self.time_us.extend(points.iter().map(|p| p.time_s));
        self.return_type
            .extend(points.iter().map(|p| p.return_type));
        self.frame.extend(points.iter().map(|p| p.frame));
    }
    fn reserve_points(&mut self, additional: usize) {
        decode_columns_each!(self, v => v.reserve(additional));
    }
    #[inline]
    fn point_count(&self) -> usize {
        self.x.len()
    }
}

impl pcap_velodyne::ScanBuffer for DecodeColumns {
    #[inline]
    fn frame_at(&self, i: usize) -> u32 {
        self.frame[i]
    }
    #[inline]
    fn time_at(&self, i: usize) -> f64 {
        self.time_us[i] // seconds until `decode_columns` scales it
    }
    fn truncate_points(&mut self, n: usize) {
        decode_columns_each!(self, v => v.truncate(n));
    }
    fn drain_front(&mut self, n: usize) {
        decode_columns_each!(self, v => { v.drain(..n); });
    }
    fn split_tail(&mut self, at: usize, capacity: usize) -> Self {
        let mut tail = DecodeColumns::default();
        pcap_velodyne::PointSink::reserve_points(&mut tail, capacity.max(self.x.len() - at));
        tail.x.extend_from_slice(&self.x[at..]);
        tail.y.extend_from_slice(&self.y[at..]);
        tail.z.extend_from_slice(&self.z[at..]);
        tail.intensity.extend_from_slice(&self.intensity[at..]);
        tail.laser_id.extend_from_slice(&self.laser_id[at..]);
        tail.azimuth_deg.extend_from_slice(&self.azimuth_deg[at..]);
        tail.distance_m.extend_from_slice(&self.distance_m[at..]);
        tail.time_us.extend_from_slice(&self.time_us[at..]);
        tail.return_type.extend_from_slice(&self.return_type[at..]);
        tail.frame.extend_from_slice(&self.frame[at..]);
        self.truncate_points(at);
        tail
    }
    fn append_points(&mut self, other: &mut Self) {
        self.x.append(&mut other.x);
        self.y.append(&mut other.y);
        self.z.append(&mut other.z);
        self.intensity.append(&mut other.intensity);
        self.laser_id.append(&mut other.laser_id);
        self.azimuth_deg.append(&mut other.azimuth_deg);
        self.distance_m.append(&mut other.distance_m);
        self.time_us.append(&mut other.time_us);
        self.return_type.append(&mut other.return_type);
        self.frame.append(&mut other.frame);
    }
}

fn decode_columns(
    path: &std::path::Path,
    cfg: &pcap_velodyne::DecodeConfig,
) -> Result<(DecodeColumns, pcap_velodyne::DecodeSummary), pcap_velodyne::Error> {
    // The decoder writes each packet's points straight into these columns, which move into
    // numpy as they are; only the time is scaled in place.
    let (mut c, summary) = pcap_velodyne::decode_into::<DecodeColumns>(path, cfg)?;
    for t in &mut c.time_us {
        *t *= 1e6;
    }
    Ok((c, summary))
}

fn columns_to_dict<'py>(py: Python<'py>, c: DecodeColumns) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", c.x.into_pyarray(py))?;
    d.set_item("y", c.y.into_pyarray(py))?;
    d.set_item("z", c.z.into_pyarray(py))?;
    d.set_item("intensity", c.intensity.into_pyarray(py))?;
    d.set_item("laser_id", c.laser_id.into_pyarray(py))?;
    d.set_item("azimuth_deg", c.azimuth_deg.into_pyarray(py))?;
    d.set_item("distance_m", c.distance_m.into_pyarray(py))?;
    d.set_item("time_us", c.time_us.into_pyarray(py))?;
    d.set_item("return_type", c.return_type.into_pyarray(py))?;
    d.set_item("frame", c.frame.into_pyarray(py))?;
    Ok(d)
}

/// decode_capture(path, config_json=None) -> (columns dict, summary_json)
///
/// Decodes a pcap / pcapng / MCAP Velodyne capture into the columns of `fruitcloud decode`
/// (x, y, z float32 in the sensor frame with VeloView axes; time_us = µs past the UTC hour).
#[pyfunction]
#[pyo3(signature = (path, config_json=None))]
fn decode_capture<'py>(
    py: Python<'py>,
    path: PathBuf,
    config_json: Option<&str>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let cfg: pcap_velodyne::DecodeConfig = config_from_json("decode", config_json)?;
    cfg.validate().map_err(pcap_err)?;
    let (cols, summary) = py
        .allow_threads(|| decode_columns(&path, &cfg))
        .map_err(pcap_err)?;
    Ok((columns_to_dict(py, cols)?, to_json(&summary)?))
}

fn georef_err(e: georef::Error) -> PyErr {
    use georef::Error as E;
    match e {
        E::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        E::Io { .. } => PyIOError::new_err(e.to_string()),
        E::Line { .. } | E::Binary { .. } | E::OutOfOrder { .. } => {
            FormatError::new_err(e.to_string())
        }
        E::Cloud(c) => cloud_err(c),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// georeference_capture(lidar_path, gnss_path, config_json=None, preset=None, decode_json=None)
///   -> (cloud dict, summary_json)
///
/// Decodes a Velodyne capture, dates its points (UTC from the position packets), reads the GNSS
/// track and georeferences every point (METHODS §1.2). Positions come back as float64 UTM E, N, h.
#[pyfunction]
#[pyo3(signature = (lidar_path, gnss_path, config_json=None, preset=None, decode_json=None))]
fn georeference_capture<'py>(
    py: Python<'py>,
    lidar_path: PathBuf,
    gnss_path: PathBuf,
    config_json: Option<&str>,
    preset: Option<&str>,
    decode_json: Option<&str>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let mut cfg: georef::GeorefConfig = match preset {
        Some(p) => georef::GeorefConfig::preset(p).map_err(georef_err)?,
        None => georef::GeorefConfig::default(),
    };
    if let Some(j) = config_json {
        // Overrides merge over the preset, field by field.
        let mut base =
            serde_json::to_value(&cfg).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let over: serde_json::Value = serde_json::from_str(j)
            .map_err(|e| PyValueError::new_err(format!("invalid georef config: {e}")))?;
        pointcloud::config::merge(&mut base, over);
        cfg = serde_json::from_value(base)
            .map_err(|e| PyValueError::new_err(format!("invalid georef config: {e}")))?;
    }
    cfg.validate().map_err(georef_err)?;
    let dcfg: pcap_velodyne::DecodeConfig = config_from_json("decode", decode_json)?;
    let result = py.allow_threads(|| -> PyResult<(PointCloud, georef::GeorefSummary)> {
        let decoded = pcap_velodyne::decode_file(&lidar_path, &dcfg).map_err(pcap_err)?;
        let mut cloud = decoded.cloud;
        pcap_velodyne::to_unix_utc(&mut cloud, &decoded.summary).map_err(pcap_err)?;
        let span = georef::time_span(&cloud).map_err(georef_err)?;
        let (track, report) =
            georef::load_track(&gnss_path, &cfg.gnss, span.start).map_err(georef_err)?;
        georef::georeference(&cloud, track, report, &cfg).map_err(georef_err)
    })?;
    let (cloud, summary) = result;
    Ok((cloud_to_dict(py, cloud)?, to_json(&summary)?))
}

fn project_err(e: project::Error) -> PyErr {
    use project::Error as E;
    match e {
        E::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        E::Io { .. } => PyIOError::new_err(e.to_string()),
        E::Format { .. } | E::Unsupported { .. } | E::Image { .. } => {
            FormatError::new_err(e.to_string())
        }
        E::Cloud(c) => cloud_err(c),
        E::Cluster(c) => cluster_err(c),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// In-memory masks from a dict `{image stem: (labels uint16 H×W, {id: score})}`.
fn memory_masks(masks: &Bound<'_, PyDict>) -> PyResult<project::mask::MemoryMasks> {
    let mut out = std::collections::BTreeMap::new();
    for (k, v) in masks.iter() {
        let stem: String = k
            .extract()
            .map_err(|_| PyValueError::new_err("mask dict keys must be image stems (str)"))?;
        let (labels, scores): (Bound<'_, PyAny>, Bound<'_, PyDict>) =
            v.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "mask {stem:?}: expected (labels uint16 H×W, {{id: score}})"
                ))
            })?;
        let labels: numpy::PyReadonlyArray2<u16> = labels.extract().map_err(|_| {
            PyValueError::new_err(format!("mask {stem:?}: labels must be a 2-D uint16 array"))
        })?;
        let shape = labels.shape().to_vec();
        let mut m = project::mask::InstanceMask::new(shape[1] as u32, shape[0] as u32);
        m.labels = labels.as_array().iter().copied().collect();
        for (id, sc) in scores.iter() {
            let id: u16 = id.extract().map_err(|_| {
                PyValueError::new_err(format!("mask {stem:?}: score ids must be ints 1..65535"))
            })?;
            m.scores.insert(id, sc.extract::<f64>()?);
        }
        out.insert(stem, m);
    }
    Ok(project::mask::MemoryMasks { masks: out })
}

/// project_masks(cameras_path, cloud, masks_path=None, masks=None, config_json=None, fp_model="default", preset=None)
///   -> (detections_json, summary_json, point_score float32, point_detections uint32)
///
/// The P7 multi-view projection of 2D instance masks onto a cloud (METHODS §4). `masks_path` is a
/// directory of label PNGs (+ sidecar scores), a COCO or a VIA file; `masks` an in-memory dict.
/// `preset`: `transfer` (the default, `project::multiview::DEFAULT_PRESET`), `paper` or
/// `reference`, with `config_json` laid over it. `fp_model`: "default" (the preset's own: the
/// view-share filter with transfer, the published 6-feature SVM with paper and reference),
/// "view-share", "published", "none", or a LinearModel JSON path — as `fruitcloud project
/// --fp-model`.
#[pyfunction]
#[pyo3(signature = (cameras_path, cloud, masks_path=None, masks=None, config_json=None, fp_model="default", preset=None))]
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn project_masks<'py>(
    py: Python<'py>,
    cameras_path: PathBuf,
    cloud: &Bound<'py, PyDict>,
    masks_path: Option<PathBuf>,
    masks: Option<&Bound<'py, PyDict>>,
    config_json: Option<&str>,
    fp_model: &str,
    preset: Option<&str>,
) -> PyResult<(
    String,
    String,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<u32>>,
)> {
    if !cameras_path.exists() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{}: no such camera file or model directory",
            cameras_path.display()
        )));
    }
    let c = dict_to_cloud(cloud, Frame::Unknown)?;
    let source: Box<dyn project::mask::MaskSource> = match (masks_path, masks) {
        (Some(p), None) => project::mask::open(&p).map_err(project_err)?,
        (None, Some(d)) => Box::new(memory_masks(d)?),
        _ => {
            return Err(PyValueError::new_err(
                "give exactly one of masks_path or masks",
            ));
        }
    };
    use project::multiview::{DEFAULT_PRESET, FpChoice, ProjectConfig};
    let preset = preset.unwrap_or(DEFAULT_PRESET);
    let base = ProjectConfig::preset(preset).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut cfg: ProjectConfig = match config_json {
        None => base,
        Some(j) => serde_json::from_str(j)
            .and_then(|v| pointcloud::config::overlay_on(&base, v))
            .map_err(|e| PyValueError::new_err(format!("invalid project config: {e}")))?,
    };
    let model = FpChoice::parse(fp_model)
        .resolve(preset, &mut cfg)
        .map_err(project_err)?;
    let result = py.allow_threads(|| -> PyResult<project::multiview::ProjectResult> {
        let size = |stem: &str| source.size(project::camera::image_stem(stem));
        let set = project::camera::read(&cameras_path, None, &size).map_err(project_err)?;
        project::multiview::project_masks(
            &c,
            &set.cameras,
            source.as_ref(),
            &cfg,
            model.as_ref(),
            &|_| {},
        )
        .map_err(project_err)
    })?;
    let dets = to_json(&pointcloud::detection::DetectionSet {
        detections: result.detections,
    })?;
    Ok((
        dets,
        to_json(&result.summary)?,
        result.point_score.into_pyarray(py),
        result.point_detections.into_pyarray(py),
    ))
}

fn tiling_config(preset: &str) -> PyResult<project::tile::TilingConfig> {
    match preset {
        "p7" => Ok(project::tile::TilingConfig::p7()),
        "p6" => Ok(project::tile::TilingConfig::p6()),
        json if json.trim_start().starts_with('{') => config_from_json("tiling", Some(json)),
        other => Err(PyValueError::new_err(format!(
            "tiling must be \"p7\", \"p6\" or a JSON config, got {other:?}"
        ))),
    }
}

/// tile_grid(width, height, tiling="p7") -> list[(x0, y0, width, height)]
///
/// The overlapping tiles of a photo (P7: 6×4 tiles of 1024², P6: 3×3 of 548×373).
#[pyfunction]
#[pyo3(signature = (width, height, tiling="p7"))]
fn tile_grid(width: u32, height: u32, tiling: &str) -> PyResult<Vec<(u32, u32, u32, u32)>> {
    let cfg = tiling_config(tiling)?;
    let tiles = cfg.tiles(width, height).map_err(project_err)?;
    Ok(tiles
        .iter()
        .map(|t| (t.x0, t.y0, t.width, t.height))
        .collect())
}

/// stitch_tiles(tiles, masks, width, height, tiling="p7") -> (labels uint16 H×W, {id: score})
///
/// Stitches per-tile instance masks back into photo coordinates, merging the duplicates the
/// overlaps create (the tiling's merge threshold).
#[pyfunction]
#[pyo3(signature = (tiles, masks, width, height, tiling="p7"))]
fn stitch_tiles<'py>(
    py: Python<'py>,
    tiles: Vec<(u32, u32, u32, u32)>,
    masks: Vec<(Bound<'py, PyAny>, Bound<'py, PyDict>)>,
    width: u32,
    height: u32,
    tiling: &str,
) -> PyResult<(
    Bound<'py, numpy::PyArray2<u16>>,
    std::collections::BTreeMap<u16, f64>,
)> {
    let cfg = tiling_config(tiling)?;
    if tiles.len() != masks.len() {
        return Err(PyValueError::new_err(format!(
            "{} tiles but {} masks",
            tiles.len(),
            masks.len()
        )));
    }
    let mut pairs = Vec::with_capacity(tiles.len());
    for (i, ((x0, y0, w, h), (labels, scores))) in tiles.into_iter().zip(masks).enumerate() {
        let d = PyDict::new(py);
        d.set_item(format!("tile{i}"), (labels, scores))?;
        let mut mm = memory_masks(&d)?;
        let m = mm.masks.remove(&format!("tile{i}")).expect("inserted");
        if (m.width, m.height) != (w, h) {
            return Err(PyValueError::new_err(format!(
                "tile {i} is {w}×{h} but its mask is {}×{}",
                m.width, m.height
            )));
        }
        pairs.push((
            project::tile::Tile {
                x0,
                y0,
                width: w,
                height: h,
            },
            m,
        ));
    }
    let out = py
        .allow_threads(|| project::tile::stitch_masks(&pairs, width, height, cfg.merge_threshold))
        .map_err(project_err)?;
    let labels = out
        .labels
        .into_pyarray(py)
        .reshape([height as usize, width as usize])?;
    Ok((labels, out.scores))
}

/// write_mask(path, labels, scores) -> None
///
/// Writes an instance label image as an 8/16-bit grayscale PNG (8-bit when every label fits) and
/// its `STEM.json` score sidecar, atomically — the mask directory layout `fruitcloud project
/// --masks DIR` reads.
#[pyfunction]
fn write_mask(
    py: Python<'_>,
    path: PathBuf,
    labels: &Bound<'_, PyAny>,
    scores: &Bound<'_, PyDict>,
) -> PyResult<()> {
    let d = PyDict::new(py);
    d.set_item("mask", (labels, scores))?;
    let mut mm = memory_masks(&d)?;
    let m = mm.masks.remove("mask").expect("inserted");
    py.allow_threads(|| project::mask::write_png(&path, &m))
        .map_err(project_err)
}

/// read_mask(path) -> (labels uint16 H×W, {id: score})
///
/// Reads an 8/16-bit grayscale label PNG and its `STEM.json` sidecar (scores) when present.
#[pyfunction]
fn read_mask<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(
    Bound<'py, numpy::PyArray2<u16>>,
    std::collections::BTreeMap<u16, f64>,
)> {
    let m = py
        .allow_threads(|| project::mask::read_png(&path))
        .map_err(project_err)?;
    let (w, h) = (m.width as usize, m.height as usize);
    Ok((m.labels.into_pyarray(py).reshape([h, w])?, m.scores))
}

fn sim_err(e: sim::Error) -> PyErr {
    match e {
        sim::Error::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        sim::Error::Io { .. } => PyIOError::new_err(e.to_string()),
        sim::Error::PointCloud(c) => cloud_err(c),
        sim::Error::Velodyne(v) => pcap_err(v),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// simulate(out_dir, config_json=None, passes="h1-e,h1-w", pcap=True, mcap=True, truth_cloud=True)
///   -> summary_json
///
/// The synthetic orchard row of `fruitcloud simulate` (`sim::output::simulate`): a virtual MTLS
/// scans it pass by pass and the real formats are written under `out_dir` (lidar/PASS.pcap and
/// .mcap, gnss/PASS.txt and .nmea, gt/annotations/TreeNN/*.txt, gt/field_counts.csv, truth/...).
/// `config_json` overrides fields of `sim::SimConfig` (nested objects merge field by field).
#[pyfunction]
#[pyo3(signature = (out_dir, config_json=None, passes="h1-e,h1-w", pcap=true, mcap=true, truth_cloud=true))]
fn simulate(
    py: Python<'_>,
    out_dir: PathBuf,
    config_json: Option<&str>,
    passes: &str,
    pcap: bool,
    mcap: bool,
    truth_cloud: bool,
) -> PyResult<String> {
    let mut cfg = sim::SimConfig::default();
    if let Some(j) = config_json {
        let mut base =
            serde_json::to_value(&cfg).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let over: serde_json::Value = serde_json::from_str(j)
            .map_err(|e| PyValueError::new_err(format!("invalid simulate config: {e}")))?;
        pointcloud::config::merge(&mut base, over);
        cfg = serde_json::from_value(base)
            .map_err(|e| PyValueError::new_err(format!("invalid simulate config: {e}")))?;
    }
    let passes = sim::mtls::PassSpec::parse_list(passes).map_err(sim_err)?;
    // `..Default` keeps this compiling as RunOptions grows (cameras, RGB-D).
    #[allow(clippy::needless_update)]
    let opts = sim::output::RunOptions {
        passes,
        pcap,
        mcap,
        truth_cloud,
        ..sim::output::RunOptions::default()
    };
    let summary = py
        .allow_threads(|| sim::output::simulate(&cfg, &opts, &out_dir, &|_, _, _| {}))
        .map_err(sim_err)?;
    to_json(&summary)
}

fn orchard_err(e: orchard::Error) -> PyErr {
    match e {
        orchard::Error::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        orchard::Error::Io { .. } => PyIOError::new_err(e.to_string()),
        orchard::Error::Cloud(c) => cloud_err(c),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn from_json_arg<T: serde::de::DeserializeOwned>(what: &str, json: &str) -> PyResult<T> {
    serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("invalid {what}: {e}")))
}

/// orchard(manifest, out_dir, force=False, threads=None) -> summary_json
///
/// `fruitcloud orchard MANIFEST -o OUT` (`orchard::run`): every row's steps (resumable), the
/// orchard step and the files in `out_dir`; returns the `--json` summary (also `run.json`).
/// `threads` sizes the process's thread pool, once per process (the bytes never depend on it).
#[pyfunction]
#[pyo3(name = "orchard", signature = (manifest, out_dir, force=false, threads=None))]
fn orchard_whole(
    py: Python<'_>,
    manifest: PathBuf,
    out_dir: PathBuf,
    force: bool,
    threads: Option<usize>,
) -> PyResult<String> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    // The row threads hand their work to rayon's global pool: `threads` sizes it, once per
    // process (as `--threads` does for the CLI).
    if let Some(n) = threads
        && rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .is_err()
        && rayon::current_num_threads() != n
    {
        return Err(PyValueError::new_err(format!(
            "threads={n}: this process's thread pool already has {} threads (it is sized once \
             per process)",
            rayon::current_num_threads()
        )));
    }
    let summary = py.allow_threads(|| -> PyResult<orchard::OrchardSummary> {
        let m = orchard::load(&manifest).map_err(orchard_err)?;
        let opts = orchard::RunOptions {
            force,
            progress: None,
        };
        orchard::run(&m, &out_dir, &opts).map_err(orchard_err)
    })?;
    to_json(&summary)
}

/// orchard_plan(manifest) -> jobs_json
///
/// The independent jobs of an orchard run (`orchard::plan`): one per row, `{"row", "steps"}`.
#[pyfunction]
fn orchard_plan(py: Python<'_>, manifest: PathBuf) -> PyResult<String> {
    let jobs = py.allow_threads(|| orchard::load(&manifest).map(|m| orchard::plan(&m)));
    to_json(&jobs.map_err(orchard_err)?)
}

/// orchard_run_job(manifest, out_dir, job_json, force=False) -> record_json
///
/// Runs one job of `orchard_plan` into `out_dir` (`orchard::run_job`): its row's steps through
/// the step cache; returns `{"row", "steps": [{"row", "step", "key", "reused", "seconds"}]}`.
#[pyfunction]
#[pyo3(signature = (manifest, out_dir, job_json, force=false))]
fn orchard_run_job(
    py: Python<'_>,
    manifest: PathBuf,
    out_dir: PathBuf,
    job_json: &str,
    force: bool,
) -> PyResult<String> {
    let job: orchard::Job = from_json_arg("orchard job", job_json)?;
    let record = py.allow_threads(|| -> PyResult<orchard::JobRecord> {
        let m = orchard::load(&manifest).map_err(orchard_err)?;
        let opts = orchard::RunOptions {
            force,
            progress: None,
        };
        orchard::run_job(&m, &out_dir, &job, &opts).map_err(orchard_err)
    })?;
    to_json(&record)
}

/// orchard_finish(manifest, out_dir, records_json, force=False, elapsed_s=None) -> summary_json
///
/// The orchard step over the job records of every row (`orchard::finish`) and the files in
/// `out_dir`; returns the summary of `orchard`. `elapsed_s`: seconds the run has taken so far
/// (the summary's `seconds` count from then).
#[pyfunction]
#[pyo3(signature = (manifest, out_dir, records_json, force=false, elapsed_s=None))]
fn orchard_finish(
    py: Python<'_>,
    manifest: PathBuf,
    out_dir: PathBuf,
    records_json: &str,
    force: bool,
    elapsed_s: Option<f64>,
) -> PyResult<String> {
    let records: Vec<orchard::JobRecord> = from_json_arg("orchard job records", records_json)?;
    let now = std::time::Instant::now();
    let started = elapsed_s
        .filter(|s| s.is_finite() && *s >= 0.0)
        .and_then(|s| now.checked_sub(std::time::Duration::from_secs_f64(s)))
        .unwrap_or(now);
    let summary = py.allow_threads(|| -> PyResult<orchard::OrchardSummary> {
        let m = orchard::load(&manifest).map_err(orchard_err)?;
        let opts = orchard::RunOptions {
            force,
            progress: None,
        };
        orchard::finish(&m, &out_dir, &records, &opts, started).map_err(orchard_err)
    })?;
    to_json(&summary)
}

/// The native module.
/// read_cameras(path, bundler_list=None) -> list of dicts
///
/// The cameras of a COLMAP model directory (text or binary), a Metashape XML or a Bundler `.out`
/// (with its list file): per camera `image_name`, `width`, `height`, `model` (COLMAP name),
/// `params`, `rotation` (3×3 `cam_from_world`), `translation` and `center` (world), exactly as
/// `fruitcloud project` reads them. Metashape/Bundler cameras without a size in the file are
/// skipped (they need the photos' sizes: `fruitcloud project` takes them from the masks).
#[pyfunction]
#[pyo3(signature = (path, bundler_list=None))]
fn read_cameras<'py>(
    py: Python<'py>,
    path: PathBuf,
    bundler_list: Option<PathBuf>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    if !path.exists() {
        return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
            "{}: no such camera file or model directory",
            path.display()
        )));
    }
    let set = py.allow_threads(|| {
        project::camera::read(&path, bundler_list.as_deref(), &|_: &str| None).map_err(project_err)
    })?;
    set.cameras
        .iter()
        .map(|c| {
            let d = PyDict::new(py);
            d.set_item("image_name", &c.image_name)?;
            d.set_item("width", c.width)?;
            d.set_item("height", c.height)?;
            d.set_item("model", c.intrinsics.model.name())?;
            d.set_item("params", c.intrinsics.params.clone())?;
            d.set_item(
                "rotation",
                c.rotation_matrix()
                    .iter()
                    .map(|r| r.to_vec())
                    .collect::<Vec<_>>(),
            )?;
            let t = c.camera_from_world.translation.vector;
            d.set_item("translation", vec![t[0], t[1], t[2]])?;
            d.set_item("center", c.center().to_vec())?;
            Ok(d)
        })
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FormatError", m.py().get_type::<FormatError>())?;
    m.add_function(wrap_pyfunction!(read_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(write_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(statistical_outlier_removal, m)?)?;
    m.add_function(wrap_pyfunction!(dbscan, m)?)?;
    m.add_function(wrap_pyfunction!(kmeans, m)?)?;
    m.add_function(wrap_pyfunction!(detect_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_detections, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(decode_capture, m)?)?;
    m.add_function(wrap_pyfunction!(georeference_capture, m)?)?;
    m.add_function(wrap_pyfunction!(project_masks, m)?)?;
    m.add_function(wrap_pyfunction!(tile_grid, m)?)?;
    m.add_function(wrap_pyfunction!(stitch_tiles, m)?)?;
    m.add_function(wrap_pyfunction!(write_mask, m)?)?;
    m.add_function(wrap_pyfunction!(read_mask, m)?)?;
    m.add_function(wrap_pyfunction!(read_cameras, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(orchard_whole, m)?)?;
    m.add_function(wrap_pyfunction!(orchard_plan, m)?)?;
    m.add_function(wrap_pyfunction!(orchard_run_job, m)?)?;
    m.add_function(wrap_pyfunction!(orchard_finish, m)?)?;
    Ok(())
}
