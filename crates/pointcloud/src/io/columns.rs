//! Column schema shared by the readers and writers: which file column carries which
//! [`PointCloud`] column, how names map to columns, how unnamed numeric columns are assigned, and
//! a builder that turns rows of f64 values into a cloud.
//!
//! ## Names (PLY properties, TXT/CSV header rows, MAT column lists), case-insensitive
//! | name | column |
//! |---|---|
//! | `x` `y` `z` | position |
//! | `reflectance`, `intensity`, `scalar_reflectance`, `scalar_intensity`, `r` (when `g`/`b` are absent), `i` | `reflectance` (the first found; a second one stays an extra column) |
//! | `red` `green` `blue` (also `r g b`, `diffuse_red`...) | `rgb` (all three needed) |
//! | `time`, `gps_time`, `timestamp`, `t` | `time` |
//! | `laser_id`, `ring`, `laser` | `laser_id` |
//! | `return_type`, `scan_id`, `pass_id`, `cluster_id`, `label` | the column of that name |
//! | anything else | an extra f64 column; a `scalar_` prefix (CloudCompare) is dropped |
//!
//! ## Unnamed columns (TXT without a header row, NPY, MAT without a column list)
//! - 3 columns: `x y z`;
//! - 6 columns whose last three are integers in 0..=255 in every sampled row (the first
//!   [`SAMPLE_ROWS`] rows): `x y z red green blue` (Fuji-SfM TXT);
//! - otherwise ≥ 4 columns: `x y z reflectance` then extra columns named `col_5`, `col_6`...
//!   after their 1-based position (LFuji-air TXT / MAT `X Y Z R [extra]`).
//!
//! A header row (or a MAT column list) always overrides this heuristic.

use crate::cloud::{ExtraColumn, PointCloud};
use std::collections::{HashMap, HashSet};

/// Rows inspected by the unnamed-column heuristic.
pub const SAMPLE_ROWS: usize = 1000;

/// One numeric column of a file and the cloud column it maps to.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Col {
    X,
    Y,
    Z,
    Reflectance,
    Red,
    Green,
    Blue,
    Time,
    LaserId,
    ReturnType,
    ScanId,
    PassId,
    ClusterId,
    Label,
    /// An extra f64 column with this name.
    Extra(String),
    /// Read but not kept (e.g. a list property).
    Skip,
}

impl Col {
    /// The canonical name of the column (as written in headers).
    pub(crate) fn name(&self) -> &str {
        match self {
            Col::X => "x",
            Col::Y => "y",
            Col::Z => "z",
            Col::Reflectance => "reflectance",
            Col::Red => "red",
            Col::Green => "green",
            Col::Blue => "blue",
            Col::Time => "time",
            Col::LaserId => "laser_id",
            Col::ReturnType => "return_type",
            Col::ScanId => "scan_id",
            Col::PassId => "pass_id",
            Col::ClusterId => "cluster_id",
            Col::Label => "label",
            Col::Extra(n) => n,
            Col::Skip => "",
        }
    }
}

