//! Training the false-positive SVM of the P7 projection (P7 §2.4, METHODS §4.5): samples are the
//! detections of [`crate::multiview::project_masks`] run **without** a false-positive model on
//! annotated photo sets; a detection is a fruit (keep, positive class) when more than
//! `min_share` (0.5) of its points lie inside one ground-truth box — the P7 rule "a detection
//! overlapping a GT box by > 50 %". The paper's model uses the 4 features `P, V, δ = V/P, Ψ`
//! ([`PAPER_FEATURES`]); the reference code's adds `max_score` and `mean_detections`
//! ([`crate::multiview::SFM_FEATURE_NAMES`]). Fit: `cluster::svm::train_linear_svm` (linear
//! C-SVM on standardised features, C = 0.35 as the reference code's `BoxConstraint`).

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::mask::MaskSource;
use crate::multiview::{
    ProjectConfig, ProjectResult, SFM_FEATURE_NAMES, SfmFeatures, project_masks,
};
use cluster::svm::{LinearModel, train_linear_svm};
use pointcloud::{GtFruit, PointCloud};
use serde::{Deserialize, Serialize};

/// The paper's 4 features: `P, V, δ = V/P, Ψ`.
pub const PAPER_FEATURES: [&str; 4] = ["P", "V", "V_per_P", "psi"];

/// The box constraint C of the reference code's SVMs (0.35).
pub const DEFAULT_C: f64 = 0.35;

/// Settings of `fruitcloud train --sfm` (config section `[train_sfm]`): `Default` = the paper's
/// 4-feature SVM, C = 0.35, a detection is a fruit when more than half its points lie in one box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FpTrainConfig {
    /// Feature set ([`feature_set`]): `paper` (4), `reference` (6) or a comma-separated list.
    pub features: String,
    /// Box constraint C.
    pub c: f64,
    /// Share of a detection's points in one ground-truth box above which it is a fruit.
    pub min_share: f64,
}

impl Default for FpTrainConfig {
    fn default() -> Self {
        FpTrainConfig {
            features: "paper".into(),
            c: DEFAULT_C,
            min_share: 0.5,
        }
    }
}

/// Labelled samples: features and "is a fruit".
#[derive(Debug, Clone, Default)]
pub struct FpSamples {
    /// Features per detection.
    pub features: Vec<SfmFeatures>,
    /// True for a fruit (more than `min_share` of its points in one box).
    pub fruit: Vec<bool>,
}

impl FpSamples {
    /// Adds the detections of one projection run (made without a false-positive model; removed
    /// detections are included too when a model was used).
    pub fn add(
        &mut self,
        result: &ProjectResult,
        position: impl Fn(u32) -> [f64; 3],
        gt: &[GtFruit],
        min_share: f64,
    ) {
        let all = result
            .detections
            .iter()
            .zip(&result.features)
            .chain(result.removed.iter().map(|x| (&x.0, &x.1)));
        for (d, f) in all {
            let n = d.point_indices.len().max(1) as f64;
            let best = gt
                .iter()
                .map(|g| {
                    d.point_indices
                        .iter()
                        .filter(|&&i| g.contains(position(i)))
                        .count()
                })
                .max()
                .unwrap_or(0);
            self.features.push(*f);
            self.fruit.push(best as f64 / n > min_share);
        }
    }

    /// Fits the linear SVM on the features called `names` with box constraint `c`.
    pub fn train<S: AsRef<str>>(&self, names: &[S], c: f64) -> Result<LinearModel> {
        let names: Vec<String> = names.iter().map(|s| s.as_ref().to_string()).collect();
        let x = self
            .features
            .iter()
            .map(|f| f.vector(&names))
            .collect::<Result<Vec<_>>>()?;
        train_linear_svm(
            &x,
            &self.fruit,
            &names,
            c,
            "fruit (keep) vs false positive, P7 multi-view detections",
        )
        .map_err(crate::Error::from)
    }
}

/// One annotated photo set for [`train_fp_model`]: the SfM cloud, its cameras, the masks and the
/// ground-truth boxes (same frame as the cloud).
pub struct TrainSet<'a> {
    /// Name for the provenance (e.g. the cloud's path).
    pub name: String,
    /// The SfM cloud.
    pub cloud: &'a PointCloud,
    /// Its cameras.
    pub cameras: &'a [Camera],
    /// The photos' masks.
    pub masks: &'a dyn MaskSource,
    /// Ground-truth fruit boxes.
    pub gt: &'a [GtFruit],
}

