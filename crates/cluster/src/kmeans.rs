//! K-means (Lloyd) with K-means++ initialisation and a fixed seed, used to split a cluster
//! predicted to hold K apples into K detections (P4 §2.3.5, P5 §2.2.3; MATLAB `kmeans`, whose
//! default is also k-means++).
//!
//! Deterministic: the seed drives a `ChaCha8Rng`; ties in the assignment go to the lowest
//! centroid index; iterations stop when no label changes (or after [`MAX_ITER`]). An emptied
//! cluster keeps its previous centroid. Runs single-threaded: a cluster is small, and the
//! pipeline parallelises over clusters.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Maximum number of Lloyd iterations.
pub const MAX_ITER: usize = 100;

/// The outcome of [`kmeans`].
#[derive(Debug, Clone, PartialEq)]
pub struct KMeans {
    /// Cluster of each point, `0..k`.
    pub labels: Vec<u32>,
    /// Centroids.
    pub centroids: Vec<[f64; 3]>,
    /// Lloyd iterations run.
    pub iterations: usize,
    /// Sum of squared distances of the points to their centroid [m²].
    pub inertia: f64,
}

#[inline]
fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let x = a[0] - b[0];
    let y = a[1] - b[1];
    let z = a[2] - b[2];
    x * x + y * y + z * z
}

