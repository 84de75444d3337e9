//! Which P4 false-positive rule removes which parts: `cargo run -p cluster --example fp_parts --
//! CLOUD.las GT_DIR [p4|transfer]` runs the preset without its false-positive stage, scores every
//! part against the annotations (P4: IoD ≥ 0.5 and a link = positive) and prints, for the fruit
//! and the false parts, how many each P4 rule (Ψ < 0.46, R̄ < 65.25 %, V > 1e-3 m³) would drop
//! and the quartiles of their features. A calibration aid for the simulator's clutter
//! (benches/cluster/fp-calibration.md).

use cluster::eval::EvalConfig;
use cluster::fp::FpMethod;
use cluster::pipeline::Preset;
use pointcloud::Detection;
use std::path::PathBuf;

fn quart(mut v: Vec<f64>) -> String {
    if v.is_empty() {
        return "-".into();
    }
    v.sort_by(f64::total_cmp);
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    format!("{:.3}/{:.3}/{:.3}", q(0.25), q(0.5), q(0.75))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cloud = PathBuf::from(&args[0]);
    let gt = pointcloud::gt::read_annotations(std::path::Path::new(&args[1])).expect("gt");
    let preset: Preset = args
        .get(2)
        .map_or("p4", String::as_str)
        .parse()
        .expect("preset");
    let mut cfg = preset.config();
    cfg.fp.method = FpMethod::None;
    cfg.fit_spheres = false;
    let (pre, out) =
        cluster::stream::detect_files(&[cloud], &cfg, None, 65536, |_| {}).expect("detect");
    let dets: Vec<Detection> = out
        .parts
        .iter()
        .enumerate()
        .map(|(i, p)| Detection::from_points(i as u32 + 1, p.indices.clone(), |_| [0.0; 3]))
        .collect();
    let ev = cluster::stream::evaluate(&pre, &dets, &gt, &EvalConfig::default()).expect("eval");
    let p4 = cluster::fp::FpConfig::default();
    for positive in [true, false] {
        let sel: Vec<_> = out
            .parts
            .iter()
            .zip(&ev.per_detection)
            .filter(|(_, m)| m.p4_positive == positive)
            .map(|(p, m)| (&p.features, m.iod))
            .collect();
        let n = sel.len();
        let psi = sel.iter().filter(|(f, _)| f.psi < p4.psi_min).count();
        let rm = sel.iter().filter(|(f, _)| f.r_mean < p4.r_mean_min).count();
        let v = sel.iter().filter(|(f, _)| f.v > p4.v_max).count();
        let any = sel
            .iter()
            .filter(|(f, _)| f.psi < p4.psi_min || f.r_mean < p4.r_mean_min || f.v > p4.v_max)
            .count();
        println!(
            "{}: {n} parts; P4 drops {any} (Ψ {psi}, R̄ {rm}, V {v}); Ψ {} R̄ {} V·1e4 {} P {} IoD {}",
            if positive { "fruit" } else { "false" },
            quart(sel.iter().map(|(f, _)| f.psi).collect()),
            quart(sel.iter().map(|(f, _)| f.r_mean).collect()),
            quart(sel.iter().map(|(f, _)| f.v * 1e4).collect()),
            quart(sel.iter().map(|(f, _)| f.p).collect()),
            quart(sel.iter().map(|(_, i)| *i).collect()),
        );
    }
    if std::env::var_os("FP_PARTS_DETAIL").is_some() {
        for (p, m) in out.parts.iter().zip(&ev.per_detection) {
            let f = &p.features;
            if m.p4_positive && f.psi < p4.psi_min {
                println!(
                    "  low-Ψ fruit: P {:>4} λ {:.3} {:.3} {:.3} ext {:.3} {:.3} {:.3} R̄ {:.1} IoD {:.2} linked {}",
                    f.p,
                    f.lambda[0],
                    f.lambda[1],
                    f.lambda[2],
                    f.extent[0],
                    f.extent[1],
                    f.extent[2],
                    f.r_mean,
                    m.iod,
                    m.linked.len()
                );
            }
        }
    }
    println!(
        "Success_L {:.3} FDR_L {:.3} (fp none)",
        ev.metrics.success_l, ev.metrics.fdr_l
    );
}
