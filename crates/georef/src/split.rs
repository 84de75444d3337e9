//! Cutting a georeferenced row into trees along the row.
//!
//! The along-row coordinate of a point is s = (p − o)·û over the horizontal (E, N) plane, for a
//! [`RowAxis`] with origin o and unit direction û (the direction of travel, or fitted by PCA).
//! A split is a list of boundaries s₀ < s₁ < … < s_B; tree i holds the points with
//! s_{i−1} ≤ s < s_i (points outside [s₀, s_B) belong to no tree).
//!
//! - From a file ([`read_boundaries`]): one boundary per line, either `s` [m] or `E N` [m]
//!   (projected on the axis); `#` comments.
//! - Automatically ([`auto_boundaries`]): the trunks are the peaks of the along-row histogram of
//!   the points in a low height band (`trunk_band_m` above the ground, the `ground_percentile`
//!   of the heights), in `bin_m` bins smoothed over `smooth_bins`, at least `min_trunk_points`
//!   points, strongest first, at least `min_tree_spacing_m` and `period_share` of the row's
//!   tree spacing apart (the spacing from the histogram's autocorrelation, [`row_period`]);
//!   boundaries are the emptiest points of the histogram in the middle half between consecutive
//!   trunks (`gap_smooth_bins`; the midpoints when 0), and half a spacing beyond the first and
//!   last.
//!
//! The LFuji-air dataset names per-tree files `Tree##_H#_F#_S#` (e.g. `Tree07_H2_af_E.mat`):
//! [`tree_file_name`].

use crate::error::{Error, Result};
use pointcloud::PointCloud;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Automatic tree splitting parameters (`[georef.split]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SplitConfig {
    /// Height band above the ground where trunks are looked for [m].
    pub trunk_band_m: [f64; 2],
    /// Percentile of the heights taken as the ground [%].
    pub ground_percentile: f64,
    /// Histogram bin along the row [m].
    pub bin_m: f64,
    /// Moving-average width of the histogram [bins].
    pub smooth_bins: usize,
    /// Least distance between two trunks [m].
    pub min_tree_spacing_m: f64,
    /// Least (smoothed) points in a trunk's bin.
    pub min_trunk_points: usize,
    /// Least distance between two trunks as a share of the row's tree spacing, estimated from
    /// the band histogram ([`row_period`]): trunks are taken `max(min_tree_spacing_m,
    /// period_share × period)` apart. Low foliage and a floor cut that removes the lowest
    /// trunk put peaks between the trunks, which `min_tree_spacing_m` alone takes as trees
    /// (10 trees for 6 on a simulated row). `0`: `min_tree_spacing_m` alone.
    pub period_share: f64,
    /// Longest tree spacing [`row_period`] looks for [m].
    pub max_tree_spacing_m: f64,
    /// Boundaries between two trunks at the emptiest point of the band histogram in the middle
    /// half between them (smoothed over this many bins; the middle of a flat run), where the
    /// canopies meet. `0`: the midpoints.
    pub gap_smooth_bins: usize,
    /// Most points kept to find the trunks when a capture is streamed ([`crate::stream`]): every
    /// k-th georeferenced point, k = ⌈input points / sample_points⌉, each counting k in the
    /// histogram (k = 1, the whole row, below this size).
    pub sample_points: usize,
}

impl Default for SplitConfig {
    fn default() -> Self {
        SplitConfig {
            trunk_band_m: [0.2, 0.6],
            ground_percentile: 1.0,
            bin_m: 0.05,
            smooth_bins: 3,
            min_tree_spacing_m: 0.5,
            min_trunk_points: 20,
            period_share: 0.65,
            max_tree_spacing_m: 4.0,
            gap_smooth_bins: 7,
            sample_points: 1 << 20,
        }
    }
}

/// The along-row axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RowAxis {
    /// Origin (E, N) [m].
    pub origin: [f64; 2],
    /// Unit direction (E, N).
    pub dir: [f64; 2],
}

