//! Time scales and spans.
//!
//! Every time inside this crate is f64 seconds since 1970-01-01T00:00:00 UTC (Unix time, no leap
//! seconds), the `TimeReference::UnixUtc` of the LiDAR cloud. GNSS sources give either full
//! timestamps (NMEA RMC date + time, CSV ISO 8601 or Unix seconds, NavSatFix header stamps) or only a
//! time of day (GRAP TXT column 1 `hhmmss.ss`, NMEA GGA alone): those are placed on the UTC date
//! of the LiDAR points ([`resolve_day_times`]), choosing for each the day (previous, same, next)
//! nearest to the LiDAR span and carrying a midnight rollover inside the track.
//!
//! The time offset: `t_gnss = t_lidar + time_offset_s` (the reference code's
//! `factor_correct_temps`, added to the Velodyne time before looking up the track).

use serde::{Deserialize, Serialize};

pub use pointcloud::civil::{civil_from_days, days_from_civil};

/// Seconds per day.
pub const DAY_S: f64 = 86_400.0;

/// ISO 8601 UTC text of a Unix time, millisecond resolution (`2018-08-01T08:03:10.258Z`).
pub fn iso_utc(t: f64) -> String {
    if !t.is_finite() {
        return format!("{t}");
    }
    let ms = (t * 1000.0).round() as i64;
    let days = ms.div_euclid(86_400_000);
    let rem = ms.rem_euclid(86_400_000);
    let (y, mo, d) = civil_from_days(days);
    let (h, mi, s, milli) = (
        rem / 3_600_000,
        rem / 60_000 % 60,
        rem / 1000 % 60,
        rem % 1000,
    );
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{milli:03}Z")
}

/// `hhmmss[.sss]` (NMEA, GRAP TXT column 1, which may have lost its leading zero:
/// `80150.95` = 08:01:50.95) → seconds of day; shared with the decoder's position packets.
pub use pointcloud::nmea::parse_hhmmss;

/// Parses `hh:mm:ss[.sss]` into seconds of day.
pub fn parse_hms_colon(s: &str) -> Option<f64> {
    let mut it = s.trim().split(':');
    let h: f64 = it.next()?.parse().ok()?;
    let m: f64 = it.next()?.parse().ok()?;
    let sec: f64 = it.next()?.parse().ok()?;
    if it.next().is_some() || !(0.0..24.0).contains(&h) || !(0.0..60.0).contains(&m) {
        return None;
    }
    if !(0.0..61.0).contains(&sec) {
        return None;
    }
    Some(h * 3600.0 + m * 60.0 + sec)
}

/// Parses an ISO 8601 UTC date-time (`2018-08-01T08:03:10.25Z`, `2018-08-01 08:03:10.25`,
/// `+00:00` offsets or other `±hh:mm` offsets) into Unix seconds.
pub fn parse_iso(s: &str) -> Option<f64> {
    let s = s.trim();
    if s.len() < 19 {
        return None;
    }
    // Every valid form is ASCII; checking first keeps the byte slices below on char boundaries.
    if !s.is_ascii() {
        return None;
    }
    let (date, rest) = s.split_at(10);
    let mut d = date.split('-');
    let y: i64 = d.next()?.parse().ok()?;
    let mo: u32 = d.next()?.parse().ok()?;
    let da: u32 = d.next()?.parse().ok()?;
    if !(1..=12).contains(&mo) || !(1..=31).contains(&da) {
        return None;
    }
    let sep = rest.chars().next()?;
    if sep != 'T' && sep != 't' && sep != ' ' {
        return None;
    }
    let rest = &rest[1..];
    let (clock, offset_s) = if let Some(c) = rest.strip_suffix(['Z', 'z']) {
        (c, 0.0)
    } else if let Some(pos) = rest.rfind(['+', '-']).filter(|&p| p >= 8) {
        let (c, off) = rest.split_at(pos);
        let sign = if off.starts_with('-') { -1.0 } else { 1.0 };
        let off = &off[1..];
        let (oh, om) = off
            .split_once(':')
            .unwrap_or((off.get(..2)?, off.get(2..)?));
        let oh: f64 = oh.parse().ok()?;
        let om: f64 = if om.is_empty() { 0.0 } else { om.parse().ok()? };
        (c, sign * (oh * 3600.0 + om * 60.0))
    } else {
        (rest, 0.0)
    };
    let tod = parse_hms_colon(clock)?;
    Some(days_from_civil(y, mo, da) as f64 * DAY_S + tod - offset_s)
}

/// A closed time interval [s, Unix UTC].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Span {
    /// Start [s].
    pub start: f64,
    /// End [s].
    pub end: f64,
}

impl Span {
    /// The span of a set of times (`None` when empty or not finite).
    pub fn of(times: impl IntoIterator<Item = f64>) -> Option<Span> {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for t in times {
            lo = lo.min(t);
            hi = hi.max(t);
        }
        (lo.is_finite() && hi.is_finite()).then_some(Span { start: lo, end: hi })
    }

