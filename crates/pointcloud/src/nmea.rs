//! NMEA 0183 fields, shared by the two NMEA readers: the decoder's position packets
//! (`pcap_velodyne::position`, one `$GPRMC` / `$GPGGA` per packet) and georeferencing's NMEA
//! logs (`georef::gnss::nmea`). Each reader keeps its own sentence rules (which sentences, which
//! fields are required, how errors are reported); the field formats are parsed here once.

use crate::civil::days_from_civil;

/// The checksum of a sentence: XOR of the bytes between `$` and `*`.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0u8, |a, b| a ^ b)
}

/// `hhmmss[.sss]` → seconds of day (`None` unless hh < 24, mm < 60, ss < 61). The number is read
/// as a whole, so a time that lost its leading zero (`80150.95` = 08:01:50.95, as GRAP TXT
/// tracks write it) reads too.
pub fn parse_hhmmss(s: &str) -> Option<f64> {
    let v: f64 = s.trim().parse().ok()?;
    if !(0.0..240_000.0).contains(&v) {
        return None;
    }
    let h = (v / 10_000.0).floor();
    let m = ((v - h * 10_000.0) / 100.0).floor();
    let sec = v - h * 10_000.0 - m * 100.0;
    if h >= 24.0 || m >= 60.0 || sec >= 61.0 {
        return None;
    }
    Some(h * 3600.0 + m * 60.0 + sec)
}

/// `ddmm.mmmm` (latitude, `deg_digits` 2) or `dddmm.mmmm` (longitude, 3) and its hemisphere
/// field → signed degrees: positive for `pos` (`N`, `E`), negative for `neg` (`S`, `W`), either
/// case. `None` for minutes outside [0, 60), another hemisphere, or a field that does not parse.
pub fn parse_coord(v: &str, hemi: &str, deg_digits: usize, pos: &str, neg: &str) -> Option<f64> {
    if v.len() < deg_digits + 2 {
        return None;
    }
    let d: f64 = v.get(..deg_digits)?.parse().ok()?;
    let m: f64 = v.get(deg_digits..)?.parse().ok()?;
    if !(0.0..60.0).contains(&m) {
        return None;
    }
    let x = d + m / 60.0;
    if hemi.eq_ignore_ascii_case(pos) {
        Some(x)
    } else if hemi.eq_ignore_ascii_case(neg) {
        Some(-x)
    } else {
        None
    }
}

/// An RMC date `ddmmyy` → days since 1970-01-01. Two-digit years: 80-99 → 19xx, 00-79 → 20xx
/// (the GPS epoch, 1980, onward).
pub fn parse_ddmmyy(ddmmyy: &str) -> Option<i64> {
    if ddmmyy.len() != 6 || !ddmmyy.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let d: u32 = ddmmyy[0..2].parse().ok()?;
    let m: u32 = ddmmyy[2..4].parse().ok()?;
    let y: i64 = ddmmyy[4..6].parse().ok()?;
    if !(1..=31).contains(&d) || !(1..=12).contains(&m) {
        return None;
    }
    let y = if y >= 80 { 1900 + y } else { 2000 + y };
    Some(days_from_civil(y, m, d))
}

/// A GNSS fix to write as NMEA ([`gga_sentence`], [`rmc_sentence`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// UTC [s since the epoch]; written to the millisecond.
    pub unix_s: f64,
    /// Latitude [°], north positive.
    pub lat_deg: f64,
    /// Longitude [°], east positive.
    pub lon_deg: f64,
    /// Height [m]: written as the GGA altitude with a geoidal separation of 0, so readers that
    /// add the separation (ellipsoidal) and readers that do not (orthometric) both get it back.
    pub height_m: f64,
}

/// `(hhmmss.sss, ddmmyy)` of a Unix time rounded to the millisecond.
fn nmea_time_date(unix_s: f64) -> (String, String) {
    let ms = (unix_s * 1000.0).round() as i64;
    let days = ms.div_euclid(86_400_000);
    let in_day = ms.rem_euclid(86_400_000);
    let (h, m, sec, milli) = (
        in_day / 3_600_000,
        (in_day / 60_000) % 60,
        (in_day / 1000) % 60,
        in_day % 1000,
    );
    let (y, mo, d) = crate::civil::civil_from_days(days);
    (
        format!("{h:02}{m:02}{sec:02}.{milli:03}"),
        format!("{d:02}{mo:02}{:02}", y.rem_euclid(100)),
    )
}

/// `ddmm.mmmmmmm` / `dddmm.mmmmmmm` and the hemisphere letter (7 decimals of a minute: 0.2 mm).
fn nmea_coord(v: f64, deg_digits: usize, pos: char, neg: char) -> (String, char) {
    let a = v.abs();
    // Round on the whole minute count so that 59.99999999' carries into the degrees.
    let e7 = (a * 60.0 * 1e7).round() as u64;
    let (deg, min_e7) = (e7 / (60 * 10_000_000), e7 % (60 * 10_000_000));
    (
        format!(
            "{deg:0dw$}{:02}.{:07}",
            min_e7 / 10_000_000,
            min_e7 % 10_000_000,
            dw = deg_digits
        ),
        if v < 0.0 { neg } else { pos },
    )
}

