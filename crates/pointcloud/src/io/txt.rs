//! Delimited text clouds (TXT, CSV, XYZ, PTS).
//!
//! **Read**: one point per line; fields separated by commas (when the first data line has a
//! comma), semicolons (when it has one) or else whitespace (spaces, tabs). Empty lines and lines
//! starting with `#` are skipped (a `# fruitcloud {json}` comment restores frame, CRS and time
//! reference); text after a `#` on a data line is a comment. The first non-comment line is a
//! **header row** when any of its fields is not a number (a leading `//`, as CloudCompare writes, is
//! dropped): its names map to columns as in [`super::columns`]. Without a header the columns are
//! assigned by the unnamed-column heuristic of [`super::columns`] (`X Y Z R [extra]` as LFuji-air,
//! `x y z R G B` as Fuji-SfM when the last three are integers 0-255 in the first rows). Every row must
//! have as many fields as the first; a wrong count or a non-numeric field is an error naming the line
//! and the column.
//!
//! **Write**: positions as absolute coordinates with [`super::WriteOptions::txt_decimals`] decimals,
//! reflectance and extra columns in the shortest form that reads back exactly, colour and ids as
//! integers; separated by [`super::WriteOptions::txt_delimiter`] (commas for `.csv` files).
//! - `.csv` files always start with a header row naming the columns ([`super::columns`] names:
//!   `x,y,z,reflectance,time,...`), so every CSV reads back with its column names and opens
//!   named in a spreadsheet, pandas or GDAL. The `# fruitcloud` metadata comment (frame, CRS,
//!   time reference) precedes it only when [`super::WriteOptions::txt_header`] is set: a comment
//!   line is not CSV to most readers.
//! - `.txt`, `.xyz`, `.pts` files stay bare numbers (the layout GRAP's tools and CloudCompare
//!   read) unless [`super::WriteOptions::txt_header`] is set (`fruitcloud convert --header`):
//!   then a `# fruitcloud` comment and a header row.
//!
//! Header names never contain the delimiter, whitespace or `#` (each replaced by `_`), so the
//! header row splits back into the same names. Headerless files of `x y z R` or `x y z R G B` read
//! back with the same columns; write a header for anything else.

use super::columns::{
    Col, RowBuilder, SAMPLE_ROWS, cloud_columns, extra_indices, format_rows, map_names,
    unnamed_layout, value,
};
use super::{CloudReader, CloudWriter, Meta, WriteOptions, open_file};
use crate::atomic::AtomicFile;
use crate::cloud::PointCloud;
use crate::error::{Error, Location, Result};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Delim {
    Comma,
    Semicolon,
    Space,
}

/// A chunked text reader (see the module docs).
pub struct TxtReader {
    path: PathBuf,
    r: BufReader<File>,
    delim: Delim,
    k: usize,
    line: u64,
    /// Parsed rows not yet handed out (the heuristic's sample).
    pending: std::collections::VecDeque<Vec<f64>>,
    builder: RowBuilder,
    done: bool,
    /// Bytes read past the last whole line of the previous block.
    carry: Vec<u8>,
    /// Rows parsed from the last block (row-major, `k` values each) and how many are handed out.
    rows: Vec<f64>,
    rows_out: usize,
    /// The error of a bad line, returned once the rows before it are handed out.
    deferred: Option<Error>,
}

fn clip(s: &str) -> String {
    let s: String = s.chars().take(60).collect();
    format!("{s:?}")
}

fn split(line: &str, d: Delim) -> Vec<&str> {
    match d {
        Delim::Comma => line.split(',').map(str::trim).collect(),
        Delim::Semicolon => line.split(';').map(str::trim).collect(),
        Delim::Space => line.split_ascii_whitespace().collect(),
    }
}

/// The data part of a line: no comment, no line ending; `None` when nothing is left.
fn content(raw: &str) -> Option<&str> {
    let s = raw.split('#').next().unwrap_or("").trim();
    (!s.is_empty()).then_some(s)
}

