//! # sim — a synthetic orchard scanned by a virtual MTLS, written in the real formats
//!
//! The thesis datasets (LFuji-air, Fuji-SfM, KFuji) are not reachable here, so this crate builds
//! their stand-in: a row of tall-spindle Fuji trees ([`scene`]) scanned by a VLP-16 mounted
//! vertically on a platform moving along the row ([`mtls`]), with an RTK-GNSS antenna
//! ([`gnss`]), written as the real files (pcap with data and position packets, GRAP TXT and
//! NMEA tracks, MCAP) plus ground truth (GRAP annotation TXT per apple, field counts, labelled
//! truth clouds, the true trajectory) by [`output`].
//!
//! ## Pipeline
//! [`SimConfig`] → [`Scene::generate`] (deterministic in the seed) → [`bvh::Bvh`] over spheres,
//! bent discs and cylinders → [`mtls::scan_pass`] (one ray per laser firing at the VLP-16's real
//! timing, METHODS §1.1; apparent reflectance by the physical model of METHODS §6 in
//! [`reflectance`]) → encoder of `pcap-velodyne`. `[simulate.clutter]` ([`clutter`], off by
//! default) adds the false-positive sources of a real row.
//!
//! ## Cameras and RGB-D
//! [`photos`] builds a Fuji-SfM-like photo set (Canon EOS 60D-like, 18 mm, 3 m from the row, a
//! position every 0.22 m per side, a vertical sweep of 6 pitches); [`render`] ray casts the same
//! scene for RGB (shading per material, cast shadows) and error-free instance labels;
//! [`segmenter`] turns those into the masks of an imperfect Mask R-CNN (missed fruit, merged
//! neighbours, border noise, false blobs on foliage, scores); [`sfm`] builds the dense
//! SfM-like cloud; [`rgbd`] simulates a Kinect v2-like sensor (`E ∝ ρ cos θ / R²`). Camera files
//! are written by `project::camera`'s writers (COLMAP text + binary, Metashape XML, Bundler).
//!
//! ## Output layout (`fruitcloud simulate --out DIR`; a contract for other crates)
//! ```text
//! scene.json, gt/field_counts.csv, gt/annotations/TreeNN/fruit_NNNN.txt   (always; the truth)
//! lidar/, gnss/, truth/<pass>_points.ply, truth/trajectory_<pass>.csv    (LiDAR passes)
//! truth/visibility.csv     fruit,tree, one column per LiDAR pass (returns), then one per photo
//!                          stem (visible share of the fruit's unoccluded footprint, 0..1)
//! --cameras:
//! photos/STEM.png          8-bit RGB (STEM = E_0001_p3: side, position from 1, pitch from 1;
//!                          not written with --masks-only, `[simulate.cameras] masks_only`)
//! masks/STEM.png           16-bit instance labels with segmenter errors (0 = background)
//! masks/STEM.json          {"image", "detections": [{"id", "score", "kind": fruit|merged|
//!                          false_blob, "fruits": [ids], "pixels"}], "missed": [fruit ids]}
//! truth/masks/STEM.png     16-bit fruit ids, error-free
//! truth/visibility_photos.csv  photo,fruit,tree,visible_px,footprint_px,share
//! cameras/colmap/{cameras,images,points3D}.txt, cameras/colmap_bin/*.bin
//! cameras/metashape.xml    chunk = local frame, chunk transform = translation to UTM
//! cameras/bundler.out + cameras/bundler_list.txt
//! sfm/cloud.ply            binary PLY: x y z (UTM, double), red green blue (not with
//!                          --masks-only), label
//! sfm/cloud.txt            the same as Fuji-SfM text rows "x y z R G B"
//! --rgbd: rgbd/...         see [`rgbd`]
//! ```
//! Camera files hold world = UTM (E, N, h) poses; image names are `STEM.png`.
//!
//! ## Frames
//! Local scene frame: x = east (across the row), y = north (along the row), z = up [m], origin
//! at the base of the first trunk; world = UTM zone 31N, `utm = utm_origin + local`.
//! Sensor frame: VeloView axes, mounted vertically: sensor Z = direction of travel, Y = up,
//! X = left of travel. `p_world = R(θ, φ)·(p_sensor − τ) + antenna(t)` (METHODS §1.2), with θ, φ
//! from the direction of travel as in the reference code.
#![deny(missing_docs)]

pub mod bvh;
pub mod clutter;
pub mod config;
pub mod error;
pub mod geometry;
pub mod gnss;
pub mod mtls;
pub mod output;
pub mod photos;
pub mod reflectance;
pub mod render;
pub mod rgbd;
pub mod rng;
pub mod scene;
pub mod segmenter;
pub mod sfm;
pub mod vec3;

pub use config::SimConfig;
pub use error::{Error, Result};
pub use scene::Scene;
