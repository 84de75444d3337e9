//! The P7 multi-view projection: 2D instance masks from many photos → 3D fruit detections on the
//! SfM cloud (P7 §2.4, METHODS §4 steps 3-6, reference code `main_SfM_3D_fruit_detection.m`).
//!
//! ## Per photo (independent, run in parallel)
//! 1. Every cloud point `x` is projected, `p_cam = R·x + t`, pixel = the camera model of
//!    [`crate::camera`] (COLMAP convention, pixel `(⌊u⌋, ⌊v⌋)`); points behind the camera
//!    (`z ≤ 0`) or outside the image are ignored (the reference code has no cheirality test).
//! 2. The points falling inside instance `m` of the photo's mask whose score passes
//!    `score_min` (paper 0.5, reference code 0.95; kept when `score ≥ score_min`) form the
//!    candidate `C_m`.
//! 3. Visibility — a mask also catches the points of fruit and leaves behind the visible fruit:
//!    - [`Visibility::NearestGroup`] (paper and code): DBSCAN of `C_m` (ε = 3 cm, 10 neighbours +
//!      the point → `min_samples` = 11, the code's `dbscan(x, 10, 0.03)`), keep the group with the
//!      smallest mean depth `z`. With a single group (or none) the reference code keeps every
//!      point, noise included (`keep_noise_single_group = true`); the paper keeps the group.
//!      With no group at all the paper drops the candidate; `keep_all_without_group` keeps its
//!      points instead (an option for sparse clouds; off in every preset).
//!    - [`Visibility::ZBuffer`]: a depth buffer of all cloud points on a grid of
//!      `zbuffer_cell_px` pixels; a point is visible when `z ≤ z_min(cell) + zbuffer_tolerance_m`.
//!    - [`Visibility::All`]: keep every point.
//!
//! ## Association (sequential, in photo order then instance order)
//! Each cloud point carries the id of the 3D detection it belongs to (0: none), the running mean
//! of the scores of the masks it fell in, and the number of those masks. For a candidate `C` and
//! each existing detection `D` sharing points with it, with `I = |C ∩ D|`:
//! - [`Association::Iou`] (paper): `I / |C ∪ D| > overlap_min` (0.5);
//! - [`Association::Either`] (reference code): `I/|C| > overlap_min` or `I/|D| > overlap_min`.
//!
//! No match → `C` becomes a new detection. Matches → they are unified into the oldest (lowest id)
//! and `C` joins it. Either way `C`'s points move to that detection (taking them from others, as
//! the reference code does) and their running mean score `s ← (s·n + score)/(n + 1)`, `n ← n + 1`.
//! The per-photo candidates are computed in parallel in batches and applied in photo order, so
//! the result is the sequential algorithm's, whatever the thread count.
//!
//! ### Fruit-size guards (the `transfer` preset, issue 18)
//! Intersection over either unifies one fruit over many photos, but a merged mask (two touching
//! fruit as one instance) then unifies or absorbs the neighbour. With `unify_max_distance_m > 0`
//! or `join_radius_m > 0` (both 0 in the paper and reference variants, which keep the rule
//! above exactly) the candidate joins the match it shares the most points with (the oldest on
//! ties); another match is unified into it only when their centroids are within
//! `unify_max_distance_m` (two partial views of one apple: a few cm; two touching apples: about
//! a diameter); points owned by a match not unified stay with it; with `join_radius_m` only the
//! candidate's points within that distance of the target's centroid join, and the rest (the
//! neighbour of a merged mask) start a new detection when there are `min_points` of them and
//! at least `join_min_share` of the points that joined (not the rim of a fruit larger than the
//! radius).
//! Centroids are running sums over the detections' points.
//!
//! ## Speed (benches/project)
//! Masks are read as run-length rows ([`crate::run_mask`], decoded from the PNG rows, never a
//! full-resolution image), and the ~20 DBSCAN calls per photo run single-threaded inside the
//! photo's task ([`crate::small_dbscan`], the same labels as `cluster::dbscan`); points are
//! grouped by label with a counting sort.
//!
//! ## Post-processing
//! Detections under `min_points` (10) points are dropped; detections over `split_above` (4000)
//! are split into `split_k` (2) by K-means (fixed seed; reference code `CC_split`). Features
//! ([`SfmFeatures`]): `P`, `V` (convex-hull volume, m³), `psi = 27·Π λn` (normalised singular
//! values of the centred points, as the code), `max_score`, `mean_detections`, `V_per_P`.
//! False positives: a [`cluster::svm::LinearModel`] on any of those names, keep when the decision
//! `((x − μ)/σ)·β + b > 0`; [`default_fp_model`] is the published 6-feature model (METHODS §4.5).
//! Those features depend on the cloud density, the photo resolution and spacing and the
//! segmenter's score calibration; the scale-free `view_share` does not: the candidates that
//! joined a detection over the photos whose image contains its centroid (in front of the
//! camera). A fruit is in the masks of a good share of the photos that frame it, a leaf patch
//! caught by one mask's border in one or two. `min_view_share > 0` drops detections under it
//! (the transfer preset: 0.1). [`run_warnings`] says when a run looks wrong and what to do.
//! A sphere is fitted per detection (`cluster::sphere::fit_sphere`) for fruit size.

use crate::camera::{Camera, model::MIN_DEPTH};
use crate::error::{Error, Location, Result};
use crate::mask::MaskSource;
use crate::small_dbscan::small_dbscan;
use cluster::dbscan::DbscanConfig;
use cluster::features::{Eigen, FeatureConfig, compute_features_with};
use cluster::svm::LinearModel;
use pointcloud::{Detection, PointCloud};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// How a candidate is matched with existing 3D detections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// Intersection over union > threshold (P7 paper).
    #[default]
    Iou,
    /// Intersection over either set > threshold (reference code).
    Either,
}

impl std::str::FromStr for Association {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "iou" => Ok(Association::Iou),
            "either" => Ok(Association::Either),
            o => Err(format!("association {o:?}: expected iou or either")),
        }
    }
}

/// Which points of a candidate count as seen by the photo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    /// The DBSCAN group nearest to the camera (paper and code).
    #[default]
    NearestGroup,
    /// A depth buffer of the whole cloud.
    ZBuffer,
    /// Every point inside the mask.
    All,
}

