//! MATLAB level-5 `.mat` clouds (LFuji-air `Tree##_H#_F#_S#.mat`: an m×4 double matrix
//! `[X Y Z R]` in global coordinates).
//!
//! **Read**: little- or big-endian level-5 files; top-level variables plain (`miMATRIX`) or
//! zlib-compressed (`miCOMPRESSED`, as MATLAB's default `-v7` writes them). The cloud is the first
//! real, non-sparse, 2-D numeric matrix (any class; any storage type — MATLAB stores doubles in
//! smaller integer types when they fit) with at least 3 columns; each row a point. Its columns are
//! named by a char variable `<name>_columns` (comma-separated names, as this writer stores them)
//! when present, else assigned by the unnamed-column heuristic of [`super::columns`]
//! (`X Y Z R [col_5...]`). HDF5-based v7.3 files are reported as unsupported.
//!
//! **Write**: little-endian level 5, uncompressed: the double matrix m×k of the cloud's columns
//! in [`PointCloud::column_names`] order (`rgb` as `red green blue`, positions absolute), named after
//! the file stem (a valid MATLAB identifier), and a char row `<name>_columns` listing the column
//! names, so every column reads back. A variable is limited to 2³² bytes by the format.

use super::columns::{
    Col, RowBuilder, SAMPLE_ROWS, cloud_columns, extra_indices, map_names, unnamed_layout, value,
};
use super::{CloudReader, CloudWriter, open_file};
use crate::atomic::AtomicFile;
use crate::cloud::PointCloud;
use crate::error::{Error, Location, Result};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MX_CHAR_CLASS: u32 = 4;
const MX_DOUBLE_CLASS: u32 = 6;
/// Header bytes before the first data element.
const HEADER_BYTES: usize = 128;
/// Largest inflation ratio of deflate (bounds decompressed sizes by the compressed size).
const MAX_INFLATE_RATIO: u64 = 1032;
/// Most columns of a numeric variable: the reader lays out every column (a name, a role), so
/// an empty 0×K matrix must not declare billions (fuzz cloud_mat/oom-ecfb…: 2 GB and counting).
const MAX_COLUMNS: usize = 1 << 16;

struct Ctx<'a> {
    path: &'a Path,
    be: bool,
}

impl Ctx<'_> {
    fn u32(&self, b: &[u8]) -> u32 {
        let a = [b[0], b[1], b[2], b[3]];
        if self.be {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        }
    }
    fn err(&self, off: u64, expected: impl Into<String>, found: impl Into<String>) -> Error {
        Error::format(self.path, Location::Offset(off), expected, found)
    }
    /// Parses a data element tag at `pos` of `b`: (type, data start, data len, next element).
    fn tag(&self, b: &[u8], pos: usize, base: u64) -> Result<(u32, usize, usize, usize)> {
        let off = base + pos as u64;
        let Some(t) = b.get(pos..pos + 8) else {
            return Err(self.err(
                off,
                "an 8-byte data element tag",
                format!("end of data at byte {}", base + b.len() as u64),
            ));
        };
        let w0 = self.u32(&t[..4]);
        if w0 >> 16 != 0 {
            // Small data element: type and size packed in one word, data in the next 4 bytes.
            let (ty, n) = (w0 & 0xffff, (w0 >> 16) as usize);
            if n > 4 {
                return Err(self.err(
                    off,
                    "a small data element of at most 4 bytes",
                    format!("{n} bytes"),
                ));
            }
            return Ok((ty, pos + 4, n, pos + 8));
        }
        let n = self.u32(&t[4..]) as usize;
        let start = pos + 8;
        let end = start
            .checked_add(n)
            .filter(|&e| e <= b.len())
            .ok_or_else(|| {
                self.err(
                    off,
                    format!(
                        "a data element of {n} bytes (ending at byte {})",
                        off + 8 + n as u64
                    ),
                    format!(
                        "end of data at byte {} (truncated file)",
                        base + b.len() as u64
                    ),
                )
            })?;
        let next = if w0 == MI_COMPRESSED {
            end
        } else {
            start + n.div_ceil(8) * 8
        };
        Ok((w0, start, n, next.min(b.len())))
    }
    /// Decodes numeric data of mi type `ty` to f64.
    fn numbers(&self, ty: u32, d: &[u8], off: u64) -> Result<Vec<f64>> {
        let be = self.be;
        macro_rules! conv {
            ($t:ty, $n:expr) => {
                d.chunks_exact($n)
                    .map(|c| {
                        let mut a = [0u8; $n];
                        a.copy_from_slice(c);
                        (if be {
                            <$t>::from_be_bytes(a)
                        } else {
                            <$t>::from_le_bytes(a)
                        }) as f64
                    })
                    .collect()
            };
        }
        Ok(match ty {
            MI_INT8 => d.iter().map(|&v| f64::from(v as i8)).collect(),
            MI_UINT8 | MI_UTF8 => d.iter().map(|&v| f64::from(v)).collect(),
            MI_INT16 => conv!(i16, 2),
            MI_UINT16 | MI_UTF16 => conv!(u16, 2),
            MI_INT32 => conv!(i32, 4),
            MI_UINT32 => conv!(u32, 4),
            MI_SINGLE => conv!(f32, 4),
            MI_DOUBLE => conv!(f64, 8),
            MI_INT64 => conv!(i64, 8),
            MI_UINT64 => conv!(u64, 8),
            t => {
                return Err(self.err(
                    off,
                    "a numeric data type (miINT8..miUINT64, miSINGLE, miDOUBLE)",
                    format!("type {t}"),
                ));
            }
        })
    }
}

