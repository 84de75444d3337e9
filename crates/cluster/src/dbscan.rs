//! Exact, parallel, grid-based DBSCAN (P4 §2.3.3, METHODS §2 step 3).
//!
//! ## Definition (the textbook one, as in scikit-learn)
//! Two points p, q are neighbours when `‖p − q‖ ≤ ε` (**inclusive**, like scikit-learn's
//! `radius_neighbors`). A point is **core** when at least `min_samples` points lie within ε of it,
//! **counting the point itself** (scikit-learn's convention). The thesis/reference code uses
//! minPts = 15 neighbours plus the point itself, i.e. `min_samples = 16` (the default here).
//! Clusters are the connected components of the graph "core p — core q with ‖p − q‖ ≤ ε".
//! A non-core point within ε of some core point is a **border** point; it joins the cluster of
//! its **lowest-index** core neighbour (deterministic; scikit-learn gives it to whichever cluster
//! its expansion reaches first). Everything else is noise, label −1. Clusters are numbered
//! 0, 1, … in increasing order of their lowest-index core point. Non-finite points are noise.
//!
//! Distances are decided exactly like scikit-learn's KD/ball tree: `d² = ((Δx² + Δy²) + Δz²)` of
//! the f32 coordinates widened to f64, compared with `ε²` in f64, so points exactly ε apart are
//! neighbours in both. For speed the squared distance is first computed in f32 (SIMD-friendly
//! loops over SoA runs); its relative error is below 3·10⁻⁷ (each of the three differences,
//! squares and sums rounds once), so a pair with `d²_f32 ≤ ε²(1 − 10⁻⁵)` is a neighbour and one
//! with `d²_f32 > ε²(1 + 10⁻⁵)` is not; the rare pairs in between are re-decided in f64.
//!
//! ## Algorithm (grid DBSCAN after Gunawan / Wang–Gu–Shun, parallel with rayon)
//! 1. Points are sorted (radix sort by cell key) into cubic cells of side `s = ε/√3·(1 − 10⁻⁶)`
//!    ([`crate::grid`]). The diagonal of a cell is below ε, so all points of one cell are mutual
//!    neighbours, and a cell holding ≥ `min_samples` points is all core without a distance
//!    test. A neighbour lies at most 2 cells away on each axis: the 5³ cells around a cell are
//!    25 runs of consecutive sorted points (one per (x, y) column), found by forward-moving
//!    pointers, not by hashing.
//! 2. Core points: in the other cells each point counts its neighbours over the 25 runs, nearest
//!    column first, stopping as soon as `min_samples` is reached.
//! 3. Cores of one cell are connected (step 1), so clustering is a union–find over *cells*: two
//!    cells with cores are joined when some pair of their cores is within ε (early exit; pairs
//!    pruned by the bounding boxes of the cells' cores and skipped once both cells share a
//!    root). The lock-free union–find links the larger root under the smaller, and the final
//!    partition is the set of connected components, whatever the order of the merges.
//! 4. Border points look for their lowest-index core neighbour.
//!
//! Work is split into blocks of ~16k sorted points processed in parallel; every per-point result
//! is a pure function of the input, so the output does not depend on the thread count.
//!
//! Extra memory: 16 B/point while sorting, then 16 B/point (sorted SoA copy and permutation),
//! 1 B/point core flags, 4 B/point sorted labels, ~60 B per occupied cell, plus the returned
//! labels (4 B) and core flags (1 B); measured by the `pipeline` benchmark (peak heap).

use crate::grid::{self, SortedGrid, Walker};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU32, Ordering};

/// DBSCAN parameters. Defaults: ε = 0.03 m, `min_samples` = 16 (15 neighbours + the point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DbscanConfig {
    /// Neighbourhood radius ε [m] (inclusive: `d ≤ ε`).
    pub eps: f64,
    /// Points within ε needed for a core point, **the point itself included** (scikit-learn's
    /// `min_samples`; the thesis' minPts = 15 neighbours → 16).
    pub min_samples: usize,
}

impl Default for DbscanConfig {
    fn default() -> Self {
        DbscanConfig {
            eps: 0.03,
            min_samples: 16,
        }
    }
}

