//! `fruitcloud project` — 2D instance masks from many photos projected onto an SfM cloud (P7).
//! Glue only: `project::camera::read`, `project::mask::open`, `project::multiview::project_masks`.

use crate::common::Common;
use anyhow::{Context, Result};
use cluster::eval::{EvalConfig, evaluate_cloud};
use project::camera::image_stem;
use project::multiview::{
    Association, DEFAULT_PRESET, FpChoice, ProjectConfig, Visibility, project_masks,
};
use serde_json::json;
use std::path::PathBuf;

/// Flags of `fruitcloud project`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
fruitcloud project --cameras sparse/0 --masks masks/ --cloud apples.ply -o dets.json\n  \
fruitcloud project --cameras cameras.xml --masks coco.json --cloud pc.txt --preset reference --gt gt/ -o dets.json --json\n  \
fruitcloud project --cameras bundle.out --masks masks/ --cloud pc.txt --fp-model none -o dets.json")]
pub struct Args {
    /// Cameras: a COLMAP model directory, a Metashape/PhotoScan .xml, or a Bundler .out.
    #[arg(long, value_name = "PATH")]
    cameras: PathBuf,
    /// Image list of a Bundler .out (default: list.txt or <stem>.list.txt beside it).
    #[arg(long, value_name = "FILE")]
    bundler_list: Option<PathBuf>,
    /// Masks: a directory of 8/16-bit label PNGs (+ STEM.json scores), a COCO JSON, or VIA CSV/JSON.
    #[arg(long, value_name = "DIR")]
    masks: PathBuf,
    /// The SfM cloud (any format `fruitcloud convert` reads).
    #[arg(long, value_name = "FILE")]
    cloud: PathBuf,
    /// transfer (default: score ≥ 0.5, intersection over either with fruit-size guards, the
    /// view-share filter, no SVM: the settings that hold across photo sets,
    /// benches/project/transfer-results.md), paper (P7: score ≥ 0.5, IoU) or reference (the
    /// MATLAB code: score ≥ 0.95, either). A `[project]` config section is laid over transfer.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Masks scoring below this are ignored.
    #[arg(long, value_name = "S")]
    score_min: Option<f64>,
    /// Association rule: iou (paper) or either (reference code).
    #[arg(long, value_name = "RULE")]
    association: Option<String>,
    /// Visibility rule: nearest-group (default), zbuffer or all.
    #[arg(long, value_name = "RULE")]
    visibility: Option<String>,
    /// False-positive stage: a cluster LinearModel JSON, `published` (the reference code's
    /// 6-feature SVM), `view-share` (drop detections under `min_view_share` of the photos that
    /// frame them) or `none`. Default: view-share with the transfer preset, published with
    /// `--preset paper` or `reference`. A model or `none` turns the view-share filter off.
    #[arg(long, value_name = "M.json|published|view-share|none")]
    fp_model: Option<String>,
    /// Ground truth (annotation TXT directory): adds `metrics` to the summary.
    #[arg(long, value_name = "DIR")]
    gt: Option<PathBuf>,
    /// Output detections (.json with point lists, or .csv).
    #[arg(short, long, value_name = "DETECTIONS.json")]
    output: PathBuf,
    /// Also write every detection before the false-positive filter with its features (JSON:
    /// centroid, points, views, features, kept) — to inspect the filter or fit one.
    #[arg(long, value_name = "FILE")]
    features_out: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let t0 = std::time::Instant::now();
    // Without --preset: the default preset (multiview::DEFAULT_PRESET) with the config file's
    // [project] keys laid over it; a named preset runs as it is.
    let preset = args.preset.as_deref().unwrap_or(DEFAULT_PRESET);
    let mut cfg = ProjectConfig::preset(preset).map_err(|e| anyhow::anyhow!("--preset: {e}"))?;
    if args.preset.is_none() {
        cfg = args.common.section_over("project", cfg)?;
    }
    if let Some(s) = args.score_min {
        cfg.score_min = s;
    }
    if let Some(a) = &args.association {
        cfg.association = a
            .parse::<Association>()
            .map_err(|e| anyhow::anyhow!("--association: {e}"))?;
    }
    if let Some(v) = &args.visibility {
        cfg.visibility = match v.as_str() {
            "nearest-group" => Visibility::NearestGroup,
            "zbuffer" => Visibility::ZBuffer,
            "all" => Visibility::All,
            o => anyhow::bail!("--visibility {o:?}: expected nearest-group, zbuffer or all"),
        };
    }
    let fp_choice = args
        .fp_model
        .as_deref()
        .map_or(FpChoice::PresetDefault, FpChoice::parse);
    let fp = fp_choice.resolve(preset, &mut cfg).context("--fp-model")?;
    let masks = project::mask::open(&args.masks)
        .with_context(|| format!("opening masks {}", args.masks.display()))?;
    let cams = project::camera::read(&args.cameras, args.bundler_list.as_deref(), &|name| {
        masks.size(image_stem(name))
    })
    .with_context(|| format!("reading cameras {}", args.cameras.display()))?;
    let sp = crate::common::spinner("reading cloud");
    let cloud = pointcloud::io::read(&args.cloud, None)
        .with_context(|| format!("reading {}", args.cloud.display()))?;
    sp.finish_and_clear();
    let pb = crate::common::progress(cams.cameras.len() as u64, "projecting");
    let out = project_masks(
        &cloud,
        &cams.cameras,
        masks.as_ref(),
        &cfg,
        fp.as_ref(),
        &|n| pb.set_position(n as u64),
    )
    .context("projection")?;
    pb.finish_and_clear();
    match args.output.extension().and_then(|e| e.to_str()) {
        Some("csv") => pointcloud::detection::write_csv(&args.output, &out.detections)?,
        _ => pointcloud::detection::write_json(&args.output, &out.detections)?,
    }
    if let Some(p) = &args.features_out {
        let rows: Vec<_> = out
            .detections
            .iter()
            .zip(&out.features)
            .map(|(d, f)| (d, f, true))
            .chain(out.removed.iter().map(|(d, f)| (d, f, false)))
            .map(|(d, f, kept)| {
                json!({"centroid": d.centroid, "n_points": d.n_points, "n_views": d.n_views,
                       "bbox_min": d.bbox_min, "bbox_max": d.bbox_max, "features": f, "kept": kept})
            })
            .collect();
        pointcloud::atomic::write_bytes(p, serde_json::to_string(&rows)?.as_bytes())?;
    }
    let s = &out.summary;
    let mut skipped = s.skipped.clone();
    skipped.extend(cams.skipped.iter().map(|k| project::multiview::Skipped {
        image: k.name.clone(),
        reason: k.reason.clone(),
    }));
    crate::say!(
        "{} cameras ({} photos used, {} skipped), {} points ({} non-finite) → {} instances ({} below score) → {} new + {} merged ({} unified) → {} dropped < {} pts, {} split → {} before FP → {} detections in {:.2} s",
        s.cameras,
        s.photos_used,
        skipped.len(),
        cloud.len(),
        s.nonfinite_points,
        s.instances,
        s.instances_below_score,
        s.new_detections,
        s.merged,
        s.unified,
        s.dropped_small,
        cfg.min_points,
        s.split,
        s.before_fp,
        s.detections,
        t0.elapsed().as_secs_f64()
    );
    for k in skipped.iter().take(10) {
        crate::say!("  skipped {}: {}", k.image, k.reason);
    }
    for w in &s.warnings {
        crate::say!("warning: {w}");
    }
    let mut summary = json!({
        "command": "project",
        "provenance": format!("sfm:p7-{}", cfg.variant()),
        "detections": out.detections.len(),
        "summary": s,
        "skipped": skipped,
        "warnings": s.warnings,
        "config": cfg,
        "fp_model": fp_choice.describe(preset, &cfg),
        "seconds": t0.elapsed().as_secs_f64(),
        "outputs": { "detections": args.output },
    });
    if let Some(gt_dir) = &args.gt {
        let gt = pointcloud::gt::read_annotations(gt_dir)
            .with_context(|| format!("reading ground truth {}", gt_dir.display()))?;
        let ecfg: EvalConfig = args.common.section("eval")?;
        let ev = evaluate_cloud(&cloud, &out.detections, &gt, &ecfg)?;
        let m = &ev.metrics;
        crate::say!(
            "vs {} annotated fruits: DR {:.3} R {:.3} P {:.3} FPR {:.3} MDR {:.3} F1 {:.3} (TP {} FP {} MD {})",
            m.fruits,
            m.dr,
            m.recall,
            m.precision,
            m.fpr,
            m.mdr,
            m.f1,
            m.tp,
            m.fp,
            m.md
        );
        summary["metrics"] = serde_json::to_value(m)?;
        if let Some(f) = &ev.field {
            summary["field_metrics"] = serde_json::to_value(f)?;
        }
    }
    args.common.emit(&summary)
}

