//! Instance masks as run-length rows: the form the P7 projection reads them in.
//!
//! A full-resolution label image of the thesis's photos is 5184 × 3456 × 2 B = 36 MB, almost all
//! background. The projection only looks up the labels under projected points, so each row is
//! kept as its non-background runs `[start, end) → label` (a few per row), decoded straight from
//! the PNG rows without materialising the image: memory falls from 36 MB to a few kB per photo,
//! and lookups touch a small, cache-resident table.
//!
//! Decoding reads the PNG row by row with the `png` crate (8- or 16-bit grayscale, big-endian
//! 16-bit samples per the PNG spec; lower bit depths are expanded to 8 bits; interlaced files are
//! de-interlaced by a full decode first). Scores come from the sidecar `STEM.json` as in
//! [`crate::mask::read_png`].

use crate::error::{Error, Location, Result};
use crate::mask::{InstanceMask, read_sidecar};
use std::collections::BTreeMap;
use std::path::Path;

/// One run of equal non-zero labels in a row: columns `start..end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// First column.
    pub start: u32,
    /// One past the last column.
    pub end: u32,
    /// Instance id (≥ 1).
    pub label: u16,
}

/// A label image as run-length rows, with per-instance scores.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMask {
    /// Width [pixels].
    pub width: u32,
    /// Height [pixels].
    pub height: u32,
    /// Row `r`'s runs are `runs[row_start[r]..row_start[r + 1]]`, ascending by column.
    pub row_start: Vec<u32>,
    /// The runs of every row.
    pub runs: Vec<Run>,
    /// Score of each instance id that has one (others score 1.0).
    pub scores: BTreeMap<u16, f64>,
}

/// Index of the first non-zero byte of `b`.
#[inline]
fn first_nonzero(b: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i + 16 <= b.len() {
        let v = u128::from_ne_bytes(b[i..i + 16].try_into().unwrap());
        if v != 0 {
            break;
        }
        i += 16;
    }
    b[i..].iter().position(|&x| x != 0).map(|p| i + p)
}

impl RunMask {
    fn empty(width: u32, height: u32) -> Self {
        RunMask {
            width,
            height,
            row_start: vec![0],
            runs: Vec::new(),
            scores: BTreeMap::new(),
        }
    }

    /// Appends a row given as `width` labels read by `get(col)`; `bytes` is the raw row used to
    /// skip background quickly (`bpp` bytes per pixel, zero bytes ⇔ background).
    fn push_row(&mut self, bytes: &[u8], bpp: usize, get: impl Fn(usize) -> u16) {
        let w = self.width as usize;
        let mut c = 0;
        while c < w {
            let Some(off) = first_nonzero(&bytes[c * bpp..]) else {
                break;
            };
            c = (c * bpp + off) / bpp;
            let lab = get(c);
            let s = c;
            while c < w && get(c) == lab {
                c += 1;
            }
            self.runs.push(Run {
                start: s as u32,
                end: c as u32,
                label: lab,
            });
        }
        self.row_start.push(self.runs.len() as u32);
    }

    /// The run-length form of a label image.
    pub fn from_mask(m: &InstanceMask) -> Self {
        let mut r = RunMask::empty(m.width, m.height);
        let w = m.width as usize;
        let mut bytes = Vec::with_capacity(2 * w);
        for row in m.labels.chunks_exact(w.max(1)).take(m.height as usize) {
            bytes.clear();
            bytes.extend(row.iter().flat_map(|v| v.to_ne_bytes()));
            r.push_row(&bytes, 2, |c| row[c]);
        }
        r.scores = m.scores.clone();
        r
    }

    /// The label at pixel `(col, row)` (0: background or outside the image).
    #[inline]
    pub fn get(&self, col: u32, row: u32) -> u16 {
        if row >= self.height {
            return 0;
        }
        let runs = &self.runs[self.row_start[row as usize] as usize..][..self.row_len(row)];
        if runs.len() <= 8 {
            for r in runs {
                if col < r.start {
                    return 0;
                }
                if col < r.end {
                    return r.label;
                }
            }
            return 0;
        }
        let k = runs.partition_point(|r| r.end <= col);
        match runs.get(k) {
            Some(r) if r.start <= col => r.label,
            _ => 0,
        }
    }

    #[inline]
    fn row_len(&self, row: u32) -> usize {
        (self.row_start[row as usize + 1] - self.row_start[row as usize]) as usize
    }

    /// True when row `row` holds no instance pixel.
    #[inline]
    pub fn row_is_empty(&self, row: u32) -> bool {
        row >= self.height || self.row_len(row) == 0
    }

    /// The score of instance `id` (1.0 when none was given).
    pub fn score(&self, id: u16) -> f64 {
        self.scores.get(&id).copied().unwrap_or(1.0)
    }

    /// The instance ids present, ascending.
    pub fn present(&self) -> Vec<u16> {
        let mut seen: Vec<u16> = self.runs.iter().map(|r| r.label).collect();
        seen.sort_unstable();
        seen.dedup();
        seen
    }

    /// Per-label scores as a dense table `0..=max label` (index 0 unused).
    pub fn score_table(&self) -> Vec<f64> {
        let m = self.runs.iter().map(|r| r.label).max().unwrap_or(0) as usize;
        (0..=m).map(|i| self.score(i as u16)).collect()
    }

    /// The full label image.
    pub fn to_mask(&self) -> InstanceMask {
        let mut m = InstanceMask::new(self.width, self.height);
        for row in 0..self.height {
            let rs = self.row_start[row as usize] as usize;
            for r in &self.runs[rs..rs + self.row_len(row)] {
                let base = row as usize * self.width as usize;
                m.labels[base + r.start as usize..base + r.end as usize].fill(r.label);
            }
        }
        m.scores = self.scores.clone();
        m
    }
}

