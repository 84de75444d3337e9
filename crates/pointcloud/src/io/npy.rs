//! NumPy `.npy` clouds.
//!
//! **Read**: format versions 1.0, 2.0 and 3.0; a 2-D array `(N, K)`, K ≥ 3, of `f4 f8 i1 i2 i4 i8
//! u1 u2 u4 u8` (or `b1`) in either byte order, C order or Fortran order (Fortran-order data is
//! read whole). NPY holds no column names, so columns are assigned by the unnamed-column heuristic
//! of [`super::columns`] (`x y z [reflectance] [col_5...]`, or `x y z red green blue`). Structured
//! dtypes, 1-D and ≥ 3-D arrays are errors.
//!
//! **Write**: version 1.0, `<f8`, C order, shape `(N, K)` with the columns in
//! [`PointCloud::column_names`] order (`rgb` as three columns `red green blue`), positions as
//! absolute f64 coordinates. Names are not stored: a cloud of `x y z [reflectance]` or `x y z rgb`
//! reads back with the same columns; other columns read back as `col_<k>` extras in order.

use super::columns::{
    Col, Enc, RowBuilder, SAMPLE_ROWS, cloud_columns, encode_records, unnamed_layout,
};
use super::{CloudReader, CloudWriter, file_len, open_file};
use crate::atomic::AtomicFile;
use crate::cloud::PointCloud;
use crate::error::{Error, Location, Result};
use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Rows read and decoded per block.
const READ_BLOCK_ROWS: usize = 1 << 14;

#[derive(Debug, Clone, Copy)]
struct Dtype {
    kind: u8,
    size: usize,
    be: bool,
}

impl Dtype {
    #[inline]
    fn decode(self, b: &[u8]) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                if self.be {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match (self.kind, self.size) {
            (b'f', 4) => get!(f32, 4),
            (b'f', 8) => get!(f64, 8),
            (b'i', 1) => f64::from(b[0] as i8),
            (b'i', 2) => get!(i16, 2),
            (b'i', 4) => get!(i32, 4),
            (b'i', 8) => get!(i64, 8),
            (b'u' | b'b', 1) => f64::from(b[0]),
            (b'u', 2) => get!(u16, 2),
            (b'u', 4) => get!(u32, 4),
            (b'u', 8) => get!(u64, 8),
            _ => f64::NAN,
        }
    }
}

/// A chunked `.npy` reader (see the module docs).
pub struct NpyReader {
    path: PathBuf,
    r: BufReader<File>,
    dtype: Dtype,
    k: usize,
    rows: u64,
    next: u64,
    data_start: u64,
    /// Whole data of a Fortran-order array.
    fortran: Option<Vec<u8>>,
    pending: std::collections::VecDeque<Vec<f64>>,
    builder: RowBuilder,
    buf: Vec<u8>,
    /// Column-major values of one block of rows.
    cols_buf: Vec<f64>,
}

fn err(path: &Path, off: u64, expected: impl Into<String>, found: impl Into<String>) -> Error {
    Error::format(path, Location::Offset(off), expected, found)
}

/// The value after `'key':` in a Python dict literal.
fn dict_value<'a>(h: &'a str, key: &str) -> Option<&'a str> {
    let i = h
        .find(&format!("'{key}'"))
        .or_else(|| h.find(&format!("\"{key}\"")))?;
    let rest = &h[i + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    Some(rest)
}