/// Parameters of the projection. `Default` = the P7 paper; [`ProjectConfig::reference`] = the
/// reference code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProjectConfig {
    /// Masks with a score below this are ignored (paper 0.5, reference code 0.95).
    pub score_min: f64,
    /// Association rule.
    pub association: Association,
    /// Overlap threshold of the association (strictly greater; 0.5).
    pub overlap_min: f64,
    /// Visibility rule.
    pub visibility: Visibility,
    /// DBSCAN radius ε [m] of the visibility rule (0.03).
    pub dbscan_eps: f64,
    /// DBSCAN points within ε for a core point, itself included (11 = the code's k = 10 + 1).
    pub dbscan_min_samples: usize,
    /// With a single DBSCAN group (or none), keep every point of the candidate, noise included
    /// (reference code: true; paper: false, keep the group; no group → candidate dropped).
    pub keep_noise_single_group: bool,
    /// With no DBSCAN group at all, keep every point of the candidate instead of dropping it
    /// (paper: false). On a sparse SfM cloud (a few cm between points) a fruit's points do not
    /// reach `dbscan_min_samples` within ε. Off in the transfer preset: on the suite's 20 mm
    /// cloud it kept more leaves than fruit.
    pub keep_all_without_group: bool,
    /// Z-buffer cell [pixels].
    pub zbuffer_cell_px: u32,
    /// Z-buffer depth tolerance [m].
    pub zbuffer_tolerance_m: f64,
    /// Detections with fewer points are dropped (10).
    pub min_points: u32,
    /// Detections with more points are split (4000).
    pub split_above: u32,
    /// Parts of a split (2).
    pub split_k: usize,
    /// K-means seed.
    pub kmeans_seed: u64,
    /// Fit a sphere to each detection (fruit size).
    pub fit_spheres: bool,
    /// Photos per parallel batch (0: 4 × threads). Does not change the result.
    pub batch: usize,
    /// Unify the detections one candidate matches only when their centroids are at most this
    /// far apart [m] (0: always, as the paper and the reference code). A fruit-size prior: two
    /// partial views of one apple have centroids a few cm apart, two touching apples about a
    /// diameter; the candidate then joins the detection it shares the most points with.
    pub unify_max_distance_m: f64,
    /// A candidate's points join a detection only within this distance of the detection's
    /// centroid [m] (0: all of them, as the paper and the code). The points left over (the second
    /// fruit of a merged mask) start a new detection when there are `min_points` of them.
    pub join_radius_m: f64,
    /// The points left over by `join_radius_m` start a new detection only when they are at
    /// least this share of the points that joined (0: whenever there are `min_points` of them).
    /// The neighbour of a merged mask brings a cap of its own, comparable to the fruit that
    /// joined; the rim of a fruit larger than the radius assumes brings a few percent.
    pub join_min_share: f64,
    /// Detections found in fewer than this share of the photos whose image contains their
    /// centroid are dropped as false positives (0: off; the share is the `view_share` feature).
    pub min_view_share: f64,
}

impl Default for ProjectConfig {
    /// The default preset's settings ([`DEFAULT_PRESET`], [`ProjectConfig::transfer`]): what
    /// `fruitcloud project` and the Python `project` run when no preset is named, and what a
    /// `[project]` config section is laid over.
    fn default() -> Self {
        ProjectConfig::transfer()
    }
}

impl ProjectConfig {
    /// The P7 paper's settings.
    pub fn paper() -> Self {
        ProjectConfig {
            score_min: 0.5,
            association: Association::Iou,
            overlap_min: 0.5,
            visibility: Visibility::NearestGroup,
            dbscan_eps: 0.03,
            dbscan_min_samples: 11,
            keep_noise_single_group: false,
            keep_all_without_group: false,
            zbuffer_cell_px: 8,
            zbuffer_tolerance_m: 0.03,
            min_points: 10,
            split_above: 4000,
            split_k: 2,
            kmeans_seed: 0,
            fit_spheres: true,
            batch: 0,
            unify_max_distance_m: 0.0,
            join_radius_m: 0.0,
            join_min_share: 0.0,
            min_view_share: 0.0,
        }
    }

    /// The reference code's settings: score ≥ 0.95, intersection over either, noise kept with a
    /// single DBSCAN group.
    pub fn reference() -> Self {
        ProjectConfig {
            score_min: 0.95,
            association: Association::Either,
            keep_noise_single_group: true,
            ..ProjectConfig::paper()
        }
    }

    /// The settings that transfer across photo sets (issue 18, `benches/project/transfer.sh`):
    /// score ≥ 0.5, intersection over either with the fruit-size guards on unification and
    /// joining, the nearest DBSCAN group (as the paper: noise dropped), and the scale-free
    /// view-share filter instead of an SVM fitted to one data set.
    pub fn transfer() -> Self {
        ProjectConfig {
            association: Association::Either,
            keep_noise_single_group: false,
            // Measured worse on the 20 mm cloud of transfer.sh (F1 0.672 vs 0.731), equal at 12 mm.
            keep_all_without_group: false,
            unify_max_distance_m: 0.05,
            join_radius_m: 0.06,
            // A 100 mm fruit's rim beyond the 6 cm radius: 1-2 % of its points (py/tests
            // test_project: 6 detections of 2 spheres without it). On five suite scenes
            // (transfer.sh base_s1/s2, seg_clean, seg_heavy, spacing044) the mean F1 is 0.855 at
            // 0, 0.854 at 0.05 and 0.850 at 0.2 (seg_heavy's half-hidden merged neighbours: 0.845,
            // 0.837, 0.820).
            join_min_share: 0.05,
            min_view_share: 0.1,
            ..ProjectConfig::paper()
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Invalid(m));
        if !(0.0..=1.0).contains(&self.overlap_min) {
            return bad(format!(
                "project.overlap_min must be in [0, 1], got {}",
                self.overlap_min
            ));
        }
        if !self.score_min.is_finite() {
            return bad(format!(
                "project.score_min must be finite, got {}",
                self.score_min
            ));
        }
        if !(self.dbscan_eps > 0.0 && self.dbscan_eps.is_finite()) || self.dbscan_min_samples == 0 {
            return bad(format!(
                "project.dbscan_eps must be > 0 and dbscan_min_samples ≥ 1, got {} and {}",
                self.dbscan_eps, self.dbscan_min_samples
            ));
        }
        if self.zbuffer_cell_px == 0
            || self.zbuffer_tolerance_m.is_nan()
            || self.zbuffer_tolerance_m < 0.0
        {
            return bad("project.zbuffer_cell_px must be ≥ 1 and zbuffer_tolerance_m ≥ 0".into());
        }
        for (name, v) in [
            ("unify_max_distance_m", self.unify_max_distance_m),
            ("join_radius_m", self.join_radius_m),
            ("join_min_share", self.join_min_share),
            ("min_view_share", self.min_view_share),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(format!("project.{name} must be finite and ≥ 0, got {v}"));
            }
        }
        if self.split_k < 2 {
            return bad(format!("project.split_k must be ≥ 2, got {}", self.split_k));
        }
        Ok(())
    }

    /// A short name of the variant for provenance strings.
    pub fn variant(&self) -> &'static str {
        // Settings that do not change the detections' points are ignored, and so is the
        // view-share filter (a false-positive stage, reported beside the variant).
        let norm = |c: &ProjectConfig| ProjectConfig {
            batch: 0,
            fit_spheres: true,
            min_view_share: 0.0,
            ..c.clone()
        };
        let me = norm(self);
        if me == norm(&ProjectConfig::paper()) {
            "paper"
        } else if me == norm(&ProjectConfig::reference()) {
            "reference"
        } else if me == norm(&ProjectConfig::transfer()) {
            "transfer"
        } else {
            "custom"
        }
    }
}