/// Image size of a PNG from its header.
pub fn png_size(path: &Path) -> Result<(u32, u32)> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut d = png::Decoder::new(std::io::BufReader::new(f));
    let info = d
        .read_header_info()
        .map_err(|e| png_error(path, e, "a PNG header"))?;
    Ok((info.width, info.height))
}

fn png_error(path: &Path, e: png::DecodingError, what: &str) -> Error {
    match e {
        png::DecodingError::IoError(io) if io.kind() != std::io::ErrorKind::UnexpectedEof => {
            Error::io(path, io)
        }
        other => Error::format(path, Location::None, what, other.to_string()),
    }
}

/// Reads an 8- or 16-bit grayscale PNG label image as run-length rows, and its sidecar
/// `STEM.json` if present.
pub fn read_png_runs(path: &Path) -> Result<RunMask> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut d = png::Decoder::new(std::io::BufReader::with_capacity(1 << 16, f));
    d.set_transformations(png::Transformations::EXPAND);
    let mut reader = d
        .read_info()
        .map_err(|e| png_error(path, e, "a PNG image"))?;
    let info = reader.info();
    let (w, h) = (info.width, info.height);
    let interlaced = info.interlaced;
    let (ct, depth) = reader.output_color_type();
    if ct != png::ColorType::Grayscale {
        return Err(Error::format(
            path,
            Location::None,
            "an 8- or 16-bit grayscale label image (0 = background)",
            format!("{ct:?} {depth:?}"),
        ));
    }
    if interlaced {
        return Ok(RunMask::from_mask(&crate::mask::read_png(path)?));
    }
    let mut m = RunMask::empty(w, h);
    m.row_start.reserve(h as usize);
    let wide = depth == png::BitDepth::Sixteen;
    while let Some(row) = reader
        .next_row()
        .map_err(|e| png_error(path, e, "complete PNG image data"))?
    {
        let b = row.data();
        if wide {
            m.push_row(b, 2, |c| u16::from_be_bytes([b[2 * c], b[2 * c + 1]]));
        } else {
            m.push_row(b, 1, |c| u16::from(b[c]));
        }
    }
    if m.row_start.len() != h as usize + 1 {
        return Err(Error::format(
            path,
            Location::None,
            format!("{h} image rows"),
            format!("{}", m.row_start.len() - 1),
        ));
    }
    let side = path.with_extension("json");
    if side.exists() {
        m.scores = read_sidecar(&side)?;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> InstanceMask {
        let mut m = InstanceMask::new(300, 7);
        for (i, l) in m.labels.iter_mut().enumerate() {
            let (c, r) = (i % 300, i / 300);
            *l = match (c, r) {
                (0..=2, 0) => 1,
                (3..=9, 0) => 2,
                (299, _) => 300,
                (c, 3) if c % 2 == 0 => (c / 2) as u16 + 1,
                (40..=59, 5) => 7,
                _ => 0,
            };
        }
        m.scores.insert(2, 0.25);
        m
    }

    #[test]
    fn runs_round_trip_and_lookups_match_the_image() {
        let m = sample();
        let r = RunMask::from_mask(&m);
        assert_eq!(r.to_mask(), m);
        for row in 0..m.height {
            for col in 0..m.width {
                assert_eq!(r.get(col, row), m.get(col, row), "({col}, {row})");
            }
        }
        assert_eq!(r.get(0, 99), 0);
        // Every row has the run of column 299; rows past the image are empty.
        assert!(!r.row_is_empty(1) && r.row_is_empty(7));
        assert_eq!(
            r.runs[r.row_start[1] as usize..r.row_start[2] as usize].len(),
            1
        );
        assert_eq!(r.score(2), 0.25);
        assert_eq!(r.score(1), 1.0);
        assert_eq!(
            r.present().len(),
            m.labels
                .iter()
                .filter(|&&l| l > 0)
                .collect::<std::collections::BTreeSet<_>>()
                .len()
        );
    }

    #[test]
    fn png_rows_decode_to_the_same_runs_8_and_16_bit() {
        let dir = tempfile::tempdir().unwrap();
        let m16 = sample();
        let p16 = dir.path().join("a.png");
        crate::mask::write_png(&p16, &m16).unwrap();
        assert_eq!(read_png_runs(&p16).unwrap(), RunMask::from_mask(&m16));
        let mut m8 = m16.clone();
        for l in &mut m8.labels {
            *l %= 256;
        }
        let p8 = dir.path().join("b.png");
        crate::mask::write_png(&p8, &m8).unwrap();
        let r8 = read_png_runs(&p8).unwrap();
        assert_eq!(r8.to_mask().labels, m8.labels);
        assert_eq!(png_size(&p8).unwrap(), (300, 7));
    }

    #[test]
    fn bad_pngs_are_format_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.png");
        std::fs::write(&p, b"\x89PNG\r\n\x1a\nnot really").unwrap();
        let e = read_png_runs(&p).unwrap_err().to_string();
        assert!(e.contains("x.png"), "{e}");
        // A truncated image: header fine, data cut.
        crate::mask::write_png(&p, &sample()).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_png_runs(&p).unwrap_err().to_string();
        assert!(e.contains("x.png"), "{e}");
        // RGB is not a label image.
        let rgb = image::RgbImage::new(4, 4);
        rgb.save(&p).unwrap();
        let e = read_png_runs(&p).unwrap_err().to_string();
        assert!(e.contains("grayscale"), "{e}");
    }
}