impl DbscanConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> crate::Result<()> {
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return Err(crate::Error::Parameter(format!(
                "dbscan.eps must be a positive finite distance in metres, got {}",
                self.eps
            )));
        }
        if self.min_samples == 0 {
            return Err(crate::Error::Parameter(
                "dbscan.min_samples must be at least 1 (it counts the point itself)".into(),
            ));
        }
        Ok(())
    }
}

/// Squared distance of two f32 points evaluated in f64 in x, y, z order (scikit-learn's `rdist`).
#[inline(always)]
pub(crate) fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = f64::from(a[0]) - f64::from(b[0]);
    let dy = f64::from(a[1]) - f64::from(b[1]);
    let dz = f64::from(a[2]) - f64::from(b[2]);
    dx * dx + dy * dy + dz * dz
}

// ---------------------------------------------------------------------------------------------
// Lock-free union–find over cells
// ---------------------------------------------------------------------------------------------

struct UnionFind {
    parent: Vec<AtomicU32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).map(AtomicU32::new).collect(),
        }
    }

    fn find(&self, mut x: u32) -> u32 {
        loop {
            let p = self.parent[x as usize].load(Ordering::Acquire);
            if p == x {
                return x;
            }
            let gp = self.parent[p as usize].load(Ordering::Acquire);
            if gp != p {
                // Path halving; losing the race is harmless.
                let _ = self.parent[x as usize].compare_exchange(
                    p,
                    gp,
                    Ordering::AcqRel,
                    Ordering::Relaxed,
                );
            }
            x = gp;
        }
    }

    fn union(&self, a: u32, b: u32) {
        loop {
            let ra = self.find(a);
            let rb = self.find(b);
            if ra == rb {
                return;
            }
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            if self.parent[hi as usize]
                .compare_exchange(hi, lo, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
            {
                return;
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// DBSCAN
// ---------------------------------------------------------------------------------------------

/// Counters of one DBSCAN run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct DbscanStats {
    /// Core points.
    pub core: usize,
    /// Border points (in a cluster, not core).
    pub border: usize,
    /// Noise points (including non-finite ones).
    pub noise: usize,
    /// Clusters.
    pub clusters: usize,
    /// Occupied grid cells.
    pub cells: usize,
}

/// The full result: labels, core flags and counters.
#[derive(Debug, Clone, PartialEq)]
pub struct DbscanResult {
    /// Cluster label per input point, −1 noise.
    pub labels: Vec<i32>,
    /// Whether each input point is a core point.
    pub core: Vec<bool>,
    /// Counters.
    pub stats: DbscanStats,
}

/// DBSCAN labels of `points` (−1 noise, clusters 0.. by lowest-index core point); see the module
/// docs for the exact conventions. Invalid parameters (ε ≤ 0, `min_samples` = 0) make every point
/// noise; use [`DbscanConfig::validate`] to report them.
pub fn dbscan(points: &[[f32; 3]], cfg: &DbscanConfig) -> Vec<i32> {
    dbscan_full(points, cfg).labels
}

/// Lower and upper f32 bounds around ε² outside which the f32 squared distance decides alone
/// (its relative error is below 1e-6; see the module docs).
#[derive(Clone, Copy)]
struct Eps {
    e2: f64,
    lo: f32,
    hi: f32,
}

impl Eps {
    fn new(eps: f64) -> Eps {
        let e2 = eps * eps;
        if e2 < 1e-24 {
            // f32 squares of such distances may underflow: decide every pair in f64.
            return Eps {
                e2,
                lo: -1.0,
                hi: f32::INFINITY,
            };
        }
        Eps {
            e2,
            lo: (e2 * (1.0 - 1e-5)) as f32,
            hi: (e2 * (1.0 + 1e-5)) as f32,
        }
    }
}

/// SoA view of a run of sorted points.
#[derive(Clone, Copy)]
struct Run<'a> {
    x: &'a [f32],
    y: &'a [f32],
    z: &'a [f32],
}

impl<'a> Run<'a> {
    #[inline]
    fn of(g: &'a SortedGrid, r: std::ops::Range<usize>) -> Run<'a> {
        Run {
            x: &g.x[r.clone()],
            y: &g.y[r.clone()],
            z: &g.z[r],
        }
    }

    /// Points of the run within ε of `p` (exact: f32 with an f64 re-check near ε).
    #[inline]
    fn count_within(&self, p: [f32; 3], e: Eps) -> usize {
        let (mut sure, mut maybe) = (0u32, 0u32);
        for ((&x, &y), &z) in self.x.iter().zip(self.y).zip(self.z) {
            let (dx, dy, dz) = (x - p[0], y - p[1], z - p[2]);
            let d = dx * dx + dy * dy + dz * dz;
            sure += u32::from(d <= e.lo);
            maybe += u32::from(d <= e.hi);
        }
        if sure == maybe {
            return sure as usize;
        }
        (0..self.x.len())
            .filter(|&i| dist2(&p, &[self.x[i], self.y[i], self.z[i]]) <= e.e2)
            .count()
    }

    /// Whether some point of the run lies within ε of `p`.
    #[inline]
    fn any_within(&self, p: [f32; 3], e: Eps) -> bool {
        self.count_within(p, e) > 0
    }

    /// Whether point `i` of the run lies within ε of `p`.
    #[inline]
    fn within(&self, i: usize, p: [f32; 3], e: Eps) -> bool {
        let (dx, dy, dz) = (self.x[i] - p[0], self.y[i] - p[1], self.z[i] - p[2]);
        let d = dx * dx + dy * dy + dz * dz;
        d <= e.lo || (d <= e.hi && dist2(&p, &[self.x[i], self.y[i], self.z[i]]) <= e.e2)
    }
}

#[inline]
fn point(g: &SortedGrid, i: usize) -> [f32; 3] {
    [g.x[i], g.y[i], g.z[i]]
}

/// Splits `v` into the consecutive sub-slices `v[b[0]..b[1]]`, `v[b[1]..b[2]]`, ….
fn split_by<'a, T>(mut v: &'a mut [T], b: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(b.len().saturating_sub(1));
    for w in b.windows(2) {
        let (head, tail) = v.split_at_mut(w[1] - w[0]);
        out.push(head);
        v = tail;
    }
    out
}

/// Sorted points per parallel work block.
const BLOCK_POINTS: usize = 1 << 14;

impl DbscanResult {
    /// Every one of `n` points noise (invalid parameters, an empty cloud, no cell).
    fn all_noise(n: usize) -> Self {
        DbscanResult {
            labels: vec![-1; n],
            core: vec![false; n],
            stats: DbscanStats {
                noise: n,
                ..Default::default()
            },
        }
    }
}

/// DBSCAN with core flags and counters.
pub fn dbscan_full(points: &[[f32; 3]], cfg: &DbscanConfig) -> DbscanResult {
    let n = points.len();
    if cfg.validate().is_err() || n == 0 {
        return DbscanResult::all_noise(n);
    }
    let e = Eps::new(cfg.eps);
    let min_samples = cfg.min_samples;
    // 1. Cells of side ε/√3 (shrunk by 1e-6): any two points of a cell are within ε.
    let mut g = grid::build(points, cfg.eps / 3f64.sqrt() * (1.0 - 1e-6), 2);
    let ncells = g.n_cells();
    if ncells == 0 {
        return DbscanResult::all_noise(n);
    }
    let bounds = grid::blocks(&g, BLOCK_POINTS);
    let nblocks = bounds.len() - 1;

    // 2. Core flags per sorted position: a cell with ≥ min_samples points is all core; else
    // each point counts its neighbours over the 25 column runs, nearest first, stopping at
    // min_samples.
    let core_sorted: Vec<bool> = {
        let g = &g;
        let bounds = &bounds;
        (0..nblocks)
            .into_par_iter()
            .flat_map_iter(|b| {
                let (c0, c1) = (bounds[b], bounds[b + 1]);
                let mut out = Vec::with_capacity(g.starts[c1] as usize - g.starts[c0] as usize);
                let mut w = Walker::new(g, 2, c0);
                for c in c0..c1 {
                    let r = g.range(c);
                    if r.len() >= min_samples {
                        out.extend(std::iter::repeat_n(true, r.len()));
                        continue;
                    }
                    w.seek(c);
                    let within_reach: usize = (0..w.columns())
                        .map(|j| (g.starts[w.hi[j]] - g.starts[w.lo[j]]) as usize)
                        .sum();
                    if within_reach < min_samples {
                        // Too few points in the 5³ cells for any of them to be core.
                        out.extend(std::iter::repeat_n(false, r.len()));
                        continue;
                    }
                    for i in r {
                        let p = point(g, i);
                        let mut count = 0;
                        let mut core = false;
                        for j in 0..w.columns() {
                            let run =
                                Run::of(g, g.starts[w.lo[j]] as usize..g.starts[w.hi[j]] as usize);
                            count += run.count_within(p, e);
                            if count >= min_samples {
                                core = true;
                                break;
                            }
                        }
                        out.push(core);
                    }
                }
                out.into_iter()
            })
            .collect()
    };

    // Put the cores of each cell first (stable), so cell c's cores are starts[c]..+ncore[c].
    let ncore: Vec<u32> = {
        let pb: Vec<usize> = bounds.iter().map(|&c| g.starts[c] as usize).collect();
        let starts = &g.starts;
        let bounds = &bounds;
        let core_sorted = &core_sorted;
        split_by(&mut g.order, &pb)
            .into_par_iter()
            .zip(split_by(&mut g.x, &pb))
            .zip(split_by(&mut g.y, &pb))
            .zip(split_by(&mut g.z, &pb))
            .enumerate()
            .flat_map_iter(|(b, (((o, x), y), z))| {
                let base = pb[b];
                let mut tmp: Vec<(u32, f32, f32, f32)> = Vec::new();
                let mut nc = Vec::with_capacity(bounds[b + 1] - bounds[b]);
                for c in bounds[b]..bounds[b + 1] {
                    let r = starts[c] as usize..starts[c + 1] as usize;
                    let k = core_sorted[r.clone()].iter().filter(|&&v| v).count();
                    nc.push(k as u32);
                    if k == 0 || k == r.len() {
                        continue;
                    }
                    tmp.clear();
                    for pass in [true, false] {
                        for i in r.clone() {
                            if core_sorted[i] == pass {
                                let l = i - base;
                                tmp.push((o[l], x[l], y[l], z[l]));
                            }
                        }
                    }
                    for (t, i) in tmp.iter().zip(r) {
                        let l = i - base;
                        (o[l], x[l], y[l], z[l]) = *t;
                    }
                }
                nc.into_iter()
            })
            .collect()
    };
    drop(core_sorted);
    let g = &g;
    let ncore = &ncore;
    let cores = |c: usize| g.starts[c] as usize..g.starts[c] as usize + ncore[c] as usize;

    // Bounding box of each cell's cores: pairs of cells whose boxes are > ε apart cannot connect.
    let core_box: Vec<[f32; 6]> = (0..ncells)
        .into_par_iter()
        .map(|c| {
            let mut bx = [f32::INFINITY, f32::INFINITY, f32::INFINITY, 0.0, 0.0, 0.0];
            bx[3..].fill(f32::NEG_INFINITY);
            for i in cores(c) {
                let p = point(g, i);
                for k in 0..3 {
                    bx[k] = bx[k].min(p[k]);
                    bx[k + 3] = bx[k + 3].max(p[k]);
                }
            }
            bx
        })
        .collect();
    // Squared gap between two boxes, rounded down a little (a lower bound, used to prune only).
    let box_gap2 = |a: &[f32; 6], b: &[f32; 6]| -> f64 {
        let mut s = 0.0;
        for k in 0..3 {
            let gap =
                (f64::from(b[k]) - f64::from(a[k + 3])).max(f64::from(a[k]) - f64::from(b[k + 3]));
            if gap > 0.0 {
                s += gap * gap;
            }
        }
        s * (1.0 - 1e-9)
    };

    // 3. Union–find over cells with cores; cores of a cell are connected by construction.
    let uf = UnionFind::new(ncells);
    (0..nblocks).into_par_iter().for_each(|b| {
        let (c0, c1) = (bounds[b], bounds[b + 1]);
        let mut w = Walker::new(g, 2, c0);
        // Each pair once, from its lower cell: the centre column and those after it in key order.
        let forward: Vec<usize> = (0..w.columns()).filter(|&j| w.offset(j) >= 0).collect();
        for c in c0..c1 {
            if ncore[c] == 0 {
                continue;
            }
            w.seek(c);
            let rc = Run::of(g, cores(c));
            for &j in &forward {
                for d in w.lo[j].max(c + 1)..w.hi[j] {
                    if ncore[d] == 0
                        || box_gap2(&core_box[c], &core_box[d]) > e.e2
                        || uf.find(c as u32) == uf.find(d as u32)
                    {
                        continue;
                    }
                    let bd = &core_box[d];
                    let rd = Run::of(g, cores(d));
                    let connected = (0..rc.x.len()).any(|i| {
                        let p = [rc.x[i], rc.y[i], rc.z[i]];
                        let pb = [p[0], p[1], p[2], p[0], p[1], p[2]];
                        box_gap2(&pb, bd) <= e.e2 && rd.any_within(p, e)
                    });
                    if connected {
                        uf.union(c as u32, d as u32);
                    }
                }
            }
        }
    });

    // Cluster numbering by lowest input index of a core point.
    let cell_min: Vec<u32> = (0..ncells)
        .into_par_iter()
        .map(|c| g.order[cores(c)].iter().copied().min().unwrap_or(u32::MAX))
        .collect();
    let roots: Vec<u32> = (0..ncells as u32)
        .into_par_iter()
        .map(|c| uf.find(c))
        .collect();
    let mut comp_min = vec![u32::MAX; ncells];
    for c in 0..ncells {
        let r = roots[c] as usize;
        comp_min[r] = comp_min[r].min(cell_min[c]);
    }
    let mut comps: Vec<(u32, u32)> = (0..ncells)
        .filter(|&c| roots[c] as usize == c && comp_min[c] != u32::MAX)
        .map(|c| (comp_min[c], c as u32))
        .collect();
    comps.sort_unstable();
    let mut cluster_of_root = vec![-1i32; ncells];
    for (id, &(_, r)) in comps.iter().enumerate() {
        cluster_of_root[r as usize] = id as i32;
    }
    let cell_cluster: Vec<i32> = (0..ncells)
        .map(|c| cluster_of_root[roots[c] as usize])
        .collect();
    drop((roots, comp_min, cell_min, cluster_of_root, core_box));

    // 4. Labels in sorted order; border points take their lowest-index core neighbour's cluster.
    let cell_cluster = &cell_cluster;
    let sorted_labels: Vec<i32> = (0..nblocks)
        .into_par_iter()
        .flat_map_iter(|b| {
            let (c0, c1) = (bounds[b], bounds[b + 1]);
            let mut out = Vec::with_capacity(g.starts[c1] as usize - g.starts[c0] as usize);
            let mut w = Walker::new(g, 2, c0);
            for c in c0..c1 {
                let r = g.range(c);
                let nc = ncore[c] as usize;
                out.extend(std::iter::repeat_n(cell_cluster[c], nc));
                if nc == r.len() {
                    continue;
                }
                w.seek(c);
                for i in r.start + nc..r.end {
                    let p = point(g, i);
                    let mut best = (u32::MAX, -1i32);
                    for j in 0..w.columns() {
                        let cells = w.lo[j]..w.hi[j];
                        for (d, &cl) in cells.clone().zip(&cell_cluster[cells]) {
                            let rc = cores(d);
                            let run = Run::of(g, rc.clone());
                            for (t, &oi) in g.order[rc].iter().enumerate() {
                                if oi < best.0 && run.within(t, p, e) {
                                    best = (oi, cl);
                                }
                            }
                        }
                    }
                    out.push(best.1);
                }
            }
            out.into_iter()
        })
        .collect();

    let mut labels = vec![-1i32; n];
    let mut core = vec![false; n];
    for (c, &nc) in ncore.iter().enumerate() {
        let nc = nc as usize;
        for (j, i) in g.range(c).enumerate() {
            let oi = g.order[i] as usize;
            labels[oi] = sorted_labels[i];
            core[oi] = j < nc;
        }
    }
    let n_core = ncore.iter().map(|&k| k as usize).sum::<usize>();
    let n_noise = labels.iter().filter(|&&l| l < 0).count();
    DbscanResult {
        labels,
        core,
        stats: DbscanStats {
            core: n_core,
            border: n - n_core - n_noise,
            noise: n_noise,
            clusters: comps.len(),
            cells: ncells,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Textbook O(n²) DBSCAN core set + core partition, for small inputs.
    fn brute(points: &[[f32; 3]], cfg: &DbscanConfig) -> (Vec<bool>, Vec<i32>) {
        let n = points.len();
        let e2 = cfg.eps * cfg.eps;
        let nb = |i: usize| (0..n).filter(move |&j| dist2(&points[i], &points[j]) <= e2);
        let core: Vec<bool> = (0..n).map(|i| nb(i).count() >= cfg.min_samples).collect();
        let mut lab = vec![-1i32; n];
        let mut next = 0;
        for i in 0..n {
            if !core[i] || lab[i] >= 0 {
                continue;
            }
            let mut stack = vec![i];
            lab[i] = next;
            while let Some(p) = stack.pop() {
                for q in nb(p) {
                    if core[q] && lab[q] < 0 {
                        lab[q] = next;
                        stack.push(q);
                    }
                }
            }
            next += 1;
        }
        (core, lab)
    }

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    #[test]
    fn matches_brute_force_on_random_blobs() {
        let mut s = 7u64;
        let mut pts = Vec::new();
        for b in 0..6 {
            let c = [b as f32 * 0.07, (b % 2) as f32 * 0.05, 0.0];
            for _ in 0..150 {
                pts.push([
                    c[0] + 0.04 * lcg(&mut s),
                    c[1] + 0.04 * lcg(&mut s),
                    c[2] + 0.04 * lcg(&mut s),
                ]);
            }
        }
        for _ in 0..200 {
            pts.push([lcg(&mut s), lcg(&mut s), lcg(&mut s)]);
        }
        let cfg = DbscanConfig {
            eps: 0.012,
            min_samples: 6,
        };
        let r = dbscan_full(&pts, &cfg);
        let (core, lab) = brute(&pts, &cfg);
        assert_eq!(r.core, core);
        for i in 0..pts.len() {
            if core[i] {
                assert_eq!(r.labels[i], lab[i], "core point {i}");
            } else if r.labels[i] >= 0 {
                // border: must be within eps of a core point of its cluster
                assert!((0..pts.len()).any(|j| core[j]
                    && r.labels[j] == r.labels[i]
                    && dist2(&pts[i], &pts[j]) <= cfg.eps * cfg.eps));
            }
        }
        assert!(r.stats.clusters >= 2);
    }

    #[test]
    fn edge_cases() {
        let cfg = DbscanConfig {
            eps: 0.25,
            min_samples: 3,
        };
        // Exactly eps apart on a line: each interior point has 3 points within eps (itself + 2).
        let line: Vec<[f32; 3]> = (0..5).map(|i| [i as f32 * 0.25, 0.0, 0.0]).collect();
        let r = dbscan_full(&line, &cfg);
        assert_eq!(r.core, vec![false, true, true, true, false]);
        assert_eq!(r.labels, vec![0, 0, 0, 0, 0]);
        // All noise, empty, NaN.
        assert_eq!(dbscan(&[], &cfg), Vec::<i32>::new());
        let far = vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]];
        assert_eq!(dbscan(&far, &cfg), vec![-1, -1, -1]);
        // Duplicates form a cluster.
        let dup = vec![[1.0f32, 2.0, 3.0]; 4];
        assert_eq!(dbscan(&dup, &cfg), vec![0; 4]);
    }
}
