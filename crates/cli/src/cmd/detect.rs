//! `fruitcloud detect CLOUD... -o DETECTIONS` — the LiDAR fruit-detection pipeline of P4/P5
//! (`cluster::pipeline::detect`, streamed by `cluster::stream`: the files are read in chunks and
//! only the points that pass the reflectance threshold are held). Several clouds (passes) are
//! merged, each tagged with its pass id. Writes the detections and, next to them, the cloud with its cluster ids.

use crate::common::Common;
use anyhow::{Context, Result};
use cluster::eval::EvalConfig;
use cluster::fp::FpMethod;
use cluster::pipeline::{DetectConfig, Preset};
use cluster::split::SplitMethod;
use cluster::stream::evaluate as evaluate_stream;
use cluster::svm::Models;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Flags of `fruitcloud detect`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
fruitcloud detect Tree01_E.las Tree01_W.las -o dets.json --json\n  \
fruitcloud detect row.las --preset p4 -o dets.csv          # P4 as published (M2 + thresholds)\n  \
fruitcloud detect row.las --preset p4 --split m3 -o dets.csv\n  \
fruitcloud detect row.las --preset p5 --model models.json --gt gt/ -o dets.json\n  \
fruitcloud detect row.las -o clusters.ply        # the cloud with cluster ids (+ dets.json)")]
pub struct Args {
    /// Input clouds (LAS/LAZ, PLY, MAT, TXT/CSV, NPY) with a reflectance column; merged in order.
    #[arg(required = true, value_name = "CLOUD")]
    clouds: Vec<PathBuf>,
    /// Parameter set: transfer (default: adaptive threshold, M1, cap merge, shape rules), p4
    /// (the paper: R ≥ 60 %, M2, P4 thresholds) or p5 (SVMs; needs --model). --config and the
    /// flags below change it.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Apple separation: m1 (template matching; transfer default), m2 (P4 tree), m3, svm, none.
    #[arg(long, value_name = "METHOD")]
    split: Option<String>,
    /// False-positive removal: shape (transfer default), thresholds (P4), svm (P5), none.
    #[arg(long, value_name = "METHOD")]
    fp: Option<String>,
    /// Models JSON from `fruitcloud train` (needed by --split svm / --fp svm).
    #[arg(long, value_name = "M.json")]
    model: Option<PathBuf>,
    /// Ground truth (annotation TXT directory or file): adds `metrics` to the summary.
    #[arg(long, value_name = "DIR")]
    gt: Option<PathBuf>,
    /// Fruits counted in the field (GT_field): adds `field_metrics` (needs --gt).
    #[arg(long, value_name = "N")]
    field_count: Option<u32>,
    /// Output: detections as .csv or .json (the cloud with cluster ids goes to
    /// `<stem>.clusters.ply` beside it), or the cloud with cluster ids as .ply/.las/.laz
    /// (the detections go to `<stem>.json` beside it).
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Do not write the cloud with cluster ids.
    #[arg(long)]
    no_cloud: bool,
    /// Points of the cloud with cluster ids: all (every input point, −1 where filtered out) or
    /// kept (only the points that passed the reflectance threshold, with an `input_index`
    /// column that joins them back to the input: 15 % of the bytes on the simulated row, no
    /// second read).
    #[arg(long, value_name = "all|kept", default_value = "all", value_parser = ["all", "kept"])]
    cloud_points: String,
    /// Points read per chunk (memory: one chunk plus the points that pass the reflectance
    /// threshold; default 65536).
    #[arg(long, value_name = "N")]
    chunk_points: Option<usize>,
    #[command(flatten)]
    common: Common,
}

