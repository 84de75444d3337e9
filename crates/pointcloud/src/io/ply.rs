//! PLY (Stanford polygon format) clouds.
//!
//! **Read**: `ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian 1.0`; any scalar
//! property type (`char/int8 uchar/uint8 short/int16 ushort/uint16 int/int32 uint/uint32
//! float/float32 double/float64`); the `vertex` element (x, y, z required) becomes the cloud, other
//! elements before it (and list properties) are skipped record by record, elements after it are not
//! read. Property names map to columns as in [`super::columns`]; 16-bit colours are scaled to 8 bits
//! (`v / 257`). A `comment fruitcloud {json}` line restores origin, frame, CRS and time reference.
//!
//! **Write**: binary little-endian ([`super::Format::Ply`]) or ascii ([`super::Format::PlyAscii`]),
//! hand-written with a bulk buffer. Properties: `x y z` as `float` when the cloud's origin is zero
//! (the f32 offsets are the coordinates, exact) or `double` otherwise (`origin + offset` in f64, so a
//! georeferenced cloud loses nothing); `reflectance float`, `red green blue uchar`, `time double`,
//! `laser_id uchar`, `return_type uchar`, `scan_id uint`, `pass_id ushort`, `cluster_id int`,
//! `label int`, and every extra column as `double scalar_<name>` (CloudCompare's convention).
//! Every column round-trips exactly.

use super::columns::{
    Col, Enc as Ty, RowBuilder, cloud_columns, encode_records, extra_indices, format_rows,
    map_names, value,
};
use super::{CloudReader, CloudWriter, Meta, file_len, open_file};
use crate::atomic::AtomicFile;
use crate::cloud::PointCloud;
use crate::error::{Error, Location, Result};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

/// Longest PLY header accepted [bytes].
const MAX_HEADER_BYTES: u64 = 1 << 20;
/// Records decoded per bulk read.
const BLOCK_RECORDS: usize = 1 << 13;
/// Bytes of binary records encoded per write.
const WRITE_BLOCK_BYTES: usize = 8 << 20;

// A PLY scalar type is one of the binary encoder's record field types (`columns::Enc`).
impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn name(self) -> &'static str {
        match self {
            Ty::I8 => "char",
            Ty::U8 => "uchar",
            Ty::I16 => "short",
            Ty::U16 => "ushort",
            Ty::I32 => "int",
            Ty::U32 => "uint",
            Ty::F32 => "float",
            Ty::F64 => "double",
        }
    }
    /// Decodes one value from `b` (at least `size()` bytes).
    #[inline]
    fn decode(self, b: &[u8], be: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                if be {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }
            }};
        }
        match self {
            Ty::I8 => f64::from(b[0] as i8),
            Ty::U8 => f64::from(b[0]),
            Ty::I16 => f64::from(get!(i16, 2)),
            Ty::U16 => f64::from(get!(u16, 2)),
            Ty::I32 => f64::from(get!(i32, 4)),
            Ty::U32 => f64::from(get!(u32, 4)),
            Ty::F32 => f64::from(get!(f32, 4)),
            Ty::F64 => get!(f64, 8),
        }
    }
}

#[derive(Debug, Clone)]
enum PropKind {
    Scalar(Ty),
    List(Ty, Ty),
}

#[derive(Debug, Clone)]
struct Prop {
    name: String,
    kind: PropKind,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Prop>,
}

