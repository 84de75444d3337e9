//! Evaluation of the P7 projection variants on synthetic photo sets (project::scene) with and
//! without injected segmenter errors: DR/R/P/FPR/MDR/F1 against the spheres' boxes, and P
//! before/after the false-positive filter. The paper's 4-feature SVM is trained on a separate
//! scene (other seed) with the same errors; the reference code's 6-feature SVM is the published
//! one. Prints a Markdown table.
//!
//! `cargo run --release -p project --example project_eval`

use cluster::eval::{EvalConfig, evaluate};
use project::fp_train::{DEFAULT_C, FpSamples, PAPER_FEATURES};
use project::mask::MemoryMasks;
use project::multiview::{ProjectConfig, ProjectResult, default_fp_model, project_masks};
use project::scene::{self, Scene, SceneConfig, SegmenterErrors};

fn scene_cfg(seed: u64) -> SceneConfig {
    SceneConfig {
        nx: 12,
        nz: 4,
        n_cameras: 15,
        width: 640,
        height: 480,
        seed,
        ..SceneConfig::default()
    }
}

fn masks(s: &Scene, e: Option<&SegmenterErrors>) -> MemoryMasks {
    let ms = match e {
        Some(e) => s.render_masks_with_errors(e),
        None => s
            .cameras
            .iter()
            .map(|c| {
                let mut m = s.render_mask(c, &|_| true);
                for k in 0..s.spheres.len() {
                    m.scores.insert(k as u16 + 1, 1.0);
                }
                m
            })
            .collect(),
    };
    MemoryMasks {
        masks: s
            .cameras
            .iter()
            .zip(ms)
            .map(|(c, m)| (c.stem().to_string(), m))
            .collect(),
    }
}

fn run(
    s: &Scene,
    m: &MemoryMasks,
    cfg: &ProjectConfig,
    fp: Option<&cluster::svm::LinearModel>,
) -> ProjectResult {
    project_masks(&s.cloud, &s.cameras, m, cfg, fp, &|_| {}).unwrap()
}

fn main() {
    let test = scene::build(&scene_cfg(7)).unwrap();
    let train = scene::build(&scene_cfg(21)).unwrap();
    let errs = SegmenterErrors::default();
    let gt = test.ground_truth();
    let ecfg = EvalConfig::default();
    println!(
        "test scene: {} spheres, {} cameras {}×{}, {} points; errors: {:?}\n",
        test.spheres.len(),
        test.cameras.len(),
        test.cameras[0].width,
        test.cameras[0].height,
        test.cloud.len(),
        errs
    );
    println!(
        "| masks | variant | FP filter | D before FP | P before FP | D | DR | R | P | FPR | MDR | F1 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (mname, e) in [("perfect", None), ("injected errors", Some(&errs))] {
        let m = masks(&test, e);
        // The paper's 4-feature SVM, trained on the other scene with the same masks kind.
        let mtrain = masks(
            &train,
            e.map(|x| SegmenterErrors {
                seed: x.seed + 1,
                ..*x
            })
            .as_ref(),
        );
        let mut samples = FpSamples::default();
        for cfg in [ProjectConfig::paper(), ProjectConfig::reference()] {
            let r = run(&train, &mtrain, &cfg, None);
            samples.add(
                &r,
                |i| train.cloud.position(i as usize),
                &train.ground_truth(),
                0.5,
            );
        }
        let svm4 = samples.train(&PAPER_FEATURES, DEFAULT_C).ok();
        let svm6 = default_fp_model();
        let variants = vec![
            (
                "paper (IoU, score ≥ 0.5)",
                ProjectConfig::paper(),
                "none",
                None,
            ),
            (
                "paper (IoU, score ≥ 0.5)",
                ProjectConfig::paper(),
                "4-feature SVM (trained)",
                svm4.as_ref(),
            ),
            (
                "reference (either, score ≥ 0.95)",
                ProjectConfig::reference(),
                "none",
                None,
            ),
            (
                "reference (either, score ≥ 0.95)",
                ProjectConfig::reference(),
                "6-feature SVM (published)",
                Some(&svm6),
            ),
        ];
        for (vname, cfg, fname, fp) in variants {
            if fname.starts_with("4-feature") && fp.is_none() {
                println!(
                    "| {mname} | {vname} | {fname}: training failed (one class only) | | | | | | | | | |"
                );
                continue;
            }
            let r = run(&test, &m, &cfg, fp);
            let met = evaluate(
                |i| test.cloud.position(i as usize),
                &r.detections,
                &gt,
                &ecfg,
            );
            let mut all = r.detections.clone();
            all.extend(r.removed.iter().map(|(d, _)| d.clone()));
            let before = evaluate(|i| test.cloud.position(i as usize), &all, &gt, &ecfg);
            println!(
                "| {mname} | {vname} | {fname} | {} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                all.len(),
                before.precision,
                r.detections.len(),
                met.dr,
                met.recall,
                met.precision,
                met.fpr,
                met.mdr,
                met.f1
            );
        }
    }
}
