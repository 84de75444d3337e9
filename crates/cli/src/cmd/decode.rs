//! `fruitcloud decode` — Velodyne packets (pcap, pcapng, ROS 2 MCAP) → timed points.
//! Glue only: flags override `pcap_velodyne::DecodeConfig` (section `[decode]`), the library
//! streams the scans (as `PointColumns`), this file writes them one scan at a time, so memory
//! stays bounded whatever the capture size: CSV rows through `pcap_velodyne::csv_out`; LAS, LAZ
//! and TXT through `pointcloud::io`'s chunked writers; PLY, NPY and MAT (whose headers hold the
//! point count) the same after a first decoding pass has counted the points.

use crate::common::{Common, progress};
use anyhow::{Context, Result, bail};
use pcap_velodyne::{DecodeConfig, Model, PointColumns, ReturnMode, Scans, csv_out};
use pointcloud::io::{self, Format, WriteOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Flags of `fruitcloud decode`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud decode capture.pcap --json                    # summary only
  fruitcloud decode capture.pcap -o points.csv             # x,y,z,intensity,laser_id,azimuth_deg,distance_m,time_us,return_type,frame
  fruitcloud decode capture.pcap -o frames.las --frames 2..5
  fruitcloud decode vlp16.pcap --model vlp16 -o points.ply # product byte says HDL-32E
  fruitcloud decode bag.mcap --topic /velodyne_packets --return dual -o points.npy
  fruitcloud decode --listen 0.0.0.0:2368 --position-listen 0.0.0.0:8308 -o live.csv --json

--listen receives a live sensor (or `fruitcloud replay`) over UDP until no packet has come for
--idle-timeout seconds (default 2, counted from the first packet) or Ctrl-C, then writes what the
offline decode of the same packets writes. The receive time stands in for the capture time,
which only the summary's clock fields use (capture_minus_sensor_s; the hour when no position
packet gives it); the points carry the sensor's clock either way. `live` in the JSON summary
counts packets, bytes, lost / duplicated / reordered / corrupt packets and the socket buffer.

Points are in the sensor frame with VeloView axes (X = r cos ω sin α, Y = r cos ω cos α,
Z = r sin ω) and the lasers' vertical offsets (--no-vertical-correction reproduces VeloView 3.5).
time_us is µs past the top of the UTC hour of the first packet.")]
pub struct Args {
    /// Capture: classic pcap, pcapng or ROS 2 MCAP.
    #[arg(required_unless_present = "listen", conflicts_with = "listen")]
    input: Option<PathBuf>,
    /// Receive the data packets live on this UDP address (HOST:PORT) instead of reading a file.
    #[arg(long, value_name = "HOST:PORT")]
    listen: Option<String>,
    /// With --listen: receive the position packets on this UDP address.
    #[arg(long, value_name = "HOST:PORT", requires = "listen")]
    position_listen: Option<String>,
    /// With --listen: stop after this many seconds without a packet (default 2, `[listen]
    /// idle_timeout_s`).
    #[arg(long, value_name = "S", requires = "listen")]
    idle_timeout: Option<f64>,
    /// Output cloud (.csv, .las, .laz, .ply, .npy, .mat, .txt), written atomically.
    #[arg(short, long, value_name = "OUT")]
    output: Option<PathBuf>,
    /// Sensor model (default: the product byte, checked against the packet timing). The VLP-32A
    /// and VLP-32B share a product byte, and the HDL-64E writes none: give them here (the
    /// HDL-64E also needs --calibration).
    #[arg(long, value_parser = ["vlp16", "vlp16-hires", "hdl32", "vlp32c", "vlp32a", "vlp32b", "vls128", "hdl64e-s1", "hdl64e-s2", "hdl64e-s3"])]
    model: Option<String>,
    /// Calibration file replacing the model's shipped one: VeloView XML, ROS driver /
    /// velodyne_decoder YAML, or this crate's CSV (by extension, else by content).
    #[arg(long, value_name = "FILE")]
    calibration: Option<PathBuf>,
    /// Returns kept (default: all the packets carry).
    #[arg(long = "return", value_parser = ["strongest", "last", "dual"])]
    return_mode: Option<String>,
    /// Frames kept: A..B (half-open), A..=B, A.., ..B or a single N.
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// MCAP topic of the VelodyneScan messages.
    #[arg(long, value_name = "T")]
    topic: Option<String>,
    /// Do not apply the lasers' vertical offsets (as VeloView 3.5).
    #[arg(long)]
    no_vertical_correction: bool,
    /// UDP port of the data packets.
    #[arg(long, value_name = "PORT")]
    data_port: Option<u16>,
    /// UDP port of the position packets.
    #[arg(long, value_name = "PORT")]
    position_port: Option<u16>,
    /// Azimuth where frames are cut [°] (default: the first firing's azimuth).
    #[arg(long, value_name = "DEG")]
    cut_azimuth: Option<f64>,
    #[command(flatten)]
    common: Common,
}

