//! GNSS track readers: the GRAP TXT track, NMEA 0183 logs, CSV with named columns and
//! `sensor_msgs/msg/NavSatFix` messages in MCAP files. Each reader returns [`RawFixes`] (times
//! either absolute or of day, positions either UTM or geographic, with the source line of each);
//! [`load_track`] puts them on Unix UTC times (the date of the LiDAR points for times of day, see
//! [`crate::time::resolve_day_times`]), projects geographic fixes to UTM (zone from the config or
//! from the first fix) and checks the order ([`Track::checked`]).

pub mod csv;
pub mod grap_txt;
pub mod live;
pub mod navsatfix;
pub mod nmea;

use crate::error::{Error, Result};
use crate::time::resolve_day_times;
use crate::track::{Track, TrackReport};
use crate::utm::{UtmZone, to_utm};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format of a GNSS track file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GnssFormat {
    /// From the extension (`.mcap` NavSatFix, `.nmea`/`.nma`/`.gps` NMEA, `.csv` CSV) or the
    /// first line (`$` NMEA, a header with letters CSV, numbers GRAP TXT).
    #[default]
    Auto,
    /// GRAP-UdL-AT TXT: whitespace-separated, column 1 UTC `hhmmss.ss`, columns 3-5 UTM E, N, h.
    GrapTxt,
    /// NMEA 0183: `$--GGA` (position, height) with `$--RMC` (date) when present.
    Nmea,
    /// CSV with a header naming the columns (see [`csv`]).
    Csv,
    /// `sensor_msgs/msg/NavSatFix` (CDR) messages on a topic of an MCAP file.
    Navsatfix,
}

impl GnssFormat {
    /// Parses `auto`, `grap-txt`/`txt`, `nmea`, `csv`, `navsatfix`/`mcap`.
    pub fn from_name(s: &str) -> Option<GnssFormat> {
        Some(match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "auto" => GnssFormat::Auto,
            "grap-txt" | "grap" | "txt" => GnssFormat::GrapTxt,
            "nmea" => GnssFormat::Nmea,
            "csv" => GnssFormat::Csv,
            "navsatfix" | "mcap" => GnssFormat::Navsatfix,
            _ => return None,
        })
    }

    /// The name used in summaries.
    pub fn name(&self) -> &'static str {
        match self {
            GnssFormat::Auto => "auto",
            GnssFormat::GrapTxt => "grap-txt",
            GnssFormat::Nmea => "nmea",
            GnssFormat::Csv => "csv",
            GnssFormat::Navsatfix => "navsatfix",
        }
    }
}

/// Which height NMEA GGA gives the track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NmeaHeight {
    /// Ellipsoidal: antenna altitude above mean sea level + geoidal separation (as RTK tracks in
    /// UTM are usually given).
    #[default]
    Ellipsoidal,
    /// Orthometric: the altitude field alone.
    Orthometric,
}

/// Which time a NavSatFix message carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StampSource {
    /// `header.stamp` (falls back to the log time when zero).
    #[default]
    Header,
    /// The MCAP record's log time.
    Log,
}

/// How to read the GNSS track (`[georef.gnss]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GnssConfig {
    /// File format.
    pub format: GnssFormat,
    /// MCAP topic of the NavSatFix messages.
    pub topic: String,
    /// UTM zone of the output, e.g. `"31N"`. Required for projected inputs (GRAP TXT, CSV with
    /// E/N) that do not say it; for geographic inputs the default is the zone of the first fix.
    pub utm_zone: Option<String>,
    /// Height taken from NMEA GGA.
    pub nmea_height: NmeaHeight,
    /// NavSatFix time source.
    pub navsatfix_time: StampSource,
    /// Sort samples whose times go backwards instead of refusing the file.
    pub reorder: bool,
}

impl Default for GnssConfig {
    fn default() -> Self {
        GnssConfig {
            format: GnssFormat::Auto,
            topic: "/gnss/fix".into(),
            utm_zone: None,
            nmea_height: NmeaHeight::Ellipsoidal,
            navsatfix_time: StampSource::Header,
            reorder: false,
        }
    }
}

/// Times as read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeKind {
    /// Unix UTC seconds.
    Unix,
    /// Seconds since the start of an unknown UTC day.
    OfDay,
}

/// Positions as read.
#[derive(Debug, Clone, PartialEq)]
pub enum Coords {
    /// UTM (E, N, h) [m], zone if the file says it.
    Utm(Vec<[f64; 3]>, Option<UtmZone>),
    /// (latitude [deg], longitude [deg], height [m]).
    Geographic(Vec<[f64; 3]>),
}

/// Fixes as a reader found them, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct RawFixes {
    /// Time of each fix.
    pub times: Vec<f64>,
    /// Scale of `times`.
    pub kind: TimeKind,
    /// Position of each fix.
    pub coords: Coords,
    /// Source line (text) or message index (MCAP), 1-based, of each fix.
    pub lines: Vec<u64>,
    /// Records without a valid fix, skipped.
    pub invalid: usize,
    /// Records of other kinds, ignored.
    pub ignored: usize,
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let off = e.utf8_error().valid_up_to();
        Error::binary(path, off as u64, "UTF-8 text", "invalid UTF-8")
    })
}