/// The `--sfm` flags of `fruitcloud train` (flattened into its `Args`): fit the P7 false-positive
/// SVM from annotated photo sets, one `--cameras` and `--masks` per `--cloud` / `--gt`.
#[derive(clap::Args, Debug)]
pub struct TrainSfmArgs {
    /// Train the SfM (P7) false-positive SVM instead of the LiDAR models: each --cloud is an
    /// SfM cloud with its --cameras, --masks and --gt.
    #[arg(long)]
    pub sfm: bool,
    /// With --sfm: the cameras of each --cloud (COLMAP dir, Metashape .xml, Bundler .out).
    #[arg(long = "cameras", value_name = "PATH", requires = "sfm")]
    pub cameras: Vec<PathBuf>,
    /// With --sfm: the masks of each --cloud (PNG label dir, COCO JSON, VIA CSV/JSON).
    #[arg(long = "masks", value_name = "DIR", requires = "sfm")]
    pub masks: Vec<PathBuf>,
    /// With --sfm: features, `paper` (P, V, V/P, Ψ; default), `reference` (the code's 6) or a
    /// comma-separated list of P, V, psi, max_score, mean_detections, V_per_P.
    #[arg(long, value_name = "SET", requires = "sfm")]
    pub features: Option<String>,
    /// With --sfm: the projection variant the training detections come from: transfer (default,
    /// as `fruitcloud project`), paper or reference — train with the variant you will run
    /// `fruitcloud project` with.
    #[arg(long = "sfm-preset", value_name = "NAME", requires = "sfm")]
    pub preset: Option<String>,
    /// With --sfm: box constraint C (default 0.35).
    #[arg(long = "svm-c", value_name = "C", requires = "sfm")]
    pub c: Option<f64>,
}

