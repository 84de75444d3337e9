//! A single-threaded DBSCAN for the many small inputs of the P7 visibility rule (one per mask
//! instance per photo: ~13 000 calls of a few hundred points on the benchmark scene).
//!
//! It computes exactly the labels of [`cluster::dbscan::dbscan`] — same definition, same
//! conventions — without its parallel set-up (rayon tasks, hash tables sized for millions of
//! points), which dominates on inputs this small. The photos themselves run in parallel, so one
//! thread per candidate is the right grain.
//!
//! ## Definition (identical to `cluster::dbscan`)
//! Neighbours: `‖p − q‖ ≤ ε` with `d² = (Δx² + Δy²) + Δz²` of the f32 coordinates widened to
//! f64, compared with `ε²` in f64. Core: at least `min_samples` points within ε, the point
//! itself included. Clusters: connected components of cores within ε of each other, numbered
//! 0, 1, … by their lowest-index core point. A non-core point within ε of a core takes the
//! cluster of its lowest-index core neighbour; everything else (and every non-finite point) is
//! noise, −1. Invalid parameters (ε ≤ 0 or not finite, `min_samples` = 0) make every point noise.
//!
//! ## Algorithm
//! Cells of side `s = ε/2·(1 + 1e-6)` (cell diagonal ≈ 0.87 ε, so the points of one cell are
//! mutual neighbours and a cell holding ≥ `min_samples` points is all core); points sorted by
//! packed cell key; the 5×5×5 neighbourhood of a cell is 25 binary searches, each followed by a
//! scan of up to 5 consecutive z cells. Union–find over cells: two cells with cores are joined
//! when some pair of their cores lies within ε.

use cluster::dbscan::{DbscanConfig, dbscan};

/// Bits per axis of a packed cell key; inputs spanning more cells fall back to
/// [`cluster::dbscan::dbscan`].
const KEY_BITS: u32 = 21;
const KEY_MASK: u64 = (1 << KEY_BITS) - 1;

#[inline(always)]
fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = f64::from(a[0]) - f64::from(b[0]);
    let dy = f64::from(a[1]) - f64::from(b[1]);
    let dz = f64::from(a[2]) - f64::from(b[2]);
    dx * dx + dy * dy + dz * dz
}

#[inline]
fn pack(x: u64, y: u64, z: u64) -> u64 {
    (x << (2 * KEY_BITS)) | (y << KEY_BITS) | z
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let g = parent[parent[a as usize] as usize];
        parent[a as usize] = g;
        a = g;
    }
    a
}