/// The format of `path` (resolving [`GnssFormat::Auto`]).
pub fn detect_format(path: &Path, format: GnssFormat) -> Result<GnssFormat> {
    if format != GnssFormat::Auto {
        return Ok(format);
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "mcap" => return Ok(GnssFormat::Navsatfix),
        "nmea" | "nma" | "gps" => return Ok(GnssFormat::Nmea),
        "csv" => return Ok(GnssFormat::Csv),
        _ => {}
    }
    let mut head = vec![0u8; 4096];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        f.read(&mut head).map_err(|e| Error::io(path, e))?
    };
    head.truncate(n);
    if head.starts_with(b"\x89MCAP") {
        return Ok(GnssFormat::Navsatfix);
    }
    let text = String::from_utf8_lossy(&head);
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with('%'))
        .unwrap_or("");
    if first.contains('$') {
        Ok(GnssFormat::Nmea)
    } else if first.chars().any(|c| c.is_ascii_alphabetic()) {
        Ok(GnssFormat::Csv)
    } else {
        Ok(GnssFormat::GrapTxt)
    }
}

/// Reads the fixes of `path`.
pub fn read_fixes(path: &Path, cfg: &GnssConfig) -> Result<(RawFixes, GnssFormat)> {
    let format = detect_format(path, cfg.format)?;
    let raw = match format {
        GnssFormat::GrapTxt => grap_txt::parse(path, &read_text(path)?)?,
        GnssFormat::Nmea => nmea::parse(path, &read_text(path)?, cfg.nmea_height)?,
        GnssFormat::Csv => csv::parse(path, &read_text(path)?)?,
        GnssFormat::Navsatfix => {
            let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
            navsatfix::parse(path, &bytes, &cfg.topic, cfg.navsatfix_time)?
        }
        GnssFormat::Auto => unreachable!("resolved above"),
    };
    if raw.times.is_empty() {
        return Err(Error::line(
            path,
            1,
            format!("at least one valid GNSS fix ({})", format.name()),
            format!(
                "none ({} invalid fixes, {} other records)",
                raw.invalid, raw.ignored
            ),
        ));
    }
    Ok((raw, format))
}

/// The `gnss.utm_zone` of `cfg`, parsed (`None` when not given).
pub(crate) fn config_zone(cfg: &GnssConfig) -> Result<Option<UtmZone>> {
    cfg.utm_zone
        .as_ref()
        .map(|z| {
            UtmZone::parse(z).ok_or_else(|| {
                Error::Config(format!(
                    "gnss.utm_zone {z:?}: expected a zone like \"31N\" or \"19S\""
                ))
            })
        })
        .transpose()
}

/// Reads, dates, projects and checks a GNSS track. `anchor_unix` is a Unix time of the LiDAR data
/// (its first point), used to date tracks that carry only times of day.
pub fn load_track(path: &Path, cfg: &GnssConfig, anchor_unix: f64) -> Result<(Track, TrackReport)> {
    let (raw, format) = read_fixes(path, cfg)?;
    let cfg_zone = config_zone(cfg)?;
    let date_from_lidar = raw.kind == TimeKind::OfDay;
    let times = match raw.kind {
        TimeKind::Unix => raw.times.clone(),
        TimeKind::OfDay => resolve_day_times(&raw.times, anchor_unix),
    };
    let (pos, zone) = match &raw.coords {
        Coords::Utm(p, file_zone) => {
            let zone = match (cfg_zone, file_zone) {
                (Some(c), Some(f)) if c != *f => {
                    return Err(Error::Config(format!(
                        "gnss.utm_zone {c} differs from the zone {f} of {}; reprojecting between \
                         zones is not supported",
                        path.display()
                    )));
                }
                (Some(c), _) => c,
                (None, Some(f)) => *f,
                (None, None) => {
                    return Err(Error::Config(format!(
                        "{} gives UTM coordinates without a zone: set gnss.utm_zone (e.g. \
                         \"31N\", --utm-zone 31N) or use --preset grap-mtls",
                        path.display()
                    )));
                }
            };
            (p.clone(), zone)
        }
        Coords::Geographic(g) => {
            let zone = cfg_zone.unwrap_or_else(|| UtmZone::of(g[0][0], g[0][1]));
            let p = g
                .iter()
                .map(|&[lat, lon, h]| {
                    let (e, n) = to_utm(lat, lon, zone);
                    [e, n, h]
                })
                .collect();
            (p, zone)
        }
    };
    let (track, dups, reordered) =
        Track::checked(path, times, pos, raw.lines.clone(), zone, cfg.reorder)?;
    let (median, max) = track.intervals();
    let report = TrackReport {
        path: path.to_path_buf(),
        format: format.name().into(),
        samples_read: raw.times.len(),
        invalid_fixes_skipped: raw.invalid,
        records_ignored: raw.ignored,
        duplicates_dropped: dups,
        reordered,
        date_from_lidar,
        zone: zone.to_string(),
        samples: track.len(),
        median_interval_s: median,
        max_interval_s: max,
    };
    Ok((track, report))
}

/// Splits a text into (1-based line number, trimmed line), skipping blank and `#`/`%` comment
/// lines.
pub(crate) fn content_lines(text: &str) -> impl Iterator<Item = (u64, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i as u64 + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#') && !l.starts_with('%'))
}

pub(crate) fn parse_f64(path: &Path, line: u64, field: &str, what: &str) -> Result<f64> {
    field
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::line(path, line, what.to_string(), format!("{field:?}")))
}