/// A parsed 2-D variable.
struct Var {
    name: String,
    class: u32,
    rows: usize,
    cols: usize,
    /// Column-major values (numeric classes) or character codes (char class).
    data: Vec<f64>,
}

/// Parses an miMATRIX element's contents `b` (which start at file offset `base`). `None` for
/// variables that cannot be a cloud or a column list (sparse, cell, struct, complex, ≥ 3-D).
fn parse_matrix(cx: &Ctx, b: &[u8], base: u64) -> Result<Option<Var>> {
    if b.is_empty() {
        return Ok(None); // an empty matrix element
    }
    let (ty, s, n, next) = cx.tag(b, 0, base)?;
    if ty != MI_UINT32 || n < 8 {
        return Err(cx.err(
            base,
            "array flags (miUINT32, 8 bytes)",
            format!("type {ty}, {n} bytes"),
        ));
    }
    let flags = cx.u32(&b[s..s + 4]);
    let class = flags & 0xff;
    let complex = flags & 0x800 != 0;
    let dims_off = base + next as u64;
    let (ty, s, n, next) = cx.tag(b, next, base)?;
    if ty != MI_INT32 {
        return Err(cx.err(
            base + next as u64,
            "dimensions (miINT32)",
            format!("type {ty}"),
        ));
    }
    let dims: Vec<usize> = b[s..s + n]
        .chunks_exact(4)
        .map(|c| cx.u32(c) as usize)
        .collect();
    let (ty, s, n, next) = cx.tag(b, next, base)?;
    if ty != MI_INT8 {
        return Err(cx.err(
            base + next as u64,
            "an array name (miINT8)",
            format!("type {ty}"),
        ));
    }
    let name = String::from_utf8_lossy(&b[s..s + n]).into_owned();
    let numeric = (6..=15).contains(&class);
    if complex || dims.len() != 2 || !(numeric || class == MX_CHAR_CLASS) {
        return Ok(None);
    }
    let (rows, cols) = (dims[0], dims[1]);
    if numeric && cols > MAX_COLUMNS {
        return Err(cx.err(
            dims_off,
            format!("a matrix of at most {MAX_COLUMNS} columns (variable {name})"),
            format!("{rows}×{cols}"),
        ));
    }
    let real_off = base + next as u64;
    let (ty, s, n, _) = cx.tag(b, next, base)?;
    let data = cx.numbers(ty, &b[s..s + n], real_off)?;
    if Some(data.len()) != rows.checked_mul(cols) {
        return Err(cx.err(
            real_off,
            format!(
                "{rows}×{cols} = {} values for variable {name}",
                rows.saturating_mul(cols)
            ),
            format!("{} values", data.len()),
        ));
    }
    Ok(Some(Var {
        name,
        class,
        rows,
        cols,
        data,
    }))
}

