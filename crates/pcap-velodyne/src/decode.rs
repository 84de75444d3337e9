//! The decode stage: [`DecodeConfig`] (the `[decode]` section of a config file),
//! [`decode_file`] → [`Decoded`] `{ cloud, summary }`, and [`to_unix_utc`].
//!
//! ## Output cloud
//! `Frame::Sensor` (VeloView axes: X = r cos ω sin α, Y = r cos ω cos α, Z = r sin ω, plus the
//! vertical beam offset unless `vertical_correction = false`; see [`crate::calib`]), origin zero,
//! points in firing order. Columns: `reflectance` (the reflectivity byte as f32 %), `laser_id`,
//! `return_type` (1 strongest, 2 last, 3 both), `scan_id` (the frame/rotation index), `time`
//! (seconds past the top of the UTC hour of the first packet, `TimeReference::PastHour`;
//! it runs on past 3600 after an hour rollover, so it stays monotonic), extras `azimuth_deg`
//! (firing azimuth before the laser's azimuth offset) and `distance_m` (measured range, plus the
//! calibration's distance correction when it has one). With an advanced calibration
//! ([`crate::Calibration::point_advanced`]) positions carry the distance, two-point and
//! horizontal-offset corrections and `reflectance` the corrected intensity rounded to the byte.
//!
//! ## Absolute time
//! The packets carry µs past the hour only. The hour comes from the `$GPRMC` date and time of
//! the position packets (`$GPGGA`: time of day, date from the capture clock), else from the capture
//! timestamps: `H = round((T − τ) / 3600 s) · 3600 s`, with `T` the UTC of a sentence or record and
//! `τ` the packet's unwrapped time past the first hour. [`to_unix_utc`] adds `H` to the `time`
//! column. The capture clock is often wrong by seconds (2.992 s in the GRAP sample): the summary
//! reports `capture_minus_sensor_s`, and sensor time is what the points carry.

use crate::columns::{PointColumns, PointSink, ScanBuffer};
use crate::container::{ContainerKind, SkipCounts};
use crate::error::{Error, Result};
use crate::packet::AzimuthInterpolation;
use crate::position::NmeaKind;
use crate::stream::Scans;
use crate::types::{DEFAULT_DATA_PORT, DEFAULT_POSITION_PORT, Model, ReturnMode};
use pointcloud::{PointCloud, TimeReference};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Configuration of the decoder (`[decode]`); CLI flags override its fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecodeConfig {
    /// UDP destination port of data packets.
    pub data_port: u16,
    /// UDP destination port of position packets.
    pub position_port: u16,
    /// Sensor model; `None`: from the product-id byte, checked against the packet timing.
    pub model: Option<Model>,
    /// Returns kept: `None` all the packets hold; `strongest` keeps strongest and "both";
    /// `last` keeps last and "both"; `dual` keeps all.
    pub return_mode: Option<ReturnMode>,
    /// Apply the lasers' vertical offsets (velodyne_decoder, ROS and VeloView ≥ 4 do; VeloView 3.5
    /// does not).
    pub vertical_correction: bool,
    /// Minimum range kept [m] (returns inside the housing are noise).
    pub min_range_m: f64,
    /// Maximum range kept [m].
    pub max_range_m: f64,
    /// Firing azimuths kept: from this [°] ...
    pub min_azimuth_deg: f64,
    /// ... up to this [°] (exclusive); min > max wraps through 0.
    pub max_azimuth_deg: f64,
    /// Frames kept, half-open `[first, end)`; `None` all.
    pub frames: Option<[u32; 2]>,
    /// MCAP topic of the `velodyne_msgs/msg/VelodyneScan` messages.
    pub mcap_topic: String,
    /// Azimuth where one frame ends and the next begins [°]; `None`: the first firing's azimuth
    /// (frame 0 is a whole rotation).
    pub cut_azimuth_deg: Option<f64>,
    /// A calibration file replacing the model's shipped one: CSV as in `calibrations/`, ROS driver
    /// / velodyne_decoder YAML or VeloView XML ([`crate::calib_formats`]); its distance
    /// resolution, distance / offset corrections and intensity corrections are applied.
    pub calibration: Option<PathBuf>,
    /// How firing azimuths are interpolated inside blocks (`packet-rate` or `block-gap`).
    pub azimuth_interpolation: AzimuthInterpolation,
}