/// The preset `fruitcloud project`, `fruitcloud train --sfm` and the Python `project` run when
/// none is named: [`ProjectConfig::transfer`] (issue 18; `benches/project/transfer-results.md`).
pub const DEFAULT_PRESET: &str = "transfer";

/// The named presets, in the order the help text lists them.
pub const PRESETS: [&str; 3] = ["paper", "reference", "transfer"];

impl ProjectConfig {
    /// The settings of a named preset: `paper`, `reference` or `transfer`.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(ProjectConfig::paper()),
            "reference" => Ok(ProjectConfig::reference()),
            "transfer" => Ok(ProjectConfig::transfer()),
            o => Err(Error::Invalid(format!(
                "preset {o:?}: expected one of {}",
                PRESETS.join(", ")
            ))),
        }
    }
}

/// The false-positive stage a run uses, as `--fp-model` / the Python `fp_model` name it.
#[derive(Debug, Clone, PartialEq)]
pub enum FpChoice {
    /// The preset's own: the view-share filter with `transfer`, the published SVM with `paper`
    /// and `reference` (what a run without `--fp-model` does).
    PresetDefault,
    /// The view-share filter alone (`view-share`; the configuration's `min_view_share`).
    ViewShare,
    /// The published 6-feature SVM (`published`), [`default_fp_model`].
    Published,
    /// No false-positive stage (`none`).
    None,
    /// A [`LinearModel`] JSON file, e.g. one written by `fruitcloud train --sfm`.
    Model(std::path::PathBuf),
}

impl FpChoice {
    /// Parses `view-share`, `published`, `none` or a model path (`default`: the preset's own).
    pub fn parse(s: &str) -> Self {
        match s {
            "default" => FpChoice::PresetDefault,
            "view-share" => FpChoice::ViewShare,
            "published" => FpChoice::Published,
            "none" => FpChoice::None,
            p => FpChoice::Model(p.into()),
        }
    }

    /// What ran, for summaries: the preset's default named as such, or the name given.
    pub fn describe(&self, preset: &str, cfg: &ProjectConfig) -> String {
        match self {
            FpChoice::PresetDefault | FpChoice::ViewShare if preset == "transfer" => format!(
                "default of the transfer preset: view share ≥ {} (no SVM)",
                cfg.min_view_share
            ),
            FpChoice::PresetDefault => {
                "default of the paper and reference presets: the published 6-feature SVM".into()
            }
            FpChoice::ViewShare => "view-share".into(),
            FpChoice::Published => "published".into(),
            FpChoice::None => "none".into(),
            FpChoice::Model(p) => p.display().to_string(),
        }
    }

    /// Resolves the choice for `cfg` (the settings of `preset`, overrides included): the SVM to
    /// run, if any. A named SVM, model or `none` also turns the view-share filter off, so that
    /// what was named is what runs; the preset's default and `view-share` leave `cfg` as it is.
    pub fn resolve(&self, preset: &str, cfg: &mut ProjectConfig) -> Result<Option<LinearModel>> {
        let own_filter = preset == "transfer";
        match self {
            FpChoice::PresetDefault if own_filter => Ok(None),
            FpChoice::ViewShare => Ok(None),
            FpChoice::PresetDefault => Ok(Some(default_fp_model())),
            FpChoice::Published => {
                cfg.min_view_share = 0.0;
                Ok(Some(default_fp_model()))
            }
            FpChoice::None => {
                cfg.min_view_share = 0.0;
                Ok(None)
            }
            FpChoice::Model(p) => {
                cfg.min_view_share = 0.0;
                let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
                serde_json::from_str(&text).map(Some).map_err(|e| {
                    Error::format(
                        p,
                        Location::Line(e.line() as u64),
                        "a LinearModel JSON (fruitcloud train --sfm writes one)",
                        e.to_string(),
                    )
                })
            }
        }
    }
}

/// The published 6-feature false-positive SVM of the reference code (METHODS §4.5).
pub fn default_fp_model() -> LinearModel {
    serde_json::from_str(include_str!("models/p7_fp_svm6.json"))
        .expect("shipped model JSON is valid")
}

/// Names accepted by [`SfmFeatures::get`].
pub const SFM_FEATURE_NAMES: [&str; 6] =
    ["P", "V", "psi", "max_score", "mean_detections", "V_per_P"];

/// The features of a multi-view detection (METHODS §4.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct SfmFeatures {
    /// Number of points.
    pub p: f64,
    /// Convex-hull volume [m³].
    pub v: f64,
    /// Sphericity `27·λ1n·λ2n·λ3n` of the normalised singular values.
    pub psi: f64,
    /// Largest per-point running mean score.
    pub max_score: f64,
    /// Mean number of masks per point.
    pub mean_detections: f64,
    /// `V / P` [m³ per point].
    pub v_per_p: f64,
    /// Candidates that joined the detection over the photos whose image contains its centroid
    /// (in front of the camera): a scale-free multi-view consistency (issue 18). Not one of the
    /// published model's features.
    #[serde(default)]
    pub view_share: f64,
    /// Photos whose image contains the detection's centroid, in front of the camera.
    #[serde(default)]
    pub photos_seeing: f64,
}

