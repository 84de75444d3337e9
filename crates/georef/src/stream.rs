//! Streaming georeferencing: captures larger than memory, one block at a time, straight into the
//! output files (the row, and the trees when the row is split).
//!
//! A LiDAR input is a [`BlockSource`]: something that can yield its timed sensor-frame points
//! (Unix UTC times, as [`crate::Georeferencer::process`] takes them) in blocks, from the start,
//! more than once. The driver reads each source several times instead of holding it:
//!
//! 1. **scan** ([`BlockSource::scan`]): the span of the point times and the point count (a
//!    decoder can answer from its summary without building blocks). The span fixes the overlap
//!    with the track, the constant attitude and the origin ([`crate::Georeferencer::new`]), so
//!    it has to be known before the first point is georeferenced.
//! 2. **trunks** (only with [`TreeSplit::Auto`]): the blocks are georeferenced and every k-th
//!    output point is kept, k = ⌈input points / `split.sample_points`⌉, weight k
//!    ([`crate::split::auto_boundaries_weighted`]); below `sample_points` input points the
//!    sample is the whole row and the boundaries are those of the in-memory
//!    [`crate::split::auto_boundaries`].
//! 3. **count** (only for outputs whose header states the point count up front: PLY, NPY): the
//!    blocks are georeferenced and the row's and each tree's points counted.
//! 4. **write**: the blocks are georeferenced and written with the streaming writers of
//!    [`pointcloud::io`] (the row, and each output block cut into the trees, in input order).
//!
//! Georeferencing is deterministic, so every read gives the same points; the files and the
//! summaries are those of the in-memory path ([`crate::georeference`], then
//! [`crate::merge_passes`], [`crate::split::split`]) byte for byte. Several passes (E + W, H1 + H2)
//! go into one row on the first pass's origin, as [`crate::merge_passes`] does.
//!
//! Memory: one input block (`stream_chunk_points`, default 2¹⁸ points), its output, the writers'
//! buffers and the trunk sample (≤ `split.sample_points` positions): bounded whatever the length
//! of the capture (`benches/georef/streaming.sh` measures the peak RSS).

use crate::error::{Error, Result};
use crate::georef::Georeferencer;
use crate::split::{RowAxis, auto_boundaries_weighted, read_boundaries, split, tree_file_name};
use crate::summary::GeorefSummary;
use crate::time::Span;
use pointcloud::PointCloud;
use pointcloud::io::{CloudWriter, Format, WriteOptions, create_writer};
use std::path::{Path, PathBuf};

/// Blocks of timed sensor-frame points, in input order.
pub type Blocks<'a> = Box<dyn Iterator<Item = Result<PointCloud>> + 'a>;

/// What the first read of a source found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourceScan {
    /// Span of the finite point times (Unix UTC).
    pub span: Span,
    /// Points in the source.
    pub points: u64,
}

/// A LiDAR input that can be read from its start more than once (see the module docs).
pub trait BlockSource {
    /// A fresh read of the input from its start: blocks of sensor-frame points with a `time`
    /// column in Unix UTC seconds (any block size; every read yields the same blocks).
    fn blocks(&mut self) -> Result<Blocks<'_>>;

    /// The span of the point times and the number of points. The default reads the blocks.
    fn scan(&mut self) -> Result<SourceScan> {
        scan_blocks(self.blocks()?)
    }
}

/// The span and count of a sequence of blocks (`Error::Input` when no point has a finite time).
pub fn scan_blocks(blocks: Blocks<'_>) -> Result<SourceScan> {
    let mut span: Option<Span> = None;
    let mut points = 0u64;
    for b in blocks {
        let b = b?;
        points += b.len() as u64;
        let Some(t) = b.time.as_ref() else {
            return Err(Error::Input(
                "points have no time column; georeferencing needs each point's time".into(),
            ));
        };
        for &x in t.iter().filter(|x| x.is_finite()) {
            match &mut span {
                Some(s) => s.include(x),
                None => span = Some(Span { start: x, end: x }),
            }
        }
    }
    let span = span.ok_or_else(|| Error::Input("no point has a finite time".into()))?;
    Ok(SourceScan { span, points })
}

/// A whole in-memory cloud as a [`BlockSource`] (blocks of `block_points`), for tests and for
/// callers that hold the cloud anyway.
pub struct CloudBlocks<'c> {
    cloud: &'c PointCloud,
    block_points: usize,
}