impl Default for DecodeConfig {
    fn default() -> Self {
        DecodeConfig {
            data_port: DEFAULT_DATA_PORT,
            position_port: DEFAULT_POSITION_PORT,
            model: None,
            return_mode: None,
            vertical_correction: true,
            min_range_m: 0.1,
            max_range_m: 200.0,
            min_azimuth_deg: 0.0,
            max_azimuth_deg: 360.0,
            frames: None,
            mcap_topic: "/velodyne_packets".into(),
            cut_azimuth_deg: None,
            calibration: None,
            azimuth_interpolation: AzimuthInterpolation::default(),
        }
    }
}

impl DecodeConfig {
    /// Checks ranges and windows.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(m));
        if !(self.min_range_m >= 0.0 && self.max_range_m >= self.min_range_m) {
            return bad(format!(
                "need 0 ≤ min_range_m ≤ max_range_m, got {} and {}",
                self.min_range_m, self.max_range_m
            ));
        }
        for (n, v) in [
            ("min_azimuth_deg", self.min_azimuth_deg),
            ("max_azimuth_deg", self.max_azimuth_deg),
        ] {
            if !(0.0..=360.0).contains(&v) {
                return bad(format!("{n} must be within 0..=360, got {v}"));
            }
        }
        if let Some(c) = self.cut_azimuth_deg
            && !c.is_finite()
        {
            return bad(format!("cut_azimuth_deg must be finite, got {c}"));
        }
        if let Some([a, b]) = self.frames
            && a >= b
        {
            return bad(format!("frames [{a}, {b}) is empty"));
        }
        if self.data_port == self.position_port {
            return bad(format!(
                "data_port and position_port are both {}",
                self.data_port
            ));
        }
        Ok(())
    }
}

/// PPS status counts of the position packets.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PpsCounts {
    /// 0: none.
    pub absent: u64,
    /// 1: synchronizing.
    pub synchronizing: u64,
    /// 2: locked.
    pub locked: u64,
    /// 3: error.
    pub error: u64,
    /// Bytes above 3.
    pub invalid: u64,
}

