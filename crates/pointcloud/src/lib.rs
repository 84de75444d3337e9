//! # pointcloud — the shared cloud type of fruitcloud
//!
//! Every stage of the pipeline (containers → points → georeferenced cloud → clusters/projections
//! → detections → evaluation) reads and writes one type, [`PointCloud`]: a set of typed columns
//! over one point order. Stages add columns (DBSCAN writes `cluster_id`, −1 for noise) instead of
//! splitting the cloud, like PDAL's dimensions.
//!
//! ## Precision and frame policy
//! - Positions are stored as **f32 offsets from an f64 origin** (`p = origin + offset`, metres).
//!   In the sensor frame the origin is zero and the offsets are the sensor-frame coordinates
//!   (f32 is ample: a VLP-16 resolves 2 mm at ≤ 100 m). Georeferenced clouds (UTM easting,
//!   northing, height) keep the large part in the f64 origin, so the f32 offsets stay within a
//!   few hundred metres and keep ~10 µm resolution. [`PointCloud::position`] returns the f64 sum.
//! - The frame a cloud is expressed in is declared by [`Frame`]; a CRS as WKT may be attached.
//! - Rigid transforms elsewhere in fruitcloud are named `target_from_source`
//!   (`world_from_gnss`, `gnss_from_lidar`), so `p_world = world_from_gnss · gnss_from_lidar · p_lidar`
//!   reads right to left.
//! - Times are f64 seconds; [`TimeReference`] says from which epoch.
//!
//! ## Files
//! [`io`] reads and writes LAS/LAZ, PLY (ascii, binary little-endian), MATLAB v5 `.mat`,
//! TXT/CSV/XYZ and NumPy `.npy`, chosen by extension or explicitly; every writer is atomic
//! (temp file in the same directory, then rename — see [`atomic`]).
//! [`gt`] reads the GRAP ground-truth annotations and field counts; [`detection`] is the
//! detection type shared by the LiDAR and multi-view paths.
#![deny(missing_docs)]

pub mod atomic;
pub mod civil;
pub mod cloud;
pub mod config;
pub mod detection;
pub mod error;
pub mod gt;
pub mod io;
pub mod mcap_bounds;
pub mod nmea;
pub mod utm;

pub use cloud::{ExtraColumn, Frame, PointCloud, TimeReference, label};
pub use detection::{Detection, SphereFit};
pub use error::{Error, Result};
pub use gt::{FieldCounts, GtFruit};
