//! Containers as adapters that yield packets with their capture time: classic pcap, pcapng and
//! ROS 2 MCAP, sniffed from the first bytes of the file. [`PacketSource`] classifies each captured
//! frame into a Velodyne data packet, a position packet, or a counted skip ([`SkipCounts`]).

pub mod mcap;
pub mod net;
pub mod pcap;
pub mod pcapng;

use crate::error::{Error, Result};
use crate::types::{DATA_PACKET_BYTES, POSITION_PACKET_BYTES};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A captured link-layer frame.
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    /// Byte offset of the record (header) in the file.
    pub offset: u64,
    /// Capture time [s since the epoch] (NaN when the container gives none).
    pub capture_unix_s: f64,
    /// Link type of `data`.
    pub link_type: u32,
    /// The captured bytes.
    pub data: &'a [u8],
    /// The frame's length on the wire (≥ `data.len()` when the snaplen cut it).
    pub orig_len: u32,
}

/// Reads as many bytes as `buf` holds unless the stream ends first; returns the count.
pub(crate) fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// The container kind of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContainerKind {
    /// Classic libpcap.
    Pcap,
    /// pcapng.
    Pcapng,
    /// MCAP (ROS 2).
    Mcap,
    /// Packets received live over UDP ([`PacketFeed`], e.g. [`crate::udp::UdpSource`]).
    Udp,
}

/// Frames and packets skipped, by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct SkipCounts {
    /// Frames that are not IPv4 (ARP, IPv6, LLDP, unsupported link type...).
    pub not_ipv4: u64,
    /// IPv4 packets that are not UDP.
    pub not_udp: u64,
    /// IPv4 fragments (counted and skipped; never reassembled).
    pub ip_fragments: u64,
    /// Malformed IPv4/UDP headers.
    pub bad_headers: u64,
    /// Frames cut short by the capture's snaplen (or otherwise shorter than their headers say).
    pub truncated_by_snaplen: u64,
    /// UDP datagrams to other ports than the data and position ports.
    pub other_ports: u64,
    /// UDP payloads of the wrong size on the data port (≠ 1206) or position port (≠ 512).
    pub wrong_size: u64,
    /// Data packets whose 12 blocks are all corrupt (not Velodyne data, or damaged).
    pub all_blocks_corrupt: u64,
    /// Data packets with an unknown return-mode byte (decoded as strongest).
    pub unknown_return_mode: u64,
    /// Data packets whose timestamp runs backwards by more than 1 s (skipped).
    pub time_jumps: u64,
    /// 1 when the file ends inside a record (the partial record is dropped).
    pub truncated_final_record: u64,
}

impl SkipCounts {
    /// Total frames/packets skipped.
    pub fn total(&self) -> u64 {
        self.not_ipv4
            + self.not_udp
            + self.ip_fragments
            + self.bad_headers
            + self.truncated_by_snaplen
            + self.other_ports
            + self.wrong_size
            + self.all_blocks_corrupt
            + self.time_jumps
            + self.truncated_final_record
    }
}

/// A Velodyne packet out of a container.
#[derive(Debug, Clone, Copy)]
pub enum Captured<'a> {
    /// A 1206-byte data packet.
    Data {
        /// Capture time [s since the epoch] (NaN when unknown).
        capture_unix_s: f64,
        /// The payload.
        payload: &'a [u8],
    },
    /// A 512-byte position packet.
    Position {
        /// Capture time [s since the epoch] (NaN when unknown).
        capture_unix_s: f64,
        /// The payload.
        payload: &'a [u8],
    },
}

/// Packets that arrive from somewhere other than a file (a UDP socket): the hook that lets
/// [`PacketSource::from_feed`] put them through the same [`crate::Scans`] as a capture's.
///
/// A feed has already told data from position packets (by socket / port); it hands on payloads of
/// any size, so that wrong sizes are counted by the decoder (`skipped.wrong_size`).
pub trait PacketFeed {
    /// The next packet, blocking until one arrives; `None` when the feed has ended.
    fn next_packet(&mut self) -> Result<Option<Captured<'_>>>;
    /// Payload bytes received so far (for progress).
    fn bytes(&self) -> u64;
}

