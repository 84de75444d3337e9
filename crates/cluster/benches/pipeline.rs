//! End-to-end cluster benchmark, fruitcloud and its peers side by side in one run
//! (`cargo bench -p cluster --bench pipeline`; `-- --quick` for a smaller run).
//!
//! 1. DBSCAN (ε 3 cm, min_samples 16) on a 1.5M-point *unfiltered* generated cloud: median of 5,
//!    peak extra heap (counting allocator) per point; SOR (k 20, α 0) on the same cloud;
//!    scikit-learn and Open3D on the same points (`benches/cluster/peers.py`).
//! 2. Reflectance threshold + SOR + DBSCAN + features + splitting (+ FP thresholds) on a 5M-point
//!    11-tree row: median of 5 (sphere fits off, they are beyond the thesis).
//! 3. K-means (k = 2, 3, 4) on a 500-point cluster (two touching apples; and, for comparison
//!    with earlier runs, the first 500 points of the row): median per call.
//!
//! Prints a table and writes `$CARGO_TARGET_DIR/cluster-bench.json` (default `target/`).

#[path = "scene/mod.rs"]
mod scene;

use cluster::dbscan::{DbscanConfig, dbscan};
use cluster::kmeans::kmeans;
use cluster::pipeline::{DetectConfig, detect};
use cluster::sor::{SorConfig, statistical_outlier_removal};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