impl<'c> CloudBlocks<'c> {
    /// Blocks of at most `block_points` (≥ 1) points of `cloud`.
    pub fn new(cloud: &'c PointCloud, block_points: usize) -> Self {
        CloudBlocks {
            cloud,
            block_points: block_points.max(1),
        }
    }
}

impl BlockSource for CloudBlocks<'_> {
    fn blocks(&mut self) -> Result<Blocks<'_>> {
        let (c, b) = (self.cloud, self.block_points);
        Ok(Box::new((0..c.len()).step_by(b).map(move |s| {
            let idx: Vec<usize> = (s..(s + b).min(c.len())).collect();
            Ok(c.select(&idx))
        })))
    }
}

/// One pass of the row: its input and its prepared georeferencing.
pub struct Pass<'a> {
    /// The LiDAR input, already scanned (the span went into `georef`).
    pub source: &'a mut dyn BlockSource,
    /// The prepared pass ([`Georeferencer::new`] with the span of [`BlockSource::scan`]).
    pub georef: Georeferencer,
    /// Points of the source ([`SourceScan::points`]), for the trunk sample's stride.
    pub input_points: u64,
}

/// How the row is cut into trees.
#[derive(Debug, Clone, PartialEq)]
pub enum TreeSplit {
    /// Trunks found in the low part of the row ([`crate::split::auto_boundaries`]).
    Auto,
    /// Boundaries read from a file ([`crate::split::read_boundaries`]).
    File(PathBuf),
}

/// Where and how the driver writes.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamOptions {
    /// The row's file; with a split the trees go beside it as `Tree##_<stem>.<ext>`.
    pub output: PathBuf,
    /// The format (by default from the extension).
    pub format: Option<Format>,
    /// Writer options.
    pub write: WriteOptions,
    /// Tree splitting.
    pub split: Option<TreeSplit>,
}

/// One tree file written.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeFile {
    /// Its path.
    pub file: PathBuf,
    /// Its points.
    pub points: u64,
    /// Its along-row boundaries [m].
    pub s_m: [f64; 2],
}

/// What [`georeference_to_file`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamReport {
    /// One summary per pass (of the final read).
    pub summaries: Vec<GeorefSummary>,
    /// Points written to the row file.
    pub output_points: u64,
    /// Trunk positions along the row [m] (automatic split only).
    pub trunks: Option<Vec<f64>>,
    /// Stride of the trunk sample (automatic split only; 1 = the whole row).
    pub trunk_sample_stride: Option<u64>,
    /// The tree files, in order.
    pub trees: Vec<TreeFile>,
    /// Reads of the inputs after the scan (1 to 3, see the module docs).
    pub reads: u32,
}

/// Formats whose writer must be told the exact point count before the first point.
fn needs_count(f: Format) -> bool {
    matches!(f, Format::Ply | Format::PlyAscii | Format::Npy)
}

