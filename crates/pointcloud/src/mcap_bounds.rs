//! Bounds of MCAP records, checked before a reader acts on them (shared by the two MCAP readers:
//! `pcap_velodyne::container::mcap` for Velodyne scans and `georef`'s NavSatFix reader).
//!
//! The `mcap` crate's sans-io reader allocates what record and chunk headers declare, and 0.26
//! subtracts the length of a record inside an uncompressed chunk from the chunk's bytes left
//! without checking it (an overflow panic with overflow checks, a runaway read without; fuzz
//! gnss_navsatfix/crash-a4e2…). [`RecordScan`] follows the top-level records as the file's bytes
//! stream past and refuses, at the offending field's offset:
//! - a record that does not end within the file (when the file's length is known);
//! - a chunk whose compression name is over 64 bytes or whose `compressed_size` overruns it;
//! - a chunk whose `uncompressed_size` exceeds its `compressed_size` (uncompressed chunks) or
//!   [`MAX_MCAP_COMPRESSION_RATIO`] × it (compressed chunks, capped by the record limit);
//! - a record inside an uncompressed chunk that overruns the chunk.
//!
//! [`mcap_record_limit`] is the record length limit a reader gives `mcap` (it also bounds the
//! records inside compressed chunks), and readers hand `mcap` at most [`READ_BLOCK_BYTES`] at a
//! time, so its buffer only grows with bytes that exist. The scan knows nothing of `mcap`'s types:
//! it works on bytes, so this crate needs no MCAP dependency.

/// Largest ratio of a chunk's `uncompressed_size` to its `compressed_size` accepted (zstd and
/// lz4 reach about 3× on Velodyne packets; 64× leaves room for sparse data).
pub const MAX_MCAP_COMPRESSION_RATIO: u64 = 64;
/// The record length limit for small files and for streams of unknown length [bytes].
pub const MIN_MCAP_RECORD_LIMIT_BYTES: u64 = 16 << 20;
/// The record length limit never exceeds this [bytes].
pub const MAX_MCAP_RECORD_LIMIT_BYTES: u64 = 1 << 30;
/// Most bytes asked from the source in one read [bytes].
pub const READ_BLOCK_BYTES: usize = 1 << 20;

/// The largest record (top-level, or inside a decompressed chunk) accepted in an MCAP file of
/// `file_len` bytes: `file_len × MAX_MCAP_COMPRESSION_RATIO`, clamped to
/// [`MIN_MCAP_RECORD_LIMIT_BYTES`, `MAX_MCAP_RECORD_LIMIT_BYTES`]. A stream of unknown length
/// (`None`: a pipe, an in-memory reader) gets the small-file limit, 16 MiB: `mcap` reserves a
/// record inside a compressed chunk before decompressing it, and nothing bounds that record but
/// this limit when the chunk's compressed size cannot be checked against the file (fuzz
/// capture_mcap/oom-e4d0…: a 14 kB stream declared a 755 MB record inside a zstd chunk and got
/// it reserved under the old 1 GiB limit for streams). Chunks and records of real Velodyne
/// recordings are far smaller; open a larger one by path.
pub fn mcap_record_limit(file_len: Option<u64>) -> u64 {
    file_len.map_or(MIN_MCAP_RECORD_LIMIT_BYTES, |n| {
        n.saturating_mul(MAX_MCAP_COMPRESSION_RATIO)
            .clamp(MIN_MCAP_RECORD_LIMIT_BYTES, MAX_MCAP_RECORD_LIMIT_BYTES)
    })
}

/// Follows the top-level records of an MCAP file through the bytes fed to the reader and checks
/// each header before the reader acts on it (see the module docs); create it with the file's
/// length when known.
#[derive(Debug)]
pub struct RecordScan {
    file_len: Option<u64>,
    /// File offset of the next top-level record's opcode.
    next: u64,
    /// The head of that record collected so far (opcode, length, chunk header).
    head: Vec<u8>,
    /// The footer was seen: only the closing magic follows.
    done: bool,
    /// Inside an uncompressed chunk: file offsets of its next record and of the end of its
    /// records (`mcap` 0.26 subtracts each such record's length from the chunk's bytes left
    /// without checking it: an overflow panic, or a runaway read without overflow checks).
    inner: Option<(u64, u64)>,
}

/// A hostile or damaged record header: `(file offset, what was expected, what was found)`.
pub type ScanError = (u64, String, String);

impl RecordScan {
    /// A scan of a file of `file_len` bytes (`None`: unknown, e.g. a pipe), from its first record.
    pub fn new(file_len: Option<u64>) -> Self {
        RecordScan {
            file_len,
            next: 8,
            head: Vec::new(),
            done: false,
            inner: None,
        }
    }

