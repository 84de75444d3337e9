//! Position (telemetry) packets and their NMEA sentences.
//!
//! A 512-byte payload on port 8308: `u32` µs past the top of the hour at byte 198, the PPS status
//! at 202 (0 absent, 1 synchronizing, 2 locked, 3 error), then the NMEA sentence (`$GPRMC` or
//! `$GPGGA`, ASCII, NUL padded) from byte 206 (METHODS §1.1). `$GPRMC` gives the UTC date and
//! time, `$GPGGA` the time of day only; either pins the hour of the packets' µs-past-hour clock.

use crate::types::*;

/// A decoded position packet.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionPacket {
    /// Timestamp [µs past the top of the hour].
    pub timestamp_us: u32,
    /// PPS status (`None` when the byte is above 3).
    pub pps: Option<PpsStatus>,
    /// The NMEA sentence as written (up to the first NUL, trimmed), when printable ASCII.
    pub nmea: Option<String>,
}

impl PositionPacket {
    /// Parses a 512-byte position payload (`None` for another size).
    pub fn parse(bytes: &[u8]) -> Option<PositionPacket> {
        if bytes.len() != POSITION_PACKET_BYTES {
            return None;
        }
        let o = POSITION_TIMESTAMP_OFFSET;
        let timestamp_us = u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        let pps = PpsStatus::from_byte(bytes[POSITION_PPS_OFFSET]);
        let tail = &bytes[POSITION_NMEA_OFFSET..];
        let end = tail.iter().position(|&b| b == 0).unwrap_or(tail.len());
        let s = &tail[..end];
        let nmea = if !s.is_empty()
            && s.iter()
                .all(|b| b.is_ascii() && (b.is_ascii_graphic() || b.is_ascii_whitespace()))
        {
            Some(String::from_utf8_lossy(s).trim().to_string()).filter(|s| !s.is_empty())
        } else {
            None
        };
        Some(PositionPacket {
            timestamp_us,
            pps,
            nmea,
        })
    }
}

/// What an NMEA sentence says about time and place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmeaFix {
    /// Sentence type.
    pub kind: NmeaKind,
    /// UTC time of day [s] (0..86400).
    pub time_of_day_s: f64,
    /// UTC date as days since 1970-01-01 (`$GPRMC` only).
    pub days_since_epoch: Option<i64>,
    /// Latitude [°] when given.
    pub lat_deg: Option<f64>,
    /// Longitude [°] when given.
    pub lon_deg: Option<f64>,
    /// `$GPRMC` status `A` (valid) / `$GPGGA` fix quality > 0.
    pub valid: bool,
}

impl NmeaFix {
    /// The UTC time [s since the epoch], when the sentence carries a date.
    pub fn unix_time_s(&self) -> Option<f64> {
        self.days_since_epoch
            .map(|d| d as f64 * 86400.0 + self.time_of_day_s)
    }
}

/// The NMEA sentence types read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NmeaKind {
    /// Recommended minimum data (date, time, position).
    Rmc,
    /// Fix data (time, position, quality).
    Gga,
}

/// Why an NMEA sentence was not used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NmeaError {
    /// Not `$..RMC` / `$..GGA`.
    UnknownSentence,
    /// The `*hh` checksum does not match.
    Checksum,
    /// A field does not parse.
    Field(&'static str),
}

/// XOR of the bytes between `$` and `*` (the field parsers are shared with georef's NMEA logs:
/// [`pointcloud::nmea`]).
pub use pointcloud::nmea::checksum as nmea_checksum;
use pointcloud::nmea::{parse_coord, parse_ddmmyy, parse_hhmmss};

pub use pointcloud::civil::{civil_from_days, days_from_civil};

