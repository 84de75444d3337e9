//! Training the false-positive SVM of the P7 projection (P7 §2.4, METHODS §4.5): samples are the
//! detections of [`crate::multiview::project_masks`] run **without** a false-positive model on
//! annotated photo sets; a detection is a fruit (keep, positive class) when more than
//! `min_share` (0.5) of its points lie inside one ground-truth box — the P7 rule "a detection
//! overlapping a GT box by > 50 %". The paper's model uses the 4 features `P, V, δ = V/P, Ψ`
//! ([`PAPER_FEATURES`]); the reference code's adds `max_score` and `mean_detections`
//! ([`crate::multiview::SFM_FEATURE_NAMES`]). Fit: `cluster::svm::train_linear_svm` (linear
//! C-SVM on standardised features, C = 0.35 as the reference code's `BoxConstraint`).

use crate::error::Result;
use crate::multiview::{ProjectResult, SfmFeatures};
use cluster::svm::{LinearModel, train_linear_svm};
use pointcloud::GtFruit;

/// The paper's 4 features: `P, V, δ = V/P, Ψ`.
pub const PAPER_FEATURES: [&str; 4] = ["P", "V", "V_per_P", "psi"];

/// The box constraint C of the reference code's SVMs (0.35).
pub const DEFAULT_C: f64 = 0.35;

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