impl SfmFeatures {
    /// The feature called `name` ([`SFM_FEATURE_NAMES`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "P" => self.p,
            "V" => self.v,
            "psi" => self.psi,
            "max_score" => self.max_score,
            "mean_detections" => self.mean_detections,
            "V_per_P" | "delta" => self.v_per_p,
            "view_share" => self.view_share,
            "photos_seeing" => self.photos_seeing,
            _ => return None,
        })
    }

    /// The features called `names` (an error names an unknown one).
    pub fn vector<S: AsRef<str>>(&self, names: &[S]) -> Result<Vec<f64>> {
        names
            .iter()
            .map(|n| {
                self.get(n.as_ref()).ok_or_else(|| {
                    Error::Invalid(format!(
                        "false-positive model uses feature {:?}; known: {}",
                        n.as_ref(),
                        SFM_FEATURE_NAMES.join(", ")
                    ))
                })
            })
            .collect()
    }
}

/// A photo that contributed nothing, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skipped {
    /// Image name or mask stem.
    pub image: String,
    /// Reason.
    pub reason: String,
}

/// Counts and skips of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProjectSummary {
    /// Cameras given.
    pub cameras: usize,
    /// Photos whose mask was projected.
    pub photos_used: usize,
    /// Cameras without a mask, mask files without a camera, masks of the wrong size.
    pub skipped: Vec<Skipped>,
    /// Cloud points with a non-finite coordinate (never projected).
    pub nonfinite_points: usize,
    /// Mask instances seen.
    pub instances: usize,
    /// Instances under the score threshold.
    pub instances_below_score: usize,
    /// Instances with no cloud point after visibility.
    pub instances_empty: usize,
    /// Candidates that started a new detection.
    pub new_detections: usize,
    /// Candidates merged into an existing detection.
    pub merged: usize,
    /// Detections unified because one candidate matched several.
    pub unified: usize,
    /// Detections dropped for having fewer than `min_points` points.
    pub dropped_small: usize,
    /// Detections split.
    pub split: usize,
    /// Detections before false-positive removal.
    pub before_fp: usize,
    /// Detections removed by the false-positive filter.
    pub fp_removed: usize,
    /// Final detections.
    pub detections: usize,
    /// What looks wrong with this run, each with what to do ([`run_warnings`]).
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// The outcome of [`project_masks`].
#[derive(Debug, Clone)]
pub struct ProjectResult {
    /// Final detections (ids 1.., point indices into the cloud).
    pub detections: Vec<Detection>,
    /// Their features, in the same order.
    pub features: Vec<SfmFeatures>,
    /// Detections removed as false positives, with their features (for inspection and training).
    pub removed: Vec<(Detection, SfmFeatures)>,
    /// Per point: running mean score of the masks it fell in (0 when none).
    pub point_score: Vec<f32>,
    /// Per point: number of masks it fell in.
    pub point_detections: Vec<u32>,
    /// Counts and skips.
    pub summary: ProjectSummary,
}

/// One candidate of one photo.
struct Candidate {
    score: f64,
    points: Vec<u32>,
}

struct PhotoOut {
    candidates: Vec<Candidate>,
    instances: usize,
    below: usize,
    empty: usize,
}

/// The candidates of one photo (steps 1-3 of the module docs).
fn photo_candidates(
    cam: &Camera,
    mask: &crate::run_mask::RunMask,
    cloud: &PointCloud,
    cfg: &ProjectConfig,
) -> PhotoOut {
    let scores = mask.score_table();
    let nlab = scores.len();
    let pass: Vec<bool> = scores.iter().map(|&s| s >= cfg.score_min).collect();
    let present = mask.present();
    let instances = present.len();
    let below = present.iter().filter(|&&l| !pass[l as usize]).count();
    // Camera in the cloud's offset frame: p_cam = R·off + (R·origin + t).
    let r = cam.rotation_matrix();
    let t = cam.camera_from_world.translation.vector;
    let o = cloud.origin;
    let tt = [
        r[0][0] * o[0] + r[0][1] * o[1] + r[0][2] * o[2] + t.x,
        r[1][0] * o[0] + r[1][1] * o[1] + r[1][2] * o[2] + t.y,
        r[2][0] * o[0] + r[2][1] * o[1] + r[2][2] * o[2] + t.z,
    ];
    let (w, h) = (cam.width, cam.height);
    let (wf, hf) = (w as f64, h as f64);
    let intr = &cam.intrinsics;
    let (a11, a12, a22, c1, c2) = intr.affine(w, h);
    let pinhole = matches!(
        intr.model,
        crate::CameraModel::SimplePinhole | crate::CameraModel::Pinhole
    );
    let zbuf = cfg.visibility == Visibility::ZBuffer;
    let cell = cfg.zbuffer_cell_px;
    let (gw, gh) = (w.div_ceil(cell), h.div_ceil(cell));
    let mut zmin = if zbuf {
        vec![f32::INFINITY; (gw * gh) as usize]
    } else {
        Vec::new()
    };
    // (label, point, depth, zbuffer cell)
    let mut hits: Vec<(u16, u32, f32, u32)> = Vec::new();
    for (i, p) in cloud.xyz.iter().enumerate() {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        let zc = r[2][0] * x + r[2][1] * y + r[2][2] * z + tt[2];
        if zc.is_nan() || zc <= MIN_DEPTH {
            continue;
        }
        let xc = r[0][0] * x + r[0][1] * y + r[0][2] * z + tt[0];
        let yc = r[1][0] * x + r[1][1] * y + r[1][2] * z + tt[1];
        let n = [xc / zc, yc / zc];
        let d = if pinhole { n } else { intr.distort(n) };
        let u = a11 * d[0] + a12 * d[1] + c1;
        let v = a22 * d[1] + c2;
        if !(u >= 0.0 && v >= 0.0 && u < wf && v < hf) {
            continue;
        }
        let (col, row) = (u as u32, v as u32);
        let lab = mask.get(col, row);
        let c = if zbuf {
            let c = (row / cell) * gw + col / cell;
            let zm = &mut zmin[c as usize];
            *zm = zm.min(zc as f32);
            c
        } else {
            0
        };
        if lab != 0 && (lab as usize) < nlab && pass[lab as usize] {
            hits.push((lab, i as u32, zc as f32, c));
        }
    }
    if zbuf {
        let tol = cfg.zbuffer_tolerance_m as f32;
        hits.retain(|&(_, _, z, c)| z <= zmin[c as usize] + tol);
    }
    // Group by label, point order kept within a label (a counting sort: labels are dense).
    let hits = {
        let mut start = vec![0usize; nlab + 1];
        for h in &hits {
            start[h.0 as usize + 1] += 1;
        }
        let mut acc = 0;
        for s in start.iter_mut() {
            acc += *s;
            *s = acc;
        }
        let mut sorted = vec![(0u16, 0u32, 0f32, 0u32); hits.len()];
        for h in hits {
            let s = &mut start[h.0 as usize];
            sorted[*s] = h;
            *s += 1;
        }
        sorted
    };
    let mut candidates = Vec::new();
    let mut empty = present.iter().filter(|&&l| pass[l as usize]).count();
    let mut k = 0;
    while k < hits.len() {
        let lab = hits[k].0;
        let mut e = k;
        while e < hits.len() && hits[e].0 == lab {
            e += 1;
        }
        let group = &hits[k..e];
        k = e;
        let points: Vec<u32> = match cfg.visibility {
            Visibility::NearestGroup => nearest_group(group, cloud, cfg),
            _ => group.iter().map(|h| h.1).collect(),
        };
        if !points.is_empty() {
            empty -= 1;
            candidates.push(Candidate {
                score: scores[lab as usize],
                points,
            });
        }
    }
    PhotoOut {
        candidates,
        instances,
        below,
        empty,
    }
}

