//! The packet encoder: firings → valid 1206-byte data packets and 512-byte position packets,
//! written to classic pcap (Ethernet/IPv4/UDP with valid checksums) or to a ROS 2 MCAP
//! (`velodyne_msgs/msg/VelodyneScan`, plus `sensor_msgs/msg/NavSatFix` for a GNSS track).
//!
//! The synthetic orchard ray-casts with [`crate::calib::Calibration::ray`] at the firing azimuths
//! of [`crate::packet::firing_azimuth_deg`] and firing times of [`Model::channel_offset_us`], then
//! encodes the ranges here; decoding returns its hit points within the distance quantisation
//! (2 mm, or 4 mm for the VLP-32C: a range is rounded to the nearest unit).
//!
//! Layout written (see [`crate::types`]): per block `FF EE`, azimuth u16 [0.01°], 32 × {u16
//! distance, u8 reflectivity}; then the u32 timestamp [µs past the hour], the return-mode byte and
//! the product id. In dual mode the caller gives blocks in pairs (even = last, odd = strongest)
//! with equal azimuths.

use crate::container::mcap::VELODYNE_SCAN_SCHEMA;
use crate::error::{Error, Result};
use crate::position::{civil_from_days, nmea_checksum};
use crate::types::*;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// One channel's return.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelReturn {
    /// Range [m]; 0 = no return. Rounded to the model's distance unit; values beyond the u16
    /// range are written as no return.
    pub distance_m: f32,
    /// Reflectivity byte.
    pub reflectivity: u8,
}

/// One 100-byte block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlockData {
    /// Azimuth [0.01°], 0..35999.
    pub azimuth_centideg: u16,
    /// The 32 channel records (VLP-16: channels 0-15 first sequence, 16-31 second).
    pub channels: [ChannelReturn; 32],
}

/// The raw u16 distance of a range in `model`'s unit (0 for no return or out of range).
pub fn raw_distance(distance_m: f32, model: Model) -> u16 {
    let d = f64::from(distance_m);
    if d.is_nan() || d <= 0.0 {
        return 0;
    }
    let raw = (d / model.distance_unit_m()).round();
    if raw < 1.0 {
        1
    } else if raw > f64::from(u16::MAX) {
        0
    } else {
        raw as u16
    }
}

/// Encodes a data packet. Block flags follow the model ([`Model::block_flag`]: `FF EE`, or the
/// VLS-128's bank flags); blocks the model leaves unused (VLS-128 dual return: 8-11) are written
/// as zeros whatever `blocks` holds there.
pub fn encode_data_packet(
    blocks: &[BlockData; 12],
    timestamp_us: u32,
    mode: ReturnMode,
    model: Model,
) -> [u8; DATA_PACKET_BYTES] {
    let mut p = [0u8; DATA_PACKET_BYTES];
    for (b, blk) in blocks.iter().enumerate() {
        let o = b * BLOCK_BYTES;
        let flag = model.block_flag(mode, b);
        if flag == 0 {
            continue;
        }
        p[o..o + 2].copy_from_slice(&flag.to_le_bytes());
        p[o + 2..o + 4].copy_from_slice(&(blk.azimuth_centideg % AZIMUTH_PER_TURN).to_le_bytes());
        for (c, ch) in blk.channels.iter().enumerate() {
            let q = o + 4 + c * CHANNEL_BYTES;
            p[q..q + 2].copy_from_slice(&raw_distance(ch.distance_m, model).to_le_bytes());
            p[q + 2] = ch.reflectivity;
        }
    }
    p[TIMESTAMP_OFFSET..TIMESTAMP_OFFSET + 4]
        .copy_from_slice(&(timestamp_us % HOUR_US as u32).to_le_bytes());
    if model.is_hdl64e() {
        // Status type and value (the HDL-64E's rotating status); the encoder writes none.
        p[RETURN_MODE_OFFSET] = 0;
        p[PRODUCT_ID_OFFSET] = 0;
    } else {
        p[RETURN_MODE_OFFSET] = mode.byte();
        p[PRODUCT_ID_OFFSET] = model.product_id();
    }
    p
}