impl Element {
    fn fixed_size(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p.kind {
                PropKind::Scalar(t) => Some(t.size()),
                PropKind::List(..) => None,
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Le,
    Be,
}

/// A chunked PLY reader (see the module docs).
pub struct PlyReader {
    path: PathBuf,
    r: BufReader<File>,
    enc: Encoding,
    vertex: Element,
    /// Scale applied to each property's value (16-bit colours → 8 bits).
    scale: Vec<f64>,
    remaining: u64,
    /// Byte offset of the next binary record.
    offset: u64,
    /// Line number of the last ascii line read.
    line: u64,
    builder: RowBuilder,
    buf: Vec<u8>,
    row: Vec<f64>,
    file_len: u64,
    /// Fewest bytes a vertex record can take (bounds allocations by the file size).
    min_rec: u64,
}

fn fmt_err(
    path: &Path,
    loc: Location,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> Error {
    Error::format(path, loc, expected, found)
}

fn clip(s: &str) -> String {
    let s: String = s.chars().take(60).collect();
    format!("{s:?}")
}

impl PlyReader {
    /// Opens `path` and parses its header.
    pub fn open(path: &Path) -> Result<PlyReader> {
        let file = open_file(path)?;
        let flen = file_len(path, &file)?;
        let mut r = BufReader::with_capacity(1 << 20, file);
        let mut line_no = 0u64;
        let mut offset = 0u64;
        let mut enc = None;
        let mut elements: Vec<Element> = Vec::new();
        let mut meta: Option<Meta> = None;
        let mut raw = Vec::new();
        loop {
            raw.clear();
            let n = (&mut r)
                .take(MAX_HEADER_BYTES.saturating_sub(offset) + 1)
                .read_until(b'\n', &mut raw)
                .map_err(|e| Error::io(path, e))?;
            line_no += 1;
            offset += n as u64;
            let loc = Location::Line(line_no);
            if n == 0 || !raw.ends_with(b"\n") {
                let what = if offset > MAX_HEADER_BYTES {
                    format!("a header longer than {MAX_HEADER_BYTES} bytes")
                } else {
                    "end of file".to_string()
                };
                if line_no == 1 && n == 0 {
                    return Err(fmt_err(
                        path,
                        loc,
                        "the PLY magic line \"ply\"",
                        "an empty file",
                    ));
                }
                return Err(fmt_err(
                    path,
                    loc,
                    "a header line ending with \"end_header\"",
                    what,
                ));
            }
            let text = String::from_utf8_lossy(&raw);
            let text = text.trim_end_matches(['\n', '\r']);
            if line_no == 1 {
                if text.trim() != "ply" {
                    return Err(fmt_err(path, loc, "the PLY magic line \"ply\"", clip(text)));
                }
                continue;
            }
            let mut tok = text.split_ascii_whitespace();
            match tok.next() {
                None => continue,
                Some("format") => {
                    let f = tok.next().unwrap_or("");
                    enc = Some(match f {
                        "ascii" => Encoding::Ascii,
                        "binary_little_endian" => Encoding::Le,
                        "binary_big_endian" => Encoding::Be,
                        _ => {
                            return Err(fmt_err(
                                path,
                                loc,
                                "format ascii, binary_little_endian or binary_big_endian",
                                clip(text),
                            ));
                        }
                    });
                }
                Some("comment") => {
                    let rest = text.trim_start()["comment".len()..].trim_start();
                    if let Some(js) = rest.strip_prefix("fruitcloud ") {
                        meta = Meta::from_json(js);
                    }
                }
                Some("obj_info") => {}
                Some("element") => {
                    let name = tok.next();
                    let count = tok.next().and_then(|c| c.parse::<u64>().ok());
                    match (name, count) {
                        (Some(name), Some(count)) => elements.push(Element {
                            name: name.to_string(),
                            count,
                            props: Vec::new(),
                        }),
                        _ => {
                            return Err(fmt_err(
                                path,
                                loc,
                                "\"element <name> <count>\"",
                                clip(text),
                            ));
                        }
                    }
                }
                Some("property") => {
                    let Some(el) = elements.last_mut() else {
                        return Err(fmt_err(
                            path,
                            loc,
                            "an element line before a property",
                            clip(text),
                        ));
                    };
                    let t: Vec<&str> = tok.collect();
                    let prop = match t.as_slice() {
                        ["list", c, i, name] => match (Ty::parse(c), Ty::parse(i)) {
                            (Some(c), Some(i)) if !matches!(c, Ty::F32 | Ty::F64) => Prop {
                                name: name.to_string(),
                                kind: PropKind::List(c, i),
                            },
                            _ => {
                                return Err(fmt_err(
                                    path,
                                    loc,
                                    "an integer count type and a scalar item type",
                                    clip(text),
                                ));
                            }
                        },
                        [ty, name] => match Ty::parse(ty) {
                            Some(t) => Prop {
                                name: name.to_string(),
                                kind: PropKind::Scalar(t),
                            },
                            None => {
                                return Err(fmt_err(
                                    path,
                                    loc,
                                    "a scalar type (char uchar short ushort int uint float double, or int8..float64)",
                                    clip(text),
                                ));
                            }
                        },
                        _ => {
                            return Err(fmt_err(
                                path,
                                loc,
                                "\"property <type> <name>\" or \"property list <count type> <item type> <name>\"",
                                clip(text),
                            ));
                        }
                    };
                    el.props.push(prop);
                }
                Some("end_header") => break,
                Some(_) => {
                    return Err(fmt_err(
                        path,
                        loc,
                        "a header keyword (format, comment, obj_info, element, property, end_header)",
                        clip(text),
                    ));
                }
            }
        }
        let header_loc = Location::Line(line_no);
        let Some(enc) = enc else {
            return Err(fmt_err(
                path,
                header_loc,
                "a format line in the header",
                "none",
            ));
        };
        let Some(vi) = elements.iter().position(|e| e.name == "vertex") else {
            return Err(fmt_err(path, header_loc, "an element \"vertex\"", "none"));
        };
        let vertex = elements[vi].clone();
        let names: Vec<String> = vertex.props.iter().map(|p| p.name.clone()).collect();
        let mut cols = map_names(&names);
        for (c, p) in cols.iter_mut().zip(&vertex.props) {
            if matches!(p.kind, PropKind::List(..)) {
                *c = Col::Skip;
            }
        }
        for (axis, want) in [(Col::X, "x"), (Col::Y, "y"), (Col::Z, "z")] {
            if !cols.contains(&axis) {
                return Err(fmt_err(
                    path,
                    header_loc,
                    format!("a scalar property {want} in element vertex"),
                    format!("properties {}", names.join(" ")),
                ));
            }
        }
        let scale = cols
            .iter()
            .zip(&vertex.props)
            .map(|(c, p)| match (c, &p.kind) {
                (Col::Red | Col::Green | Col::Blue, PropKind::Scalar(Ty::U16)) => 1.0 / 257.0,
                _ => 1.0,
            })
            .collect();
        // Bounded capacity: a binary record takes at least its fixed size, an ascii one 2 bytes
        // per property.
        let min_rec = match (enc, vertex.fixed_size()) {
            (Encoding::Ascii, _) => 2 * vertex.props.len().max(1),
            (_, Some(s)) => s.max(1),
            (_, None) => vertex.props.len().max(1),
        } as u64;
        let mut reader = PlyReader {
            path: path.to_path_buf(),
            r,
            enc,
            scale,
            remaining: vertex.count,
            offset,
            line: line_no,
            builder: RowBuilder::new(cols, meta.as_ref().map(|m| m.origin), 0),
            buf: Vec::new(),
            row: vec![0.0; vertex.props.len()],
            file_len: flen,
            min_rec,
            vertex,
        };
        if let Some(m) = &meta {
            m.apply(&mut reader.builder.cloud);
        }
        // Skip the elements before the vertex element.
        for el in &elements[..vi] {
            reader.skip_element(el)?;
        }
        // A truncated binary vertex block is an error before any point is read.
        if enc != Encoding::Ascii
            && let Some(size) = reader.vertex.fixed_size()
        {
            let need = reader
                .vertex
                .count
                .checked_mul(size as u64)
                .and_then(|b| b.checked_add(reader.offset));
            match need {
                Some(end) if end <= flen => {}
                _ => {
                    return Err(fmt_err(
                        path,
                        Location::Offset(flen),
                        format!(
                            "{} vertices of {size} bytes from byte {} (ending at byte {})",
                            reader.vertex.count,
                            reader.offset,
                            need.map(|e| e.to_string())
                                .unwrap_or_else(|| "beyond 2^64".into())
                        ),
                        format!("end of file at byte {flen} (truncated file)"),
                    ));
                }
            }
        }
        Ok(reader)
    }

    fn eof_err(&self, what: &str) -> Error {
        match self.enc {
            Encoding::Ascii => fmt_err(
                &self.path,
                Location::Line(self.line + 1),
                what.to_string(),
                "end of file (truncated file)",
            ),
            _ => fmt_err(
                &self.path,
                Location::Offset(self.offset),
                what.to_string(),
                format!("end of file at byte {} (truncated file)", self.file_len),
            ),
        }
    }

    fn read_bytes(&mut self, n: usize, what: &str) -> Result<()> {
        if self.offset + n as u64 > self.file_len {
            return Err(self.eof_err(what));
        }
        self.buf.resize(n, 0);
        match self.r.read_exact(&mut self.buf[..n]) {
            Ok(()) => {
                self.offset += n as u64;
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Err(self.eof_err(what)),
            Err(e) => Err(Error::io(&self.path, e)),
        }
    }

    fn read_line(&mut self, what: &str) -> Result<String> {
        loop {
            let mut raw = Vec::new();
            let n = self
                .r
                .read_until(b'\n', &mut raw)
                .map_err(|e| Error::io(&self.path, e))?;
            if n == 0 {
                return Err(self.eof_err(what));
            }
            self.line += 1;
            let s = String::from_utf8(raw).map_err(|_| {
                fmt_err(
                    &self.path,
                    Location::Line(self.line),
                    "ascii text",
                    "non-UTF-8 bytes",
                )
            })?;
            if s.trim().is_empty() {
                continue;
            }
            return Ok(s);
        }
    }

    /// Reads one binary record of `props` into `self.row` (lists skipped).
    fn read_binary_record(&mut self, props: &[Prop], el: &str) -> Result<()> {
        let be = self.enc == Encoding::Be;
        for (j, p) in props.iter().enumerate() {
            match p.kind {
                PropKind::Scalar(t) => {
                    self.read_bytes(t.size(), &format!("property {} of element {el}", p.name))?;
                    if j < self.row.len() {
                        self.row[j] = t.decode(&self.buf, be);
                    }
                }
                PropKind::List(c, i) => {
                    let what = format!("list property {} of element {el}", p.name);
                    self.read_bytes(c.size(), &what)?;
                    let n = c.decode(&self.buf, be);
                    if !(0.0..=f64::from(u32::MAX)).contains(&n) {
                        return Err(fmt_err(
                            &self.path,
                            Location::Offset(self.offset - c.size() as u64),
                            format!("a non-negative list length for {what}"),
                            format!("{n}"),
                        ));
                    }
                    let bytes = n as u64 * i.size() as u64;
                    if self.offset + bytes > self.file_len {
                        return Err(self.eof_err(&what));
                    }
                    let mut left = bytes;
                    while left > 0 {
                        let step = left.min(1 << 16) as usize;
                        self.read_bytes(step, &what)?;
                        left -= step as u64;
                    }
                }
            }
        }
        Ok(())
    }

    /// Parses one ascii record of `props` into `self.row`.
    fn read_ascii_record(&mut self, props: &[Prop], el: &str, keep: bool) -> Result<()> {
        let line = self.read_line(&format!("a record of element {el}"))?;
        let loc = Location::Line(self.line);
        let mut tok = line.split_ascii_whitespace();
        for (j, p) in props.iter().enumerate() {
            let mut next = |what: &str| -> Result<f64> {
                let t = tok.next().ok_or_else(|| {
                    fmt_err(
                        &self.path,
                        loc,
                        format!("a value for {what} of element {el}"),
                        "end of line (too few values)",
                    )
                })?;
                t.parse::<f64>().map_err(|_| {
                    fmt_err(
                        &self.path,
                        loc,
                        format!("a number for {what} of element {el}"),
                        clip(t),
                    )
                })
            };
            match p.kind {
                PropKind::Scalar(_) => {
                    let v = next(&format!("property {}", p.name))?;
                    if keep && j < self.row.len() {
                        self.row[j] = v;
                    }
                }
                PropKind::List(..) => {
                    let n = next(&format!("the length of list {}", p.name))?;
                    if !(n >= 0.0 && n.fract() == 0.0) {
                        return Err(fmt_err(
                            &self.path,
                            loc,
                            format!("a non-negative integer length of list {}", p.name),
                            format!("{n}"),
                        ));
                    }
                    for _ in 0..n as u64 {
                        next(&format!("an item of list {}", p.name))?;
                    }
                }
            }
        }
        if let Some(t) = tok.next() {
            return Err(fmt_err(
                &self.path,
                loc,
                format!("{} values per record of element {el}", props.len()),
                format!("more (next {})", clip(t)),
            ));
        }
        Ok(())
    }

    fn skip_element(&mut self, el: &Element) -> Result<()> {
        match (self.enc, el.fixed_size()) {
            (Encoding::Ascii, _) => {
                for _ in 0..el.count {
                    self.read_ascii_record(&el.props, &el.name, false)?;
                }
            }
            (_, Some(size)) => {
                let bytes = el.count.saturating_mul(size as u64);
                if self.offset.saturating_add(bytes) > self.file_len {
                    return Err(
                        self.eof_err(&format!("{} records of element {}", el.count, el.name))
                    );
                }
                let mut left = bytes;
                while left > 0 {
                    let step = left.min(1 << 20) as usize;
                    self.read_bytes(step, &format!("element {}", el.name))?;
                    left -= step as u64;
                }
            }
            (_, None) => {
                for _ in 0..el.count {
                    self.read_binary_record(&el.props, &el.name)?;
                }
            }
        }
        Ok(())
    }

    fn push_row(&mut self) {
        for (v, s) in self.row.iter_mut().zip(&self.scale) {
            *v *= s;
        }
        self.builder.push(&self.row);
    }
}

impl CloudReader for PlyReader {
    fn len_hint(&self) -> Option<u64> {
        Some(self.vertex.count)
    }

    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud> {
        let n = (max_points as u64).min(self.remaining);
        // Capacity bounded by the bytes left in the file.
        let cap = n.min(self.file_len.saturating_sub(self.offset) / self.min_rec) as usize;
        drop(self.builder.take(cap));
        let vertex = self.vertex.clone();
        match (self.enc, vertex.fixed_size()) {
            (Encoding::Ascii, _) => {
                for _ in 0..n {
                    self.read_ascii_record(&vertex.props, "vertex", true)?;
                    self.push_row();
                }
            }
            (enc, Some(size)) => {
                let be = enc == Encoding::Be;
                let layout: Vec<(usize, Ty)> = {
                    let mut o = 0;
                    vertex
                        .props
                        .iter()
                        .map(|p| {
                            let PropKind::Scalar(t) = p.kind else {
                                unreachable!("fixed size")
                            };
                            let r = (o, t);
                            o += t.size();
                            r
                        })
                        .collect()
                };
                let mut left = n;
                while left > 0 {
                    let k = left.min(BLOCK_RECORDS as u64) as usize;
                    self.read_bytes(k * size, "vertex records")?;
                    // Column by column: each property decoded over the block when the
                    // builder appends it to the cloud (the values of `push_row`, without its
                    // per-value dispatch).
                    let (buf, scale) = (&self.buf, &self.scale);
                    self.builder.push_columns_with(k, |j, out| {
                        let (o, t) = layout[j];
                        decode_column(buf, size, o, t, be, scale[j], out);
                    });
                    left -= k as u64;
                }
            }
            (_, None) => {
                for _ in 0..n {
                    self.read_binary_record(&vertex.props, "vertex")?;
                    self.push_row();
                }
            }
        }
        self.remaining -= n;
        Ok(self.builder.take(0))
    }
}

/// Decodes property `t` at byte `o` of every `size`-byte record of `buf` into `out`, times
/// `scale` (as [`Ty::decode`] then the scale of `push_row`).
fn decode_column(buf: &[u8], size: usize, o: usize, t: Ty, be: bool, scale: f64, out: &mut [f64]) {
    macro_rules! col {
        ($t:ty, $n:expr) => {{
            for (v, rec) in out.iter_mut().zip(buf.chunks_exact(size)) {
                let mut a = [0u8; $n];
                a.copy_from_slice(&rec[o..o + $n]);
                let x = if be {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                };
                *v = f64::from(x) * scale;
            }
        }};
    }
    match t {
        Ty::I8 => col!(i8, 1),
        Ty::U8 => col!(u8, 1),
        Ty::I16 => col!(i16, 2),
        Ty::U16 => col!(u16, 2),
        Ty::I32 => col!(i32, 4),
        Ty::U32 => col!(u32, 4),
        Ty::F32 => col!(f32, 4),
        Ty::F64 => col!(f64, 8),
    }
}

/// A chunked PLY writer (see the module docs).
pub struct PlyWriter {
    file: AtomicFile,
    cols: Vec<Col>,
    types: Vec<Ty>,
    ascii: bool,
    total: u64,
    written: u64,
    buf: Vec<u8>,
    /// Binary records of one block (kept at its length: the next block overwrites it).
    records: Vec<u8>,
}

impl PlyWriter {
    /// Starts `path` for `total` vertices with the columns of `schema`.
    pub fn create(path: &Path, schema: &PointCloud, total: u64, ascii: bool) -> Result<PlyWriter> {
        let cols = cloud_columns(schema);
        let double_xyz = schema.origin != [0.0; 3];
        let types: Vec<Ty> = cols
            .iter()
            .map(|c| match c {
                Col::X | Col::Y | Col::Z => {
                    if double_xyz {
                        Ty::F64
                    } else {
                        Ty::F32
                    }
                }
                Col::Reflectance => Ty::F32,
                Col::Red | Col::Green | Col::Blue | Col::LaserId | Col::ReturnType => Ty::U8,
                Col::ScanId => Ty::U32,
                Col::PassId => Ty::U16,
                Col::ClusterId | Col::Label => Ty::I32,
                Col::Time | Col::Extra(_) | Col::Skip => Ty::F64,
            })
            .collect();
        let mut h = String::new();
        h.push_str("ply\n");
        h.push_str(if ascii {
            "format ascii 1.0\n"
        } else {
            "format binary_little_endian 1.0\n"
        });
        h.push_str("comment written by fruitcloud\n");
        h.push_str(&format!(
            "comment fruitcloud {}\n",
            Meta::of(schema).to_json()
        ));
        h.push_str(&format!("element vertex {total}\n"));
        for (c, t) in cols.iter().zip(&types) {
            let name = match c {
                Col::Extra(n) => format!("scalar_{}", n.replace(char::is_whitespace, "_")),
                c => c.name().to_string(),
            };
            h.push_str(&format!("property {} {name}\n", t.name()));
        }
        h.push_str("end_header\n");
        let mut file = AtomicFile::create(path)?;
        file.writer()
            .write_all(h.as_bytes())
            .map_err(|e| Error::io(path, e))?;
        Ok(PlyWriter {
            file,
            cols,
            types,
            ascii,
            total,
            written: 0,
            buf: Vec::with_capacity(1 << 20),
            records: Vec::new(),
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

impl CloudWriter for PlyWriter {
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()> {
        chunk.validate()?;
        if cloud_columns(chunk) != self.cols {
            return Err(Error::Invalid(format!(
                "PLY chunk has columns {:?}, the file was started with {:?}",
                chunk.column_names(),
                self.cols.iter().map(|c| c.name()).collect::<Vec<_>>()
            )));
        }
        if self.written + chunk.len() as u64 > self.total {
            return Err(Error::Invalid(format!(
                "{} vertices written to a PLY file declared with {}",
                self.written + chunk.len() as u64,
                self.total
            )));
        }
        if !self.ascii {
            // Binary: whole blocks of records encoded column by column, one write per block.
            let rec: usize = self.types.iter().map(|e| e.size()).sum();
            let block = (WRITE_BLOCK_BYTES / rec.max(1)).max(1);
            let mut start = 0;
            while start < chunk.len() {
                let n = block.min(chunk.len() - start);
                // Every byte of the records is written by the encoder: no zeroing.
                let b = &mut self.records;
                b.resize(n * rec, 0);
                b.truncate(n * rec);
                encode_records(chunk, &self.cols, &self.types, start, n, b);
                let path = self.file.path().to_path_buf();
                self.file
                    .writer()
                    .write_all(b)
                    .map_err(|e| Error::io(path, e))?;
                start += n;
            }
            self.written += chunk.len() as u64;
            return Ok(());
        }
        // Ascii: rows formatted in parallel, written in order.
        self.flush_buf()?;
        let extra_idx = extra_indices(chunk, &self.cols);
        let (cols, types) = (&self.cols, &self.types);
        let row = |i: usize, buf: &mut Vec<u8>| {
            for (j, (c, t)) in cols.iter().zip(types).enumerate() {
                let v = value(chunk, c, extra_idx[j], i);
                if j > 0 {
                    buf.push(b' ');
                }
                match t {
                    Ty::F32 => write!(buf, "{}", v as f32).expect("writing to a Vec"),
                    Ty::F64 => write!(buf, "{v}").expect("writing to a Vec"),
                    _ => buf.extend_from_slice(itoa::Buffer::new().format(v as i64).as_bytes()),
                }
            }
            buf.push(b'\n');
        };
        let path = self.file.path().to_path_buf();
        let w = self.file.writer();
        format_rows(chunk.len(), row, |t| w.write_all(t)).map_err(|e| Error::io(path, e))?;
        self.written += chunk.len() as u64;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        self.flush_buf()?;
        if self.written != self.total {
            return Err(Error::Invalid(format!(
                "{} vertices written to a PLY file declared with {}",
                self.written, self.total
            )));
        }
        self.file.commit()
    }
}
