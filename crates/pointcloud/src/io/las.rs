//! ASPRS LAS 1.2 / 1.4 and LASzip (LAZ) clouds, through the `las` crate (with `laz`).
//!
//! ## Writing
//! - Version [`super::WriteOptions::las_minor_version`] (2 or 4). Point format: LAS 1.4 → 6
//!   (7 with colour); LAS 1.2 → 0 / 1 (with time) / 2 (colour) / 3 (colour and time).
//! - Positions: `X = round((x − offset) / scale)`, `scale` = [`super::WriteOptions::las_scale`]
//!   on all axes (0.1 mm by default), `offset` = the cloud's origin (or, when that leaves a point
//!   beyond the i32 range, the centre of the first chunk's bounds, rounded to a metre). Positions
//!   read back within `scale / 2`.
//! - `reflectance` R: the intensity field holds `round(R · 256)` clamped to 0..=65535 (LAS asks for
//!   intensities normalised to 16 bits; Velodyne reflectivity 0-255 fills the range), and an extra
//!   bytes dimension `reflectance` (f32) holds R exactly, which is what the reader uses.
//! - `time` → the GPS time field (f64, exact; its epoch is [`crate::TimeReference`], kept in the
//!   metadata VLR — not necessarily GPS week or standard time).
//! - `rgb` → the colour fields as 16-bit values `c · 257` (255 → 65535).
//! - `laser_id` (u8), `return_type` (u8), `scan_id` (u32), `pass_id` (u16), `cluster_id` (i32),
//!   `label` (i32) and every extra f64 column → extra bytes (LAS 1.4 "Extra Bytes" descriptors,
//!   VLR `LASF_Spec`/4; names longer than 32 bytes are cut in the descriptor and restored from the
//!   metadata). `pass_id` also goes to the point source id, `laser_id` to the user data byte.
//!   Return number / number of returns are written as 1 / 1.
//! - CRS: LAS 1.4 → a WKT VLR (`LASF_Projection`/2112) of [`PointCloud::crs_wkt`] or
//!   [`crate::Frame::wkt`]; LAS 1.2 → a GeoTIFF key directory (`LASF_Projection`/34735) naming the
//!   EPSG code of a UTM frame.
//! - Metadata VLR `fruitcloud`/1: the JSON of [`super`]'s metadata (origin, frame, CRS, time
//!   reference, columns).
//!
//! ## Reading
//! Files of this writer read back every column exactly (positions within `scale / 2`). Other files:
//! `reflectance` = the raw intensity (or an extra bytes dimension called `reflectance`), `time` =
//! GPS time when the point format has it, `rgb` = colour (16-bit values shifted to 8 bits, unless
//! the first points all fit 8 bits), extra bytes dimensions (any of the ten types, with their scale
//! and offset) by name as above or as extra columns; the frame is recovered from a WKT or GeoTIFF
//! CRS naming a WGS 84 UTM zone. Origin: the metadata's, else zero when the header bounds lie
//! within 10 km of zero, else the floor of the minimum bounds.
//! Before the `las` crate sees a file, the public header block is checked against the file size
//! (a truncated file is reported with the byte offset where the points should end).

use super::{CloudReader, CloudWriter, Meta, WriteOptions, file_len, open_file};
use crate::atomic::AtomicFile;
use crate::cloud::{ExtraColumn, Frame, PointCloud};
use crate::error::{Error, Location, Result};
use ::las as lascrate;
use lascrate::{Builder, Color, Point, Transform, Vector, Version, Vlr};
use std::io::{BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Points decoded per call into the `las` crate.
const BLOCK_POINTS: usize = 1 << 16;
const META_USER: &str = "fruitcloud";
const META_RECORD: u16 = 1;
const EB_USER: &str = "LASF_Spec";
/// The LASzip VLR: user id and record id.
const LASZIP_USER: &str = "laszip encoded";
const LASZIP_RECORD: u16 = 22204;
const EB_RECORD: u16 = 4;
const EB_DESCRIPTOR_BYTES: usize = 192;

/// An extra bytes dimension.
#[derive(Debug, Clone)]
struct Eb {
    name: String,
    /// LAS data type 1..=10 (u8 i8 u16 i16 u32 i32 u64 i64 f32 f64); 0 = undocumented bytes.
    ty: u8,
    offset: usize,
    size: usize,
    scale: f64,
    add: f64,
}

fn eb_size(ty: u8, options: u8) -> usize {
    match ty {
        0 => usize::from(options),
        1 | 2 => 1,
        3 | 4 => 2,
        5 | 6 | 9 => 4,
        7 | 8 | 10 => 8,
        // Deprecated 2- and 3-element arrays (11-30).
        11..=20 => 2 * eb_size(ty - 10, 0),
        21..=30 => 3 * eb_size(ty - 20, 0),
        _ => 0,
    }
}

impl Eb {
    #[inline]
    fn get(&self, b: &[u8]) -> f64 {
        let Some(d) = b.get(self.offset..self.offset + self.size) else {
            return f64::NAN;
        };
        macro_rules! g {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&d[..$n]);
                <$t>::from_le_bytes(a) as f64
            }};
        }
        let raw = match self.ty {
            1 => f64::from(d[0]),
            2 => f64::from(d[0] as i8),
            3 => g!(u16, 2),
            4 => g!(i16, 2),
            5 => g!(u32, 4),
            6 => g!(i32, 4),
            7 => g!(u64, 8),
            8 => g!(i64, 8),
            9 => g!(f32, 4),
            10 => g!(f64, 8),
            _ => return f64::NAN,
        };
        raw * self.scale + self.add
    }
}

impl Eb {
    /// [`Eb::get`] of the extra bytes at `base` of every `rec`-byte record of `buf`, appended to
    /// `out` (one typed loop instead of a dispatch per value).
    fn column(&self, buf: &[u8], rec: usize, base: usize, out: &mut Vec<f64>) {
        let recs = buf.chunks_exact(rec);
        let at = base + self.offset;
        let known = matches!(self.ty, 1..=10);
        if !known || base > rec || at + self.size > rec {
            // (Eb::get: the bytes are missing or the type undocumented.)
            out.extend(recs.map(|r| self.get(&r[base..])));
            return;
        }
        let (scale, add) = (self.scale, self.add);
        macro_rules! col {
            ($t:ty, $n:expr) => {{
                out.extend(recs.map(|r| {
                    let mut a = [0u8; $n];
                    a.copy_from_slice(&r[at..at + $n]);
                    (<$t>::from_le_bytes(a) as f64) * scale + add
                }))
            }};
        }
        match self.ty {
            1 => out.extend(recs.map(|r| f64::from(r[at]) * scale + add)),
            2 => out.extend(recs.map(|r| f64::from(r[at] as i8) * scale + add)),
            3 => col!(u16, 2),
            4 => col!(i16, 2),
            5 => col!(u32, 4),
            6 => col!(i32, 4),
            7 => col!(u64, 8),
            8 => col!(i64, 8),
            9 => col!(f32, 4),
            _ => col!(f64, 8),
        }
    }
}

/// Parses the extra bytes descriptors of a VLR's data.
fn parse_eb(data: &[u8]) -> Vec<Eb> {
    let mut out = Vec::new();
    let mut offset = 0;
    for d in data.chunks_exact(EB_DESCRIPTOR_BYTES) {
        let (ty, options) = (d[2], d[3]);
        let size = eb_size(ty, options);
        let name_bytes = &d[4..36];
        let end = name_bytes.iter().position(|&b| b == 0).unwrap_or(32);
        let name = String::from_utf8_lossy(&name_bytes[..end])
            .trim()
            .to_string();
        let f = |o: usize| f64::from_le_bytes(d[o..o + 8].try_into().expect("8 bytes"));
        let scale = if options & 8 != 0 && f(112) != 0.0 {
            f(112)
        } else {
            1.0
        };
        let add = if options & 16 != 0 { f(136) } else { 0.0 };
        if (1..=10).contains(&ty) {
            out.push(Eb {
                name,
                ty,
                offset,
                size,
                scale,
                add,
            });
        }
        offset += size;
    }
    out
}

fn eb_descriptor(name: &str, ty: u8, description: &str) -> Vec<u8> {
    let mut d = vec![0u8; EB_DESCRIPTOR_BYTES];
    d[2] = ty;
    let n = name.as_bytes();
    let n = &n[..n.len().min(32)];
    d[4..4 + n.len()].copy_from_slice(n);
    let t = description.as_bytes();
    let t = &t[..t.len().min(32)];
    d[160..160 + t.len()].copy_from_slice(t);
    d
}

/// The UTM frame named by a WKT (a `UTM zone NNx` name or an EPSG 326zz/327zz authority).
pub fn frame_from_wkt(wkt: &str) -> Option<Frame> {
    if let Some(i) = wkt.find("UTM zone ") {
        let rest = &wkt[i + 9..];
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        let hemi = rest[digits.len()..].chars().next();
        if let (Ok(zone), Some(h)) = (digits.parse::<u8>(), hemi)
            && (1..=60).contains(&zone)
            && (h == 'N' || h == 'S')
        {
            return Some(Frame::Utm {
                zone,
                north: h == 'N',
            });
        }
    }
    // The last EPSG authority is the CRS's own.
    let i = wkt.rfind("\"EPSG\"")?;
    let code: String = wkt[i + 6..]
        .chars()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(|c| c.is_ascii_digit())
        .collect();
    frame_from_epsg(code.parse().ok()?)
}

fn frame_from_epsg(code: u32) -> Option<Frame> {
    let (north, zone) = match code {
        32601..=32660 => (true, code - 32600),
        32701..=32760 => (false, code - 32700),
        _ => return None,
    };
    Some(Frame::Utm {
        zone: zone as u8,
        north,
    })
}

/// The EPSG code of a GeoTIFF key directory's ProjectedCSTypeGeoKey (3072).
pub(crate) fn epsg_from_geotiff(data: &[u8]) -> Option<u32> {
    let w: Vec<u16> = data
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let n = usize::from(*w.get(3)?);
    for k in 0..n {
        let e = w.get(4 + 4 * k..8 + 4 * k)?;
        if e[0] == 3072 && e[1] == 0 {
            return Some(u32::from(e[3]));
        }
    }
    None
}