/// Encodes a position packet: timestamp at 198, PPS at 202, the NMEA sentence from 206
/// (cut to fit, NUL padded).
pub fn encode_position_packet(
    timestamp_us: u32,
    pps: PpsStatus,
    nmea: &str,
) -> [u8; POSITION_PACKET_BYTES] {
    let mut p = [0u8; POSITION_PACKET_BYTES];
    let o = POSITION_TIMESTAMP_OFFSET;
    p[o..o + 4].copy_from_slice(&(timestamp_us % HOUR_US as u32).to_le_bytes());
    p[POSITION_PPS_OFFSET] = pps.byte();
    let b = nmea.as_bytes();
    let n = b.len().min(POSITION_NMEA_MAX_BYTES - 1);
    p[POSITION_NMEA_OFFSET..POSITION_NMEA_OFFSET + n].copy_from_slice(&b[..n]);
    p
}

/// A `$GPRMC` sentence (status A, speed and course 0) for a UTC time and position, with a valid
/// checksum and CR LF. Seconds are written whole (the sentence of the PPS edge), as the VLP-16 does.
pub fn nmea_gprmc(unix_time_s: f64, lat_deg: f64, lon_deg: f64) -> String {
    let t = unix_time_s.floor();
    let days = (t / 86400.0).floor();
    let sod = (t - days * 86400.0) as i64;
    let (y, m, d) = civil_from_days(days as i64);
    let angle = |v: f64, deg_digits: usize| {
        let a = v.abs();
        let deg = a.floor();
        let min = (a - deg) * 60.0;
        format!("{:0dw$}{:07.4}", deg as u32, min, dw = deg_digits)
    };
    let body = format!(
        "GPRMC,{:02}{:02}{:02},A,{},{},{},{},000.0,000.0,{:02}{:02}{:02},,,A",
        sod / 3600,
        (sod / 60) % 60,
        sod % 60,
        angle(lat_deg, 2),
        if lat_deg >= 0.0 { "N" } else { "S" },
        angle(lon_deg, 3),
        if lon_deg >= 0.0 { "E" } else { "W" },
        d,
        m,
        y.rem_euclid(100)
    );
    format!("${body}*{:02X}\r\n", nmea_checksum(&body))
}

/// Internet checksum (RFC 1071) of `data` folded with `initial`.
fn inet_checksum(initial: u32, data: &[u8]) -> u16 {
    let mut sum = initial;
    for c in data.chunks(2) {
        let w = if c.len() == 2 {
            u16::from_be_bytes([c[0], c[1]])
        } else {
            u16::from(c[0]) << 8
        };
        sum += u32::from(w);
    }
    while sum >> 16 != 0 {
        sum = (sum & 0xFFFF) + (sum >> 16);
    }
    !(sum as u16)
}

/// Writes classic pcap (magic a1b2c3d4 little-endian, µs, link type Ethernet), each UDP payload
/// framed as Ethernet II + IPv4 (valid header checksum) + UDP (valid checksum), from the sensor's
/// default address 192.168.1.201 to broadcast.
pub struct PcapWriter<W: Write> {
    w: W,
    ip_id: u16,
    frame: Vec<u8>,
}

/// Source IPv4 address of the frames written (the Velodyne factory default).
pub const SENSOR_IP: [u8; 4] = [192, 168, 1, 201];
/// Destination IPv4 address (broadcast).
pub const BROADCAST_IP: [u8; 4] = [255, 255, 255, 255];

impl<W: Write> PcapWriter<W> {
    /// Writes the global header.
    pub fn new(mut w: W) -> std::io::Result<Self> {
        let mut h = Vec::with_capacity(24);
        h.extend_from_slice(&0xa1b2_c3d4u32.to_le_bytes());
        h.extend_from_slice(&2u16.to_le_bytes());
        h.extend_from_slice(&4u16.to_le_bytes());
        h.extend_from_slice(&0i32.to_le_bytes());
        h.extend_from_slice(&0u32.to_le_bytes());
        h.extend_from_slice(&65535u32.to_le_bytes());
        h.extend_from_slice(&1u32.to_le_bytes());
        w.write_all(&h)?;
        Ok(PcapWriter {
            w,
            ip_id: 0,
            frame: Vec::with_capacity(1300),
        })
    }

