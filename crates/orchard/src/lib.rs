//! # orchard — a whole orchard from one manifest (issue 19)
//!
//! Above the stages, below the CLI: [`manifest`] reads `orchard.toml` (the rows, their passes,
//! how trees are cut, ground truth), [`run()`] runs every row's steps — georeference and cut into
//! trees (`georef::stream`), detect with fruit size and mass (`cluster::stream`,
//! `cluster::mass`), canopy (`cluster::canopy`) — then the orchard's yield model
//! (`cluster::yield_model`) and its files ([`outputs`]: `trees.csv`, `orchard.json`, the
//! GeoPackage, GeoJSON and the HTML map). Steps are resumable: [`steps`] files each step's
//! outputs under a key of its inputs' contents, configuration and the fruitcloud version.
//! A run is independent jobs, one per row ([`plan`] → [`run_job`] → [`finish`], which is all
//! [`run()`] does), so `python -m fruitcloud.distributed orchard` runs the same code as Dask
//! tasks and writes the same bytes.
//! [`simulate`] writes a simulated orchard and its manifest.
#![deny(missing_docs)]
// `!(x > lo)` is meant: NaN fails every test and is rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod capture;
pub mod error;
pub mod live;
pub mod manifest;
pub mod outputs;
pub mod run;
pub mod simulate;
pub mod steps;

pub use error::{Error, Result};
pub use manifest::{Manifest, ManifestDefaults, load};
pub use run::{Event, Job, JobRecord, OrchardSummary, RunOptions, finish, plan, run, run_job};