impl TxtReader {
    /// Opens `path` and reads its header row or first rows.
    pub fn open(path: &Path) -> Result<TxtReader> {
        let file = open_file(path)?;
        let mut r = BufReader::with_capacity(1 << 20, file);
        let mut line_no = 0u64;
        let mut meta = None;
        let mut buf = String::new();
        // First non-comment line.
        let first = loop {
            buf.clear();
            let n = read_line(path, &mut r, &mut buf, line_no + 1)?;
            if n == 0 {
                break None;
            }
            line_no += 1;
            let t = buf.trim_start();
            if let Some(js) = t.strip_prefix("# fruitcloud ") {
                meta = Meta::from_json(js);
            }
            if let Some(c) = content(&buf) {
                break Some(c.to_string());
            }
        };
        let mut reader = TxtReader {
            path: path.to_path_buf(),
            r,
            delim: Delim::Space,
            k: 3,
            line: line_no,
            pending: Default::default(),
            builder: RowBuilder::new(vec![Col::X, Col::Y, Col::Z], None, 0),
            done: false,
            carry: Vec::new(),
            rows: Vec::new(),
            rows_out: 0,
            deferred: None,
        };
        let Some(first) = first else {
            reader.done = true;
            if let Some(m) = &meta {
                m.apply(&mut reader.builder.cloud);
            }
            return Ok(reader);
        };
        let first_line = line_no;
        let stripped = first.strip_prefix("//").unwrap_or(&first);
        reader.delim = if stripped.contains(',') {
            Delim::Comma
        } else if stripped.contains(';') {
            Delim::Semicolon
        } else {
            Delim::Space
        };
        let fields = split(stripped, reader.delim);
        reader.k = fields.len();
        let is_header = fields.iter().any(|f| f.parse::<f64>().is_err());
        let cols = if is_header {
            let names: Vec<String> = fields.iter().map(|s| s.to_string()).collect();
            let cols = map_names(&names);
            for (axis, want) in [(Col::X, "x"), (Col::Y, "y"), (Col::Z, "z")] {
                if !cols.contains(&axis) {
                    return Err(Error::format(
                        path,
                        Location::Line(first_line),
                        format!("a header row naming columns x, y and z (no column {want})"),
                        clip(&first),
                    ));
                }
            }
            cols
        } else {
            if reader.k < 3 {
                return Err(Error::format(
                    path,
                    Location::Line(first_line),
                    "at least 3 numeric columns (x y z)",
                    format!("{} field(s): {}", reader.k, clip(&first)),
                ));
            }
            let row = reader.parse_row(&first, first_line)?;
            reader.pending.push_back(row);
            while reader.pending.len() < SAMPLE_ROWS {
                match reader.next_row()? {
                    Some(row) => reader.pending.push_back(row),
                    None => break,
                }
            }
            let sample: Vec<Vec<f64>> = reader.pending.iter().cloned().collect();
            unnamed_layout(reader.k, &sample)
        };
        reader.builder = RowBuilder::new(cols, meta.as_ref().map(|m| m.origin), 0);
        if let Some(m) = &meta {
            m.apply(&mut reader.builder.cloud);
        }
        Ok(reader)
    }

    fn parse_row(&self, line: &str, line_no: u64) -> Result<Vec<f64>> {
        let fields = split(line, self.delim);
        if fields.len() != self.k {
            return Err(Error::format(
                &self.path,
                Location::Line(line_no),
                format!("{} fields per row (as in the first row)", self.k),
                format!("{} field(s): {}", fields.len(), clip(line)),
            ));
        }
        fields
            .iter()
            .enumerate()
            .map(|(j, f)| {
                f.parse::<f64>().map_err(|_| {
                    Error::format(
                        &self.path,
                        Location::Line(line_no),
                        format!("a number in column {}", j + 1),
                        clip(f),
                    )
                })
            })
            .collect()
    }

    fn next_row(&mut self) -> Result<Option<Vec<f64>>> {
        let mut buf = String::new();
        loop {
            buf.clear();
            let n = read_line(&self.path, &mut self.r, &mut buf, self.line + 1)?;
            if n == 0 {
                return Ok(None);
            }
            self.line += 1;
            if let Some(c) = content(&buf) {
                return self.parse_row(c, self.line).map(Some);
            }
        }
    }
}

fn read_line(path: &Path, r: &mut BufReader<File>, buf: &mut String, line: u64) -> Result<usize> {
    r.read_line(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::InvalidData {
            Error::format(
                path,
                Location::Line(line),
                "UTF-8 text",
                "invalid UTF-8 bytes",
            )
        } else {
            Error::io(path, e)
        }
    })
}