    /// Writes one record: a UDP datagram to `dst_port` (source port = `dst_port`, as the sensor
    /// sends) captured at `capture_unix_s`.
    pub fn write_udp(
        &mut self,
        capture_unix_s: f64,
        dst_port: u16,
        payload: &[u8],
    ) -> std::io::Result<()> {
        let f = &mut self.frame;
        f.clear();
        // Ethernet: broadcast destination, a Velodyne OUI source (60:76:88), IPv4.
        f.extend_from_slice(&[0xff; 6]);
        f.extend_from_slice(&[0x60, 0x76, 0x88, 0x00, 0x00, 0x01]);
        f.extend_from_slice(&0x0800u16.to_be_bytes());
        let udp_len = 8 + payload.len();
        let total = 20 + udp_len;
        if total > usize::from(u16::MAX) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "UDP payload too large for one IPv4 datagram",
            ));
        }
        let ip0 = f.len();
        f.extend_from_slice(&[0x45, 0x00]);
        f.extend_from_slice(&(total as u16).to_be_bytes());
        f.extend_from_slice(&self.ip_id.to_be_bytes());
        f.extend_from_slice(&[0x40, 0x00, 64, 17, 0, 0]);
        f.extend_from_slice(&SENSOR_IP);
        f.extend_from_slice(&BROADCAST_IP);
        let ck = inet_checksum(0, &f[ip0..ip0 + 20]);
        f[ip0 + 10..ip0 + 12].copy_from_slice(&ck.to_be_bytes());
        self.ip_id = self.ip_id.wrapping_add(1);
        let u0 = f.len();
        f.extend_from_slice(&dst_port.to_be_bytes());
        f.extend_from_slice(&dst_port.to_be_bytes());
        f.extend_from_slice(&(udp_len as u16).to_be_bytes());
        f.extend_from_slice(&[0, 0]);
        f.extend_from_slice(payload);
        // Pseudo-header: source, destination, zero, protocol, UDP length.
        let mut pseudo = 0u32;
        for c in SENSOR_IP.chunks(2).chain(BROADCAST_IP.chunks(2)) {
            pseudo += u32::from(u16::from_be_bytes([c[0], c[1]]));
        }
        pseudo += 17 + udp_len as u32;
        let mut uck = inet_checksum(pseudo, &f[u0..]);
        if uck == 0 {
            uck = 0xFFFF;
        }
        f[u0 + 6..u0 + 8].copy_from_slice(&uck.to_be_bytes());
        let sec = capture_unix_s.floor();
        let mut usec = ((capture_unix_s - sec) * 1e6).round();
        let mut sec = sec as u32;
        if usec >= 1e6 {
            usec -= 1e6;
            sec += 1;
        }
        let mut h = [0u8; 16];
        h[0..4].copy_from_slice(&sec.to_le_bytes());
        h[4..8].copy_from_slice(&(usec as u32).to_le_bytes());
        h[8..12].copy_from_slice(&(f.len() as u32).to_le_bytes());
        h[12..16].copy_from_slice(&(f.len() as u32).to_le_bytes());
        self.w.write_all(&h)?;
        self.w.write_all(f)
    }

    /// Flushes the records written so far (a spool that grows while packets arrive: a reader
    /// of the file then sees every whole record).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }

    /// The underlying writer.
    pub fn get_ref(&self) -> &W {
        &self.w
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.w.flush()?;
        Ok(self.w)
    }
}

/// The ros2msg schema text of `velodyne_msgs/msg/VelodyneScan` (with its dependencies).
pub const VELODYNE_SCAN_MSG: &str = "\
std_msgs/Header header
VelodynePacket[] packets
================================================================================
MSG: velodyne_msgs/VelodynePacket
builtin_interfaces/Time stamp
uint8[1206] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

/// The ros2msg schema text of `sensor_msgs/msg/NavSatFix`.
pub const NAVSATFIX_MSG: &str = "\
std_msgs/Header header
NavSatStatus status
float64 latitude
float64 longitude
float64 altitude
float64[9] position_covariance
uint8 position_covariance_type
uint8 COVARIANCE_TYPE_UNKNOWN=0
uint8 COVARIANCE_TYPE_APPROXIMATED=1
uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2
uint8 COVARIANCE_TYPE_KNOWN=3
================================================================================
MSG: sensor_msgs/NavSatStatus
int8 status
uint16 service
int8 STATUS_NO_FIX=-1
int8 STATUS_FIX=0
int8 STATUS_SBAS_FIX=1
int8 STATUS_GBAS_FIX=2
uint16 SERVICE_GPS=1
uint16 SERVICE_GLONASS=2
uint16 SERVICE_COMPASS=4
uint16 SERVICE_GALILEO=8
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

