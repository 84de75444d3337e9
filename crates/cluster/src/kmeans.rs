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
    let mut labels = vec![u32::MAX; n];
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
    KMeans {
        labels,
        centroids,
        iterations,
        inertia,
    }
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
}
