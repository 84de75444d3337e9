//! # pcap-velodyne — Velodyne packets into timed points, and the packet encoder
//!
//! Pipeline position: the first stage. Captures (classic pcap, pcapng, ROS 2 MCAP) →
//! [`container::PacketSource`] (packets with capture times; everything else counted and skipped)
//! → [`stream::StreamDecoder`] (model detection, hour unwrapping, position packets) →
//! [`packet::PacketDecoder`] (one 1206-byte packet → points, METHODS §1.1) →
//! [`scan::ScanBatcher`] (rotations at a cut azimuth) → [`stream::Scans`] / [`stream::Points`]
//! (streaming, bounded memory) → [`decode_file`] (one [`pointcloud::PointCloud`] in the sensor
//! frame with `PastHour` times) → [`to_unix_utc`] (absolute UTC for georeferencing).
//!
//! Frame: VeloView axes, `X = r cos ω sin α`, `Y = r cos ω cos α`, `Z = r sin ω` (α azimuth
//! clockwise from +Y, ω elevation), with each laser's vertical offset unless switched off
//! ([`calib`]). velodyne_decoder / ROS axes are `x = Y`, `y = −X`, `z = Z`.
//!
//! Models ([`Model`]): VLP-16, Puck Hi-Res, HDL-32E, VLP-32A/B/C, VLS-128 (Alpha Prime),
//! HDL-64E S1/S2/S3; calibrations from the shipped tables, this crate's CSV, ROS / velodyne_decoder
//! YAML or VeloView XML ([`calib_formats`]).
//!
//! The [`encode`] module writes packets, pcap and MCAP for the simulator and for round-trip tests.
//!
//! ## Fast paths
//! [`decode_columns`] and [`Scans::open_columns`] decode into [`PointColumns`] (one `Vec` per
//! column, the layout of `PointCloud`, moved into numpy or a cloud without copying); `Vec<Point>`
//! scans ([`Scans::open`]) remain for code that wants structs. The packet decoder looks the
//! azimuth's sine and cosine up in a table of the 36000 steps ([`calib::azimuth_sin_cos_table`]),
//! precomputes every laser's geometry and the model's firing timings, and is monomorphised for
//! the return mode and the sink; see `benches/decode` for the numbers against velodyne_decoder.
//! [`Scans::gather`] decodes whole rotations straight into blocks of a chosen size (and
//! [`decode_into`] a whole capture into the caller's [`ScanBuffer`]); [`summarize_file`] gives the
//! summary of a decode that keeps only each point's frame and time (a first read for the span or
//! the point count).
//!
//! ## Byte-level entry points (for fuzzing and for callers without files)
//! Every stage takes bytes or any [`std::io::Read`], and bad input gives an [`Error`] naming the
//! byte offset, never a panic:
//! - [`PacketSource::from_reader`] (`&[u8]` is a `Read`): sniffs pcap / pcapng / MCAP and yields
//!   [`container::Captured`] packets, counting skips in [`SkipCounts`];
//! - [`container::pcap::PcapReader`], [`container::pcapng::PcapngReader`] (records),
//!   [`container::net::udp_payload`] (link layer → UDP payload),
//!   [`container::mcap::decode_velodyne_scan`] (one CDR `VelodyneScan` message);
//! - [`DataPacket::new`] + [`PacketDecoder::decode`] (one 1206-byte packet into any
//!   [`PointSink`]), [`PositionPacket::parse`], [`parse_nmea`];
//! - [`StreamDecoder`] (packets pushed one at a time), [`Scans::with_buffer`] / [`Scans::new`]
//!   over any source, [`decode_reader`] (a whole capture from a reader).
#![deny(missing_docs)]

pub mod calib;
pub mod calib_formats;
pub mod columns;
pub mod container;
pub mod csv_out;
pub mod decode;
pub mod encode;
pub mod error;
pub mod packet;
pub mod position;
pub mod replay;
pub mod scan;
pub mod stream;
pub mod types;
pub mod udp;

pub use calib::Calibration;
pub use columns::{FrameTimes, PointColumns, PointSink, ScanBuffer};
pub use container::{ContainerKind, PacketFeed, PacketSource, SkipCounts};
pub use decode::{
    CloudBuilder, DecodeConfig, DecodeSummary, Decoded, decode_columns, decode_file, decode_into,
    decode_reader, iso_utc, summarize_file, to_unix_utc,
};
pub use error::{Error, Result};
pub use packet::{AzimuthInterpolation, DataPacket, PacketDecoder, Point, firing_azimuths};
pub use position::{NmeaFix, PositionPacket, parse_nmea};
pub use scan::{Scan, ScanBatcher};
pub use stream::{Points, Scans, StreamDecoder};
pub use types::{Model, PpsStatus, ReturnMode};
