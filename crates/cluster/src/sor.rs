//! Statistical ("sparse") outlier removal (P4 §2.3.2, METHODS §2 step 2; MATLAB `pcdenoise`,
//! PCL `StatisticalOutlierRemoval`).
//!
//! For each point p the mean distance `d̄(p)` to its `k` nearest neighbours (the point itself
//! excluded; duplicates of it count, at distance 0) is computed **exactly**. With μ the mean and
//! σ the sample standard deviation (n − 1) of all `d̄`, a point is kept when
//! `d̄(p) ≤ μ + α·σ` (k = 20, α = 0 in the thesis: every point sparser than average goes).
//!
//! Exact kNN on a uniform grid ([`crate::grid`], points sorted by cell): the queries of a cell
//! share one candidate set, the 3³ cells around it gathered as 9 runs of sorted points (SoA).
//! Each query computes its f32 squared distances to all candidates (a vectorised loop), selects
//! its k smallest among those under a threshold guessed from the previous query of the cell,
//! then re-ranks in f64 every candidate within `(1 + 3·10⁻⁵)` of the f32 k-th value — a superset
//! of the true k nearest, since the f32 error is below 10⁻⁵ relative — so the neighbours and
//! their distances are exactly the f64 ones. The result is accepted when the k-th distance does
//! not exceed the distance from the query to the boundary of the searched cube; otherwise the
//! cube grows (radius 2, 3 cells), and beyond that a k-d tree answers. The cell side is chosen
//! so that a typical point's cell holds about k points (estimated from a subsample,
//! unbiasedly); it affects speed only, never the result.
//! Memory: the grid (16 B/point, 16 B/point more while sorting) plus one f64 per point and the
//! output mask, no n×k matrix. With fewer than k + 1 points, all other points are the
//! neighbours. Non-finite points are dropped (mask false) and
//! take no part in μ and σ.

use crate::dbscan::dist2;
use crate::grid::{self, SortedGrid, Walker};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Outlier-removal parameters (thesis: k = 20, α = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SorConfig {
    /// Neighbours per point (the point itself excluded).
    pub k: usize,
    /// Threshold in standard deviations above the mean of the mean distances.
    pub alpha: f64,
}

impl Default for SorConfig {
    fn default() -> Self {
        SorConfig { k: 20, alpha: 0.0 }
    }
}

impl SorConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> crate::Result<()> {
        if self.k == 0 {
            return Err(crate::Error::Parameter("sor.k must be at least 1".into()));
        }
        if !self.alpha.is_finite() {
            return Err(crate::Error::Parameter(format!(
                "sor.alpha must be finite, got {}",
                self.alpha
            )));
        }
        Ok(())
    }
}

/// The outcome of [`sor_full`].
#[derive(Debug, Clone, PartialEq)]
pub struct SorResult {
    /// Keep mask, one per input point.
    pub keep: Vec<bool>,
    /// Mean distance to the k nearest neighbours per input point [m] (NaN for non-finite points).
    pub mean_dist: Vec<f64>,
    /// Mean μ of the mean distances [m].
    pub mu: f64,
    /// Sample standard deviation σ of the mean distances [m].
    pub sigma: f64,
    /// The threshold μ + α·σ [m].
    pub threshold: f64,
}

/// Keep mask of the statistical outlier removal (true = inlier).
pub fn statistical_outlier_removal(points: &[[f32; 3]], cfg: &SorConfig) -> Vec<bool> {
    sor_full(points, cfg).keep
}

