//! ROS 2 MCAP recordings: `velodyne_msgs/msg/VelodyneScan` messages on one topic, CDR-decoded.
//!
//! `VelodyneScan = { std_msgs/Header header, VelodynePacket[] packets }`,
//! `VelodynePacket = { builtin_interfaces/Time stamp, uint8[1206] data }`,
//! `Header = { Time stamp, string frame_id }`, `Time = { int32 sec, uint32 nanosec }`.
//! CDR (XCDR1): a 4-byte encapsulation header (`00 01` little-endian, `00 00` big-endian), then
//! the fields, each aligned to its size relative to the end of that header; strings are a u32
//! length (including the NUL) and the bytes; sequences a u32 count. The file is read linearly
//! (the `mcap` crate's sans-io reader), one chunk at a time.
//!
//! Bounded memory on hostile files: the reader allocates what record and chunk headers declare,
//! so (1) reads are asked for in blocks of at most [`READ_BLOCK_BYTES`] (its buffer only grows
//! with bytes that exist), (2) every record header is checked as it streams past
//! ([`RecordScan`], shared with georef's NavSatFix reader): it must end within the file (or its
//! uncompressed chunk), and a chunk's `uncompressed_size` may exceed its `compressed_size` by at
//! most [`pointcloud::mcap_bounds::MAX_MCAP_COMPRESSION_RATIO`], and (3) the reader gets a record
//! length limit of [`pointcloud::mcap_bounds::mcap_record_limit`] (file length × that ratio,
//! clamped), which also bounds the records inside compressed chunks.

use crate::error::{Error, Result};
use crate::types::DATA_PACKET_BYTES;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use pointcloud::mcap_bounds::{READ_BLOCK_BYTES, RecordScan};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The ROS 2 type name of a scan message.
pub const VELODYNE_SCAN_SCHEMA: &str = "velodyne_msgs/msg/VelodyneScan";

/// A CDR cursor (XCDR1 alignment).
pub(crate) struct Cdr<'a> {
    b: &'a [u8],
    pos: usize,
    be: bool,
}

impl<'a> Cdr<'a> {
    /// A cursor after the encapsulation header.
    pub(crate) fn new(data: &'a [u8]) -> std::result::Result<Self, String> {
        if data.len() < 4 {
            return Err(format!(
                "a 4-byte CDR encapsulation header, found {} bytes",
                data.len()
            ));
        }
        let be = match (data[0], data[1]) {
            (0, 1) => false,
            (0, 0) => true,
            (a, b) => {
                return Err(format!(
                    "CDR encapsulation 00 01 (LE) or 00 00 (BE), found {a:02x} {b:02x}"
                ));
            }
        };
        Ok(Cdr {
            b: &data[4..],
            pos: 0,
            be,
        })
    }

    fn take(
        &mut self,
        n: usize,
        align: usize,
        what: &str,
    ) -> std::result::Result<&'a [u8], String> {
        let p = self.pos.div_ceil(align) * align;
        if p + n > self.b.len() {
            return Err(format!(
                "{what} at CDR byte {p} ({n} bytes), message has {}",
                self.b.len()
            ));
        }
        self.pos = p + n;
        Ok(&self.b[p..p + n])
    }

    pub(crate) fn u32(&mut self, what: &str) -> std::result::Result<u32, String> {
        let s = self.take(4, 4, what)?;
        let a = [s[0], s[1], s[2], s[3]];
        Ok(if self.be {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        })
    }

    pub(crate) fn i32(&mut self, what: &str) -> std::result::Result<i32, String> {
        self.u32(what).map(|v| v as i32)
    }

    pub(crate) fn string(&mut self, what: &str) -> std::result::Result<String, String> {
        let n = self.u32(what)? as usize;
        let s = self.take(n, 1, what)?;
        let s = s.strip_suffix(&[0]).unwrap_or(s);
        Ok(String::from_utf8_lossy(s).into_owned())
    }

    pub(crate) fn bytes(&mut self, n: usize, what: &str) -> std::result::Result<&'a [u8], String> {
        self.take(n, 1, what)
    }

    pub(crate) fn remaining(&self) -> usize {
        self.b.len().saturating_sub(self.pos)
    }
}

