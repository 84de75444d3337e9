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

#[cfg(test)]
mod tests {
    use super::*;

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