/// Parses `A..B`, `A..=B`, `A..`, `..B` or `N` into a half-open frame range.
fn parse_frames(s: &str) -> Result<[u32; 2]> {
    let num = |t: &str| -> Result<u32> {
        t.trim()
            .parse::<u32>()
            .with_context(|| format!("--frames {s:?}: {t:?} is not a frame number"))
    };
    let r = if let Some((a, b)) = s.split_once("..=") {
        [
            if a.is_empty() { 0 } else { num(a)? },
            num(b)?.saturating_add(1),
        ]
    } else if let Some((a, b)) = s.split_once("..") {
        [
            if a.is_empty() { 0 } else { num(a)? },
            if b.is_empty() { u32::MAX } else { num(b)? },
        ]
    } else {
        let n = num(s)?;
        [n, n.saturating_add(1)]
    };
    if r[0] >= r[1] {
        bail!("--frames {s:?} selects no frame (A..B is half-open: B must exceed A)");
    }
    Ok(r)
}

fn config(args: &Args) -> Result<DecodeConfig> {
    let mut cfg: DecodeConfig = args.common.section("decode")?;
    if let Some(m) = &args.model {
        cfg.model = Some(Model::from_name(m).with_context(|| format!("unknown model {m:?}"))?);
    }
    if let Some(c) = &args.calibration {
        cfg.calibration = Some(c.clone());
    }
    if let Some(r) = &args.return_mode {
        cfg.return_mode =
            Some(ReturnMode::from_name(r).with_context(|| format!("unknown return mode {r:?}"))?);
    }
    if let Some(f) = &args.frames {
        cfg.frames = Some(parse_frames(f)?);
    }
    if let Some(t) = &args.topic {
        cfg.mcap_topic = t.clone();
    }
    if args.no_vertical_correction {
        cfg.vertical_correction = false;
    }
    if let Some(p) = args.data_port {
        cfg.data_port = p;
    }
    if let Some(p) = args.position_port {
        cfg.position_port = p;
    }
    if let Some(c) = args.cut_azimuth {
        cfg.cut_azimuth_deg = Some(c);
    }
    cfg.validate()?;
    Ok(cfg)
}

/// How the output is written.
enum Sink {
    /// No output file: decode for the summary only.
    None,
    /// CSV rows, streamed scan by scan.
    Csv(pointcloud::atomic::AtomicFile, PathBuf),
    /// A chunked cloud writer (one chunk per scan).
    Cloud(Box<dyn io::CloudWriter>),
}

/// True for formats whose header holds the point count (PLY, NPY, MAT): they are written in a
/// second pass once a first pass has counted the points, so memory stays bounded.
fn needs_total(f: Format) -> bool {
    matches!(
        f,
        Format::Ply | Format::PlyAscii | Format::Npy | Format::Mat
    )
}

