//! Harnesses of the fuzz targets: one function per reader of untrusted bytes, each feeding the
//! bytes to the reader's public entry point exactly as a user's file would reach it, and
//! [`seeds`], the seed corpora made with our own writers.
//!
//! Readers that take a path (most of them: the formats sniff extensions, open sidecars, or read
//! directories) get the bytes through a scratch file in `/dev/shm` (per process, so parallel
//! fuzzing jobs do not collide). Multi-file inputs (a COLMAP model, a Bundler `.out` with its
//! list, a label PNG with its sidecar) are split at [`SPLIT`].
//!
//! A harness only asserts what every reader promises: no panic, no hang, no allocation beyond
//! what the input justifies (libFuzzer's `-rss_limit_mb` / `-malloc_limit_mb` catch the last).
//! An `Err` is a correct answer to hostile bytes.

pub mod seeds;

use std::path::{Path, PathBuf};

/// Separator of the files of a multi-file input.
pub const SPLIT: &[u8] = b"\n\0--8<--\0\n";

/// Points per chunk asked of the chunked cloud readers (small, so chunk boundaries are fuzzed).
const CHUNK_POINTS: usize = 7;
/// Most chunks read from one input (a reader that never ends would be a hang, found as a timeout).
const MAX_CHUNKS: usize = 1 << 20;
/// Image size the masks are rasterised at.
const MASK_SIZE: (u32, u32) = (64, 48);
/// Largest mask area rasterised at a size the file declares [pixels].
const MAX_DECLARED_MASK_AREA: u64 = 1 << 16;

/// This process's scratch directory (created once).
pub fn scratch_dir() -> PathBuf {
    let base = if Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("fruitcloud-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create the scratch directory");
    dir
}

/// Writes `bytes` to `name` in the scratch directory and returns the path.
pub fn scratch_file(name: &str, bytes: &[u8]) -> PathBuf {
    let p = scratch_dir().join(name);
    std::fs::write(&p, bytes).expect("write the scratch file");
    p
}

/// The parts of a multi-file input, at most `n` (the last keeps any further separators).
pub fn split(data: &[u8], n: usize) -> Vec<&[u8]> {
    let mut parts = Vec::with_capacity(n);
    let mut rest = data;
    while parts.len() + 1 < n {
        match rest.windows(SPLIT.len()).position(|w| w == SPLIT) {
            Some(i) => {
                parts.push(&rest[..i]);
                rest = &rest[i + SPLIT.len()..];
            }
            None => break,
        }
    }
    parts.push(rest);
    parts
}

/// Joins files into one multi-file input (the inverse of [`split`]).
pub fn join(parts: &[&[u8]]) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, p) in parts.iter().enumerate() {
        if i > 0 {
            out.extend_from_slice(SPLIT);
        }
        out.extend_from_slice(p);
    }
    out
}

/// A capture (pcap, pcapng or MCAP, sniffed from the magic) decoded whole, as `fruitcloud decode`
/// does, with the default config.
pub fn capture(data: &[u8]) {
    let cfg = pcap_velodyne::DecodeConfig::default();
    let _ = pcap_velodyne::decode_reader(std::io::Cursor::new(data), Path::new("fuzz.pcap"), &cfg);
}

/// Raw Velodyne packets fed to the stream decoder: each record is a tag byte (even: a 1206-byte
/// data packet follows, odd: a 512-byte position packet), a u16 LE time step [ms] and the payload
/// (short payloads are passed as they are: the decoder must refuse them, not read past them).
pub fn velodyne_packets(data: &[u8]) {
    let cfg = pcap_velodyne::DecodeConfig::default();
    let Ok(mut dec) = pcap_velodyne::StreamDecoder::new(&cfg, Path::new("fuzz-packets")) else {
        return;
    };
    let mut out = Vec::new();
    let mut t = 1_500_000_000.0;
    let mut rest = data;
    while rest.len() >= 3 {
        let tag = rest[0];
        t += f64::from(u16::from_le_bytes([rest[1], rest[2]])) * 1e-3;
        rest = &rest[3..];
        let len = if tag % 2 == 0 {
            pcap_velodyne::types::DATA_PACKET_BYTES
        } else {
            pcap_velodyne::types::POSITION_PACKET_BYTES
        };
        let (payload, tail) = rest.split_at(len.min(rest.len()));
        rest = tail;
        if tag % 2 == 0 {
            if dec.push_data(t, payload, &mut out).is_err() {
                break;
            }
        } else {
            dec.push_position(t, payload);
        }
        out.clear();
    }
    dec.finish(&mut out);
    let _ = dec.summary();
    if let Ok(s) = std::str::from_utf8(data) {
        let _ = pcap_velodyne::parse_nmea(s);
    }
}

