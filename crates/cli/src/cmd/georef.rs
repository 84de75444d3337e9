//! `fruitcloud georef` — LiDAR capture (or timed sensor-frame cloud) + GNSS track → UTM cloud.
//! Glue only: flags override `georef::GeorefConfig` (section `[georef]`; the decoder reads
//! `[decode]`), the libraries decode, georeference, merge passes and split trees. Inputs are
//! streamed (`georef::stream`): the capture is read again instead of held, so its size is not
//! bounded by memory.

use crate::common::{Common, spinner};
use crate::say;
use anyhow::{Context, Result, bail};
use georef::stream::{Blocks, SourceScan};
use georef::{
    BlockSource, GeorefConfig, Georeferencer, GnssFormat, Interpolation, Orientation, Pass,
    StreamOptions, TreeSplit, georeference_to_file, load_track,
};
use orchard::capture::CaptureSource;
use pointcloud::TimeReference;
use pointcloud::io::WriteOptions;
use std::path::{Path, PathBuf};

/// Flags of `fruitcloud georef`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud georef --lidar capture.pcap --gnss track.txt --preset grap-mtls -o row.las --json
  fruitcloud georef --lidar E.pcap --lidar W.pcap --gnss track.txt --lever-arm h1 -o row.las
  fruitcloud georef --lidar c.pcap --gnss fix.mcap --split-trees auto -o trees/H1_n_E.mat

The sensor clock (position-packet NMEA hour + packet µs) is used, never the capture time.
Convention: p_world = R(θ,φ)·(p_sensor − τ) + antenna(t + time_offset) (see georef::mount).")]
pub struct Args {
    /// Capture (pcap, pcapng, MCAP) or a sensor-frame cloud with Unix UTC times; repeat for
    /// several passes (merged with pass ids 0, 1, ...).
    #[arg(long, required = true, value_name = "FILE")]
    lidar: Vec<PathBuf>,
    /// GNSS track (GRAP TXT, NMEA, CSV, NavSatFix MCAP): one, or one per --lidar.
    #[arg(long, required = true, value_name = "FILE")]
    gnss: Vec<PathBuf>,
    #[command(flatten)]
    flags: GeorefFlags,
    /// Cut the row into trees: `auto` (trunks) or a boundaries file (s, or E N, per line).
    #[arg(long, value_name = "auto|FILE")]
    split_trees: Option<String>,
    /// Output cloud (.las carries the UTM CRS; .laz .ply .mat .txt .csv .npy). With
    /// --split-trees, trees go beside it as Tree##_<stem>.<ext>.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Write a header row (and a `# fruitcloud` metadata comment) in .txt/.xyz output too
    /// (`[convert] txt_header = true`); .csv output always has a header row.
    #[arg(long)]
    header: bool,
    #[command(flatten)]
    common: Common,
}

/// The georeferencing flags, shared by `fruitcloud georef` and `fruitcloud live` (each over
/// `[georef]` of `--config`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct GeorefFlags {
    /// GNSS format: auto, grap-txt, nmea, csv, navsatfix.
    #[arg(long, value_name = "FMT")]
    gnss_format: Option<String>,
    /// MCAP topic of the NavSatFix messages.
    #[arg(long, value_name = "TOPIC")]
    gnss_topic: Option<String>,
    /// UTM zone of the output, e.g. 31N (needed for GRAP TXT / projected CSV tracks).
    #[arg(long, value_name = "ZONE")]
    utm_zone: Option<String>,
    /// Lever arm τ (antenna in the sensor frame) x,y,z [m], or h1, h2, grap-mtls.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    lever_arm: Option<String>,
    /// Moving-average window of the GNSS positions [samples] (1 = none).
    #[arg(long, value_name = "N")]
    smooth: Option<usize>,
    /// Antenna position per point (default) or per eighth of a frame (reference code).
    #[arg(long, value_parser = ["point", "chunk"])]
    interpolation: Option<String>,
    /// Attitude: constant (reference, straight passes) or segment (curved passes).
    #[arg(long, value_parser = ["constant", "segment"])]
    orientation: Option<String>,
    /// Named parameter set: grap-mtls, h1, h2.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Seconds added to the LiDAR times to look up the track.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    time_offset: Option<f64>,
}