/// What the public header block says, checked against the file size.
struct RawHeader {
    offset_to_points: u64,
    record_len: u64,
    count: u64,
    compressed: bool,
}

fn check_header(path: &Path, flen: u64, b: &[u8]) -> Result<RawHeader> {
    let err = |off: u64, e: String, f: String| Error::format(path, Location::Offset(off), e, f);
    if b.len() < 227 {
        return Err(err(
            b.len() as u64,
            "a LAS public header block of at least 227 bytes".into(),
            format!("a file of {flen} bytes"),
        ));
    }
    if &b[..4] != b"LASF" {
        return Err(err(
            0,
            "the LAS signature \"LASF\"".into(),
            format!("{:?}", String::from_utf8_lossy(&b[..4])),
        ));
    }
    let (major, minor) = (b[24], b[25]);
    if major != 1 || minor > 4 {
        return Err(err(
            24,
            "LAS version 1.0 to 1.4".into(),
            format!("{major}.{minor}"),
        ));
    }
    let u16_at = |o: usize| u64::from(u16::from_le_bytes([b[o], b[o + 1]]));
    let u32_at = |o: usize| u64::from(u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes")));
    let header_size = u16_at(94);
    let offset_to_points = u32_at(96);
    let n_vlrs = u32_at(100);
    let format_id = b[104];
    let record_len = u16_at(105);
    let mut count = u32_at(107);
    let min_header = match minor {
        0..=2 => 227,
        3 => 235,
        _ => 375,
    };
    if header_size < min_header || header_size > flen {
        return Err(err(
            94,
            format!("a header size of at least {min_header} bytes within the file"),
            format!("{header_size}"),
        ));
    }
    if minor >= 4 && b.len() >= 375 {
        let c64 = u64::from_le_bytes(b[247..255].try_into().expect("8 bytes"));
        if c64 > 0 {
            count = c64;
        }
        let evlr_start = u64::from_le_bytes(b[235..243].try_into().expect("8 bytes"));
        let n_evlrs = u32_at(243);
        if n_evlrs > 0 && evlr_start.saturating_add(n_evlrs.saturating_mul(60)) > flen {
            return Err(err(
                235,
                format!("{n_evlrs} extended VLRs from byte {evlr_start} within the file"),
                format!("a file of {flen} bytes"),
            ));
        }
    }
    if offset_to_points < header_size || offset_to_points > flen {
        return Err(err(
            96,
            format!("an offset to point data between {header_size} and the file size {flen}"),
            format!("{offset_to_points}"),
        ));
    }
    if n_vlrs.saturating_mul(54) > offset_to_points - header_size {
        return Err(err(
            100,
            format!(
                "at most {} VLRs before the point data at byte {offset_to_points}",
                (offset_to_points - header_size) / 54
            ),
            format!("{n_vlrs}"),
        ));
    }
    // `las` sizes the point data as offset + count × record length in u64 (its count: the legacy
    // field when non-zero, else the 1.4 one) and overflows on absurd counts, compressed or not.
    let legacy = u32_at(107);
    let las_count = if legacy != 0 { legacy } else { count };
    if las_count
        .checked_mul(record_len)
        .and_then(|v| v.checked_add(offset_to_points))
        .is_none()
    {
        let at = if legacy != 0 { 107 } else { 247 };
        return Err(err(
            at,
            format!("a point count whose {record_len}-byte records fit in 2^64 bytes"),
            format!("{las_count}"),
        ));
    }
    let compressed = format_id & 0xc0 != 0;
    let base = format_id & 0x3f;
    if base > 10 {
        return Err(err(
            104,
            "point data format 0 to 10".into(),
            format!("{format_id}"),
        ));
    }
    let min_len = [20u64, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67][base as usize];
    if record_len < min_len {
        return Err(err(
            105,
            format!("a point record of at least {min_len} bytes for format {base}"),
            format!("{record_len}"),
        ));
    }
    if !compressed {
        let end = count
            .checked_mul(record_len)
            .and_then(|v| v.checked_add(offset_to_points));
        match end {
            Some(e) if e <= flen => {}
            _ => {
                return Err(err(
                    flen,
                    format!(
                        "{count} point records of {record_len} bytes from byte {offset_to_points} (ending at byte {})",
                        end.map(|e| e.to_string())
                            .unwrap_or_else(|| "beyond 2^64".into())
                    ),
                    format!("end of file at byte {flen} (truncated file)"),
                ));
            }
        }
    }
    Ok(RawHeader {
        offset_to_points,
        record_len,
        count,
        compressed,
    })
}

/// Layers per LASzip v3 item type (the "layered" chunks of point formats 6–10): Point14 9,
/// RGB14 1, RGBNIR14 2, Wavepacket14 1, Byte14 one per byte. `None` for v1/v2 items.
fn laz_item_layers(item_type: u16, size: u16) -> Option<u64> {
    match item_type {
        10 => Some(9),
        11 | 13 => Some(1),
        12 => Some(2),
        14 => Some(u64::from(size)),
        _ => None,
    }
}

/// The (type, size) of each 6-byte LASzip item record (type, size, version) in `desc`.
fn laszip_items(desc: &[u8]) -> impl Iterator<Item = (u16, u16)> + '_ {
    desc.chunks_exact(6).map(|it| {
        (
            u16::from_le_bytes([it[0], it[1]]),
            u16::from_le_bytes([it[2], it[3]]),
        )
    })
}

/// How many points `laz` 0.12 decodes from each chunk of a layered LAZ file. It does not use the
/// count stored in the chunk: a fixed chunk size holds that many points; variable-size chunks
/// hold their chunk-table entry's count, and without a readable table (or past a zero entry)
/// the first chunk never ends.
enum LazChunkPoints {
    Fixed(u64),
    Table(Vec<u64>),
    FirstOnly,
}

impl LazChunkPoints {
    /// From the LASzip VLR as `laz` reads it and, for variable-size chunks, the chunk table's
    /// counts ([`laz_chunk_table_counts`]).
    fn new(lv: Option<&laz::LazVlr>, table: Option<&[u64]>) -> Self {
        match (lv, table) {
            (Some(lv), _) if !lv.uses_variable_size_chunks() => {
                Self::Fixed(u64::from(lv.chunk_size()))
            }
            (Some(_), Some(t)) => Self::table(t.to_vec()),
            _ => Self::FirstOnly,
        }
    }

    /// Variable-size chunks of the chunk table's counts. A zero entry is a chunk `laz` never
    /// leaves (it ends a chunk when its count is reached): the table ends there.
    fn table(mut counts: Vec<u64>) -> Self {
        if let Some(z) = counts.iter().position(|&n| n == 0) {
            counts.truncate(z + 1);
            counts[z] = u64::MAX;
        }
        Self::Table(counts)
    }

    /// Points in chunk `k`; `None` when `laz` reads no chunk `k`.
    fn of(&self, k: u64) -> Option<u64> {
        match self {
            Self::Fixed(c) => Some(*c),
            Self::Table(t) => t.get(usize::try_from(k).ok()?).copied(),
            Self::FirstOnly => (k == 0).then_some(u64::MAX),
        }
    }
}

/// Walks the layered (LASzip v3) chunks of a LAZ file before decoding: each chunk is the first
/// point raw (`record_len` bytes), a u32 point count, one u32 size per layer and the layers.
/// The `laz` crate allocates and zero-fills every declared layer size before reading it, so a
/// hostile size (up to 4 GiB per layer) costs seconds and gigabytes; here every chunk's layers
/// must fit in the bytes before the chunk table (or the end of the file). The chunks walked are
/// the ones `laz` reads, counted as it counts them ([`LazChunkPoints`]), not by the count stored
/// in each chunk (fuzz cloud_laz/oom-173b…: chunk size 1 and 5 points, the first chunk claiming
/// all 5, so the walk stopped there while `laz` zero-filled a 4 GiB layer of a later one).
fn check_laz_layers(
    path: &Path,
    flen: u64,
    raw: &RawHeader,
    vlr: &[u8],
    per_chunk: &LazChunkPoints,
) -> Result<()> {
    let err = |off: u64, e: String, f: String| Error::format(path, Location::Offset(off), e, f);
    if vlr.len() < 34 {
        return Ok(()); // the las crate has refused it already
    }
    let n_items = usize::from(u16::from_le_bytes([vlr[32], vlr[33]]));
    let Some(desc) = vlr.get(34..34 + 6 * n_items) else {
        return Ok(());
    };
    let mut layers = 0u64;
    for (kind, size) in laszip_items(desc) {
        match laz_item_layers(kind, size) {
            Some(l) => layers += l,
            None => return Ok(()), // v1/v2 items: decoded as the bytes are read
        }
    }
    if layers == 0 || raw.count == 0 {
        return Ok(());
    }
    let mut f = open_file(path)?;
    let mut word = [0u8; 8];
    let start = raw.offset_to_points;
    f.seek(SeekFrom::Start(start))
        .map_err(|e| Error::io(path, e))?;
    f.read_exact(&mut word).map_err(|e| Error::io(path, e))?;
    let table = i64::from_le_bytes(word);
    let end = if table > 0 && (table as u64) > start + 8 && (table as u64) <= flen {
        table as u64
    } else {
        flen
    };
    let head = raw.record_len + 4 + 4 * layers;
    let (mut pos, mut points, mut chunk) = (start + 8, 0u64, 0u64);
    let mut buf = vec![0u8; (4 + 4 * layers) as usize];
    while points < raw.count {
        let Some(in_chunk) = per_chunk.of(chunk) else {
            break;
        };
        if pos + head > end {
            return Err(err(
                pos,
                format!(
                    "the head of LAZ chunk {chunk} ({head} bytes: first point, count, {layers} layer sizes) before byte {end}"
                ),
                format!("{} bytes", end - pos),
            ));
        }
        f.seek(SeekFrom::Start(pos + raw.record_len))
            .map_err(|e| Error::io(path, e))?;
        f.read_exact(&mut buf).map_err(|e| Error::io(path, e))?;
        let sizes: u64 = buf[4..]
            .chunks_exact(4)
            .map(|b| u64::from(u32::from_le_bytes(b.try_into().expect("4 bytes"))))
            .sum();
        if pos + head + sizes > end {
            return Err(err(
                pos + raw.record_len + 4,
                format!(
                    "LAZ chunk {chunk}'s {layers} layers within the {} bytes before byte {end}",
                    end - pos - head
                ),
                format!("layer sizes summing to {sizes} bytes (a corrupt chunk)"),
            ));
        }
        // Each non-empty layer starts an arithmetic decoder with its first 4 bytes (big-endian)
        // as the code value, which must lie below the initial interval length, 0xFFFF_FFFF: no
        // encoder writes FF FF FF FF there, and from it `laz` 0.12's symbol decoder drifts out
        // of its tables (fuzz cloud_laz/crash-4fb9…: `index out of bounds` in `decoders.rs`).
        let mut layer = pos + head;
        for (k, b) in buf[4..].chunks_exact(4).enumerate() {
            let size = u64::from(u32::from_le_bytes(b.try_into().expect("4 bytes")));
            if size >= 4 {
                let mut init = [0u8; 4];
                f.seek(SeekFrom::Start(layer))
                    .map_err(|e| Error::io(path, e))?;
                f.read_exact(&mut init).map_err(|e| Error::io(path, e))?;
                if init == [0xff; 4] {
                    return Err(err(
                        layer,
                        format!(
                            "LAZ chunk {chunk}'s layer {k} starting with an arithmetic code value below FF FF FF FF"
                        ),
                        "FF FF FF FF (no LASzip encoder writes it; a corrupt chunk)".into(),
                    ));
                }
            }
            layer += size;
        }
        points = points.saturating_add(in_chunk.max(1));
        pos += head + sizes;
        chunk += 1;
    }
    Ok(())
}

