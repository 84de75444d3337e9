//! # report — the run folder, the HTML report and the end-to-end demo
//!
//! Sits on top of every other crate, like the CLI. [`run`] defines the run folder contract (what
//! `fruitcloud demo` writes and `fruitcloud report` reads); [`html`] builds the self-contained
//! report (inline SVG plots from [`svg`], a small WebGL viewer fed by [`viewer`]); [`map`] draws
//! the orchard map view (trees coloured by count or mass in the UTM frame) and its page.
#![deny(missing_docs)]

pub mod demo;
pub mod error;
pub mod html;
pub mod map;
pub mod run;
pub mod svg;
pub mod viewer;

pub use error::{Error, Result};
pub use html::{ReportOptions, ReportSummary, RunData, build, render};
