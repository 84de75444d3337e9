//! Fruit size: a robust least-squares sphere fit of a detection's points (the thesis's first
//! future work, METHODS §5), used by the LiDAR and multi-view paths alike.
//!
//! ## Method
//! 1. Points are centred on their mean and scaled by their RMS spread (numerics).
//! 2. **Algebraic fit** (Kåsa): `x² + y² + z² = 2a·x + 2b·y + 2c·z + d` solved by SVD least
//!    squares; centre `(a, b, c)`, radius `r = √(d + a² + b² + c²)`. Exactly coplanar or
//!    collinear points leave the sphere undetermined and return `None`.
//! 3. **Geometric fit**: minimise `Σ ρ(‖pᵢ − c‖ − r)` over `(c, r)` by iteratively reweighted
//!    Levenberg–Marquardt, with `ρ` the Huber (default, k = 1.345 σ) or Tukey biweight
//!    (c = 4.685 σ) loss; σ = 1.4826 · median |residual| (MAD), floored at
//!    `min_scale_m`. A step is accepted only when it lowers the robust cost.
//!    With a **diameter prior** (`prior_diameter_m` = D₀, `prior_diameter_sd_m` = s_D, on by
//!    default) the cost is the maximum-a-posteriori one,
//!    `Σ ρ(eᵢ) + ½·(σ / s_r)²·(r − r₀)²` with r₀ = D₀/2, s_r = s_D/2 and σ the robust noise
//!    scale: a Gaussian prior on the radius worth `(σ/s_r)²` points. Where the cap pins the
//!    curvature the points dominate; where it does not (a one-sided LiDAR cap of ~25° half-angle
//!    under ~5 mm range noise, the usual case after the R ≥ 60 % threshold) the free fit is
//!    biased small (−28 mm median on the synthetic orchard) and the prior takes over. Set
//!    `prior_diameter_m = None` for the plain robust fit.
//!    **Along-view noise** (`noise = along_view`, the LiDAR pipeline's default): a scanner's
//!    error is range noise along the ray, and on a one-sided cap that noise biases the
//!    point-to-sphere fit strongly small (−25 mm on an 80 mm apple seen over a 41° cap with
//!    5 mm range noise, numpy check). The isotropic result is then refined with residuals
//!    measured along the cap's normal v (the least-variance axis of the points, which after
//!    the reflectance threshold is the view direction): in the frame (e₁, e₂, v),
//!    `eᵢ = wᵢ − (c_w − s·√(r² − ρᵢ²))`, ρᵢ the distance across v from the centre, s the side
//!    of the centre (the square root floored at 0.1·r), started from the prior radius.
//! 4. **Inliers**: points with |residual| ≤ `inlier_sigmas` · σ. `residual` is the RMS of
//!    their residuals [m].
//! 5. **Plausibility**: the fit is rejected (`None`) when the diameter lies outside
//!    `[min_diameter_m, max_diameter_m]`, the RMS residual exceeds `max_residual_m`, fewer than
//!    `min_inlier_share` of the points are inliers, or anything is not finite.
//! 6. **Visible share**: a fixed Fibonacci lattice of `direction_cells` (256) directions on the
//!    unit sphere; every inlier's direction from the centre marks its nearest lattice cell, and
//!    the share is marked cells / all cells (0..1, [`visible_share`]). It saturates only when
//!    the points are dense enough (a few per cell: a 256-cell lattice has cells ~1.6 cm across
//!    on an 8 cm apple), so sparse clusters read low, and dense caps read half a cell wide.
//!
//! A cap seen from one side (visible share ≲ 0.2) leaves the radius weakly determined: the
//! diameter error grows fast as the share drops (see the crate's `eval_sphere` tests).

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};
use pointcloud::SphereFit;
use serde::{Deserialize, Serialize};

/// The robust loss of the geometric fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RobustLoss {
    /// Huber, k = `tuning` · σ (convex).
    #[default]
    Huber,
    /// Tukey biweight, c = `tuning` · σ (redescending: far outliers get weight 0).
    Tukey,
    /// Plain least squares.
    LeastSquares,
}

