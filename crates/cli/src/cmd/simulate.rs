//! `fruitcloud simulate` — a synthetic orchard row scanned by a virtual MTLS (VLP-16 mounted
//! vertically, RTK-GNSS), written in the real formats with ground truth. Glue only: flags
//! override `sim::SimConfig` (section `[simulate]`), `sim::output::simulate` does the work.

use crate::common::{Common, progress};
use anyhow::{Context, Result};
use indicatif::ProgressBar;
use sim::SimConfig;
use sim::mtls::PassSpec;
use sim::output::{RunOptions, Sensors};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

/// Flags of `fruitcloud simulate`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud simulate --out sim/                          # 11 trees, H1 East and West
  fruitcloud simulate --trees 3 --seed 7 --passes h1-e,h1-w,h2-e,h2-w,h1-e-af,h1-w-af --out sim/
  fruitcloud simulate --config sim.toml --out sim/ --json # [simulate] section: every parameter
  fruitcloud simulate --trees 2 --cameras --out photos/   # photo set only (no LiDAR pass)
  fruitcloud simulate --trees 2 --cameras --resolution 5184x3456 --passes h1-e,h1-w --out sim/
  fruitcloud simulate --cameras --masks-only --resolution 5184x3456 --out p7/
                                      # 582 full-size masks (11 trees), no photos/: P7 speed input
  fruitcloud simulate --trees 1 --rgbd --out kinect/      # Kinect v2-like captures
  fruitcloud simulate --rows 3 --trees 11 --seed 9 --out orchard/  # 3 rows + orchard.toml
  fruitcloud simulate --trees 3 --clutter thesis --out sim/  # + the false positives of a real row

