//! Sphere fit (fruit size): accuracy on noisy partial spheres by visible share, robustness to
//! outliers, degenerate inputs.

use cluster::sphere::{
    NoiseModel, RobustLoss, SphereConfig, fit_sphere, fit_sphere_with, visible_share,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `n` points uniformly on the cap of half-angle `theta` around +x of a sphere (centre `c`,
/// radius `r`), with Gaussian radial-and-tangential noise of `sigma` per axis. The cap's area
/// share is `(1 − cos θ) / 2`.
fn cap(
    rng: &mut ChaCha8Rng,
    c: [f64; 3],
    r: f64,
    theta: f64,
    n: usize,
    sigma: f64,
) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            let cz = 1.0 - rng.random::<f64>() * (1.0 - theta.cos());
            let s = (1.0 - cz * cz).max(0.0).sqrt();
            let phi = rng.random::<f64>() * std::f64::consts::TAU;
            let d = [cz, s * phi.cos(), s * phi.sin()];
            [0, 1, 2].map(|k| c[k] + r * d[k] + sigma * gauss(rng))
        })
        .collect()
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

/// The plain robust fit (no diameter prior).
fn free() -> SphereConfig {
    SphereConfig {
        prior_diameter_m: None,
        ..Default::default()
    }
}

/// Diameter error [m] statistics (median |Δd|, p90 |Δd|, median visible share, failures,
/// median signed Δd) of `trials` fits with `cfg` at cap share `share`; radii 35-45 mm.
fn errors_with(
    cfg: &SphereConfig,
    share: f64,
    noise: f64,
    trials: usize,
    seed: u64,
) -> (f64, f64, f64, usize, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let theta = (1.0 - 2.0 * share).acos();
    let mut errs = Vec::new();
    let mut vis = Vec::new();
    let mut failed = 0;
    for _ in 0..trials {
        let r = 0.035 + 0.01 * rng.random::<f64>();
        let c = [rng.random::<f64>(), 2.0 + rng.random::<f64>(), 1.5];
        let pts = cap(&mut rng, c, r, theta, 200, noise);
        match fit_sphere_with(&pts, cfg) {
            Some(f) => {
                errs.push(f.diameter - 2.0 * r);
                vis.push(f.visible_share);
            }
            None => failed += 1,
        }
    }
    let signed = percentile(&mut errs.clone(), 0.5);
    let mut abs: Vec<f64> = errs.iter().map(|e| e.abs()).collect();
    let med = percentile(&mut abs.clone(), 0.5);
    let p90 = percentile(&mut abs, 0.9);
    let vmed = percentile(&mut vis, 0.5);
    (med, p90, vmed, failed, signed)
}

/// [`errors_with`] of the plain robust fit, without the signed median.
fn errors(share: f64, noise: f64, trials: usize, seed: u64) -> (f64, f64, f64, usize) {
    let (m, p, v, f, _) = errors_with(&free(), share, noise, trials, seed);
    (m, p, v, f)
}

#[test]
fn exact_sphere_is_recovered() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pts = cap(
        &mut rng,
        [10.0, -3.0, 2.0],
        0.04,
        std::f64::consts::PI,
        500,
        0.0,
    );
    let f = fit_sphere_with(&pts, &free()).unwrap();
    assert!((f.diameter - 0.08).abs() < 1e-9, "{f:?}");
    for (a, b) in f.center.iter().zip([10.0, -3.0, 2.0]) {
        assert!((a - b).abs() < 1e-9);
    }
    assert!(f.residual < 1e-9);
    assert!(
        f.visible_share > 0.8,
        "500 points over 256 cells: {}",
        f.visible_share
    );
    assert!(f.visible_share <= 1.0);
    // A hemisphere, noise-free, still exact.
    let pts = cap(
        &mut rng,
        [0.0; 3],
        0.04,
        std::f64::consts::FRAC_PI_2,
        300,
        0.0,
    );
    let f = fit_sphere_with(&pts, &free()).unwrap();
    assert!((f.diameter - 0.08).abs() < 1e-9);
    assert!((f.visible_share - 0.5).abs() < 0.08, "{}", f.visible_share);
}

#[test]
fn noisy_partial_spheres_error_grows_as_share_drops() {
    // 5 mm noise per axis, 200 points, apple radius 35–45 mm.
    let mut last_med = 0.0;
    let mut rows = Vec::new();
    for (k, share) in [1.0, 0.5, 0.3].into_iter().enumerate() {
        let (med, p90, vis, failed) = errors(share, 0.005, 60, 10 + k as u64);
        rows.push((share, med, p90, vis, failed));
        assert!(
            med >= last_med * 0.8,
            "error should grow as the share drops: {rows:?}"
        );
        last_med = med;
    }
    eprintln!("share, median |Δd| [m], p90 [m], median visible_share, failed: {rows:?}");
    // Full sphere: the diameter is known to about a millimetre.
    assert!(rows[0].1 < 0.002 && rows[0].2 < 0.004, "{rows:?}");
    // Hemisphere: within a few millimetres.
    assert!(rows[1].1 < 0.003 && rows[1].2 < 0.006, "{rows:?}");
    // Estimated visible share orders the cases correctly.
    assert!(rows[0].3 > rows[1].3 && rows[1].3 > rows[2].3, "{rows:?}");
}