/// Checks the variable length records before the `las` crate reads them. `las` 0.9 sizes an
/// extended VLR's data by its u64 length before reading it (fuzz cloud_las/crash-7112…: an
/// 8.4e18-byte allocation), so the EVLR it reads (the first, when a LAS 1.4 header declares
/// any) must end within the file. A LASzip VLR must declare at least one item: `laz` 0.12
/// panics on none (cloud_laz/crash-cb1d…: `There should be at least one LazItem`); with LASzip
/// v3 (layered) items its compressor must be a chunked one (cloud_laz/oom-45b3…).
fn check_vlrs(path: &Path, flen: u64, b: &[u8], raw: &RawHeader) -> Result<()> {
    let err = |off: u64, e: String, f: String| Error::format(path, Location::Offset(off), e, f);
    let mut f = open_file(path)?;
    let mut read_at = |off: u64, buf: &mut [u8]| -> Result<bool> {
        if off.checked_add(buf.len() as u64).is_none_or(|e| e > flen) {
            return Ok(false);
        }
        f.seek(SeekFrom::Start(off))
            .and_then(|_| f.read_exact(buf))
            .map_err(|e| Error::io(path, e))?;
        Ok(true)
    };
    if b[25] >= 4 && b.len() >= 247 {
        let start = u64::from_le_bytes(b[235..243].try_into().expect("8 bytes"));
        let n = u32::from_le_bytes(b[243..247].try_into().expect("4 bytes"));
        let mut len = [0u8; 8];
        if start > 0 && n > 0 && read_at(start.saturating_add(20), &mut len)? {
            let len = u64::from_le_bytes(len);
            let left = flen.saturating_sub(start + 60);
            if len > left {
                return Err(err(
                    start + 20,
                    format!(
                        "an extended VLR ending within the file ({left} bytes after its header)"
                    ),
                    format!("a record length of {len} bytes"),
                ));
            }
        }
    }
    if !raw.compressed {
        return Ok(());
    }
    let n_vlrs = u32::from_le_bytes(b[100..104].try_into().expect("4 bytes"));
    let mut pos = u64::from(u16::from_le_bytes([b[94], b[95]]));
    let mut head = [0u8; 54];
    for _ in 0..n_vlrs {
        if !read_at(pos, &mut head)? {
            break; // `las` reports the truncated VLR
        }
        let len = u64::from(u16::from_le_bytes([head[20], head[21]]));
        // The user id as `las` reads it: up to its first NUL (fuzz cloud_laz/crash-d5d1…:
        // `laszip encoded\0\x80` is the LASzip VLR to `las`, so it is to this check too).
        let uid = &head[2..18];
        let uid = &uid[..uid.iter().position(|&c| c == 0).unwrap_or(uid.len())];
        let laszip = uid == LASZIP_USER.as_bytes()
            && u16::from_le_bytes([head[18], head[19]]) == LASZIP_RECORD;
        let mut items = [0u8; 2];
        if laszip && len >= 34 && read_at(pos + 54 + 32, &mut items)? {
            let n_items = u64::from(u16::from_le_bytes(items));
            if n_items == 0 {
                return Err(err(
                    pos + 54 + 32,
                    "a LASzip VLR declaring at least one item".into(),
                    "0 items".into(),
                ));
            }
            // LASzip v3 items (types 10-14, point formats 6-10) are layered: each chunk holds
            // its point count and layer sizes after the first point, and the chunk table offset
            // comes first. The pointwise compressor (1) has neither, so `laz` would read the
            // layer sizes from other bytes than the ones [`check_laz_layers`] checks (fuzz
            // cloud_laz/oom-45b3…: a 4 GiB layer zero-filled). No LASzip writer pairs them.
            let mut compressor = [0u8; 2];
            let mut desc = vec![0u8; 6 * n_items.min(len.saturating_sub(34) / 6) as usize];
            if read_at(pos + 54, &mut compressor)? && read_at(pos + 54 + 34, &mut desc)? {
                check_laszip_items(path, pos + 54 + 34, &desc, raw.record_len)?;
                let compressor = u16::from_le_bytes(compressor);
                let layered =
                    laszip_items(&desc).any(|(kind, size)| laz_item_layers(kind, size).is_some());
                if layered && !matches!(compressor, 2 | 3) {
                    return Err(err(
                        pos + 54,
                        "a chunked LASzip compressor (2 or 3) for LASzip v3 items (point formats 6-10)"
                            .into(),
                        format!("compressor {compressor}"),
                    ));
                }
            }
        }
        pos += 54 + len;
    }
    Ok(())
}

/// Checks the item list of a LASzip VLR (6 bytes per item: type, size, version; `at` is the file
/// offset of the first) against the point record it describes, as LASzip's `check_items` does:
/// every item of a fixed-size type has that size, and the sizes add up to the record length.
/// `laz` 0.12 does not check: it splits each point record by the items' sizes and panicked on
/// `split_at_mut` when they overran it (fuzz cloud_laz/crash-2e9d…: a Point14 item of 23 bytes,
/// items of 41 bytes for a 48-byte record).
fn check_laszip_items(path: &Path, at: u64, desc: &[u8], record_len: u64) -> Result<()> {
    let mut sum = 0u64;
    for (k, (kind, size)) in laszip_items(desc).enumerate() {
        // LASzip item types: 0 Byte, 6 Point10, 7 GpsTime11, 8 Rgb12, 9 Wavepacket13,
        // 10 Point14, 11 Rgb14, 12 RgbNir14, 13 Wavepacket14, 14 Byte14.
        let fixed = match kind {
            6 => Some((20, "Point10")),
            7 => Some((8, "GpsTime11")),
            8 => Some((6, "Rgb12")),
            9 => Some((29, "Wavepacket13")),
            10 => Some((30, "Point14")),
            11 => Some((6, "Rgb14")),
            12 => Some((8, "RgbNir14")),
            13 => Some((29, "Wavepacket14")),
            _ => None,
        };
        let off = at + 6 * k as u64;
        if let Some((want, name)) = fixed
            && size != want
        {
            return Err(Error::format(
                path,
                Location::Offset(off + 2),
                format!("a LASzip {name} item (type {kind}) of {want} bytes"),
                format!("{size} bytes"),
            ));
        }
        sum += u64::from(size);
    }
    if !desc.is_empty() && sum != record_len {
        return Err(Error::format(
            path,
            Location::Offset(at),
            format!("LASzip items adding up to the point record length of {record_len} bytes"),
            format!("{} items of {sum} bytes", desc.len() / 6),
        ));
    }
    Ok(())
}

/// The point count of each entry of the chunk table of a LAZ file with variable-size chunks (chunk
/// size 0 in the LASzip VLR), read with `laz`'s own reader as its decompressor reads it. `None`
/// for fixed-size chunks, an empty cloud, or a table `laz` cannot read (then `las` reports the
/// file).
fn laz_chunk_table_counts(
    path: &Path,
    raw: &RawHeader,
    lv: Option<&laz::LazVlr>,
) -> Result<Option<Vec<u64>>> {
    let Some(lv) = lv.filter(|lv| lv.uses_variable_size_chunks() && raw.count > 0) else {
        return Ok(None);
    };
    let mut f = open_file(path)?;
    f.seek(SeekFrom::Start(raw.offset_to_points))
        .map_err(|e| Error::io(path, e))?;
    Ok(
        guard(path, || laz::laszip::ChunkTable::read_from(&mut f, lv))?
            .ok()
            .map(|t| t.as_ref().iter().map(|e| e.point_count).collect()),
    )
}

/// Checks that the chunk table of a LAZ file with variable-size chunks covers the header's points
/// (`table`: [`laz_chunk_table_counts`]): `laz` 0.12 looks each new chunk's point count up in the
/// table and indexed past its end (a panic, release builds too) when the table held fewer
/// (fuzz cloud_laz/crash-a521…: an empty table for 2 points).
fn check_laz_variable_chunks(path: &Path, raw: &RawHeader, table: Option<&[u64]>) -> Result<()> {
    let Some(table) = table else {
        return Ok(());
    };
    let points = table.iter().fold(0u64, |a, &n| a.saturating_add(n));
    if points < raw.count {
        return Err(Error::format(
            path,
            Location::Offset(raw.offset_to_points),
            format!(
                "a LAZ chunk table of variable-size chunks holding the header's {} points",
                raw.count
            ),
            format!("{} chunks of {points} points", table.len()),
        ));
    }
    Ok(())
}