/// DBSCAN of a candidate; the group with the smallest mean depth.
fn nearest_group(
    group: &[(u16, u32, f32, u32)],
    cloud: &PointCloud,
    cfg: &ProjectConfig,
) -> Vec<u32> {
    let first = cloud.xyz[group[0].1 as usize];
    let pts: Vec<[f32; 3]> = group
        .iter()
        .map(|h| {
            let p = cloud.xyz[h.1 as usize];
            [p[0] - first[0], p[1] - first[1], p[2] - first[2]]
        })
        .collect();
    let labels = small_dbscan(
        &pts,
        &DbscanConfig {
            eps: cfg.dbscan_eps,
            min_samples: cfg.dbscan_min_samples,
        },
    );
    let ngroups = labels.iter().copied().max().unwrap_or(-1) + 1;
    if (ngroups <= 1 && cfg.keep_noise_single_group) || (ngroups == 0 && cfg.keep_all_without_group)
    {
        return group.iter().map(|h| h.1).collect();
    }
    if ngroups == 0 {
        return Vec::new();
    }
    let mut sum = vec![0.0f64; ngroups as usize];
    let mut cnt = vec![0usize; ngroups as usize];
    for (h, &l) in group.iter().zip(&labels) {
        if l >= 0 {
            sum[l as usize] += h.2 as f64;
            cnt[l as usize] += 1;
        }
    }
    let mut best = 0;
    for g in 1..ngroups as usize {
        if sum[g] / (cnt[g] as f64) < sum[best] / (cnt[best] as f64) {
            best = g;
        }
    }
    group
        .iter()
        .zip(&labels)
        .filter(|(_, l)| **l == best as i32)
        .map(|(h, _)| h.1)
        .collect()
}

/// The sequential association state (module docs, "Association").
struct Assoc {
    class: Vec<u32>,
    score: Vec<f64>,
    ndet: Vec<u32>,
    size: Vec<u64>,
    members: Vec<Vec<u32>>,
    views: Vec<u32>,
    alive: Vec<bool>,
    /// Per detection: sum of its points' offsets (kept only with the fruit-size guards).
    sum: Vec<[f64; 3]>,
}

impl Assoc {
    fn new(n: usize) -> Self {
        Assoc {
            class: vec![0; n],
            score: vec![0.0; n],
            ndet: vec![0; n],
            size: vec![0],
            members: vec![Vec::new()],
            views: vec![0],
            alive: vec![false],
            sum: vec![[0.0; 3]],
        }
    }

    fn new_detection(&mut self, s: &mut ProjectSummary) -> u32 {
        self.size.push(0);
        self.members.push(Vec::new());
        self.views.push(0);
        self.alive.push(true);
        self.sum.push([0.0; 3]);
        s.new_detections += 1;
        (self.size.len() - 1) as u32
    }

    fn centroid(&self, j: u32) -> [f64; 3] {
        let (m, n) = (self.sum[j as usize], self.size[j as usize].max(1) as f64);
        [m[0] / n, m[1] / n, m[2] / n]
    }

    /// Moves point `p` (offset `x`) to detection `to`.
    fn take(&mut self, p: u32, to: u32, x: [f64; 3]) {
        let pi = p as usize;
        let old = self.class[pi];
        if old == to {
            return;
        }
        if old > 0 {
            self.size[old as usize] -= 1;
            (0..3).for_each(|a| self.sum[old as usize][a] -= x[a]);
        }
        self.class[pi] = to;
        self.size[to as usize] += 1;
        (0..3).for_each(|a| self.sum[to as usize][a] += x[a]);
        self.members[to as usize].push(p);
    }

    fn unify(&mut self, u: u32, j: u32, s: &mut ProjectSummary) {
        s.unified += 1;
        let m = std::mem::take(&mut self.members[j as usize]);
        for &p in &m {
            if self.class[p as usize] == j {
                self.class[p as usize] = u;
                self.members[u as usize].push(p);
            }
        }
        self.size[u as usize] += self.size[j as usize];
        self.size[j as usize] = 0;
        let sj = std::mem::take(&mut self.sum[j as usize]);
        (0..3).for_each(|a| self.sum[u as usize][a] += sj[a]);
        self.views[u as usize] += self.views[j as usize];
        self.alive[j as usize] = false;
    }

    fn compact(&mut self, t: u32) {
        let t = t as usize;
        if self.members[t].len() as u64 > 4 * self.size[t] + 64 {
            let class = &self.class;
            self.members[t].retain(|&p| class[p as usize] == t as u32);
            self.members[t].sort_unstable();
            self.members[t].dedup();
        }
    }

