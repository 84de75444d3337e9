//! `sensor_msgs/msg/NavSatFix` messages (ROS 2, CDR) on one topic of an MCAP file.
//!
//! CDR layout after the 4-byte encapsulation header (`00 01` little-endian, `00 00` big-endian),
//! every primitive aligned to its size relative to the end of that header:
//! `std_msgs/Header { builtin_interfaces/Time stamp { int32 sec; uint32 nanosec } string frame_id }`
//! (string = uint32 length including the NUL, then the bytes),
//! `NavSatStatus status { int8 status; uint16 service }`, `float64 latitude, longitude, altitude`,
//! `float64[9] position_covariance`, `uint8 position_covariance_type`.
//! `status.status` = −1 (NO_FIX) marks an invalid fix: skipped and counted. Time: `header.stamp`
//! (Unix UTC), or the record's log time ([`StampSource`]).

use super::{Coords, RawFixes, StampSource, TimeKind};
use crate::error::{Error, Result};
use pointcloud::mcap_bounds::{READ_BLOCK_BYTES, RecordScan, mcap_record_limit};
use std::path::Path;

/// The decoded fields of one NavSatFix message that the track needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSatFix {
    /// `header.stamp` [s, Unix].
    pub stamp_s: f64,
    /// `status.status` (−1 no fix, 0 fix, 1 SBAS, 2 GBAS/RTK).
    pub status: i8,
    /// Latitude [deg].
    pub latitude: f64,
    /// Longitude [deg].
    pub longitude: f64,
    /// Altitude above the WGS84 ellipsoid [m].
    pub altitude: f64,
}

struct Cdr<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
}

impl Cdr<'_> {
    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }
    fn take<const N: usize>(&mut self) -> std::result::Result<[u8; N], usize> {
        self.align(N);
        let s = self.b.get(self.pos..self.pos + N).ok_or(self.pos)?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if !self.le {
            a.reverse();
        }
        Ok(a)
    }
}

/// Decodes one CDR-encoded NavSatFix; `Err(offset)` names the byte where it ran out or went wrong.
pub fn decode(data: &[u8]) -> std::result::Result<NavSatFix, (usize, String)> {
    if data.len() < 4 {
        return Err((0, format!("{} bytes", data.len())));
    }
    let le = match data[1] {
        0x01 | 0x03 => true,
        0x00 | 0x02 => false,
        k => return Err((1, format!("encapsulation kind 0x{k:02x}"))),
    };
    let mut c = Cdr {
        b: data,
        pos: 4,
        le,
    };
    let short = |o: usize| (o, "end of message".to_string());
    let sec = i32::from_le_bytes(c.take::<4>().map_err(short)?);
    let nsec = u32::from_le_bytes(c.take::<4>().map_err(short)?);
    let len = u32::from_le_bytes(c.take::<4>().map_err(short)?) as usize;
    if c.pos + len > data.len() {
        return Err((c.pos, format!("frame_id of {len} bytes past the end")));
    }
    c.pos += len;
    let status = c.take::<1>().map_err(short)?[0] as i8;
    let _service = c.take::<2>().map_err(short)?;
    let lat = f64::from_le_bytes(c.take::<8>().map_err(short)?);
    let lon = f64::from_le_bytes(c.take::<8>().map_err(short)?);
    let alt = f64::from_le_bytes(c.take::<8>().map_err(short)?);
    for _ in 0..9 {
        c.take::<8>().map_err(short)?;
    }
    c.take::<1>().map_err(short)?;
    Ok(NavSatFix {
        stamp_s: f64::from(sec) + f64::from(nsec) * 1e-9,
        status,
        latitude: lat,
        longitude: lon,
        altitude: alt,
    })
}

/// One message of the file: channel id, log time [ns], CDR bytes.
struct RawMessage {
    channel_id: u16,
    log_time: u64,
    data: Vec<u8>,
}

/// Channels (topic, schema id, encoding), schemas (id → name) and messages of an MCAP file, read
/// linearly with bounded allocations: the `mcap` sans-io reader gets a record length limit of
/// `len × 64` clamped to [16 MiB, 1 GiB] (`mcap_record_limit`), and bytes in blocks of at most
/// 1 MiB, so a record or chunk declaring more than the file can hold fails with an error instead
/// of an allocation.
type Channels = std::collections::HashMap<u16, (String, u16, String)>;
type Schemas = std::collections::HashMap<u16, String>;