/// Parses a `$GPRMC` / `$GPGGA` (any talker) sentence; the checksum is checked when present.
pub fn parse_nmea(sentence: &str) -> Result<NmeaFix, NmeaError> {
    let s = sentence.trim();
    let s = s.strip_prefix('$').ok_or(NmeaError::UnknownSentence)?;
    let body = match s.split_once('*') {
        Some((body, ck)) => {
            let want = u8::from_str_radix(ck.get(..2).ok_or(NmeaError::Checksum)?, 16)
                .map_err(|_| NmeaError::Checksum)?;
            if nmea_checksum(body) != want {
                return Err(NmeaError::Checksum);
            }
            body
        }
        None => s,
    };
    let f: Vec<&str> = body.split(',').collect();
    let id = f[0];
    if id.len() == 5 && id.ends_with("RMC") {
        if f.len() < 10 {
            return Err(NmeaError::Field("RMC field count"));
        }
        let tod = parse_hhmmss(f[1]).ok_or(NmeaError::Field("RMC time"))?;
        let days = parse_ddmmyy(f[9]).ok_or(NmeaError::Field("RMC date"))?;
        Ok(NmeaFix {
            kind: NmeaKind::Rmc,
            time_of_day_s: tod,
            days_since_epoch: Some(days),
            lat_deg: parse_coord(f[3], f[4], 2, "N", "S"),
            lon_deg: parse_coord(f[5], f[6], 3, "E", "W"),
            valid: f[2] == "A",
        })
    } else if id.len() == 5 && id.ends_with("GGA") {
        if f.len() < 7 {
            return Err(NmeaError::Field("GGA field count"));
        }
        let tod = parse_hhmmss(f[1]).ok_or(NmeaError::Field("GGA time"))?;
        Ok(NmeaFix {
            kind: NmeaKind::Gga,
            time_of_day_s: tod,
            days_since_epoch: None,
            lat_deg: parse_coord(f[2], f[3], 2, "N", "S"),
            lon_deg: parse_coord(f[4], f[5], 3, "E", "W"),
            valid: f[6].parse::<u32>().is_ok_and(|q| q > 0),
        })
    } else {
        Err(NmeaError::UnknownSentence)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grap_rmc_parses() {
        // The sentence of the GRAP capture, checksum computed here.
        let body = "GPRMC,080309,A,4140.0133,N,00027.4508,E,000.0,000.0,010818,000.3,W,D";
        let s = format!("${body}*{:02X}", nmea_checksum(body));
        let f = parse_nmea(&s).unwrap();
        assert_eq!(f.kind, NmeaKind::Rmc);
        assert!(f.valid);
        assert_eq!(f.time_of_day_s, 8.0 * 3600.0 + 3.0 * 60.0 + 9.0);
        // 2018-08-01T08:03:09Z
        assert_eq!(f.unix_time_s(), Some(1_533_110_589.0));
        assert!((f.lat_deg.unwrap() - (41.0 + 40.0133 / 60.0)).abs() < 1e-12);
        assert!((f.lon_deg.unwrap() - (27.4508 / 60.0)).abs() < 1e-12);
        let bad = s.replace("*", "*0");
        assert!(parse_nmea(&bad).is_err() || bad == s);
        assert_eq!(
            parse_nmea(&s.replace("4140", "4141")),
            Err(NmeaError::Checksum)
        );
    }

    #[test]
    fn civil_round_trip() {
        for z in [-1000, 0, 17744, 20000, 60000] {
            let (y, m, d) = civil_from_days(z);
            assert_eq!(days_from_civil(y, m, d), z);
        }
        assert_eq!(days_from_civil(2018, 8, 1), 17744);
    }

    #[test]
    fn gga_and_garbage() {
        let body = "GPGGA,123519.50,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        let f = parse_nmea(&format!("${body}*{:02X}", nmea_checksum(body))).unwrap();
        assert_eq!(f.kind, NmeaKind::Gga);
        assert_eq!(f.time_of_day_s, 12.0 * 3600.0 + 35.0 * 60.0 + 19.5);
        assert_eq!(f.unix_time_s(), None);
        assert!(parse_nmea("hello").is_err());
        assert!(parse_nmea("$GPRMC,99").is_err());
        assert!(parse_nmea("$GPRMC,ab,cd,,,,,,,,*").is_err());
        assert!(PositionPacket::parse(&[0u8; 511]).is_none());
        let p = PositionPacket::parse(&[0u8; 512]).unwrap();
        assert_eq!(
            (p.timestamp_us, p.pps, p.nmea),
            (0, Some(PpsStatus::Absent), None)
        );
    }
}