    /// The record length limit for this file ([`mcap_record_limit`] of its length).
    pub fn limit(&self) -> u64 {
        mcap_record_limit(self.file_len)
    }

    /// The file's length, when known.
    pub fn file_len(&self) -> Option<u64> {
        self.file_len
    }

    /// Checks the record headers among `bytes`, which start at file offset `start` (bytes are
    /// fed in file order).
    pub fn feed(&mut self, start: u64, bytes: &[u8]) -> std::result::Result<(), ScanError> {
        let end = start + bytes.len() as u64;
        while !self.done {
            let base = match self.inner {
                Some((n, e)) if n == e => {
                    self.inner = None;
                    continue;
                }
                Some((n, e)) if e - n < 9 => {
                    return Err((
                        n,
                        "a record header within its uncompressed chunk".into(),
                        format!("{} bytes left in the chunk", e - n),
                    ));
                }
                Some((n, _)) => n,
                None => self.next,
            };
            let at = base + self.head.len() as u64;
            if at < start || at >= end {
                return Ok(());
            }
            let want = if self.inner.is_some() {
                9
            } else {
                self.head_len()
            };
            let from = (at - start) as usize;
            let k = (want - self.head.len()).min(bytes.len() - from);
            self.head.extend_from_slice(&bytes[from..from + k]);
            if self.head.len() == want {
                if self.inner.is_some() {
                    self.check_inner()?;
                } else if self.head_len() == want {
                    self.check()?;
                }
            }
        }
        Ok(())
    }

    /// Bytes of the head needed: 9 (opcode + length), for a chunk its header up to
    /// `compressed_size` (9 + 32, then 9 + 40 + the compression name).
    fn head_len(&self) -> usize {
        if self.head.len() < 9 || self.head[0] != 0x06 {
            return 9;
        }
        if self.head.len() < 9 + 32 {
            return 9 + 32;
        }
        let cl = u32::from_le_bytes(self.head[37..41].try_into().expect("4 bytes")) as usize;
        9 + 40 + cl.min(64)
    }

    fn check(&mut self) -> std::result::Result<(), ScanError> {
        let (op, len) = (
            self.head[0],
            u64::from_le_bytes(self.head[1..9].try_into().expect("8 bytes")),
        );
        let at = self.next;
        let body = at + 9;
        if let Some(fl) = self.file_len
            && len > fl.saturating_sub(body)
        {
            return Err((
                at,
                format!("a record (opcode 0x{op:02x}) ending within the file of {fl} bytes"),
                format!(
                    "a declared length of {len} bytes ({} bytes are left after its header)",
                    fl.saturating_sub(body)
                ),
            ));
        }
        if op == 0x06 {
            let h = &self.head[9..];
            let u64_at = |o: usize| u64::from_le_bytes(h[o..o + 8].try_into().expect("8 bytes"));
            let uncompressed = u64_at(16);
            let cl = u32::from_le_bytes(h[28..32].try_into().expect("4 bytes")) as usize;
            if cl > 64 || (40 + cl) as u64 > len {
                return Err((
                    body + 28,
                    format!(
                        "a chunk compression name of at most 64 bytes within the chunk of {len} bytes"
                    ),
                    format!("a name of {cl} bytes"),
                ));
            }
            let compressed = u64_at(32 + cl);
            let name = String::from_utf8_lossy(&h[32..32 + cl]).into_owned();
            if compressed > len - 40 - cl as u64 {
                return Err((
                    body + 32 + cl as u64,
                    format!(
                        "a chunk compressed_size within the chunk's {} bytes of records",
                        len - 40 - cl as u64
                    ),
                    format!("{compressed}"),
                ));
            }
            let bound = if name.is_empty() {
                compressed
            } else {
                compressed
                    .saturating_mul(MAX_MCAP_COMPRESSION_RATIO)
                    .saturating_add(4096)
                    .min(self.limit())
            };
            if uncompressed > bound {
                return Err((
                    body + 16,
                    format!(
                        "a chunk uncompressed_size of at most {bound} bytes ({compressed} {} bytes{})",
                        if name.is_empty() {
                            "uncompressed"
                        } else {
                            name.as_str()
                        },
                        if name.is_empty() {
                            String::new()
                        } else {
                            format!(" × {MAX_MCAP_COMPRESSION_RATIO}")
                        }
                    ),
                    format!("{uncompressed}"),
                ));
            }
            if name.is_empty() {
                let records = body + 40 + cl as u64;
                self.inner = Some((records, records.saturating_add(compressed)));
            }
        }
        if op == 0x02 {
            self.done = true;
        }
        self.next = body.saturating_add(len);
        self.head.clear();
        Ok(())
    }