/// Checks what the `mcap` reader trusts without checking (see [`pointcloud::mcap_bounds`]): every
/// top-level record must end within the file, every record of an uncompressed chunk within the
/// chunk, and a chunk's `uncompressed_size` must be one its `compressed_size` can give. Stops at
/// the footer or at a record the file cuts short (the reader reports those); bytes that are no
/// MCAP file are left to the reader.
fn check_mcap_records(path: &Path, bytes: &[u8]) -> Result<()> {
    if !bytes.starts_with(b"\x89MCAP0\r\n") {
        return Ok(());
    }
    RecordScan::new(Some(bytes.len() as u64))
        .feed(0, bytes)
        .map_err(|(offset, expected, found)| Error::binary(path, offset, expected, found))
}

fn read_mcap(path: &Path, bytes: &[u8]) -> Result<(Channels, Schemas, Vec<RawMessage>)> {
    check_mcap_records(path, bytes)?;
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let limit = mcap_record_limit(Some(bytes.len() as u64));
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(usize::try_from(limit).unwrap_or(usize::MAX)),
    );
    let (mut channels, mut schemas, mut messages) = (Channels::new(), Schemas::new(), Vec::new());
    let mut fed = 0usize;
    while let Some(ev) = reader.next_event() {
        let ev = ev.map_err(|e| {
            let found = match e {
                mcap::McapError::RecordTooLarge { opcode, len } => format!(
                    "a record (opcode 0x{opcode:02x}) of {len} bytes, over the limit of {limit} bytes for a file of {} bytes",
                    bytes.len()
                ),
                e => e.to_string(),
            };
            Error::binary(path, fed as u64, "a readable MCAP record", found)
        })?;
        match ev {
            LinearReadEvent::ReadRequest(need) => {
                let k = need.min(READ_BLOCK_BYTES).min(bytes.len() - fed);
                reader.insert(k).copy_from_slice(&bytes[fed..fed + k]);
                reader.notify_read(k);
                fed += k;
            }
            // Only the records read here are parsed: `mcap` 0.26's `parse_record` panics on some
            // others (an Attachment shorter than its header and CRC: `slice index starts at 34
            // but ends at 32`, fuzz gnss_navsatfix/crash-f0da…).
            LinearReadEvent::Record { opcode, .. } if !matches!(opcode, 0x03..=0x05) => {}
            LinearReadEvent::Record { opcode, data } => {
                let rec = mcap::parse_record(opcode, data).map_err(|e| {
                    Error::binary(path, fed as u64, "a readable MCAP record", e.to_string())
                })?;
                match rec {
                    mcap::records::Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    mcap::records::Record::Channel(ch) => {
                        channels.insert(ch.id, (ch.topic, ch.schema_id, ch.message_encoding));
                    }
                    mcap::records::Record::Message { header, data } => {
                        if !channels.contains_key(&header.channel_id) {
                            return Err(Error::binary(
                                path,
                                fed as u64,
                                "a Channel record before its messages",
                                format!("a message on unknown channel {}", header.channel_id),
                            ));
                        }
                        messages.push(RawMessage {
                            channel_id: header.channel_id,
                            log_time: header.log_time,
                            data: data.into_owned(),
                        });
                    }
                    _ => {}
                }
            }
        }
    }
    Ok((channels, schemas, messages))
}