impl RowAxis {
    /// The axis through `origin` along `bearing_deg` (clockwise from north).
    pub fn from_bearing(origin: [f64; 2], bearing_deg: f64) -> RowAxis {
        let (s, c) = bearing_deg.to_radians().sin_cos();
        RowAxis {
            origin,
            dir: [s, c],
        }
    }

    /// The principal horizontal direction of the cloud (PCA), through its centroid, oriented
    /// towards increasing easting (or northing when the row runs north-south).
    pub fn fit(cloud: &PointCloud) -> Option<RowAxis> {
        let n = cloud.len();
        if n < 2 {
            return None;
        }
        let (mut me, mut mn) = (0.0, 0.0);
        for p in &cloud.xyz {
            me += f64::from(p[0]);
            mn += f64::from(p[1]);
        }
        me /= n as f64;
        mn /= n as f64;
        let (mut see, mut snn, mut sen) = (0.0, 0.0, 0.0);
        for p in &cloud.xyz {
            let (e, nn) = (f64::from(p[0]) - me, f64::from(p[1]) - mn);
            see += e * e;
            snn += nn * nn;
            sen += e * nn;
        }
        let ang = 0.5 * (2.0 * sen).atan2(see - snn);
        let mut dir = [ang.cos(), ang.sin()];
        if dir[0] < -1e-9 || (dir[0].abs() <= 1e-9 && dir[1] < 0.0) {
            dir = [-dir[0], -dir[1]];
        }
        Some(RowAxis {
            origin: [me + cloud.origin[0], mn + cloud.origin[1]],
            dir,
        })
    }

    /// s of a position (E, N) [m].
    #[inline]
    pub fn s(&self, e: f64, n: f64) -> f64 {
        (e - self.origin[0]) * self.dir[0] + (n - self.origin[1]) * self.dir[1]
    }

    /// s of every point of a cloud.
    pub fn s_of(&self, cloud: &PointCloud) -> Vec<f64> {
        // (origin + offset − o)·û with the constant part folded once.
        let c = self.s(cloud.origin[0], cloud.origin[1]);
        cloud
            .xyz
            .iter()
            .map(|p| c + f64::from(p[0]) * self.dir[0] + f64::from(p[1]) * self.dir[1])
            .collect()
    }
}

/// Reads boundaries (`s`, or `E N`) from a text file, sorted; at least two.
pub fn read_boundaries(path: &Path, axis: &RowAxis) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut b = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let l = l.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let v: std::result::Result<Vec<f64>, _> = l
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(str::parse::<f64>)
            .collect();
        match v.as_deref() {
            Ok([s]) if s.is_finite() => b.push(*s),
            Ok([e, n]) if e.is_finite() && n.is_finite() => b.push(axis.s(*e, *n)),
            _ => {
                return Err(Error::line(
                    path,
                    i as u64 + 1,
                    "a boundary: `s` [m along the row] or `E N` [m]",
                    format!("{l:?}"),
                ));
            }
        }
    }
    if b.len() < 2 {
        return Err(Error::line(
            path,
            text.lines().count().max(1) as u64,
            "at least two boundaries",
            format!("{}", b.len()),
        ));
    }
    b.sort_by(f64::total_cmp);
    Ok(b)
}

/// Trunk positions and boundaries found automatically: `(trunks_s, boundaries)`.
pub fn auto_boundaries(
    cloud: &PointCloud,
    axis: &RowAxis,
    cfg: &SplitConfig,
) -> (Vec<f64>, Vec<f64>) {
    auto_boundaries_weighted(cloud, axis, cfg, 1.0)
}