/// Sum in a fixed association order, whatever the thread count.
pub(crate) fn det_sum(v: &[f64]) -> f64 {
    v.par_chunks(4096)
        .map(|c| c.iter().sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// Outlier removal with the per-point mean distances and the statistics.
pub fn sor_full(points: &[[f32; 3]], cfg: &SorConfig) -> SorResult {
    let n = points.len();
    let nan = SorResult {
        keep: points
            .iter()
            .map(|p| p.iter().all(|v| v.is_finite()))
            .collect(),
        mean_dist: vec![f64::NAN; n],
        mu: f64::NAN,
        sigma: f64::NAN,
        threshold: f64::NAN,
    };
    if cfg.validate().is_err() {
        return nan;
    }
    let n_finite = nan.keep.iter().filter(|&&b| b).count();
    if n_finite < 2 {
        return nan;
    }
    let k = cfg.k.min(n_finite - 1);
    let cell = auto_cell(points, k);
    let grid = grid::build(points, cell, MAX_RING);
    let sorted_mean = knn_mean_distances(&grid, k, n_finite);
    let mut mean_dist = vec![f64::NAN; n];
    for (i, &m) in sorted_mean.iter().enumerate() {
        mean_dist[grid.order[i] as usize] = m;
    }
    // Statistics over the finite points in input order (deterministic association).
    let finite_means: Vec<f64> = mean_dist.iter().copied().filter(|v| !v.is_nan()).collect();
    let m = finite_means.len() as f64;
    let mu = det_sum(&finite_means) / m;
    let dev: Vec<f64> = finite_means
        .par_iter()
        .map(|v| (v - mu) * (v - mu))
        .collect();
    let sigma = if finite_means.len() > 1 {
        (det_sum(&dev) / (m - 1.0)).sqrt()
    } else {
        0.0
    };
    let threshold = mu + cfg.alpha * sigma;
    let keep = mean_dist.par_iter().map(|&d| d <= threshold).collect();
    SorResult {
        keep,
        mean_dist,
        mu,
        sigma,
        threshold,
    }
}

/// A cell side where a typical point's cell holds about k points (so that the 3³ cells around it usually hold the k nearest
/// even in the clumpy clouds left by the reflectance threshold).
fn auto_cell(points: &[[f32; 3]], k: usize) -> f64 {
    let finite: Vec<[f32; 3]> = {
        let step = (points.len() / 16384).max(1);
        points
            .iter()
            .step_by(step)
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .copied()
            .collect()
    };
    let n_total = points.len() as f64;
    let f = finite.len() as f64 / n_total;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &finite {
        for a in 0..3 {
            lo[a] = lo[a].min(f64::from(p[a]));
            hi[a] = hi[a].max(f64::from(p[a]));
        }
    }
    let ext: Vec<f64> = (0..3).map(|a| (hi[a] - lo[a]).max(1e-6)).collect();
    let target = (k as f64).max(2.0);
    let mut cell = (ext[0] * ext[1] * ext[2] / n_total * target)
        .cbrt()
        .max(1e-6);
    let mut keys: Vec<(i64, i64, i64)> = Vec::with_capacity(finite.len());
    for _ in 0..8 {
        keys.clear();
        keys.extend(finite.iter().map(|p| {
            (
                ((f64::from(p[0]) - lo[0]) / cell).floor() as i64,
                ((f64::from(p[1]) - lo[1]) / cell).floor() as i64,
                ((f64::from(p[2]) - lo[2]) / cell).floor() as i64,
            )
        }));
        keys.sort_unstable();
        let mut s = 0.0f64;
        let mut run = 0.0f64;
        for i in 0..keys.len() {
            if i > 0 && keys[i] != keys[i - 1] {
                s += run * (run - 1.0);
                run = 0.0;
            }
            run += 1.0;
        }
        s += run * (run - 1.0);
        // Unbiased estimate of the point-weighted occupancy Σm²/n of the full cloud.
        let occ = s / (f * f * n_total) + 1.0;
        let ratio = target / occ;
        if (0.67..1.5).contains(&ratio) {
            break;
        }
        cell *= ratio.powf(1.0 / 2.5).clamp(0.25, 4.0);
    }
    cell
}

/// Mean kNN distance per sorted position.
fn knn_mean_distances(g: &SortedGrid, k: usize, n_finite: usize) -> Vec<f64> {
    let bounds = grid::blocks(g, 1 << 13);
    let mut out: Vec<f64> = (0..bounds.len() - 1)
        .into_par_iter()
        .flat_map_iter(|b| block_queries(g, bounds[b], bounds[b + 1], k, n_finite).into_iter())
        .collect();
    // Points isolated beyond MAX_RING cells: exact kNN on a k-d tree of f64 positions.
    let pending: Vec<usize> = (0..out.len()).filter(|&i| out[i].is_nan()).collect();
    if !pending.is_empty() {
        let pts64: Vec<[f64; 3]> = (0..g.order.len())
            .map(|i| [g.x[i], g.y[i], g.z[i]].map(f64::from))
            .collect();
        let tree: kiddo::ImmutableKdTree<f64, 3> = kiddo::ImmutableKdTree::new_from_slice(&pts64);
        let q = std::num::NonZero::new(k + 1).expect("k + 1 > 0");
        let res: Vec<f64> = pending
            .par_iter()
            .map(|&i| {
                let nn = tree.nearest_n::<kiddo::SquaredEuclidean>(&pts64[i], q);
                let p = [g.x[i], g.y[i], g.z[i]];
                let mut d: Vec<f64> = Vec::with_capacity(k + 1);
                let mut self_seen = false;
                for m in &nn {
                    let j = m.item as usize;
                    if j == i && !self_seen {
                        self_seen = true;
                        continue;
                    }
                    d.push(dist2(&p, &[g.x[j], g.y[j], g.z[j]]));
                }
                d.sort_by(f64::total_cmp);
                d.truncate(k);
                d.iter().map(|v| v.sqrt()).sum::<f64>() / k as f64
            })
            .collect();
        for (&i, v) in pending.iter().zip(res) {
            out[i] = v;
        }
    }
    out
}

/// Rings searched on the grid before a query falls back to the k-d tree.
const MAX_RING: i64 = 3;

/// Relative bound on the error of an f32 squared distance (see `dbscan`'s module docs), widened.
const F32_REL: f32 = 1e-5;

/// Candidates of one search: SoA coordinates and sorted positions.
#[derive(Default)]
struct Candidates {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    idx: Vec<u32>,
}

impl Candidates {
    fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.idx.clear();
    }

    fn push_run(&mut self, g: &SortedGrid, r: std::ops::Range<usize>) {
        self.x.extend_from_slice(&g.x[r.clone()]);
        self.y.extend_from_slice(&g.y[r.clone()]);
        self.z.extend_from_slice(&g.z[r.clone()]);
        self.idx.extend(r.map(|i| i as u32));
    }

    fn len(&self) -> usize {
        self.idx.len()
    }
}

/// Scratch buffers of one query.
#[derive(Default)]
struct Scratch {
    d2: Vec<f32>,
    small: Vec<(f32, u32)>,
    exact: Vec<f64>,
}

/// Exact k-th squared distance and mean kNN distance of the point at sorted position `i` among
/// `cand` (which holds `i` itself), or None when `cand` holds fewer than k other points.
/// `tau` is a guess of the f32 k-th squared distance, updated for the next query.
fn knn_among(
    g: &SortedGrid,
    i: usize,
    cand: &Candidates,
    k: usize,
    tau: &mut f32,
    s: &mut Scratch,
) -> Option<(f64, f64)> {
    if cand.len() <= k {
        return None;
    }
    let p = [g.x[i], g.y[i], g.z[i]];
    s.d2.clear();
    s.d2.extend(
        cand.x
            .iter()
            .zip(&cand.y)
            .zip(&cand.z)
            .map(|((&x, &y), &z)| {
                let (dx, dy, dz) = (x - p[0], y - p[1], z - p[2]);
                dx * dx + dy * dy + dz * dz
            }),
    );
    // The k smallest f32 values (the point itself excluded) below a threshold guess.
    // No guess yet (first query of a cell): select among all candidates.
    let mut t = if *tau > 0.0 { *tau } else { f32::INFINITY };
    loop {
        s.small.clear();
        s.small.extend(
            s.d2.iter()
                .zip(&cand.idx)
                .filter(|&(&d, &j)| d <= t && j as usize != i)
                .map(|(&d, &j)| (d, j)),
        );
        if s.small.len() >= k || !t.is_finite() {
            break;
        }
        t = if t < f32::MAX / 8.0 {
            t * 4.0
        } else {
            f32::INFINITY
        };
    }
    if s.small.len() < k {
        return None;
    }
    s.small
        .select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
    let tk = s.small[k - 1].0;
    *tau = tk * 1.5;
    // Unambiguous (the usual case): no other candidate within the f32 error band around the
    // k-th value, so the k smallest f32 values are the k nearest in f64 too.
    let band_lo = tk * (1.0 - 3.0 * F32_REL);
    let lim = tk * (1.0 + 3.0 * F32_REL);
    if lim <= t
        && s.small
            .iter()
            .filter(|v| v.0 > band_lo && v.0 <= lim)
            .count()
            == 1
    {
        let mut kth = 0.0f64;
        let mut sum = 0.0f64;
        for v in &s.small[..k] {
            let j = v.1 as usize;
            let d = dist2(&p, &[g.x[j], g.y[j], g.z[j]]);
            kth = kth.max(d);
            sum += d.sqrt();
        }
        return Some((kth, sum / k as f64));
    }
    // Every true k-nearest neighbour has f32 distance ≤ tk·(1 + 3δ): re-rank those in f64.
    s.exact.clear();
    if lim <= t {
        s.exact
            .extend(s.small.iter().filter(|v| v.0 <= lim).map(|v| {
                let j = v.1 as usize;
                dist2(&p, &[g.x[j], g.y[j], g.z[j]])
            }));
    } else {
        s.exact.extend(
            s.d2.iter()
                .zip(&cand.idx)
                .filter(|&(&d, &j)| d <= lim && j as usize != i)
                .map(|(_, &j)| {
                    let j = j as usize;
                    dist2(&p, &[g.x[j], g.y[j], g.z[j]])
                }),
        );
    }
    s.exact.sort_unstable_by(f64::total_cmp);
    let kth = s.exact[k - 1];
    let mean = s.exact[..k].iter().map(|d| d.sqrt()).sum::<f64>() / k as f64;
    Some((kth, mean))
}

/// Distance from `p` to the boundary of the cube of cells within `radius` of cell `cc` [m],
/// shrunk against the rounding of the cell assignment.
fn cube_margin(g: &SortedGrid, cc: [i64; 3], radius: i64, p: [f32; 3]) -> f64 {
    let mut m = f64::INFINITY;
    for a in 0..3 {
        let c0 = cc[a] - g.reach - radius;
        let lo = g.lo[a] + c0 as f64 * g.cell;
        let hi = g.lo[a] + (c0 + 2 * radius + 1) as f64 * g.cell;
        let x = f64::from(p[a]);
        m = m.min(x - lo).min(hi - x);
    }
    m - 1e-9 * g.cell
}

fn block_queries(g: &SortedGrid, c0: usize, c1: usize, k: usize, n_finite: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(g.starts[c1] as usize - g.starts[c0] as usize);
    let mut w = Walker::new(g, 1, c0);
    let mut cand = Candidates::default();
    let mut s = Scratch::default();
    let mut pending: Vec<usize> = Vec::new();
    // Threshold guess carried from query to query (neighbouring cells have similar densities).
    let mut tau = 0.0f32;
    for c in c0..c1 {
        w.seek(c);
        cand.clear();
        for j in 0..w.columns() {
            cand.push_run(g, g.starts[w.lo[j]] as usize..g.starts[w.hi[j]] as usize);
        }
        let cc = g.coords(c);
        let base = out.len();
        pending.clear();
        for i in g.range(c) {
            let everything = cand.len() >= n_finite;
            match knn_among(g, i, &cand, k, &mut tau, &mut s) {
                Some((kth, mean))
                    if everything || {
                        let m = cube_margin(g, cc, 1, [g.x[i], g.y[i], g.z[i]]);
                        m > 0.0 && kth <= m * m
                    } =>
                {
                    out.push(mean)
                }
                _ => {
                    out.push(f64::NAN);
                    pending.push(i);
                }
            }
        }
        // Larger cubes for the points whose k-th neighbour may lie outside radius 1.
        let start = g.starts[c] as usize;
        for radius in 2..=MAX_RING {
            if pending.is_empty() {
                break;
            }
            cand.clear();
            let key = g.keys[c] as i128;
            for off in g.column_offsets(radius) {
                let a = g.lower_bound(key + off - i128::from(radius));
                let b = g.lower_bound(key + off + i128::from(radius) + 1);
                cand.push_run(g, g.starts[a] as usize..g.starts[b] as usize);
            }
            let everything = cand.len() >= n_finite;
            let mut tau_r = 0.0f32;
            pending.retain(|&i| match knn_among(g, i, &cand, k, &mut tau_r, &mut s) {
                Some((kth, mean))
                    if everything || {
                        let m = cube_margin(g, cc, radius, [g.x[i], g.y[i], g.z[i]]);
                        m > 0.0 && kth <= m * m
                    } =>
                {
                    out[base + i - start] = mean;
                    false
                }
                _ => true,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(points: &[[f32; 3]], cfg: &SorConfig) -> Vec<bool> {
        let n = points.len();
        let k = cfg.k.min(n - 1);
        let means: Vec<f64> = (0..n)
            .map(|i| {
                let mut d: Vec<f64> = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| dist2(&points[i], &points[j]).sqrt())
                    .collect();
                d.sort_by(f64::total_cmp);
                d[..k].iter().sum::<f64>() / k as f64
            })
            .collect();
        let mu = means.iter().sum::<f64>() / n as f64;
        let var = means.iter().map(|m| (m - mu).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        let th = mu + cfg.alpha * var.sqrt();
        means.iter().map(|&m| m <= th).collect()
    }

    #[test]
    fn matches_brute_force() {
        let mut s = 3u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        let mut pts: Vec<[f32; 3]> = (0..1500)
            .map(|_| [r() * 0.1, r() * 0.1, r() * 0.01])
            .collect();
        pts.extend((0..100).map(|_| [r(), r(), r()]));
        pts.push(pts[3]);
        pts.push(pts[3]);
        for alpha in [0.0, 1.0, -0.5] {
            let cfg = SorConfig { k: 20, alpha };
            assert_eq!(statistical_outlier_removal(&pts, &cfg), brute(&pts, &cfg));
        }
        let small = &pts[..5];
        assert_eq!(
            statistical_outlier_removal(small, &SorConfig::default()),
            brute(small, &SorConfig::default())
        );
    }
}