    /// Duration [s].
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }

    /// The intersection, `None` when disjoint.
    pub fn intersect(&self, o: &Span) -> Option<Span> {
        let s = self.start.max(o.start);
        let e = self.end.min(o.end);
        (s <= e).then_some(Span { start: s, end: e })
    }

    /// Grows the span to contain `t`.
    pub fn include(&mut self, t: f64) {
        self.start = self.start.min(t);
        self.end = self.end.max(t);
    }

    /// Human text `2018-08-01T08:03:10.258Z → 2018-08-01T08:03:12.269Z (2.011 s)`.
    pub fn describe(&self) -> String {
        format!(
            "{} → {} ({:.3} s)",
            iso_utc(self.start),
            iso_utc(self.end),
            self.duration()
        )
    }
}

/// A span for summaries, with its UTC text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpanReport {
    /// Start, Unix seconds.
    pub start_unix_s: f64,
    /// End, Unix seconds.
    pub end_unix_s: f64,
    /// Start, ISO 8601 UTC.
    pub start_utc: String,
    /// End, ISO 8601 UTC.
    pub end_utc: String,
    /// Duration [s].
    pub duration_s: f64,
}

impl From<Span> for SpanReport {
    fn from(s: Span) -> Self {
        SpanReport {
            start_unix_s: s.start,
            end_unix_s: s.end,
            start_utc: iso_utc(s.start),
            end_utc: iso_utc(s.end),
            duration_s: s.duration(),
        }
    }
}

/// Places times of day (seconds since the start of some UTC day, in file order) on absolute
/// Unix times, near `anchor` (a Unix time, normally the first LiDAR point): the first sample goes
/// on the day (anchor's, the previous or the next) that puts it nearest to the anchor; later
/// samples keep that day, and move to the next one when the time of day drops by more than 12 h
/// (a midnight rollover inside the track).
pub fn resolve_day_times(tod: &[f64], anchor: f64) -> Vec<f64> {
    let Some(&first) = tod.first() else {
        return Vec::new();
    };
    let anchor_day = (anchor / DAY_S).floor();
    let mut day = [anchor_day - 1.0, anchor_day, anchor_day + 1.0]
        .into_iter()
        .min_by(|a, b| {
            let da = (a * DAY_S + first - anchor).abs();
            let db = (b * DAY_S + first - anchor).abs();
            da.total_cmp(&db)
        })
        .unwrap_or(anchor_day);
    let mut prev = first;
    tod.iter()
        .map(|&t| {
            if t < prev - DAY_S / 2.0 {
                day += 1.0;
            } else if t > prev + DAY_S / 2.0 {
                day -= 1.0;
            }
            prev = t;
            day * DAY_S + t
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_round_trip_and_known_dates() {
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2018, 8, 1), 17744);
        assert_eq!(civil_from_days(17744), (2018, 8, 1));
        for z in [-1000, -1, 0, 59, 60, 11016, 17744, 20000, 100_000] {
            let (y, m, d) = civil_from_days(z);
            assert_eq!(days_from_civil(y, m, d), z);
        }
    }

    #[test]
    fn iso_formats_and_parses() {
        // velodyne_decoder's device stamp of the GRAP capture's first scan.
        let t = 1_533_110_590.359_222;
        assert_eq!(iso_utc(t), "2018-08-01T08:03:10.359Z");
        assert!((parse_iso("2018-08-01T08:03:10.359222Z").unwrap() - t).abs() < 1e-6);
        assert!((parse_iso("2018-08-01 10:03:10.359222+02:00").unwrap() - t).abs() < 1e-6);
        assert!(parse_iso("2018-13-01T08:03:10Z").is_none());
        assert!(parse_iso("yesterday").is_none());
    }

    #[test]
    fn hhmmss_with_and_without_leading_zero() {
        assert!((parse_hhmmss("80150.95").unwrap() - (8.0 * 3600.0 + 110.95)).abs() < 1e-9);
        assert!((parse_hhmmss("235959.5").unwrap() - 86399.5).abs() < 1e-9);
        assert!(parse_hhmmss("246000").is_none());
        assert!(parse_hhmmss("87000").is_none());
        assert!(parse_hhmmss("x").is_none());
    }

    #[test]
    fn day_resolution_near_midnight() {
        let anchor = days_from_civil(2018, 8, 1) as f64 * DAY_S + 10.0; // 00:00:10
        let tod = [86_390.0, 86_399.0, 1.0, 5.0];
        let t = resolve_day_times(&tod, anchor);
        assert_eq!(t[0], anchor - 20.0);
        assert_eq!(t[2], anchor - 9.0);
        assert_eq!(t[3], anchor - 5.0);
    }
}