#[test]
#[ignore = "report numbers: cargo test -p cluster --release --test eval_sphere -- --ignored --nocapture"]
fn report_diameter_error_by_visible_share() {
    println!("fit    share  median_mm  p90_mm  signed_mm  est_share  failed/200");
    for (name, cfg) in [("free", free()), ("prior", SphereConfig::default())] {
        for (k, share) in [1.0, 0.8, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05]
            .into_iter()
            .enumerate()
        {
            let (med, p90, vis, failed, signed) =
                errors_with(&cfg, share, 0.005, 200, 100 + k as u64);
            println!(
                "{name:5}  {share:5.2}  {:9.2}  {:6.2}  {:+9.2}  {vis:9.3}  {failed}",
                med * 1e3,
                p90 * 1e3,
                signed * 1e3
            );
        }
    }
}

#[test]
fn diameter_prior_removes_the_small_cap_bias_and_yields_to_the_data() {
    // Small caps (share 0.1: half-angle 37°) under 5 mm noise: the free fit is biased and
    // spread; the prior (75 ± 12 mm, truth 70-90 mm) brings the median error down.
    let prior = SphereConfig::default();
    assert!(
        prior.prior_diameter_m.is_some(),
        "the prior is on by default"
    );
    let (fm, fp90, _, ff, fs) = errors_with(&free(), 0.1, 0.005, 200, 21);
    let (pm, pp90, _, pf, ps) = errors_with(&prior, 0.1, 0.005, 200, 21);
    eprintln!(
        "share 0.1: free median {fm:.4} p90 {fp90:.4} signed {fs:+.4} failed {ff}; \
         prior median {pm:.4} p90 {pp90:.4} signed {ps:+.4} failed {pf}"
    );
    assert!(pm < 0.6 * fm, "prior {pm} vs free {fm}");
    assert!(pp90 < fp90, "prior p90 {pp90} vs free {fp90}");
    assert!(ps.abs() < 0.006, "prior signed median {ps}");
    assert!(pf <= ff, "the prior should not lose fits: {pf} vs {ff}");
    // A full sphere far from the prior (60 mm against 75 ± 12): the points win.
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let pts = cap(&mut rng, [0.0; 3], 0.03, std::f64::consts::PI, 300, 0.002);
    let f = fit_sphere_with(&pts, &prior).unwrap();
    assert!((f.diameter - 0.06).abs() < 0.0015, "{f:?}");
    // Noise-free full sphere: the prior moves it by less than a micrometre.
    let pts = cap(&mut rng, [1.0; 3], 0.03, std::f64::consts::PI, 300, 0.0);
    let f = fit_sphere_with(&pts, &prior).unwrap();
    assert!((f.diameter - 0.06).abs() < 1e-6, "{f:?}");
}

/// Like [`cap`], but the noise is range noise along the view axis −x (a scanner on the +x side
/// looking at the cap around +x), `sigma` [m].
fn cap_range_noise(
    rng: &mut ChaCha8Rng,
    c: [f64; 3],
    r: f64,
    theta: f64,
    n: usize,
    sigma: f64,
) -> Vec<[f64; 3]> {
    cap(rng, c, r, theta, n, 0.0)
        .into_iter()
        .map(|mut p| {
            p[0] += sigma * gauss(rng);
            p
        })
        .collect()
}

/// Median signed and median absolute diameter error [m] of `cfg` on range-noise caps.
fn range_noise_errors(cfg: &SphereConfig, theta: f64, seed: u64) -> (f64, f64, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut errs = Vec::new();
    let mut failed = 0;
    for _ in 0..150 {
        let r = 0.035 + 0.01 * rng.random::<f64>();
        let c = [rng.random::<f64>(), 2.0 + rng.random::<f64>(), 1.5];
        let pts = cap_range_noise(&mut rng, c, r, theta, 140, 0.005);
        match fit_sphere_with(&pts, cfg) {
            Some(f) => errs.push(f.diameter - 2.0 * r),
            None => failed += 1,
        }
    }
    let signed = percentile(&mut errs.clone(), 0.5);
    let mut abs: Vec<f64> = errs.iter().map(|e| e.abs()).collect();
    (signed, percentile(&mut abs, 0.5), failed)
}