/// The noise model of the geometric fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseModel {
    /// Residuals are point-to-sphere distances (noise in every direction: multi-view clouds).
    #[default]
    Isotropic,
    /// Residuals are measured along the cap's normal, the view direction of a one-sided scan
    /// (LiDAR range noise); refines the isotropic fit.
    AlongView,
}

/// Sphere-fit parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SphereConfig {
    /// The robust loss.
    pub loss: RobustLoss,
    /// Tuning constant in units of σ (None: 1.345 for Huber, 4.685 for Tukey).
    pub tuning: Option<f64>,
    /// Levenberg–Marquardt iterations at most.
    pub max_iterations: u32,
    /// Floor of the robust scale σ [m] (the sensor's range noise order).
    pub min_scale_m: f64,
    /// Inliers: |residual| ≤ this many σ.
    pub inlier_sigmas: f64,
    /// Smallest plausible diameter [m].
    pub min_diameter_m: f64,
    /// Largest plausible diameter [m].
    pub max_diameter_m: f64,
    /// Largest plausible RMS residual of the inliers [m].
    pub max_residual_m: f64,
    /// Smallest share of the points that must be inliers.
    pub min_inlier_share: f64,
    /// Cells of the Fibonacci direction lattice of the visible share.
    pub direction_cells: u32,
    /// Mean of the Gaussian diameter prior [m] (None: no prior, the plain robust fit). The
    /// default is a generic dessert-apple size; set it per cultivar.
    pub prior_diameter_m: Option<f64>,
    /// Standard deviation of the diameter prior [m] (0 switches the prior off, as TOML has no
    /// way to write `prior_diameter_m = None`).
    pub prior_diameter_sd_m: f64,
    /// Noise model (the LiDAR pipeline's `[detect.sphere]` default is `along_view`).
    pub noise: NoiseModel,
}

impl Default for SphereConfig {
    fn default() -> Self {
        SphereConfig {
            loss: RobustLoss::Huber,
            tuning: None,
            max_iterations: 50,
            min_scale_m: 0.0005,
            inlier_sigmas: 3.0,
            min_diameter_m: 0.02,
            max_diameter_m: 0.25,
            max_residual_m: 0.02,
            min_inlier_share: 0.5,
            direction_cells: 256,
            prior_diameter_m: Some(0.075),
            prior_diameter_sd_m: 0.012,
            noise: NoiseModel::Isotropic,
        }
    }
}

/// Fits a sphere to `points` with the default [`SphereConfig`]. `None` for fewer than 4 points,
/// degenerate (coplanar, collinear) input, or an implausible fit.
pub fn fit_sphere(points: &[[f64; 3]]) -> Option<SphereFit> {
    fit_sphere_with(points, &SphereConfig::default())
}

/// The `n` unit directions of a Fibonacci lattice on the sphere (deterministic).
pub fn fibonacci_directions(n: u32) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * f64::from(i) + 1.0) / f64::from(n);
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * f64::from(i);
            [rho * phi.cos(), rho * phi.sin(), z]
        })
        .collect()
}

/// Share of the sphere seen from `center` by `points`: the share of the `cells` directions of
/// a Fibonacci lattice that are the nearest lattice direction of at least one point's direction.
/// Dense caps read about half a cell wide too large at their edge (+0.07 for a hemisphere at
/// 256 cells); sparse points (under ~3 per cell) leave holes and read low — at the ~2-3 points
/// per cell of a LiDAR apple the two roughly cancel.
pub fn visible_share(points: &[[f64; 3]], center: [f64; 3], cells: u32) -> f64 {
    if cells == 0 {
        return 0.0;
    }
    let owned;
    let dirs: &[[f64; 3]] = if cells == DEFAULT_CELLS {
        default_lattice()
    } else {
        owned = fibonacci_directions(cells);
        &owned
    };
    let mut marked = vec![false; dirs.len()];
    for p in points {
        let v = [p[0] - center[0], p[1] - center[1], p[2] - center[2]];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n == 0.0 || !n.is_finite() {
            continue;
        }
        marked[nearest_direction(dirs, v, n)] = true;
    }
    marked.iter().filter(|&&m| m).count() as f64 / dirs.len() as f64
}

/// The lattice size of [`SphereConfig::default`], kept built.
const DEFAULT_CELLS: u32 = 256;