/// A laser calibration file (the CSV of `calibrations/`).
pub fn velodyne_calibration(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = pcap_velodyne::Calibration::from_str(text, Path::new("fuzz-calibration.csv"));
    }
}

/// A cloud file of extension `ext` read chunk by chunk with the streaming reader.
pub fn cloud(ext: &str, data: &[u8]) {
    tolerate_laz_debug_checks();
    let path = scratch_file(&format!("input.{ext}"), data);
    let Ok(mut reader) = pointcloud::io::open_reader(&path, None) else {
        return;
    };
    let _ = reader.len_hint();
    for _ in 0..MAX_CHUNKS {
        match reader.read_chunk(CHUNK_POINTS) {
            Ok(c) if !c.is_empty() => {
                let _ = c.validate();
            }
            _ => return,
        }
    }
    panic!("the {ext} reader yields chunks without end");
}

/// The `debug_assert!`s of `laz` 0.12.2's arithmetic decoder and its symbol models (file, line):
/// range checks of values decoded from the compressed bytes, which release builds (and LASzip)
/// do not make: a corrupt payload truncates the value and decoding goes on to an error or to
/// garbage points (fuzz cloud_laz/crash-a99d…: `decoders.rs:284`, `sym < (1 << 16)` in
/// `read_short`; a release build reads it as `point record 0 of 40 … failed to fill whole
/// buffer`). Pinned to the locked `laz` version: after an upgrade the lines move, these panics
/// abort again and the fuzzer finds them for review.
const LAZ_DECODER_DEBUG_ASSERTS: &[(&str, u32)] = &[
    ("laz-0.12.2/src/decoders.rs", 240),
    ("laz-0.12.2/src/decoders.rs", 271),
    ("laz-0.12.2/src/decoders.rs", 284),
    ("laz-0.12.2/src/models.rs", 142),
    ("laz-0.12.2/src/models.rs", 151),
];

/// Lets two kinds of panic raised inside the `laz` crate unwind to `pointcloud::io::las`'s panic
/// guard (which makes them a format error) instead of aborting, because both exist only in builds
/// with debug assertions (cargo-fuzz builds every crate so):
/// - integer overflow: `laz` 0.12's decoders multiply decoded values in `i32` as LASzip does
///   (fuzz cloud_laz/crash-1769…: `point6.rs:788`, GPS time difference × 500), which wraps in
///   fruitcloud's release builds and in LASzip;
/// - the decoder's `debug_assert!`s listed in [`LAZ_DECODER_DEBUG_ASSERTS`].
///
/// Corrupt arithmetic-coded data cannot be checked before decoding, so these are no findings.
/// Any other panic still aborts (the hook libFuzzer installed runs for it).
fn tolerate_laz_debug_checks() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let libfuzzer_hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let msg = info.payload_as_str().unwrap_or("");
            let tolerated = info.location().is_some_and(|l| {
                let in_laz = l.file().contains("/laz-");
                let overflow = msg.starts_with("attempt to ") && msg.ends_with(" with overflow");
                let decoder_assert = msg.starts_with("assertion failed")
                    && LAZ_DECODER_DEBUG_ASSERTS
                        .iter()
                        .any(|&(f, line)| l.file().ends_with(f) && l.line() == line);
                in_laz && (overflow || decoder_assert)
            });
            if !tolerated {
                libfuzzer_hook(info);
            }
        }));
    });
}

/// A GRAP annotation file (one fruit) and, the same text, a field-counts CSV.
pub fn grap_annotation(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = pointcloud::gt::parse_annotation(Path::new("fruit_0001.txt"), text);
    let _ = pointcloud::FieldCounts::parse(Path::new("field_counts.csv"), text);
}