fn ext(p: &Path) -> String {
    p.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let mut cfg: DetectConfig = args
        .common
        .detect_config(args.preset.as_deref(), Preset::default())?;
    if let Some(s) = &args.split {
        cfg.split.method = s
            .parse::<SplitMethod>()
            .map_err(|e| anyhow::anyhow!("--split: {e}"))?;
    }
    if let Some(s) = &args.fp {
        cfg.fp.method = s
            .parse::<FpMethod>()
            .map_err(|e| anyhow::anyhow!("--fp: {e}"))?;
    }
    let models = match &args.model {
        Some(p) => {
            Some(Models::load(p).with_context(|| format!("loading models {}", p.display()))?)
        }
        None => None,
    };
    if args.field_count.is_some() && args.gt.is_none() {
        anyhow::bail!("--field-count needs --gt");
    }
    let out_ext = ext(&args.output);
    let (det_path, cloud_path) = match out_ext.as_str() {
        "csv" | "json" => {
            let stem = args.output.with_extension("");
            (
                args.output.clone(),
                PathBuf::from(format!("{}.clusters.ply", stem.display())),
            )
        }
        "ply" | "las" | "laz" => (args.output.with_extension("json"), args.output.clone()),
        _ => anyhow::bail!(
            "-o {}: expected a .csv or .json detections file, or a .ply/.las/.laz cloud",
            args.output.display()
        ),
    };

    let kept_only = match args.cloud_points.as_str() {
        "all" => false,
        "kept" => true,
        other => anyhow::bail!("--cloud-points {other:?}: expected all or kept"),
    };
    // Streaming: the reflectance threshold runs while the files are read in chunks, and only the
    // points that pass are held (cluster::stream); the labelled cloud is a second streaming pass.
    let chunk = args.chunk_points.unwrap_or(cluster::stream::CHUNK_POINTS);
    let total: u64 = args
        .clouds
        .iter()
        .map(|p| {
            pointcloud::io::open_reader(p, None)
                .ok()
                .and_then(|r| r.len_hint())
                .unwrap_or(0)
        })
        .sum();
    let bar = crate::common::progress(total.max(1), "reading");
    let pre = cluster::stream::prefilter(&args.clouds, &cfg.reflectance, chunk, |n| {
        bar.set_position(n)
    })
    .with_context(|| format!("reading {}", join(&args.clouds)))?;
    bar.finish_and_clear();
    let sp = crate::common::spinner("detecting");
    let out =
        cluster::stream::detect_prefiltered(&pre, &cfg, models.as_ref()).context("detection")?;
    sp.finish_and_clear();

    match ext(&det_path).as_str() {
        "csv" => pointcloud::detection::write_csv(&det_path, &out.detections)?,
        _ => pointcloud::detection::write_json(&det_path, &out.detections)?,
    }
    let mut outputs = json!({ "detections": det_path });
    if !args.no_cloud && kept_only {
        cluster::stream::write_labelled_kept(
            &pre,
            &out,
            &cloud_path,
            &pointcloud::io::WriteOptions::default(),
        )
        .with_context(|| format!("writing {}", cloud_path.display()))?;
        outputs["cloud"] = json!(cloud_path);
    } else if !args.no_cloud {
        let bar = crate::common::progress(pre.n_input().max(1), "writing");
        cluster::stream::write_labelled(
            &pre,
            &out,
            &cloud_path,
            &pointcloud::io::WriteOptions::default(),
            chunk,
            |n| bar.set_position(n),
        )
        .with_context(|| format!("writing {}", cloud_path.display()))?;
        bar.finish_and_clear();
        outputs["cloud"] = json!(cloud_path);
    }

    let s = &out.summary;
    crate::say!(
        "{} points → R≥{:.1} {} → SOR {} → {} clusters (K histogram {:?}) → {} parts → {} detections [{}] in {:.2} s",
        s.n_input,
        s.r_th,
        s.n_reflectance,
        s.n_sor,
        s.n_clusters,
        s.k_histogram,
        s.n_parts,
        s.n_detections,
        s.provenance,
        s.seconds
    );
    for w in &s.warnings {
        crate::say!("warning: {w}");
    }
    let mut summary = json!({
        "command": "detect",
        "warnings": s.warnings,
        "inputs": args.clouds,
        "provenance": s.provenance,
        "detections": out.detections.len(),
        "summary": s,
        "outputs": outputs,
    });
    if let Some(gt_dir) = &args.gt {
        let gt = pointcloud::gt::read_annotations(gt_dir)
            .with_context(|| format!("reading ground truth {}", gt_dir.display()))?;
        let mut ecfg: EvalConfig = args.common.section("eval")?;
        if let Some(n) = args.field_count {
            ecfg.field_count = Some(n);
        }
        // Detections index the merged input; the kept points carry every detection's points.
        let ev = evaluate_stream(&pre, &out.detections, &gt, &ecfg)?;
        let m = &ev.metrics;
        crate::say!(
            "vs {} annotated fruits: DR {:.3} R {:.3} P {:.3} F1 {:.3} (TP {} FP {} MD {}); P4 Success_L {:.3} FDR_L {:.3} Success_ID {:.3} FDR_ID {:.3}",
            m.fruits,
            m.dr,
            m.recall,
            m.precision,
            m.f1,
            m.tp,
            m.fp,
            m.md,
            m.success_l,
            m.fdr_l,
            m.success_id,
            m.fdr_id
        );
        summary["metrics"] = serde_json::to_value(m)?;
        if let Some(f) = &ev.field {
            summary["field_metrics"] = serde_json::to_value(f)?;
        }
    }
    args.common.emit(&summary)
}

fn join(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