fn default_lattice() -> &'static [[f64; 3]] {
    static L: std::sync::OnceLock<Vec<[f64; 3]>> = std::sync::OnceLock::new();
    L.get_or_init(|| fibonacci_directions(DEFAULT_CELLS))
}

/// The first index of the largest `dirs[k] · v` (`n` = |v| > 0): the same index as a scan of
/// every direction, found by scanning only the lattice rows that can hold it. Lattice point i
/// has z = 1 − (2i + 1)/N, so z orders the indices: a few points near v's z (its Fibonacci
/// neighbours sit at Fibonacci index offsets) give a lower bound d* on the best unit dot
/// product; any direction at least as close to u = v/|v| lies within the chord √(2 − 2d*) of
/// u, hence within that distance of u's z, and only those indices are scanned, in ascending
/// order with the same arithmetic and the same strict comparison as the full scan (a margin
/// of 1e-6 and one index each side cover the rounding of the bound).
fn nearest_direction(dirs: &[[f64; 3]], v: [f64; 3], n: f64) -> usize {
    let len = dirs.len();
    let dot = |d: &[f64; 3]| d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
    let nf = len as f64;
    let uz = (v[2] / n).clamp(-1.0, 1.0);
    let index_of_z = |z: f64| ((1.0 - z) * nf - 1.0) / 2.0;
    let i0 = index_of_z(uz).round().clamp(0.0, nf - 1.0) as usize;
    let mut seed = f64::NEG_INFINITY;
    for off in [0usize, 1, 2, 3, 5, 8, 13, 21, 34] {
        for i in [
            i0.checked_sub(off),
            i0.checked_add(off).filter(|&i| i < len),
        ]
        .into_iter()
        .flatten()
        {
            seed = seed.max(dot(&dirs[i]));
        }
    }
    let chord = (2.0 - 2.0 * (seed / n).min(1.0)).max(0.0).sqrt() + 1e-6;
    let lo = index_of_z((uz + chord).min(1.0)).floor() - 1.0;
    let hi = index_of_z((uz - chord).max(-1.0)).ceil() + 1.0;
    let lo = lo.clamp(0.0, nf - 1.0) as usize;
    let hi = hi.clamp(0.0, nf - 1.0) as usize;
    let mut best = lo;
    let mut best_dot = f64::NEG_INFINITY;
    for (k, d) in dirs.iter().enumerate().take(hi + 1).skip(lo) {
        let dd = dot(d);
        if dd > best_dot {
            best_dot = dd;
            best = k;
        }
    }
    best
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let m = *m;
    if v.len() % 2 == 1 {
        m
    } else {
        let lo = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + m)
    }
}

/// Robust weight of residual `e` at tuning threshold `k` (> 0).
fn weight(loss: RobustLoss, e: f64, k: f64) -> f64 {
    let a = e.abs();
    match loss {
        RobustLoss::LeastSquares => 1.0,
        RobustLoss::Huber => {
            if a <= k {
                1.0
            } else {
                k / a
            }
        }
        RobustLoss::Tukey => {
            if a >= k {
                0.0
            } else {
                let u = 1.0 - (e / k).powi(2);
                u * u
            }
        }
    }
}

/// Robust cost `ρ(e)` at threshold `k`.
fn rho(loss: RobustLoss, e: f64, k: f64) -> f64 {
    let a = e.abs();
    match loss {
        RobustLoss::LeastSquares => 0.5 * e * e,
        RobustLoss::Huber => {
            if a <= k {
                0.5 * e * e
            } else {
                k * (a - 0.5 * k)
            }
        }
        RobustLoss::Tukey => {
            let c = k * k / 6.0;
            if a >= k {
                c
            } else {
                c * (1.0 - (1.0 - (e / k).powi(2)).powi(3))
            }
        }
    }
}