/// Maps file column names to cloud columns (see the module docs). Never fails: unknown names
/// become extra columns, duplicates of an already mapped column become extras too.
pub(crate) fn map_names(names: &[String]) -> Vec<Col> {
    let lower: Vec<String> = names
        .iter()
        .map(|n| n.trim().to_ascii_lowercase())
        .collect();
    let has = |n: &str| lower.iter().any(|l| l == n);
    let short_rgb = has("r") && has("g") && has("b");
    let long_rgb = (has("red") && has("green") && has("blue"))
        || (has("diffuse_red") && has("diffuse_green") && has("diffuse_blue"));
    let mut out: Vec<Col> = Vec::with_capacity(names.len());
    for (orig, l) in names.iter().zip(&lower) {
        let stripped = l.strip_prefix("scalar_").unwrap_or(l);
        let cand = match stripped {
            "x" => Col::X,
            "y" => Col::Y,
            "z" => Col::Z,
            "reflectance" | "intensity" | "i" => Col::Reflectance,
            "r" if !short_rgb => Col::Reflectance,
            "r" | "red" | "diffuse_red" if short_rgb || long_rgb => Col::Red,
            "g" | "green" | "diffuse_green" if short_rgb || long_rgb => Col::Green,
            "b" | "blue" | "diffuse_blue" if short_rgb || long_rgb => Col::Blue,
            "time" | "gps_time" | "gpstime" | "timestamp" | "t" => Col::Time,
            "laser_id" | "ring" | "laser" => Col::LaserId,
            "return_type" => Col::ReturnType,
            "scan_id" => Col::ScanId,
            "pass_id" => Col::PassId,
            "cluster_id" => Col::ClusterId,
            "label" => Col::Label,
            _ => Col::Extra(extra_name(orig)),
        };
        let cand = if !matches!(cand, Col::Extra(_)) && out.contains(&cand) {
            Col::Extra(extra_name(orig))
        } else {
            cand
        };
        out.push(cand);
    }
    // Colour needs all three channels mapped once each.
    let n_rgb = out
        .iter()
        .filter(|c| matches!(c, Col::Red | Col::Green | Col::Blue))
        .count();
    if n_rgb != 3 {
        for (c, orig) in out.iter_mut().zip(names) {
            if matches!(c, Col::Red | Col::Green | Col::Blue) {
                *c = Col::Extra(extra_name(orig));
            }
        }
    }
    // Extra names must stay unique: a repeated name gets the first free `_2`, `_3`, ... suffix.
    // The next suffix to try is kept per name (a rejected candidate stays rejected: `seen` only
    // grows), so k repeats of one name cost O(k), not O(k³) as a fresh search from `_2` with a
    // list look-up did (fuzz cloud_txt/timeout-d39d…: 2 kB, one header line of ~1500 empty
    // names, 0.5 s in release and over 10 s with debug assertions).
    let mut seen: HashSet<String> = HashSet::new();
    let mut next_suffix: HashMap<String, u64> = HashMap::new();
    for c in out.iter_mut() {
        if let Col::Extra(n) = c {
            if seen.contains(n.as_str()) || is_reserved(n) {
                let base = std::mem::take(n);
                let k = next_suffix.entry(base.clone()).or_insert(2);
                loop {
                    let cand = format!("{base}_{k}");
                    *k += 1;
                    if !seen.contains(&cand) && !is_reserved(&cand) {
                        *n = cand;
                        break;
                    }
                }
            }
            seen.insert(n.clone());
        }
    }
    out
}

fn is_reserved(n: &str) -> bool {
    matches!(
        n,
        "x" | "y"
            | "z"
            | "reflectance"
            | "red"
            | "green"
            | "blue"
            | "time"
            | "laser_id"
            | "return_type"
            | "scan_id"
            | "pass_id"
            | "cluster_id"
            | "label"
    )
}

/// An extra column name from a file name: `scalar_` prefix dropped, spaces → `_`.
fn extra_name(orig: &str) -> String {
    let t = orig.trim();
    // `get`: a non-ASCII name must not be sliced inside a character.
    let t = if t.len() > 7
        && t.get(..7)
            .is_some_and(|p| p.eq_ignore_ascii_case("scalar_"))
    {
        &t[7..]
    } else {
        t
    };
    let s: String = t
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    if s.is_empty() { "unnamed".into() } else { s }
}

/// Assigns unnamed columns (see the module docs) from up to [`SAMPLE_ROWS`] sample rows.
pub(crate) fn unnamed_layout(k: usize, sample: &[Vec<f64>]) -> Vec<Col> {
    let mut cols = vec![Col::X, Col::Y, Col::Z];
    if k <= 3 {
        cols.truncate(k);
        return cols;
    }
    let colour = |v: f64| v.fract() == 0.0 && (0.0..=255.0).contains(&v);
    if k == 6
        && !sample.is_empty()
        && sample
            .iter()
            .all(|r| r.len() == 6 && r[3..].iter().all(|&v| colour(v)))
    {
        cols.extend([Col::Red, Col::Green, Col::Blue]);
        return cols;
    }
    cols.push(Col::Reflectance);
    cols.extend((5..=k).map(|j| Col::Extra(format!("col_{j}"))));
    cols
}