/// What [`train_fp_model`] saw, per set and in total.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FpTrainReport {
    /// Per set: name, detections (samples), fruits among them.
    pub sets: Vec<FpTrainSetReport>,
    /// Samples over all sets.
    pub samples: usize,
    /// Fruit (keep) samples over all sets.
    pub fruits: usize,
    /// Training accuracy of the fitted model.
    pub train_accuracy: f64,
}

/// One set's line of [`FpTrainReport`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FpTrainSetReport {
    /// The set's name.
    pub name: String,
    /// Detections of the projection run without a false-positive model.
    pub samples: usize,
    /// Those that are a fruit.
    pub fruits: usize,
    /// Ground-truth fruits of the set.
    pub gt_fruits: usize,
}

/// Feature names of a named feature set: `paper` (4: [`PAPER_FEATURES`]) or `reference`
/// (6: [`crate::multiview::SFM_FEATURE_NAMES`], the reference code's order); otherwise a
/// comma-separated list of names from [`crate::multiview::SFM_FEATURE_NAMES`].
pub fn feature_set(name: &str) -> Result<Vec<String>> {
    let names: Vec<String> = match name {
        "paper" | "4" => PAPER_FEATURES.iter().map(|s| s.to_string()).collect(),
        "reference" | "6" => SFM_FEATURE_NAMES.iter().map(|s| s.to_string()).collect(),
        list => list.split(',').map(|s| s.trim().to_string()).collect(),
    };
    SfmFeatures::default().vector(&names)?;
    if names.is_empty() || names.iter().any(String::is_empty) {
        return Err(Error::Invalid(format!(
            "feature set {name:?}: expected paper, reference or a comma-separated list of {}",
            SFM_FEATURE_NAMES.join(", ")
        )));
    }
    Ok(names)
}

/// Fits the false-positive SVM of the P7 projection from annotated photo sets: runs
/// [`project_masks`] with `cfg` and no model on each set, labels every detection with
/// [`FpSamples::add`] (`min_share` of its points in one box), fits a linear SVM with box
/// constraint `c` on `features`, and records the sets, the projection settings and the label rule
/// in the model's provenance. Sets are projected one after the other (each in parallel inside),
/// so the model does not depend on the thread count.
pub fn train_fp_model(
    sets: &[TrainSet<'_>],
    cfg: &ProjectConfig,
    features: &[String],
    c: f64,
    min_share: f64,
) -> Result<(LinearModel, FpTrainReport)> {
    if sets.is_empty() {
        return Err(Error::Invalid(
            "training the false-positive SVM needs at least one annotated photo set".into(),
        ));
    }
    if !(0.0..1.0).contains(&min_share) {
        return Err(Error::Invalid(format!(
            "min_share must be in [0, 1), got {min_share}"
        )));
    }
    let mut samples = FpSamples::default();
    let mut report = FpTrainReport::default();
    for s in sets {
        let r = project_masks(s.cloud, s.cameras, s.masks, cfg, None, &|_| {})?;
        let before = (
            samples.features.len(),
            samples.fruit.iter().filter(|&&f| f).count(),
        );
        samples.add(&r, |i| s.cloud.position(i as usize), s.gt, min_share);
        let fruits = samples.fruit.iter().filter(|&&f| f).count() - before.1;
        report.sets.push(FpTrainSetReport {
            name: s.name.clone(),
            samples: samples.features.len() - before.0,
            fruits,
            gt_fruits: s.gt.len(),
        });
    }
    report.samples = samples.features.len();
    report.fruits = samples.fruit.iter().filter(|&&f| f).count();
    if report.fruits == 0 || report.fruits == report.samples {
        return Err(Error::Invalid(format!(
            "{} detections of which {} are fruit: the SVM needs both classes (check that the \
             ground truth is in the cloud's frame)",
            report.samples, report.fruits
        )));
    }
    let mut model = samples.train(features, c)?;
    report.train_accuracy = model.provenance.train_accuracy;
    model.provenance.notes = serde_json::json!({
        "method": "P7 §2.4 false-positive SVM (METHODS §4.5), trained by fruitcloud",
        "label_rule": format!("fruit when more than {min_share} of a detection's points lie in one ground-truth box"),
        "projection": cfg,
        "projection_variant": cfg.variant(),
        "sets": report.sets,
        "decision": "keep when ((x - mean)/std)·beta + bias > 0",
    });
    Ok((model, report))
}
