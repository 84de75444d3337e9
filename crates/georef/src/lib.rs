//! # georef — RTK-GNSS + LiDAR → georeferenced point clouds (P1 §2.3, P4 §2.2, METHODS §1.2)
//!
//! Input: a [`pointcloud::PointCloud`] in `Frame::Sensor` (VeloView axes) with a `time` column in
//! `TimeReference::UnixUtc` seconds (the decoder converts the Velodyne's past-the-hour times with
//! the position packets' date and hour), and a GNSS antenna track file. Output: the points in
//! UTM (E, N, h) as f32 offsets from an f64 origin, `Frame::Utm { zone, north }`, every input
//! column kept, plus a [`GeorefSummary`].
//!
//! ```text
//! p_world = R(θ, φ) · (p_sensor − τ) + a(t + time_offset)
//! ```
//! with the lever arm τ, the platform attitude (θ, φ) from the direction of travel and the
//! antenna a(t) interpolated on the smoothed track — the convention is pinned in [`mount`].
//!
//! Pipeline: [`gnss::load_track`] (GRAP TXT, NMEA, CSV, NavSatFix/MCAP → UTM via [`utm`], dated
//! by [`time`], checked by [`track`]) → [`Georeferencer`] (smoothing, attitude, sensor-frame
//! [`filter`]s, per-point or per-chunk interpolation, streaming blocks in parallel) → optional
//! [`split`] into trees and [`merge`] of passes. [`stream`] drives it over inputs larger than
//! memory, straight into the output files.
#![deny(missing_docs)]
// `!(x > lo)` is meant: NaN fails every test and is rejected, which `x <= lo` would not do.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod error;
pub mod filter;
pub mod georef;
pub mod gnss;
pub mod merge;
pub mod mount;
pub mod split;
pub mod stream;
pub mod summary;
pub mod time;
pub mod track;
/// WGS84 ↔ UTM lives in the bottom crate (the simulator needs it too); re-exported here.
pub use pointcloud::utm;

pub use config::{GeorefConfig, Interpolation, Orientation};
pub use error::{Error, Result};
pub use filter::SensorFilters;
pub use georef::{Georeferencer, georeference, time_span};
pub use gnss::{GnssConfig, GnssFormat, load_track};
pub use merge::merge_passes;
pub use mount::{Attitude, world_from_sensor};
pub use stream::{BlockSource, Pass, StreamOptions, StreamReport, TreeSplit, georeference_to_file};
pub use summary::GeorefSummary;
pub use track::{Track, TrackReport};
pub use utm::UtmZone;
