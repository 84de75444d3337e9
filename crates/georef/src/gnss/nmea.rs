//! NMEA 0183 logs: `$--GGA` gives time of day, latitude, longitude, fix quality, altitude above
//! mean sea level and geoidal separation; `$--RMC` gives time, status and the date `ddmmyy`.
//! Any talker (GP, GN, GL, GA, GB...) is accepted; other sentences are ignored (counted). A
//! checksum `*hh`, when present, must match (XOR of the bytes between `$` and `*`). Anything
//! before the `$` on a line (a logger's timestamp) is skipped.
//!
//! Positions come from GGA (quality 0 = no fix: skipped, counted). When RMC sentences with a date
//! are present, each GGA fix takes the date of the latest RMC before it (next day when its time of
//! day is more than 12 h earlier than that RMC's); without RMC the track is a time-of-day track,
//! dated from the LiDAR. A log with RMC but no GGA is refused (RMC carries no height).

use super::{Coords, NmeaHeight, RawFixes, TimeKind};
use crate::error::{Error, Result};
use crate::time::DAY_S;
use pointcloud::nmea::{checksum, parse_coord, parse_ddmmyy, parse_hhmmss};
use std::path::Path;

/// Parses an NMEA log.
pub fn parse(path: &Path, text: &str, height: NmeaHeight) -> Result<RawFixes> {
    struct Gga {
        tod: f64,
        lat: f64,
        lon: f64,
        h: f64,
        line: u64,
        date: Option<(i64, f64)>, // (day, tod of that RMC)
    }
    let mut ggas: Vec<Gga> = Vec::new();
    let mut last_rmc: Option<(i64, f64)> = None;
    let mut rmc_seen = 0usize;
    let (mut invalid, mut ignored) = (0usize, 0usize);
    for (i, raw) in text.lines().enumerate() {
        let ln = i as u64 + 1;
        let Some(start) = raw.find('$') else {
            if !raw.trim().is_empty() {
                ignored += 1;
            }
            continue;
        };
        let s = raw[start..].trim_end();
        let (body, sum) = match s.split_once('*') {
            Some((b, c)) => (&b[1..], Some(c.trim())),
            None => (&s[1..], None),
        };
        if let Some(c) = sum {
            let want = checksum(body);
            let got = u8::from_str_radix(c, 16).ok();
            if got != Some(want) {
                return Err(Error::line(
                    path,
                    ln,
                    format!("NMEA checksum *{want:02X}"),
                    format!("*{c}"),
                ));
            }
        }
        let f: Vec<&str> = body.split(',').collect();
        let kind = f[0].get(2..).unwrap_or("");
        let bad = |what: &str, v: &str| Error::line(path, ln, what.to_string(), format!("{v:?}"));
        match kind {
            "GGA" => {
                if f.len() < 10 {
                    return Err(Error::line(
                        path,
                        ln,
                        "a GGA sentence with at least 10 fields",
                        format!("{} fields", f.len()),
                    ));
                }
                let quality = f[6].trim();
                if quality.is_empty() || quality == "0" || f[2].is_empty() {
                    invalid += 1;
                    continue;
                }
                let tod = parse_hhmmss(f[1]).ok_or_else(|| bad("GGA time hhmmss.ss", f[1]))?;
                let lat = parse_coord(f[2], f[3], 2, "N", "S")
                    .ok_or_else(|| bad("GGA latitude ddmm.mmmm,N|S", f[2]))?;
                let lon = parse_coord(f[4], f[5], 3, "E", "W")
                    .ok_or_else(|| bad("GGA longitude dddmm.mmmm,E|W", f[4]))?;
                let alt: f64 = f[9]
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| bad("GGA altitude [m]", f[9]))?;
                let sep: f64 = match f.get(11).map(|s| s.trim()) {
                    Some(s) if !s.is_empty() => s
                        .parse()
                        .map_err(|_| bad("GGA geoidal separation [m]", s))?,
                    _ => 0.0,
                };
                let h = match height {
                    NmeaHeight::Ellipsoidal => alt + sep,
                    NmeaHeight::Orthometric => alt,
                };
                ggas.push(Gga {
                    tod,
                    lat,
                    lon,
                    h,
                    line: ln,
                    date: last_rmc,
                });
            }
            "RMC" => {
                rmc_seen += 1;
                if f.len() < 10 {
                    return Err(Error::line(
                        path,
                        ln,
                        "an RMC sentence with at least 10 fields",
                        format!("{} fields", f.len()),
                    ));
                }
                if f[2] != "A" {
                    invalid += 1;
                    continue;
                }
                let tod = parse_hhmmss(f[1]).ok_or_else(|| bad("RMC time hhmmss.ss", f[1]))?;
                let day = parse_ddmmyy(f[9]).ok_or_else(|| bad("RMC date ddmmyy", f[9]))?;
                last_rmc = Some((day, tod));
                // An RMC right after the GGA of the same second dates that GGA too.
                if let Some(g) = ggas.last_mut()
                    && g.date.is_none()
                    && (g.tod - tod).abs() < 1.0
                {
                    g.date = last_rmc;
                }
            }
            _ => ignored += 1,
        }
    }
    if ggas.is_empty() && rmc_seen > 0 {
        return Err(Error::line(
            path,
            1,
            "GGA sentences (RMC alone carries no height)",
            format!("{rmc_seen} RMC and no GGA sentence"),
        ));
    }
    let dated = last_rmc.is_some();
    // Fixes before the first RMC take the first RMC's date.
    let first_date = ggas.iter().find_map(|g| g.date);
    let times = ggas
        .iter()
        .map(|g| {
            if !dated {
                return g.tod;
            }
            // A GGA with no RMC of its own takes the first dated fix's date, else (every GGA
            // came before the first RMC) the last RMC's.
            let Some((day, rtod)) = g.date.or(first_date).or(last_rmc) else {
                return g.tod;
            };
            let mut d = day as f64;
            if g.tod < rtod - DAY_S / 2.0 {
                d += 1.0;
            } else if g.tod > rtod + DAY_S / 2.0 {
                d -= 1.0;
            }
            d * DAY_S + g.tod
        })
        .collect();
    Ok(RawFixes {
        times,
        kind: if dated {
            TimeKind::Unix
        } else {
            TimeKind::OfDay
        },
        coords: Coords::Geographic(ggas.iter().map(|g| [g.lat, g.lon, g.h]).collect()),
        lines: ggas.iter().map(|g| g.line).collect(),
        invalid,
        ignored,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::days_from_civil;

    fn with_sum(s: &str) -> String {
        let c = checksum(s);
        format!("${s}*{c:02X}")
    }

    #[test]
    fn gga_with_rmc_date() {
        let text = [
            with_sum("GPRMC,080309,A,4140.0133,N,00027.4508,E,000.0,000.0,010818,,,A"),
            with_sum("GNGGA,080309.20,4140.0133,N,00027.4508,E,4,12,0.9,233.1,M,50.7,M,1.0,0000"),
            with_sum("GPGSV,3,1,11,01,02,03,04"),
            with_sum("GNGGA,080309.40,4140.0134,N,00027.4509,E,0,12,0.9,233.1,M,50.7,M,1.0,0000"),
            "2018-08-01 logger: $GNGGA,080309.60,4140.0135,S,00027.4510,W,4,12,0.9,233.2,M,50.7,M,,".into(),
        ]
        .join("\n");
        let r = parse(Path::new("a.nmea"), &text, NmeaHeight::Ellipsoidal).unwrap();
        assert_eq!(r.kind, TimeKind::Unix);
        assert_eq!(r.times.len(), 2);
        assert_eq!((r.invalid, r.ignored), (1, 1));
        let t0 = days_from_civil(2018, 8, 1) as f64 * DAY_S + 8.0 * 3600.0 + 189.2;
        assert!((r.times[0] - t0).abs() < 1e-6);
        let Coords::Geographic(g) = &r.coords else {
            panic!()
        };
        assert!((g[0][0] - (41.0 + 40.0133 / 60.0)).abs() < 1e-12);
        assert!((g[0][1] - 27.4508 / 60.0).abs() < 1e-12);
        assert!((g[0][2] - 283.8).abs() < 1e-9);
        assert!(g[1][0] < 0.0 && g[1][1] < 0.0);
        assert_eq!(r.lines, vec![2, 5]);
    }

    #[test]
    fn errors_name_the_line() {
        let p = Path::new("b.nmea");
        let good = with_sum("GPGGA,080309.20,4140.0133,N,00027.4508,E,1,12,0.9,233.1,M,50.7,M,,");
        let e = parse(
            p,
            &format!("{good}\n$GPGGA,080309.40,4140.0133,N*00"),
            NmeaHeight::Ellipsoidal,
        )
        .unwrap_err();
        assert!(e.to_string().contains("b.nmea, line 2"), "{e}");
        let e = parse(
            p,
            &with_sum("GPGGA,080309.20,41x0.0133,N,00027.4508,E,1,12,0.9,233.1,M,50.7,M,,"),
            NmeaHeight::Ellipsoidal,
        )
        .unwrap_err();
        assert!(e.to_string().contains("latitude"), "{e}");
        let r = parse(p, &good, NmeaHeight::Orthometric).unwrap();
        assert_eq!(r.kind, TimeKind::OfDay);
        let Coords::Geographic(g) = &r.coords else {
            panic!()
        };
        assert!((g[0][2] - 233.1).abs() < 1e-9);
        let e = parse(
            p,
            &with_sum("GPRMC,080309,A,4140.0133,N,00027.4508,E,000.0,000.0,010818,,,A"),
            NmeaHeight::Ellipsoidal,
        )
        .unwrap_err();
        assert!(e.to_string().contains("no GGA"), "{e}");
    }
}