/// `fruitcloud train --sfm`: glue for `project::fp_train::train_fp_model`; writes a
/// `cluster::svm::LinearModel` JSON that `fruitcloud project --fp-model` reads.
pub fn train_sfm(
    args: &TrainSfmArgs,
    clouds: &[PathBuf],
    gts: &[PathBuf],
    output: &std::path::Path,
    common: &Common,
) -> Result<()> {
    use project::fp_train::{FpTrainConfig, TrainSet, feature_set, train_fp_model};
    anyhow::ensure!(
        args.cameras.len() == clouds.len()
            && args.masks.len() == clouds.len()
            && gts.len() == clouds.len(),
        "--sfm: {} --cloud, {} --cameras, {} --masks, {} --gt: give one of each per photo set",
        clouds.len(),
        args.cameras.len(),
        args.masks.len(),
        gts.len()
    );
    // The same preset rule as `fruitcloud project`: the default preset with the config file's
    // [project] keys laid over it, or a named preset as it is.
    let preset = args.preset.as_deref().unwrap_or(DEFAULT_PRESET);
    let mut cfg =
        ProjectConfig::preset(preset).map_err(|e| anyhow::anyhow!("--sfm-preset: {e}"))?;
    if args.preset.is_none() {
        cfg = common.section_over("project", cfg)?;
    }
    // The model replaces the view-share filter when it runs (`project --fp-model M.json`), so it
    // learns from every candidate, as it will see them.
    cfg.min_view_share = 0.0;
    cfg.fit_spheres = false;
    let mut tcfg: FpTrainConfig = common.section("train_sfm")?;
    if let Some(f) = &args.features {
        tcfg.features = f.clone();
    }
    if let Some(c) = args.c {
        tcfg.c = c;
    }
    let names = feature_set(&tcfg.features).context("--features")?;
    let mut data = Vec::new();
    for (((c, g), cam), m) in clouds.iter().zip(gts).zip(&args.cameras).zip(&args.masks) {
        let masks =
            project::mask::open(m).with_context(|| format!("opening masks {}", m.display()))?;
        let cams = project::camera::read(cam, None, &|name| masks.size(image_stem(name)))
            .with_context(|| format!("reading cameras {}", cam.display()))?;
        let cloud =
            pointcloud::io::read(c, None).with_context(|| format!("reading {}", c.display()))?;
        let gt = pointcloud::gt::read_annotations(g)
            .with_context(|| format!("reading ground truth {}", g.display()))?;
        data.push((c.display().to_string(), cloud, cams, masks, gt));
    }
    let sets: Vec<TrainSet<'_>> = data
        .iter()
        .map(|(name, cloud, cams, masks, gt)| TrainSet {
            name: name.clone(),
            cloud,
            cameras: &cams.cameras,
            masks: masks.as_ref(),
            gt,
        })
        .collect();
    let sp = crate::common::spinner("projecting and training");
    let (model, report) = train_fp_model(&sets, &cfg, &names, tcfg.c, tcfg.min_share)
        .context("fitting the false-positive SVM")?;
    sp.finish_and_clear();
    let text = serde_json::to_string_pretty(&model)?;
    pointcloud::atomic::write_bytes(output, text.as_bytes())?;
    crate::say!(
        "trained the {}-feature SfM FP SVM ({}) on {} photo sets: {} detections, {} fruits; training accuracy {:.3} → {}",
        names.len(),
        names.join(", "),
        sets.len(),
        report.samples,
        report.fruits,
        report.train_accuracy,
        output.display()
    );
    common.emit(&json!({
        "command": "train",
        "mode": "sfm",
        "output": output,
        "features": names,
        "projection_variant": cfg.variant(),
        "report": report,
        "model": model,
    }))
}