Writes lidar/<pass>.pcap and .mcap (VLP-16 packets, PPS-locked clock, $GPRMC position packets),
gnss/<pass>.txt (GRAP TXT, 20 Hz) and .nmea, gt/annotations/TreeNN/*.txt, gt/field_counts.csv,
truth/<pass>_points.ply (true UTM positions, label, reflectance), truth/trajectory_<pass>.csv,
truth/visibility.csv and scene.json. With --cameras: photos/STEM.png, masks/STEM.png (16-bit
instances with segmenter errors) + masks/STEM.json (scores), truth/masks/STEM.png (error-free
fruit ids), cameras/colmap/*.txt, cameras/colmap_bin/*.bin, cameras/metashape.xml,
cameras/bundler.out + bundler_list.txt, sfm/cloud.ply (+ cloud.txt), truth/visibility_photos.csv.
With --masks-only: the same masks, sidecars, truth masks, camera files and SfM positions and
labels (the same bytes as the full render) without photos/ and without colour in the SfM cloud:
primary rays and labels only, where a fruit may be seen.
With --rgbd: rgbd/color, depth (16-bit mm), ir, cloud, boxes, cameras (see the sim crate docs).
With --rows R: R parallel rows in row_1/ … row_R/ (each as above, its own seed derived from
--seed), row i moved (i − 1) × --row-spacing east, row_i/trees.txt (tree boundaries from the
trunk positions) and orchard.toml, a manifest ready for `fruitcloud orchard`.
World frame: UTM zone 31N. Without --passes, LiDAR passes h1-e,h1-w are simulated unless
--cameras or --rgbd is given.")]
pub struct Args {
    /// Number of trees (default 11; fruit counts cycle through the field counts).
    #[arg(long, value_name = "N")]
    trees: Option<usize>,
    /// Master seed (same seed → identical bytes).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Passes, comma-separated: h1-e, h1-w, h2-e, h2-w, each optionally with -af (forced air)
    /// [default: h1-e,h1-w, or none with --cameras / --rgbd].
    #[arg(long, value_name = "LIST")]
    passes: Option<String>,
    /// Also render a Fuji-SfM-like photo set: photos, masks, camera files, SfM-like cloud.
    #[arg(long)]
    cameras: bool,
    /// With --cameras: render labels only — masks, sidecars, truth masks, camera files and the
    /// SfM cloud (no colour), no photos/ (no shading or shadow rays).
    #[arg(long, requires = "cameras")]
    masks_only: bool,
    /// Also simulate a Kinect v2-like RGB-D sensor.
    #[arg(long)]
    rgbd: bool,
    /// Photo resolution WxH (default: the [simulate.cameras] width × height; 5184x3456 = full).
    #[arg(long, value_name = "WxH")]
    resolution: Option<String>,
    /// Segmenter: probability of missing a fully visible fruit.
    #[arg(long, value_name = "P")]
    miss_rate: Option<f64>,
    /// Segmenter: probability that touching fruits come out as one instance.
    #[arg(long, value_name = "P")]
    merge_rate: Option<f64>,
    /// Segmenter: false blobs on foliage per photo (Poisson mean).
    #[arg(long, value_name = "N")]
    false_blobs: Option<f64>,
    /// Simulate an orchard of R parallel rows (LiDAR passes only) and write orchard.toml.
    #[arg(long, value_name = "R", conflicts_with_all = ["cameras", "rgbd"])]
    rows: Option<usize>,
    /// With --rows: distance between neighbouring row centre lines [m] (default: twice the
    /// scanner's distance from the row, [simulate.mtls] distance_from_row_m: 4.8 m).
    #[arg(long, value_name = "M", requires = "rows")]
    row_spacing: Option<f64>,
    /// False-positive sources of a real row: none (default) or thesis — glossy leaves and
    /// bark, bright twigs, posts, trellis wires, drip line, retro-reflective tags, calibrated to
    /// P4/P5 Table 2 ([simulate.clutter]; benches/cluster/fp-calibration.md).
    #[arg(long, value_name = "PROFILE")]
    clutter: Option<String>,
    /// Output directory (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let mut cfg: SimConfig = args.common.section("simulate")?;
    if let Some(n) = args.trees {
        anyhow::ensure!(n >= 1, "--trees must be at least 1");
        cfg.scene.trees = n;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(r) = &args.resolution {
        let (w, h) = parse_resolution(r)?;
        cfg.cameras.width = w;
        cfg.cameras.height = h;
    }
    if args.masks_only {
        cfg.cameras.masks_only = true;
    }
    if let Some(p) = args.miss_rate {
        cfg.segmenter.miss_rate = p;
    }
    if let Some(p) = args.merge_rate {
        cfg.segmenter.merge_rate = p;
    }
    if let Some(n) = args.false_blobs {
        cfg.segmenter.false_blobs_per_photo = n;
    }
    if let Some(p) = &args.clutter {
        cfg.clutter.profile = p
            .parse::<sim::config::ClutterProfile>()
            .map_err(|e| anyhow::anyhow!("--clutter: {e}"))?;
    }
    let passes = match &args.passes {
        Some(list) => PassSpec::parse_list(list)?,
        None if args.cameras || args.rgbd => Vec::new(),
        None => PassSpec::parse_list("h1-e,h1-w")?,
    };
    if let Some(rows) = args.rows {
        return run_rows(&args, &cfg, &passes, rows);
    }
    let opts = RunOptions {
        passes,
        ..RunOptions::default()
    };
    let sensors = Sensors {
        cameras: args.cameras,
        rgbd: args.rgbd,
    };
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    let t0 = Instant::now();
    let summary =
        sim::output::simulate_with(&cfg, &opts, sensors, &args.out, &|stage, done, total| {
            let mut b = bar.lock().expect("progress lock");
            if b.as_ref().is_none_or(|(s, _)| s != stage) {
                if let Some((_, old)) = b.take() {
                    old.finish();
                }
                *b = Some((stage.to_string(), progress(total, stage)));
            }
            if let Some((_, pb)) = b.as_ref() {
                pb.set_position(done);
            }
        })?;
    if let Some((_, pb)) = bar.lock().expect("progress lock").take() {
        pb.finish();
    }
    let secs = t0.elapsed().as_secs_f64();
    if let Some(p) = &summary.photos {
        crate::say!(
            "{}: {} at {}x{} ({} {:?}), fruit visible in ≥ 2 photos: {}, masks: {} fruit + {} \
             merged + {} false blobs, {} missed views; SfM cloud {} points ({} on fruit); \
             {:.1} s",
            if p.masks_only {
                "masks (no photos)"
            } else {
                "photos"
            },
            p.photos,
            p.resolution[0],
            p.resolution[1],
            p.camera_model,
            p.camera_params,
            p.fruits_visible_2,
            p.detections_fruit,
            p.detections_merged,
            p.detections_false_blob,
            p.missed_views,
            p.sfm_points,
            p.sfm_fruit_points,
            p.render_s
        );
    }
    if let Some(r) = &summary.rgbd {
        crate::say!(
            "rgbd: {} captures, {} cloud points, {} boxes",
            r.captures,
            r.points,
            r.boxes
        );
    }
    for p in &summary.passes {
        crate::say!(
            "{}: {} packets, {} points ({} on {} fruits), {:.1} s of scan",
            p.name,
            p.stats.packets,
            p.stats.returns,
            p.stats.apple_returns,
            p.fruits_hit,
            p.duration_s
        );
    }
    for s in &summary.skipped {
        crate::say!("not written: {s}");
    }
    crate::say!(
        "{} trees, {} fruits, {} files in {} ({secs:.1} s)",
        summary.trees,
        summary.fruits,
        summary.files.len(),
        args.out.display()
    );
    args.common.emit(&summary)
}

/// `--rows`: an orchard of parallel rows and its manifest (`orchard::simulate`).
fn run_rows(args: &Args, cfg: &SimConfig, passes: &[PassSpec], rows: usize) -> Result<()> {
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    let t0 = Instant::now();
    let s = orchard::simulate::simulate_rows(
        cfg,
        passes,
        rows,
        args.row_spacing,
        &args.out,
        &|row, stage, done, total| {
            let label = format!("row {row} {stage}");
            let mut b = bar.lock().expect("progress lock");
            if b.as_ref().is_none_or(|(s, _)| *s != label) {
                if let Some((_, old)) = b.take() {
                    old.finish();
                }
                *b = Some((label.clone(), progress(total, &label)));
            }
            if let Some((_, pb)) = b.as_ref() {
                pb.set_position(done);
            }
        },
    )?;
    if let Some((_, pb)) = bar.lock().expect("progress lock").take() {
        pb.finish();
    }
    for (i, r) in s.rows.iter().enumerate() {
        crate::say!(
            "row_{}: seed {}, {} trees, {} fruits, {} passes, {} files",
            i + 1,
            r.seed,
            r.trees,
            r.fruits,
            r.passes.len(),
            r.files.len()
        );
    }
    crate::say!(
        "{} rows {:.2} m apart in {}; manifest {} ({:.1} s)",
        s.rows.len(),
        s.row_spacing_m,
        args.out.display(),
        s.manifest.display(),
        t0.elapsed().as_secs_f64()
    );
    args.common.emit(&s)
}

/// `WxH` → (W, H), both ≥ 1.
fn parse_resolution(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--resolution {s:?}: expected WxH, e.g. 640x427"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--resolution {s:?}: width must be a positive integer"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--resolution {s:?}: height must be a positive integer"))?;
    anyhow::ensure!(
        w >= 1 && h >= 1,
        "--resolution {s:?}: width and height must be ≥ 1"
    );
    Ok((w, h))
}
