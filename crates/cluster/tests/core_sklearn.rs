//! DBSCAN against scikit-learn (the oracle): identical core sets, identical partition of the
//! core points, identical noise sets, on generated clouds and edge cases. The f32 inputs are
//! handed to scikit-learn as the same values widened to float64; its KD-tree compares
//! `Σ(Δ²) ≤ ε²` exactly like we do.

#[path = "../benches/scene/mod.rs"]
mod scene;
#[path = "../../../tests/support/mod.rs"]
mod support;

use cluster::dbscan::{DbscanConfig, dbscan_full};
use std::collections::HashMap;

const SCRIPT: &str = r#"
import sys, numpy as np
from sklearn.cluster import DBSCAN
pts = np.fromfile(sys.argv[1], dtype='<f4').reshape(-1, 3).astype(np.float64)
eps, ms = float(sys.argv[2]), int(sys.argv[3])
db = DBSCAN(eps=eps, min_samples=ms, algorithm='kd_tree', leaf_size=30).fit(pts)
core = np.zeros(len(pts), dtype=np.int32); core[db.core_sample_indices_] = 1
np.stack([db.labels_.astype(np.int32), core], axis=1).astype('<i4').tofile(sys.argv[4])
"#;

fn oracle(py: &std::path::Path, pts: &[[f32; 3]], cfg: &DbscanConfig) -> (Vec<i32>, Vec<bool>) {
    let dir = tempfile::tempdir().unwrap();
    let inp = dir.path().join("pts.f32");
    let out = dir.path().join("labels.i32");
    let bytes: Vec<u8> = pts.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&inp, bytes).unwrap();
    support::run_python(
        py,
        SCRIPT,
        &[
            inp.to_str().unwrap(),
            &format!("{:.17}", cfg.eps),
            &cfg.min_samples.to_string(),
            out.to_str().unwrap(),
        ],
    );
    let raw = std::fs::read(&out).unwrap();
    let v: Vec<i32> = raw
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (
        v.chunks(2).map(|c| c[0]).collect(),
        v.chunks(2).map(|c| c[1] == 1).collect(),
    )
}

/// Asserts the DBSCAN equivalence; returns the number of clusters.
fn check(py: &std::path::Path, pts: &[[f32; 3]], cfg: &DbscanConfig, what: &str) -> usize {
    let ours = dbscan_full(pts, cfg);
    let (sk_labels, sk_core) = oracle(py, pts, cfg);
    assert_eq!(ours.core.len(), sk_core.len());
    let diff: Vec<usize> = (0..pts.len())
        .filter(|&i| ours.core[i] != sk_core[i])
        .collect();
    assert!(
        diff.is_empty(),
        "{what}: {} core flags differ, first {:?}",
        diff.len(),
        &diff[..diff.len().min(5)]
    );
    // Same noise set (a non-core point is border iff within eps of a core point).
    for (i, (a, b)) in ours.labels.iter().zip(&sk_labels).enumerate() {
        assert_eq!(*a < 0, *b < 0, "{what}: noise flag of point {i}");
    }
    // Bijection between cluster labels on core points.
    let mut a2b: HashMap<i32, i32> = HashMap::new();
    let mut b2a: HashMap<i32, i32> = HashMap::new();
    for i in (0..pts.len()).filter(|&i| sk_core[i]) {
        let (a, b) = (ours.labels[i], sk_labels[i]);
        assert_eq!(
            *a2b.entry(a).or_insert(b),
            b,
            "{what}: our cluster {a} spans two sklearn clusters"
        );
        assert_eq!(
            *b2a.entry(b).or_insert(a),
            a,
            "{what}: sklearn cluster {b} spans two of ours"
        );
    }
    let n_sk = sk_labels
        .iter()
        .copied()
        .max()
        .map_or(0, |m| (m + 1) as usize);
    assert_eq!(ours.stats.clusters, n_sk, "{what}: cluster count");
    n_sk
}

fn scene_points(target: usize, spacing: f64, seed: u64) -> Vec<[f32; 3]> {
    let trees = (target / 60_000).clamp(1, 11);
    let s = scene::generate(&scene::SceneConfig {
        trees,
        apples_per_tree: 40,
        apple_spacing: spacing,
        target_points: target,
        seed,
        both_sides: true,
        incidence_reflectance: false,
    });
    s.cloud.xyz
}

