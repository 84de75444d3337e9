//! Cloud file formats, chosen by extension or explicitly by [`Format`].
//!
//! | format | read | write | notes |
//! |---|---|---|---|
//! | LAS 1.2/1.4, LAZ | ✓ | ✓ | see [`las`]: reflectance in intensity (×256) and exactly as extra bytes; ids as extra bytes; time as GPS time; CRS as WKT (1.4) or GeoTIFF keys (1.2) |
//! | PLY ascii / binary LE / binary BE | ✓ | ✓ (ascii, binary LE) | see [`ply`]: every scalar property kept; double x y z for georeferenced clouds |
//! | MATLAB v5 `.mat` | ✓ | ✓ | see [`mat`]: double matrix m×4 `[X Y Z R]` or m×k (LFuji-air), zlib-compressed variables too |
//! | TXT / CSV / XYZ | ✓ | ✓ | see [`txt`]: whitespace or commas; CSV written with a header row, TXT/XYZ without unless asked; `X Y Z R [extra]` or `x y z R G B` |
//! | NumPy `.npy` | ✓ | ✓ | see [`npy`]: 2-D numeric array; f64 written, columns in [`PointCloud::column_names`] order |
//!
//! How named and unnamed file columns map to cloud columns is documented in [`columns`].
//!
//! ## Streaming
//! [`open_reader`] gives a [`CloudReader`] that yields the file in chunks of at most a given number
//! of points; [`create_writer`] a [`CloudWriter`] that takes chunks. [`convert`] chains the two
//! with a progress callback, so converting a LAS or PLY file of any size holds a few chunks in memory
//! (the one being written and up to three decoded ahead by a second thread, [`read_ahead`]; MAT
//! output, and TXT input, whose point count is not known up front, hold the whole cloud).
//! [`read`] and [`write`] are the whole-cloud forms.
//!
//! ## Metadata
//! The f64 origin, the [`crate::Frame`], the [`crate::TimeReference`], the CRS WKT and the column
//! list are stored as one compact JSON object where the format has room for it: a LAS VLR (user
//! `fruitcloud`, record 1), a PLY `comment fruitcloud {...}` line, a TXT/CSV `# fruitcloud {...}`
//! comment when [`WriteOptions::txt_header`] is set. NPY and MAT hold numbers only, CSV numbers
//! under a header row of column names (positions as absolute f64).
//!
//! Every writer is atomic (see [`crate::atomic`]): an error while reading the input or writing
//! leaves no output file. No reader panics or allocates beyond the file's size on any input.

pub mod columns;
pub mod las;
pub mod mat;
pub mod npy;
pub mod ply;
pub mod txt;

use crate::cloud::{Frame, PointCloud, TimeReference};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A cloud file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// ASPRS LAS.
    Las,
    /// LASzip-compressed LAS.
    Laz,
    /// PLY, ascii on read as declared; written binary little-endian.
    Ply,
    /// PLY written as ascii.
    PlyAscii,
    /// MATLAB v5 MAT file.
    Mat,
    /// Delimited text (TXT, CSV, XYZ).
    Txt,
    /// NumPy `.npy`.
    Npy,
}

impl Format {
    /// The format named by `path`'s extension.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "las" => Format::Las,
            "laz" => Format::Laz,
            "ply" => Format::Ply,
            "mat" => Format::Mat,
            "txt" | "csv" | "xyz" | "pts" => Format::Txt,
            "npy" => Format::Npy,
            _ => {
                return Err(Error::Unsupported {
                    path: path.to_path_buf(),
                    what: format!(
                        "file extension {ext:?}; expected one of .las .laz .ply .mat .txt .csv .xyz .npy (or give the format)"
                    ),
                });
            }
        })
    }

    /// Parses a format name (`las`, `laz`, `ply`, `ply-ascii`, `mat`, `txt`, `csv`, `xyz`, `npy`).
    pub fn from_name(name: &str) -> Option<Format> {
        Some(match name.to_ascii_lowercase().as_str() {
            "las" => Format::Las,
            "laz" => Format::Laz,
            "ply" | "ply-binary" => Format::Ply,
            "ply-ascii" => Format::PlyAscii,
            "mat" => Format::Mat,
            "txt" | "csv" | "xyz" => Format::Txt,
            "npy" => Format::Npy,
            _ => return None,
        })
    }
}