/// Checks the chunk count of a LAZ file's chunk table before the `laz` crate reads it: `laz`
/// 0.12 reserves 16 bytes per declared chunk up front (fuzz cloud_laz/crash-3705…: 2.8e9 chunks,
/// a 45 GB allocation). Every chunk starts with its first point raw, so the point data before
/// the table holds at most `bytes / record_len` chunks, and an empty last one. The table is found as `laz` finds it:
/// the i64 at the start of the point data, else the file's last 8 bytes; without one (or when
/// it cannot be read) `laz` reports the file itself.
fn check_laz_chunk_table(path: &Path, flen: u64, raw: &RawHeader) -> Result<()> {
    let start = raw.offset_to_points;
    let mut f = open_file(path)?;
    let mut i64_at = |off: u64| -> Result<Option<i64>> {
        if off.checked_add(8).is_none_or(|e| e > flen) {
            return Ok(None);
        }
        let mut w = [0u8; 8];
        f.seek(SeekFrom::Start(off))
            .and_then(|_| f.read_exact(&mut w))
            .map_err(|e| Error::io(path, e))?;
        Ok(Some(i64::from_le_bytes(w)))
    };
    let Some(mut table) = i64_at(start)? else {
        return Ok(());
    };
    if table <= start as i64 {
        match i64_at(flen.saturating_sub(8))? {
            Some(t) if flen >= 8 && t > start as i64 => table = t,
            _ => return Ok(()),
        }
    }
    let table = table as u64;
    let Some(word) = i64_at(table)? else {
        return Ok(());
    };
    let chunks = (word as u64) >> 32;
    let bytes = table.saturating_sub(start + 8);
    // A writer may close with an empty chunk (the `laz` crate does for an empty cloud).
    let most = bytes / raw.record_len.max(1) + 1;
    if chunks > most {
        return Err(Error::format(
            path,
            Location::Offset(table + 4),
            format!(
                "a LAZ chunk table of at most {most} chunks (each but an empty last one starts with a {}-byte point; {bytes} bytes of point data before the table)",
                raw.record_len
            ),
            format!("{chunks} chunks"),
        ));
    }
    // The entries are arithmetic-coded after the version and count: the decoder's first 4 bytes
    // (its code value) must lie below FF FF FF FF, as for the layers of [`check_laz_layers`]
    // (fuzz cloud_laz/crash-1c0b…: `index out of bounds` in `laz` 0.12's `decoders.rs`).
    let mut init = [0u8; 4];
    if chunks > 0 && table.checked_add(12).is_some_and(|e| e <= flen) {
        f.seek(SeekFrom::Start(table + 8))
            .and_then(|_| f.read_exact(&mut init))
            .map_err(|e| Error::io(path, e))?;
        if init == [0xff; 4] {
            return Err(Error::format(
                path,
                Location::Offset(table + 8),
                "LAZ chunk table entries starting with an arithmetic code value below FF FF FF FF",
                "FF FF FF FF (no LASzip encoder writes it; a corrupt chunk table)",
            ));
        }
    }
    Ok(())
}

/// Where each extra bytes dimension goes.
#[derive(Debug, Clone)]
enum Target {
    Reflectance,
    LaserId,
    ReturnType,
    ScanId,
    PassId,
    ClusterId,
    Label,
    Extra(usize),
}

/// A chunked LAS/LAZ reader (see the module docs).
pub struct LasReader {
    path: PathBuf,
    reader: Option<lascrate::Reader>,
    raw: RawHeader,
    read: u64,
    meta: Option<Meta>,
    origin: [f64; 3],
    frame: Frame,
    crs_wkt: Option<String>,
    ebs: Vec<(Eb, Target)>,
    extra_names: Vec<String>,
    has_time: bool,
    has_rgb: bool,
    /// Colour values shifted right by 8 (16-bit storage); decided on the first points.
    rgb_shift: Option<bool>,
    has_reflectance_eb: bool,
    points: Vec<Point>,
    /// Uncompressed files are decoded here in bulk (the `las` crate only parses the header).
    raw_src: Option<BufReader<std::fs::File>>,
    layout: RawLayout,
    buf: Vec<u8>,
}

/// Byte layout of an uncompressed point record.
#[derive(Debug, Clone, Copy, Default)]
struct RawLayout {
    rec: usize,
    time_off: Option<usize>,
    rgb_off: Option<usize>,
    eb_off: usize,
    scale: [f64; 3],
    offset: [f64; 3],
}

/// Standard record length of point formats 0..=10 [bytes] (extra bytes follow).
const STANDARD_LEN: [usize; 11] = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67];

impl RawLayout {
    fn new(format_id: u8, rec: u64, t: &Vector<Transform>) -> RawLayout {
        let id = usize::from(format_id & 0x3f).min(10);
        RawLayout {
            rec: rec as usize,
            time_off: match id {
                1 | 3 | 4 | 5 => Some(20),
                6..=10 => Some(22),
                _ => None,
            },
            rgb_off: match id {
                2 => Some(20),
                3 | 5 => Some(28),
                7 | 8 | 10 => Some(30),
                _ => None,
            },
            eb_off: STANDARD_LEN[id],
            scale: [t.x.scale, t.y.scale, t.z.scale],
            offset: [t.x.offset, t.y.offset, t.z.offset],
        }
    }
}

#[inline]
fn le_u16(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
#[inline]
fn le_i32(b: &[u8], o: usize) -> i32 {
    i32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}
#[inline]
fn le_f64(b: &[u8], o: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[o..o + 8]);
    f64::from_le_bytes(a)
}

impl LasReader {
    /// Opens `path` (LAS or LAZ, told apart by the header) and checks its header.
    pub fn open(path: &Path) -> Result<LasReader> {
        let mut file = open_file(path)?;
        let flen = file_len(path, &file)?;
        let mut head = Vec::with_capacity(375);
        (&mut file)
            .take(375)
            .read_to_end(&mut head)
            .map_err(|e| Error::io(path, e))?;
        let raw = check_header(path, flen, &head)?;
        check_vlrs(path, flen, &head, &raw)?;
        if raw.compressed {
            check_laz_chunk_table(path, flen, &raw)?;
        }
        file.seek(SeekFrom::Start(0))
            .map_err(|e| Error::io(path, e))?;
        let reader = guard(path, || {
            lascrate::Reader::new(BufReader::with_capacity(1 << 20, file))
        })?
        .map_err(|e| {
            let expected = if raw.compressed {
                "LAZ data with a readable LASzip VLR and chunk table"
            } else {
                "a valid LAS header and VLRs"
            };
            Error::format(
                path,
                Location::Offset(flen),
                expected,
                format!("{e} (truncated or corrupt file of {flen} bytes)"),
            )
        })?;
        let header = reader.header().clone();
        let meta = header
            .all_vlrs()
            .find(|v| v.user_id == META_USER && v.record_id == META_RECORD)
            .and_then(|v| Meta::from_json(&String::from_utf8_lossy(&v.data)));
        let ebs_raw = header
            .all_vlrs()
            .find(|v| v.user_id == EB_USER && v.record_id == EB_RECORD)
            .map(|v| parse_eb(&v.data))
            .unwrap_or_default();
        let eb_room = usize::from(header.point_format().extra_bytes);
        let mut ebs = Vec::new();
        let mut extra_names: Vec<String> = Vec::new();
        let mut has_reflectance_eb = false;
        for eb in ebs_raw {
            if eb.offset + eb.size > eb_room {
                continue;
            }
            let lname = eb.name.to_ascii_lowercase();
            let target = match lname.as_str() {
                "reflectance" if !has_reflectance_eb => {
                    has_reflectance_eb = true;
                    Target::Reflectance
                }
                "laser_id" | "ring" => Target::LaserId,
                "return_type" => Target::ReturnType,
                "scan_id" => Target::ScanId,
                "pass_id" => Target::PassId,
                "cluster_id" => Target::ClusterId,
                "label" => Target::Label,
                _ => {
                    // Restore names cut at 32 bytes from the metadata's column list.
                    let full = meta
                        .as_ref()
                        .and_then(|m| {
                            m.columns
                                .iter()
                                .find(|c| c.len() > 32 && c.starts_with(&eb.name))
                                .cloned()
                        })
                        .unwrap_or_else(|| eb.name.clone());
                    extra_names.push(full);
                    Target::Extra(extra_names.len() - 1)
                }
            };
            if ebs.iter().any(|(_, t): &(Eb, Target)| {
                std::mem::discriminant(t) == std::mem::discriminant(&target)
                    && !matches!(target, Target::Extra(_))
            }) {
                continue;
            }
            ebs.push((eb, target));
        }
        let fmt = header.point_format();
        let (has_time, has_rgb) = match &meta {
            Some(m) => (
                fmt.has_gps_time && m.columns.iter().any(|c| c == "time"),
                fmt.has_color && m.columns.iter().any(|c| c == "rgb"),
            ),
            None => (fmt.has_gps_time, fmt.has_color),
        };
        let crs_wkt = header.get_wkt_crs_bytes().map(|b| {
            String::from_utf8_lossy(b)
                .trim_end_matches('\0')
                .trim()
                .to_string()
        });
        let mut frame = crs_wkt.as_deref().and_then(frame_from_wkt);
        if frame.is_none() {
            frame = header
                .all_vlrs()
                .find(|v| v.user_id == "LASF_Projection" && v.record_id == 34735)
                .and_then(|v| epsg_from_geotiff(&v.data))
                .and_then(frame_from_epsg);
        }
        let b = header.bounds();
        let origin = match &meta {
            Some(m) => m.origin,
            None => {
                let lo = [b.min.x, b.min.y, b.min.z];
                let hi = [b.max.x, b.max.y, b.max.z];
                if lo
                    .iter()
                    .chain(&hi)
                    .all(|v| v.is_finite() && v.abs() < 10_000.0)
                    || raw.count == 0
                {
                    [0.0; 3]
                } else {
                    lo.map(|v| if v.is_finite() { v.floor() } else { 0.0 })
                }
            }
        };
        let (frame, crs_wkt) = match &meta {
            Some(m) => (m.frame.clone(), m.crs_wkt.clone()),
            None => (frame.unwrap_or_default(), crs_wkt.filter(|s| !s.is_empty())),
        };
        let layout = RawLayout::new(
            head.get(104).copied().unwrap_or(0),
            raw.record_len,
            header.transforms(),
        );
        let (reader, raw_src) = if raw.compressed {
            if let Some(v) = header
                .all_vlrs()
                .find(|v| v.user_id == LASZIP_USER && v.record_id == LASZIP_RECORD)
            {
                let lv = laz::LazVlr::read_from(v.data.as_slice()).ok();
                let table = laz_chunk_table_counts(path, &raw, lv.as_ref())?;
                let per_chunk = LazChunkPoints::new(lv.as_ref(), table.as_deref());
                check_laz_layers(path, flen, &raw, &v.data, &per_chunk)?;
                check_laz_variable_chunks(path, &raw, table.as_deref())?;
            }
            (Some(reader), None)
        } else {
            drop(reader);
            let mut f = open_file(path)?;
            f.seek(SeekFrom::Start(raw.offset_to_points))
                .map_err(|e| Error::io(path, e))?;
            (None, Some(BufReader::with_capacity(1 << 16, f)))
        };
        Ok(LasReader {
            path: path.to_path_buf(),
            reader,
            raw_src,
            layout,
            buf: Vec::new(),
            raw,
            read: 0,
            rgb_shift: meta.as_ref().map(|_| true),
            meta,
            origin,
            frame,
            crs_wkt,
            ebs,
            extra_names,
            has_time,
            has_rgb,
            has_reflectance_eb,
            points: Vec::new(),
        })
    }