/// K-means++ seeding of `k` (`1..=points.len()`) centres from `seed`.
fn seeded(points: &[[f64; 3]], k: usize, seed: u64) -> Vec<[f64; 3]> {
    let n = points.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // K-means++ seeding: first centre uniform, then proportional to D².
    let mut centroids: Vec<[f64; 3]> = Vec::with_capacity(k);
    centroids.push(points[rng.random_range(0..n)]);
    let mut dmin: Vec<f64> = points.iter().map(|p| d2(p, &centroids[0])).collect();
    while centroids.len() < k {
        let total: f64 = dmin.iter().sum();
        let next = if total > 0.0 {
            let mut t = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, &d) in dmin.iter().enumerate() {
                if t < d {
                    pick = i;
                    break;
                }
                t -= d;
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        let c = points[next];
        centroids.push(c);
        for (dm, p) in dmin.iter_mut().zip(points) {
            *dm = dm.min(d2(p, &c));
        }
    }
    centroids
}

/// K-means of `points` into `k` clusters (k is clamped to `1..=points.len()`).
pub fn kmeans(points: &[[f64; 3]], k: usize, seed: u64) -> KMeans {
    let n = points.len();
    if n == 0 {
        return KMeans {
            labels: Vec::new(),
            centroids: Vec::new(),
            iterations: 0,
            inertia: 0.0,
        };
    }
    let k = k.clamp(1, n);
    let mut centroids = seeded(points, k, seed);
    let mut labels = vec![u32::MAX; n];
    // K ≤ 4 (the splits of the pipeline): the same Lloyd loop on fixed-size arrays (unrolled
    // assignment, no heap in the loop); the arithmetic and its order are those of the general
    // loop, so the results are identical.
    let (iterations, inertia) = match k {
        1 => lloyd_fixed::<1>(points, &mut centroids, &mut labels),
        2 => lloyd_fixed::<2>(points, &mut centroids, &mut labels),
        3 => lloyd_fixed::<3>(points, &mut centroids, &mut labels),
        4 => lloyd_fixed::<4>(points, &mut centroids, &mut labels),
        _ => lloyd(points, &mut centroids, &mut labels),
    };
    KMeans {
        labels,
        centroids,
        iterations,
        inertia,
    }
}

/// Lloyd iterations from `centroids` (any K); returns the iterations run and the inertia.
fn lloyd(points: &[[f64; 3]], centroids: &mut [[f64; 3]], labels: &mut [u32]) -> (usize, f64) {
    let k = centroids.len();
    let mut iterations = 0;
    let mut sums = vec![[0.0f64; 3]; k];
    let mut counts = vec![0usize; k];
    // One pass per Lloyd iteration: assign each point and accumulate the sums of the new
    // clusters (and the inertia against the current centroids) at the same time.
    let inertia = loop {
        iterations += 1;
        let mut changed = false;
        let mut inertia = 0.0;
        sums.iter_mut().for_each(|s| *s = [0.0; 3]);
        counts.iter_mut().for_each(|c| *c = 0);
        for (l, p) in labels.iter_mut().zip(points) {
            let mut best = 0usize;
            let mut bd = d2(p, &centroids[0]);
            for (j, c) in centroids.iter().enumerate().skip(1) {
                let d = d2(p, c);
                if d < bd {
                    bd = d;
                    best = j;
                }
            }
            inertia += bd;
            if *l != best as u32 {
                *l = best as u32;
                changed = true;
            }
            let s = &mut sums[best];
            s[0] += p[0];
            s[1] += p[1];
            s[2] += p[2];
            counts[best] += 1;
        }
        if !changed || iterations >= MAX_ITER {
            break inertia;
        }
        for j in 0..k {
            if counts[j] > 0 {
                let c = counts[j] as f64;
                centroids[j] = [sums[j][0] / c, sums[j][1] / c, sums[j][2] / c];
            }
        }
    };
    (iterations, inertia)
}

/// [`lloyd`] for `K == centroids.len()` known at compile time, with the same results bit for
/// bit in less work:
/// - the assignment is branchless (`d < bd` selects, so ties and NaN go as in [`lloyd`]);
/// - the sums of the new clusters are taken in a second pass over the labels, and only when
///   another iteration follows (the last iteration's sums were never used). Each cluster's sum
///   still adds its points in point order from +0.0; the other clusters' points add an exact
///   +0.0, which changes no sum (a sum that starts at +0.0 is never −0.0);
/// - the inertia is summed once, after the last iteration, over the same `d2(p, c_label)` values
///   in the same point order as [`lloyd`] sums its `bd`.
fn lloyd_fixed<const K: usize>(
    points: &[[f64; 3]],
    centroids: &mut [[f64; 3]],
    labels: &mut [u32],
) -> (usize, f64) {
    let mut cen = [[0.0f64; 3]; K];
    cen.copy_from_slice(centroids);
    let mut iterations = 0;
    loop {
        iterations += 1;
        let mut changed = false;
        for (l, p) in labels.iter_mut().zip(points) {
            let mut best = 0u32;
            let mut bd = d2(p, &cen[0]);
            for (j, c) in cen.iter().enumerate().skip(1) {
                let d = d2(p, c);
                let closer = d < bd;
                bd = if closer { d } else { bd };
                best = if closer { j as u32 } else { best };
            }
            changed |= *l != best;
            *l = best;
        }
        if !changed || iterations >= MAX_ITER {
            break;
        }
        let mut sums = [[0.0f64; 3]; K];
        let mut counts = [0usize; K];
        for (&l, p) in labels.iter().zip(points) {
            for (j, s) in sums.iter_mut().enumerate() {
                let mine = l == j as u32;
                s[0] += if mine { p[0] } else { 0.0 };
                s[1] += if mine { p[1] } else { 0.0 };
                s[2] += if mine { p[2] } else { 0.0 };
            }
            counts[l as usize] += 1;
        }
        for j in 0..K {
            if counts[j] > 0 {
                let c = counts[j] as f64;
                cen[j] = [sums[j][0] / c, sums[j][1] / c, sums[j][2] / c];
            }
        }
    }
    let inertia = labels
        .iter()
        .zip(points)
        .fold(0.0f64, |acc, (&l, p)| acc + d2(p, &cen[l as usize]));
    centroids.copy_from_slice(&cen);
    (iterations, inertia)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_two_blobs_deterministically() {
        let mut pts = Vec::new();
        for i in 0..50 {
            let t = i as f64 * 0.001;
            pts.push([t, 0.0, 0.0]);
            pts.push([1.0 + t, 0.0, 0.0]);
        }
        let a = kmeans(&pts, 2, 42);
        let b = kmeans(&pts, 2, 42);
        assert_eq!(a, b);
        for i in 0..50 {
            assert_eq!(a.labels[2 * i], a.labels[0]);
            assert_eq!(a.labels[2 * i + 1], a.labels[1]);
        }
        assert_ne!(a.labels[0], a.labels[1]);
        assert_eq!(kmeans(&pts[..1], 3, 0).centroids.len(), 1);
        assert!(kmeans(&[], 2, 0).labels.is_empty());
    }

    #[test]
    fn fixed_k_loops_match_the_general_loop() {
        // Points in three blobs with a deterministic jitter; every K of the fixed loops gives
        // the labels, centroids, iterations and inertia of the general loop, bit for bit.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pts: Vec<[f64; 3]> = (0..600)
            .map(|i| {
                let c = (i % 3) as f64 * 0.08;
                [
                    c + rng.random::<f64>() * 0.05,
                    rng.random::<f64>() * 0.05,
                    c * 0.5 + rng.random::<f64>() * 0.05,
                ]
            })
            .collect();
        for k in 1..=4 {
            for seed in 0..5 {
                let fast = kmeans(&pts, k, seed);
                // The general loop from the same seeding.
                let mut cen = seeded(&pts, k, seed);
                let mut labels = vec![u32::MAX; pts.len()];
                let (it, inertia) = lloyd(&pts, &mut cen, &mut labels);
                assert_eq!(fast.labels, labels, "k {k} seed {seed}");
                assert_eq!(fast.centroids, cen);
                assert_eq!(fast.iterations, it);
                assert_eq!(fast.inertia.to_bits(), inertia.to_bits());
            }
        }
    }
}
