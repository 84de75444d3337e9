//! Live packets over UDP: [`UdpSource`] binds the data (and position) socket, and its packets go
//! through the same [`crate::Scans`] as a capture's ([`crate::PacketSource::from_feed`]), so a
//! live decode writes the bytes an offline decode of the same packets writes.
//!
//! ## Receiving
//! Each socket gets a receive buffer of [`ListenConfig::recv_buffer_bytes`] (`SO_RCVBUF`, then
//! `SO_RCVBUFFORCE` on Linux when the first is capped by `net.core.rmem_max` and the process may
//! exceed it; the size granted is reported) and one thread that only copies each datagram with its
//! receive time into a bounded queue of [`ListenConfig::queue_packets`] packets; decoding reads the
//! queue, so a slow decoder never leaves the socket unread until the queue is full.
//!
//! ## Stopping
//! The source ends when no packet has arrived for [`ListenConfig::idle_timeout_s`] (counted from
//! the first packet: before it, the source waits) or when the caller's stop flag is raised
//! (SIGINT); packets already queued are decoded first.
//!
//! ## Times
//! The offline decoder uses the capture timestamp only for the summary's clock fields (the hour
//! when no position packet gives it, `capture_minus_sensor_s`); points carry the sensor's own
//! clock. Live, the receive time (the system clock, Unix UTC) takes the capture timestamp's
//! place, so decoded points are the same and only those summary fields can differ.
//!
//! ## Counters ([`StreamCounts`], [`SequenceCounter`])
//! Per data packet, from its own µs timestamp: `lost` (gaps of more than 1.5 packet intervals,
//! `round(gap / interval) − 1` each; the interval is the median of the first 16), `duplicated`
//! (same timestamp and same bytes as one of the last 64 packets), `reordered` (timestamp behind
//! the latest one; a late packet that fills a counted gap takes itself off `lost`) and `corrupt`
//! (wrong size, or a block flag that names no laser bank). Every packet is still handed on, as
//! an offline decode of the same packets would see it.
//! Packets lost after the last one received leave no gap, so they are not counted.

use crate::container::{Captured, PacketFeed};
use crate::error::{Error, Result};
use crate::packet::DataPacket;
use crate::types::{BLOCKS_PER_PACKET, HOUR_US, POSITION_PACKET_BYTES};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::hash::{Hash, Hasher};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Data packets whose timestamps set the packet interval of the loss counter.
const CADENCE_PACKETS: usize = 16;
/// Recent packets compared for duplicates.
const DUP_WINDOW: usize = 64;
/// Recent gaps a late packet may fill.
const GAP_WINDOW: usize = 64;
/// How often blocked waits look at the stop flag.
const POLL: Duration = Duration::from_millis(50);

/// How to listen (`[listen]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ListenConfig {
    /// Stop after this long without a packet [s], counted from the first packet.
    pub idle_timeout_s: f64,
    /// Socket receive buffer requested per socket [bytes].
    pub recv_buffer_bytes: usize,
    /// Packets the queue between the receive threads and the decoder holds.
    pub queue_packets: usize,
}

impl Default for ListenConfig {
    fn default() -> Self {
        ListenConfig {
            idle_timeout_s: 2.0,
            recv_buffer_bytes: 64 << 20,
            queue_packets: 1 << 16,
        }
    }
}

impl ListenConfig {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        if !(self.idle_timeout_s.is_finite() && self.idle_timeout_s > 0.0) {
            return Err(Error::Config(format!(
                "idle_timeout_s must be a positive number of seconds, got {}",
                self.idle_timeout_s
            )));
        }
        if self.queue_packets == 0 || self.recv_buffer_bytes == 0 {
            return Err(Error::Config(
                "queue_packets and recv_buffer_bytes must be positive".into(),
            ));
        }
        Ok(())
    }
}

/// Counters of one stream of packets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StreamCounts {
    /// Packets received.
    pub packets: u64,
    /// Payload bytes received.
    pub bytes: u64,
    /// Packets missing from gaps in the packets' timestamps.
    pub lost: u64,
    /// Packets equal (timestamp and bytes) to a recent one.
    pub duplicated: u64,
    /// Packets whose timestamp is behind the latest one.
    pub reordered: u64,
    /// `wrong_size` + `bad_block_flags`.
    pub corrupt: u64,
    /// Payloads of the wrong size (≠ 1206 data, ≠ 512 position).
    pub wrong_size: u64,
    /// Data packets with at least one block flag that names no laser bank.
    pub bad_block_flags: u64,
    /// Packet interval the loss count used [µs] (median of the first packets).
    pub packet_interval_us: Option<f64>,
}