/// `$body*HH\r\n` with the checksum of `body`.
fn framed(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body))
}

/// A `$GPGGA` sentence for `fix`: quality 4 (RTK fixed), 12 satellites, HDOP 0.8, CR LF.
pub fn gga_sentence(fix: &Fix) -> String {
    let (t, _) = nmea_time_date(fix.unix_s);
    let (lat, ns) = nmea_coord(fix.lat_deg, 2, 'N', 'S');
    let (lon, ew) = nmea_coord(fix.lon_deg, 3, 'E', 'W');
    framed(&format!(
        "GPGGA,{t},{lat},{ns},{lon},{ew},4,12,0.8,{:.4},M,0.0000,M,,",
        fix.height_m
    ))
}

/// A `$GPRMC` sentence for `fix` (status A, mode D) with speed over ground [knots] and course
/// over ground [° true], CR LF.
pub fn rmc_sentence(fix: &Fix, speed_knots: f64, course_deg: f64) -> String {
    let (t, date) = nmea_time_date(fix.unix_s);
    let (lat, ns) = nmea_coord(fix.lat_deg, 2, 'N', 'S');
    let (lon, ew) = nmea_coord(fix.lon_deg, 3, 'E', 'W');
    framed(&format!(
        "GPRMC,{t},A,{lat},{ns},{lon},{ew},{speed_knots:.3},{course_deg:.1},{date},,,D"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_sentences_read_back() {
        let fix = Fix {
            unix_s: 1_533_110_590.250_4, // 2018-08-01T08:03:10.250Z (rounded to the ms)
            lat_deg: 41.666_888_123,
            lon_deg: -0.457_513_9,
            height_m: 233.125,
        };
        let gga = gga_sentence(&fix);
        let rmc = rmc_sentence(&fix, 0.544, 12.5);
        for s in [&gga, &rmc] {
            assert!(s.starts_with('$') && s.ends_with("\r\n"), "{s:?}");
            let (body, sum) = s[1..s.len() - 2].split_once('*').unwrap();
            assert_eq!(u8::from_str_radix(sum, 16).unwrap(), checksum(body), "{s}");
        }
        let f: Vec<&str> = gga[1..].split(',').collect();
        assert_eq!(f[1], "080310.250");
        let lat = parse_coord(f[2], f[3], 2, "N", "S").unwrap();
        let lon = parse_coord(f[4], f[5], 3, "E", "W").unwrap();
        assert!((lat - fix.lat_deg).abs() < 1e-8 && (lon - fix.lon_deg).abs() < 1e-8);
        assert_eq!(f[9], "233.1250");
        let r: Vec<&str> = rmc[1..].split(',').collect();
        assert_eq!(parse_ddmmyy(r[9]), Some(17744));
        assert_eq!(
            parse_hhmmss(r[1]).unwrap() + 17744.0 * 86400.0,
            1_533_110_590.25
        );
        // A minute count that rounds up carries into the degrees.
        let (c, h) = nmea_coord(-(10.0 + 59.999_999_999 / 60.0), 2, 'N', 'S');
        assert_eq!((c.as_str(), h), ("1100.0000000", 'S'));
    }

    #[test]
    fn times_of_day() {
        assert_eq!(
            parse_hhmmss("080309"),
            Some(8.0 * 3600.0 + 3.0 * 60.0 + 9.0)
        );
        assert_eq!(parse_hhmmss("80309"), parse_hhmmss("080309"));
        assert!((parse_hhmmss("235959.5").unwrap() - 86399.5).abs() < 1e-9);
        assert!(
            (parse_hhmmss("123519.50").unwrap() - (12.0 * 3600.0 + 35.0 * 60.0 + 19.5)).abs()
                < 1e-9
        );
        for bad in ["246000", "87000", "126000", "x", "", "-1", "NaN"] {
            assert_eq!(parse_hhmmss(bad), None, "{bad}");
        }
    }

    #[test]
    fn coordinates() {
        let lat = parse_coord("4140.0133", "N", 2, "N", "S").unwrap();
        assert!((lat - (41.0 + 40.0133 / 60.0)).abs() < 1e-12);
        assert_eq!(parse_coord("4140.0133", "s", 2, "N", "S"), Some(-lat));
        let lon = parse_coord("00027.4508", "W", 3, "E", "W").unwrap();
        assert!((lon + 27.4508 / 60.0).abs() < 1e-12);
        for (v, h) in [
            ("4160.0", "N"),
            ("4140.0", "E"),
            ("41", "N"),
            ("4é40.0", "N"),
            ("", "N"),
        ] {
            assert_eq!(parse_coord(v, h, 2, "N", "S"), None, "{v} {h}");
        }
    }

    #[test]
    fn dates_and_checksums() {
        assert_eq!(parse_ddmmyy("010818"), Some(17744)); // 2018-08-01
        assert_eq!(parse_ddmmyy("311299"), Some(days_from_civil(1999, 12, 31)));
        for bad in ["320818", "011318", "00081", "0a0818", "000818"] {
            assert_eq!(parse_ddmmyy(bad), None, "{bad}");
        }
        // The example sentence of the NMEA 0183 GGA documentation: *47.
        let body = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        assert_eq!(checksum(body), 0x47);
    }
}