/// Decodes `input` once without output and returns the points it yields.
fn count_points(input: &Path, cfg: &DecodeConfig, bar: &indicatif::ProgressBar) -> Result<u64> {
    // The summary's count, from a decode that keeps no point.
    let n = pcap_velodyne::summarize_file(input, cfg)?.points;
    bar.set_position(std::fs::metadata(input).map_or(0, |m| m.len()));
    Ok(n)
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let cfg = config(&args)?;
    let t0 = Instant::now();
    let format = match &args.output {
        Some(o) if o.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) => None,
        Some(o) => Some(Format::from_path(o)?),
        None => None,
    };
    let two_pass = format.is_some_and(needs_total);
    let Some(input) = &args.input else {
        let live = super::listen::Live {
            listen: args
                .listen
                .as_deref()
                .expect("clap requires --listen without an input"),
            position_listen: args.position_listen.as_deref(),
            idle_timeout_s: args.idle_timeout,
            output: args.output.as_deref(),
            format,
            common: &args.common,
        };
        return super::listen::run(live, &cfg, two_pass);
    };
    let size = std::fs::metadata(input)
        .with_context(|| format!("reading {}", input.display()))?
        .len();
    let bar = progress(if two_pass { 2 * size } else { size }, "decoding");
    // Opening first reports a bad header before any output exists.
    let mut scans = Scans::open_columns(input, &cfg)?;
    let total = if two_pass {
        count_points(input, &cfg, &bar)?
    } else {
        0
    };
    let base = if two_pass { size } else { 0 };
    let mut sink = match (&args.output, format) {
        (None, _) => Sink::None,
        (Some(out), None) => {
            let mut f = pointcloud::atomic::AtomicFile::create(out)?;
            csv_out::write_header(f.writer())
                .with_context(|| format!("writing {}", out.display()))?;
            Sink::Csv(f, out.clone())
        }
        (Some(out), Some(fmt)) => {
            let options: WriteOptions = args.common.section("convert")?;
            let schema = PointColumns::default().into_cloud();
            Sink::Cloud(io::create_writer(out, Some(fmt), &schema, total, &options)?)
        }
    };
    // An error drops the sink unfinished: no output file is left.
    while let Some(scan) = scans.next() {
        let scan = scan?;
        match &mut sink {
            Sink::None => {}
            Sink::Csv(f, out) => csv_out::write_columns(f.writer(), &scan.points)
                .with_context(|| format!("writing {}", out.display()))?,
            Sink::Cloud(w) => w.write_chunk(&scan.points.into_cloud())?,
        }
        bar.set_position(base + scans.bytes_read());
    }
    match sink {
        Sink::None => {}
        Sink::Csv(mut f, out) => {
            f.writer()
                .flush()
                .with_context(|| format!("writing {}", out.display()))?;
            f.commit()?;
        }
        Sink::Cloud(w) => w.finish()?,
    }
    bar.finish_and_clear();
    let summary = scans.summary();
    if two_pass && summary.points != total {
        bail!(
            "{}: the second pass gave {} points, the first {total} (the file changed while being read?)",
            input.display(),
            summary.points
        );
    }
    let secs = t0.elapsed().as_secs_f64();
    for w in &summary.warnings {
        crate::say!("warning: {w}");
    }
    crate::say!(
        "{}: {} points in {} frames from {} data packets ({}, {}), {} position packets, {} records skipped ({:.2} s, {:.1} M points/s){}",
        input.display(),
        summary.points,
        summary.frames,
        summary.data_packets,
        summary.model.map_or("?".into(), |m| m.to_string()),
        summary
            .return_mode
            .map_or("?".into(), |m| format!("{m:?}").to_lowercase()),
        summary.position_packets,
        summary.skipped_total,
        secs,
        summary.points as f64 / secs.max(1e-9) / 1e6,
        args.output
            .as_ref()
            .map_or(String::new(), |o| format!(" → {}", o.display()))
    );
    if let (Some(a), Some(b)) = (&summary.utc_start, &summary.utc_end) {
        crate::say!(
            "  sensor time {a} → {b} (hour from {})",
            summary.hour_source.as_deref().unwrap_or("?")
        );
    }
    args.common.emit(&summary)
}

#[cfg(test)]
mod tests {
    use super::parse_frames;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_frames("2..5").unwrap(), [2, 5]);
        assert_eq!(parse_frames("2..=5").unwrap(), [2, 6]);
        assert_eq!(parse_frames("3").unwrap(), [3, 4]);
        assert_eq!(parse_frames("..4").unwrap(), [0, 4]);
        assert_eq!(parse_frames("7..").unwrap(), [7, u32::MAX]);
        assert!(parse_frames("5..5").is_err());
        assert!(parse_frames("a..b").is_err());
    }
}