/// Signed difference `a − b` of two µs-past-the-hour timestamps, across the hour wrap.
fn wrapped_diff(a: u32, b: u32) -> i64 {
    let h = HOUR_US as i64;
    let d = (i64::from(a) - i64::from(b)).rem_euclid(h);
    if d > h / 2 { d - h } else { d }
}

fn payload_hash(p: &[u8]) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    p.hash(&mut h);
    h.finish()
}

/// Counts lost, duplicated, reordered and corrupt data packets (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct SequenceCounter {
    counts: StreamCounts,
    interval: Option<f64>,
    /// Timestamps waiting for the interval.
    warmup: Vec<u32>,
    latest: Option<u32>,
    recent: VecDeque<(u32, u64)>,
    /// `(start, end, still missing)` of recent gaps.
    gaps: VecDeque<(u32, u32, u64)>,
}

impl SequenceCounter {
    /// A counter that learns the packet interval from the first packets.
    pub fn new() -> Self {
        SequenceCounter::default()
    }

    /// Looks at one data-socket payload.
    pub fn observe(&mut self, payload: &[u8]) {
        self.counts.packets += 1;
        self.counts.bytes += payload.len() as u64;
        let Some(pkt) = DataPacket::new(payload) else {
            self.counts.wrong_size += 1;
            self.counts.corrupt += 1;
            return;
        };
        let bad = (0..BLOCKS_PER_PACKET)
            .filter(|&b| pkt.block_bank(b).is_none())
            .count();
        if bad > 0 {
            self.counts.bad_block_flags += 1;
            self.counts.corrupt += 1;
            if bad == BLOCKS_PER_PACKET {
                // Not Velodyne data: its timestamp means nothing.
                return;
            }
        }
        let ts = pkt.timestamp_us();
        let h = payload_hash(payload);
        if self.recent.contains(&(ts, h)) {
            self.counts.duplicated += 1;
            return;
        }
        if self.recent.len() == DUP_WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back((ts, h));
        if self.interval.is_some() {
            self.sequence(ts);
            return;
        }
        self.warmup.push(ts);
        if self.warmup.len() >= CADENCE_PACKETS {
            self.settle();
        }
    }

    /// Fixes the interval from the buffered timestamps and counts them.
    fn settle(&mut self) {
        let ts = std::mem::take(&mut self.warmup);
        let mut d: Vec<i64> = ts
            .windows(2)
            .map(|w| wrapped_diff(w[1], w[0]))
            .filter(|&d| d > 0)
            .collect();
        d.sort_unstable();
        // With no positive interval yet (one packet), keep waiting.
        let Some(&m) = d.get(d.len() / 2) else {
            self.warmup = ts;
            return;
        };
        self.interval = Some(m as f64);
        self.counts.packet_interval_us = Some(m as f64);
        for t in ts {
            self.sequence(t);
        }
    }

    fn sequence(&mut self, ts: u32) {
        let interval = self.interval.expect("settled");
        let Some(latest) = self.latest else {
            self.latest = Some(ts);
            return;
        };
        let d = wrapped_diff(ts, latest);
        if d > 0 {
            if d as f64 > 1.5 * interval {
                let missing = ((d as f64 / interval).round() as u64).saturating_sub(1);
                self.counts.lost += missing;
                if self.gaps.len() == GAP_WINDOW {
                    self.gaps.pop_front();
                }
                self.gaps.push_back((latest, ts, missing));
            }
            self.latest = Some(ts);
        } else if d < 0 {
            self.counts.reordered += 1;
            if let Some(g) = self
                .gaps
                .iter_mut()
                .find(|g| g.2 > 0 && wrapped_diff(ts, g.0) > 0 && wrapped_diff(g.1, ts) > 0)
            {
                g.2 -= 1;
                self.counts.lost -= 1;
            }
        }
    }

