//! `fruitcloud orchard MANIFEST.toml -o OUT` — every row of an orchard manifest through
//! georef → tree split → detect → fruit size and mass → canopy, then the orchard's yield model,
//! `trees.csv`, the GeoPackage, GeoJSON and the HTML map. Glue only: `orchard::load` reads the
//! manifest, `orchard::run` does the work; this prints progress (a bar per row) and the summary.

use crate::common::Common;
use crate::say;
use anyhow::{Result, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use orchard::run::{Event, ORCHARD_GROUP, ROW_STEPS};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;

/// Flags of `fruitcloud orchard`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud simulate --rows 2 --trees 3 --seed 9 --out O && fruitcloud orchard O/orchard.toml -o R
  fruitcloud orchard orchard.toml -o results/ --json       # summary (steps run/reused) on stdout
  fruitcloud orchard orchard.toml -o results/ --force      # redo every step
  fruitcloud orchard orchard.toml -o results/ --threads 4  # same bytes with any thread count
  fruitcloud params --section orchard                      # the manifest's defaults

Writes OUT/trees.csv, orchard.json, orchard.gpkg (layers fruit, trees, rows; UTM), fruit.geojson
and trees.geojson (WGS84 lon/lat), report.html and run.json (this run's steps and times). Steps
are kept in OUT/steps/<row>/<step>/ under a key of their inputs' contents, configuration and
the fruitcloud version: a rerun reuses every unchanged step, a killed run resumes where it
stopped. The manifest's format is in the README (`fruitcloud orchard`) and the orchard crate.")]
pub struct Args {
    /// The orchard manifest (TOML; paths in it are relative to it).
    #[arg(value_name = "MANIFEST.toml")]
    manifest: PathBuf,
    /// Output folder (created).
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Redo every step, even those whose outputs are there.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    common: Common,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    if args.common.config.is_some() {
        bail!("--config: the manifest holds the orchard's configuration ([detect], [georef], …)");
    }
    let m = orchard::load(&args.manifest)?;
    let multi = MultiProgress::new();
    if !std::io::stderr().is_terminal() {
        multi.set_draw_target(ProgressDrawTarget::hidden());
    }
    let style = ProgressStyle::with_template("{prefix:>12} [{bar:20}] {pos}/{len} {msg}")
        .expect("valid template")
        .progress_chars("=> ");
    let mut bars = BTreeMap::new();
    for r in m.rows.iter().map(|r| r.id.as_str()).chain([ORCHARD_GROUP]) {
        let n = if r == ORCHARD_GROUP {
            1
        } else {
            ROW_STEPS.len()
        };
        let pb = multi.add(ProgressBar::new(n as u64));
        pb.set_style(style.clone());
        pb.set_prefix(r.to_string());
        bars.insert(r.to_string(), pb);
    }
    let running: Mutex<BTreeMap<String, Vec<String>>> = Mutex::new(BTreeMap::new());
    let progress = |row: &str, step: &str, e: Event| {
        let Some(pb) = bars.get(row) else { return };
        let mut r = running.lock().expect("progress lock");
        let list = r.entry(row.to_string()).or_default();
        match e {
            Event::Started => list.push(step.to_string()),
            Event::Reused | Event::Done => {
                list.retain(|s| s != step);
                pb.inc(1);
            }
        }
        let tag = if e == Event::Reused { " (reused)" } else { "" };
        pb.set_message(if list.is_empty() {
            format!("{step}{tag}")
        } else {
            list.join(", ")
        });
        if pb.position() >= pb.length().unwrap_or(0) {
            pb.finish();
        }
    };
    let opts = orchard::RunOptions {
        force: args.force,
        progress: Some(&progress),
    };
    let s = orchard::run(&m, &args.output, &opts)?;
    multi.clear().ok();
    for st in &s.steps {
        say!(
            "{:>10} {:<8} {} {:.2} s",
            st.row,
            st.step,
            if st.reused { "reused" } else { "ran   " },
            st.seconds
        );
    }
    say!(
        "{}: {} rows, {} trees, {} fruit detected, {:.2} kg detected{}; {} steps run, {} reused; {:.1} s",
        s.name,
        s.rows,
        s.trees,
        s.detections,
        s.mass_kg_detected,
        s.mass_kg_count_corrected
            .map(|k| format!(", {k:.2} kg count-corrected"))
            .unwrap_or_default(),
        s.steps_run,
        s.steps_reused,
        s.seconds
    );
    for n in &s.notes {
        say!("note: {n}");
    }
    say!("wrote {} in {}", s.files.join(", "), args.output.display());
    args.common.emit(&s)
}
