//! Replaying a capture over UDP: each data packet's payload to one address, each position
//! packet's to another, and extra datagrams (a GNSS track's NMEA sentences, made by the caller)
//! to a third, all on one clock.
//!
//! ## Timing
//! Every datagram has a time on the capture's clock (the record timestamps; extras are put on it
//! by the caller, e.g. UTC + [`CaptureClock::capture_minus_utc_s`]). The [`Pacer`] sends the one
//! at time `t` when the monotonic clock reads `start + (t − t0) / speed`, `t0` the earliest time,
//! so sleeping never accumulates drift; `speed` `None` sends as fast as the socket takes them.
//! Packets are sent in file order: one whose time goes backwards (a reordered capture) is sent
//! at once.
//!
//! Packets are told apart as the decoder does ([`crate::PacketSource`]): by UDP port and size in
//! pcap / pcapng, and MCAP `VelodyneScan` messages hold data packets only.

use crate::columns::PointColumns;
use crate::container::{Captured, ContainerKind, PacketSource};
use crate::decode::DecodeConfig;
use crate::error::{Error, Result};
use crate::stream::StreamDecoder;
use serde::{Deserialize, Serialize};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

/// Data packets fed to the decoder to find the capture's clock.
const CLOCK_PACKETS: u64 = 4096;

/// Where the capture's clock stands against UTC, and its extent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaptureClock {
    /// Container of the capture.
    pub container: Option<ContainerKind>,
    /// Data packets.
    pub data_packets: u64,
    /// Position packets.
    pub position_packets: u64,
    /// First and last record time of the packets [s, capture clock].
    pub capture_range_s: Option<[f64; 2]>,
    /// Capture clock − sensor UTC [s] (the decoder's `capture_minus_sensor_s`), when the capture
    /// pins the sensor's hour.
    pub capture_minus_utc_s: Option<f64>,
    /// Sensor UTC of the first data packet [s since the epoch].
    pub first_packet_utc_s: Option<f64>,
}

/// Reads a capture once: its packet counts and time range, and (from the first
/// 4096 data packets and the position packets among them) its clock against UTC.
pub fn capture_clock(path: &Path, cfg: &DecodeConfig) -> Result<CaptureClock> {
    let mut src = PacketSource::open(path, cfg.data_port, cfg.position_port, &cfg.mcap_topic)?;
    let mut dec = StreamDecoder::new(cfg, path)?;
    let mut sink = PointColumns::default();
    let mut c = CaptureClock {
        container: Some(src.kind()),
        ..Default::default()
    };
    let mut range: Option<[f64; 2]> = None;
    while let Some(p) = src.next_packet()? {
        let t = match p {
            Captured::Data {
                capture_unix_s,
                payload,
            } => {
                c.data_packets += 1;
                if c.data_packets <= CLOCK_PACKETS {
                    dec.push_data(capture_unix_s, payload, &mut sink)?;
                    sink = PointColumns::default();
                }
                capture_unix_s
            }
            Captured::Position {
                capture_unix_s,
                payload,
            } => {
                c.position_packets += 1;
                if c.data_packets <= CLOCK_PACKETS {
                    dec.push_position(capture_unix_s, payload);
                }
                capture_unix_s
            }
        };
        if t.is_finite() {
            range = Some(match range {
                None => [t, t],
                Some([a, b]) => [a.min(t), b.max(t)],
            });
        }
    }
    dec.finish(&mut sink);
    let s = dec.summary();
    c.capture_range_s = range;
    c.capture_minus_utc_s = s.capture_minus_sensor_s;
    if let (Some(off), Some([a, _])) = (c.capture_minus_utc_s, range) {
        c.first_packet_utc_s = Some(a - off);
    }
    Ok(c)
}

/// Paces datagrams on a monotonic clock (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    start: Instant,
    t0: f64,
    speed: Option<f64>,
}

impl Pacer {
    /// A pacer whose time `t0` [s] is now; `speed` `None`: as fast as possible.
    pub fn new(t0: f64, speed: Option<f64>) -> Self {
        Pacer {
            start: Instant::now(),
            t0,
            speed,
        }
    }

    /// How long after the start the datagram of time `t` is due (`None`: at once).
    pub fn due(&self, t: f64) -> Option<Duration> {
        let s = self.speed?;
        let d = (t - self.t0) / s;
        (d.is_finite() && d > 0.0).then(|| Duration::from_secs_f64(d))
    }

    /// Sleeps until the datagram of time `t` is due; returns how late it is then [s].
    pub fn wait(&self, t: f64) -> f64 {
        let Some(due) = self.due(t) else { return 0.0 };
        let target = self.start + due;
        let now = Instant::now();
        if target > now {
            std::thread::sleep(target - now);
        }
        Instant::now()
            .saturating_duration_since(target)
            .as_secs_f64()
    }