#[test]
fn dbscan_equals_sklearn_on_generated_clouds() {
    let Some(py) = support::peer_python(&["sklearn", "numpy"]) else {
        return;
    };
    let cfg = DbscanConfig::default();
    for (n, spacing, seed) in [(10_000, 0.004, 1), (60_000, 0.005, 2), (200_000, 0.006, 3)] {
        let pts = scene_points(n, spacing, seed);
        let k = check(&py, &pts, &cfg, &format!("scene {n}"));
        assert!(k > 10, "scene {n}: only {k} clusters");
    }
    // Another eps / min_samples pair on the 60k scene.
    let pts = scene_points(60_000, 0.005, 4);
    check(
        &py,
        &pts,
        &DbscanConfig {
            eps: 0.012,
            min_samples: 5,
        },
        "eps 1.2 cm ms 5",
    );
}

/// The benchmark's 1.5M-point unfiltered cloud (~1 min with scikit-learn; run with
/// `cargo test --release -p cluster --test core_sklearn -- --ignored`).
#[test]
#[ignore = "1.5M points, scikit-learn takes about a minute"]
fn dbscan_equals_sklearn_on_the_benchmark_cloud() {
    let Some(py) = support::peer_python(&["sklearn", "numpy"]) else {
        return;
    };
    let s = scene::generate(&scene::SceneConfig {
        trees: 3,
        apples_per_tree: 130,
        apple_spacing: 0.0025,
        target_points: 1_500_000,
        seed: 7,
        both_sides: true,
        incidence_reflectance: false,
    });
    let k = check(
        &py,
        &s.cloud.xyz,
        &DbscanConfig::default(),
        "benchmark 1.5M",
    );
    assert!(k > 100, "only {k} clusters");
}

#[test]
fn dbscan_equals_sklearn_on_edge_cases() {
    let Some(py) = support::peer_python(&["sklearn", "numpy"]) else {
        return;
    };
    let cfg = DbscanConfig {
        eps: 0.03,
        min_samples: 3,
    };
    // Points exactly eps apart (as f32) on a lattice line and grid: distance ties at ε.
    let line: Vec<[f32; 3]> = (0..40).map(|i| [i as f32 * 0.03, 0.0, 0.0]).collect();
    check(&py, &line, &cfg, "line at eps");
    let grid: Vec<[f32; 3]> = (0..400)
        .map(|i| {
            [
                (i % 20) as f32 * 0.03 + 100.0,
                (i / 20) as f32 * 0.03 - 50.0,
                2.0,
            ]
        })
        .collect();
    check(&py, &grid, &cfg, "grid at eps, far from the origin");
    // Exactly representable: 0.25 spacing, eps 0.25.
    let exact: Vec<[f32; 3]> = (0..30)
        .map(|i| [i as f32 * 0.25, (i % 3) as f32 * 0.25, 0.0])
        .collect();
    check(
        &py,
        &exact,
        &DbscanConfig {
            eps: 0.25,
            min_samples: 3,
        },
        "exact eps",
    );
    // Duplicates: 20 copies of 3 points plus isolated duplicates pairs.
    let mut dup = Vec::new();
    for _ in 0..20 {
        dup.extend([[0.0f32, 0.0, 0.0], [0.01, 0.0, 0.0], [5.0, 5.0, 5.0]]);
    }
    dup.extend([[9.0f32, 9.0, 9.0], [9.0, 9.0, 9.0]]);
    check(&py, &dup, &cfg, "duplicates");
    // All noise.
    let noise: Vec<[f32; 3]> = (0..200)
        .map(|i| [i as f32, (i * 7 % 13) as f32, 0.0])
        .collect();
    assert_eq!(check(&py, &noise, &cfg, "all noise"), 0);
    // One cluster.
    let one: Vec<[f32; 3]> = (0..1000)
        .map(|i| {
            [
                (i % 10) as f32 * 0.01,
                (i / 10 % 10) as f32 * 0.01,
                (i / 100) as f32 * 0.01,
            ]
        })
        .collect();
    assert_eq!(check(&py, &one, &cfg, "one cluster"), 1);
    // min_samples = 1: every point is core.
    check(
        &py,
        &noise[..50],
        &DbscanConfig {
            eps: 0.5,
            min_samples: 1,
        },
        "min_samples 1",
    );
}