    /// The counts (counting any packets still waiting for the interval).
    pub fn finish(&mut self) -> StreamCounts {
        if !self.warmup.is_empty() {
            self.settle();
        }
        self.counts.clone()
    }
}

/// What a [`UdpSource`] reports once it has ended.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ListenReport {
    /// The data socket's address.
    pub listen: String,
    /// The position socket's address.
    pub position_listen: Option<String>,
    /// Receive buffer requested per socket [bytes].
    pub recv_buffer_requested_bytes: usize,
    /// Receive buffer the OS granted the data socket [bytes] (Linux reports twice the usable
    /// size).
    pub recv_buffer_granted_bytes: usize,
    /// The same for the position socket.
    pub position_recv_buffer_granted_bytes: Option<usize>,
    /// Idle timeout [s].
    pub idle_timeout_s: f64,
    /// `idle`, `signal` or `error`.
    pub stopped_by: String,
    /// Data packets.
    pub data: StreamCounts,
    /// Position packets (`packets`, `bytes`, `wrong_size`, `corrupt`).
    pub position: StreamCounts,
    /// Most packets waiting in the queue at once.
    pub queue_peak: u64,
    /// Times a receive thread found the queue full and waited.
    pub queue_full_waits: u64,
    /// From the first packet to the last [s].
    pub receive_span_s: f64,
    /// Data packets per second over `receive_span_s`.
    pub data_packets_per_s: f64,
}

/// Addresses and buffer sizes of a bound [`UdpSource`], and its report once it has ended.
#[derive(Debug, Clone)]
pub struct ListenHandle {
    /// The data socket's local address (the port the OS chose for port 0).
    pub data_addr: SocketAddr,
    /// The position socket's local address.
    pub position_addr: Option<SocketAddr>,
    report: Arc<Mutex<Option<ListenReport>>>,
}

impl ListenHandle {
    /// The report, once the source has ended.
    pub fn report(&self) -> Option<ListenReport> {
        self.report.lock().ok().and_then(|r| r.clone())
    }
}

struct Msg {
    position: bool,
    unix_s: f64,
    bytes: Vec<u8>,
}

/// Shared between the receive threads and the source.
#[derive(Default)]
struct Queue {
    len: AtomicU64,
    peak: AtomicU64,
    full_waits: AtomicU64,
}

/// Live packets from UDP sockets (see the module docs).
pub struct UdpSource {
    rx: Receiver<std::result::Result<Msg, String>>,
    halt: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    queue: Arc<Queue>,
    threads: Vec<JoinHandle<()>>,
    idle: Duration,
    cur: Vec<u8>,
    draining: bool,
    ended: bool,
    first: Option<Instant>,
    last: Option<Instant>,
    data: SequenceCounter,
    position: StreamCounts,
    report: ListenReport,
    shared: Arc<Mutex<Option<ListenReport>>>,
    bytes: u64,
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(f64::NAN, |d| d.as_secs_f64())
}

fn addr_name(addr: &SocketAddr) -> std::path::PathBuf {
    format!("udp://{addr}").into()
}