impl NpyReader {
    /// Opens `path` and parses its header.
    pub fn open(path: &Path) -> Result<NpyReader> {
        let file = open_file(path)?;
        let flen = file_len(path, &file)?;
        let mut r = BufReader::with_capacity(1 << 20, file);
        let mut pre = [0u8; 10];
        if flen < 10 || r.read_exact(&mut pre).is_err() {
            return Err(err(
                path,
                0,
                "the NPY magic \\x93NUMPY and a header",
                format!("a file of {flen} bytes"),
            ));
        }
        if &pre[..6] != MAGIC {
            return Err(err(
                path,
                0,
                "the NPY magic \\x93NUMPY",
                format!("{:?}", String::from_utf8_lossy(&pre[..6])),
            ));
        }
        let major = pre[6];
        let (hlen, start) = match major {
            1 => (u64::from(u16::from_le_bytes([pre[8], pre[9]])), 10u64),
            2 | 3 => {
                let mut b = [0u8; 2];
                r.read_exact(&mut b)
                    .map_err(|_| err(path, 10, "a 4-byte header length", "end of file"))?;
                (
                    u64::from(u32::from_le_bytes([pre[8], pre[9], b[0], b[1]])),
                    12u64,
                )
            }
            v => {
                return Err(err(
                    path,
                    6,
                    "NPY format version 1, 2 or 3",
                    format!("version {v}"),
                ));
            }
        };
        if start + hlen > flen || hlen > 1 << 20 {
            return Err(err(
                path,
                start,
                format!("a header of {hlen} bytes"),
                format!("a file of {flen} bytes"),
            ));
        }
        let mut hb = vec![0u8; hlen as usize];
        r.read_exact(&mut hb).map_err(|e| Error::io(path, e))?;
        let h = String::from_utf8_lossy(&hb).into_owned();
        let bad = |what: &str| {
            err(
                path,
                start,
                what.to_string(),
                format!("header {:?}", h.trim()),
            )
        };
        let descr = dict_value(&h, "descr").ok_or_else(|| bad("a 'descr' key"))?;
        if descr.starts_with('[') {
            return Err(Error::Unsupported {
                path: path.to_path_buf(),
                what: "structured NPY dtypes; save a plain 2-D numeric array (N, K)".into(),
            });
        }
        let q = descr.chars().next().unwrap_or(' ');
        let descr = descr
            .get(q.len_utf8()..)
            .unwrap_or("")
            .split(q)
            .next()
            .ok_or_else(|| bad("a quoted dtype"))?;
        let (be, code) = match descr.as_bytes().first() {
            Some(b'<' | b'|' | b'=') => (false, &descr[1..]),
            Some(b'>') => (true, &descr[1..]),
            _ => (false, descr),
        };
        let kind = code.as_bytes().first().copied().unwrap_or(0);
        let size: usize = code.get(1..).and_then(|s| s.parse().ok()).unwrap_or(0);
        let ok = matches!(
            (kind, size),
            (b'f', 4 | 8) | (b'i' | b'u', 1 | 2 | 4 | 8) | (b'b', 1)
        );
        if !ok {
            return Err(err(
                path,
                start,
                "dtype f4 f8 i1 i2 i4 i8 u1 u2 u4 u8 or b1",
                format!("{descr:?}"),
            ));
        }
        let fortran = dict_value(&h, "fortran_order")
            .ok_or_else(|| bad("a 'fortran_order' key"))?
            .starts_with("True");
        let shape = dict_value(&h, "shape").ok_or_else(|| bad("a 'shape' key"))?;
        let shape = shape
            .strip_prefix('(')
            .and_then(|s| s.split(')').next())
            .ok_or_else(|| bad("a shape tuple"))?;
        let dims: Vec<u64> = shape
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.trim_end_matches('L').parse::<u64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad("integer dimensions"))?;
        let [rows, k] = dims[..] else {
            return Err(err(
                path,
                start,
                "a 2-D array (N, K) with K ≥ 3 columns",
                format!("shape ({shape})"),
            ));
        };
        if k < 3 {
            return Err(err(
                path,
                start,
                "a 2-D array (N, K) with K ≥ 3 columns",
                format!("shape ({shape})"),
            ));
        }
        // One row must fit in the file, even for N = 0: the column layout is built per column
        // (fuzz cloud_npy/crash-d180…: shape (0, 2^63) overflowed its capacity).
        if (k as u128) * (size as u128) > u128::from(flen) {
            return Err(err(
                path,
                start,
                format!("a row of K values of {size} bytes within the file of {flen} bytes"),
                format!("shape ({shape})"),
            ));
        }
        let data_start = start + hlen;
        let need = rows
            .checked_mul(k)
            .and_then(|v| v.checked_mul(size as u64))
            .and_then(|v| v.checked_add(data_start));
        match need {
            Some(end) if end <= flen => {}
            _ => {
                return Err(err(
                    path,
                    flen,
                    format!(
                        "{rows}×{k} values of {size} bytes from byte {data_start} (ending at byte {})",
                        need.map(|e| e.to_string())
                            .unwrap_or_else(|| "beyond 2^64".into())
                    ),
                    format!("end of file at byte {flen} (truncated file)"),
                ));
            }
        }
        let dtype = Dtype { kind, size, be };
        let fortran = if fortran {
            let mut v = vec![0u8; (rows * k) as usize * size];
            r.read_exact(&mut v).map_err(|e| Error::io(path, e))?;
            Some(v)
        } else {
            None
        };
        let mut reader = NpyReader {
            path: path.to_path_buf(),
            r,
            dtype,
            k: k as usize,
            rows,
            next: 0,
            data_start,
            fortran,
            pending: Default::default(),
            cols_buf: Vec::new(),
            builder: RowBuilder::new(vec![], None, 0),
            buf: Vec::new(),
        };
        let mut sample = Vec::new();
        while (sample.len() as u64) < rows.min(SAMPLE_ROWS as u64) {
            sample.push(reader.next_row()?);
        }
        let cols = unnamed_layout(reader.k, &sample);
        reader.pending = sample.into();
        reader.builder = RowBuilder::new(cols, None, 0);
        Ok(reader)
    }

    fn next_row(&mut self) -> Result<Vec<f64>> {
        let (k, sz, i) = (self.k, self.dtype.size, self.next as usize);
        let row = match &self.fortran {
            Some(data) => {
                let n = self.rows as usize;
                (0..k)
                    .map(|j| self.dtype.decode(&data[(j * n + i) * sz..]))
                    .collect()
            }
            None => {
                self.buf.resize(k * sz, 0);
                self.r.read_exact(&mut self.buf).map_err(|_| {
                    err(
                        &self.path,
                        self.data_start + self.next * (k * sz) as u64,
                        format!("row {} of {} values", self.next, k),
                        "end of file (truncated file)",
                    )
                })?;
                self.buf
                    .chunks_exact(sz)
                    .map(|b| self.dtype.decode(b))
                    .collect()
            }
        };
        self.next += 1;
        Ok(row)
    }
}