impl CloudReader for TxtReader {
    fn len_hint(&self) -> Option<u64> {
        None
    }

    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud> {
        let mut n = 0usize;
        let k = self.k;
        let mut cols = Vec::new();
        while n < max_points {
            if let Some(row) = self.pending.pop_front() {
                self.builder.push(&row);
                n += 1;
                continue;
            }
            let avail = self.rows.len() / k.max(1) - self.rows_out;
            if avail > 0 {
                // Rows of the parsed block, appended column by column.
                let m = avail.min(max_points - n);
                let rows = &self.rows[self.rows_out * k..(self.rows_out + m) * k];
                cols.clear();
                cols.resize(k * m, 0.0);
                for (i, r) in rows.chunks_exact(k).enumerate() {
                    for (j, &v) in r.iter().enumerate() {
                        cols[j * m + i] = v;
                    }
                }
                self.builder.push_columns(&cols, m);
                self.rows_out += m;
                n += m;
                continue;
            }
            if let Some(e) = self.deferred.take() {
                return Err(e);
            }
            if self.done || k == 0 {
                break;
            }
            self.parse_block()?;
        }
        Ok(self.builder.take(0))
    }
}

/// Bytes read per parsed block of lines.
const PARSE_BLOCK_BYTES: usize = 4 << 20;
/// Bytes of lines parsed per parallel task.
const PARSE_TASK_BYTES: usize = 1 << 18;

/// Calls `f` on each field of `line` as [`split`] cuts it.
#[inline]
fn for_each_field<'a>(line: &'a str, d: Delim, mut f: impl FnMut(&'a str)) {
    match d {
        Delim::Comma => line.split(',').for_each(|x| f(x.trim())),
        Delim::Semicolon => line.split(';').for_each(|x| f(x.trim())),
        Delim::Space => line.split_ascii_whitespace().for_each(f),
    }
}

impl TxtReader {
    /// Parses `line` (line `line_no`, its content) into `out`, as [`TxtReader::parse_row`].
    fn parse_into(&self, line: &str, line_no: u64, out: &mut Vec<f64>) -> Result<()> {
        let start = out.len();
        let mut count = 0usize;
        let mut bad: Option<(usize, &str)> = None;
        for_each_field(line, self.delim, |f| {
            if count < self.k && bad.is_none() {
                match f.parse::<f64>() {
                    Ok(v) => out.push(v),
                    Err(_) => bad = Some((count, f)),
                }
            }
            count += 1;
        });
        if count != self.k {
            out.truncate(start);
            return Err(Error::format(
                &self.path,
                Location::Line(line_no),
                format!("{} fields per row (as in the first row)", self.k),
                format!("{count} field(s): {}", clip(line)),
            ));
        }
        if let Some((j, f)) = bad {
            out.truncate(start);
            return Err(Error::format(
                &self.path,
                Location::Line(line_no),
                format!("a number in column {}", j + 1),
                clip(f),
            ));
        }
        Ok(())
    }

    /// Parses the lines of `piece` (whole lines, the first one numbered `first_line`) into
    /// `out`; stops at the first bad line.
    fn parse_piece(&self, piece: &[u8], first_line: u64, out: &mut Vec<f64>) -> Result<()> {
        let body = piece.strip_suffix(b"\n").unwrap_or(piece);
        for (i, raw) in body.split(|&b| b == b'\n').enumerate() {
            let line_no = first_line + i as u64;
            let text = std::str::from_utf8(raw).map_err(|_| {
                Error::format(
                    &self.path,
                    Location::Line(line_no),
                    "UTF-8 text",
                    "invalid UTF-8 bytes",
                )
            })?;
            if let Some(c) = content(text) {
                self.parse_into(c, line_no, out)?;
            }
        }
        Ok(())
    }

    /// Reads the next block of whole lines and parses it in parallel tasks (rows in file order,
    /// the first error in file order); sets `done` at the end of the file.
    fn parse_block(&mut self) -> Result<()> {
        use rayon::prelude::*;
        let mut data = std::mem::take(&mut self.carry);
        let mut eof = false;
        let end = loop {
            let before = data.len();
            let got = (&mut self.r)
                .take(PARSE_BLOCK_BYTES as u64)
                .read_to_end(&mut data)
                .map_err(|e| Error::io(&self.path, e))?;
            if got == 0 {
                eof = true;
                break data.len();
            }
            if let Some(p) = data[before..].iter().rposition(|&b| b == b'\n') {
                break before + p + 1;
            }
        };
        self.carry = data.split_off(end);
        // Pieces cut after a newline, each with the number of its first line.
        let mut pieces: Vec<(&[u8], u64)> = Vec::new();
        let mut rest: &[u8] = &data;
        let mut line = self.line + 1;
        while !rest.is_empty() {
            let cut = if rest.len() <= PARSE_TASK_BYTES {
                rest.len()
            } else {
                match rest[PARSE_TASK_BYTES..].iter().position(|&b| b == b'\n') {
                    Some(p) => PARSE_TASK_BYTES + p + 1,
                    None => rest.len(),
                }
            };
            let (piece, tail) = rest.split_at(cut);
            let lines = piece.iter().filter(|&&b| b == b'\n').count() as u64
                + u64::from(!piece.ends_with(b"\n"));
            pieces.push((piece, line));
            line += lines;
            rest = tail;
        }
        let parsed: Vec<(Vec<f64>, Result<()>)> = pieces
            .par_iter()
            .map(|&(piece, first)| {
                let mut out = Vec::with_capacity(piece.len() / 8);
                let r = self.parse_piece(piece, first, &mut out);
                (out, r)
            })
            .collect();
        self.rows.clear();
        self.rows_out = 0;
        // The rows before the first bad line are handed out first, then its error (as a
        // line-by-line read would).
        for (rows, r) in parsed {
            self.rows.extend_from_slice(&rows);
            if let Err(e) = r {
                self.deferred = Some(e);
                self.done = true;
                return Ok(());
            }
        }
        self.line = line - 1;
        if eof {
            self.done = true;
        }
        Ok(())
    }
}