    /// Time since the start.
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}

/// Where the streams go.
#[derive(Debug, Clone, Copy)]
pub struct Targets {
    /// Data packets.
    pub data: SocketAddr,
    /// Position packets (not sent when `None`).
    pub position: Option<SocketAddr>,
    /// Extra datagrams.
    pub extra: Option<SocketAddr>,
}

/// An extra datagram (e.g. one NMEA sentence) at a time on the capture's clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Datagram {
    /// Time [s, capture clock].
    pub capture_unix_s: f64,
    /// The payload.
    pub bytes: Vec<u8>,
}

/// Datagrams and bytes sent on one stream.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sent {
    /// Datagrams sent.
    pub packets: u64,
    /// Payload bytes sent.
    pub bytes: u64,
    /// Datagrams of the stream not sent (no address for it, or the send failed).
    pub not_sent: u64,
}

/// What a replay sent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplaySummary {
    /// The capture.
    pub file: String,
    /// Its container.
    pub container: Option<ContainerKind>,
    /// Speed factor (`null`: as fast as possible).
    pub speed: Option<f64>,
    /// Data packets.
    pub data: Sent,
    /// Position packets.
    pub position: Sent,
    /// Extra datagrams (GNSS NMEA).
    pub gnss: Sent,
    /// From the earliest to the latest datagram time [s, capture clock].
    pub capture_duration_s: f64,
    /// `capture_duration_s / speed` [s] (0 at max speed).
    pub expected_duration_s: f64,
    /// Wall time from the first datagram sent to the last [s].
    pub duration_s: f64,
    /// `duration_s − expected_duration_s` [s].
    pub timing_error_s: f64,
    /// The latest a datagram left after its due time [s].
    pub max_late_s: f64,
    /// Data packets per second achieved.
    pub data_packets_per_s: f64,
    /// Payload megabytes per second achieved (all streams).
    pub megabytes_per_s: f64,
    /// Send errors (first one's message in `first_send_error`).
    pub send_errors: u64,
    /// The first send error.
    pub first_send_error: Option<String>,
}

fn sender_for(addr: SocketAddr) -> std::io::Result<UdpSocket> {
    let any: SocketAddr = if addr.is_ipv4() {
        "0.0.0.0:0".parse().expect("address")
    } else {
        "[::]:0".parse().expect("address")
    };
    let s = socket2::Socket::from(UdpSocket::bind(any)?);
    let _ = s.set_send_buffer_size(8 << 20);
    Ok(s.into())
}

/// Sends `bytes` to `addr` on `sock`, counting into `sent` and `sum`.
fn send(
    sock: &UdpSocket,
    addr: Option<SocketAddr>,
    bytes: &[u8],
    sent: &mut Sent,
    sum: &mut ReplaySummary,
) {
    let Some(a) = addr else {
        sent.not_sent += 1;
        return;
    };
    loop {
        match sock.send_to(bytes, a) {
            Ok(_) => {
                sent.packets += 1;
                sent.bytes += bytes.len() as u64;
                return;
            }
            // The kernel's queue is full (max speed): wait for it rather than drop.
            Err(e)
                if e.raw_os_error() == Some(libc::ENOBUFS)
                    || e.kind() == std::io::ErrorKind::WouldBlock =>
            {
                std::thread::sleep(Duration::from_micros(50));
            }
            Err(e) => {
                sent.not_sent += 1;
                sum.send_errors += 1;
                sum.first_send_error
                    .get_or_insert_with(|| format!("sending to {a}: {e}"));
                return;
            }
        }
    }
}