    /// The association with the fruit-size guards (`unify_max_distance_m`, `join_radius_m`).
    fn apply_guarded(
        &mut self,
        c: &Candidate,
        cloud: &PointCloud,
        cfg: &ProjectConfig,
        s: &mut ProjectSummary,
    ) {
        let pos = |p: u32| {
            let q = cloud.xyz[p as usize];
            [q[0] as f64, q[1] as f64, q[2] as f64]
        };
        let n = c.points.len() as f64;
        let mut cls: Vec<u32> = c
            .points
            .iter()
            .map(|&p| self.class[p as usize])
            .filter(|&k| k > 0)
            .collect();
        cls.sort_unstable();
        // (intersection, id) of the matches.
        let mut matches: Vec<(usize, u32)> = Vec::new();
        let mut i = 0;
        while i < cls.len() {
            let j = cls[i];
            let mut e = i;
            while e < cls.len() && cls[e] == j {
                e += 1;
            }
            let inter = e - i;
            i = e;
            let d = self.size[j as usize] as f64;
            let f = inter as f64;
            let ok = match cfg.association {
                Association::Iou => f / (n + d - f) > cfg.overlap_min,
                Association::Either => f / n > cfg.overlap_min || f / d > cfg.overlap_min,
            };
            if ok {
                matches.push((inter, j));
            }
        }
        // The target: the match sharing the most points (the oldest on ties).
        matches.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        let target = match matches.first() {
            None => self.new_detection(s),
            Some(&(_, u)) => {
                s.merged += 1;
                let cu = self.centroid(u);
                let lim = cfg.unify_max_distance_m;
                for &(_, j) in &matches[1..] {
                    let cj = self.centroid(j);
                    let d2: f64 = (0..3).map(|a| (cu[a] - cj[a]).powi(2)).sum();
                    if lim == 0.0 || d2 <= lim * lim {
                        self.unify(u, j, s);
                    }
                }
                u
            }
        };
        self.views[target as usize] += 1;
        // Points kept by the other (not unified) matches stay with them; with a join radius,
        // points far from the target's centroid are left over.
        let others: Vec<u32> = matches
            .iter()
            .map(|m| m.1)
            .filter(|&j| j != target && self.alive[j as usize])
            .collect();
        let fresh = self.size[target as usize] == 0;
        let ct = self.centroid(target);
        let r2 = cfg.join_radius_m * cfg.join_radius_m;
        let mut left = Vec::new();
        for &p in &c.points {
            let pi = p as usize;
            let k = self.ndet[pi] as f64;
            self.score[pi] = (self.score[pi] * k + c.score) / (k + 1.0);
            self.ndet[pi] += 1;
            if others.contains(&self.class[pi]) {
                continue;
            }
            let x = pos(p);
            if !fresh && r2 > 0.0 && (0..3).map(|a| (x[a] - ct[a]).powi(2)).sum::<f64>() > r2 {
                left.push(p);
                continue;
            }
            self.take(p, target, x);
        }
        let joined = c.points.len() - left.len();
        self.compact(target);
        if left.len() as u32 >= cfg.min_points.max(1)
            && left.len() as f64 >= cfg.join_min_share * joined as f64
        {
            let t = self.new_detection(s);
            self.views[t as usize] += 1;
            for p in left {
                self.take(p, t, pos(p));
            }
        }
    }

    fn apply(&mut self, c: &Candidate, cfg: &ProjectConfig, s: &mut ProjectSummary) {
        let n = c.points.len() as f64;
        let mut cls: Vec<u32> = c
            .points
            .iter()
            .map(|&p| self.class[p as usize])
            .filter(|&k| k > 0)
            .collect();
        cls.sort_unstable();
        let mut matches = Vec::new();
        let mut i = 0;
        while i < cls.len() {
            let j = cls[i];
            let mut e = i;
            while e < cls.len() && cls[e] == j {
                e += 1;
            }
            let inter = (e - i) as f64;
            i = e;
            let d = self.size[j as usize] as f64;
            let ok = match cfg.association {
                Association::Iou => inter / (n + d - inter) > cfg.overlap_min,
                Association::Either => inter / n > cfg.overlap_min || inter / d > cfg.overlap_min,
            };
            if ok {
                matches.push(j);
            }
        }
        let target = match matches.first() {
            None => {
                self.size.push(0);
                self.members.push(Vec::new());
                self.views.push(0);
                self.alive.push(true);
                s.new_detections += 1;
                (self.size.len() - 1) as u32
            }
            Some(&u) => {
                s.merged += 1;
                for &j in &matches[1..] {
                    s.unified += 1;
                    let m = std::mem::take(&mut self.members[j as usize]);
                    for &p in &m {
                        if self.class[p as usize] == j {
                            self.class[p as usize] = u;
                            self.members[u as usize].push(p);
                        }
                    }
                    self.size[u as usize] += self.size[j as usize];
                    self.size[j as usize] = 0;
                    self.views[u as usize] += self.views[j as usize];
                    self.alive[j as usize] = false;
                }
                u
            }
        };
        self.views[target as usize] += 1;
        for &p in &c.points {
            let pi = p as usize;
            let old = self.class[pi];
            if old != target {
                if old > 0 {
                    self.size[old as usize] -= 1;
                }
                self.class[pi] = target;
                self.size[target as usize] += 1;
                self.members[target as usize].push(p);
            }
            let k = self.ndet[pi] as f64;
            self.score[pi] = (self.score[pi] * k + c.score) / (k + 1.0);
            self.ndet[pi] += 1;
        }
        // Compact member lists that have accumulated many stale entries.
        let t = target as usize;
        if self.members[t].len() as u64 > 4 * self.size[t] + 64 {
            let class = &self.class;
            self.members[t].retain(|&p| class[p as usize] == target);
            self.members[t].sort_unstable();
            self.members[t].dedup();
        }
    }
}