impl NpyReader {
    /// Reads the next `rows` C-order rows in one read and appends them (the rows of
    /// [`NpyReader::next_row`], decoded column by column).
    fn read_block(&mut self, rows: usize) -> Result<()> {
        let (k, sz) = (self.k, self.dtype.size);
        let row_bytes = k * sz;
        let want = rows * row_bytes;
        self.buf.clear();
        let got = (&mut self.r)
            .take(want as u64)
            .read_to_end(&mut self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        if got < want {
            let bad = self.next + (got / row_bytes.max(1)) as u64;
            return Err(err(
                &self.path,
                self.data_start + bad * row_bytes as u64,
                format!("row {bad} of {k} values"),
                "end of file (truncated file)",
            ));
        }
        let mut vals = std::mem::take(&mut self.cols_buf);
        vals.clear();
        vals.resize(k * rows, 0.0);
        let d = self.dtype;
        for j in 0..k {
            let out = &mut vals[j * rows..(j + 1) * rows];
            for (v, r) in out.iter_mut().zip(self.buf.chunks_exact(row_bytes)) {
                *v = d.decode(&r[j * sz..]);
            }
        }
        self.builder.push_columns(&vals, rows);
        self.cols_buf = vals;
        self.next += rows as u64;
        Ok(())
    }
}

impl CloudReader for NpyReader {
    fn len_hint(&self) -> Option<u64> {
        Some(self.rows)
    }

    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud> {
        let left = self.rows - self.next + self.pending.len() as u64;
        let n = (max_points as u64).min(left) as usize;
        drop(self.builder.take(n));
        let mut left = n;
        while left > 0 {
            if self.pending.is_empty() && self.fortran.is_none() && self.k * self.dtype.size > 0 {
                // C order: a block of rows read at once and decoded column by column.
                let k = left.min(READ_BLOCK_ROWS);
                self.read_block(k)?;
                left -= k;
                continue;
            }
            let row = match self.pending.pop_front() {
                Some(r) => r,
                None => self.next_row()?,
            };
            self.builder.push(&row);
            left -= 1;
        }
        Ok(self.builder.take(0))
    }
}

/// A chunked `.npy` writer (see the module docs).
pub struct NpyWriter {
    file: AtomicFile,
    cols: Vec<Col>,
    total: u64,
    written: u64,
    buf: Vec<u8>,
}

impl NpyWriter {
    /// Starts `path` for `total` rows with the columns of `schema`.
    pub fn create(path: &Path, schema: &PointCloud, total: u64) -> Result<NpyWriter> {
        let cols = cloud_columns(schema);
        let dict = format!(
            "{{'descr': '<f8', 'fortran_order': False, 'shape': ({total}, {}), }}",
            cols.len()
        );
        // Pad so that magic + header is a multiple of 64 bytes, ending with '\n'.
        let mut hlen = dict.len() + 1;
        hlen += (64 - (10 + hlen) % 64) % 64;
        let mut head = Vec::with_capacity(10 + hlen);
        head.extend_from_slice(MAGIC);
        head.extend_from_slice(&[1, 0]);
        head.extend_from_slice(&(hlen as u16).to_le_bytes());
        head.extend_from_slice(dict.as_bytes());
        head.resize(10 + hlen - 1, b' ');
        head.push(b'\n');
        let mut file = AtomicFile::create(path)?;
        file.writer()
            .write_all(&head)
            .map_err(|e| Error::io(path, e))?;
        Ok(NpyWriter {
            file,
            cols,
            total,
            written: 0,
            buf: Vec::with_capacity(1 << 20),
        })
    }
}

impl CloudWriter for NpyWriter {
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()> {
        chunk.validate()?;
        if cloud_columns(chunk) != self.cols {
            return Err(Error::Invalid(
                "NPY chunk columns differ from the first".into(),
            ));
        }
        if self.written + chunk.len() as u64 > self.total {
            return Err(Error::Invalid(format!(
                "more than the {} declared NPY rows",
                self.total
            )));
        }
        let path = self.file.path().to_path_buf();
        // Whole blocks of rows encoded column by column, one write per block.
        let encs = vec![Enc::F64; self.cols.len()];
        let rec = 8 * self.cols.len();
        let block = ((8 << 20) / rec.max(1)).max(1);
        let mut start = 0;
        while start < chunk.len() {
            let n = block.min(chunk.len() - start);
            self.buf.clear();
            self.buf.resize(n * rec, 0);
            encode_records(chunk, &self.cols, &encs, start, n, &mut self.buf);
            self.file
                .writer()
                .write_all(&self.buf)
                .map_err(|e| Error::io(&path, e))?;
            start += n;
        }
        self.buf.clear();
        self.written += chunk.len() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        if self.written != self.total {
            return Err(Error::Invalid(format!(
                "{} rows written to an NPY file declared with {}",
                self.written, self.total
            )));
        }
        self.file.commit()
    }
}