/// Georeferences every pass block by block and feeds the output blocks, on the first pass's
/// origin, to `sink` (tagged with the pass index), in input order.
fn read_all(
    passes: &mut [Pass<'_>],
    sink: &mut dyn FnMut(usize, PointCloud) -> Result<()>,
) -> Result<()> {
    let origin = passes[0].georef.origin();
    for (i, p) in passes.iter_mut().enumerate() {
        p.georef.reset();
        let g = &mut p.georef;
        for block in p.source.blocks()? {
            let mut out = g.process_owned(block?)?;
            if out.origin != origin {
                out.set_origin(origin);
            }
            sink(i, out)?;
        }
        let mut out = g.finish()?;
        if !out.is_empty() {
            if out.origin != origin {
                out.set_origin(origin);
            }
            sink(i, out)?;
        }
    }
    Ok(())
}

/// The writers of one read: created from the first output block's columns.
struct Writers {
    row: Option<Box<dyn CloudWriter>>,
    trees: Vec<Box<dyn CloudWriter>>,
}

/// Streams every pass into the row file (and the tree files): see the module docs. The passes
/// must be in one UTM frame; their summaries come back in order.
pub fn georeference_to_file(
    passes: &mut [Pass<'_>],
    opts: &StreamOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<StreamReport> {
    let Some(first) = passes.first() else {
        return Err(Error::Input("no LiDAR pass to georeference".into()));
    };
    let frame = first.georef.frame();
    if let Some(p) = passes.iter().find(|p| p.georef.frame() != frame) {
        return Err(Error::Input(format!(
            "passes must share one UTM frame: {:?} and {:?}",
            frame,
            p.georef.frame()
        )));
    }
    let format = match opts.format {
        Some(f) => f,
        None => Format::from_path(&opts.output)?,
    };
    let origin = first.georef.origin();
    let split_cfg = first.georef.config().split.clone();
    let axis = RowAxis::from_bearing(
        [origin[0], origin[1]],
        first.georef.attitude().bearing_deg(),
    );
    let mut reads = 0u32;
    let mut row_count: Option<u64> = None;
    let mut trunks = None;
    let mut stride = None;
    let bounds: Option<Vec<f64>> = match &opts.split {
        None => None,
        Some(TreeSplit::File(path)) => Some(read_boundaries(path, &axis)?),
        Some(TreeSplit::Auto) => {
            progress("finding the trunks");
            let total: u64 = passes.iter().map(|p| p.input_points).sum();
            let k = total.div_ceil(split_cfg.sample_points as u64).max(1);
            let mut sample = Vec::new();
            let mut seen = 0u64;
            read_all(passes, &mut |_, out| {
                // Every k-th output point of the merged row, counted across blocks and passes.
                let skip = ((k - seen % k) % k) as usize;
                sample.extend(out.xyz.iter().skip(skip).step_by(k as usize));
                seen += out.len() as u64;
                Ok(())
            })?;
            reads += 1;
            row_count = Some(seen);
            let mut cloud = PointCloud::from_xyz(frame.clone(), sample);
            cloud.origin = origin;
            let (t, b) = auto_boundaries_weighted(&cloud, &axis, &split_cfg, k as f64);
            trunks = Some(t);
            stride = Some(k);
            Some(b)
        }
    };
    let n_trees = bounds.as_ref().map_or(0, |b| b.len().saturating_sub(1));
    let mut tree_counts: Option<Vec<u64>> = (n_trees == 0).then(Vec::new);
    if needs_count(format) && (row_count.is_none() || tree_counts.is_none()) {
        progress("counting the points");
        let mut rows = 0u64;
        let mut trees = vec![0u64; n_trees];
        read_all(passes, &mut |_, out| {
            rows += out.len() as u64;
            if let Some(b) = &bounds {
                for (c, t) in trees.iter_mut().zip(split(&out, &axis, b)) {
                    *c += t.len() as u64;
                }
            }
            Ok(())
        })?;
        reads += 1;
        row_count = Some(rows);
        tree_counts = Some(trees);
    }
    let dir = opts.output.parent().unwrap_or(Path::new(""));
    let tag = opts
        .output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "row".into());
    let ext = opts
        .output
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tree_paths: Vec<PathBuf> = (0..n_trees)
        .map(|i| dir.join(tree_file_name(i + 1, &tag, &ext)))
        .collect();
    progress("georeferencing and writing");
    // The writers run on their own thread, fed by a bounded queue of output blocks: the
    // decoding and georeferencing of the next blocks overlap the encoding and writing of the
    // previous ones. Files are finished only after the last block (`Msg::End`): a read error
    // drops the writers, which leaves no output.
    let multi = passes.len() > 1;
    let (tx, rx) = std::sync::mpsc::sync_channel::<Msg>(WRITE_QUEUE_BLOCKS);
    let (read, written) = std::thread::scope(|scope| {
        let writer = scope.spawn(|| {
            write_blocks(
                rx,
                opts,
                format,
                &frame,
                &bounds,
                &axis,
                row_count,
                tree_counts.as_deref(),
                &tree_paths,
                multi,
            )
        });
        let read = read_all(passes, &mut |i, out| {
            // A closed queue means the writer stopped on an error, reported below.
            tx.send(Msg::Block(i, out)).map_err(|_| writer_stopped())
        })
        .and_then(|()| tx.send(Msg::End).map_err(|_| writer_stopped()));
        drop(tx);
        let written = writer
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (read, written)
    });
    // The writer's error explains a stopped queue; otherwise the read's error comes first.
    let (written, tree_written) = match (read, written) {
        (_, Err(e)) => return Err(e),
        (Err(e), _) => return Err(e),
        (Ok(()), Ok(None)) => unreachable!("the end was sent"),
        (Ok(()), Ok(Some(w))) => w,
    };
    reads += 1;
    let trees = match &bounds {
        Some(b) => tree_paths
            .into_iter()
            .enumerate()
            .map(|(i, file)| TreeFile {
                file,
                points: tree_written[i],
                s_m: [b[i], b[i + 1]],
            })
            .collect(),
        None => Vec::new(),
    };
    Ok(StreamReport {
        summaries: passes.iter().map(|p| p.georef.summary()).collect(),
        output_points: written,
        trunks,
        trunk_sample_stride: stride,
        trees,
        reads,
    })
}

/// Output blocks queued for the writer thread (bounded memory: this many blocks at most).
const WRITE_QUEUE_BLOCKS: usize = 4;

/// A message to the writer thread of [`georeference_to_file`] (one per block of ~2¹⁸ points:
/// the size of the variants does not matter).
#[allow(clippy::large_enum_variant)]
enum Msg {
    /// An output block of pass `.0`.
    Block(usize, PointCloud),
    /// Every block was sent: finish the files.
    End,
}

/// The writer thread of [`georeference_to_file`]: creates the writers from the first block,
/// writes the row and the trees in block order and finishes them on [`Msg::End`]. Returns the
/// points written to the row and to each tree, or `None` when the queue closed before the end
/// (the read failed; nothing is published).
#[allow(clippy::too_many_arguments)]
fn write_blocks(
    rx: std::sync::mpsc::Receiver<Msg>,
    opts: &StreamOptions,
    format: Format,
    frame: &pointcloud::Frame,
    bounds: &Option<Vec<f64>>,
    axis: &RowAxis,
    row_count: Option<u64>,
    tree_counts: Option<&[u64]>,
    tree_paths: &[PathBuf],
    multi: bool,
) -> Result<Option<(u64, Vec<u64>)>> {
    let mut w = Writers {
        row: None,
        trees: Vec::new(),
    };
    let mut written = 0u64;
    let mut tree_written = vec![0u64; tree_paths.len()];
    loop {
        let (i, mut out) = match rx.recv() {
            Ok(Msg::Block(i, out)) => (i, out),
            Ok(Msg::End) => break,
            Err(_) => return Ok(None),
        };
        if multi {
            // merge_passes: the pass index goes in the pass_id column.
            out.pass_id = Some(vec![i as u16; out.len()]);
        }
        if w.row.is_none() {
            let total = |c: Option<u64>| c.unwrap_or(0);
            w.row = Some(
                create_writer(
                    &opts.output,
                    Some(format),
                    &out,
                    total(row_count),
                    &opts.write,
                )
                .map_err(|e| writing(&opts.output, e))?,
            );
            for (t, path) in tree_paths.iter().enumerate() {
                let n = tree_counts.and_then(|c| c.get(t).copied());
                w.trees.push(
                    create_writer(path, Some(format), &out, total(n), &opts.write)
                        .map_err(|e| writing(path, e))?,
                );
            }
        }
        if out.is_empty() {
            continue;
        }
        let row = w.row.as_mut().expect("created");
        row.write_chunk(&out)
            .map_err(|e| writing(&opts.output, e))?;
        written += out.len() as u64;
        if let Some(b) = bounds {
            for (t, tree) in split(&out, axis, b).into_iter().enumerate() {
                if !tree.is_empty() {
                    w.trees[t]
                        .write_chunk(&tree)
                        .map_err(|e| writing(&tree_paths[t], e))?;
                    tree_written[t] += tree.len() as u64;
                }
            }
        }
    }
    let Writers { row, trees } = w;
    match row {
        Some(r) => r.finish().map_err(|e| writing(&opts.output, e))?,
        None => {
            // No block at all: empty files (no columns) for the row and the trees.
            for path in std::iter::once(&opts.output).chain(tree_paths) {
                pointcloud::io::write(path, &PointCloud::new(frame.clone()), Some(format))
                    .map_err(|e| writing(path, e))?;
            }
        }
    }
    for (t, tw) in trees.into_iter().enumerate() {
        tw.finish().map_err(|e| writing(&tree_paths[t], e))?;
    }
    Ok(Some((written, tree_written)))
}

/// The read's error when the writer thread stopped first (its own error is the one reported).
fn writer_stopped() -> Error {
    Error::Input("the output writer stopped".into())
}

/// A writer error, naming the file.
fn writing(path: &Path, e: pointcloud::Error) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        source: e,
    }
}