enum Inner<R> {
    Pcap(pcap::PcapReader<R>),
    Pcapng(pcapng::PcapngReader<R>),
    Mcap(Box<mcap::McapSource<R>>),
    Feed(Box<dyn PacketFeed>),
}

/// Yields the Velodyne packets of a capture, counting what it skips.
pub struct PacketSource<R> {
    inner: Inner<R>,
    path: PathBuf,
    data_port: u16,
    position_port: u16,
    /// What was skipped so far.
    pub skips: SkipCounts,
    /// Records (frames, or packets in MCAP) read so far.
    pub records: u64,
    /// Byte offset of the truncated final record, if any.
    pub truncated_at: Option<u64>,
    /// 1206-byte UDP payloads seen on ports other than the data port (a hint for errors).
    pub data_sized_on_other_ports: u64,
}

impl PacketSource<std::io::BufReader<std::fs::File>> {
    /// Opens a capture file (kind sniffed from its magic).
    pub fn open(path: &Path, data_port: u16, position_port: u16, mcap_topic: &str) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        PacketSource::from_reader(
            std::io::BufReader::with_capacity(1 << 16, f),
            path,
            data_port,
            position_port,
            mcap_topic,
        )
    }
}

impl<R: Read> PacketSource<R> {
    /// A source over any reader; `path` names it in errors.
    pub fn from_reader(
        mut r: R,
        path: &Path,
        data_port: u16,
        position_port: u16,
        mcap_topic: &str,
    ) -> Result<Self> {
        let mut head = [0u8; 4];
        let n = read_full(&mut r, &mut head).map_err(|e| Error::io(path, e))?;
        if n < 4 {
            return Err(Error::format(
                path,
                n as u64,
                "a pcap, pcapng or MCAP file header",
                format!("end of file after {n} bytes"),
            ));
        }
        let inner = match head {
            [0xd4, 0xc3, 0xb2, 0xa1]
            | [0xa1, 0xb2, 0xc3, 0xd4]
            | [0x4d, 0x3c, 0xb2, 0xa1]
            | [0xa1, 0xb2, 0x3c, 0x4d] => Inner::Pcap(pcap::PcapReader::new(r, head, path)?),
            [0x0a, 0x0d, 0x0d, 0x0a] => Inner::Pcapng(pcapng::PcapngReader::new(r, head, path)?),
            [0x89, b'M', b'C', b'A'] => {
                Inner::Mcap(Box::new(mcap::McapSource::new(r, &head, path, mcap_topic)))
            }
            _ => {
                return Err(Error::format(
                    path,
                    0,
                    "a pcap magic (a1b2c3d4 / a1b23c4d, either byte order), pcapng (0a0d0d0a) or MCAP (89 4d 43 41 50)",
                    format!(
                        "{:02x} {:02x} {:02x} {:02x}",
                        head[0], head[1], head[2], head[3]
                    ),
                ));
            }
        };
        Ok(PacketSource {
            inner,
            path: path.to_path_buf(),
            data_port,
            position_port,
            skips: SkipCounts::default(),
            records: 0,
            truncated_at: None,
            data_sized_on_other_ports: 0,
        })
    }
}

impl PacketSource<std::io::Empty> {
    /// A source over a live [`PacketFeed`]; `name` names it in errors and the summary.
    pub fn from_feed(feed: Box<dyn PacketFeed>, name: &Path) -> Self {
        PacketSource {
            inner: Inner::Feed(feed),
            path: name.to_path_buf(),
            data_port: 0,
            position_port: 0,
            skips: SkipCounts::default(),
            records: 0,
            truncated_at: None,
            data_sized_on_other_ports: 0,
        }
    }
}

impl<R: Read> PacketSource<R> {
    /// The container kind.
    pub fn kind(&self) -> ContainerKind {
        match self.inner {
            Inner::Pcap(_) => ContainerKind::Pcap,
            Inner::Pcapng(_) => ContainerKind::Pcapng,
            Inner::Mcap(_) => ContainerKind::Mcap,
            Inner::Feed(_) => ContainerKind::Udp,
        }
    }

    /// Bytes of the file consumed so far (for progress).
    pub fn offset(&self) -> u64 {
        match &self.inner {
            Inner::Pcap(p) => p.offset(),
            Inner::Pcapng(p) => p.offset(),
            Inner::Mcap(m) => m.offset(),
            Inner::Feed(f) => f.bytes(),
        }
    }

