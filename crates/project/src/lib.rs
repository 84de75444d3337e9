//! # project — 2D detections from many photos onto a 3D cloud (P7), and RGB-D (P6)
//!
//! - [`camera`]: one [`camera::Camera`] type read from COLMAP models, Agisoft Metashape XML and
//!   Bundler .out files, with `project(point) → pixel` and `ray(pixel)`.
//!
//! METHODS §3-4 pin down the parameters; every stage's `Config::default()` is the thesis value.
#![deny(missing_docs)]

pub mod camera;
pub mod error;
pub mod fp_train;
pub mod mask;
pub mod multiview;
pub mod rgbd;
pub mod run_mask;
pub mod scene;
pub mod small_dbscan;
pub mod tile;

pub use camera::{Camera, CameraModel, Intrinsics};
pub use error::{Error, Result};