/// Projects the masks of every camera onto `cloud` and returns the 3D detections (module docs).
/// `fp_model`: `None` keeps every detection. `progress` is called with the number of photos done.
pub fn project_masks(
    cloud: &PointCloud,
    cameras: &[Camera],
    masks: &dyn MaskSource,
    cfg: &ProjectConfig,
    fp_model: Option<&LinearModel>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<ProjectResult> {
    cfg.validate()?;
    if let Some(m) = fp_model {
        m.validate()?;
        SfmFeatures::default().vector(&m.feature_names)?;
    }
    let mut summary = ProjectSummary {
        cameras: cameras.len(),
        ..Default::default()
    };
    summary.nonfinite_points = cloud
        .xyz
        .iter()
        .filter(|p| !p.iter().all(|v| v.is_finite()))
        .count();
    // Masks without a camera.
    let cam_stems: BTreeSet<&str> = cameras.iter().map(|c| c.stem()).collect();
    for s in masks.stems() {
        if !cam_stems.contains(s.as_str()) {
            summary.skipped.push(Skipped {
                image: s,
                reason: "mask without a camera".into(),
            });
        }
    }
    let threads = rayon::current_num_threads().max(1);
    let batch = if cfg.batch == 0 {
        4 * threads
    } else {
        cfg.batch
    };
    let mut assoc = Assoc::new(cloud.len());
    let mut used: Vec<&Camera> = Vec::new();
    let mut done = 0;
    for chunk in cameras.chunks(batch) {
        let outs: Vec<Result<std::result::Result<PhotoOut, String>>> = chunk
            .par_iter()
            .map(|cam| {
                let mask = match masks.load_runs(cam.stem(), cam.width, cam.height) {
                    Ok(Some(m)) => m,
                    Ok(None) => return Ok(Err("camera without a mask".to_string())),
                    Err(Error::Invalid(msg)) => return Ok(Err(msg)),
                    Err(e) => return Err(e),
                };
                Ok(Ok(photo_candidates(cam, &mask, cloud, cfg)))
            })
            .collect();
        for (cam, out) in chunk.iter().zip(outs) {
            match out? {
                Err(reason) => summary.skipped.push(Skipped {
                    image: cam.image_name.clone(),
                    reason,
                }),
                Ok(po) => {
                    used.push(cam);
                    summary.photos_used += 1;
                    summary.instances += po.instances;
                    summary.instances_below_score += po.below;
                    summary.instances_empty += po.empty;
                    let guarded = cfg.unify_max_distance_m > 0.0 || cfg.join_radius_m > 0.0;
                    for c in &po.candidates {
                        if guarded {
                            assoc.apply_guarded(c, cloud, cfg, &mut summary);
                        } else {
                            assoc.apply(c, cfg, &mut summary);
                        }
                    }
                }
            }
        }
        done += chunk.len();
        progress(done);
    }
    finish(cloud, &used, assoc, cfg, fp_model, summary)
}

fn finish(
    cloud: &PointCloud,
    cameras: &[&Camera],
    assoc: Assoc,
    cfg: &ProjectConfig,
    fp_model: Option<&LinearModel>,
    mut summary: ProjectSummary,
) -> Result<ProjectResult> {
    // Point lists of the surviving detections, in creation order.
    let mut groups: Vec<(u32, Vec<u32>)> = Vec::new();
    for id in 1..assoc.size.len() {
        if !assoc.alive[id] || assoc.size[id] == 0 {
            continue;
        }
        let mut m: Vec<u32> = assoc.members[id]
            .iter()
            .copied()
            .filter(|&p| assoc.class[p as usize] == id as u32)
            .collect();
        m.sort_unstable();
        m.dedup();
        debug_assert_eq!(m.len() as u64, assoc.size[id]);
        groups.push((assoc.views[id], m));
    }
    let mut kept: Vec<(u32, Vec<u32>)> = Vec::new();
    for (views, m) in groups {
        if (m.len() as u32) < cfg.min_points {
            summary.dropped_small += 1;
            continue;
        }
        if m.len() as u32 > cfg.split_above {
            summary.split += 1;
            let pts: Vec<[f64; 3]> = m.iter().map(|&i| cloud.position(i as usize)).collect();
            let km = cluster::kmeans::kmeans(&pts, cfg.split_k, cfg.kmeans_seed);
            for part in 0..cfg.split_k as u32 {
                let sub: Vec<u32> = m
                    .iter()
                    .zip(&km.labels)
                    .filter(|(_, l)| **l == part)
                    .map(|(p, _)| *p)
                    .collect();
                if !sub.is_empty() {
                    kept.push((views, sub));
                }
            }
        } else {
            kept.push((views, m));
        }
    }
    summary.before_fp = kept.len();
    let provenance = format!("sfm:p7-{}", cfg.variant());
    let built: Vec<(Detection, SfmFeatures)> = kept
        .into_par_iter()
        .map(|(views, m)| {
            let pts: Vec<[f64; 3]> = m.iter().map(|&i| cloud.position(i as usize)).collect();
            let f = compute_features_with(
                &pts,
                &[],
                &FeatureConfig {
                    eigen: Eigen::SingularValues,
                    ..FeatureConfig::default()
                },
            );
            let scores: Vec<f64> = m.iter().map(|&i| assoc.score[i as usize]).collect();
            let nd: f64 = m
                .iter()
                .map(|&i| assoc.ndet[i as usize] as f64)
                .sum::<f64>()
                / m.len() as f64;
            let mut d = Detection::from_points(0, m, |i| cloud.position(i as usize));
            let seen_by = cameras
                .iter()
                .filter(|c| c.project(d.centroid).is_some_and(|px| c.contains(px)))
                .count();
            let sf = SfmFeatures {
                p: d.point_indices.len() as f64,
                v: f.v,
                psi: f.psi,
                max_score: scores.iter().copied().fold(0.0, f64::max),
                mean_detections: nd,
                v_per_p: f.v / d.point_indices.len() as f64,
                view_share: views as f64 / seen_by.max(1) as f64,
                photos_seeing: seen_by as f64,
            };
            d.score = scores.iter().sum::<f64>() / scores.len() as f64;
            d.n_views = views;
            d.provenance = provenance.clone();
            if cfg.fit_spheres {
                d.sphere = cluster::sphere::fit_sphere(&pts);
            }
            (d, sf)
        })
        .collect();
    let mut detections = Vec::new();
    let mut features = Vec::new();
    let mut removed = Vec::new();
    for (d, f) in built {
        let keep = match fp_model {
            None => true,
            Some(m) => m.decision(&f.vector(&m.feature_names)?) > 0.0,
        } && f.view_share >= cfg.min_view_share;
        if keep {
            detections.push(d);
            features.push(f);
        } else {
            removed.push((d, f));
        }
    }
    summary.fp_removed = removed.len();
    summary.warnings = run_warnings(&summary, &detections, &features, &removed, fp_model);
    for (k, d) in detections.iter_mut().enumerate() {
        d.id = k as u32 + 1;
    }
    summary.detections = detections.len();
    Ok(ProjectResult {
        detections,
        features,
        removed,
        point_score: assoc.score.iter().map(|&s| s as f32).collect(),
        point_detections: assoc.ndet,
        summary,
    })
}

/// Share of the candidates whose standardised feature `|(x − μ)/σ|` exceeds this for a warning
/// that the features fall outside the model's training range.
const OUT_OF_RANGE_Z: f64 = 3.0;

/// The warnings of a run (issue 18), each saying what to do:
/// - the false-positive filter removed more than half of the candidates;
/// - for more than half of the candidates a model feature lies more than
///   [`OUT_OF_RANGE_Z`] training standard deviations from the training mean;
/// - the median candidate lies in the image of fewer than [`MIN_MEDIAN_PHOTOS`] photos;
/// - most of the final detections joined a single photo's mask (median `n_views` ≤ 1).
pub fn run_warnings(
    summary: &ProjectSummary,
    detections: &[Detection],
    kept: &[SfmFeatures],
    removed: &[(Detection, SfmFeatures)],
    fp_model: Option<&LinearModel>,
) -> Vec<String> {
    let mut w = Vec::new();
    let all: Vec<&SfmFeatures> = kept.iter().chain(removed.iter().map(|r| &r.1)).collect();
    let n = summary.before_fp;
    if fp_model.is_some() && n > 0 && 2 * summary.fp_removed > n {
        w.push(format!(
            "the false-positive filter removed {} of {} detections (more than half): its model was \
             fitted to another photo set (point counts, volumes and scores depend on the cloud \
             density, the photo resolution and the segmenter); run with `--fp-model none` or \
             `--preset transfer`, or fit a model to this data with `fruitcloud train --sfm` on a \
             few annotated trees",
            summary.fp_removed, n
        ));
    }
    if let Some(m) = fp_model.filter(|_| !all.is_empty()) {
        let mut out = Vec::new();
        for (k, name) in m.feature_names.iter().enumerate() {
            let (mu, sd) = (m.mean[k], m.std[k]);
            let far = all
                .iter()
                .filter(|f| {
                    f.get(name)
                        .is_some_and(|x| ((x - mu) / sd).abs() > OUT_OF_RANGE_Z || x.is_nan())
                })
                .count();
            if 2 * far > all.len() {
                out.push(format!("{name} ({far} of {})", all.len()));
            }
        }
        if !out.is_empty() {
            w.push(format!(
                "features outside the false-positive model's training range (more than {OUT_OF_RANGE_Z} \
                 training standard deviations from its mean): {}; the model's decisions mean little \
                 here: fit one to this data with `fruitcloud train --sfm` on a few annotated trees, \
                 or run with `--fp-model none`",
                out.join(", ")
            ));
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    if let Some(med) = median(all.iter().map(|f| f.photos_seeing).collect())
        && med < MIN_MEDIAN_PHOTOS
    {
        w.push(format!(
            "few photos see most candidates: the median candidate lies in the image of {med} of \
             the {} photos used; the multi-view association and the view share need more: take \
             photos closer together (≤ 0.22 m apart, several pitches) or check that the cameras \
             and the masks belong to the same photos",
            summary.photos_used
        ));
    }
    let views: Vec<f64> = detections.iter().map(|d| d.n_views as f64).collect();
    if let Some(med) = median(views)
        && med <= 1.0
        && summary.photos_used > 1
    {
        w.push(
            "most detections joined a single photo's mask: the association leaves one fruit as \
             many detections (IoU rarely reaches its threshold across views); run with \
             `--preset transfer` (or `--association either`)"
                .into(),
        );
    }
    w
}

/// A median of fewer photos seeing each candidate than this triggers the "few photos" warning.
const MIN_MEDIAN_PHOTOS: f64 = 5.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_by_name_and_the_default() {
        for name in PRESETS {
            assert_eq!(ProjectConfig::preset(name).unwrap().variant(), name);
        }
        assert_eq!(
            ProjectConfig::default(),
            ProjectConfig::preset(DEFAULT_PRESET).unwrap()
        );
        assert_eq!(ProjectConfig::paper().min_view_share, 0.0);
        let e = ProjectConfig::preset("p7").unwrap_err().to_string();
        assert!(
            e.contains("\"p7\"") && e.contains("paper, reference, transfer"),
            "{e}"
        );
    }

    #[test]
    fn fp_choice_follows_the_preset_and_turns_the_view_share_filter_off_when_replaced() {
        let published = default_fp_model();
        // The transfer preset's own stage is the view-share filter; the others' the SVM.
        let mut t = ProjectConfig::transfer();
        assert_eq!(
            FpChoice::parse("default")
                .resolve("transfer", &mut t)
                .unwrap(),
            None
        );
        assert_eq!(t.min_view_share, ProjectConfig::transfer().min_view_share);
        let mut p = ProjectConfig::paper();
        let m = FpChoice::PresetDefault.resolve("paper", &mut p).unwrap();
        assert_eq!(m.as_ref(), Some(&published));
        // A named SVM or `none` is what runs: the filter goes off.
        for (name, model) in [("published", Some(&published)), ("none", None)] {
            let mut t = ProjectConfig::transfer();
            let m = FpChoice::parse(name).resolve("transfer", &mut t).unwrap();
            assert_eq!(m.as_ref(), model, "{name}");
            assert_eq!(t.min_view_share, 0.0, "{name}");
        }
        let mut t = ProjectConfig::transfer();
        assert_eq!(
            FpChoice::parse("view-share")
                .resolve("transfer", &mut t)
                .unwrap(),
            None
        );
        assert_eq!(t.min_view_share, 0.1);
        assert!(
            FpChoice::PresetDefault
                .describe("transfer", &t)
                .contains("view share ≥ 0.1")
        );
    }

    #[test]
    fn fp_model_file_errors_name_the_file_and_line() {
        let d = std::env::temp_dir().join(format!("fc-fp-model-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let bad = d.join("bad.json");
        std::fs::write(&bad, "{\n  \"weights\": [1,\n").unwrap();
        let mut c = ProjectConfig::paper();
        let e = FpChoice::parse(bad.to_str().unwrap())
            .resolve("paper", &mut c)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.json") && e.contains("line") && e.contains("LinearModel"),
            "{e}"
        );
        let missing = d.join("absent.json");
        let e = FpChoice::Model(missing.clone())
            .resolve("paper", &mut c)
            .unwrap_err();
        assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("absent.json"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