    /// MCAP only: messages read on the topic, and per other topic.
    pub fn mcap_messages(&self) -> Option<(u64, &std::collections::BTreeMap<String, u64>)> {
        match &self.inner {
            Inner::Mcap(m) => Some((m.messages, &m.other_topics)),
            _ => None,
        }
    }

    fn current_data(&self) -> &[u8] {
        match &self.inner {
            Inner::Pcap(p) => p.last_data(),
            Inner::Pcapng(p) => p.last_data(),
            Inner::Mcap(_) | Inner::Feed(_) => &[],
        }
    }

    /// The path being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The next Velodyne packet, skipping (and counting) everything else; `None` at the end.
    pub fn next_packet(&mut self) -> Result<Option<Captured<'_>>> {
        // Classify first, then borrow the record again to return it (keeps the borrow checker happy
        // across loop iterations).
        if matches!(self.inner, Inner::Feed(_)) {
            let Inner::Feed(f) = &mut self.inner else {
                unreachable!()
            };
            let p = f.next_packet()?;
            if p.is_some() {
                self.records += 1;
            }
            return Ok(p);
        }
        if matches!(self.inner, Inner::Mcap(_)) {
            let Inner::Mcap(m) = &mut self.inner else {
                unreachable!()
            };
            return Ok(match m.next_packet()? {
                Some((t, payload)) => {
                    self.records += 1;
                    Some(Captured::Data {
                        capture_unix_s: t,
                        payload,
                    })
                }
                None => None,
            });
        }
        loop {
            let (data_port, position_port) = (self.data_port, self.position_port);
            let rec = match &mut self.inner {
                Inner::Mcap(_) | Inner::Feed(_) => unreachable!("handled above"),
                Inner::Pcap(p) => p.next_record()?,
                Inner::Pcapng(p) => p.next_record()?,
            };
            let rec = match rec {
                Ok(r) => r,
                Err(end) => {
                    if let pcap::End::Truncated(at) = end {
                        self.skips.truncated_final_record = 1;
                        self.truncated_at = Some(at);
                    }
                    return Ok(None);
                }
            };
            self.records += 1;
            let t = rec.capture_unix_s;
            let snap_cut = (rec.data.len() as u64) < u64::from(rec.orig_len);
            match net::udp_payload(rec.link_type, rec.data) {
                net::Frame::Udp { dst_port, payload } => {
                    if dst_port == data_port && payload.len() == DATA_PACKET_BYTES {
                        // Re-borrow to return (the data lives in the reader's buffer).
                        let (start, len) = offset_in(rec.data, payload);
                        let data = self.current_data();
                        return Ok(Some(Captured::Data {
                            capture_unix_s: t,
                            payload: &data[start..start + len],
                        }));
                    }
                    if dst_port == position_port && payload.len() == POSITION_PACKET_BYTES {
                        let (start, len) = offset_in(rec.data, payload);
                        let data = self.current_data();
                        return Ok(Some(Captured::Position {
                            capture_unix_s: t,
                            payload: &data[start..start + len],
                        }));
                    }
                    if dst_port == data_port || dst_port == position_port {
                        self.skips.wrong_size += 1;
                    } else {
                        if payload.len() == DATA_PACKET_BYTES {
                            self.data_sized_on_other_ports += 1;
                        }
                        self.skips.other_ports += 1;
                    }
                }
                net::Frame::Truncated => {
                    if snap_cut {
                        self.skips.truncated_by_snaplen += 1;
                    } else {
                        self.skips.bad_headers += 1;
                    }
                }
                net::Frame::NotIpv4 => self.skips.not_ipv4 += 1,
                net::Frame::NotUdp => self.skips.not_udp += 1,
                net::Frame::Fragment => self.skips.ip_fragments += 1,
                net::Frame::BadHeader => self.skips.bad_headers += 1,
            }
        }
    }
}

/// `(start, len)` of `inner` inside `outer` (a sub-slice).
fn offset_in(outer: &[u8], inner: &[u8]) -> (usize, usize) {
    (
        inner.as_ptr() as usize - outer.as_ptr() as usize,
        inner.len(),
    )
}