/// Options of the writers (the `[convert]` section of a config file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WriteOptions {
    /// LAS minor version written: 2 (LAS 1.2) or 4 (LAS 1.4).
    pub las_minor_version: u8,
    /// LAS coordinate resolution [m].
    pub las_scale: f64,
    /// Decimal places of TXT/CSV positions.
    pub txt_decimals: usize,
    /// TXT/CSV field delimiter (`","` for .csv files is chosen automatically).
    pub txt_delimiter: String,
    /// Write a `# fruitcloud` metadata comment and a header row in TXT/XYZ files too (`.csv`
    /// files always get a header row; this adds the comment there). Off: TXT/XYZ stay bare
    /// numbers as GRAP's tools and CloudCompare read them.
    pub txt_header: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            las_minor_version: 4,
            las_scale: 0.0001,
            txt_decimals: 4,
            txt_delimiter: " ".into(),
            txt_header: false,
        }
    }
}

/// A reader that yields a cloud file in chunks (see the module docs).
pub trait CloudReader {
    /// Number of points in the file when its header says.
    fn len_hint(&self) -> Option<u64>;
    /// The next chunk of at most `max_points` points (at least one point unless the file is
    /// exhausted). An empty chunk — which still carries the schema: the columns present, origin,
    /// frame, CRS, time reference — means the end. Every chunk of a file has the same columns and
    /// origin.
    fn read_chunk(&mut self, max_points: usize) -> Result<PointCloud>;
}

/// A writer that takes a cloud in chunks (see the module docs).
pub trait CloudWriter {
    /// Writes the points of `chunk` (same columns as the schema the writer was created with).
    fn write_chunk(&mut self, chunk: &PointCloud) -> Result<()>;
    /// Completes the file and publishes it atomically. Dropping a writer without finishing leaves
    /// no output file.
    fn finish(self: Box<Self>) -> Result<()>;
}

/// Opens `path` for chunked reading, the format chosen by `format` or else by the extension.
pub fn open_reader(path: &Path, format: Option<Format>) -> Result<Box<dyn CloudReader>> {
    let format = match format {
        Some(f) => f,
        None => Format::from_path(path)?,
    };
    Ok(match format {
        Format::Las | Format::Laz => Box::new(las::LasReader::open(path)?),
        Format::Ply | Format::PlyAscii => Box::new(ply::PlyReader::open(path)?),
        Format::Mat => Box::new(mat::MatReader::open(path)?),
        Format::Txt => Box::new(txt::TxtReader::open(path)?),
        Format::Npy => Box::new(npy::NpyReader::open(path)?),
    })
}

/// Creates a chunked writer of `total` points for `path` whose columns, origin, frame, CRS and
/// time reference are those of `schema` (e.g. the first chunk of a [`CloudReader`]; its points are
/// not written).
pub fn create_writer(
    path: &Path,
    format: Option<Format>,
    schema: &PointCloud,
    total: u64,
    options: &WriteOptions,
) -> Result<Box<dyn CloudWriter>> {
    let format = match format {
        Some(f) => f,
        None => Format::from_path(path)?,
    };
    schema.validate()?;
    Ok(match format {
        Format::Las => Box::new(las::LasWriter::create(path, schema, false, options)?),
        Format::Laz => Box::new(las::LasWriter::create(path, schema, true, options)?),
        Format::Ply => Box::new(ply::PlyWriter::create(path, schema, total, false)?),
        Format::PlyAscii => Box::new(ply::PlyWriter::create(path, schema, total, true)?),
        Format::Mat => Box::new(mat::MatWriter::create(path, schema, total)?),
        Format::Txt => Box::new(txt::TxtWriter::create(path, schema, options)?),
        Format::Npy => Box::new(npy::NpyWriter::create(path, schema, total)?),
    })
}