    /// Checks the head of the next record inside an uncompressed chunk (see [`Self::inner`]).
    fn check_inner(&mut self) -> std::result::Result<(), ScanError> {
        let (n, e) = self.inner.expect("inside a chunk");
        let (op, len) = (
            self.head[0],
            u64::from_le_bytes(self.head[1..9].try_into().expect("8 bytes")),
        );
        let left = e - n - 9;
        if len > left {
            return Err((
                n,
                format!(
                    "a record ending within its uncompressed chunk ({left} bytes left after its header)"
                ),
                format!("a record (opcode 0x{op:02x}) of {len} bytes"),
            ));
        }
        self.inner = Some((n + 9 + len, e));
        self.head.clear();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(op: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![op];
        r.extend((body.len() as u64).to_le_bytes());
        r.extend(body);
        r
    }

    /// An uncompressed chunk holding `records`.
    fn chunk(records: &[u8], uncompressed_size: u64) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend(0u64.to_le_bytes()); // start time
        b.extend(0u64.to_le_bytes()); // end time
        b.extend(uncompressed_size.to_le_bytes());
        b.extend(0u32.to_le_bytes()); // crc
        b.extend(0u32.to_le_bytes()); // compression ""
        b.extend((records.len() as u64).to_le_bytes());
        b.extend(records);
        record(0x06, &b)
    }

    fn file(records: &[Vec<u8>]) -> Vec<u8> {
        let mut f = b"\x89MCAP0\r\n".to_vec();
        for r in records {
            f.extend(r);
        }
        f
    }

    /// Feeds `f` to a scan in blocks of `block` bytes.
    fn scan(f: &[u8], block: usize) -> Result<(), ScanError> {
        let mut s = RecordScan::new(Some(f.len() as u64));
        let mut at = 8;
        while at < f.len() {
            let end = (at + block).min(f.len());
            s.feed(at as u64, &f[at..end])?;
            at = end;
        }
        Ok(())
    }

    #[test]
    fn the_record_limit_follows_the_file_length() {
        assert_eq!(mcap_record_limit(Some(100)), MIN_MCAP_RECORD_LIMIT_BYTES);
        assert_eq!(mcap_record_limit(Some(1 << 20)), 64 << 20);
        assert_eq!(
            mcap_record_limit(Some(1 << 40)),
            MAX_MCAP_RECORD_LIMIT_BYTES
        );
        assert_eq!(mcap_record_limit(None), MIN_MCAP_RECORD_LIMIT_BYTES);
        assert_eq!(
            RecordScan::new(Some(100)).limit(),
            MIN_MCAP_RECORD_LIMIT_BYTES
        );
    }

    #[test]
    fn well_formed_records_pass_in_any_block_size() {
        let inner = [record(0x03, &[1; 10]), record(0x05, &[2; 30])].concat();
        let f = file(&[
            record(0x01, &[0; 12]),
            chunk(&inner, inner.len() as u64),
            record(0x02, &[0; 20]),
        ]);
        for block in [1, 2, 7, 9, 41, 1 << 20] {
            assert_eq!(scan(&f, block), Ok(()), "block {block}");
        }
    }

    #[test]
    fn a_record_beyond_the_file_is_refused_at_its_offset() {
        let mut f = file(&[record(0x01, &[0; 12])]);
        f.push(0x07);
        f.extend(1000u64.to_le_bytes());
        f.extend([0; 4]);
        for block in [1, 5, 1 << 20] {
            let (off, expected, found) = scan(&f, block).unwrap_err();
            assert_eq!(off, 8 + 9 + 12, "block {block}");
            assert!(
                expected.contains("opcode 0x07) ending within the file of 42 bytes"),
                "{expected}"
            );
            assert!(found.contains("1000 bytes"), "{found}");
        }
    }

    #[test]
    fn a_record_overrunning_its_uncompressed_chunk_is_refused() {
        let mut inner = record(0x05, &[0; 4]);
        inner[1..9].copy_from_slice(&100u64.to_le_bytes());
        let f = file(&[chunk(&inner, inner.len() as u64)]);
        for block in [1, 3, 1 << 20] {
            let (off, expected, found) = scan(&f, block).unwrap_err();
            assert_eq!(off, 8 + 9 + 40, "block {block}");
            assert!(
                expected.contains("(4 bytes left after its header)"),
                "{expected}"
            );
            assert!(found.contains("opcode 0x05) of 100 bytes"), "{found}");
        }
    }

    #[test]
    fn an_uncompressed_size_beyond_the_bytes_is_refused() {
        let inner = record(0x05, &[0; 4]);
        let f = file(&[chunk(&inner, 1 << 40)]);
        let (off, expected, _) = scan(&f, 1 << 20).unwrap_err();
        assert_eq!(off, 8 + 9 + 16);
        assert!(
            expected.contains("uncompressed_size of at most 13 bytes"),
            "{expected}"
        );
    }
}