/// DBSCAN labels of `points` (−1 noise, clusters 0.. by lowest-index core point), equal to
/// [`cluster::dbscan::dbscan`]`(points, cfg)`; see the module docs.
pub fn small_dbscan(points: &[[f32; 3]], cfg: &DbscanConfig) -> Vec<i32> {
    let n = points.len();
    if cfg.validate().is_err() || n == 0 {
        return vec![-1; n];
    }
    let eps2 = cfg.eps * cfg.eps;
    let min_samples = cfg.min_samples;
    let cell = cfg.eps * 0.5 * (1.0 + 1e-6);
    let finite = |p: &[f32; 3]| p.iter().all(|v| v.is_finite());
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points.iter().filter(|p| finite(p)) {
        for k in 0..3 {
            lo[k] = lo[k].min(f64::from(p[k]));
            hi[k] = hi[k].max(f64::from(p[k]));
        }
    }
    if lo[0] > hi[0] {
        return vec![-1; n];
    }
    // Cell coordinates start at 2 so that c − 2 never underflows.
    let span = (0..3)
        .map(|k| ((hi[k] - lo[k]) / cell).floor() + 5.0)
        .fold(0.0f64, f64::max);
    if span >= KEY_MASK as f64 {
        return dbscan(points, cfg);
    }
    let coord = |v: f32, k: usize| (((f64::from(v) - lo[k]) / cell).floor() as u64) + 2;
    // (key, original index), sorted by key then index.
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .filter(|(_, p)| finite(p))
        .map(|(i, p)| {
            (
                pack(coord(p[0], 0), coord(p[1], 1), coord(p[2], 2)),
                i as u32,
            )
        })
        .collect();
    keyed.sort_unstable();
    let m = keyed.len();
    let pts: Vec<[f32; 3]> = keyed.iter().map(|&(_, i)| points[i as usize]).collect();
    // Cells: keys and start offsets into the sorted order.
    let mut keys: Vec<u64> = Vec::new();
    let mut starts: Vec<u32> = Vec::new();
    for (s, &(k, _)) in keyed.iter().enumerate() {
        if keys.last() != Some(&k) {
            keys.push(k);
            starts.push(s as u32);
        }
    }
    let ncells = keys.len();
    starts.push(m as u32);
    let range = |c: usize| starts[c] as usize..starts[c + 1] as usize;
    // The occupied cells of the 5×5×5 neighbourhood of each cell: the cell itself first, then
    // the adjacent ring, then the outer ring (so that counts to `min_samples` stop early).
    let mut nb_start = Vec::with_capacity(ncells + 1);
    let mut nb: Vec<u32> = Vec::new();
    let mut rings: [Vec<u32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for &k in &keys {
        nb_start.push(nb.len() as u32);
        let (x, y, z) = (
            k >> (2 * KEY_BITS),
            (k >> KEY_BITS) & KEY_MASK,
            k & KEY_MASK,
        );
        rings.iter_mut().for_each(Vec::clear);
        for nx in x - 2..=x + 2 {
            for ny in y - 2..=y + 2 {
                let first = pack(nx, ny, z - 2);
                let last = pack(nx, ny, z + 2);
                let mut d = keys.partition_point(|&q| q < first);
                while d < ncells && keys[d] <= last {
                    let nz = keys[d] & KEY_MASK;
                    let r = nx.abs_diff(x).max(ny.abs_diff(y)).max(nz.abs_diff(z)) as usize;
                    rings[r].push(d as u32);
                    d += 1;
                }
            }
        }
        for r in &rings {
            nb.extend_from_slice(r);
        }
    }
    nb_start.push(nb.len() as u32);
    let neighbours = |c: usize| &nb[nb_start[c] as usize..nb_start[c + 1] as usize];

    // Core flags (sorted order).
    let mut core = vec![false; m];
    for c in 0..ncells {
        let r = range(c);
        if r.len() >= min_samples {
            core[r].fill(true);
            continue;
        }
        // Every point of the cell is a neighbour (cell diagonal < ε).
        let own = r.len();
        for i in r {
            let p = &pts[i];
            let mut count = own;
            'count: for &d in &neighbours(c)[1..] {
                for q in &pts[range(d as usize)] {
                    if dist2(p, q) <= eps2 {
                        count += 1;
                        if count >= min_samples {
                            break 'count;
                        }
                    }
                }
            }
            core[i] = count >= min_samples;
        }
    }
    // Cores of each cell, as sorted positions.
    let cores_of: Vec<Vec<u32>> = (0..ncells)
        .map(|c| range(c).filter(|&i| core[i]).map(|i| i as u32).collect())
        .collect();
    // Union–find over cells with cores.
    let mut parent: Vec<u32> = (0..ncells as u32).collect();
    for c in 0..ncells {
        if cores_of[c].is_empty() {
            continue;
        }
        for &d in neighbours(c) {
            let d = d as usize;
            if d <= c || cores_of[d].is_empty() {
                continue;
            }
            let (rc, rd) = (find(&mut parent, c as u32), find(&mut parent, d as u32));
            if rc == rd {
                continue;
            }
            let connected = cores_of[c].iter().any(|&i| {
                let p = &pts[i as usize];
                cores_of[d]
                    .iter()
                    .any(|&j| dist2(p, &pts[j as usize]) <= eps2)
            });
            if connected {
                let (a, b) = (rc.min(rd), rc.max(rd));
                parent[b as usize] = a;
            }
        }
    }
    // Cluster numbering by the lowest original index of a core point of each component.
    let mut comp_min = vec![u32::MAX; ncells];
    for (c, cores) in cores_of.iter().enumerate() {
        if let Some(mn) = cores.iter().map(|&i| keyed[i as usize].1).min() {
            let r = find(&mut parent, c as u32) as usize;
            comp_min[r] = comp_min[r].min(mn);
        }
    }
    let mut comps: Vec<(u32, usize)> = (0..ncells)
        .filter(|&c| comp_min[c] != u32::MAX)
        .map(|c| (comp_min[c], c))
        .collect();
    comps.sort_unstable();
    let mut cluster_of_root = vec![-1i32; ncells];
    for (id, &(_, r)) in comps.iter().enumerate() {
        cluster_of_root[r] = id as i32;
    }
    let cell_cluster: Vec<i32> = (0..ncells)
        .map(|c| cluster_of_root[find(&mut parent, c as u32) as usize])
        .collect();
    // Labels: cores take their cell's cluster, borders their lowest-index core neighbour's.
    let mut labels = vec![-1i32; n];
    for c in 0..ncells {
        for i in range(c) {
            let oi = keyed[i].1 as usize;
            if core[i] {
                labels[oi] = cell_cluster[c];
                continue;
            }
            let p = &pts[i];
            let mut best = (u32::MAX, -1i32);
            for &d in neighbours(c) {
                let d = d as usize;
                for &j in &cores_of[d] {
                    let oj = keyed[j as usize].1;
                    if oj < best.0 && dist2(p, &pts[j as usize]) <= eps2 {
                        best = (oj, cell_cluster[d]);
                    }
                }
            }
            labels[oi] = best.1;
        }
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn check(points: &[[f32; 3]], eps: f64, min_samples: usize) {
        let cfg = DbscanConfig { eps, min_samples };
        assert_eq!(small_dbscan(points, &cfg), dbscan(points, &cfg));
    }

    #[test]
    fn equals_cluster_dbscan_on_random_blobs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..60 {
            let n = rng.random_range(0..600);
            let blobs = rng.random_range(1..5);
            let centres: Vec<[f32; 3]> = (0..blobs)
                .map(|_| {
                    [
                        rng.random_range(-0.2..0.2),
                        rng.random_range(-0.2..0.2),
                        rng.random_range(-0.2..0.2),
                    ]
                })
                .collect();
            let spread = rng.random_range(0.005f32..0.05);
            let pts: Vec<[f32; 3]> = (0..n)
                .map(|_| {
                    let c = centres[rng.random_range(0..blobs)];
                    [
                        c[0] + rng.random_range(-spread..spread),
                        c[1] + rng.random_range(-spread..spread),
                        c[2] + rng.random_range(-spread..spread),
                    ]
                })
                .collect();
            let ms = 1 + trial % 15;
            check(&pts, 0.03, ms);
            check(&pts, 0.011, ms);
        }
    }

    #[test]
    fn equals_cluster_dbscan_on_lattices_at_exactly_eps() {
        // Points exactly ε apart are neighbours (inclusive), as in cluster::dbscan.
        let pts: Vec<[f32; 3]> = (0..200)
            .map(|i| {
                [
                    (i % 10) as f32 * 0.25,
                    (i / 10 % 5) as f32 * 0.25,
                    (i / 50) as f32 * 0.25,
                ]
            })
            .collect();
        for ms in 1..9 {
            check(&pts, 0.25, ms);
        }
    }

    #[test]
    fn non_finite_points_are_noise_and_bad_parameters_give_noise() {
        let mut pts: Vec<[f32; 3]> = (0..40).map(|i| [i as f32 * 0.001, 0.0, 0.0]).collect();
        pts[3] = [f32::NAN, 0.0, 0.0];
        pts[7] = [0.0, f32::INFINITY, 0.0];
        check(&pts, 0.03, 5);
        let l = small_dbscan(
            &pts,
            &DbscanConfig {
                eps: 0.03,
                min_samples: 5,
            },
        );
        assert_eq!((l[3], l[7]), (-1, -1));
        assert!(
            l.iter()
                .enumerate()
                .all(|(i, &v)| i == 3 || i == 7 || v == 0)
        );
        assert_eq!(
            small_dbscan(
                &pts,
                &DbscanConfig {
                    eps: -1.0,
                    min_samples: 5
                }
            ),
            vec![-1; 40]
        );
        assert!(small_dbscan(&[], &DbscanConfig::default()).is_empty());
    }

    #[test]
    fn wide_inputs_fall_back_and_still_agree() {
        // 2^21 cells of 1.5 cm are ~31 km: a pair of far-apart groups takes the fallback path.
        let mut pts: Vec<[f32; 3]> = (0..30).map(|i| [i as f32 * 0.005, 0.0, 0.0]).collect();
        pts.extend((0..30).map(|i| [40_000.0 + i as f32 * 0.005, 0.0, 0.0]));
        check(&pts, 0.03, 4);
    }
}