/// The algebraic (Kåsa) sphere of already normalised points.
fn algebraic(pts: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    let n = pts.len();
    let a = DMatrix::from_fn(n, 4, |i, j| if j < 3 { 2.0 * pts[i][j] } else { 1.0 });
    let b = DVector::from_fn(n, |i, _| pts[i].iter().map(|v| v * v).sum::<f64>());
    let svd = a.svd(true, true);
    let s = &svd.singular_values;
    let smax = s.max();
    if smax.is_nan() || smax <= 0.0 || s.min() <= smax * 1e-9 {
        return None;
    }
    let x = svd.solve(&b, smax * 1e-12).ok()?;
    let c = [x[0], x[1], x[2]];
    let r2 = x[3] + c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// A residual model: the residual of one point at parameters θ, and its gradient in θ.
type Model<'a> = &'a dyn Fn(&[f64; 3], &[f64; 4]) -> (f64, [f64; 4]);

/// The robust Levenberg–Marquardt iterations shared by both noise models: minimises
/// `Σ ρ(eᵢ(θ)) + ½·(σ/s_r)²·(θ₃ − r₀)²` over `θ` (θ₃ is the radius), where `model(p, θ)` gives
/// the residual of point `p` and its gradient in `θ`. Returns θ and the final residuals.
fn robust_lm(
    pts: &[[f64; 3]],
    mut th: [f64; 4],
    model: Model<'_>,
    cfg: &SphereConfig,
    min_scale: f64,
    prior: Option<(f64, f64)>,
) -> ([f64; 4], Vec<f64>) {
    let tuning = cfg.tuning.unwrap_or(match cfg.loss {
        RobustLoss::Tukey => 4.685,
        _ => 1.345,
    });
    // Buffers reused across the iterations: the residuals at θ, those of a trial step, and the
    // absolute values the median selects in.
    let mut scratch: Vec<f64> = Vec::with_capacity(pts.len());
    let mut scale_of = |e: &[f64]| {
        scratch.clear();
        scratch.extend(e.iter().map(|v| v.abs()));
        (1.4826 * median(&mut scratch)).max(min_scale)
    };
    let prior_cost = |r: f64, sigma: f64| match prior {
        Some((r0, sr)) => 0.5 * (sigma / sr).powi(2) * (r - r0).powi(2),
        None => 0.0,
    };
    let resid_into = |th: &[f64; 4], out: &mut Vec<f64>| {
        out.clear();
        out.extend(pts.iter().map(|p| model(p, th).0));
    };
    let mut lambda = 1e-3;
    let mut e = Vec::with_capacity(pts.len());
    resid_into(&th, &mut e);
    let mut ne = Vec::with_capacity(pts.len());
    // The first iterations use Huber whatever the loss: the start can be far off, and a
    // redescending loss would discard the good points.
    for it in 0..cfg.max_iterations {
        let loss = if it < 5 && cfg.loss == RobustLoss::Tukey {
            RobustLoss::Huber
        } else {
            cfg.loss
        };
        let tk = if loss == cfg.loss { tuning } else { 1.345 };
        let sigma = scale_of(&e);
        let k = tk * sigma;
        let cur = e.iter().map(|&v| rho(loss, v, k)).sum::<f64>() + prior_cost(th[3], sigma);
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jte = Vector4::<f64>::zeros();
        for p in pts {
            let (ei, g) = model(p, &th);
            let j = Vector4::new(g[0], g[1], g[2], g[3]);
            let w = weight(loss, ei, k);
            jtj += w * j * j.transpose();
            jte += w * ei * j;
        }
        if let Some((r0, sr)) = prior {
            let wp = (sigma / sr).powi(2);
            jtj[(3, 3)] += wp;
            jte[3] += wp * (th[3] - r0);
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for d in 0..4 {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-9);
            }
            let Some(step) = a.lu().solve(&(-jte)) else {
                lambda *= 10.0;
                continue;
            };
            let mut nt = [0, 1, 2, 3].map(|d| th[d] + step[d]);
            nt[3] = nt[3].abs();
            resid_into(&nt, &mut ne);
            let new_cost =
                ne.iter().map(|&v| rho(loss, v, k)).sum::<f64>() + prior_cost(nt[3], sigma);
            if new_cost.is_finite() && new_cost <= cur {
                let small = step.norm() < 1e-10;
                th = nt;
                std::mem::swap(&mut e, &mut ne);
                lambda = (lambda * 0.3).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved && it >= 5 {
            break;
        }
    }
    (th, e)
}

/// Orthonormal frame `(e₁, e₂, v)` of centred points with `v` their least-variance axis (the
/// normal of a cap).
fn cap_frame(pts: &[[f64; 3]]) -> [[f64; 3]; 3] {
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in pts {
        let v = nalgebra::Vector3::new(p[0], p[1], p[2]);
        cov += v * v.transpose();
    }
    let eig = cov.symmetric_eigen();
    // Axes in increasing eigenvalue order, ties by index: deterministic.
    let mut ord = [0usize, 1, 2];
    ord.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let col = |i: usize| {
        let c = eig.eigenvectors.column(ord[i]);
        [c[0], c[1], c[2]]
    };
    let v = col(0);
    let e1 = col(2);
    // e₂ = v × e₁ makes the frame right-handed.
    let e2 = [
        v[1] * e1[2] - v[2] * e1[1],
        v[2] * e1[0] - v[0] * e1[2],
        v[0] * e1[1] - v[1] * e1[0],
    ];
    [e1, e2, v]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Fits a sphere to `points` with `cfg`. See the module docs.
pub fn fit_sphere_with(points: &[[f64; 3]], cfg: &SphereConfig) -> Option<SphereFit> {
    if points.len() < 4 || points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return None;
    }
    let n = points.len() as f64;
    let mut mean = [0.0; 3];
    for p in points {
        for k in 0..3 {
            mean[k] += p[k] / n;
        }
    }
    let spread = (points
        .iter()
        .map(|p| (0..3).map(|k| (p[k] - mean[k]).powi(2)).sum::<f64>())
        .sum::<f64>()
        / n)
        .sqrt();
    if spread.is_nan() || spread <= 0.0 {
        return None;
    }
    let pts: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [0, 1, 2].map(|k| (p[k] - mean[k]) / spread))
        .collect();
    let (mut c, mut r) = algebraic(&pts)?;
    let min_scale = cfg.min_scale_m / spread;
    // Diameter prior in the normalised units: mean radius r₀ and its standard deviation.
    let prior = cfg
        .prior_diameter_m
        .filter(|d| d.is_finite() && *d > 0.0 && cfg.prior_diameter_sd_m > 0.0)
        .map(|d| (0.5 * d / spread, 0.5 * cfg.prior_diameter_sd_m / spread));
    let frame = cap_frame(&pts);
    if let Some((r0, _)) = prior {
        // A nearly flat or over-curved algebraic start on a small cap: start from the prior
        // radius instead, centred r₀ behind the points along the cap's normal, on the side
        // the algebraic centre chose.
        if !(r0 / 3.0..=3.0 * r0).contains(&r) {
            let v = frame[2];
            let side = if dot(&v, &c) < 0.0 { -1.0 } else { 1.0 };
            c = v.map(|x| side * r0 * x);
            r = r0;
        }
    }
    let iso = |p: &[f64; 3], th: &[f64; 4]| -> (f64, [f64; 4]) {
        let d = [p[0] - th[0], p[1] - th[1], p[2] - th[2]];
        let dn = dot(&d, &d).sqrt();
        let g = dn.max(1e-12);
        (dn - th[3], [-d[0] / g, -d[1] / g, -d[2] / g, -1.0])
    };
    let (th, mut e) = robust_lm(&pts, [c[0], c[1], c[2], r], &iso, cfg, min_scale, prior);
    c = [th[0], th[1], th[2]];
    r = th[3];

    if cfg.noise == NoiseModel::AlongView {
        // Range noise along the view axis v (the cap normal): residual = w − (c_w − s·S),
        // S = √(r² − ρ²), ρ the distance across v from the centre, s the side of the centre.
        let [e1, e2, v] = frame;
        let q: Vec<[f64; 3]> = pts
            .iter()
            .map(|p| [dot(p, &e1), dot(p, &e2), dot(p, &v)])
            .collect();
        let side = if dot(&v, &c) < 0.0 { -1.0 } else { 1.0 };
        let sq = |p: &[f64; 3], th: &[f64; 4]| {
            let (dx, dy) = (p[0] - th[0], p[1] - th[1]);
            let floor = 0.1 * th[3];
            ((th[3] * th[3] - dx * dx - dy * dy).max(floor * floor)).sqrt()
        };
        let view = |p: &[f64; 3], th: &[f64; 4]| -> (f64, [f64; 4]) {
            let s_ = sq(p, th);
            let (dx, dy) = (p[0] - th[0], p[1] - th[1]);
            (
                p[2] - th[2] + side * s_,
                [side * dx / s_, side * dy / s_, -1.0, side * th[3] / s_],
            )
        };
        // Start: the isotropic centre across v, the prior radius (or the isotropic one), and
        // the depth that puts the surface through the points on average.
        let r_start = prior.map_or(r, |(r0, _)| r0);
        let mut t0 = [dot(&c, &e1), dot(&c, &e2), 0.0, r_start];
        t0[2] = q.iter().map(|p| p[2] + side * sq(p, &t0)).sum::<f64>() / n;
        let (tv, ev) = robust_lm(&q, t0, &view, cfg, min_scale, prior);
        let cv = [0, 1, 2].map(|k| tv[0] * e1[k] + tv[1] * e2[k] + tv[2] * v[k]);
        if tv.iter().all(|x| x.is_finite()) {
            c = cv;
            r = tv[3];
            e = ev;
        }
    }

    let sigma = {
        let mut a: Vec<f64> = e.iter().map(|v| v.abs()).collect();
        (1.4826 * median(&mut a)).max(min_scale)
    };
    let lim = cfg.inlier_sigmas * sigma;
    let inl: Vec<usize> = (0..pts.len()).filter(|&i| e[i].abs() <= lim).collect();
    if inl.len() < 4 || (inl.len() as f64) < cfg.min_inlier_share * n {
        return None;
    }
    let rms = (inl.iter().map(|&i| e[i] * e[i]).sum::<f64>() / inl.len() as f64).sqrt() * spread;
    let center = [0, 1, 2].map(|k| c[k] * spread + mean[k]);
    let diameter = 2.0 * r * spread;
    if !diameter.is_finite()
        || !rms.is_finite()
        || center.iter().any(|v| !v.is_finite())
        || diameter < cfg.min_diameter_m
        || diameter > cfg.max_diameter_m
        || rms > cfg.max_residual_m
    {
        return None;
    }
    let inlier_pts: Vec<[f64; 3]> = inl.iter().map(|&i| points[i]).collect();
    Some(SphereFit {
        center,
        diameter,
        residual: rms,
        visible_share: visible_share(&inlier_pts, center, cfg.direction_cells),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan of every direction that [`nearest_direction`] replaces.
    fn nearest_by_full_scan(dirs: &[[f64; 3]], v: [f64; 3]) -> usize {
        let mut best = 0;
        let mut best_dot = f64::NEG_INFINITY;
        for (k, d) in dirs.iter().enumerate() {
            let dot = d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
            if dot > best_dot {
                best_dot = dot;
                best = k;
            }
        }
        best
    }

    #[test]
    fn banded_nearest_direction_equals_the_full_scan() {
        // A small LCG: deterministic, no extra dependency.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut unif = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64)
        };
        for cells in [1u32, 2, 3, 7, 64, 255, 256, 1000] {
            let dirs = fibonacci_directions(cells);
            let mut cases: Vec<[f64; 3]> = Vec::new();
            // The lattice points themselves (exact ties with their neighbours' rows), the poles,
            // the axes and scaled copies (tiny and large |v|).
            for d in &dirs {
                cases.push(*d);
                cases.push(d.map(|x| x * 1e-7));
                cases.push(d.map(|x| x * 3e4));
            }
            for a in [
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -1.0],
                [1.0, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                [1.0, 1.0, 0.0],
            ] {
                cases.push(a);
            }
            for _ in 0..20_000 {
                let v = [unif() - 0.5, unif() - 0.5, unif() - 0.5];
                let s = 10f64.powf(6.0 * unif() - 4.0);
                cases.push(v.map(|x| x * s));
            }
            for v in cases {
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                if n == 0.0 {
                    continue;
                }
                assert_eq!(
                    nearest_direction(&dirs, v, n),
                    nearest_by_full_scan(&dirs, v),
                    "cells {cells}, v {v:?}"
                );
            }
        }
    }
}