/// A decoded `VelodyneScan` message: header stamp [s], frame id, and packets as
/// `(stamp [s], byte range in the message)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanMessage {
    /// Header stamp [s since the epoch].
    pub stamp_s: f64,
    /// Header frame id.
    pub frame_id: String,
    /// Packet stamps [s] and the byte offsets of their 1206 data bytes in the message.
    pub packets: Vec<(f64, usize)>,
}

/// Decodes a CDR `VelodyneScan` (see the module docs).
pub fn decode_velodyne_scan(data: &[u8]) -> std::result::Result<ScanMessage, String> {
    let mut c = Cdr::new(data)?;
    let sec = c.i32("header.stamp.sec")?;
    let nsec = c.u32("header.stamp.nanosec")?;
    let frame_id = c.string("header.frame_id")?;
    let n = c.u32("packets length")? as usize;
    if n.saturating_mul(8 + DATA_PACKET_BYTES) > c.remaining() + 8 {
        return Err(format!(
            "{n} packets of 1214 bytes, message has {} bytes left",
            c.remaining()
        ));
    }
    let mut packets = Vec::with_capacity(n);
    for i in 0..n {
        let s = c.i32("packet stamp.sec")?;
        let ns = c.u32("packet stamp.nanosec")?;
        let d = c.bytes(DATA_PACKET_BYTES, &format!("packet {i} data"))?;
        let off = d.as_ptr() as usize - data.as_ptr() as usize;
        packets.push((f64::from(s) + f64::from(ns) * 1e-9, off));
    }
    Ok(ScanMessage {
        stamp_s: f64::from(sec) + f64::from(nsec) * 1e-9,
        frame_id,
        packets,
    })
}

struct ChannelInfo {
    topic: String,
    schema_id: u16,
    encoding: String,
}

/// A streaming reader of the packets of one `VelodyneScan` topic.
pub struct McapSource<R> {
    r: R,
    reader: LinearReader,
    path: PathBuf,
    topic: String,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelInfo>,
    fed: u64,
    msg: Vec<u8>,
    packets: Vec<(f64, usize)>,
    next: usize,
    /// Messages on the topic.
    pub messages: u64,
    /// Messages on other topics, by topic.
    pub other_topics: BTreeMap<String, u64>,
    done: bool,
    prefix: Vec<u8>,
    scan: RecordScan,
}

impl<R: Read> McapSource<R> {
    /// Reads `topic` from an MCAP stream: `prefix` (bytes already read from the start of the
    /// file), then `r`.
    pub fn new(r: R, prefix: &[u8], path: &Path, topic: &str) -> Self {
        let file_len = std::fs::metadata(path)
            .ok()
            .filter(|m| m.is_file())
            .map(|m| m.len());
        let scan = RecordScan::new(file_len);
        let limit = usize::try_from(scan.limit()).unwrap_or(usize::MAX);
        McapSource {
            r,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default().with_record_length_limit(limit),
            ),
            path: path.to_path_buf(),
            topic: topic.to_string(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            fed: 0,
            msg: Vec::new(),
            packets: Vec::new(),
            next: 0,
            messages: 0,
            other_topics: BTreeMap::new(),
            done: false,
            prefix: prefix.to_vec(),
            scan,
        }
    }

    /// Bytes of the file consumed so far.
    pub fn offset(&self) -> u64 {
        self.fed
    }

    /// The next packet: `(stamp [s], 1206 bytes)`.
    pub fn next_packet(&mut self) -> Result<Option<(f64, &[u8])>> {
        loop {
            if self.next < self.packets.len() {
                let (t, off) = self.packets[self.next];
                self.next += 1;
                return Ok(Some((t, &self.msg[off..off + DATA_PACKET_BYTES])));
            }
            if self.done {
                return Ok(None);
            }
            self.fill()?;
        }
    }