    fn empty_chunk(&self, cap: usize) -> PointCloud {
        let has = |n: &str| match &self.meta {
            Some(m) => m.columns.iter().any(|c| c == n),
            None => true,
        };
        let has_eb = |want: fn(&Target) -> bool| self.ebs.iter().any(|(_, t)| want(t));
        let mut c = PointCloud {
            origin: self.origin,
            frame: self.frame.clone(),
            crs_wkt: self.crs_wkt.clone(),
            xyz: Vec::with_capacity(cap),
            ..Default::default()
        };
        if let Some(m) = &self.meta {
            c.time_reference = m.time_reference;
        }
        if has("reflectance") {
            c.reflectance = Some(Vec::with_capacity(cap));
        }
        if self.has_rgb {
            c.rgb = Some(Vec::with_capacity(cap));
        }
        if self.has_time {
            c.time = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::LaserId)) {
            c.laser_id = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::ReturnType)) {
            c.return_type = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::ScanId)) {
            c.scan_id = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::PassId)) {
            c.pass_id = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::ClusterId)) {
            c.cluster_id = Some(Vec::with_capacity(cap));
        }
        if has_eb(|t| matches!(t, Target::Label)) {
            c.label = Some(Vec::with_capacity(cap));
        }
        c.extra = self
            .extra_names
            .iter()
            .map(|n| ExtraColumn {
                name: n.clone(),
                values: Vec::with_capacity(cap),
            })
            .collect();
        c
    }

    fn convert_points(&mut self, c: &mut PointCloud) {
        if self.has_rgb && self.rgb_shift.is_none() {
            let wide = self.points.iter().any(|p| {
                p.color
                    .is_some_and(|k| k.red > 255 || k.green > 255 || k.blue > 255)
            });
            self.rgb_shift = Some(wide);
        }
        let points = std::mem::take(&mut self.points);
        for p in &points {
            let k = p.color.unwrap_or_default();
            self.push_point(
                c,
                [p.x, p.y, p.z],
                p.intensity,
                [k.red, k.green, k.blue],
                p.gps_time.unwrap_or(0.0),
                &p.extra_bytes,
            );
        }
        self.points = points;
    }

    /// Decodes uncompressed records of `self.buf`, column by column (the values of
    /// [`LasReader::push_point`] per record, without its per-point dispatch).
    fn decode_raw(&mut self, c: &mut PointCloud) {
        let l = self.layout;
        let buf = std::mem::take(&mut self.buf);
        let rgb = |r: &[u8]| match l.rgb_off {
            Some(o) => [le_u16(r, o), le_u16(r, o + 2), le_u16(r, o + 4)],
            None => [0; 3],
        };
        if self.has_rgb && self.rgb_shift.is_none() {
            let wide = buf
                .chunks_exact(l.rec)
                .any(|r| rgb(r).iter().any(|&v| v > 255));
            self.rgb_shift = Some(wide);
        }
        let recs = || buf.chunks_exact(l.rec);
        let o = self.origin;
        c.xyz.extend(recs().map(|r| {
            let p = [0, 1, 2].map(|k| f64::from(le_i32(r, 4 * k)) * l.scale[k] + l.offset[k]);
            [
                (p[0] - o[0]) as f32,
                (p[1] - o[1]) as f32,
                (p[2] - o[2]) as f32,
            ]
        }));
        if !self.has_reflectance_eb
            && let Some(v) = c.reflectance.as_mut()
        {
            v.extend(recs().map(|r| f32::from(le_u16(r, 12))));
        }
        if let Some(v) = c.rgb.as_mut() {
            let shift = if self.rgb_shift == Some(true) { 8 } else { 0 };
            let f = |x: u16| (x >> shift).min(255) as u8;
            v.extend(recs().map(|r| rgb(r).map(f)));
        }
        if let Some(v) = c.time.as_mut() {
            match l.time_off {
                Some(t) => v.extend(recs().map(|r| le_f64(r, t))),
                None => v.extend(recs().map(|_| 0.0)),
            }
        }
        let mut x = Vec::new();
        for (e, t) in &self.ebs {
            x.clear();
            e.column(&buf, l.rec, l.eb_off, &mut x);
            match t {
                Target::Reflectance => {
                    if let Some(r) = c.reflectance.as_mut() {
                        r.extend(x.iter().map(|&x| x as f32));
                    }
                }
                Target::LaserId => c
                    .laser_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x.clamp(0.0, 255.0) as u8)),
                Target::ReturnType => c
                    .return_type
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x.clamp(0.0, 255.0) as u8)),
                Target::ScanId => c
                    .scan_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x.clamp(0.0, f64::from(u32::MAX)) as u32)),
                Target::PassId => c
                    .pass_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x.clamp(0.0, 65535.0) as u16)),
                Target::ClusterId => c
                    .cluster_id
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x as i32)),
                Target::Label => c
                    .label
                    .as_mut()
                    .expect("column")
                    .extend(x.iter().map(|&x| x as i32)),
                Target::Extra(k) => c.extra[*k].values.extend_from_slice(&x),
            }
        }
        self.buf = buf;
    }

    #[inline]
    fn push_point(
        &self,
        c: &mut PointCloud,
        p: [f64; 3],
        intensity: u16,
        k: [u16; 3],
        time: f64,
        eb: &[u8],
    ) {
        let o = self.origin;
        c.xyz.push([
            (p[0] - o[0]) as f32,
            (p[1] - o[1]) as f32,
            (p[2] - o[2]) as f32,
        ]);
        if !self.has_reflectance_eb
            && let Some(r) = c.reflectance.as_mut()
        {
            r.push(f32::from(intensity));
        }
        if let Some(v) = c.rgb.as_mut() {
            let shift = if self.rgb_shift == Some(true) { 8 } else { 0 };
            let f = |x: u16| (x >> shift).min(255) as u8;
            v.push([f(k[0]), f(k[1]), f(k[2])]);
        }
        if let Some(v) = c.time.as_mut() {
            v.push(time);
        }
        for (e, t) in &self.ebs {
            let x = e.get(eb);
            match t {
                Target::Reflectance => {
                    if let Some(r) = c.reflectance.as_mut() {
                        r.push(x as f32);
                    }
                }
                Target::LaserId => c
                    .laser_id
                    .as_mut()
                    .expect("column")
                    .push(x.clamp(0.0, 255.0) as u8),
                Target::ReturnType => c
                    .return_type
                    .as_mut()
                    .expect("column")
                    .push(x.clamp(0.0, 255.0) as u8),
                Target::ScanId => c
                    .scan_id
                    .as_mut()
                    .expect("column")
                    .push(x.clamp(0.0, f64::from(u32::MAX)) as u32),
                Target::PassId => c
                    .pass_id
                    .as_mut()
                    .expect("column")
                    .push(x.clamp(0.0, 65535.0) as u16),
                Target::ClusterId => c.cluster_id.as_mut().expect("column").push(x as i32),
                Target::Label => c.label.as_mut().expect("column").push(x as i32),
                Target::Extra(k) => c.extra[*k].values.push(x),
            }
        }
    }
}

/// Runs `f`, turning a panic inside the `las`/`laz` crates into a format error.
fn guard<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        Error::format(
            path,
            Location::None,
            "LAS/LAZ data the las/laz crates can decode",
            "data that made the decoder fail (corrupt file)",
        )
    })
}

impl CloudReader for LasReader {
    fn len_hint(&self) -> Option<u64> {
        Some(self.raw.count)
    }

    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud> {
        let left = self.raw.count - self.read;
        let n = (max_points as u64).min(left);
        let mut c = self.empty_chunk(n.min(1 << 24) as usize);
        let mut done = 0u64;
        if let Some(mut src) = self.raw_src.take() {
            let rec = self.layout.rec;
            while done < n {
                let k = (n - done).min(BLOCK_POINTS as u64) as usize;
                self.buf.resize(k * rec, 0);
                let at = self.read + done;
                if let Err(e) = src.read_exact(&mut self.buf) {
                    return Err(Error::format(
                        &self.path,
                        Location::Offset(self.raw.offset_to_points + at * self.raw.record_len),
                        format!(
                            "point records {at}..{} of {}",
                            at + k as u64,
                            self.raw.count
                        ),
                        format!("{e} (truncated file)"),
                    ));
                }
                self.decode_raw(&mut c);
                done += k as u64;
            }
            self.raw_src = Some(src);
            self.read += n;
            return Ok(c);
        }
        while done < n {
            let k = (n - done).min(BLOCK_POINTS as u64);
            let Some(mut reader) = self.reader.take() else {
                return Err(Error::format(
                    &self.path,
                    Location::None,
                    "a readable LAS file",
                    "a decoder that failed before",
                ));
            };
            let mut points = std::mem::take(&mut self.points);
            points.clear();
            let res = guard(&self.path, || {
                let r = reader.read_points_into(k, &mut points);
                (reader, points, r)
            })?;
            let (reader, points, r) = res;
            self.reader = Some(reader);
            self.points = points;
            let at = self.read + done + self.points.len() as u64;
            let location = if self.raw.compressed {
                Location::None
            } else {
                Location::Offset(self.raw.offset_to_points + at * self.raw.record_len)
            };
            let got = match r {
                Ok(got) => got,
                Err(e) => {
                    return Err(Error::format(
                        &self.path,
                        location,
                        format!("point record {at} of {}", self.raw.count),
                        e.to_string(),
                    ));
                }
            };
            if got < k {
                return Err(Error::format(
                    &self.path,
                    location,
                    format!("point record {at} of {}", self.raw.count),
                    "end of the point data (truncated file)",
                ));
            }
            self.convert_points(&mut c);
            done += k;
        }
        self.read += n;
        Ok(c)
    }
}

