//! Runs the P7 projection on a benchmark scene written by `project_bench_scene` and prints one
//! JSON line (timing, counts). `cargo run --release -p project --example project_bench_run -- DIR [N_PHOTOS]`

use project::multiview::{ProjectConfig, default_fp_model, project_masks};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(&args[1]);
    let t0 = std::time::Instant::now();
    let masks = project::mask::PngDir::open(&dir.join("masks")).unwrap();
    let mut cams = project::camera::colmap::read(&dir.join("sparse"))
        .unwrap()
        .cameras;
    if let Some(n) = args.get(2) {
        cams.truncate(n.parse().unwrap());
    }
    let cloud = pointcloud::io::read(&dir.join("cloud.npy"), None).unwrap();
    let fp = default_fp_model();
    let mut cfg = ProjectConfig::paper();
    if std::env::var_os("BENCH_VIS_ALL").is_some() {
        cfg.visibility = project::multiview::Visibility::All;
    }
    let r = project_masks(&cloud, &cams, &masks, &cfg, Some(&fp), &|_| {}).unwrap();
    println!(
        "{}",
        serde_json::json!({"impl": "rust", "threads": rayon::current_num_threads(), "photos": cams.len(), "points": cloud.len(),
            "seconds": t0.elapsed().as_secs_f64(), "before_fp": r.summary.before_fp, "detections": r.detections.len(), "summary": r.summary})
    );
}