/// Reads every 2-D numeric or char variable of a level-5 MAT file.
fn parse_file(path: &Path, bytes: &[u8]) -> Result<Vec<Var>> {
    if bytes.len() < HEADER_BYTES {
        return Err(Error::format(
            path,
            Location::Offset(bytes.len() as u64),
            "a 128-byte MAT-file header",
            format!("a file of {} bytes", bytes.len()),
        ));
    }
    let text = String::from_utf8_lossy(&bytes[..116]);
    if text.starts_with("MATLAB 7.3") {
        return Err(Error::Unsupported {
            path: path.to_path_buf(),
            what: "MAT v7.3 (HDF5) files; save with `save(..., '-v7')` or `-v6`".into(),
        });
    }
    let be = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        other => {
            return Err(Error::format(
                path,
                Location::Offset(126),
                "the MAT level-5 endian indicator \"IM\" or \"MI\"",
                format!("{:?}", String::from_utf8_lossy(other)),
            ));
        }
    };
    let cx = Ctx { path, be };
    let mut vars = Vec::new();
    let mut pos = HEADER_BYTES;
    while pos < bytes.len() {
        let (ty, s, n, next) = cx.tag(bytes, pos, 0)?;
        match ty {
            MI_MATRIX => {
                if let Some(v) = parse_matrix(&cx, &bytes[s..s + n], s as u64)? {
                    vars.push(v);
                }
            }
            MI_COMPRESSED => {
                let mut z = flate2::read::ZlibDecoder::new(&bytes[s..s + n]);
                let mut tag = [0u8; 8];
                z.read_exact(&mut tag).map_err(|e| {
                    cx.err(
                        s as u64,
                        "a zlib stream holding a data element",
                        e.to_string(),
                    )
                })?;
                let (ity, ilen) = (cx.u32(&tag[..4]), cx.u32(&tag[4..]) as u64);
                if ity == MI_MATRIX {
                    if ilen > (n as u64).saturating_mul(MAX_INFLATE_RATIO) + 64 {
                        return Err(cx.err(
                            s as u64,
                            format!(
                                "a compressed matrix of at most {} bytes",
                                n as u64 * MAX_INFLATE_RATIO
                            ),
                            format!("a declared size of {ilen} bytes"),
                        ));
                    }
                    let mut inner = vec![0u8; ilen as usize];
                    z.read_exact(&mut inner).map_err(|e| {
                        cx.err(
                            s as u64,
                            format!("{ilen} bytes of compressed matrix data"),
                            format!("{e} (truncated or corrupt zlib stream)"),
                        )
                    })?;
                    // Offsets inside compressed data are reported at the compressed element.
                    if let Some(v) = parse_matrix(&cx, &inner, s as u64)? {
                        vars.push(v);
                    }
                }
            }
            _ => {}
        }
        if next <= pos {
            break;
        }
        pos = next;
    }
    Ok(vars)
}

/// A `.mat` reader; the matrix is decoded whole on open and handed out in chunks.
pub struct MatReader {
    rows: usize,
    k: usize,
    data: Vec<f64>,
    next: usize,
    builder: RowBuilder,
    row: Vec<f64>,
}

impl MatReader {
    /// Opens and decodes `path`.
    pub fn open(path: &Path) -> Result<MatReader> {
        let mut f = open_file(path)?;
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
        let mut vars = parse_file(path, &bytes)?;
        drop(bytes);
        let Some(vi) = vars
            .iter()
            .position(|v| v.class != MX_CHAR_CLASS && v.cols >= 3)
        else {
            let found: Vec<String> = vars
                .iter()
                .map(|v| format!("{} {}×{}", v.name, v.rows, v.cols))
                .collect();
            return Err(Error::format(
                path,
                Location::None,
                "a real 2-D numeric matrix with at least 3 columns (X Y Z ...)",
                if found.is_empty() {
                    "no such variable".to_string()
                } else {
                    format!("variables {}", found.join(", "))
                },
            ));
        };
        let var = vars.swap_remove(vi);
        let names_var = format!("{}_columns", var.name);
        let names: Option<Vec<String>> = vars
            .iter()
            .find(|v| v.class == MX_CHAR_CLASS && (v.name == names_var || v.name == "columns"))
            .map(|v| {
                let s: String = v
                    .data
                    .iter()
                    .map(|&c| char::from_u32(c as u32).unwrap_or('?'))
                    .collect();
                s.split(',').map(|t| t.trim().to_string()).collect()
            })
            .filter(|n: &Vec<String>| n.len() == var.cols);
        let cols = match names {
            Some(n) => map_names(&n),
            None => {
                let sample: Vec<Vec<f64>> = (0..var.rows.min(SAMPLE_ROWS))
                    .map(|i| (0..var.cols).map(|j| var.data[j * var.rows + i]).collect())
                    .collect();
                unnamed_layout(var.cols, &sample)
            }
        };
        Ok(MatReader {
            rows: var.rows,
            k: var.cols,
            data: var.data,
            next: 0,
            row: vec![0.0; cols.len()],
            builder: RowBuilder::new(cols, None, 0),
        })
    }
}

impl CloudReader for MatReader {
    fn len_hint(&self) -> Option<u64> {
        Some(self.rows as u64)
    }

    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud> {
        let n = max_points.min(self.rows - self.next);
        drop(self.builder.take(n));
        for i in self.next..self.next + n {
            for j in 0..self.k {
                self.row[j] = self.data[j * self.rows + i];
            }
            self.builder.push(&self.row);
        }
        self.next += n;
        if self.next == self.rows {
            self.data = Vec::new();
        }
        Ok(self.builder.take(0))
    }
}