/// What a decode read, skipped and found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DecodeSummary {
    /// The input file.
    pub file: String,
    /// Its container.
    pub container: Option<ContainerKind>,
    /// Records read (frames in pcap/pcapng, packets in MCAP).
    pub records: u64,
    /// Velodyne data packets decoded.
    pub data_packets: u64,
    /// Position packets read.
    pub position_packets: u64,
    /// Frames and packets skipped, by reason.
    pub skipped: SkipCounts,
    /// Sum of `skipped`.
    pub skipped_total: u64,
    /// Byte offset of a truncated final record.
    pub truncated_at_offset: Option<u64>,
    /// Blocks with a bad flag or azimuth (skipped inside otherwise good packets).
    pub corrupt_blocks: u64,
    /// Points output.
    pub points: u64,
    /// Returns removed by the range / azimuth / return-type filters.
    pub returns_filtered: u64,
    /// Distinct frames with points output.
    pub frames: u64,
    /// First and last frame index output.
    pub frame_range: Option<[u32; 2]>,
    /// The model decoded.
    pub model: Option<Model>,
    /// How the model was chosen: `override`, `product-id` or `timing`.
    pub model_source: Option<String>,
    /// The product-id byte of the first data packet (hex).
    pub product_id: Option<String>,
    /// Median interval between data packets [µs] (sensor clock).
    pub packet_interval_us: Option<f64>,
    /// The return mode of the packets (the last seen when it changes).
    pub return_mode: Option<ReturnMode>,
    /// Data packets per return mode.
    pub return_modes: BTreeMap<String, u64>,
    /// Vertical correction applied.
    pub vertical_correction: bool,
    /// Earliest and latest point time [s past the first packet's hour].
    pub time_range_past_hour_s: Option<[f64; 2]>,
    /// Duration covered by the points [s].
    pub time_span_s: Option<f64>,
    /// Hour rollovers of the packet clock.
    pub hour_rollovers: u32,
    /// Unix time of the top of the first packet's hour [s].
    pub hour_start_unix_s: Option<f64>,
    /// Where the hour came from: `nmea-rmc`, `nmea-gga` or `capture`.
    pub hour_source: Option<String>,
    /// First point time as ISO 8601 UTC.
    pub utc_start: Option<String>,
    /// Last point time as ISO 8601 UTC.
    pub utc_end: Option<String>,
    /// Median of (capture timestamp − sensor UTC) over data packets [s]
    /// (the recording computer's clock error).
    pub capture_minus_sensor_s: Option<f64>,
    /// PPS status counts.
    pub pps: PpsCounts,
    /// NMEA sentences parsed.
    pub nmea_sentences: u64,
    /// NMEA sentences with a bad checksum or fields.
    pub nmea_invalid: u64,
    /// Kind of the first parsed sentence.
    pub nmea_kind: Option<NmeaKind>,
    /// First NMEA sentence as written.
    pub nmea_first: Option<String>,
    /// Latitude and longitude [°] of the first fix that gives them.
    pub nmea_lat_lon_deg: Option<[f64; 2]>,
    /// MCAP messages read on the topic.
    pub mcap_messages: Option<u64>,
    /// MCAP messages on other topics, by topic.
    pub mcap_other_topics: BTreeMap<String, u64>,
    /// Warnings (model contradictions, empty filters...).
    pub warnings: Vec<String>,
}

/// A decoded capture.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The points (see the module docs for the columns).
    pub cloud: PointCloud,
    /// What was read.
    pub summary: DecodeSummary,
}

/// Decodes a pcap / pcapng / MCAP capture into one cloud (built on the streaming [`Scans`],
/// in columns).
pub fn decode_file(path: &Path, config: &DecodeConfig) -> Result<Decoded> {
    let (columns, summary) = decode_columns(path, config)?;
    Ok(Decoded {
        cloud: columns.into_cloud(),
        summary,
    })
}

/// Decodes a capture into [`PointColumns`] (the fast path: no per-point struct, one `Vec` per
/// column, ready for numpy or [`PointColumns::into_cloud`]).
pub fn decode_columns(path: &Path, config: &DecodeConfig) -> Result<(PointColumns, DecodeSummary)> {
    decode_into(path, config)
}

/// Decodes a whole capture into one buffer `B` of the caller's layout (a [`ScanBuffer`]: the
/// Python wheel's numpy columns, [`PointColumns`]...), decoded straight into it.
pub fn decode_into<B: ScanBuffer>(
    path: &Path,
    config: &DecodeConfig,
) -> Result<(B, DecodeSummary)> {
    let scans = Scans::<_, B>::open_with(path, config)?;
    // Room for the largest point count the file can hold (one 1248-byte pcap record of 384
    // returns per packet), capped: untouched capacity costs no memory.
    let size = std::fs::metadata(path).map_or(0, |m| m.len());
    let estimate = (size / 1248 * 384).min(1 << 26) as usize;
    collect_columns(scans, estimate)
}

/// The summary of a capture without its points: what [`decode_columns`] reports (the point
/// count, time range, frames, hour...), field for field, from a decode that keeps only each
/// point's frame and time, one rotation at a time ([`crate::columns::FrameTimes`]). For
/// callers that read a capture twice and need its span or size first (`fruitcloud georef`,
/// the point count in a PLY / NPY header).
pub fn summarize_file(path: &Path, config: &DecodeConfig) -> Result<DecodeSummary> {
    let mut scans = Scans::<_, crate::columns::FrameTimes>::open_with(path, config)?;
    for scan in &mut scans {
        scan?;
    }
    Ok(scans.summary())
}