/// The columns of `cloud` in [`PointCloud::column_names`] order, `rgb` expanded to three.
pub(crate) fn cloud_columns(cloud: &PointCloud) -> Vec<Col> {
    let mut v = vec![Col::X, Col::Y, Col::Z];
    if cloud.reflectance.is_some() {
        v.push(Col::Reflectance);
    }
    if cloud.rgb.is_some() {
        v.extend([Col::Red, Col::Green, Col::Blue]);
    }
    if cloud.time.is_some() {
        v.push(Col::Time);
    }
    if cloud.laser_id.is_some() {
        v.push(Col::LaserId);
    }
    if cloud.return_type.is_some() {
        v.push(Col::ReturnType);
    }
    if cloud.scan_id.is_some() {
        v.push(Col::ScanId);
    }
    if cloud.pass_id.is_some() {
        v.push(Col::PassId);
    }
    if cloud.cluster_id.is_some() {
        v.push(Col::ClusterId);
    }
    if cloud.label.is_some() {
        v.push(Col::Label);
    }
    v.extend(cloud.extra.iter().map(|c| Col::Extra(c.name.clone())));
    v
}

/// Value of column `col` at point `i` as f64 (positions absolute: origin + offset). Panics if
/// the column is absent (callers take `col` from [`cloud_columns`]).
#[inline]
pub(crate) fn value(cloud: &PointCloud, col: &Col, extra_idx: usize, i: usize) -> f64 {
    match col {
        Col::X => cloud.origin[0] + f64::from(cloud.xyz[i][0]),
        Col::Y => cloud.origin[1] + f64::from(cloud.xyz[i][1]),
        Col::Z => cloud.origin[2] + f64::from(cloud.xyz[i][2]),
        Col::Reflectance => f64::from(cloud.reflectance.as_ref().expect("column")[i]),
        Col::Red => f64::from(cloud.rgb.as_ref().expect("column")[i][0]),
        Col::Green => f64::from(cloud.rgb.as_ref().expect("column")[i][1]),
        Col::Blue => f64::from(cloud.rgb.as_ref().expect("column")[i][2]),
        Col::Time => cloud.time.as_ref().expect("column")[i],
        Col::LaserId => f64::from(cloud.laser_id.as_ref().expect("column")[i]),
        Col::ReturnType => f64::from(cloud.return_type.as_ref().expect("column")[i]),
        Col::ScanId => f64::from(cloud.scan_id.as_ref().expect("column")[i]),
        Col::PassId => f64::from(cloud.pass_id.as_ref().expect("column")[i]),
        Col::ClusterId => f64::from(cloud.cluster_id.as_ref().expect("column")[i]),
        Col::Label => f64::from(cloud.label.as_ref().expect("column")[i]),
        Col::Extra(_) => cloud.extra[extra_idx].values[i],
        Col::Skip => 0.0,
    }
}

/// A binary field type of an interleaved record (PLY scalar types, NPY f64).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Enc {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Enc {
    /// Bytes of one value.
    pub(crate) fn size(self) -> usize {
        match self {
            Enc::I8 | Enc::U8 => 1,
            Enc::I16 | Enc::U16 => 2,
            Enc::I32 | Enc::U32 | Enc::F32 => 4,
            Enc::F64 => 8,
        }
    }
}

/// Points encoded per parallel task by [`encode_records`].
const ENCODE_TASK_POINTS: usize = 1 << 14;