/// The ROS 2 type name of a GNSS fix message.
pub const NAVSATFIX_SCHEMA: &str = "sensor_msgs/msg/NavSatFix";

/// A `sensor_msgs/msg/NavSatFix`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSatFix {
    /// Stamp [s since the epoch].
    pub stamp_unix_s: f64,
    /// `status.status`: −1 no fix, 0 fix, 1 SBAS, 2 GBAS (RTK).
    pub status: i8,
    /// `status.service` bits (1 GPS).
    pub service: u16,
    /// Latitude [°].
    pub latitude_deg: f64,
    /// Longitude [°].
    pub longitude_deg: f64,
    /// Altitude [m].
    pub altitude_m: f64,
    /// Row-major ENU covariance [m²].
    pub position_covariance: [f64; 9],
    /// 0 unknown, 1 approximated, 2 diagonal known, 3 known.
    pub position_covariance_type: u8,
}

/// A CDR (little-endian, XCDR1) writer.
struct CdrOut(Vec<u8>);

impl CdrOut {
    fn new() -> Self {
        CdrOut(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u16(&mut self, v: u16) {
        self.align(2);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn time(&mut self, t: f64) {
        let sec = t.floor();
        let mut ns = ((t - sec) * 1e9).round() as u32;
        let mut sec = sec as i32;
        if ns >= 1_000_000_000 {
            ns -= 1_000_000_000;
            sec += 1;
        }
        self.u32(sec as u32);
        self.u32(ns);
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
}

/// CDR bytes of a `VelodyneScan` (header stamp, frame id, packets with their stamps).
pub fn cdr_velodyne_scan(
    stamp_unix_s: f64,
    frame_id: &str,
    packets: &[(f64, [u8; DATA_PACKET_BYTES])],
) -> Vec<u8> {
    let mut c = CdrOut::new();
    c.time(stamp_unix_s);
    c.string(frame_id);
    c.u32(packets.len() as u32);
    for (t, d) in packets {
        c.time(*t);
        c.0.extend_from_slice(d);
    }
    c.0
}

/// CDR bytes of a `NavSatFix`.
pub fn cdr_navsatfix(fix: &NavSatFix, frame_id: &str) -> Vec<u8> {
    let mut c = CdrOut::new();
    c.time(fix.stamp_unix_s);
    c.string(frame_id);
    c.0.push(fix.status as u8);
    c.u16(fix.service);
    c.f64(fix.latitude_deg);
    c.f64(fix.longitude_deg);
    c.f64(fix.altitude_m);
    for v in fix.position_covariance {
        c.f64(v);
    }
    c.0.push(fix.position_covariance_type);
    c.0
}

/// A pass-through writer that also keeps a copy of every byte written at or after a mark (set
/// just before the MCAP summary is written), so that [`McapWriter::finish`] can put the summary
/// in a canonical order and rewrite it in place.
struct TailCopy<W> {
    inner: W,
    state: std::sync::Arc<std::sync::Mutex<TailState>>,
}

/// The stream position, and the mark with the copy of the bytes written from it on.
#[derive(Default)]
struct TailState {
    pos: u64,
    tail: Option<(u64, Vec<u8>)>,
}

impl<W: Write> Write for TailCopy<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let pos = st.pos;
        if let Some((mark, copy)) = &mut st.tail
            && pos + n as u64 > *mark
        {
            let skip = mark.saturating_sub(pos) as usize;
            let at = (pos + skip as u64 - *mark) as usize;
            let bytes = &buf[skip..n];
            if copy.len() < at + bytes.len() {
                copy.resize(at + bytes.len(), 0);
            }
            copy[at..at + bytes.len()].copy_from_slice(bytes);
        }
        st.pos = pos + n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for TailCopy<W> {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        let pos = self.inner.seek(to)?;
        self.state.lock().unwrap_or_else(|e| e.into_inner()).pos = pos;
        Ok(pos)
    }
}

/// MCAP opcodes of the records the canonical summary reorders.
const MCAP_OP_SCHEMA: u8 = 0x03;
const MCAP_OP_CHANNEL: u8 = 0x04;
const MCAP_OP_FOOTER: u8 = 0x02;
/// Footer record (opcode, length, summary_start, summary_offset_start, summary_crc) + magic.
const MCAP_FOOTER_AND_MAGIC: usize = 1 + 8 + 20 + 8;

/// CRC-32 (IEEE 802.3, reflected, as MCAP uses) of `data`.
fn crc32(data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let t = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *e = c;
        }
        t
    });
    let mut c = !0u32;
    for &b in data {
        c = t[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

/// The summary section of an MCAP whose bytes from absolute offset `mark` on are `tail`, with
/// every run of Schema and of Channel records sorted by id (the `mcap` crate writes them from
/// `HashMap`s, in an order that changes from run to run) and the footer's summary CRC
/// recomputed. Returns `(summary_start, bytes from there to the end of the footer)`, or `None`
/// when the tail does not end in a footer whose summary lies inside it.
fn canonical_summary(mark: u64, tail: &[u8]) -> Option<(u64, Vec<u8>)> {
    let n = tail.len();
    if n < MCAP_FOOTER_AND_MAGIC {
        return None;
    }
    let footer = n - MCAP_FOOTER_AND_MAGIC;
    if tail[footer] != MCAP_OP_FOOTER {
        return None;
    }
    let u64_at = |o: usize| u64::from_le_bytes(tail[o..o + 8].try_into().expect("8 bytes"));
    let summary_start = u64_at(footer + 9);
    let offsets_start = u64_at(footer + 17);
    let crc_in = u32::from_le_bytes(tail[footer + 25..footer + 29].try_into().expect("4 bytes"));
    if summary_start == 0 || summary_start < mark {
        return None;
    }
    let s0 = (summary_start - mark) as usize;
    let s1 = if offsets_start == 0 {
        footer
    } else {
        offsets_start.checked_sub(mark)? as usize
    };
    if s0 > s1 || s1 > footer {
        return None;
    }
    // Split the summary records [s0, s1) into (opcode, id, bytes).
    let mut recs: Vec<(u8, u16, &[u8])> = Vec::new();
    let mut o = s0;
    while o < s1 {
        if o + 9 > s1 {
            return None;
        }
        let len = usize::try_from(u64_at(o + 1)).ok()?;
        let end = (o + 9).checked_add(len)?;
        if end > s1 {
            return None;
        }
        let id = if len >= 2 {
            u16::from_le_bytes([tail[o + 9], tail[o + 10]])
        } else {
            0
        };
        recs.push((tail[o], id, &tail[o..end]));
        o = end;
    }
    let mut i = 0;
    while i < recs.len() {
        let op = recs[i].0;
        let mut j = i + 1;
        while j < recs.len() && recs[j].0 == op {
            j += 1;
        }
        if op == MCAP_OP_SCHEMA || op == MCAP_OP_CHANNEL {
            recs[i..j].sort_by_key(|r| r.1);
        }
        i = j;
    }
    let mut out = Vec::with_capacity(footer + 29 - s0);
    for r in &recs {
        out.extend_from_slice(r.2);
    }
    out.extend_from_slice(&tail[s1..footer + 25]);
    let crc = if crc_in == 0 { 0 } else { crc32(&out) };
    out.extend_from_slice(&crc.to_le_bytes());
    Some((summary_start, out))
}

/// Writes a ROS 2 MCAP (profile `ros2`, zstd chunks, summary with indexes): `VelodyneScan`
/// messages on one topic and optionally `NavSatFix` messages on another.
///
/// Deterministic: the same calls give the same bytes. (The `mcap` crate writes the summary's
/// Schema and Channel records from `HashMap`s, in an order that changes from run to run;
/// [`McapWriter::finish`] sorts them by id and rewrites the summary and its CRC in place.)
pub struct McapWriter<W: Write + Seek> {
    w: mcap::Writer<TailCopy<W>>,
    state: std::sync::Arc<std::sync::Mutex<TailState>>,
    scan_channel: u16,
    fix_channel: u16,
    seq: u32,
}

fn mcap_err(what: &str, e: mcap::McapError) -> Error {
    Error::Write {
        what: what.to_string(),
        message: e.to_string(),
    }
}

impl<W: Write + Seek> McapWriter<W> {
    /// Starts an MCAP with a `VelodyneScan` channel on `scan_topic` and a `NavSatFix` channel on
    /// `fix_topic`.
    pub fn new(mut w: W, scan_topic: &str, fix_topic: &str) -> Result<Self> {
        let pos = w.stream_position().map_err(|e| Error::Write {
            what: "MCAP header".into(),
            message: e.to_string(),
        })?;
        let state = std::sync::Arc::new(std::sync::Mutex::new(TailState { pos, tail: None }));
        let w = TailCopy {
            inner: w,
            state: state.clone(),
        };
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .library("fruitcloud pcap-velodyne")
            .create(w)
            .map_err(|e| mcap_err("MCAP header", e))?;
        let s1 = w
            .add_schema(
                VELODYNE_SCAN_SCHEMA,
                "ros2msg",
                VELODYNE_SCAN_MSG.as_bytes(),
            )
            .map_err(|e| mcap_err("MCAP schema", e))?;
        let s2 = w
            .add_schema(NAVSATFIX_SCHEMA, "ros2msg", NAVSATFIX_MSG.as_bytes())
            .map_err(|e| mcap_err("MCAP schema", e))?;
        let meta = BTreeMap::new();
        let scan_channel = w
            .add_channel(s1, scan_topic, "cdr", &meta)
            .map_err(|e| mcap_err("MCAP channel", e))?;
        let fix_channel = w
            .add_channel(s2, fix_topic, "cdr", &meta)
            .map_err(|e| mcap_err("MCAP channel", e))?;
        Ok(McapWriter {
            w,
            state,
            scan_channel,
            fix_channel,
            seq: 0,
        })
    }

    fn ns(t: f64) -> u64 {
        (t * 1e9).round().max(0.0) as u64
    }

    /// Writes one scan message (log time = `stamp_unix_s`).
    pub fn write_scan(
        &mut self,
        stamp_unix_s: f64,
        frame_id: &str,
        packets: &[(f64, [u8; DATA_PACKET_BYTES])],
    ) -> Result<()> {
        let data = cdr_velodyne_scan(stamp_unix_s, frame_id, packets);
        self.seq += 1;
        let h = mcap::records::MessageHeader {
            channel_id: self.scan_channel,
            sequence: self.seq,
            log_time: Self::ns(stamp_unix_s),
            publish_time: Self::ns(stamp_unix_s),
        };
        self.w
            .write_to_known_channel(&h, &data)
            .map_err(|e| mcap_err("MCAP message", e))
    }

    /// Writes one fix message (log time = its stamp).
    pub fn write_navsatfix(&mut self, fix: &NavSatFix, frame_id: &str) -> Result<()> {
        let data = cdr_navsatfix(fix, frame_id);
        self.seq += 1;
        let h = mcap::records::MessageHeader {
            channel_id: self.fix_channel,
            sequence: self.seq,
            log_time: Self::ns(fix.stamp_unix_s),
            publish_time: Self::ns(fix.stamp_unix_s),
        };
        self.w
            .write_to_known_channel(&h, &data)
            .map_err(|e| mcap_err("MCAP message", e))
    }

    /// Writes the summary and footer; returns the inner writer.
    pub fn finish(mut self) -> Result<W> {
        {
            let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
            st.tail = Some((st.pos, Vec::new()));
        }
        self.w.finish().map_err(|e| mcap_err("MCAP summary", e))?;
        let tail = self
            .state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .tail
            .take();
        let mut inner = self.w.into_inner().inner;
        if let Some((mark, bytes)) = tail
            && let Some((start, summary)) = canonical_summary(mark, &bytes)
        {
            let io = |e: std::io::Error| Error::Write {
                what: "MCAP summary".into(),
                message: e.to_string(),
            };
            let end = inner.stream_position().map_err(io)?;
            inner.seek(std::io::SeekFrom::Start(start)).map_err(io)?;
            inner.write_all(&summary).map_err(io)?;
            inner.seek(std::io::SeekFrom::Start(end)).map_err(io)?;
            inner.flush().map_err(io)?;
        }
        Ok(inner)
    }
}

/// Block `b` of a packet of `model` in `mode`: the laser id of its channel 0 and the time of its
/// azimuth after the packet stamp [µs] (the first firing of its slot or sequence); `None` for a
/// block the model leaves unused. In dual mode `b` is the last-return block of a pair
/// ([`Model::dual_pairs`]).
pub fn block_firing(model: Model, mode: ReturnMode, b: usize) -> Option<(usize, f64)> {
    if model == Model::Hdl64eS1 {
        // Blocks of one or two cycles, the stamp after the last (see HDL64E_S1_CYCLE_US).
        if b >= BLOCKS_PER_PACKET {
            return None;
        }
        let long_before = HDL64E_S1_LONG_BLOCKS.iter().filter(|&&l| l < b).count();
        let start = (b + long_before) as f64 * HDL64E_S1_CYCLE_US;
        let end = model.packet_interval_us(mode);
        return Some((32 * (b % 2), start - end));
    }
    if model.is_hdl64e() {
        let (bank, k) = model.banked_firing(mode, b)?;
        return Some((32 * bank, k as f64 * model.block_duration_us()));
    }
    if model.is_banked() {
        let (bank, seq) = model.banked_firing(mode, b)?;
        return Some((
            32 * bank,
            seq as f64 * model.block_duration_us() - VLS128_STAMP_AFTER_FIRST_FIRING_US,
        ));
    }
    let slot = if mode == ReturnMode::Dual { b / 2 } else { b };
    (b < BLOCKS_PER_PACKET).then(|| (0, slot as f64 * model.block_duration_us()))
}

/// Channel `c` of a block whose channel 0 is laser `laser0` ([`block_firing`]): its laser id and
/// firing time after the block's azimuth time [µs] (with the VLS-128's 2.89 µs groups).
pub fn channel_firing(model: Model, laser0: usize, c: usize) -> (usize, f64) {
    if model == Model::Hdl64eS1 {
        (laser0 + c, model.channel_offset_us(c))
    } else if model.is_hdl64e() {
        (laser0 + c, hdl64e_channel_us(model, c))
    } else if model.is_banked() {
        let l = laser0 + c;
        (l, vls128_group(l) as f64 * VLS128_GROUP_US)
    } else {
        (model.laser_of_channel(c), model.channel_offset_us(c))
    }
}

/// What [`write_synthetic_capture`] wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticCapture {
    /// Data packets.
    pub data_packets: u64,
    /// Bytes of the pcap file.
    pub bytes: u64,
    /// Seconds of scan.
    pub seconds: f64,
}

/// Range [m] along `d` from `o` to the synthetic room of [`write_synthetic_capture`], or 0 when
/// the ray escapes it.
fn room_range(o: [f64; 3], d: [f64; 3]) -> f64 {
    let (hx, hy, floor, ceil) = (20.0, 30.0, -1.8, 2.2);
    let mut t = f64::INFINITY;
    for (k, lo, hi) in [(0, -hx, hx), (1, -hy, hy)] {
        if d[k] != 0.0 {
            let w = if d[k] > 0.0 { hi } else { lo };
            t = t.min((w - o[k]) / d[k]);
        }
    }
    if d[2] < 0.0 {
        t = t.min((floor - o[2]) / d[2]);
    }
    let z = o[2] + t * d[2];
    if z > ceil || !(t > 0.3 && t < 120.0) {
        0.0
    } else {
        t
    }
}

/// Writes a synthetic capture of at least `target_bytes` bytes (the generator shared by the
/// decode benchmarks — `examples/gen_capture.rs`, `benches/micro.rs` — and tests).
///
/// The sensor spins at 10 Hz inside a 40 m × 60 m box (walls 4 m high, ground 1.8 m below the
/// sensor); every laser ray is intersected with it, beams that leave the box return nothing.
/// Reflectivity follows the surface (ground 12 %, walls by height, a retro-reflective band);
/// in dual mode the strongest return is a nearer leaf on one laser in four. Packets follow the
/// model's timing, position packets ($GPRMC, PPS locked) arrive every 5 data packets, the clock
/// starts 50 minutes past the hour so that a long capture crosses an hour rollover.
/// Deterministic: the same arguments give the same bytes.
pub fn write_synthetic_capture<W: Write>(
    w: W,
    model: Model,
    mode: ReturnMode,
    target_bytes: u64,
) -> std::io::Result<(W, SyntheticCapture)> {
    let calib = crate::Calibration::for_model(model);
    let mut w = PcapWriter::new(w)?;
    let dt_us = model.packet_interval_us(mode);
    let deg_per_us = 360.0 * 10.0 / 1e6; // 10 Hz
    let hour0_unix = 1_533_110_400.0 + 8.0 * 3600.0; // 2018-08-01 08:00 UTC
    let t_start_us = 50.0 * 60e6;
    let (mut written, mut k) = (24u64, 0u64);
    while written < target_bytes {
        let t_us = t_start_us + k as f64 * dt_us;
        let mut blocks = [BlockData::default(); 12];
        let dual = mode == ReturnMode::Dual;
        for (b, partner) in model.block_slots(dual) {
            let Some((laser0, t_block)) = block_firing(model, mode, b) else {
                continue;
            };
            let ts = t_us + t_block;
            let az = (ts * deg_per_us).rem_euclid(360.0);
            let az_c = ((az * 100.0).round() as u32 % 36000) as u16;
            let mut blk = BlockData {
                azimuth_centideg: az_c,
                ..Default::default()
            };
            let mut second = blk;
            for c in 0..32 {
                let (laser, dt) = channel_firing(model, laser0, c);
                let a = az + dt * deg_per_us;
                let (o, d) = calib.ray(laser, a, true);
                let r = room_range(o, d);
                let z = o[2] + r * d[2];
                let refl = if r == 0.0 {
                    0
                } else if d[2] < 0.0 && z < -1.79 {
                    12
                } else if (1.0..1.2).contains(&z) {
                    200
                } else {
                    (30.0 + 20.0 * z) as u8
                };
                blk.channels[c] = ChannelReturn {
                    distance_m: r as f32,
                    reflectivity: refl,
                };
                second.channels[c] = if laser % 4 == 1 && r > 2.0 {
                    ChannelReturn {
                        distance_m: (r * 0.6) as f32,
                        reflectivity: refl / 2 + 40,
                    }
                } else {
                    blk.channels[c]
                };
            }
            blocks[b] = blk;
            if let Some(p) = partner {
                blocks[p] = second;
            }
        }
        let stamp = (t_us.round() as u64 % 3_600_000_000) as u32;
        let pkt = encode_data_packet(&blocks, stamp, mode, model);
        let capture = hour0_unix + t_us * 1e-6 + 0.0015;
        w.write_udp(capture, 2368, &pkt)?;
        written += 16 + 42 + pkt.len() as u64;
        if k % 5 == 0 {
            let unix = hour0_unix + t_us * 1e-6;
            let nmea = nmea_gprmc(unix, 41.6669, 0.4575);
            let pos = encode_position_packet(stamp, PpsStatus::Locked, &nmea);
            w.write_udp(capture, 8308, &pos)?;
            written += 16 + 42 + pos.len() as u64;
        }
        k += 1;
    }
    let w = w.finish()?;
    Ok((
        w,
        SyntheticCapture {
            data_packets: k,
            bytes: written,
            seconds: k as f64 * dt_us * 1e-6,
        },
    ))
}

#[cfg(test)]
mod synthetic_tests {
    use super::*;

    #[test]
    fn synthetic_capture_is_deterministic_and_decodes() {
        let (a, s) =
            write_synthetic_capture(Vec::new(), Model::Vlp16, ReturnMode::Strongest, 200_000)
                .unwrap();
        let (b, _) =
            write_synthetic_capture(Vec::new(), Model::Vlp16, ReturnMode::Strongest, 200_000)
                .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len() as u64, s.bytes);
        assert!(s.bytes >= 200_000 && s.data_packets > 100, "{s:?}");
        let d = crate::decode_reader(
            &a[..],
            std::path::Path::new("synthetic.pcap"),
            &crate::DecodeConfig::default(),
        )
        .unwrap();
        assert_eq!(d.summary.data_packets, s.data_packets, "{:?}", d.summary);
        // Most rays hit the room: 384 firings per packet, some escape through the ceiling.
        let n = d.cloud.len() as u64;
        assert!(n > s.data_packets * 200 && n <= s.data_packets * 384, "{n}");
    }
}