/// Reads a whole cloud, the format chosen by `format` or else by the extension.
pub fn read(path: &Path, format: Option<Format>) -> Result<PointCloud> {
    let mut reader = open_reader(path, format)?;
    let mut cloud = reader.read_chunk(usize::MAX)?;
    if cloud.is_empty() {
        return Ok(cloud);
    }
    loop {
        let more = reader.read_chunk(usize::MAX)?;
        if more.is_empty() {
            return Ok(cloud);
        }
        columns::append(&mut cloud, more);
    }
}

/// Writes a cloud atomically with default [`WriteOptions`].
pub fn write(path: &Path, cloud: &PointCloud, format: Option<Format>) -> Result<()> {
    write_with_options(path, cloud, format, &WriteOptions::default())
}

/// Writes a cloud atomically, the format chosen by `format` or else by the extension.
pub fn write_with_options(
    path: &Path,
    cloud: &PointCloud,
    format: Option<Format>,
    options: &WriteOptions,
) -> Result<()> {
    cloud.validate()?;
    let mut w = create_writer(path, format, cloud, cloud.len() as u64, options)?;
    w.write_chunk(cloud)?;
    w.finish()
}

/// Chunks a [`read_ahead`] reader may decode ahead of their consumer.
const READ_AHEAD_CHUNKS: usize = 2;

/// Reads the reader that `open` opens on a second thread, chunk after chunk of
/// `max_points(len_hint)` points, and calls `f(len_hint, chunk)` on each here, the final empty
/// chunk (which carries the schema) included: the reading overlaps whatever `f` does
/// (encoding, writing). Stops at the first error of `open`, of the reader or of `f` and returns
/// it. The chunks and their order are those of calling [`CloudReader::read_chunk`] in a loop.
pub fn read_ahead<E: From<Error>>(
    open: impl FnOnce() -> Result<Box<dyn CloudReader>> + Send,
    max_points: impl FnOnce(Option<u64>) -> usize + Send,
    mut f: impl FnMut(Option<u64>, PointCloud) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    type Msg = Result<(Option<u64>, PointCloud)>;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Msg>(READ_AHEAD_CHUNKS);
        scope.spawn(move || {
            let mut reader = match open() {
                Ok(r) => r,
                Err(e) => {
                    let _ = tx.send(Err(e));
                    return;
                }
            };
            let hint = reader.len_hint();
            let max = max_points(hint);
            loop {
                let chunk = reader.read_chunk(max);
                let stop = !matches!(&chunk, Ok(c) if !c.is_empty());
                // A closed channel: the consumer stopped (its error is returned).
                if tx.send(chunk.map(|c| (hint, c))).is_err() || stop {
                    break;
                }
            }
        });
        for msg in rx {
            let (hint, chunk) = msg?;
            let last = chunk.is_empty();
            f(hint, chunk)?;
            if last {
                break;
            }
        }
        Ok(())
    })
}

/// Points per chunk of [`convert`].
pub const CONVERT_CHUNK_POINTS: usize = 1 << 16;

/// What [`convert`] did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvertSummary {
    /// Points converted.
    pub points: u64,
    /// Columns of the cloud ([`PointCloud::column_names`]).
    pub columns: Vec<String>,
}