/// `Write + Seek` over an [`AtomicFile`], owned so the `las` writer can hold it.
struct Sink(AtomicFile);

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.writer().write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.0.writer().write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.writer().flush()
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.writer().seek(pos)
    }
}

/// The extra bytes layout written for a cloud's columns.
#[derive(Debug, Clone, Copy)]
enum Field {
    Reflectance,
    LaserId,
    ReturnType,
    ScanId,
    PassId,
    ClusterId,
    Label,
    Extra(usize),
}

/// Where the point records go.
enum Out {
    /// LAZ through the `las`/`laz` crates.
    Laz(Box<lascrate::Writer<Sink>>),
    /// Uncompressed records encoded here in bulk; the header is rewritten on finish.
    Raw(Box<RawOut>),
}

struct RawOut {
    sink: Sink,
    header: lascrate::Header,
    extended: bool,
    has_time_field: bool,
    buf: Vec<u8>,
    min: [i32; 3],
    max: [i32; 3],
}

/// A chunked LAS/LAZ writer (see the module docs).
pub struct LasWriter {
    path: PathBuf,
    out: Out,
    fields: Vec<Field>,
    extra_names: Vec<String>,
    has_time: bool,
    has_rgb: bool,
    eb_len: usize,
    transforms: Vector<Transform>,
    written: u64,
    points: Vec<Point>,
}

impl LasWriter {
    /// Starts `path` with the columns, origin and CRS of `schema`.
    pub fn create(
        path: &Path,
        schema: &PointCloud,
        compressed: bool,
        options: &WriteOptions,
    ) -> Result<LasWriter> {
        let minor = options.las_minor_version;
        if minor != 2 && minor != 4 {
            return Err(Error::Invalid(format!(
                "las_minor_version must be 2 (LAS 1.2) or 4 (LAS 1.4), not {minor}"
            )));
        }
        let scale = options.las_scale;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::Invalid(format!(
                "las_scale must be a positive number of metres, not {scale}"
            )));
        }
        // Offset: the origin, unless the first chunk's points would overflow i32 counts from it.
        let limit = f64::from(i32::MAX) * scale * 0.999;
        let mut offset = schema.origin;
        if let Some((lo, hi)) = schema.bounds()
            && (0..3)
                .any(|k| (lo[k] - offset[k]).abs() > limit || (hi[k] - offset[k]).abs() > limit)
        {
            offset = [0, 1, 2].map(|k| ((lo[k] + hi[k]) / 2.0).round());
        }
        let transforms = Vector {
            x: Transform {
                scale,
                offset: offset[0],
            },
            y: Transform {
                scale,
                offset: offset[1],
            },
            z: Transform {
                scale,
                offset: offset[2],
            },
        };
        let has_time = schema.time.is_some();
        let has_rgb = schema.rgb.is_some();
        let mut fields = Vec::new();
        let mut descr = Vec::new();
        let mut eb_len = 0;
        let mut add = |f: Field, name: &str, ty: u8, size: usize, what: &str| {
            fields.push(f);
            descr.extend(eb_descriptor(name, ty, what));
            eb_len += size;
        };
        if schema.reflectance.is_some() {
            add(
                Field::Reflectance,
                "reflectance",
                9,
                4,
                "reflectance R [%] (exact)",
            );
        }
        if schema.laser_id.is_some() {
            add(Field::LaserId, "laser_id", 1, 1, "laser channel");
        }
        if schema.return_type.is_some() {
            add(
                Field::ReturnType,
                "return_type",
                1,
                1,
                "1 strongest 2 last 3 both",
            );
        }
        if schema.scan_id.is_some() {
            add(Field::ScanId, "scan_id", 5, 4, "scanner rotation index");
        }
        if schema.pass_id.is_some() {
            add(Field::PassId, "pass_id", 3, 2, "acquisition pass");
        }
        if schema.cluster_id.is_some() {
            add(Field::ClusterId, "cluster_id", 6, 4, "cluster id, -1 noise");
        }
        if schema.label.is_some() {
            add(Field::Label, "label", 6, 4, "ground-truth label");
        }
        let extra_names: Vec<String> = schema.extra.iter().map(|e| e.name.clone()).collect();
        for (k, n) in extra_names.iter().enumerate() {
            add(Field::Extra(k), n, 10, 8, "fruitcloud extra column");
        }
        let mut fmt = lascrate::point::Format::new(match (minor, has_rgb, has_time) {
            (4, false, _) => 6,
            (4, true, _) => 7,
            (_, false, false) => 0,
            (_, false, true) => 1,
            (_, true, false) => 2,
            (_, true, true) => 3,
        })
        .expect("valid point format");
        fmt.extra_bytes = u16::try_from(eb_len)
            .map_err(|_| Error::Invalid("too many extra columns for LAS extra bytes".into()))?;
        fmt.is_compressed = compressed;
        let mut b = Builder::from(Version::new(1, minor));
        b.point_format = fmt;
        b.transforms = transforms;
        b.system_identifier = "fruitcloud".into();
        b.generating_software = format!("fruitcloud {}", env!("CARGO_PKG_VERSION"));
        if !descr.is_empty() {
            b.vlrs.push(Vlr {
                user_id: EB_USER.into(),
                record_id: EB_RECORD,
                description: "Extra Bytes".into(),
                data: descr,
            });
        }
        b.vlrs.push(Vlr {
            user_id: META_USER.into(),
            record_id: META_RECORD,
            description: "fruitcloud metadata (JSON)".into(),
            data: Meta::of(schema).to_json().into_bytes(),
        });
        let wkt = schema.crs_wkt.clone().or_else(|| schema.frame.wkt());
        if minor < 4
            && let Some(epsg) = schema.frame.epsg()
        {
            let keys: [u16; 20] = [
                1,
                1,
                0,
                4,
                1024,
                0,
                1,
                1,
                1025,
                0,
                1,
                1,
                3072,
                0,
                1,
                epsg as u16,
                3076,
                0,
                1,
                9001,
            ];
            b.vlrs.push(Vlr {
                user_id: "LASF_Projection".into(),
                record_id: 34735,
                description: "GeoKeyDirectoryTag".into(),
                data: keys.iter().flat_map(|k| k.to_le_bytes()).collect(),
            });
        }
        let las_err =
            |e: lascrate::Error| Error::Invalid(format!("{}: LAS header: {e}", path.display()));
        let mut header = b.into_header().map_err(las_err)?;
        // Bounds are only known at the end (rewritten then).
        if minor >= 4
            && let Some(w) = wkt
        {
            header.set_wkt_crs(w.into_bytes()).map_err(las_err)?;
        }
        let mut sink = Sink(AtomicFile::create(path)?);
        let out = if compressed {
            Out::Laz(Box::new(
                lascrate::Writer::new(sink, header).map_err(|e| las_io(path, e))?,
            ))
        } else {
            header.clear();
            header.write_to(&mut sink).map_err(|e| las_io(path, e))?;
            let fmt = *header.point_format();
            Out::Raw(Box::new(RawOut {
                sink,
                extended: fmt.is_extended,
                has_time_field: fmt.has_gps_time,
                header,
                buf: Vec::with_capacity(1 << 20),
                min: [i32::MAX; 3],
                max: [i32::MIN; 3],
            }))
        };
        Ok(LasWriter {
            path: path.to_path_buf(),
            out,
            fields,
            extra_names,
            has_time,
            has_rgb,
            eb_len,
            transforms,
            written: 0,
            points: Vec::with_capacity(BLOCK_POINTS),
        })
    }
}

fn las_io(path: &Path, e: lascrate::Error) -> Error {
    match e {
        lascrate::Error::Io(io) => Error::io(path, io),
        e => Error::Invalid(format!("{}: {e}", path.display())),
    }
}

/// `x.round()` (half away from zero) without the libm call the baseline x86-64 target makes
/// for it (no SSE4.1): the same value for every `x` (the sign of a zero aside, which no caller
/// keeps: the results are cast to integers).
#[inline]
fn round_half_away(x: f64) -> f64 {
    // Below 2⁵² the truncation through i64 and the fraction are exact.
    if x.abs() < 4_503_599_627_370_496.0 {
        // Branchless (a data-dependent branch here mispredicts half the time): t ± 1 and t
        // are exact, and at most one of the two corrections is 1.
        let t = (x as i64) as f64;
        let f = x - t;
        t + f64::from(u8::from(f >= 0.5)) - f64::from(u8::from(f <= -0.5))
    } else {
        x.round()
    }
}

/// Points encoded per parallel task by [`RawEncoder::encode`].
const RAW_TASK_POINTS: usize = 1 << 14;

/// Encodes uncompressed LAS point records of one chunk (formats 0-3 and 6-7, extra bytes after).
struct RawEncoder<'a> {
    chunk: &'a PointCloud,
    fields: &'a [Field],
    transforms: Vector<Transform>,
    extended: bool,
    has_time_field: bool,
    /// Points written before this chunk (for error messages).
    written: u64,
}

