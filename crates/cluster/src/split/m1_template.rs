//! M1 — template matching (P4 §2.3.5 method 1, Fig. 4): the cluster is projected onto four planes
//! — front (x–z), side (y–z), top (x–y) and the plane of its two principal axes — as reflectance
//! images of 4 × 4 mm pixels (mean R of the points falling in a pixel, 0 where empty); each image
//! is convolved with a 20 × 20 Gaussian of σ = 3.5 px (80 × 80 mm, the size of an apple; MATLAB
//! `fspecial('gaussian', [20 20], 3.5)`, centred between pixels, zero padding) and its regional
//! maxima (8-connected plateaus higher than all their neighbours, MATLAB `imregionalmax`) are
//! counted. K = the largest count over the four planes, at least 1.
//!
//! The front/side/top planes use the cloud's axes (x, y horizontal, z up); for a row not aligned
//! with x or y the principal-axes plane still sees the cluster face-on.

use nalgebra::{Matrix3, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Template-matching parameters (P4 values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct M1Config {
    /// Pixel size [m].
    pub pixel: f64,
    /// Gaussian window [px].
    pub window: usize,
    /// Gaussian σ [px].
    pub sigma: f64,
    /// Largest image side [px]; bigger clusters are clipped to it (a guard against runaway
    /// clusters, 2 m at 4 mm).
    pub max_side: usize,
    /// Maxima shallower than this share of the image maximum are ignored (h-maxima, MATLAB
    /// `imhmax`): the reflectance noise of the points leaves ripples of ~1 % on the smoothed
    /// image that `imregionalmax` alone would count. Ours; P4 does not state one. 0 = off.
    pub h_fraction: f64,
}

impl Default for M1Config {
    fn default() -> Self {
        M1Config {
            pixel: 0.004,
            window: 20,
            sigma: 3.5,
            max_side: 500,
            h_fraction: 0.05,
        }
    }
}

/// Number of regional maxima per plane (front, side, top, principal) and K = their maximum.
pub fn count_maxima(points: &[[f64; 3]], reflectance: &[f32], cfg: &M1Config) -> ([u32; 4], u32) {
    if points.is_empty() {
        return ([0; 4], 1);
    }
    let n = points.len() as f64;
    let mut mean = [0.0; 3];
    for p in points {
        for k in 0..3 {
            mean[k] += p[k] / n;
        }
    }
    let mut c = Matrix3::zeros();
    for p in points {
        let d = nalgebra::Vector3::new(p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
        c += d * d.transpose();
    }
    let e = SymmetricEigen::new(c);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let a1 = e.eigenvectors.column(idx[0]).into_owned();
    let a2 = e.eigenvectors.column(idx[1]).into_owned();
    let kernel = gaussian_1d(cfg.window, cfg.sigma);
    let mut counts = [0u32; 4];
    for (plane, count) in counts.iter_mut().enumerate() {
        let uv: Vec<(f64, f64)> = points
            .iter()
            .map(|p| {
                let d = [p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]];
                match plane {
                    0 => (d[0], d[2]),
                    1 => (d[1], d[2]),
                    2 => (d[0], d[1]),
                    _ => (
                        a1[0] * d[0] + a1[1] * d[1] + a1[2] * d[2],
                        a2[0] * d[0] + a2[1] * d[1] + a2[2] * d[2],
                    ),
                }
            })
            .collect();
        let img = rasterise(&uv, reflectance, cfg, zero_margin(cfg.window));
        let mut sm = convolve(&img, &kernel);
        let top = sm.v.iter().copied().fold(0.0, f64::max);
        if cfg.h_fraction > 0.0 && top > 0.0 {
            sm = h_maxima_transform(&sm, cfg.h_fraction * top);
        }
        *count = regional_maxima(&sm);
    }
    let k = counts.iter().copied().max().unwrap_or(1).max(1);
    (counts, k)
}

/// A row-major image.
struct Image {
    w: usize,
    h: usize,
    v: Vec<f64>,
}

fn gaussian_1d(size: usize, sigma: f64) -> Vec<f64> {
    // fspecial: centre at (size−1)/2, normalised; the 2D kernel is the outer product.
    let c = (size as f64 - 1.0) / 2.0;
    let mut k: Vec<f64> = (0..size)
        .map(|i| (-((i as f64 - c).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// The empty margin around the occupied pixels: the smoothed image reaches `window/2` pixels
/// beyond them on each side, and one more ring of zeros keeps the background connected, so
/// a wider margin adds only zeros that change neither the smoothing, the reconstruction nor
/// the maxima (`margin_does_not_change_the_counts`).
fn zero_margin(window: usize) -> usize {
    window / 2 + 2
}

fn rasterise(uv: &[(f64, f64)], refl: &[f32], cfg: &M1Config, pad: usize) -> Image {
    let (mut umin, mut vmin) = (f64::INFINITY, f64::INFINITY);
    let (mut umax, mut vmax) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for &(u, v) in uv {
        umin = umin.min(u);
        vmin = vmin.min(v);
        umax = umax.max(u);
        vmax = vmax.max(v);
    }
    let side = |ext: f64| (((ext / cfg.pixel).floor() as usize) + 1).min(cfg.max_side) + 2 * pad;
    let w = side(umax - umin);
    let h = side(vmax - vmin);
    let mut sum = vec![0.0; w * h];
    let mut cnt = vec![0u32; w * h];
    for (i, &(u, v)) in uv.iter().enumerate() {
        let x = (((u - umin) / cfg.pixel).floor() as usize).min(w - 2 * pad - 1) + pad;
        let y = (((v - vmin) / cfg.pixel).floor() as usize).min(h - 2 * pad - 1) + pad;
        let r = refl.get(i).map_or(1.0, |&r| f64::from(r));
        sum[y * w + x] += r;
        cnt[y * w + x] += 1;
    }
    let v = sum
        .iter()
        .zip(&cnt)
        .map(|(s, &c)| if c > 0 { s / f64::from(c) } else { 0.0 })
        .collect();
    Image { w, h, v }
}

/// Separable "same" convolution with zero padding; for an even window the centre is at
/// `size/2` (MATLAB `conv2(…, 'same')`). Each output sums its in-image taps in ascending kernel
/// order (the zero padding adds nothing), so the result does not depend on how the loops are
/// arranged: the vertical pass runs row by row over whole rows (contiguous, vectorisable), and
/// empty rows are skipped.
fn convolve(img: &Image, k: &[f64]) -> Image {
    const LANES: usize = 8;
    let (w, h) = (img.w, img.h);
    let s = k.len();
    let off = s / 2;
    // Taps j with 0 ≤ i + off − j < n, i.e. j ∈ [i + off + 1 − n, i + off] ∩ [0, s).
    let taps = |i: usize, n: usize| ((i + off + 1).saturating_sub(n), (i + off + 1).min(s));
    let mut tmp = vec![0.0; w * h];
    let mut row_used = vec![false; h];
    for y in 0..h {
        let row = &img.v[y * w..(y + 1) * w];
        if row.iter().all(|&v| v == 0.0) {
            continue;
        }
        row_used[y] = true;
        let out = &mut tmp[y * w..(y + 1) * w];
        let mut x = 0;
        while x < w {
            if x + LANES <= w && taps(x, w) == (0, s) && taps(x + LANES - 1, w) == (0, s) {
                // LANES outputs with every tap in range at once: the same sums in the same
                // order per output, as independent chains (not one add after another).
                let mut acc = [0.0f64; LANES];
                for (j, &kv) in k.iter().enumerate() {
                    let src = &row[x + off - j..x + off - j + LANES];
                    for (a, &r) in acc.iter_mut().zip(src) {
                        *a += kv * r;
                    }
                }
                out[x..x + LANES].copy_from_slice(&acc);
                x += LANES;
                continue;
            }
            let (j0, j1) = taps(x, w);
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate().take(j1).skip(j0) {
                acc += kv * row[x + off - j];
            }
            out[x] = acc;
            x += 1;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        let (j0, j1) = taps(y, h);
        let o = &mut out[y * w..(y + 1) * w];
        for (j, &kv) in k.iter().enumerate().take(j1).skip(j0) {
            let yy = y + off - j;
            if !row_used[yy] {
                // A zero row adds +0.0 to every sum: skipping it leaves the bits unchanged
                // (the sums are never −0.0: the image is non-negative).
                continue;
            }
            let src = &tmp[yy * w..(yy + 1) * w];
            for (a, &t) in o.iter_mut().zip(src) {
                *a += kv * t;
            }
        }
    }
    Image { w, h, v: out }
}

/// `imhmax`: morphological reconstruction by dilation of `img − h` under `img`, by Vincent's
/// hybrid algorithm (1993): one raster pass over the causal neighbours, one anti-raster pass over
/// the anti-causal ones that queues the pixels that can still raise a neighbour, then a FIFO
/// propagation. The reconstruction is unique and uses only min and max of the input values, so
/// the result is exactly that of iterating full 8-neighbour passes to stability.
fn h_maxima_transform(img: &Image, h: f64) -> Image {
    let (w, hgt) = (img.w, img.h);
    let mask = &img.v;
    let mut m: Vec<f64> = mask.iter().map(|v| v - h).collect();
    if w == 0 || hgt == 0 {
        return Image { w, h: hgt, v: m };
    }
    let idx = |x: usize, y: usize| y * w + x;
    // Raster pass: neighbours above and to the left.
    for y in 0..hgt {
        for x in 0..w {
            let p = idx(x, y);
            let mut best = m[p];
            if x > 0 {
                best = best.max(m[p - 1]);
            }
            if y > 0 {
                let up = p - w;
                best = best.max(m[up]);
                if x > 0 {
                    best = best.max(m[up - 1]);
                }
                if x + 1 < w {
                    best = best.max(m[up + 1]);
                }
            }
            m[p] = best.min(mask[p]);
        }
    }
    // Anti-raster pass: neighbours below and to the right; queue p when it can raise one of them.
    let mut queue = std::collections::VecDeque::new();
    let below = |x: usize, y: usize, out: &mut [usize; 4]| -> usize {
        let mut n = 0;
        if x + 1 < w {
            out[n] = idx(x + 1, y);
            n += 1;
        }
        if y + 1 < hgt {
            if x > 0 {
                out[n] = idx(x - 1, y + 1);
                n += 1;
            }
            out[n] = idx(x, y + 1);
            n += 1;
            if x + 1 < w {
                out[n] = idx(x + 1, y + 1);
                n += 1;
            }
        }
        n
    };
    let mut nb = [0usize; 4];
    for y in (0..hgt).rev() {
        for x in (0..w).rev() {
            let p = idx(x, y);
            let n = below(x, y, &mut nb);
            let mut best = m[p];
            for &q in &nb[..n] {
                best = best.max(m[q]);
            }
            m[p] = best.min(mask[p]);
            if nb[..n].iter().any(|&q| m[q] < m[p] && m[q] < mask[q]) {
                queue.push_back(p);
            }
        }
    }
    // Propagation.
    while let Some(p) = queue.pop_front() {
        let (x, y) = (p % w, p / w);
        for (dx, dy) in [
            (-1isize, -1isize),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            let (xx, yy) = (x as isize + dx, y as isize + dy);
            if xx < 0 || yy < 0 || xx as usize >= w || yy as usize >= hgt {
                continue;
            }
            let q = idx(xx as usize, yy as usize);
            if m[q] < m[p] && mask[q] != m[q] {
                m[q] = m[p].min(mask[q]);
                queue.push_back(q);
            }
        }
    }
    Image { w, h: hgt, v: m }
}

/// Number of 8-connected regional maxima with a positive value. (Pixels are visited by their
/// coordinates, the flood's stack holds coordinates: no division per pixel.)
fn regional_maxima(img: &Image) -> u32 {
    let (w, h) = (img.w, img.h);
    let v = &img.v;
    let mut seen = vec![false; v.len()];
    let mut count = 0;
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for y0 in 0..h {
        for x0 in 0..w {
            let start = y0 * w + x0;
            if seen[start] || v[start] <= 0.0 {
                continue;
            }
            let val = v[start];
            let mut is_max = true;
            stack.clear();
            stack.push((x0, y0));
            seen[start] = true;
            while let Some((px, py)) = stack.pop() {
                let (xa, xb) = (px.saturating_sub(1), (px + 1).min(w - 1));
                let (ya, yb) = (py.saturating_sub(1), (py + 1).min(h - 1));
                for y in ya..=yb {
                    for x in xa..=xb {
                        if x == px && y == py {
                            continue;
                        }
                        let q = y * w + x;
                        let u = v[q];
                        if u > val {
                            is_max = false;
                        } else if u == val && !seen[q] {
                            seen[q] = true;
                            stack.push((x, y));
                        }
                    }
                }
            }
            if is_max {
                count += 1;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shell(c: [f64; 3], r: f64, n: usize, out: &mut Vec<[f64; 3]>) {
        // Fibonacci sphere, front half (y < centre) only, as a scanner sees it.
        let ga = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let rr = (1.0 - z * z).sqrt();
            let (s, co) = (ga * i as f64).sin_cos();
            let p = [c[0] + r * rr * co, c[1] + r * rr * s, c[2] + r * z];
            if p[1] <= c[1] {
                out.push(p);
            }
        }
    }

    #[test]
    fn counts_one_and_two_apples() {
        let mut one = Vec::new();
        shell([0.0, 0.0, 0.0], 0.04, 1600, &mut one);
        let r1 = vec![66.0f32; one.len()];
        assert_eq!(count_maxima(&one, &r1, &M1Config::default()).1, 1);
        let mut two = one.clone();
        shell([0.085, 0.0, 0.0], 0.04, 1600, &mut two);
        let r2 = vec![66.0f32; two.len()];
        assert_eq!(count_maxima(&two, &r2, &M1Config::default()).1, 2);
    }

    /// The straightforward forms the fast ones replace: per-tap bounds checks, and full
    /// 8-neighbour raster / anti-raster passes repeated until stable.
    fn convolve_reference(img: &Image, k: &[f64]) -> Image {
        let (w, h) = (img.w, img.h);
        let off = k.len() / 2;
        let pass = |src: &[f64], horizontal: bool| -> Vec<f64> {
            let mut out = vec![0.0; w * h];
            for y in 0..h {
                for x in 0..w {
                    let mut acc = 0.0;
                    for (j, kv) in k.iter().enumerate() {
                        let (xx, yy) = if horizontal {
                            (x as isize + off as isize - j as isize, y as isize)
                        } else {
                            (x as isize, y as isize + off as isize - j as isize)
                        };
                        if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                            acc += kv * src[yy as usize * w + xx as usize];
                        }
                    }
                    out[y * w + x] = acc;
                }
            }
            out
        };
        let tmp = pass(&img.v, true);
        Image {
            w,
            h,
            v: pass(&tmp, false),
        }
    }

    fn h_maxima_reference(img: &Image, h: f64) -> Image {
        let (w, hgt) = (img.w, img.h);
        let mut m: Vec<f64> = img.v.iter().map(|v| v - h).collect();
        loop {
            let mut changed = false;
            for pass in 0..2 {
                let order: Vec<usize> = if pass == 0 {
                    (0..w * hgt).collect()
                } else {
                    (0..w * hgt).rev().collect()
                };
                for p in order {
                    let (x, y) = ((p % w) as isize, (p / w) as isize);
                    let mut best = m[p];
                    for dy in -1..=1isize {
                        for dx in -1..=1isize {
                            let (xx, yy) = (x + dx, y + dy);
                            if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < hgt {
                                best = best.max(m[yy as usize * w + xx as usize]);
                            }
                        }
                    }
                    let v = best.min(img.v[p]);
                    if v > m[p] {
                        m[p] = v;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        Image { w, h: hgt, v: m }
    }

    /// Sparse images of quantised reflectances (so plateaus and ties occur), with empty rows.
    fn random_image(seed: u64, w: usize, h: usize) -> Image {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let v = (0..w * h)
            .map(|i| {
                let r = next();
                if (i / w) % 7 == 3 || r % 3 != 0 {
                    0.0
                } else {
                    f64::from(40 + (r >> 8) as u32 % 8 * 5)
                }
            })
            .collect();
        Image { w, h, v }
    }

    /// K of each plane with a given margin (the body of [`count_maxima`] on one plane).
    fn plane_counts(points: &[[f64; 3]], refl: &[f32], cfg: &M1Config, pad: usize) -> [u32; 3] {
        let k = gaussian_1d(cfg.window, cfg.sigma);
        let mut out = [0; 3];
        for (plane, c) in out.iter_mut().enumerate() {
            let uv: Vec<(f64, f64)> = points
                .iter()
                .map(|p| match plane {
                    0 => (p[0], p[2]),
                    1 => (p[1], p[2]),
                    _ => (p[0], p[1]),
                })
                .collect();
            let img = rasterise(&uv, refl, cfg, pad);
            let mut sm = convolve(&img, &k);
            let top = sm.v.iter().copied().fold(0.0, f64::max);
            sm = h_maxima_transform(&sm, cfg.h_fraction * top);
            *c = regional_maxima(&sm);
        }
        out
    }

    #[test]
    fn margin_does_not_change_the_counts() {
        let mut seed = 7u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..40 {
            let cfg = M1Config {
                window: [20, 21, 8, 3][case % 4],
                h_fraction: [0.05, 0.0, 0.2, 0.01][case / 10],
                ..M1Config::default()
            };
            let n = 50 + (next() * 1500.0) as usize;
            let (ext, blobs) = (0.02 + next() * 0.3, 1 + (next() * 4.0) as usize);
            let mut pts = Vec::new();
            let mut refl = Vec::new();
            for i in 0..n {
                let b = (i % blobs) as f64 * ext / blobs as f64;
                pts.push([b + next() * 0.05, next() * ext, next() * 0.06]);
                refl.push((40.0 + (next() * 8.0).floor() * 5.0) as f32);
            }
            let wide = plane_counts(&pts, &refl, &cfg, cfg.window + 7);
            let narrow = plane_counts(&pts, &refl, &cfg, zero_margin(cfg.window));
            assert_eq!(wide, narrow, "case {case}");
        }
    }

    #[test]
    fn fast_convolution_and_reconstruction_equal_the_reference_bit_for_bit() {
        let k = gaussian_1d(20, 3.5);
        for (seed, (w, h)) in [
            (1u64, (61, 61)),
            (2, (45, 83)),
            (3, (7, 5)),
            (4, (1, 30)),
            (5, (30, 1)),
        ] {
            let img = random_image(seed, w, h);
            let a = convolve(&img, &k);
            let b = convolve_reference(&img, &k);
            assert!(
                a.v.iter()
                    .zip(&b.v)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "conv {seed}"
            );
            let top = a.v.iter().copied().fold(0.0, f64::max);
            for frac in [0.0, 0.01, 0.05, 0.2] {
                let fast = h_maxima_transform(&a, frac * top);
                let slow = h_maxima_reference(&a, frac * top);
                assert!(
                    fast.v
                        .iter()
                        .zip(&slow.v)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "h-maxima {seed} {frac}"
                );
                assert_eq!(regional_maxima(&fast), regional_maxima(&slow));
            }
            // Plateaus straight from the raster (no smoothing) too.
            let fast = h_maxima_transform(&img, 5.0);
            let slow = h_maxima_reference(&img, 5.0);
            assert!(
                fast.v
                    .iter()
                    .zip(&slow.v)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }
}