    /// Reads records until a message of the topic is decoded or the file ends.
    fn fill(&mut self) -> Result<()> {
        while let Some(ev) = self.reader.next_event() {
            let ev = ev.map_err(|e| {
                let found = match e {
                    mcap::McapError::RecordTooLarge { opcode, len } => format!(
                        "a record (opcode 0x{opcode:02x}) of {len} bytes, over the limit of {} bytes for {}",
                        self.scan.limit(),
                        match self.scan.file_len() {
                            Some(n) => format!("this file of {n} bytes"),
                            None => "a stream of unknown length (open the file by path for more)"
                                .to_string(),
                        }
                    ),
                    e => e.to_string(),
                };
                Error::format(&self.path, self.fed, "a valid MCAP record", found)
            })?;
            match ev {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.reader.insert(need.min(READ_BLOCK_BYTES));
                    let n = if !self.prefix.is_empty() {
                        let k = self.prefix.len().min(buf.len());
                        buf[..k].copy_from_slice(&self.prefix[..k]);
                        self.prefix.drain(..k);
                        k
                    } else {
                        loop {
                            match self.r.read(buf) {
                                Ok(n) => break n,
                                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                                Err(e) => return Err(Error::io(&self.path, e)),
                            }
                        }
                    };
                    if let Err((off, expected, found)) = self.scan.feed(self.fed, &buf[..n]) {
                        return Err(Error::format(&self.path, off, expected, found));
                    }
                    self.reader.notify_read(n);
                    self.fed += n as u64;
                }
                // Only Schema, Channel and Message records are parsed: `mcap` 0.26's
                // `parse_record` panics on some others (an Attachment shorter than its header
                // and CRC; fuzz gnss_navsatfix/crash-f0da…, the same reader).
                LinearReadEvent::Record { opcode, .. } if !matches!(opcode, 0x03..=0x05) => {}
                LinearReadEvent::Record { opcode, data } => {
                    let rec = mcap::parse_record(opcode, data).map_err(|e| {
                        Error::format(&self.path, self.fed, "a valid MCAP record", e.to_string())
                    })?;
                    match rec {
                        mcap::records::Record::Schema { header, .. } => {
                            self.schemas
                                .insert(header.id, (header.name, header.encoding));
                        }
                        mcap::records::Record::Channel(ch) => {
                            self.channels.insert(
                                ch.id,
                                ChannelInfo {
                                    topic: ch.topic,
                                    schema_id: ch.schema_id,
                                    encoding: ch.message_encoding,
                                },
                            );
                        }
                        mcap::records::Record::Message { header, data } => {
                            let Some(ch) = self.channels.get(&header.channel_id) else {
                                return Err(Error::format(
                                    &self.path,
                                    self.fed,
                                    "a Channel record before its messages",
                                    format!("a message on unknown channel {}", header.channel_id),
                                ));
                            };
                            if ch.topic != self.topic {
                                *self.other_topics.entry(ch.topic.clone()).or_default() += 1;
                                continue;
                            }
                            let schema = self
                                .schemas
                                .get(&ch.schema_id)
                                .map(|s| s.0.as_str())
                                .unwrap_or("");
                            if schema != VELODYNE_SCAN_SCHEMA
                                && schema != "velodyne_msgs/VelodyneScan"
                            {
                                return Err(Error::Unsupported {
                                    path: self.path.clone(),
                                    what: format!(
                                        "topic {} has type {schema:?}; expected {VELODYNE_SCAN_SCHEMA}",
                                        self.topic
                                    ),
                                });
                            }
                            if ch.encoding != "cdr" {
                                return Err(Error::Unsupported {
                                    path: self.path.clone(),
                                    what: format!(
                                        "topic {} message encoding {:?}; expected cdr",
                                        self.topic, ch.encoding
                                    ),
                                });
                            }
                            let seq = header.sequence;
                            let m = decode_velodyne_scan(&data).map_err(|e| Error::format(&self.path, self.fed, format!("a CDR VelodyneScan (message sequence {seq}, log time {} ns)", header.log_time), e))?;
                            self.messages += 1;
                            self.msg.clear();
                            self.msg.extend_from_slice(&data);
                            self.packets = m.packets;
                            self.next = 0;
                            return Ok(());
                        }
                        _ => {}
                    }
                }
            }
        }
        self.done = true;
        if self.messages == 0 {
            let mut topics: Vec<String> = self
                .channels
                .values()
                .map(|c| {
                    let ty = self
                        .schemas
                        .get(&c.schema_id)
                        .map(|s| s.0.as_str())
                        .unwrap_or("?");
                    format!("{} ({ty})", c.topic)
                })
                .collect();
            topics.sort();
            topics.dedup();
            return Err(Error::NoData {
                path: self.path.clone(),
                what: format!(
                    "no message on topic {:?}; topics: {}",
                    self.topic,
                    if topics.is_empty() {
                        "none".into()
                    } else {
                        topics.join(", ")
                    }
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(name: &str, bytes: &[u8]) -> Result<u64> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let mut src = McapSource::new(
            std::fs::File::open(&p).unwrap(),
            &[],
            &p,
            "/velodyne_packets",
        );
        let mut n = 0;
        while src.next_packet()?.is_some() {
            n += 1;
        }
        Ok(n)
    }

    /// fuzz/regressions/capture_mcap/crash-5408f30a…: a record inside a zstd chunk declaring
    /// 8.8e18 bytes made the reader abort on the allocation; now a format error.
    #[test]
    fn crash_5408f30a618501d7e8b7a06f192d5728fe8eef90() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/capture_mcap/crash-5408f30a618501d7e8b7a06f192d5728fe8eef90"
        );
        let e = read_all("bag.mcap", bytes).unwrap_err().to_string();
        assert!(e.contains("bag.mcap"), "{e}");
        assert!(e.contains("over the limit of 16777216 bytes"), "{e}");
    }

    /// fuzz/regressions/capture_mcap/oom-e4d03a11…: a 14 kB capture read as a stream (the
    /// harness's `decode_reader(Cursor)`, no file length) whose zstd chunk declares a record of
    /// 754,974,720 bytes, which `mcap` reserved before decompressing it (766 MB peak) under the
    /// old 1 GiB limit for streams; now the stream limit (16 MiB) refuses it. By path the file's
    /// own limit refuses it the same way.
    #[test]
    fn capture_mcap_oom_e4d03a117c1b09ca71786e829a460179ecf6d5be() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/capture_mcap/oom-e4d03a117c1b09ca71786e829a460179ecf6d5be"
        );
        let mut src = McapSource::new(
            &bytes[..],
            &[],
            Path::new("stream.mcap"),
            "/velodyne_packets",
        );
        let e = loop {
            match src.next_packet() {
                Ok(Some(_)) => {}
                Ok(None) => panic!("the oversized record must be refused"),
                Err(e) => break e.to_string(),
            }
        };
        assert!(e.contains("stream.mcap"), "{e}");
        assert!(
            e.contains("of 754974720 bytes, over the limit of 16777216 bytes"),
            "{e}"
        );
        assert!(e.contains("a stream of unknown length"), "{e}");
        let e = read_all("oom.mcap", bytes).unwrap_err().to_string();
        assert!(
            e.contains("over the limit of 16777216 bytes for this file of 14181 bytes"),
            "{e}"
        );
    }

    fn record(op: u8, body: &[u8]) -> Vec<u8> {
        let mut v = vec![op];
        v.extend((body.len() as u64).to_le_bytes());
        v.extend(body);
        v
    }

    fn chunk(uncompressed: u64, compression: &str, compressed: &[u8]) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend(0u64.to_le_bytes());
        b.extend(0u64.to_le_bytes());
        b.extend(uncompressed.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend((compression.len() as u32).to_le_bytes());
        b.extend(compression.as_bytes());
        b.extend((compressed.len() as u64).to_le_bytes());
        b.extend(compressed);
        record(0x06, &b)
    }

    fn file(records: &[Vec<u8>]) -> Vec<u8> {
        let mut f = mcap::MAGIC.to_vec();
        f.extend(record(0x01, &[0, 0, 0, 0, 0, 0, 0, 0]));
        for r in records {
            f.extend(r);
        }
        f
    }

    #[test]
    fn a_record_longer_than_the_file_is_refused_at_its_offset() {
        let mut r = record(0x07, &[0; 16]);
        r[1..9].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let e = read_all("long.mcap", &file(&[r])).unwrap_err().to_string();
        assert!(e.contains("long.mcap, byte offset 25"), "{e}");
        assert!(
            e.contains("expected a record (opcode 0x07) ending within the file of 50 bytes"),
            "{e}"
        );
        assert!(e.contains("1099511627776"), "{e}");
    }

    #[test]
    fn a_chunk_claiming_an_impossible_compression_ratio_is_refused() {
        let e = read_all("ratio.mcap", &file(&[chunk(1 << 30, "zstd", &[0; 100])]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("ratio.mcap, byte offset 50"), "{e}");
        assert!(
            e.contains("uncompressed_size of at most 10496 bytes (100 zstd bytes × 64)"),
            "{e}"
        );
        let e = read_all("plain.mcap", &file(&[chunk(101, "", &[0; 100])]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("at most 100 bytes (100 uncompressed bytes)"),
            "{e}"
        );
        let e = read_all("name.mcap", &file(&[chunk(10, &"x".repeat(100), &[0; 10])]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("compression name of at most 64 bytes"), "{e}");
    }

    /// A record inside an uncompressed chunk longer than the chunk's bytes left: `mcap` 0.26
    /// panicked (`attempt to subtract with overflow`, `linear_reader.rs:745`; found by the
    /// gnss_navsatfix fuzzer through the same reader, crash-a4e2a0c3…). Refused at its offset.
    #[test]
    fn a_record_overrunning_its_uncompressed_chunk_is_refused_at_its_offset() {
        let mut inner = record(0x04, &[0; 20]);
        inner[1..9].copy_from_slice(&30u64.to_le_bytes());
        let footer = record(0x02, &[0; 20]);
        let mut f = file(&[chunk(29, "", &inner), footer.clone()]);
        f.extend(mcap::MAGIC);
        let e = read_all("inner.mcap", &f).unwrap_err().to_string();
        // magic 8 + header 17 + chunk head 9 + 40.
        assert!(e.contains("inner.mcap, byte offset 74"), "{e}");
        assert!(
            e.contains(
                "a record ending within its uncompressed chunk (20 bytes left after its header)"
            ) && e.contains("a record (opcode 0x04) of 30 bytes"),
            "{e}"
        );
        let mut f = file(&[chunk(3, "", &[0x04, 1, 2]), footer]);
        f.extend(mcap::MAGIC);
        let e = read_all("short.mcap", &f).unwrap_err().to_string();
        assert!(e.contains("short.mcap, byte offset 74"), "{e}");
        assert!(e.contains("3 bytes left in the chunk"), "{e}");
    }

    /// An Attachment record shorter than its header and CRC: `mcap` 0.26's `parse_record`
    /// panicked (`slice index starts at 32 but ends at 28`; found by the gnss_navsatfix fuzzer,
    /// crash-f0da…). Records other than Schema, Channel and Message are now skipped unparsed.
    #[test]
    fn a_short_attachment_is_skipped_not_parsed() {
        let mut body = Vec::new();
        body.extend(0u64.to_le_bytes()); // log time
        body.extend(0u64.to_le_bytes()); // create time
        body.extend(0u32.to_le_bytes()); // name ""
        body.extend(0u32.to_le_bytes()); // media type ""
        body.extend(0u64.to_le_bytes()); // data length; no data, no CRC
        let mut f = file(&[record(0x09, &body), record(0x02, &[0; 20])]);
        f.extend(mcap::MAGIC);
        if let Err(e) = read_all("attach.mcap", &f) {
            assert!(e.to_string().contains("attach.mcap"), "{e}");
        }
    }
}