impl RawEncoder<'_> {
    fn eb_len(&self) -> usize {
        self.fields
            .iter()
            .map(|f| match f {
                Field::LaserId | Field::ReturnType => 1,
                Field::PassId => 2,
                Field::Reflectance | Field::ScanId | Field::ClusterId | Field::Label => 4,
                Field::Extra(_) => 8,
            })
            .sum()
    }

    fn record_len(&self) -> usize {
        let base = if self.extended {
            30
        } else if self.has_time_field {
            28
        } else {
            20
        };
        base + if self.chunk.rgb.is_some() { 6 } else { 0 } + self.eb_len()
    }

    /// Encodes points `start..start + out.len() / record_len()` into `out`, in parallel tasks;
    /// returns the min and max integer coordinates, or the error of the first point out of the
    /// i32 range (the same whatever the thread count).
    fn encode(&self, start: usize, out: &mut [u8]) -> Result<([i32; 3], [i32; 3])> {
        use rayon::prelude::*;
        let rec = self.record_len();
        let results: Vec<Result<([i32; 3], [i32; 3])>> = out
            .par_chunks_mut(RAW_TASK_POINTS * rec)
            .enumerate()
            .map(|(t, o)| self.encode_task(start + t * RAW_TASK_POINTS, rec, o))
            .collect();
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for r in results {
            let (a, b) = r?;
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        Ok((lo, hi))
    }

    /// Encodes the records of points `s..` into `out`, field by field over the task's points
    /// (no per-point dispatch); the bytes of [`RawEncoder::encode_points`], which also gives the
    /// error when a coordinate is out of range.
    fn encode_task(&self, s: usize, rec: usize, out: &mut [u8]) -> Result<([i32; 3], [i32; 3])> {
        let c = self.chunk;
        let m = out.len() / rec;
        let limit_int = i32::MAX as u64;
        let t = self.transforms;
        let tr = [t.x, t.y, t.z];
        let o = c.origin;
        let xyz = &c.xyz[s..s + m];
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for k in 0..3 {
            let (off, scale) = (tr[k].offset, tr[k].scale);
            let mut bad = false;
            let (mut l, mut h) = (i32::MAX, i32::MIN);
            for (b, p) in out.chunks_exact_mut(rec).zip(xyz) {
                // round_half_away(x) as an integer: below 2⁵² the truncation is exact and so
                // is t ± 1, so q is the rounded value whenever it is in range; anything else
                // (NaN, beyond 2⁵², beyond ±i32::MAX) is `bad` and re-encoded point by point.
                let x = (o[k] + f64::from(p[k]) - off) / scale;
                let t = x as i64;
                let f = x - t as f64;
                let q = t
                    .wrapping_add(i64::from(f >= 0.5))
                    .wrapping_sub(i64::from(f <= -0.5));
                bad |= x.is_nan()
                    || x.abs() >= 4_503_599_627_370_496.0
                    || q.unsigned_abs() > limit_int;
                let q = q as i32;
                l = l.min(q);
                h = h.max(q);
                b[4 * k..4 * k + 4].copy_from_slice(&q.to_le_bytes());
            }
            if bad {
                return self.encode_points(s, rec, out);
            }
            lo[k] = l;
            hi[k] = h;
        }
        // Fills the bytes at `at` of every record with `f(i)`.
        macro_rules! put {
            ($at:expr, $f:expr) => {{
                let at = $at;
                for (i, b) in out.chunks_exact_mut(rec).enumerate() {
                    let v = $f(i);
                    b[at..at + v.len()].copy_from_slice(&v);
                }
            }};
        }
        match &c.reflectance {
            Some(r) => {
                let r = &r[s..s + m];
                put!(12, |i: usize| {
                    (round_half_away(f64::from(r[i]) * 256.0).clamp(0.0, 65535.0) as u16)
                        .to_le_bytes()
                })
            }
            None => put!(12, |_| [0u8; 2]),
        }
        let user_data = |i: usize| c.laser_id.as_ref().map_or(0, |v| v[s + i]);
        let source = |i: usize| c.pass_id.as_ref().map_or(0, |v| v[s + i]).to_le_bytes();
        let time = |i: usize| c.time.as_ref().map_or(0.0, |v| v[s + i]).to_le_bytes();
        let mut at = if self.extended {
            // return 1 of 1; flags; class 0; user data; scan angle; source; time
            put!(14, |i| [0x11, 0, 0, user_data(i), 0, 0]);
            put!(20, source);
            put!(22, time);
            30
        } else {
            // return 1 of 1; class 0; scan angle rank 0; user data; source
            put!(14, |i| [0x09, 0, 0, user_data(i)]);
            put!(18, source);
            if self.has_time_field {
                put!(20, time);
                28
            } else {
                20
            }
        };
        if let Some(v) = &c.rgb {
            let v = &v[s..s + m];
            for ch in 0..3 {
                put!(at + 2 * ch, |i: usize| (u16::from(v[i][ch]) * 257)
                    .to_le_bytes());
            }
            at += 6;
        }
        fn col<T>(o: &Option<Vec<T>>, s: usize, m: usize) -> &[T] {
            &o.as_ref().expect("column")[s..s + m]
        }
        for f in self.fields {
            match *f {
                Field::Reflectance => {
                    let v = col(&c.reflectance, s, m);
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 4;
                }
                Field::LaserId => {
                    let v = col(&c.laser_id, s, m);
                    put!(at, |i: usize| [v[i]]);
                    at += 1;
                }
                Field::ReturnType => {
                    let v = col(&c.return_type, s, m);
                    put!(at, |i: usize| [v[i]]);
                    at += 1;
                }
                Field::ScanId => {
                    let v = col(&c.scan_id, s, m);
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 4;
                }
                Field::PassId => {
                    let v = col(&c.pass_id, s, m);
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 2;
                }
                Field::ClusterId => {
                    let v = col(&c.cluster_id, s, m);
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 4;
                }
                Field::Label => {
                    let v = col(&c.label, s, m);
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 4;
                }
                Field::Extra(k) => {
                    let v = &c.extra[k].values[s..s + m];
                    put!(at, |i: usize| v[i].to_le_bytes());
                    at += 8;
                }
            }
        }
        debug_assert_eq!(at, rec);
        Ok((lo, hi))
    }

    /// [`RawEncoder::encode_task`] point by point: the error of the first point out of range.
    fn encode_points(&self, s: usize, rec: usize, out: &mut [u8]) -> Result<([i32; 3], [i32; 3])> {
        let c = self.chunk;
        let limit = f64::from(i32::MAX);
        let t = self.transforms;
        let tr = [t.x, t.y, t.z];
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for (j, b) in out.chunks_exact_mut(rec).enumerate() {
            let i = s + j;
            let p = c.position(i);
            let mut at = 0;
            let mut put = |bytes: &[u8]| {
                b[at..at + bytes.len()].copy_from_slice(bytes);
                at += bytes.len();
            };
            for k in 0..3 {
                let v = round_half_away((p[k] - tr[k].offset) / tr[k].scale);
                if v.is_nan() || v.abs() > limit {
                    return Err(Error::Invalid(format!(
                        "point {} ({:.3}, {:.3}, {:.3}) lies beyond the i32 range of LAS coordinates at scale {} from offset {}; use a coarser las_scale",
                        self.written + i as u64,
                        p[0],
                        p[1],
                        p[2],
                        tr[k].scale,
                        tr[k].offset
                    )));
                }
                let q = v as i32;
                lo[k] = lo[k].min(q);
                hi[k] = hi[k].max(q);
                put(&q.to_le_bytes());
            }
            let intensity = c.reflectance.as_ref().map_or(0, |r| {
                round_half_away(f64::from(r[i]) * 256.0).clamp(0.0, 65535.0) as u16
            });
            put(&intensity.to_le_bytes());
            let user_data = c.laser_id.as_ref().map_or(0, |v| v[i]);
            let source = c.pass_id.as_ref().map_or(0, |v| v[i]);
            let time = c.time.as_ref().map_or(0.0, |v| v[i]);
            if self.extended {
                // return 1 of 1; flags; class 0; user data; scan angle; source; time
                put(&[0x11, 0, 0, user_data, 0, 0]);
                put(&source.to_le_bytes());
                put(&time.to_le_bytes());
            } else {
                // return 1 of 1; class 0; scan angle rank 0; user data; source
                put(&[0x09, 0, 0, user_data]);
                put(&source.to_le_bytes());
                if self.has_time_field {
                    put(&time.to_le_bytes());
                }
            }
            if let Some(v) = &c.rgb {
                for ch in v[i] {
                    put(&(u16::from(ch) * 257).to_le_bytes());
                }
            }
            for f in self.fields {
                match *f {
                    Field::Reflectance => {
                        put(&c.reflectance.as_ref().expect("column")[i].to_le_bytes())
                    }
                    Field::LaserId => put(&[c.laser_id.as_ref().expect("column")[i]]),
                    Field::ReturnType => put(&[c.return_type.as_ref().expect("column")[i]]),
                    Field::ScanId => put(&c.scan_id.as_ref().expect("column")[i].to_le_bytes()),
                    Field::PassId => put(&c.pass_id.as_ref().expect("column")[i].to_le_bytes()),
                    Field::ClusterId => {
                        put(&c.cluster_id.as_ref().expect("column")[i].to_le_bytes())
                    }
                    Field::Label => put(&c.label.as_ref().expect("column")[i].to_le_bytes()),
                    Field::Extra(k) => put(&c.extra[k].values[i].to_le_bytes()),
                }
            }
            debug_assert_eq!(at, rec);
        }
        Ok((lo, hi))
    }
}

