//! `fruitcloud replay` — a capture's packets over UDP with its own timing, and a GNSS track as
//! NMEA on the same clock. Glue only: `pcap_velodyne::replay` paces and sends, `georef` reads the
//! track, `pointcloud::nmea` writes the sentences.

use crate::common::{Common, progress};
use crate::say;
use anyhow::{Context, Result, bail};
use pcap_velodyne::DecodeConfig;
use pcap_velodyne::replay::{self, CaptureClock, Datagram, ReplaySummary, Targets};
use pointcloud::nmea::{Fix, gga_sentence, rmc_sentence};
use serde::Serialize;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;

/// Flags of `fruitcloud replay`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud replay capture.pcap --to 127.0.0.1:2368 --position-to 127.0.0.1:8308
  fruitcloud replay capture.pcap --to 127.0.0.1:2368 --speed 10 --json
  fruitcloud replay capture.pcap --to 127.0.0.1:2368 --gnss track.txt --utm-zone 31N \\
      --gnss-to 127.0.0.1:10110 --speed max

Datagram times: the capture's record timestamps; the track's UTC times are put on that clock
with the capture's offset from the sensor clock (capture_minus_sensor_s of `fruitcloud decode`),
so each fix leaves when the packets of its time do. Fixes from 1 s before the first packet to
1 s after the last are sent, each as a $GPGGA and a $GPRMC (one datagram each). Pacing follows a
monotonic clock against the first datagram's time, so the replay does not drift.")]
pub struct Args {
    /// Capture: classic pcap, pcapng or ROS 2 MCAP.
    input: PathBuf,
    /// Where the data packets go (HOST:PORT).
    #[arg(long, value_name = "HOST:PORT")]
    to: String,
    /// Where the position packets go (not sent without it).
    #[arg(long, value_name = "HOST:PORT")]
    position_to: Option<String>,
    /// GNSS track to send as NMEA (GRAP TXT, NMEA, CSV, NavSatFix MCAP).
    #[arg(long, value_name = "TRACK", requires = "gnss_to")]
    gnss: Option<PathBuf>,
    /// Where the NMEA sentences go.
    #[arg(long, value_name = "HOST:PORT", requires = "gnss")]
    gnss_to: Option<String>,
    /// GNSS format: auto, grap-txt, nmea, csv, navsatfix.
    #[arg(long, value_name = "FMT")]
    gnss_format: Option<String>,
    /// UTM zone of a projected track (GRAP TXT, E/N CSV), e.g. 31N.
    #[arg(long, value_name = "ZONE")]
    utm_zone: Option<String>,
    /// Speed factor over the capture's timing, or `max` (as fast as the socket takes them).
    #[arg(long, value_name = "X|max", default_value = "1")]
    speed: String,
    /// UDP port of the data packets in the capture.
    #[arg(long, value_name = "PORT")]
    data_port: Option<u16>,
    /// UDP port of the position packets in the capture.
    #[arg(long, value_name = "PORT")]
    position_port: Option<u16>,
    /// MCAP topic of the VelodyneScan messages.
    #[arg(long, value_name = "T")]
    topic: Option<String>,
    #[command(flatten)]
    common: Common,
}

/// One address from `HOST:PORT`.
pub fn resolve(flag: &str, s: &str) -> Result<SocketAddr> {
    s.to_socket_addrs()
        .with_context(|| format!("{flag} {s:?}: expected HOST:PORT"))?
        .next()
        .with_context(|| format!("{flag} {s:?}: the host has no address"))
}

fn parse_speed(s: &str) -> Result<Option<f64>> {
    if s.eq_ignore_ascii_case("max") {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
        _ => bail!("--speed {s:?}: expected a positive factor (1, 10, 0.5) or max"),
    }
}

/// The summary printed with `--json`.
#[derive(Serialize)]
struct Summary {
    #[serde(flatten)]
    replay: ReplaySummary,
    /// GNSS fixes sent (each as GGA + RMC).
    gnss_fixes: usize,
    /// The track file.
    gnss_track: Option<String>,
}