/// [`auto_boundaries`] on a sample of the row in which each point stands for `weight` points
/// (the histogram counts `weight` per point, so `min_trunk_points` keeps its meaning).
pub fn auto_boundaries_weighted(
    cloud: &PointCloud,
    axis: &RowAxis,
    cfg: &SplitConfig,
    weight: f64,
) -> (Vec<f64>, Vec<f64>) {
    if cloud.is_empty() || !(cfg.bin_m > 0.0) {
        return (vec![], vec![]);
    }
    let mut h: Vec<f32> = cloud.xyz.iter().map(|p| p[2]).collect();
    h.sort_by(f32::total_cmp);
    let q = (cfg.ground_percentile.clamp(0.0, 100.0) / 100.0 * (h.len() - 1) as f64).round();
    let ground = f64::from(h[q as usize]) + cloud.origin[2];
    let s = axis.s_of(cloud);
    let (smin, smax) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let nb = (((smax - smin) / cfg.bin_m).floor() as usize + 1).min(10_000_000);
    let mut hist = vec![0f64; nb];
    for (i, p) in cloud.xyz.iter().enumerate() {
        let z = f64::from(p[2]) + cloud.origin[2] - ground;
        if z >= cfg.trunk_band_m[0] && z < cfg.trunk_band_m[1] {
            let b = (((s[i] - smin) / cfg.bin_m) as usize).min(nb - 1);
            hist[b] += weight;
        }
    }
    let s_of = |p: usize| smin + (p as f64 + 0.5) * cfg.bin_m;
    let sm = smoothed(&hist, cfg.smooth_bins);
    let spacing = spacing_of(&sm, cfg);
    let mut chosen = peaks_spaced(&sm, cfg.min_trunk_points, spacing, s_of, &[]);
    chosen.sort_by(f64::total_cmp);
    let mut b = boundaries_around(&chosen, cfg.min_tree_spacing_m);
    if cfg.gap_smooth_bins > 0 && chosen.len() >= 2 {
        let gap = smoothed(&hist, cfg.gap_smooth_bins);
        let bin = |s: f64| (((s - smin) / cfg.bin_m).floor().max(0.0) as usize).min(nb - 1);
        for (k, w) in chosen.windows(2).enumerate() {
            let d = w[1] - w[0];
            let (lo, hi) = (bin(w[0] + d / 4.0), bin(w[1] - d / 4.0));
            if let Some(g) = emptiest(&gap[lo..=hi.max(lo)]) {
                b[k + 1] = s_of(lo) + g * cfg.bin_m;
            }
        }
    }
    (chosen, b)
}

/// The least distance between two trunks on a row with the band histogram `hist`:
/// `max(min_tree_spacing_m, period_share × `[`row_period`]`)`, or `min_tree_spacing_m`
/// without a period.
pub fn trunk_spacing(hist: &[f64], cfg: &SplitConfig) -> f64 {
    spacing_of(&smoothed(hist, cfg.smooth_bins), cfg)
}

fn spacing_of(sm: &[f64], cfg: &SplitConfig) -> f64 {
    match row_period(sm, cfg) {
        Some(p) if cfg.period_share > 0.0 => cfg.min_tree_spacing_m.max(cfg.period_share * p),
        _ => cfg.min_tree_spacing_m,
    }
}

/// [`spaced_trunk_peaks`] at `spacing` instead of `min_tree_spacing_m`.
pub fn spaced_trunk_peaks_at(
    hist: &[f64],
    cfg: &SplitConfig,
    spacing: f64,
    s_of: impl Fn(usize) -> f64,
    taken: &[f64],
) -> Vec<f64> {
    peaks_spaced(
        &smoothed(hist, cfg.smooth_bins),
        cfg.min_trunk_points,
        spacing,
        s_of,
        taken,
    )
}

/// The moving average of `hist` over `w` bins (fewer at the ends), times `w`.
fn smoothed(hist: &[f64], w: usize) -> Vec<f64> {
    let nb = hist.len();
    let w = w.max(1);
    let half = w / 2;
    (0..nb)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + w - half).min(nb);
            hist[lo..hi].iter().sum::<f64>() * w as f64 / (hi - lo) as f64
        })
        .collect()
}

/// Offset [bins] of the least value of `v`: the middle of its first run of least values.
fn emptiest(v: &[f64]) -> Option<f64> {
    let m = v.iter().copied().reduce(f64::min)?;
    let first = v.iter().position(|&x| x == m)?;
    let run = v[first..].iter().take_while(|&&x| x == m).count();
    Some(first as f64 + (run - 1) as f64 / 2.0)
}