fn model_dir(ext: &str, parts: &[&[u8]]) -> PathBuf {
    let dir = scratch_dir().join(format!("colmap-{ext}"));
    std::fs::create_dir_all(&dir).expect("create the model directory");
    for (i, name) in ["cameras", "images", "points3D"].iter().enumerate() {
        let p = dir.join(format!("{name}.{ext}"));
        match parts.get(i) {
            Some(b) => std::fs::write(&p, b).expect("write the model file"),
            None => {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
    dir
}

/// A COLMAP text model: `cameras.txt`, `images.txt`, `points3D.txt` (split at [`SPLIT`]; missing
/// parts are missing files).
pub fn colmap_text(data: &[u8]) {
    let dir = model_dir("txt", &split(data, 3));
    let _ = project::camera::colmap::read_text(&dir);
}

/// A COLMAP binary model: `cameras.bin`, `images.bin`, `points3D.bin`.
pub fn colmap_binary(data: &[u8]) {
    let dir = model_dir("bin", &split(data, 3));
    let _ = project::camera::colmap::read_binary(&dir);
}

/// A Metashape / PhotoScan camera XML.
pub fn metashape_xml(data: &[u8]) {
    let path = scratch_file("cameras.xml", data);
    let _ = project::camera::metashape::read_xml(&path);
}

/// A Bundler `.out` and its image list (split at [`SPLIT`]).
pub fn bundler(data: &[u8]) {
    let parts = split(data, 2);
    let out = scratch_file("bundle.out", parts[0]);
    let list = scratch_file("list.txt", parts.get(1).copied().unwrap_or(b""));
    let size = |_: &str| Some(MASK_SIZE);
    let _ = project::camera::bundler::read_out(&out, &list, &size);
}

fn rasterise_all(src: &dyn project::mask::MaskSource) {
    for stem in src.stems() {
        let _ = src.load(&stem, MASK_SIZE.0, MASK_SIZE.1);
        if let Some((w, h)) = src.size(&stem)
            && w > 0
            && h > 0
            && u64::from(w) * u64::from(h) <= MAX_DECLARED_MASK_AREA
        {
            let _ = src.load(&stem, w, h);
        }
    }
}

/// A COCO instance JSON, every image rasterised.
pub fn masks_coco(data: &[u8]) {
    let path = scratch_file("instances.json", data);
    if let Ok(m) = project::mask::RegionMasks::read_coco(&path) {
        rasterise_all(&m);
    }
}

/// A VIA region file (`ext` = `json` or `csv`), every image rasterised.
pub fn masks_via(ext: &str, data: &[u8]) {
    let path = scratch_file(&format!("via_regions.{ext}"), data);
    if let Ok(m) = project::mask::RegionMasks::read_via(&path) {
        rasterise_all(&m);
    }
}

/// A label PNG and its optional sidecar JSON (split at [`SPLIT`]; no second part, no sidecar).
pub fn label_png(data: &[u8]) {
    let parts = split(data, 2);
    let dir = scratch_dir().join("labels");
    std::fs::create_dir_all(&dir).expect("create the label directory");
    let png = dir.join("IMG_0001.png");
    std::fs::write(&png, parts[0]).expect("write the label PNG");
    let side = dir.join("IMG_0001.json");
    match parts.get(1) {
        Some(s) => std::fs::write(&side, s).expect("write the sidecar"),
        None => {
            let _ = std::fs::remove_file(&side);
        }
    }
    let _ = project::mask::read_png(&png);
}

/// A GNSS track in `format`, loaded as `fruitcloud georef` does (read, date, project to UTM 31N,
/// order check).
pub fn gnss(format: georef::GnssFormat, ext: &str, data: &[u8]) {
    let path = scratch_file(&format!("track.{ext}"), data);
    let cfg = georef::GnssConfig {
        format,
        utm_zone: Some("31N".into()),
        ..Default::default()
    };
    // 2016-10-05 (Fuji-SfM's capture day) as the date of the LiDAR points.
    let _ = georef::load_track(&path, &cfg, 1_475_660_000.0);
}
