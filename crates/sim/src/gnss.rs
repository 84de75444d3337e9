//! The simulated RTK-GNSS track of a pass (Leica GPS1200+, 20 Hz, P1 §2.3): the true antenna
//! position plus N(0, σ) noise, written as GRAP TXT (the reference code's input: 6 whitespace
//! columns, UTC hhmmss.ss, unused, E, N, h, unused — METHODS §1.2) and as NMEA ($GPGGA with RTK
//! fixed quality 4 and $GPRMC per epoch).

use crate::config::SimConfig;
use crate::error::Result;
use crate::mtls::PassPlan;
use crate::rng::{Stream, normal, stream};
use crate::scene::Scene;
use pointcloud::atomic;
use pointcloud::nmea::checksum;
use pointcloud::utm::{UtmZone, from_utm};
use std::path::Path;

/// One GNSS epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epoch {
    /// UTC [Unix s], on the receiver's rate grid.
    pub unix_s: f64,
    /// True antenna position, UTM E, N, h [m].
    pub truth: [f64; 3],
    /// Measured (noisy) antenna position, UTM E, N, h [m].
    pub measured: [f64; 3],
}

/// The epochs covering `plan` (plus the configured margin), on the `rate_hz` grid.
pub fn track(scene: &Scene, plan: &PassPlan) -> Vec<Epoch> {
    let cfg: &SimConfig = &scene.config;
    let g = &cfg.gnss;
    let dt = 1.0 / g.rate_hz.max(0.1);
    let k0 = ((plan.start_unix_s - g.margin_s) / dt).ceil() as i64;
    let k1 = ((plan.end_unix_s() + g.margin_s) / dt).floor() as i64;
    let mut rng = stream(cfg.seed, Stream::Gnss, u64::from(plan.spec.code()), 0);
    (k0..=k1)
        .map(|k| {
            // Integer centiseconds keep the times exact on the grid.
            let unix_s = (k as f64 * dt * 100.0).round() / 100.0;
            // Before the start and after the end the platform stands still.
            let tc = unix_s.clamp(plan.start_unix_s, plan.end_unix_s());
            let truth = scene.to_utm(plan.antenna_at(tc));
            let measured = [
                truth[0] + normal(&mut rng, 0.0, g.horizontal_noise_m),
                truth[1] + normal(&mut rng, 0.0, g.horizontal_noise_m),
                truth[2] + normal(&mut rng, 0.0, g.vertical_noise_m),
            ];
            Epoch {
                unix_s,
                truth,
                measured,
            }
        })
        .collect()
}

/// `hhmmss.ss` of a UTC time as the number the GRAP files print (`80150.95` = 08:01:50.95).
fn hhmmss(unix_s: f64) -> (u32, u32, u32, u32) {
    let cs = (unix_s * 100.0).round() as i64;
    let day_cs = cs.rem_euclid(8_640_000);
    let h = (day_cs / 360_000) as u32;
    let m = ((day_cs / 6000) % 60) as u32;
    let s = ((day_cs / 100) % 60) as u32;
    (h, m, s, (day_cs % 100) as u32)
}

fn grap_time(unix_s: f64) -> String {
    let (h, m, s, c) = hhmmss(unix_s);
    format!("{}.{:02}000000", h * 10000 + m * 100 + s, c)
}

/// Writes GRAP TXT: `hhmmss.ss  local-hhmmss.ss  E  N  h  local-hhmmss.ss`, tab-separated with
/// 8 decimals like `GNSS_Track_data_sample.txt` (columns 2 and 6 carry local time; the reference
/// code ignores them).
pub fn write_grap_txt(path: &Path, epochs: &[Epoch], local_utc_offset_h: f64) -> Result<()> {
    atomic::write_with(path, |w| {
        for e in epochs {
            let local = e.unix_s + local_utc_offset_h * 3600.0;
            writeln!(
                w,
                "{}\t{}\t{:.8}\t{:.8}\t{:.8}\t{}",
                grap_time(e.unix_s),
                grap_time(local),
                e.measured[0],
                e.measured[1],
                e.measured[2],
                grap_time(local + 0.08)
            )?;
        }
        Ok(())
    })?;
    Ok(())
}

fn nmea_angle(v: f64, deg_digits: usize) -> String {
    let a = v.abs();
    let deg = a.floor();
    let min = (a - deg) * 60.0;
    format!("{:0dw$}{:010.7}", deg as u32, min, dw = deg_digits)
}

/// Writes the track as NMEA 0183: per epoch a `$GPGGA` (quality 4 = RTK fixed, 12 satellites,
/// HDOP 0.8, orthometric height, geoid separation 0) and a `$GPRMC`, CR LF terminated.
pub fn write_nmea(path: &Path, epochs: &[Epoch], zone: u8) -> Result<()> {
    atomic::write_with(path, |w| {
        let mut prev: Option<[f64; 3]> = None;
        for e in epochs {
            let (lat, lon) = from_utm(e.measured[0], e.measured[1], UtmZone { zone, north: true });
            let (h, m, s, c) = hhmmss(e.unix_s);
            let t = format!("{h:02}{m:02}{s:02}.{c:02}");
            let ns = if lat >= 0.0 { 'N' } else { 'S' };
            let ew = if lon >= 0.0 { 'E' } else { 'W' };
            let gga = format!(
                "GPGGA,{t},{},{ns},{},{ew},4,12,0.8,{:.3},M,0.000,M,1.0,0000",
                nmea_angle(lat, 2),
                nmea_angle(lon, 3),
                e.measured[2]
            );
            write!(w, "${gga}*{:02X}\r\n", checksum(&gga))?;
            // Speed over ground [knots] and course [deg true] from the previous epoch.
            let (sog, cog) = match prev {
                Some(p) => {
                    let (de, dn) = (e.measured[0] - p[0], e.measured[1] - p[1]);
                    let v = (de * de + dn * dn).sqrt() * 20.0;
                    (v * 1.943_844, de.atan2(dn).to_degrees().rem_euclid(360.0))
                }
                None => (0.0, 0.0),
            };
            prev = Some(e.measured);
            let days = (e.unix_s / 86400.0).floor() as i64;
            let (y, mo, d) = civil_from_days(days);
            let rmc = format!(
                "GPRMC,{t},A,{},{ns},{},{ew},{sog:.3},{cog:.1},{d:02}{mo:02}{:02},,,D",
                nmea_angle(lat, 2),
                nmea_angle(lon, 3),
                y.rem_euclid(100)
            );
            write!(w, "${rmc}*{:02X}\r\n", checksum(&rmc))?;
        }
        Ok(())
    })?;
    Ok(())
}

pub use pointcloud::civil::civil_from_days;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grap_time_format() {
        // 2018-08-01 08:01:50.95 UTC
        let t = 1_533_110_510.95;
        assert_eq!(grap_time(t), "80150.95000000");
        assert_eq!(civil_from_days(17_744), (2018, 8, 1));
    }
}