/// Decodes a capture from any reader (`name` names it in errors and the summary).
pub fn decode_reader<R: std::io::Read>(
    reader: R,
    name: &Path,
    config: &DecodeConfig,
) -> Result<Decoded> {
    config.validate()?;
    let source = crate::container::PacketSource::from_reader(
        reader,
        name,
        config.data_port,
        config.position_port,
        &config.mcap_topic,
    )?;
    let (columns, summary) =
        collect_columns(Scans::<_, PointColumns>::with_buffer(source, config)?, 0)?;
    Ok(Decoded {
        cloud: columns.into_cloud(),
        summary,
    })
}

fn collect_columns<R: std::io::Read, B: ScanBuffer>(
    scans: Scans<R, B>,
    capacity: usize,
) -> Result<(B, DecodeSummary)> {
    // One gathered scan: the points are decoded straight into the columns returned.
    let mut scans = scans.gather(usize::MAX, capacity);
    let mut all = B::default();
    for scan in &mut scans {
        let mut points = scan?.points;
        if all.point_count() == 0 {
            all = points;
        } else {
            all.append_points(&mut points);
        }
    }
    Ok((all, scans.summary()))
}

/// Accumulates points into the columns of a [`PointCloud`].
#[derive(Debug, Default)]
pub struct CloudBuilder {
    columns: PointColumns,
}

impl CloudBuilder {
    /// Appends points.
    pub fn push(&mut self, points: &[crate::Point]) {
        self.columns.reserve_points(points.len());
        for p in points {
            self.columns.push_point(*p);
        }
    }

    /// Appends columns (moves their points out of `columns`).
    pub fn push_columns(&mut self, columns: &mut PointColumns) {
        if self.columns.is_empty() {
            std::mem::swap(&mut self.columns, columns);
        } else {
            self.columns.append_points(columns);
        }
    }

    /// The cloud (sensor frame, PastHour times).
    pub fn finish(self) -> PointCloud {
        self.columns.into_cloud()
    }
}

/// Turns a decoded cloud's `PastHour` times into `UnixUtc` seconds with the hour found by the
/// decoder (`summary.hour_start_unix_s`). Clouds already in `UnixUtc` are left alone.
pub fn to_unix_utc(cloud: &mut PointCloud, summary: &DecodeSummary) -> Result<()> {
    match cloud.time_reference {
        TimeReference::UnixUtc => return Ok(()),
        TimeReference::PastHour => {}
        other => {
            return Err(Error::Config(format!(
                "cloud time reference is {other:?}; expected past_hour"
            )));
        }
    }
    let Some(h) = summary.hour_start_unix_s else {
        return Err(Error::NoData {
            path: PathBuf::from(&summary.file),
            what: "no position-packet NMEA and no capture timestamps: the UTC hour is unknown"
                .into(),
        });
    };
    if let Some(t) = cloud.time.as_mut() {
        for v in t {
            *v += h;
        }
    }
    cloud.time_reference = TimeReference::UnixUtc;
    Ok(())
}

/// ISO 8601 UTC (`2018-08-01T08:03:10.258000Z`) of a Unix time [s].
pub fn iso_utc(unix_s: f64) -> String {
    let days = (unix_s / 86400.0).floor();
    let sod = unix_s - days * 86400.0;
    let (y, m, d) = crate::position::civil_from_days(days as i64);
    let h = (sod / 3600.0).floor();
    let mi = ((sod - h * 3600.0) / 60.0).floor();
    let s = sod - h * 3600.0 - mi * 60.0;
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:09.6}Z",
        h as u32, mi as u32, s
    )
}