/// Replays `path` to `targets` (module docs); `clock` is [`capture_clock`]'s reading of it,
/// `extra` need not be sorted, `progress` gets the bytes of the capture read so far.
pub fn replay(
    path: &Path,
    cfg: &DecodeConfig,
    clock: &CaptureClock,
    targets: Targets,
    speed: Option<f64>,
    mut extra: Vec<Datagram>,
    mut progress: impl FnMut(u64),
) -> Result<ReplaySummary> {
    if let Some(s) = speed
        && !(s.is_finite() && s > 0.0)
    {
        return Err(Error::Config(format!(
            "speed must be a positive factor, got {s}"
        )));
    }
    extra.sort_by(|a, b| a.capture_unix_s.total_cmp(&b.capture_unix_s));
    let first_extra = extra.first().map(|d| d.capture_unix_s);
    let last_extra = extra.last().map(|d| d.capture_unix_s);
    let t0 = match (clock.capture_range_s, first_extra) {
        (Some([a, _]), Some(e)) => a.min(e),
        (Some([a, _]), None) => a,
        (None, Some(e)) => e,
        (None, None) => 0.0,
    };
    let t1 = match (clock.capture_range_s, last_extra) {
        (Some([_, b]), Some(e)) => b.max(e),
        (Some([_, b]), None) => b,
        (None, Some(e)) => e,
        (None, None) => 0.0,
    };
    let sock =
        sender_for(targets.data).map_err(|e| Error::io(format!("udp://{}", targets.data), e))?;
    let mut src = PacketSource::open(path, cfg.data_port, cfg.position_port, &cfg.mcap_topic)?;
    let mut s = ReplaySummary {
        file: path.display().to_string(),
        container: clock.container,
        speed,
        capture_duration_s: t1 - t0,
        expected_duration_s: speed.map_or(0.0, |v| (t1 - t0) / v),
        ..Default::default()
    };
    let (mut data, mut position, mut gnss) = (Sent::default(), Sent::default(), Sent::default());
    let mut next_extra = 0;
    let pacer = Pacer::new(t0, speed);
    let mut first_sent: Option<Duration> = None;
    let mut n = 0u64;
    while let Some(p) = src.next_packet()? {
        let (t, payload, is_pos) = match p {
            Captured::Data {
                capture_unix_s,
                payload,
            } => (capture_unix_s, payload, false),
            Captured::Position {
                capture_unix_s,
                payload,
            } => (capture_unix_s, payload, true),
        };
        while next_extra < extra.len() && extra[next_extra].capture_unix_s <= t {
            let d = &extra[next_extra];
            s.max_late_s = s.max_late_s.max(pacer.wait(d.capture_unix_s));
            first_sent.get_or_insert_with(|| pacer.elapsed());
            send(&sock, targets.extra, &d.bytes, &mut gnss, &mut s);
            next_extra += 1;
        }
        s.max_late_s = s.max_late_s.max(pacer.wait(t));
        first_sent.get_or_insert_with(|| pacer.elapsed());
        if is_pos {
            send(&sock, targets.position, payload, &mut position, &mut s);
        } else {
            send(&sock, Some(targets.data), payload, &mut data, &mut s);
        }
        n += 1;
        if n.is_multiple_of(256) {
            progress(src.offset());
        }
    }
    for d in &extra[next_extra..] {
        s.max_late_s = s.max_late_s.max(pacer.wait(d.capture_unix_s));
        first_sent.get_or_insert_with(|| pacer.elapsed());
        send(&sock, targets.extra, &d.bytes, &mut gnss, &mut s);
    }
    progress(src.offset());
    let end = pacer.elapsed();
    s.duration_s = first_sent.map_or(0.0, |f| (end - f).as_secs_f64());
    s.timing_error_s = if speed.is_some() {
        s.duration_s - s.expected_duration_s
    } else {
        0.0
    };
    if s.duration_s > 0.0 {
        s.data_packets_per_s = data.packets as f64 / s.duration_s;
        s.megabytes_per_s = (data.bytes + position.bytes + gnss.bytes) as f64 / s.duration_s / 1e6;
    }
    (s.data, s.position, s.gnss) = (data, position, gnss);
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_times_follow_the_capture_clock_over_speed() {
        let p = Pacer::new(100.0, Some(4.0));
        assert_eq!(p.due(100.0), None);
        assert_eq!(p.due(99.0), None); // backwards in time: at once
        assert_eq!(p.due(102.0), Some(Duration::from_millis(500)));
        assert_eq!(Pacer::new(100.0, None).due(200.0), None);
    }

    #[test]
    fn pacing_does_not_drift() {
        // 200 events 1 ms apart at 2×: due 0.5 ms apart, 99.5 ms in all; each sleep's overshoot
        // is absorbed by the next, so the last leaves within a few ms of its due time.
        let p = Pacer::new(0.0, Some(2.0));
        let mut late = 0.0f64;
        for k in 0..200 {
            late = late.max(p.wait(k as f64 * 1e-3));
        }
        let total = p.elapsed().as_secs_f64();
        assert!(total >= 0.0995, "{total}");
        assert!(total < 0.0995 + 0.02, "{total}");
        assert!(late < 0.02, "{late}");
    }

    #[test]
    fn a_bad_speed_is_refused() {
        let t = Targets {
            data: "127.0.0.1:9".parse().unwrap(),
            position: None,
            extra: None,
        };
        let e = replay(
            Path::new("none.pcap"),
            &DecodeConfig::default(),
            &CaptureClock::default(),
            t,
            Some(0.0),
            Vec::new(),
            |_| {},
        )
        .unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
    }
}