impl GeorefFlags {
    /// `[georef]` of `--config` with these flags laid over it, validated.
    pub fn config(&self, common: &Common) -> Result<GeorefConfig> {
        let mut cfg: GeorefConfig = common.section("georef")?;
        if let Some(p) = &self.preset {
            cfg.apply_preset(p)?;
        }
        if let Some(f) = &self.gnss_format {
            cfg.gnss.format = GnssFormat::from_name(f).with_context(|| {
                format!("--gnss-format {f:?}: expected auto, grap-txt, nmea, csv or navsatfix")
            })?;
        }
        if let Some(t) = &self.gnss_topic {
            cfg.gnss.topic = t.clone();
        }
        if let Some(z) = &self.utm_zone {
            cfg.gnss.utm_zone = Some(z.clone());
        }
        if let Some(l) = &self.lever_arm {
            cfg.lever_arm_m = georef::mount::parse_lever_arm(l).with_context(|| {
                format!("--lever-arm {l:?}: expected x,y,z in metres, h1, h2 or grap-mtls")
            })?;
        }
        if let Some(n) = self.smooth {
            cfg.smooth = n;
        }
        if let Some(i) = &self.interpolation {
            cfg.interpolation = if i == "chunk" {
                Interpolation::Chunk
            } else {
                Interpolation::Point
            };
        }
        if let Some(o) = &self.orientation {
            cfg.orientation = if o == "segment" {
                Orientation::Segment
            } else {
                Orientation::Constant
            };
        }
        if let Some(t) = self.time_offset {
            cfg.time_offset_s = t;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

fn is_capture(p: &Path) -> bool {
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    matches!(ext.as_str(), "pcap" | "pcapng" | "mcap")
}

/// One --lidar input.
enum LidarSource {
    Capture(Box<CaptureSource>),
    Cloud(CloudFileSource),
}

impl LidarSource {
    /// The decoder's summary of a capture (after the scan).
    fn decode_summary(&self) -> Option<&pcap_velodyne::DecodeSummary> {
        match self {
            LidarSource::Capture(c) => c.summary.as_ref(),
            LidarSource::Cloud(_) => None,
        }
    }
}

impl BlockSource for LidarSource {
    fn blocks(&mut self) -> georef::Result<Blocks<'_>> {
        match self {
            LidarSource::Capture(c) => c.blocks(),
            LidarSource::Cloud(c) => c.blocks(),
        }
    }

    fn scan(&mut self) -> georef::Result<SourceScan> {
        match self {
            LidarSource::Capture(c) => c.scan(),
            LidarSource::Cloud(c) => c.scan(),
        }
    }
}

/// A sensor-frame cloud file with Unix UTC times, read in chunks.
struct CloudFileSource {
    path: PathBuf,
    block_points: usize,
}

impl BlockSource for CloudFileSource {
    fn blocks(&mut self) -> georef::Result<Blocks<'_>> {
        let mut r = pointcloud::io::open_reader(&self.path, None)?;
        let (n, path) = (self.block_points, self.path.clone());
        let mut done = false;
        Ok(Box::new(std::iter::from_fn(move || {
            if done {
                return None;
            }
            let mut c = match r.read_chunk(n) {
                Ok(c) => c,
                Err(e) => {
                    done = true;
                    return Some(Err(e.into()));
                }
            };
            if c.is_empty() {
                return None;
            }
            if c.time.is_none() {
                done = true;
                return Some(Err(georef::Error::Input(format!(
                    "{}: the cloud has no time column",
                    path.display()
                ))));
            }
            if c.time_reference == TimeReference::Unknown {
                // Files without a declared epoch: Unix UTC seconds is the only absolute scale
                // accepted.
                c.time_reference = TimeReference::UnixUtc;
            }
            Some(Ok(c))
        })))
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let cfg = args.flags.config(&args.common)?;
    if args.gnss.len() != 1 && args.gnss.len() != args.lidar.len() {
        bail!(
            "give one --gnss for all passes or one per --lidar ({} --lidar, {} --gnss)",
            args.lidar.len(),
            args.gnss.len()
        );
    }
    let dcfg: pcap_velodyne::DecodeConfig = args.common.section("decode")?;
    let mut sources = Vec::new();
    for lidar in &args.lidar {
        sources.push(if is_capture(lidar) {
            LidarSource::Capture(Box::new(CaptureSource {
                path: lidar.clone(),
                cfg: dcfg.clone(),
                block_points: cfg.stream_chunk_points,
                summary: None,
            }))
        } else {
            LidarSource::Cloud(CloudFileSource {
                path: lidar.clone(),
                block_points: cfg.stream_chunk_points,
            })
        });
    }
    let sp = spinner("georef");
    let n_passes = sources.len();
    let mut passes = Vec::new();
    for (i, source) in sources.iter_mut().enumerate() {
        let lidar = &args.lidar[i];
        let gnss = &args.gnss[if args.gnss.len() == 1 { 0 } else { i }];
        sp.set_message(format!(
            "pass {i}: reading the times of {}",
            lidar.display()
        ));
        let scan = source
            .scan()
            .with_context(|| format!("reading {}", lidar.display()))?;
        let (track, report) = load_track(gnss, &cfg.gnss, scan.span.start)?;
        let mut pcfg = cfg.clone();
        if n_passes > 1 && pcfg.pass_id.is_none() {
            pcfg.pass_id = Some(i as u16);
        }
        let georef = Georeferencer::new(track, report, scan.span, &pcfg)?;
        passes.push(Pass {
            source,
            georef,
            input_points: scan.points,
        });
    }
    let split = match args.split_trees.as_deref() {
        None => None,
        Some("auto") => Some(TreeSplit::Auto),
        Some(file) => Some(TreeSplit::File(PathBuf::from(file))),
    };
    let opts = StreamOptions {
        output: args.output.clone(),
        format: None,
        write: {
            let mut w: WriteOptions = args.common.section("convert")?;
            w.txt_header |= args.header;
            w
        },
        split,
    };
    let report = georeference_to_file(&mut passes, &opts, &mut |m| sp.set_message(m.to_string()))?;
    drop(passes);
    sp.finish_and_clear();
    for (i, summary) in report.summaries.iter().enumerate() {
        say!(
            "pass {i}: {} → {} points, overlap {:.3} s, bearing {:.1}°, {:.3} m/s",
            summary.points.input,
            summary.points.output,
            summary.overlap.duration_s,
            summary.attitude.bearing_deg,
            summary.travel.mean_speed_m_s
        );
        for w in &summary.warnings {
            say!("warning: {w}");
        }
    }
    say!(
        "wrote {} ({} points)",
        args.output.display(),
        report.output_points
    );
    if let Some(t) = &report.trunks {
        say!("found {} trunk(s)", t.len());
    }
    let trees_json: Vec<serde_json::Value> = report
        .trees
        .iter()
        .map(|t| {
            serde_json::json!({
                "file": t.file.display().to_string(),
                "points": t.points,
                "s_m": t.s_m,
            })
        })
        .collect();
    if args.split_trees.is_some() {
        say!("wrote {} tree file(s)", trees_json.len());
    }
    let decode = sources[0].decode_summary();
    let mut v = serde_json::to_value(&report.summaries[0])?;
    if let Some(o) = v.as_object_mut() {
        o.insert("output".into(), args.output.display().to_string().into());
        o.insert("output_points".into(), report.output_points.into());
        o.insert("decode".into(), serde_json::to_value(decode)?);
        if report.summaries.len() > 1 {
            o.insert("passes".into(), serde_json::to_value(&report.summaries)?);
        }
        if args.split_trees.is_some() {
            o.insert("trees".into(), trees_json.into());
        }
    }
    args.common.emit(&v)
}