/// Writes `v(i)` for `i` in `0..n` as `enc` little-endian at byte `off` of each `rec`-byte record
/// of `out` (the value converted exactly as `v as T`, as the per-value writers did).
#[inline(always)]
fn put_col(out: &mut [u8], rec: usize, off: usize, n: usize, enc: Enc, v: impl Fn(usize) -> f64) {
    macro_rules! fill {
        ($conv:expr, $w:expr) => {{
            for (i, r) in out.chunks_exact_mut(rec).take(n).enumerate() {
                let b = $conv(v(i));
                r[off..off + $w].copy_from_slice(&b);
            }
        }};
    }
    match enc {
        Enc::F32 => fill!(|x: f64| (x as f32).to_le_bytes(), 4),
        Enc::F64 => fill!(|x: f64| x.to_le_bytes(), 8),
        Enc::U8 => fill!(|x: f64| [x as u8], 1),
        Enc::I8 => fill!(|x: f64| [x as i8 as u8], 1),
        Enc::U16 => fill!(|x: f64| (x as u16).to_le_bytes(), 2),
        Enc::I16 => fill!(|x: f64| (x as i16).to_le_bytes(), 2),
        Enc::U32 => fill!(|x: f64| (x as u32).to_le_bytes(), 4),
        Enc::I32 => fill!(|x: f64| (x as i32).to_le_bytes(), 4),
    }
}