/// A chunked text writer (see the module docs).
pub struct TxtWriter {
    file: AtomicFile,
    cols: Vec<Col>,
    delim: String,
    decimals: usize,
    buf: Vec<u8>,
}

impl TxtWriter {
    /// Starts `path` with the columns of `schema`.
    pub fn create(path: &Path, schema: &PointCloud, options: &WriteOptions) -> Result<TxtWriter> {
        let csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let delim = if csv {
            ",".to_string()
        } else if options.txt_delimiter.is_empty() {
            " ".to_string()
        } else {
            options.txt_delimiter.clone()
        };
        let cols = cloud_columns(schema);
        let mut file = AtomicFile::create(path)?;
        let mut head = String::new();
        if options.txt_header {
            head = format!("# fruitcloud {}\n", Meta::of(schema).to_json());
        }
        if csv || options.txt_header {
            let names: Vec<String> = cols.iter().map(|c| header_name(c.name(), &delim)).collect();
            head.push_str(&names.join(&delim));
            head.push('\n');
        }
        if !head.is_empty() {
            file.writer()
                .write_all(head.as_bytes())
                .map_err(|e| Error::io(path, e))?;
        }
        Ok(TxtWriter {
            file,
            cols,
            delim,
            decimals: options.txt_decimals,
            buf: Vec::with_capacity(1 << 20),
        })
    }

    fn flush_buf(&mut self) -> Result<()> {
        let path = self.file.path().to_path_buf();
        self.file
            .writer()
            .write_all(&self.buf)
            .map_err(|e| Error::io(path, e))?;
        self.buf.clear();
        Ok(())
    }
}

/// A column name as written in a header row: the delimiter, whitespace, `,`, `;` and `#` (which
/// would split the row differently or start a comment on reading) become `_`.
fn header_name(name: &str, delim: &str) -> String {
    let delim = delim.trim();
    let mut out: String = name
        .chars()
        .map(|c| {
            if c.is_whitespace() || matches!(c, ',' | ';' | '#') {
                '_'
            } else {
                c
            }
        })
        .collect();
    if !delim.is_empty() && out.contains(delim) {
        out = out.replace(delim, "_");
    }
    out
}

impl CloudWriter for TxtWriter {
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()> {
        chunk.validate()?;
        if cloud_columns(chunk) != self.cols {
            return Err(Error::Invalid(format!(
                "text chunk has columns {:?} unlike the first",
                chunk.column_names()
            )));
        }
        let extra_idx = extra_indices(chunk, &self.cols);
        let d = self.decimals;
        let (cols, delim) = (&self.cols, self.delim.as_bytes());
        let row = |i: usize, buf: &mut Vec<u8>| {
            for (j, c) in cols.iter().enumerate() {
                if j > 0 {
                    buf.extend_from_slice(delim);
                }
                let v = value(chunk, c, extra_idx[j], i);
                match c {
                    Col::X | Col::Y | Col::Z => write!(buf, "{v:.d$}").expect("writing to a Vec"),
                    Col::Reflectance => write!(buf, "{}", v as f32).expect("writing to a Vec"),
                    Col::Time | Col::Extra(_) | Col::Skip => {
                        write!(buf, "{v}").expect("writing to a Vec")
                    }
                    _ => buf.extend_from_slice(itoa::Buffer::new().format(v as i64).as_bytes()),
                }
            }
            buf.push(b'\n');
        };
        let path = self.file.path().to_path_buf();
        let w = self.file.writer();
        format_rows(chunk.len(), row, |t| w.write_all(t)).map_err(|e| Error::io(path, e))
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        self.flush_buf()?;
        self.file.commit()
    }
}