impl CloudWriter for LasWriter {
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()> {
        chunk.validate()?;
        let names: Vec<&String> = chunk.extra.iter().map(|e| &e.name).collect();
        if chunk.time.is_some() != self.has_time
            || chunk.rgb.is_some() != self.has_rgb
            || names.len() != self.extra_names.len()
            || names.iter().zip(&self.extra_names).any(|(a, b)| *a != b)
        {
            return Err(Error::Invalid(
                "LAS chunk columns differ from the first".into(),
            ));
        }
        if let Out::Raw(r) = &mut self.out {
            let enc = RawEncoder {
                chunk,
                fields: &self.fields,
                transforms: self.transforms,
                extended: r.extended,
                has_time_field: r.has_time_field,
                written: self.written,
            };
            let rec = enc.record_len();
            let block = (8 << 20) / rec;
            let mut start = 0;
            while start < chunk.len() {
                let n = block.min(chunk.len() - start);
                // Every byte of the records is written by the encoder: no zeroing.
                r.buf.resize(n * rec, 0);
                r.buf.truncate(n * rec);
                let (lo, hi) = enc.encode(start, &mut r.buf)?;
                for k in 0..3 {
                    r.min[k] = r.min[k].min(lo[k]);
                    r.max[k] = r.max[k].max(hi[k]);
                }
                r.sink
                    .write_all(&r.buf)
                    .map_err(|e| Error::io(&self.path, e))?;
                start += n;
            }
            // (The buffer keeps its length: the next block overwrites it.)
            self.written += chunk.len() as u64;
            return Ok(());
        }
        let limit = f64::from(i32::MAX);
        let t = self.transforms;
        let mut eb = Vec::with_capacity(self.eb_len);
        for start in (0..chunk.len()).step_by(BLOCK_POINTS) {
            let end = (start + BLOCK_POINTS).min(chunk.len());
            self.points.clear();
            for i in start..end {
                let p = chunk.position(i);
                let mut q = [0i32; 3];
                for (k, tr) in [t.x, t.y, t.z].iter().enumerate() {
                    let v = ((p[k] - tr.offset) / tr.scale).round();
                    if v.is_nan() || v.abs() > limit {
                        return Err(Error::Invalid(format!(
                            "point {} ({:.3}, {:.3}, {:.3}) lies beyond the i32 range of LAS coordinates at scale {} from offset {}; use a coarser las_scale",
                            self.written + i as u64,
                            p[0],
                            p[1],
                            p[2],
                            tr.scale,
                            tr.offset
                        )));
                    }
                    q[k] = v as i32;
                }
                eb.clear();
                for f in &self.fields {
                    match *f {
                        Field::Reflectance => eb.extend_from_slice(
                            &chunk.reflectance.as_ref().expect("column")[i].to_le_bytes(),
                        ),
                        Field::LaserId => eb.push(chunk.laser_id.as_ref().expect("column")[i]),
                        Field::ReturnType => {
                            eb.push(chunk.return_type.as_ref().expect("column")[i])
                        }
                        Field::ScanId => eb.extend_from_slice(
                            &chunk.scan_id.as_ref().expect("column")[i].to_le_bytes(),
                        ),
                        Field::PassId => eb.extend_from_slice(
                            &chunk.pass_id.as_ref().expect("column")[i].to_le_bytes(),
                        ),
                        Field::ClusterId => eb.extend_from_slice(
                            &chunk.cluster_id.as_ref().expect("column")[i].to_le_bytes(),
                        ),
                        Field::Label => eb.extend_from_slice(
                            &chunk.label.as_ref().expect("column")[i].to_le_bytes(),
                        ),
                        Field::Extra(k) => {
                            eb.extend_from_slice(&chunk.extra[k].values[i].to_le_bytes())
                        }
                    }
                }
                let intensity = chunk.reflectance.as_ref().map_or(0, |r| {
                    (f64::from(r[i]) * 256.0).round().clamp(0.0, 65535.0) as u16
                });
                let user_data = chunk.laser_id.as_ref().map_or(0, |v| v[i]);
                let source = chunk.pass_id.as_ref().map_or(0, |v| v[i]);
                let time = chunk.time.as_ref().map_or(0.0, |v| v[i]);
                let rgb = chunk.rgb.as_ref().map(|v| v[i].map(|c| u16::from(c) * 257));
                match &mut self.out {
                    Out::Raw(r) => {
                        for (k, &v) in q.iter().enumerate() {
                            r.min[k] = r.min[k].min(v);
                            r.max[k] = r.max[k].max(v);
                        }
                        let b = &mut r.buf;
                        for v in q {
                            b.extend_from_slice(&v.to_le_bytes());
                        }
                        b.extend_from_slice(&intensity.to_le_bytes());
                        if r.extended {
                            // return 1 of 1; flags; class 0; user data; scan angle; source; time
                            b.extend_from_slice(&[0x11, 0, 0, user_data, 0, 0]);
                            b.extend_from_slice(&source.to_le_bytes());
                            b.extend_from_slice(&time.to_le_bytes());
                        } else {
                            // return 1 of 1; class 0; scan angle rank 0; user data; source
                            b.extend_from_slice(&[0x09, 0, 0, user_data]);
                            b.extend_from_slice(&source.to_le_bytes());
                            if r.has_time_field {
                                b.extend_from_slice(&time.to_le_bytes());
                            }
                        }
                        if let Some(c) = rgb {
                            for v in c {
                                b.extend_from_slice(&v.to_le_bytes());
                            }
                        }
                        b.extend_from_slice(&eb);
                    }
                    Out::Laz(w) => self.points.push(Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                        intensity,
                        return_number: 1,
                        number_of_returns: 1,
                        user_data,
                        point_source_id: source,
                        gps_time: w.header().point_format().has_gps_time.then_some(time),
                        color: rgb.map(|c| Color::new(c[0], c[1], c[2])),
                        extra_bytes: eb.clone(),
                        ..Default::default()
                    }),
                }
            }
            match &mut self.out {
                Out::Raw(r) => {
                    r.sink
                        .write_all(&r.buf)
                        .map_err(|e| Error::io(&self.path, e))?;
                    r.buf.clear();
                }
                Out::Laz(w) => w
                    .write_points(&self.points)
                    .map_err(|e| las_io(&self.path, e))?,
            }
        }
        self.written += chunk.len() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let path = self.path.clone();
        match self.out {
            Out::Laz(w) => {
                let sink = w.into_inner().map_err(|e| las_io(&path, e))?;
                sink.0.commit()
            }
            Out::Raw(r) => {
                let RawOut {
                    mut sink,
                    header,
                    extended,
                    min,
                    max,
                    ..
                } = *r;
                let n = self.written;
                let mut raw = header.into_raw().map_err(|e| las_io(&path, e))?;
                let legacy = if extended { 0 } else { n };
                raw.number_of_point_records = u32::try_from(legacy).map_err(|_| {
                    Error::Invalid(format!("{n} points exceed LAS 1.2 (write LAS 1.4)"))
                })?;
                raw.number_of_points_by_return = [raw.number_of_point_records, 0, 0, 0, 0];
                if raw.version.minor >= 4 {
                    let mut by_return = [0u64; 15];
                    by_return[0] = n;
                    raw.large_file = Some(lascrate::raw::header::LargeFile {
                        number_of_point_records: n,
                        number_of_points_by_return: by_return,
                    });
                }
                let t = self.transforms;
                let (lo, hi) = if n == 0 {
                    ([0.0; 3], [0.0; 3])
                } else {
                    let tr = [t.x, t.y, t.z];
                    (
                        [0, 1, 2].map(|k| f64::from(min[k]) * tr[k].scale + tr[k].offset),
                        [0, 1, 2].map(|k| f64::from(max[k]) * tr[k].scale + tr[k].offset),
                    )
                };
                (raw.min_x, raw.min_y, raw.min_z) = (lo[0], lo[1], lo[2]);
                (raw.max_x, raw.max_y, raw.max_z) = (hi[0], hi[1], hi[2]);
                let end = sink.stream_position().map_err(|e| Error::io(&path, e))?;
                sink.seek(SeekFrom::Start(0))
                    .map_err(|e| Error::io(&path, e))?;
                raw.write_to(&mut sink).map_err(|e| las_io(&path, e))?;
                sink.seek(SeekFrom::Start(end))
                    .map_err(|e| Error::io(&path, e))?;
                sink.0.commit()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_half_away_is_round() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut cases = vec![
            0.5,
            -0.5,
            1.5,
            -2.5,
            0.499_999_999_999_999_94,
            -0.0,
            4.5e15,
            -4.6e15,
        ];
        cases.extend([f64::NAN, f64::INFINITY, f64::MAX, 2.0f64.powi(52) - 0.5]);
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            cases.push(v);
            cases.push((x >> 11) as f64 / 2048.0 - 4.5e12);
            cases.push(((x >> 40) as f64 + 0.5) * if x & 1 == 0 { 1.0 } else { -1.0 });
        }
        for v in cases {
            let (a, b) = (round_half_away(v), v.round());
            assert!(a == b || (a.is_nan() && b.is_nan()), "{v}: {a} vs {b}");
        }
    }

    #[test]
    fn laz_chunks_are_counted_as_laz_counts_them() {
        let fixed = LazChunkPoints::Fixed(1);
        assert_eq!((fixed.of(0), fixed.of(4)), (Some(1), Some(1)));
        let t = LazChunkPoints::table(vec![3, 2, 0, 7]);
        let got: Vec<_> = (0..5).map(|k| t.of(k)).collect();
        assert_eq!(got, [Some(3), Some(2), Some(u64::MAX), None, None]);
        let first = LazChunkPoints::FirstOnly;
        assert_eq!((first.of(0), first.of(1)), (Some(u64::MAX), None));
    }

    #[test]
    fn wkt_and_epsg_name_utm_frames() {
        let f = Frame::Utm {
            zone: 31,
            north: true,
        };
        assert_eq!(frame_from_wkt(&f.wkt().unwrap()), Some(f));
        let s = Frame::Utm {
            zone: 18,
            north: false,
        };
        assert_eq!(
            frame_from_wkt("PROJCS[\"x\",AUTHORITY[\"EPSG\",\"32718\"]]"),
            Some(s)
        );
        assert_eq!(
            frame_from_wkt("GEOGCS[\"WGS 84\",AUTHORITY[\"EPSG\",\"4326\"]]"),
            None
        );
        let keys: Vec<u8> = [1u16, 1, 0, 1, 3072, 0, 1, 32631]
            .iter()
            .flat_map(|k| k.to_le_bytes())
            .collect();
        assert_eq!(epsg_from_geotiff(&keys), Some(32631));
    }
}