/// Encodes points `start..start + n` of `cloud` as interleaved little-endian records of
/// `cols` typed `encs` into `out` (`n * record size` bytes), one column at a time (no per-value
/// dispatch) and in parallel tasks of [`ENCODE_TASK_POINTS`] points. The bytes are those of
/// [`value`] converted per field, whatever the thread count.
pub(crate) fn encode_records(
    cloud: &PointCloud,
    cols: &[Col],
    encs: &[Enc],
    start: usize,
    n: usize,
    out: &mut [u8],
) {
    use rayon::prelude::*;
    let rec: usize = encs.iter().map(|e| e.size()).sum();
    debug_assert_eq!(out.len(), n * rec);
    if rec == 0 {
        return;
    }
    let extra_idx = extra_indices(cloud, cols);
    let task = |(t, out): (usize, &mut [u8])| {
        let s = start + t * ENCODE_TASK_POINTS;
        let m = out.len() / rec;
        let mut off = 0;
        for ((c, &e), &x) in cols.iter().zip(encs).zip(&extra_idx) {
            let o = cloud.origin;
            match c {
                Col::X => put_col(out, rec, off, m, e, |i| {
                    o[0] + f64::from(cloud.xyz[s + i][0])
                }),
                Col::Y => put_col(out, rec, off, m, e, |i| {
                    o[1] + f64::from(cloud.xyz[s + i][1])
                }),
                Col::Z => put_col(out, rec, off, m, e, |i| {
                    o[2] + f64::from(cloud.xyz[s + i][2])
                }),
                Col::Reflectance => {
                    let v = &cloud.reflectance.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::Red | Col::Green | Col::Blue => {
                    let k = match c {
                        Col::Red => 0,
                        Col::Green => 1,
                        _ => 2,
                    };
                    let v = &cloud.rgb.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i][k]))
                }
                Col::Time => {
                    let v = &cloud.time.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| v[i])
                }
                Col::LaserId => {
                    let v = &cloud.laser_id.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::ReturnType => {
                    let v = &cloud.return_type.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::ScanId => {
                    let v = &cloud.scan_id.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::PassId => {
                    let v = &cloud.pass_id.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::ClusterId => {
                    let v = &cloud.cluster_id.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::Label => {
                    let v = &cloud.label.as_ref().expect("column")[s..s + m];
                    put_col(out, rec, off, m, e, |i| f64::from(v[i]))
                }
                Col::Extra(_) => {
                    let v = &cloud.extra[x].values[s..s + m];
                    put_col(out, rec, off, m, e, |i| v[i])
                }
                Col::Skip => put_col(out, rec, off, m, e, |_| 0.0),
            }
            off += e.size();
        }
    };
    if n <= ENCODE_TASK_POINTS {
        task((0, out));
    } else {
        out.par_chunks_mut(ENCODE_TASK_POINTS * rec)
            .enumerate()
            .for_each(task);
    }
}

/// Points formatted per parallel task by [`format_rows`].
const FORMAT_TASK_POINTS: usize = 1 << 13;
/// Tasks formatted before their texts are handed to `write`.
const FORMAT_BATCH_TASKS: usize = 32;

/// Formats the rows `0..n` as text in parallel tasks of [`FORMAT_TASK_POINTS`] rows
/// (`row(i, buf)` appends row `i`) and hands each task's text to `write` in row order, a batch
/// of tasks at a time (bounded memory): the bytes are those of formatting the rows one after
/// the other, whatever the thread count.
pub(crate) fn format_rows<E>(
    n: usize,
    row: impl Fn(usize, &mut Vec<u8>) + Sync,
    mut write: impl FnMut(&[u8]) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    use rayon::prelude::*;
    let mut start = 0;
    while start < n {
        let end = (start + FORMAT_TASK_POINTS * FORMAT_BATCH_TASKS).min(n);
        let texts: Vec<Vec<u8>> = (start..end)
            .step_by(FORMAT_TASK_POINTS)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|s| {
                let e = (s + FORMAT_TASK_POINTS).min(end);
                let mut buf = Vec::with_capacity((e - s) * 64);
                for i in s..e {
                    row(i, &mut buf);
                }
                buf
            })
            .collect();
        for t in &texts {
            write(t)?;
        }
        start = end;
    }
    Ok(())
}

/// For each column of `cols`, the index of its extra column in `cloud.extra` (0 for others).
pub(crate) fn extra_indices(cloud: &PointCloud, cols: &[Col]) -> Vec<usize> {
    cols.iter()
        .map(|c| match c {
            Col::Extra(n) => cloud.extra.iter().position(|e| &e.name == n).unwrap_or(0),
            _ => 0,
        })
        .collect()
}

/// Origin for a cloud read from absolute f64 positions: zero when the first point lies within
/// 10 km of zero (sensor and local frames keep exact f32 values), else the floor of the first
/// point (georeferenced coordinates; offsets stay small).
pub(crate) fn choose_origin(first: [f64; 3]) -> [f64; 3] {
    if first.iter().all(|v| v.is_finite() && v.abs() < 10_000.0) {
        [0.0; 3]
    } else {
        first.map(|v| if v.is_finite() { v.floor() } else { 0.0 })
    }
}

#[inline]
fn to_u8(v: f64) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// Builds a cloud from rows of f64 values laid out as `cols`.
pub(crate) struct RowBuilder {
    cols: Vec<Col>,
    extra_slot: Vec<usize>,
    origin: Option<[f64; 3]>,
    /// Column buffers of [`RowBuilder::push_columns_with`].
    scratch: [Vec<f64>; 3],
    /// The cloud being filled (schema set at construction).
    pub cloud: PointCloud,
}

impl RowBuilder {
    /// A builder for `cols`; `origin` when known (else chosen from the first row);
    /// `capacity` points reserved.
    pub(crate) fn new(cols: Vec<Col>, origin: Option<[f64; 3]>, capacity: usize) -> Self {
        let mut cloud = PointCloud::default();
        let has = |c: &Col| cols.contains(c);
        let cap = capacity;
        cloud.xyz = Vec::with_capacity(cap);
        if has(&Col::Reflectance) {
            cloud.reflectance = Some(Vec::with_capacity(cap));
        }
        if has(&Col::Red) && has(&Col::Green) && has(&Col::Blue) {
            cloud.rgb = Some(Vec::with_capacity(cap));
        }
        if has(&Col::Time) {
            cloud.time = Some(Vec::with_capacity(cap));
        }
        if has(&Col::LaserId) {
            cloud.laser_id = Some(Vec::with_capacity(cap));
        }
        if has(&Col::ReturnType) {
            cloud.return_type = Some(Vec::with_capacity(cap));
        }
        if has(&Col::ScanId) {
            cloud.scan_id = Some(Vec::with_capacity(cap));
        }
        if has(&Col::PassId) {
            cloud.pass_id = Some(Vec::with_capacity(cap));
        }
        if has(&Col::ClusterId) {
            cloud.cluster_id = Some(Vec::with_capacity(cap));
        }
        if has(&Col::Label) {
            cloud.label = Some(Vec::with_capacity(cap));
        }
        let mut extra_slot = vec![usize::MAX; cols.len()];
        for (j, c) in cols.iter().enumerate() {
            if let Col::Extra(n) = c {
                extra_slot[j] = cloud.extra.len();
                cloud.extra.push(ExtraColumn {
                    name: n.clone(),
                    values: Vec::with_capacity(cap),
                });
            }
        }
        if let Some(o) = origin {
            cloud.origin = o;
        }
        RowBuilder {
            cols,
            extra_slot,
            origin,
            scratch: Default::default(),
            cloud,
        }
    }

    /// Appends one row (`row.len() == cols.len()`).
    #[inline]
    pub(crate) fn push(&mut self, row: &[f64]) {
        let mut p = [0.0f64; 3];
        let mut rgb = [0u8; 3];
        let c = &mut self.cloud;
        for (j, (col, &v)) in self.cols.iter().zip(row).enumerate() {
            match col {
                Col::X => p[0] = v,
                Col::Y => p[1] = v,
                Col::Z => p[2] = v,
                Col::Reflectance => c.reflectance.as_mut().expect("column").push(v as f32),
                Col::Red => rgb[0] = to_u8(v),
                Col::Green => rgb[1] = to_u8(v),
                Col::Blue => rgb[2] = to_u8(v),
                Col::Time => c.time.as_mut().expect("column").push(v),
                Col::LaserId => c.laser_id.as_mut().expect("column").push(to_u8(v)),
                Col::ReturnType => c.return_type.as_mut().expect("column").push(to_u8(v)),
                Col::ScanId => c
                    .scan_id
                    .as_mut()
                    .expect("column")
                    .push(v.round().clamp(0.0, f64::from(u32::MAX)) as u32),
                Col::PassId => c
                    .pass_id
                    .as_mut()
                    .expect("column")
                    .push(v.round().clamp(0.0, f64::from(u16::MAX)) as u16),
                Col::ClusterId => c
                    .cluster_id
                    .as_mut()
                    .expect("column")
                    .push(v.round() as i32),
                Col::Label => c.label.as_mut().expect("column").push(v.round() as i32),
                Col::Extra(_) => c.extra[self.extra_slot[j]].values.push(v),
                Col::Skip => {}
            }
        }
        if let Some(v) = c.rgb.as_mut() {
            v.push(rgb);
        }
        let o = match self.origin {
            Some(o) => o,
            None => {
                let o = choose_origin(p);
                self.origin = Some(o);
                c.origin = o;
                o
            }
        };
        c.xyz.push([
            (p[0] - o[0]) as f32,
            (p[1] - o[1]) as f32,
            (p[2] - o[2]) as f32,
        ]);
    }

    /// Appends `n` rows given column by column: `vals[j * n + i]` is column `j` of row `i`
    /// (`cols.len() * n` values). The same cloud as `n` calls of [`RowBuilder::push`], without
    /// the per-value dispatch.
    pub(crate) fn push_columns(&mut self, vals: &[f64], n: usize) {
        debug_assert_eq!(vals.len(), self.cols.len() * n);
        self.push_columns_with(n, |j, out| out.copy_from_slice(&vals[j * n..(j + 1) * n]));
    }

    /// [`RowBuilder::push_columns`] with the values of column `j` written by `fill(j, out)`
    /// into `out` (`n` values) when they are needed: a reader decodes straight from its records,
    /// one column (three for positions and colour) at a time in scratch buffers of `n` values
    /// that stay in cache, instead of a whole block of f64 columns.
    pub(crate) fn push_columns_with(&mut self, n: usize, mut fill: impl FnMut(usize, &mut [f64])) {
        if n == 0 {
            return;
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        for s in scratch.iter_mut() {
            s.clear();
            s.resize(n, 0.0);
        }
        let find = |want: &Col| self.cols.iter().position(|c| c == want);
        let (jx, jy, jz) = (find(&Col::X), find(&Col::Y), find(&Col::Z));
        {
            let [sx, sy, sz] = &mut scratch;
            for (j, s) in [(jx, &mut *sx), (jy, &mut *sy), (jz, &mut *sz)] {
                match j {
                    Some(j) => fill(j, s),
                    None => s.fill(0.0),
                }
            }
        }
        let o = match self.origin {
            Some(o) => o,
            None => {
                let o = choose_origin([scratch[0][0], scratch[1][0], scratch[2][0]]);
                self.origin = Some(o);
                self.cloud.origin = o;
                o
            }
        };
        let c = &mut self.cloud;
        {
            let [sx, sy, sz] = &scratch;
            c.xyz.extend(
                sx.iter().zip(sy).zip(sz).map(|((&x, &y), &z)| {
                    [(x - o[0]) as f32, (y - o[1]) as f32, (z - o[2]) as f32]
                }),
            );
        }
        if let Some(v) = c.rgb.as_mut() {
            let (r, g, b) = (find(&Col::Red), find(&Col::Green), find(&Col::Blue));
            let [sr, sg, sb] = &mut scratch;
            for (j, s) in [(r, &mut *sr), (g, &mut *sg), (b, &mut *sb)] {
                match j {
                    Some(j) => fill(j, s),
                    None => s.fill(0.0),
                }
            }
            // (A channel that is absent reads 0.0, and to_u8(0.0) = 0.)
            v.extend(
                sr.iter()
                    .zip(sg.iter())
                    .zip(sb.iter())
                    .map(|((&r, &g), &b)| [to_u8(r), to_u8(g), to_u8(b)]),
            );
        }
        for (j, cj) in self.cols.iter().enumerate() {
            if matches!(
                cj,
                Col::X | Col::Y | Col::Z | Col::Red | Col::Green | Col::Blue | Col::Skip
            ) {
                continue;
            }
            let x = &mut scratch[0];
            fill(j, x);
            let x = &x[..];
            match cj {
                Col::X | Col::Y | Col::Z | Col::Red | Col::Green | Col::Blue | Col::Skip => {}
                Col::Reflectance => c
                    .reflectance
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&v| v as f32)),
                Col::Time => c.time.as_mut().expect("column").extend_from_slice(x),
                Col::LaserId => c
                    .laser_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&v| to_u8(v))),
                Col::ReturnType => c
                    .return_type
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&v| to_u8(v))),
                Col::ScanId => c.scan_id.as_mut().expect("column").extend(
                    x.iter()
                        .map(|&v| v.round().clamp(0.0, f64::from(u32::MAX)) as u32),
                ),
                Col::PassId => c.pass_id.as_mut().expect("column").extend(
                    x.iter()
                        .map(|&v| v.round().clamp(0.0, f64::from(u16::MAX)) as u16),
                ),
                Col::ClusterId => c
                    .cluster_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&v| v.round() as i32)),
                Col::Label => c
                    .label
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&v| v.round() as i32)),
                Col::Extra(_) => c.extra[self.extra_slot[j]].values.extend_from_slice(x),
            }
        }
        self.scratch = scratch;
    }

    /// Takes the cloud built so far and starts a new, empty one with the same schema and origin.
    pub(crate) fn take(&mut self, capacity: usize) -> PointCloud {
        let mut next = RowBuilder::new(self.cols.clone(), self.origin, capacity);
        next.cloud.frame = self.cloud.frame.clone();
        next.cloud.crs_wkt = self.cloud.crs_wkt.clone();
        next.cloud.time_reference = self.cloud.time_reference;
        std::mem::replace(&mut self.cloud, next.cloud)
    }
}