/// A `.mat` writer; columns are gathered and written on [`CloudWriter::finish`].
pub struct MatWriter {
    path: PathBuf,
    name: String,
    cols: Vec<Col>,
    data: Vec<Vec<f64>>,
}

/// A MATLAB identifier from a file stem.
fn var_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut s: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s = format!("cloud{s}");
    }
    s.truncate(50);
    s
}

fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().div_ceil(8) * 8, 0);
}

/// The bytes of an miMATRIX element header (flags, dims, name) for a real `class` matrix.
fn matrix_head(class: u32, rows: usize, cols: usize, name: &str) -> Vec<u8> {
    let mut m = Vec::new();
    let mut flags = class.to_le_bytes().to_vec();
    flags.extend_from_slice(&[0; 4]);
    element(&mut m, MI_UINT32, &flags);
    let mut dims = (rows as i32).to_le_bytes().to_vec();
    dims.extend_from_slice(&(cols as i32).to_le_bytes());
    element(&mut m, MI_INT32, &dims);
    element(&mut m, MI_INT8, name.as_bytes());
    m
}

impl MatWriter {
    /// Starts `path` with the columns of `schema` (`total` points expected).
    pub fn create(path: &Path, schema: &PointCloud, total: u64) -> Result<MatWriter> {
        let cols = cloud_columns(schema);
        let cap = usize::try_from(total).unwrap_or(0).min(1 << 24);
        Ok(MatWriter {
            path: path.to_path_buf(),
            name: var_name(path),
            data: vec![Vec::with_capacity(cap); cols.len()],
            cols,
        })
    }
}

impl CloudWriter for MatWriter {
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()> {
        chunk.validate()?;
        if cloud_columns(chunk) != self.cols {
            return Err(Error::Invalid(
                "MAT chunk columns differ from the first".into(),
            ));
        }
        let extra_idx = extra_indices(chunk, &self.cols);
        for (j, c) in self.cols.iter().enumerate() {
            let col = &mut self.data[j];
            col.extend((0..chunk.len()).map(|i| value(chunk, c, extra_idx[j], i)));
        }
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let rows = self.data.first().map_or(0, Vec::len);
        let k = self.cols.len();
        let bytes = rows as u64 * k as u64 * 8;
        if bytes + 1024 > u64::from(u32::MAX) || rows > i32::MAX as usize {
            return Err(Error::Invalid(format!(
                "{rows}×{k} doubles exceed the 2^32-byte limit of a MAT level-5 variable; write LAS, PLY or NPY"
            )));
        }
        let mut file = AtomicFile::create(&self.path)?;
        let path = self.path.clone();
        let io = |e| Error::io(&path, e);
        let mut header =
            b"MATLAB 5.0 MAT-file, Platform: fruitcloud, Created by: fruitcloud".to_vec();
        header.resize(116, b' ');
        header.extend_from_slice(&[0; 8]);
        header.extend_from_slice(&0x0100u16.to_le_bytes());
        header.extend_from_slice(b"IM");
        // The cloud matrix.
        let head = matrix_head(MX_DOUBLE_CLASS, rows, k, &self.name);
        let body_len = head.len() as u64 + 8 + bytes;
        let mut out = header;
        out.extend_from_slice(&MI_MATRIX.to_le_bytes());
        out.extend_from_slice(&(body_len as u32).to_le_bytes());
        out.extend_from_slice(&head);
        out.extend_from_slice(&MI_DOUBLE.to_le_bytes());
        out.extend_from_slice(&(bytes as u32).to_le_bytes());
        let w = file.writer();
        w.write_all(&out).map_err(io)?;
        let mut buf = Vec::with_capacity(1 << 20);
        for col in &self.data {
            for v in col {
                buf.extend_from_slice(&v.to_le_bytes());
                if buf.len() >= 1 << 20 {
                    w.write_all(&buf).map_err(io)?;
                    buf.clear();
                }
            }
        }
        // The column names as a char row vector (UTF-16 code units).
        let names: Vec<&str> = self.cols.iter().map(|c| c.name()).collect();
        let text = names.join(",");
        let units: Vec<u16> = text.encode_utf16().collect();
        let mut data = Vec::with_capacity(units.len() * 2);
        for u in &units {
            data.extend_from_slice(&u.to_le_bytes());
        }
        let mut m = matrix_head(
            MX_CHAR_CLASS,
            1,
            units.len(),
            &format!("{}_columns", self.name),
        );
        element(&mut m, MI_UINT16, &data);
        buf.extend_from_slice(&MI_MATRIX.to_le_bytes());
        buf.extend_from_slice(&(m.len() as u32).to_le_bytes());
        buf.extend_from_slice(&m);
        w.write_all(&buf).map_err(io)?;
        file.commit()
    }
}