/// Reads the NavSatFix messages of `topic` from the MCAP bytes of `path`.
pub fn parse(path: &Path, bytes: &[u8], topic: &str, time: StampSource) -> Result<RawFixes> {
    let (channels, schemas, stream) = read_mcap(path, bytes)?;
    let mut times = Vec::new();
    let mut pos = Vec::new();
    let mut lines = Vec::new();
    let (mut invalid, mut ignored) = (0usize, 0usize);
    let mut topics = std::collections::BTreeSet::new();
    for (i, m) in stream.iter().enumerate() {
        let (ch_topic, schema_id, encoding) = &channels[&m.channel_id];
        if ch_topic != topic {
            topics.insert(ch_topic.clone());
            ignored += 1;
            continue;
        }
        if let Some(name) = schemas.get(schema_id)
            && name != "sensor_msgs/msg/NavSatFix"
            && name != "sensor_msgs/NavSatFix"
        {
            return Err(Error::binary(
                path,
                0,
                format!("topic {topic} of schema sensor_msgs/msg/NavSatFix"),
                format!("schema {name}"),
            ));
        }
        if encoding != "cdr" {
            return Err(Error::binary(
                path,
                0,
                format!("topic {topic} in CDR encoding"),
                format!("encoding {encoding:?}"),
            ));
        }
        let fix = decode(&m.data).map_err(|(off, what)| {
            Error::binary(
                path,
                0,
                "a CDR sensor_msgs/msg/NavSatFix",
                format!(
                    "message {} (log time {} ns), byte {off} of {}: {what}",
                    i + 1,
                    m.log_time,
                    m.data.len()
                ),
            )
        })?;
        if fix.status < 0
            || !(fix.latitude.is_finite() && fix.longitude.is_finite() && fix.altitude.is_finite())
        {
            invalid += 1;
            continue;
        }
        let t = match time {
            StampSource::Header if fix.stamp_s != 0.0 => fix.stamp_s,
            _ => m.log_time as f64 * 1e-9,
        };
        times.push(t);
        pos.push([fix.latitude, fix.longitude, fix.altitude]);
        lines.push(i as u64 + 1);
    }
    if times.is_empty() && invalid == 0 {
        return Err(Error::binary(
            path,
            0,
            format!("NavSatFix messages on topic {topic}"),
            format!("topics {topics:?}"),
        ));
    }
    Ok(RawFixes {
        times,
        kind: TimeKind::Unix,
        coords: Coords::Geographic(pos),
        lines,
        invalid,
        ignored,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode(
        sec: i32,
        nsec: u32,
        frame: &str,
        status: i8,
        lat: f64,
        lon: f64,
        alt: f64,
    ) -> Vec<u8> {
        let mut b = vec![0u8, 1, 0, 0];
        let pad = |b: &mut Vec<u8>, n: usize| {
            while !(b.len() - 4).is_multiple_of(n) {
                b.push(0);
            }
        };
        b.extend(sec.to_le_bytes());
        b.extend(nsec.to_le_bytes());
        b.extend((frame.len() as u32 + 1).to_le_bytes());
        b.extend(frame.as_bytes());
        b.push(0);
        b.push(status as u8);
        pad(&mut b, 2);
        b.extend(2u16.to_le_bytes());
        for v in [lat, lon, alt].into_iter().chain([0.0; 9]) {
            pad(&mut b, 8);
            b.extend(v.to_le_bytes());
        }
        b.push(0);
        b
    }

    #[test]
    fn decodes_cdr_and_reports_truncation() {
        for frame in ["", "gnss", "gnss_link"] {
            let m = encode(1_533_110_590, 500_000_000, frame, 2, 41.66, 0.45, 283.9);
            let f = decode(&m).unwrap();
            assert_eq!(f.status, 2);
            assert!((f.stamp_s - 1_533_110_590.5).abs() < 1e-9);
            assert_eq!((f.latitude, f.longitude, f.altitude), (41.66, 0.45, 283.9));
            let (off, _) = decode(&m[..m.len() - 20]).unwrap_err();
            assert!(off > 20);
        }
    }

    /// fuzz/regressions/gnss_navsatfix/crash-52dda782…: a record declaring 1.4e19 bytes made
    /// `mcap::MessageStream` abort on the allocation; now a format error at the record (it
    /// cannot end within the file).
    #[test]
    fn crash_52dda78270603acb65d2dc4109ec70bbcd631a0f() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/gnss_navsatfix/crash-52dda78270603acb65d2dc4109ec70bbcd631a0f"
        );
        let e = parse(Path::new("fix.mcap"), bytes, "/fix", StampSource::Header)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fix.mcap"), "{e}");
        assert!(
            e.contains("byte offset 1464")
                && e.contains("a record (opcode 0x74) ending within the file of 1502 bytes")
                && e.contains("declared length of 14417283096651785333 bytes"),
            "{e}"
        );
    }

    /// An MCAP file: magic, an empty Header record, `records`, a Footer, magic.
    fn mcap_file(records: &[Vec<u8>]) -> Vec<u8> {
        let rec = |op: u8, body: &[u8]| {
            let mut r = vec![op];
            r.extend((body.len() as u64).to_le_bytes());
            r.extend(body);
            r
        };
        let mut f = b"\x89MCAP0\r\n".to_vec();
        f.extend(rec(0x01, &[0; 8]));
        for r in records {
            f.extend(r);
        }
        f.extend(rec(0x02, &[0; 20]));
        f.extend(b"\x89MCAP0\r\n");
        f
    }

    /// An uncompressed chunk holding `inner` (record bytes) as its records.
    fn plain_chunk(inner: &[u8]) -> Vec<u8> {
        let mut body = Vec::new();
        body.extend(0u64.to_le_bytes()); // start time
        body.extend(0u64.to_le_bytes()); // end time
        body.extend((inner.len() as u64).to_le_bytes()); // uncompressed size
        body.extend(0u32.to_le_bytes()); // crc (0: unchecked)
        body.extend(0u32.to_le_bytes()); // compression "" (uncompressed)
        body.extend((inner.len() as u64).to_le_bytes()); // compressed size
        body.extend(inner);
        let mut r = vec![0x06];
        r.extend((body.len() as u64).to_le_bytes());
        r.extend(body);
        r
    }

    /// fuzz/regressions/gnss_navsatfix/crash-a4e2a0c3…: a chunk declaring 394758 bytes in a file
    /// of 232, whose uncompressed records overran it (`mcap` 0.26 panicked: `attempt to subtract
    /// with overflow` at `linear_reader.rs:745`). Now refused at the chunk's offset.
    #[test]
    fn crash_a4e2a0c32f4ef3697fb759cd10419a41953e9a86() {
        let bytes = include_bytes!(
            "../../../../fuzz/regressions/gnss_navsatfix/crash-a4e2a0c32f4ef3697fb759cd10419a41953e9a86"
        );
        let e = parse(Path::new("fix.mcap"), bytes, "/fix", StampSource::Header)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fix.mcap") && e.contains("offset 80"), "{e}");
        assert!(
            e.contains("opcode 0x06) ending within the file of 232 bytes") && e.contains("394758"),
            "{e}"
        );
    }

    /// The same overrun with a chunk that ends within the file: a record inside the uncompressed
    /// chunk declares more bytes than the chunk has left.
    #[test]
    fn a_record_overrunning_its_uncompressed_chunk_is_refused_at_its_offset() {
        let mut inner = vec![0x04];
        inner.extend(30u64.to_le_bytes());
        inner.extend([0; 20]);
        let bytes = mcap_file(&[plain_chunk(&inner)]);
        let e = parse(Path::new("fix.mcap"), &bytes, "/fix", StampSource::Header)
            .unwrap_err()
            .to_string();
        // magic 8 + header 17 + chunk head 9 + 40.
        assert!(e.contains("fix.mcap") && e.contains("offset 74"), "{e}");
        assert!(
            e.contains(
                "a record ending within its uncompressed chunk (20 bytes left after its header)"
            ) && e.contains("opcode 0x04) of 30 bytes"),
            "{e}"
        );
        let e = parse(
            Path::new("fix.mcap"),
            &mcap_file(&[plain_chunk(&[0x04, 1, 2])]),
            "/fix",
            StampSource::Header,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("a record header within its uncompressed chunk")
                && e.contains("3 bytes left in the chunk"),
            "{e}"
        );
        // A well-formed uncompressed chunk still reads (no messages on the topic).
        let mut ok = vec![0x04];
        ok.extend(3u64.to_le_bytes());
        ok.extend([0; 3]);
        let r = parse(
            Path::new("fix.mcap"),
            &mcap_file(&[plain_chunk(&ok)]),
            "/fix",
            StampSource::Header,
        );
        assert!(
            r.as_ref()
                .err()
                .is_none_or(|e| !e.to_string().contains("ending within")),
            "{:?}",
            r.err()
        );
    }
}