struct Counting;
static CUR: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let c = CUR.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(c, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CUR.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut ts = Vec::new();
    let mut last = None;
    for _ in 0..reps {
        let t = Instant::now();
        let r = f();
        ts.push(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    (median(ts), last.expect("reps > 0"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    // `--only dbscan|sor|peers|row|kmeans` (repeatable) runs only those parts.
    let only: Vec<&str> = args
        .windows(2)
        .filter(|w| w[0] == "--only")
        .map(|w| w[1].as_str())
        .collect();
    let part = |name: &str| only.is_empty() || only.contains(&name);
    let threads = rayon::current_num_threads();
    let mut report = serde_json::Map::new();
    report.insert("threads".into(), threads.into());
    println!(
        "cluster benchmark — {threads} threads{}",
        if quick { " (quick)" } else { "" }
    );

    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    // 1. DBSCAN and SOR on an unfiltered cloud.
    let n1 = if quick { 300_000 } else { 1_500_000 };
    if part("dbscan") || part("sor") || part("peers") {
        let s1 = scene::generate(&scene::SceneConfig {
            trees: if quick { 1 } else { 3 },
            apples_per_tree: 130,
            apple_spacing: 0.0025,
            target_points: n1,
            seed: 7,
            both_sides: true,
            incidence_reflectance: false,
        });
        let pts = &s1.cloud.xyz;
        let mut t_db = f64::NAN;
        let mut t_sor = f64::NAN;
        if part("dbscan") {
            let cfg = DbscanConfig::default();
            let (t, labels) = time(7, || dbscan(pts, &cfg));
            t_db = t;
            let nclusters = labels.iter().copied().max().unwrap_or(-1) + 1;
            drop(labels);
            let before = CUR.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            let labels = dbscan(pts, &cfg);
            let peak_extra = PEAK.load(Ordering::Relaxed) - before;
            let bpp = peak_extra as f64 / pts.len() as f64;
            drop(labels);
            println!(
                "DBSCAN  {} pts: median {:.3} s, {} clusters, peak extra heap {:.1} B/pt (labels included)",
                pts.len(),
                t_db,
                nclusters,
                bpp
            );
            report.insert("dbscan_points".into(), pts.len().into());
            report.insert("dbscan_s".into(), t_db.into());
            report.insert("dbscan_clusters".into(), nclusters.into());
            report.insert("dbscan_bytes_per_point".into(), bpp.into());
        }
        if part("sor") {
            let sor = SorConfig::default();
            let (t, keep) = time(5, || statistical_outlier_removal(pts, &sor));
            t_sor = t;
            let kept = keep.iter().filter(|&&k| k).count();
            let before = CUR.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            drop(statistical_outlier_removal(pts, &sor));
            let bpp = (PEAK.load(Ordering::Relaxed) - before) as f64 / pts.len() as f64;
            println!(
                "SOR     {} pts: median {:.3} s, kept {}, peak extra heap {:.1} B/pt",
                pts.len(),
                t_sor,
                kept,
                bpp
            );
            report.insert("sor_s".into(), t_sor.into());
            report.insert("sor_kept".into(), kept.into());
            report.insert("sor_bytes_per_point".into(), bpp.into());
        }
        if part("peers") {
            // Peers on the same points, in the same run.
            let py = std::env::var_os("FRUITCLOUD_PYTHON")
                .map(std::path::PathBuf::from)
                .unwrap_or_else(|| root.join(".venv/bin/python"));
            let tmp =
                std::env::temp_dir().join(format!("fruitcloud-bench-{}.f32", std::process::id()));
            let bytes: Vec<u8> = pts.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
            std::fs::write(&tmp, bytes).expect("write points");
            let out = std::process::Command::new(&py)
                .arg(root.join("benches/cluster/peers.py"))
                .args([tmp.to_str().unwrap(), "0.03", "16", "20", "0"])
                .output();
            let _ = std::fs::remove_file(&tmp);
            match out {
                Ok(o) if o.status.success() => {
                    let v: serde_json::Value =
                        serde_json::from_slice(&o.stdout).unwrap_or_default();
                    for (name, key, ours) in [
                        ("scikit-learn DBSCAN", "sklearn_dbscan_s", t_db),
                        ("Open3D DBSCAN", "open3d_dbscan_s", t_db),
                        ("scikit-learn SOR", "sklearn_sor_s", t_sor),
                        ("Open3D SOR", "open3d_sor_s", t_sor),
                    ] {
                        if let Some(t) = v.get(key).and_then(|x| x.as_f64()) {
                            println!(
                                "  {name:<22} {t:>8.3} s   fruitcloud ×{:.1} faster",
                                t / ours
                            );
                        }
                    }
                    if let Some(e) = v.get("open3d_error") {
                        println!("  Open3D: {e}");
                    }
                    report.insert("peers".into(), v);
                }
                Ok(o) => println!("  peers failed: {}", String::from_utf8_lossy(&o.stderr)),
                Err(e) => println!("  peers not run ({}): {e}", py.display()),
            }
        }
    }

    // 2. The 5M-point row.
    let n2 = if quick { 1_000_000 } else { 5_000_000 };
    let s2 = scene::generate(&scene::SceneConfig {
        trees: if quick { 2 } else { 11 },
        apples_per_tree: 130,
        apple_spacing: 0.003,
        target_points: n2,
        seed: 9,
        both_sides: true,
        incidence_reflectance: true,
    });
    if part("row") {
        let dcfg = DetectConfig {
            fit_spheres: false,
            ..DetectConfig::default()
        };
        let (t_row, out) = time(5, || detect(&s2.cloud, &dcfg, None).expect("detect"));
        println!(
            "Row     {} pts ({} apples): threshold+SOR+DBSCAN+features+split+FP median {:.3} s",
            s2.cloud.len(),
            s2.gt.len(),
            t_row
        );
        for st in &out.summary.stages {
            println!(
                "  {:<16} {:>9} → {:>9}  {:.3} s",
                st.stage, st.n_in, st.n_out, st.seconds
            );
        }
        println!("  detections {}", out.detections.len());
        report.insert("row_points".into(), s2.cloud.len().into());
        report.insert("row_s".into(), t_row.into());
        report.insert(
            "row_summary".into(),
            serde_json::to_value(&out.summary).unwrap_or_default(),
        );
    }

    // 3. K-means on 500 points.
    if part("kmeans") {
        // A real splitting case: two touching apples (scene::apple_pair).
        let pair = scene::apple_pair();
        let scatter: Vec<[f64; 3]> = s2.cloud.xyz[..500]
            .iter()
            .map(|p| p.map(f64::from))
            .collect();
        for (name, cl) in [("apple pair", &pair), ("first 500 row points", &scatter)] {
            for k in 2..=4 {
                let reps = 2000;
                let mut ts = Vec::new();
                let mut iters = Vec::new();
                for r in 0..reps {
                    let t = Instant::now();
                    let m = kmeans(cl, k, r as u64);
                    ts.push(t.elapsed().as_secs_f64());
                    iters.push(m.iterations as f64);
                    std::hint::black_box(m);
                }
                let med = median(ts) * 1e6;
                let it = median(iters);
                println!("K-means 500 pts ({name}) k={k}: median {med:.1} µs, {it} iterations");
                let key = if name == "apple pair" {
                    "pair"
                } else {
                    "scatter"
                };
                report.insert(format!("kmeans500_{key}_k{k}_us"), med.into());
            }
        }
    }
    let path = std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
        .join("cluster-bench.json");
    let _ = std::fs::write(
        &path,
        serde_json::to_vec_pretty(&report).unwrap_or_default(),
    );
    println!("written {}", path.display());
}