/// Converts `input` to `output` chunk by chunk (bounded memory when the input's point count is
/// known up front: LAS/LAZ, PLY, NPY, MAT), calling `progress(points_done, total)` after each
/// chunk. The output is written atomically: a read error leaves no output file.
pub fn convert(
    input: &Path,
    from: Option<Format>,
    output: &Path,
    to: Option<Format>,
    options: &WriteOptions,
    progress: &mut dyn FnMut(u64, Option<u64>),
) -> Result<ConvertSummary> {
    let to = match to {
        Some(f) => f,
        None => Format::from_path(output)?,
    };
    // The file is read on a second thread, a chunk ahead of the encoding and writing here.
    // Unknown count (text): the whole cloud comes in one chunk (plus nothing more).
    let mut columns = Vec::new();
    let mut cloud: Option<PointCloud> = None;
    let mut writer: Option<Box<dyn CloudWriter>> = None;
    let mut done = 0u64;
    read_ahead(
        || open_reader(input, from),
        |total| match total {
            Some(_) => CONVERT_CHUNK_POINTS,
            None => usize::MAX,
        },
        |total, chunk| {
            if columns.is_empty() {
                columns = chunk.column_names();
            }
            let Some(total) = total else {
                match cloud.as_mut() {
                    None => cloud = Some(chunk),
                    Some(c) => columns::append(c, chunk),
                }
                return Ok::<(), Error>(());
            };
            let w = match writer.as_mut() {
                Some(w) => w,
                None => writer.insert(create_writer(output, Some(to), &chunk, total, options)?),
            };
            if chunk.is_empty() && done > 0 {
                return Ok(());
            }
            done += chunk.len() as u64;
            w.write_chunk(&chunk)?;
            progress(done, Some(total));
            Ok(())
        },
    )?;
    if let Some(cloud) = cloud {
        progress(cloud.len() as u64, Some(cloud.len() as u64));
        write_with_options(output, &cloud, Some(to), options)?;
        progress(cloud.len() as u64, Some(cloud.len() as u64));
        return Ok(ConvertSummary {
            points: cloud.len() as u64,
            columns,
        });
    }
    writer
        .ok_or_else(|| Error::Invalid(format!("{}: no chunk read", input.display())))?
        .finish()?;
    Ok(ConvertSummary {
        points: done,
        columns,
    })
}

/// The metadata stored beside the numbers where a format has room (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub(crate) struct Meta {
    /// The f64 origin of the offsets [m].
    pub origin: [f64; 3],
    /// The frame.
    pub frame: Frame,
    /// The epoch of `time`.
    pub time_reference: TimeReference,
    /// CRS WKT kept verbatim.
    pub crs_wkt: Option<String>,
    /// [`PointCloud::column_names`].
    pub columns: Vec<String>,
}

impl Meta {
    /// The metadata of `cloud`.
    pub(crate) fn of(cloud: &PointCloud) -> Meta {
        Meta {
            origin: cloud.origin,
            frame: cloud.frame.clone(),
            time_reference: cloud.time_reference,
            crs_wkt: cloud.crs_wkt.clone(),
            columns: cloud.column_names(),
        }
    }

    /// Compact one-line JSON.
    pub(crate) fn to_json(&self) -> String {
        serde_json::to_string(self).expect("metadata serialises")
    }

    /// Parses [`Meta::to_json`]'s output (`None` when it is not ours).
    pub(crate) fn from_json(s: &str) -> Option<Meta> {
        serde_json::from_str(s.trim_end_matches('\0').trim()).ok()
    }

    /// Sets frame, CRS and time reference of `cloud` (not the origin).
    pub(crate) fn apply(&self, cloud: &mut PointCloud) {
        cloud.frame = self.frame.clone();
        cloud.crs_wkt = self.crs_wkt.clone();
        cloud.time_reference = self.time_reference;
    }
}

/// The size of `file` in bytes.
pub(crate) fn file_len(path: &Path, file: &std::fs::File) -> Result<u64> {
    Ok(file.metadata().map_err(|e| Error::io(path, e))?.len())
}

/// Opens `path` for reading.
pub(crate) fn open_file(path: &Path) -> Result<std::fs::File> {
    std::fs::File::open(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests;