/// The row's tree spacing [m] from a smoothed band histogram: over the lags in
/// [`min_tree_spacing_m`, `max_tree_spacing_m`] (at most half the row), the strongest positive
/// local maximum of the histogram's autocorrelation (mean removed), or the shortest maximum
/// within 15 % of a half, third or quarter of its lag that is at least a quarter as strong (a
/// row whose every other tree looks alike repeats at twice the spacing). `None` on a row too
/// short for two spacings or without a repeat.
///
/// [`min_tree_spacing_m`]: SplitConfig::min_tree_spacing_m
/// [`max_tree_spacing_m`]: SplitConfig::max_tree_spacing_m
pub fn row_period(sm: &[f64], cfg: &SplitConfig) -> Option<f64> {
    let n = sm.len();
    if !(cfg.bin_m > 0.0) || n < 4 {
        return None;
    }
    let mean = sm.iter().sum::<f64>() / n as f64;
    let x: Vec<f64> = sm.iter().map(|v| v - mean).collect();
    let lo = ((cfg.min_tree_spacing_m / cfg.bin_m).round() as usize).max(1);
    let hi = ((cfg.max_tree_spacing_m / cfg.bin_m).round() as usize).min(n / 2);
    if hi < lo + 2 {
        return None;
    }
    let r: Vec<f64> = (lo - 1..=hi + 1)
        .map(|l| {
            if l >= n {
                return 0.0;
            }
            x[..n - l]
                .iter()
                .zip(&x[l..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / n as f64
        })
        .collect();
    let is_max = |i: usize| r[i] > 0.0 && r[i] >= r[i - 1] && r[i] > r[i + 1];
    let maxima: Vec<usize> = (1..r.len() - 1).filter(|&i| is_max(i)).collect();
    let &top = maxima
        .iter()
        .max_by(|&&a, &&b| r[a].total_cmp(&r[b]).then(b.cmp(&a)))?;
    let lag = |i: usize| (lo - 1 + i) as f64;
    // The largest maximum may be a multiple of the spacing (every other tree alike): take the
    // shortest maximum near a whole fraction of it that is still a quarter as strong.
    for m in (2..=4).rev() {
        let want = lag(top) / m as f64;
        if let Some(&i) = maxima
            .iter()
            .find(|&&i| (lag(i) - want).abs() <= 0.15 * want && r[i] >= 0.25 * r[top])
        {
            return Some(lag(i) * cfg.bin_m);
        }
    }
    Some(lag(top) * cfg.bin_m)
}

/// The trunks of an along-row trunk-band histogram (`hist[b]`: points of bin `b`, `bin_m`
/// wide): the moving average over `smooth_bins` bins, its local maxima of at least
/// `min_trunk_points` (a plateau counts at its right end), taken strongest first (ties: the
/// lower bin) when they lie `min_tree_spacing_m` from every trunk taken and from `taken`;
/// `s_of(bin)` is the bin centre's position along the row. Returned unsorted (in the order
/// taken). The live run's online trunks; the offline split ([`auto_boundaries_weighted`]) takes
/// the same peaks at the row's spacing ([`SplitConfig::period_share`]).
pub fn spaced_trunk_peaks(
    hist: &[f64],
    cfg: &SplitConfig,
    s_of: impl Fn(usize) -> f64,
    taken: &[f64],
) -> Vec<f64> {
    spaced_trunk_peaks_at(hist, cfg, cfg.min_tree_spacing_m, s_of, taken)
}

/// [`spaced_trunk_peaks`] on a smoothed histogram `sm`, `spacing` apart.
fn peaks_spaced(
    sm: &[f64],
    min_points: usize,
    spacing: f64,
    s_of: impl Fn(usize) -> f64,
    taken: &[f64],
) -> Vec<f64> {
    let nb = sm.len();
    let mut peaks: Vec<usize> = (0..nb)
        .filter(|&i| {
            sm[i] >= min_points as f64
                && (i == 0 || sm[i] >= sm[i - 1])
                && (i + 1 == nb || sm[i] > sm[i + 1])
        })
        .collect();
    peaks.sort_by(|&a, &b| sm[b].total_cmp(&sm[a]).then(a.cmp(&b)));
    let mut chosen: Vec<f64> = Vec::new();
    for p in peaks {
        let sp = s_of(p);
        if chosen
            .iter()
            .chain(taken)
            .all(|&c| (c - sp).abs() >= spacing)
        {
            chosen.push(sp);
        }
    }
    chosen
}

/// Boundaries around trunk positions: midpoints, and half a spacing beyond the ends (`spacing`
/// when there is a single trunk).
pub fn boundaries_around(trunks: &[f64], spacing: f64) -> Vec<f64> {
    match trunks.len() {
        0 => vec![],
        1 => vec![trunks[0] - spacing / 2.0, trunks[0] + spacing / 2.0],
        n => {
            let mut b = vec![trunks[0] - (trunks[1] - trunks[0]) / 2.0];
            b.extend(trunks.windows(2).map(|w| (w[0] + w[1]) / 2.0));
            b.push(trunks[n - 1] + (trunks[n - 1] - trunks[n - 2]) / 2.0);
            b
        }
    }
}

/// The trees between consecutive boundaries (sorted), in order; empty trees are kept (so tree
/// numbers match the boundaries).
pub fn split(cloud: &PointCloud, axis: &RowAxis, boundaries: &[f64]) -> Vec<PointCloud> {
    if boundaries.len() < 2 {
        return vec![];
    }
    let s = axis.s_of(cloud);
    let mut idx: Vec<Vec<usize>> = vec![Vec::new(); boundaries.len() - 1];
    for (i, &si) in s.iter().enumerate() {
        let k = boundaries.partition_point(|&b| b <= si);
        if k >= 1 && k < boundaries.len() {
            idx[k - 1].push(i);
        }
    }
    idx.iter().map(|ix| cloud.select(ix)).collect()
}

/// LFuji-air style name: `Tree07_H2_af_E.mat` for (7, "H2_af_E", "mat").
pub fn tree_file_name(tree: usize, tag: &str, ext: &str) -> String {
    if ext.is_empty() {
        format!("Tree{tree:02}_{tag}")
    } else {
        format!("Tree{tree:02}_{tag}.{ext}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pointcloud::Frame;

    /// Three trunks at s = 1, 2, 3.1 (a row running east) with canopy above and ground below.
    fn row() -> PointCloud {
        let mut pts = Vec::new();
        for (k, &st) in [1.0f64, 2.0, 3.1].iter().enumerate() {
            for j in 0..400 {
                let a = j as f64 * 0.7;
                let z = 0.05 + (j % 40) as f64 * 0.02;
                pts.push([
                    300_000.0 + st + 0.05 * a.cos(),
                    4_600_000.0 + 0.05 * a.sin(),
                    200.0 + z,
                ]);
                let c = (j as f64 * 0.37).sin() * 0.4;
                pts.push([
                    300_000.0 + st + c,
                    4_600_000.0 + c * 0.5,
                    201.0 + (k as f64) * 0.1 + (j % 10) as f64 * 0.1,
                ]);
            }
        }
        for j in 0..2000 {
            pts.push([
                300_000.0 + j as f64 * 0.002,
                4_600_000.0 + ((j * 7) % 100) as f64 * 0.01 - 0.5,
                200.0,
            ]);
        }
        PointCloud::from_positions(
            Frame::Utm {
                zone: 31,
                north: true,
            },
            &pts,
        )
    }

    #[test]
    fn auto_finds_trunks_and_cuts_between() {
        let c = row();
        let axis = RowAxis::from_bearing([300_000.0, 4_600_000.0], 90.0);
        let (trunks, b) = auto_boundaries(&c, &axis, &SplitConfig::default());
        assert_eq!(trunks.len(), 3, "{trunks:?}");
        for (t, want) in trunks.iter().zip([1.0, 2.0, 3.1]) {
            assert!((t - want).abs() < 0.06, "{trunks:?}");
        }
        assert!(
            (b[1] - 1.5).abs() < 0.06 && (b[2] - 2.55).abs() < 0.06,
            "{b:?}"
        );
        let trees = split(&c, &axis, &b);
        assert_eq!(trees.len(), 3);
        assert!(trees.iter().all(|t| t.len() >= 800));
        assert_eq!(tree_file_name(7, "H2_af_E", "mat"), "Tree07_H2_af_E.mat");
    }

    /// A band histogram of a 10 m row with a trunk every 20 bins (1 m), every other trunk
    /// `other` as strong as the first, and between the trunks foliage clumps of 40 % of a
    /// trunk's height 0.3-0.7 m behind it.
    fn foliage_row(other: f64) -> Vec<f64> {
        (0..=200)
            .map(|i| {
                let d = (i % 20) as f64;
                let at = 6.0 + ((i / 20) * 3 % 9) as f64;
                let k = (i + 10) / 20;
                let trunk = if k % 2 == 1 { other } else { 1.0 }
                    * 100.0
                    * (-(d.min(20.0 - d)).powi(2) / 2.0).exp();
                let leaves = 40.0 * (-((d - at).powi(2)) / 2.0).exp();
                5.0 + trunk + leaves + (i % 7) as f64
            })
            .collect()
    }

    #[test]
    fn the_row_period_keeps_foliage_peaks_between_trunks_out() {
        let cfg = SplitConfig::default();
        let hist = foliage_row(1.0);
        let sm = smoothed(&hist, cfg.smooth_bins);
        let p = row_period(&sm, &cfg).unwrap();
        assert!((p - 1.0).abs() < 0.051, "{p}");
        // Every other tree weaker: the strongest repeat is at 2 m, the spacing still 1 m.
        let alt = row_period(&smoothed(&foliage_row(0.5), cfg.smooth_bins), &cfg).unwrap();
        assert!((alt - 1.0).abs() < 0.051, "{alt}");
        let s_of = |b: usize| (b as f64 + 0.5) * cfg.bin_m;
        // `min_tree_spacing_m` alone takes every foliage peak too.
        assert!(spaced_trunk_peaks(&hist, &cfg, s_of, &[]).len() > 10);
        let mut t = peaks_spaced(&sm, cfg.min_trunk_points, 0.65 * p, s_of, &[]);
        t.sort_by(f64::total_cmp);
        assert_eq!(t.len(), 11, "{t:?}");
        for (k, s) in t.iter().enumerate() {
            // Trunks at bins 0, 20, …: s = 0.025, 1.025, …
            assert!((s - (k as f64 + 0.025)).abs() < 0.06, "{t:?}");
        }
        // No repeat, or a row shorter than two spacings: no period.
        assert_eq!(row_period(&[7.0; 200], &cfg), None);
        assert_eq!(row_period(&sm[..15], &cfg), None);
        // The emptiest point: the middle of the first run of least values.
        assert_eq!(emptiest(&[3.0, 1.0, 1.0, 1.0, 2.0, 1.0]), Some(2.0));
        assert_eq!(emptiest(&[]), None);
    }

    #[test]
    fn boundary_file_and_fit() {
        let c = row();
        let axis = RowAxis::fit(&c).unwrap();
        assert!(axis.dir[0] > 0.99, "{axis:?}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.txt");
        std::fs::write(&p, "# cuts\n300001.5 4600000\n300002.5 4600000\n").unwrap();
        let east = RowAxis::from_bearing([300_000.0, 4_600_000.0], 90.0);
        let b = read_boundaries(&p, &east).unwrap();
        assert!((b[0] - 1.5).abs() < 1e-9 && (b[1] - 2.5).abs() < 1e-9);
        assert_eq!(split(&c, &east, &b).len(), 1);
        std::fs::write(&p, "1.0\nx y\n").unwrap();
        let e = read_boundaries(&p, &east).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