/// Binds `addr` with a receive buffer of `bytes`; returns the socket and the size granted.
fn bind(addr: SocketAddr, bytes: usize) -> Result<(UdpSocket, usize)> {
    use socket2::{Domain, Protocol, Socket, Type};
    let io = |e| Error::io(addr_name(&addr), e);
    let s = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP)).map_err(io)?;
    s.set_recv_buffer_size(bytes).map_err(io)?;
    #[cfg(target_os = "linux")]
    if s.recv_buffer_size().map_err(io)? < bytes {
        // Past net.core.rmem_max when the process may (CAP_NET_ADMIN); refused otherwise.
        use std::os::fd::AsRawFd;
        let v = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
        // SAFETY: a valid socket descriptor and a pointer to a c_int of the length given.
        let _ = unsafe {
            libc::setsockopt(
                s.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RCVBUFFORCE,
                (&v as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
    }
    s.bind(&addr.into()).map_err(io)?;
    let granted = s.recv_buffer_size().map_err(io)?;
    let u: UdpSocket = s.into();
    u.set_read_timeout(Some(POLL)).map_err(io)?;
    Ok((u, granted))
}

fn receive_loop(
    sock: UdpSocket,
    position: bool,
    tx: SyncSender<std::result::Result<Msg, String>>,
    halt: Arc<AtomicBool>,
    queue: Arc<Queue>,
    name: String,
) {
    let mut buf = vec![0u8; 65_536];
    while !halt.load(Ordering::Relaxed) {
        match sock.recv(&mut buf) {
            Ok(n) => {
                let msg = Msg {
                    position,
                    unix_s: unix_now(),
                    bytes: buf[..n].to_vec(),
                };
                let len = queue.len.fetch_add(1, Ordering::Relaxed) + 1;
                queue.peak.fetch_max(len, Ordering::Relaxed);
                match tx.try_send(Ok(msg)) {
                    Ok(()) => {}
                    Err(TrySendError::Full(m)) => {
                        queue.full_waits.fetch_add(1, Ordering::Relaxed);
                        if tx.send(m).is_err() {
                            return;
                        }
                    }
                    Err(TrySendError::Disconnected(_)) => return,
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => {
                let _ = tx.send(Err(format!("{name}: {e}")));
                return;
            }
        }
    }
}

impl UdpSource {
    /// Binds the data socket (and the position socket) and starts receiving; `stop` ends the
    /// source when raised (after the queued packets).
    pub fn bind(
        data: SocketAddr,
        position: Option<SocketAddr>,
        cfg: &ListenConfig,
        stop: Arc<AtomicBool>,
    ) -> Result<(UdpSource, ListenHandle)> {
        cfg.validate()?;
        let (dsock, dgrant) = bind(data, cfg.recv_buffer_bytes)?;
        let data_addr = dsock
            .local_addr()
            .map_err(|e| Error::io(addr_name(&data), e))?;
        let psock = match position {
            Some(p) => {
                let (s, g) = bind(p, cfg.recv_buffer_bytes)?;
                let a = s.local_addr().map_err(|e| Error::io(addr_name(&p), e))?;
                Some((s, g, a))
            }
            None => None,
        };
        let (tx, rx) = std::sync::mpsc::sync_channel(cfg.queue_packets);
        let halt = Arc::new(AtomicBool::new(false));
        let queue = Arc::new(Queue::default());
        let mut threads = Vec::new();
        let mut socks = vec![(dsock, false, data_addr)];
        if let Some((s, _, a)) = &psock {
            socks.push((
                s.try_clone().map_err(|e| Error::io(addr_name(a), e))?,
                true,
                *a,
            ));
        }
        for (s, is_pos, a) in socks {
            let (tx, halt, queue) = (tx.clone(), halt.clone(), queue.clone());
            let name = format!("udp://{a}");
            let h = std::thread::Builder::new()
                .name(format!("recv {a}"))
                .spawn(move || receive_loop(s, is_pos, tx, halt, queue, name))
                .map_err(|e| Error::io(addr_name(&a), e))?;
            threads.push(h);
        }
        let shared = Arc::new(Mutex::new(None));
        let report = ListenReport {
            listen: data_addr.to_string(),
            position_listen: psock.as_ref().map(|(_, _, a)| a.to_string()),
            recv_buffer_requested_bytes: cfg.recv_buffer_bytes,
            recv_buffer_granted_bytes: dgrant,
            position_recv_buffer_granted_bytes: psock.as_ref().map(|(_, g, _)| *g),
            idle_timeout_s: cfg.idle_timeout_s,
            ..Default::default()
        };
        let handle = ListenHandle {
            data_addr,
            position_addr: psock.as_ref().map(|(_, _, a)| *a),
            report: shared.clone(),
        };
        let src = UdpSource {
            rx,
            halt,
            stop,
            queue,
            threads,
            idle: Duration::from_secs_f64(cfg.idle_timeout_s),
            cur: Vec::new(),
            draining: false,
            ended: false,
            first: None,
            last: None,
            data: SequenceCounter::new(),
            position: StreamCounts::default(),
            report,
            shared,
            bytes: 0,
        };
        Ok((src, handle))
    }

    fn end(&mut self, why: &str) {
        if self.ended {
            return;
        }
        self.ended = true;
        self.halt.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let r = &mut self.report;
        r.stopped_by = why.into();
        r.data = self.data.finish();
        r.position = self.position.clone();
        r.queue_peak = self.queue.peak.load(Ordering::Relaxed);
        r.queue_full_waits = self.queue.full_waits.load(Ordering::Relaxed);
        r.receive_span_s = match (self.first, self.last) {
            (Some(a), Some(b)) => (b - a).as_secs_f64(),
            _ => 0.0,
        };
        r.data_packets_per_s = if r.receive_span_s > 0.0 {
            r.data.packets as f64 / r.receive_span_s
        } else {
            0.0
        };
        if let Ok(mut s) = self.shared.lock() {
            *s = Some(r.clone());
        }
    }

    fn take(&mut self, m: Msg) -> Captured<'_> {
        self.queue.len.fetch_sub(1, Ordering::Relaxed);
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.bytes += m.bytes.len() as u64;
        if m.position {
            self.position.packets += 1;
            self.position.bytes += m.bytes.len() as u64;
            if m.bytes.len() != POSITION_PACKET_BYTES {
                self.position.wrong_size += 1;
                self.position.corrupt += 1;
            }
        } else {
            self.data.observe(&m.bytes);
        }
        self.cur = m.bytes;
        if m.position {
            Captured::Position {
                capture_unix_s: m.unix_s,
                payload: &self.cur,
            }
        } else {
            Captured::Data {
                capture_unix_s: m.unix_s,
                payload: &self.cur,
            }
        }
    }
}

impl PacketFeed for UdpSource {
    fn next_packet(&mut self) -> Result<Option<Captured<'_>>> {
        if self.ended {
            return Ok(None);
        }
        loop {
            if !self.draining && self.stop.load(Ordering::Relaxed) {
                self.draining = true;
                self.halt.store(true, Ordering::Relaxed);
            }
            let got = if self.draining {
                match self.rx.try_recv() {
                    Ok(m) => Some(m),
                    Err(_) => {
                        self.end("signal");
                        return Ok(None);
                    }
                }
            } else {
                let wait = match self.last {
                    None => POLL,
                    Some(l) => match self.idle.checked_sub(l.elapsed()) {
                        Some(left) if !left.is_zero() => left.min(POLL),
                        _ => {
                            self.end("idle");
                            return Ok(None);
                        }
                    },
                };
                match self.rx.recv_timeout(wait) {
                    Ok(m) => Some(m),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => {
                        self.end("error");
                        return Ok(None);
                    }
                }
            };
            match got {
                None => continue,
                Some(Err(e)) => {
                    self.end("error");
                    return Err(Error::io(
                        self.report.listen.clone(),
                        std::io::Error::other(e),
                    ));
                }
                Some(Ok(m)) => return Ok(Some(self.take(m))),
            }
        }
    }

    fn bytes(&self) -> u64 {
        self.bytes
    }
}

impl Drop for UdpSource {
    fn drop(&mut self) {
        self.halt.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode::{BlockData, encode_data_packet};
    use crate::types::{Model, ReturnMode};

    /// A VLP-16 data packet `k` of a stream (1327.104 µs apart, rounded), starting near the end
    /// of an hour so that the stream crosses the rollover.
    fn packet(k: u32) -> Vec<u8> {
        let mut blocks = [BlockData::default(); 12];
        for (b, blk) in blocks.iter_mut().enumerate() {
            blk.azimuth_centideg = ((k * 48 + b as u32 * 4) % 36000) as u16;
            blk.channels[0].distance_m = 5.0 + (k % 7) as f32;
        }
        let ts = (HOUR_US as f64 - 20_000.0 + f64::from(k) * 1327.104).round() as u64 % HOUR_US;
        encode_data_packet(&blocks, ts as u32, ReturnMode::Strongest, Model::Vlp16).to_vec()
    }

    fn count(order: &[u32]) -> StreamCounts {
        let mut c = SequenceCounter::new();
        for &k in order {
            c.observe(&packet(k));
        }
        c.finish()
    }

    #[test]
    fn clean_stream_counts_nothing() {
        let order: Vec<u32> = (0..100).collect();
        let c = count(&order);
        assert_eq!(
            (c.packets, c.lost, c.duplicated, c.reordered, c.corrupt),
            (100, 0, 0, 0, 0)
        );
        assert_eq!(c.bytes, 100 * 1206);
        let i = c.packet_interval_us.unwrap();
        assert!((i - 1327.0).abs() <= 1.0, "{i}");
    }

    #[test]
    fn one_each_of_lost_duplicated_reordered() {
        // 10 dropped; 40 sent twice; 70 and 71 swapped; across the hour rollover (packet 16).
        let mut order: Vec<u32> = (0..100).filter(|&k| k != 10).collect();
        let at = order.iter().position(|&k| k == 40).unwrap();
        order.insert(at + 1, 40);
        let a = order.iter().position(|&k| k == 70).unwrap();
        order.swap(a, a + 1);
        let c = count(&order);
        assert_eq!(
            (c.lost, c.duplicated, c.reordered, c.corrupt),
            (1, 1, 1, 0),
            "{c:?}"
        );
        assert_eq!(c.packets, 100);
        // Three lost in a row, and a late packet that arrives after the next one.
        let order: Vec<u32> = (0..50).filter(|k| !(20..23).contains(k)).collect();
        assert_eq!(count(&order).lost, 3);
        let mut order: Vec<u32> = (0..50).collect();
        let x = order.remove(30);
        order.insert(33, x);
        let c = count(&order);
        assert_eq!((c.lost, c.reordered), (0, 1), "{c:?}");
    }

    #[test]
    fn corrupt_packets_are_counted_and_skipped_by_the_sequence() {
        let mut c = SequenceCounter::new();
        for k in 0..40 {
            let mut p = packet(k);
            if k == 5 {
                p.truncate(1000);
            }
            if k == 9 {
                p[0] = 0; // one block flag broken
            }
            if k == 12 {
                for b in 0..12 {
                    p[b * 100] = 0;
                }
            }
            c.observe(&p);
        }
        let c = c.finish();
        assert_eq!(
            (c.wrong_size, c.bad_block_flags, c.corrupt),
            (1, 2, 3),
            "{c:?}"
        );
        // 5 (wrong size) and 12 (no valid block) carry no usable timestamp: two gaps of one.
        assert_eq!(c.lost, 2);
    }

    #[test]
    fn wrapped_differences() {
        let h = HOUR_US as u32;
        assert_eq!(wrapped_diff(5, h - 5), 10);
        assert_eq!(wrapped_diff(h - 5, 5), -10);
        assert_eq!(wrapped_diff(1000, 400), 600);
    }

    #[test]
    fn listen_config_rejects_bad_values() {
        let mut c = ListenConfig::default();
        assert!(c.validate().is_ok());
        c.idle_timeout_s = 0.0;
        assert!(c.validate().is_err());
        c.idle_timeout_s = f64::NAN;
        assert!(c.validate().is_err());
    }

    #[test]
    fn loopback_packets_come_out_in_order_and_the_source_stops_when_idle() {
        let stop = Arc::new(AtomicBool::new(false));
        let cfg = ListenConfig {
            idle_timeout_s: 0.3,
            ..Default::default()
        };
        let (mut src, handle) = UdpSource::bind(
            "127.0.0.1:0".parse().unwrap(),
            Some("127.0.0.1:0".parse().unwrap()),
            &cfg,
            stop,
        )
        .unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        for k in 0..50 {
            tx.send_to(&packet(k), handle.data_addr).unwrap();
        }
        tx.send_to(&[7u8; 512], handle.position_addr.unwrap())
            .unwrap();
        let (mut data, mut pos) = (Vec::new(), 0);
        while let Some(p) = src.next_packet().unwrap() {
            match p {
                Captured::Data {
                    payload,
                    capture_unix_s,
                } => {
                    assert!(capture_unix_s > 1.5e9);
                    data.push(payload.to_vec());
                }
                Captured::Position { payload, .. } => {
                    assert_eq!(payload, &[7u8; 512][..]);
                    pos += 1;
                }
            }
        }
        assert_eq!(data, (0..50).map(packet).collect::<Vec<_>>());
        assert_eq!(pos, 1);
        let r = handle.report().expect("ended");
        assert_eq!(r.stopped_by, "idle");
        assert_eq!(
            (r.data.packets, r.data.lost, r.position.packets),
            (50, 0, 1)
        );
        assert!(r.recv_buffer_granted_bytes > 0);
    }
}