#[test]
fn along_view_noise_model_removes_the_range_noise_bias() {
    // The LiDAR case: a 41° cap seen from one side, 140 points, 5 mm range noise along the
    // view axis. The point-to-sphere fit comes out ~25 mm small; the along-view model does not.
    let theta = 41f64.to_radians();
    let iso = SphereConfig {
        prior_diameter_m: None,
        ..Default::default()
    };
    let view = SphereConfig {
        noise: NoiseModel::AlongView,
        ..Default::default()
    };
    let (is, ia, ifail) = range_noise_errors(&iso, theta, 31);
    let (vs, va, vfail) = range_noise_errors(&view, theta, 31);
    eprintln!(
        "41° cap, 5 mm range noise: isotropic signed {is:+.4} |err| {ia:.4} failed {ifail}; \
         along-view signed {vs:+.4} |err| {va:.4} failed {vfail}"
    );
    assert!(is < -0.012, "the isotropic fit should show the bias: {is}");
    assert!(vs.abs() < 0.005, "along-view signed median {vs}");
    assert!(va < 0.5 * ia, "along-view |err| {va} vs isotropic {ia}");
    assert!(vfail <= ifail + 2, "{vfail} vs {ifail}");
    // Noise-free: the along-view refinement keeps the exact sphere.
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let pts = cap(&mut rng, [0.5, 2.0, 1.0], 0.04, theta, 200, 0.0);
    let f = fit_sphere_with(&pts, &view).unwrap();
    assert!((f.diameter - 0.08).abs() < 1e-4, "{f:?}");
    // The pipeline uses the along-view model by default.
    assert_eq!(
        cluster::pipeline::DetectConfig::default().sphere.noise,
        NoiseModel::AlongView
    );
}

#[test]
fn outliers_are_down_weighted() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut pts = cap(&mut rng, [1.0, 1.0, 1.0], 0.04, 2.0, 200, 0.002);
    // 15 % of points are leaf returns 2-6 cm behind the fruit surface.
    for i in 0..30 {
        let t = 0.02 + 0.04 * (i as f64 / 30.0);
        pts.push([
            1.0 + 0.04 + t,
            1.0 + 0.01 * (i % 5) as f64,
            1.0 - 0.01 * (i % 3) as f64,
        ]);
    }
    let ls = fit_sphere_with(
        &pts,
        &SphereConfig {
            loss: RobustLoss::LeastSquares,
            min_inlier_share: 0.0,
            ..Default::default()
        },
    );
    for loss in [RobustLoss::Huber, RobustLoss::Tukey] {
        let f = fit_sphere_with(
            &pts,
            &SphereConfig {
                loss,
                ..Default::default()
            },
        )
        .unwrap();
        assert!((f.diameter - 0.08).abs() < 0.004, "{loss:?}: {f:?}");
        if let Some(l) = ls {
            assert!(
                (f.diameter - 0.08).abs() <= (l.diameter - 0.08).abs() + 1e-6,
                "{loss:?} robust {f:?} vs least squares {l:?}"
            );
        }
    }
}

#[test]
fn degenerate_inputs_return_none() {
    assert!(fit_sphere(&[]).is_none());
    assert!(fit_sphere(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).is_none());
    // Coplanar: a circle in z = 0.
    let circle: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let a = i as f64 * 0.3;
            [0.04 * a.cos(), 0.04 * a.sin(), 0.0]
        })
        .collect();
    assert!(fit_sphere(&circle).is_none());
    // Collinear, duplicates, non-finite.
    let line: Vec<[f64; 3]> = (0..20).map(|i| [i as f64 * 0.01, 0.0, 0.0]).collect();
    assert!(fit_sphere(&line).is_none());
    assert!(fit_sphere(&[[1.0, 2.0, 3.0]; 10]).is_none());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut pts = cap(&mut rng, [0.0; 3], 0.04, 2.0, 50, 0.0);
    pts[3][1] = f64::NAN;
    assert!(fit_sphere(&pts).is_none());
    // Implausible: a 2 m sphere is no fruit.
    let big = cap(&mut rng, [0.0; 3], 1.0, 2.0, 100, 0.0);
    assert!(fit_sphere(&big).is_none());
    assert!(
        fit_sphere_with(
            &big,
            &SphereConfig {
                max_diameter_m: 3.0,
                ..free()
            }
        )
        .is_some()
    );
}

#[test]
fn visible_share_of_known_caps() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // Dense sampling saturates the lattice: share ≈ area share, plus the half-cell edge band.
    for share in [1.0, 0.5, 0.25] {
        let theta = (1.0f64 - 2.0 * share).acos();
        let pts = cap(&mut rng, [0.0; 3], 1.0, theta, 20_000, 0.0);
        let v = visible_share(&pts, [0.0; 3], 256);
        assert!(v >= share - 1e-9 && v < share + 0.08, "share {share}: {v}");
    }
    // Sparse sampling reads low: 100 points cannot mark more than 100 of 256 cells.
    let pts = cap(&mut rng, [0.0; 3], 1.0, std::f64::consts::PI, 100, 0.0);
    assert!(visible_share(&pts, [0.0; 3], 256) <= 100.0 / 256.0);
    assert_eq!(visible_share(&[], [0.0; 3], 256), 0.0);
}

#[test]
fn deterministic() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let pts = cap(&mut rng, [0.3, 0.2, 1.0], 0.04, 1.5, 150, 0.005);
    assert_eq!(fit_sphere(&pts), fit_sphere(&pts));
}