/// The track's fixes within the capture, as NMEA datagrams on the capture's clock.
fn nmea_datagrams(args: &Args, clock: &CaptureClock) -> Result<(Vec<Datagram>, usize)> {
    let Some(track_path) = &args.gnss else {
        return Ok((Vec::new(), 0));
    };
    let (Some(offset), Some(first_utc), Some([a, b])) = (
        clock.capture_minus_utc_s,
        clock.first_packet_utc_s,
        clock.capture_range_s,
    ) else {
        bail!(
            "{}: the capture's UTC is unknown (no position-packet NMEA and no record timestamps), so the track cannot be put on its clock",
            args.input.display()
        );
    };
    let mut gcfg = georef::GnssConfig::default();
    if let Some(f) = &args.gnss_format {
        gcfg.format = georef::GnssFormat::from_name(f).with_context(|| {
            format!("--gnss-format {f:?}: expected auto, grap-txt, nmea, csv or navsatfix")
        })?;
    }
    gcfg.utm_zone = args.utm_zone.clone();
    let (track, _) = georef::load_track(track_path, &gcfg, first_utc)?;
    let mut out = Vec::new();
    let mut fixes = 0;
    for k in 0..track.t.len() {
        let t_cap = track.t[k] + offset;
        if t_cap < a - 1.0 || t_cap > b + 1.0 {
            continue;
        }
        let [e, n, h] = track.p[k];
        let (lat, lon) = pointcloud::utm::from_utm(e, n, track.zone);
        let fix = Fix {
            unix_s: track.t[k],
            lat_deg: lat,
            lon_deg: lon,
            height_m: h,
        };
        // Speed and course from the neighbouring samples.
        let (i, j) = (k.saturating_sub(1), (k + 1).min(track.t.len() - 1));
        let (de, dn) = (track.p[j][0] - track.p[i][0], track.p[j][1] - track.p[i][1]);
        let dt = track.t[j] - track.t[i];
        let v = if dt > 0.0 {
            (de * de + dn * dn).sqrt() / dt
        } else {
            0.0
        };
        let course = de.atan2(dn).to_degrees().rem_euclid(360.0);
        for s in [
            gga_sentence(&fix),
            rmc_sentence(&fix, v * 3600.0 / 1852.0, course),
        ] {
            out.push(Datagram {
                capture_unix_s: t_cap,
                bytes: s.into_bytes(),
            });
        }
        fixes += 1;
    }
    Ok((out, fixes))
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let mut cfg: DecodeConfig = args.common.section("decode")?;
    if let Some(p) = args.data_port {
        cfg.data_port = p;
    }
    if let Some(p) = args.position_port {
        cfg.position_port = p;
    }
    if let Some(t) = &args.topic {
        cfg.mcap_topic = t.clone();
    }
    cfg.validate()?;
    let speed = parse_speed(&args.speed)?;
    let targets = Targets {
        data: resolve("--to", &args.to)?,
        position: args
            .position_to
            .as_deref()
            .map(|s| resolve("--position-to", s))
            .transpose()?,
        extra: args
            .gnss_to
            .as_deref()
            .map(|s| resolve("--gnss-to", s))
            .transpose()?,
    };
    let clock = replay::capture_clock(&args.input, &cfg)?;
    let (extra, fixes) = nmea_datagrams(&args, &clock)?;
    let size = std::fs::metadata(&args.input)
        .with_context(|| format!("reading {}", args.input.display()))?
        .len();
    let bar = progress(size, "replaying");
    let s = replay::replay(&args.input, &cfg, &clock, targets, speed, extra, |b| {
        bar.set_position(b)
    })?;
    bar.finish_and_clear();
    if let Some(e) = &s.first_send_error {
        say!("warning: {} datagrams not sent; first: {e}", s.send_errors);
    }
    say!(
        "{}: {} data packets ({:.1} MB), {} position packets, {} NMEA sentences ({fixes} fixes) in {:.3} s (capture {:.3} s at {}: expected {:.3} s, late at most {:.1} ms), {:.0} data packets/s",
        args.input.display(),
        s.data.packets,
        s.data.bytes as f64 / 1e6,
        s.position.packets,
        s.gnss.packets,
        s.duration_s,
        s.capture_duration_s,
        speed.map_or("max speed".into(), |v| format!("{v}×")),
        s.expected_duration_s,
        s.max_late_s * 1e3,
        s.data_packets_per_s,
    );
    if s.position.not_sent > 0 {
        say!(
            "  {} position packets not sent (no --position-to)",
            s.position.not_sent
        );
    }
    args.common.emit(&Summary {
        replay: s,
        gnss_fixes: fixes,
        gnss_track: args.gnss.as_ref().map(|p| p.display().to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds() {
        assert_eq!(parse_speed("max").unwrap(), None);
        assert_eq!(parse_speed("10").unwrap(), Some(10.0));
        assert_eq!(parse_speed("0.5").unwrap(), Some(0.5));
        for bad in ["0", "-1", "fast", "inf", "NaN"] {
            assert!(parse_speed(bad).is_err(), "{bad}");
        }
    }
}