/// Appends `src`'s points to `dst` (same columns — e.g. two chunks of one [`super::CloudReader`];
/// `src` re-expressed on `dst`'s origin).
pub fn append(dst: &mut PointCloud, src: PointCloud) {
    let mut src = src;
    if src.origin != dst.origin {
        src.set_origin(dst.origin);
    }
    fn ext<T>(d: &mut Option<Vec<T>>, s: Option<Vec<T>>) {
        if let (Some(d), Some(s)) = (d.as_mut(), s) {
            d.extend(s);
        }
    }
    dst.xyz.extend(src.xyz);
    ext(&mut dst.reflectance, src.reflectance);
    ext(&mut dst.rgb, src.rgb);
    ext(&mut dst.time, src.time);
    ext(&mut dst.laser_id, src.laser_id);
    ext(&mut dst.return_type, src.return_type);
    ext(&mut dst.scan_id, src.scan_id);
    ext(&mut dst.pass_id, src.pass_id);
    ext(&mut dst.cluster_id, src.cluster_id);
    ext(&mut dst.label, src.label);
    for (d, s) in dst.extra.iter_mut().zip(src.extra) {
        d.values.extend(s.values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn header_names_map() {
        let c = map_names(&names(&["X", "Y", "Z", "R"]));
        assert_eq!(c, vec![Col::X, Col::Y, Col::Z, Col::Reflectance]);
        let c = map_names(&names(&["x", "y", "z", "R", "G", "B"]));
        assert_eq!(c[3..], [Col::Red, Col::Green, Col::Blue]);
        let c = map_names(&names(&["x", "y", "z", "scalar_Intensity", "nx", "red"]));
        assert_eq!(
            c[3..],
            [
                Col::Reflectance,
                Col::Extra("nx".into()),
                // `red` alone is not colour; renamed away from the reserved name
                Col::Extra("red_2".into()),
            ]
        );
        let c = map_names(&names(&["x", "y", "z", "intensity", "reflectance"]));
        assert_eq!(c[3], Col::Reflectance);
        assert_eq!(c[4], Col::Extra("reflectance_2".into()));
    }

    #[test]
    fn repeated_names_get_the_first_free_suffix() {
        let c = map_names(&names(&["x", "y", "z", "a", "a", "a_2", "a", "a_3", "a"]));
        let extra: Vec<&str> = c[3..]
            .iter()
            .map(|c| match c {
                Col::Extra(n) => n.as_str(),
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(extra, ["a", "a_2", "a_2_2", "a_3", "a_3_2", "a_4"]);
        // Many repeats of one name (the fuzz input's case): all unique, suffixes in order.
        let mut many = vec!["x", "y", "z"];
        many.extend(std::iter::repeat_n("e", 5000));
        let c = map_names(&names(&many));
        assert_eq!(c[3], Col::Extra("e".into()));
        assert_eq!(c[4], Col::Extra("e_2".into()));
        assert_eq!(c[5002], Col::Extra("e_5000".into()));
        let unique: HashSet<String> = c.iter().map(|c| format!("{c:?}")).collect();
        assert_eq!(unique.len(), c.len());
    }

    #[test]
    fn unnamed_heuristic() {
        let rows = vec![vec![1.0, 2.0, 3.0, 255.0, 0.0, 17.0]];
        assert_eq!(unnamed_layout(6, &rows)[3], Col::Red);
        let rows = vec![vec![1.0, 2.0, 3.0, 65.5, 0.0, 17.0]];
        assert_eq!(unnamed_layout(6, &rows)[3], Col::Reflectance);
        assert_eq!(unnamed_layout(6, &rows)[5], Col::Extra("col_6".into()));
        assert_eq!(unnamed_layout(4, &[]).len(), 4);
    }
}
