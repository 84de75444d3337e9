//! A dense structure-from-motion-like cloud from the photo set (P7 step 2, METHODS §4): the
//! surfaces the photos see, as an SfM pipeline would reconstruct them.
//!
//! Every photo contributes one sample per `stride` pixels (the surface point its ray hit, local
//! frame, with the pixel's rendered colour). Samples fall into voxels of `spacing_m`; a voxel
//! becomes a point when at least `min_views` distinct photos sampled it (a point needs two views
//! to be triangulated), at the first sample's position (photo order, then pixel order) plus
//! `N(0, noise_m)` per axis, with the mean colour of all its samples and the truth label of the
//! first sample (fruit id, `LEAF`, `WOOD`, `OTHER` for the ground). Points are ordered by voxel
//! key, so the cloud is identical whatever the thread count.
//!
//! Samples of labels-only renders (masks-only photo sets) carry no colour: the same voxels,
//! positions and labels, a cloud without the colour column. `max_points` keeps a seeded uniform
//! subset of the finished cloud (e.g. the 1M-point cloud of the P7 speed benchmark).
//!
//! With the automatic stride (`pixel_stride = 0`), a photo samples about once per `spacing_m` at
//! the row centre: `stride = max(1, ⌊spacing · f_px / distance⌋)`.

use crate::config::SfmConfig;
use crate::error::{Error, Result};
use crate::render::{NONE, Render, View, World};
use crate::rng::{Stream, normal, stream};
use pointcloud::{Frame, PointCloud};

/// One voxel's accumulated samples (44 bytes: the key as two u32 keeps the alignment at 4).
#[derive(Debug, Clone, Copy)]
struct Voxel {
    key: [u32; 2],
    /// The first sample's position (photo order, then pixel order), local frame [m].
    pos: [f32; 3],
    label: i32,
    rgb: [u32; 3],
    samples: u32,
    /// Distinct photos.
    views: u32,
}

impl Voxel {
    #[inline]
    fn key(&self) -> u64 {
        (u64::from(self.key[0]) << 32) | u64::from(self.key[1])
    }

    /// Adds the samples of `later` (from later photos than `self`'s).
    #[inline]
    fn absorb(&mut self, later: &Voxel) {
        for (a, b) in self.rgb.iter_mut().zip(later.rgb) {
            *a += b;
        }
        self.samples += later.samples;
        self.views += later.views;
    }
}

/// The samples of one photo, one record per voxel, sorted by voxel key
/// ([`SfmBuilder::photo_samples`]).
#[derive(Debug, Clone, Default)]
pub struct PhotoSamples {
    run: Vec<Voxel>,
}

impl PhotoSamples {
    /// Voxels the photo sampled.
    pub fn len(&self) -> usize {
        self.run.len()
    }

    /// True when the photo sampled nothing.
    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }
}

/// Accumulates photo samples into the voxel grid.
///
/// Memory and speed: instead of a hash map hit at random by every sample, each photo's samples
/// are sorted by voxel key on its own (in parallel, [`SfmBuilder::photo_samples`]) and the
/// sorted runs are merged like a log-structured merge tree (a run merges with the previous one
/// while that one is at most twice as long), so every merge streams through memory and a voxel
/// costs one 44-byte record per live run. The result is the same as accumulating the samples
/// one by one in photo, then pixel order.
#[derive(Debug)]
pub struct SfmBuilder {
    cfg: SfmConfig,
    stride: usize,
    /// Sorted runs, oldest (longest) first; each covers a contiguous range of photos.
    runs: Vec<Vec<Voxel>>,
    photos: u32,
    coloured: bool,
}

const KEY_BITS: u32 = 21;
const KEY_OFFSET: i64 = 1 << (KEY_BITS - 1);

fn key(p: [f64; 3], s: f64) -> Option<u64> {
    let mut k = 0u64;
    for v in p {
        let i = (v / s).floor() as i64 + KEY_OFFSET;
        if !(0..(1 << KEY_BITS)).contains(&i) {
            return None;
        }
        k = (k << KEY_BITS) | i as u64;
    }
    Some(k)
}

/// Merges two sorted runs, `old` covering earlier photos than `new`.
fn merge(old: &[Voxel], new: &[Voxel]) -> Vec<Voxel> {
    let mut out = Vec::with_capacity(old.len() + new.len());
    let (mut i, mut j) = (0, 0);
    while i < old.len() && j < new.len() {
        let (a, b) = (old[i].key(), new[j].key());
        if a < b {
            out.push(old[i]);
            i += 1;
        } else if b < a {
            out.push(new[j]);
            j += 1;
        } else {
            let mut v = old[i];
            v.absorb(&new[j]);
            out.push(v);
            i += 1;
            j += 1;
        }
    }
    out.extend_from_slice(&old[i..]);
    out.extend_from_slice(&new[j..]);
    out
}

impl SfmBuilder {
    /// A builder for photos of focal length `f_px` taken `distance_m` from the row centre.
    pub fn new(cfg: &SfmConfig, f_px: f64, distance_m: f64) -> Result<SfmBuilder> {
        if cfg.spacing_m.is_nan() || cfg.spacing_m <= 0.0 {
            return Err(Error::Config(format!(
                "sfm.spacing_m {} must be > 0",
                cfg.spacing_m
            )));
        }
        let stride = if cfg.pixel_stride > 0 {
            cfg.pixel_stride as usize
        } else {
            ((cfg.spacing_m * f_px / distance_m.max(0.1)).floor() as usize).max(1)
        };
        Ok(SfmBuilder {
            cfg: cfg.clone(),
            stride,
            runs: Vec::new(),
            photos: 0,
            coloured: true,
        })
    }

    /// A builder whose cloud has no colour column (samples of labels-only renders).
    pub fn without_colour(mut self) -> SfmBuilder {
        self.coloured = false;
        self
    }

    /// The pixel stride in use.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The samples of one photo, reduced to one record per voxel and sorted by key (pure: run
    /// photos in parallel, then [`SfmBuilder::add_samples`] in photo order).
    pub fn photo_samples(&self, world: &World, view: &View, render: &Render) -> PhotoSamples {
        let (w, h) = (render.width as usize, render.height as usize);
        let s = self.cfg.spacing_m;
        let mut keyed: Vec<(u64, u32)> = Vec::new();
        let mut pos: Vec<[f32; 3]> = Vec::new();
        let mut objects: Vec<u32> = Vec::new();
        for row in (self.stride / 2..h).step_by(self.stride) {
            for col in (self.stride / 2..w).step_by(self.stride) {
                let i = row * w + col;
                // Traced here when a labels-only render skipped the pixel.
                let (object, t) = render.surface(world, view, i);
                if object == NONE {
                    continue;
                }
                let Some(ray) = view.ray(col as u32, row as u32) else {
                    continue;
                };
                let p = ray.o + ray.d * f64::from(t);
                let Some(k) = key(p.to_array(), s) else {
                    continue;
                };
                keyed.push((k, i as u32));
                pos.push([p.x as f32, p.y as f32, p.z as f32]);
                objects.push(object);
            }
        }
        // Pixel order within a voxel: the pixel index breaks ties; `pos` follows the same
        // order as the pixels, so remember each sample's rank.
        let mut order: Vec<(u64, u32, u32)> = keyed
            .iter()
            .enumerate()
            .map(|(n, &(k, i))| (k, i, n as u32))
            .collect();
        order.sort_unstable();
        let mut run: Vec<Voxel> = Vec::new();
        for &(k, i, n) in &order {
            let i = i as usize;
            // A labels-only render has no colour: the samples count, their colour is 0.
            let rgb = match render.rgb.get(3 * i..3 * i + 3) {
                Some(c) => [u32::from(c[0]), u32::from(c[1]), u32::from(c[2])],
                None => [0; 3],
            };
            match run.last_mut() {
                Some(v) if v.key() == k => {
                    for (a, b) in v.rgb.iter_mut().zip(rgb) {
                        *a += b;
                    }
                    v.samples += 1;
                }
                _ => run.push(Voxel {
                    key: [(k >> 32) as u32, k as u32],
                    pos: pos[n as usize],
                    label: world.label(objects[n as usize]),
                    rgb,
                    samples: 1,
                    views: 1,
                }),
            }
        }
        PhotoSamples { run }
    }

    /// Adds the samples of the next photo (photos in increasing order).
    pub fn add_samples(&mut self, samples: PhotoSamples) {
        self.photos += 1;
        self.runs.push(samples.run);
        while self.runs.len() >= 2 {
            let n = self.runs.len();
            if self.runs[n - 2].len() > 2 * self.runs[n - 1].len() {
                break;
            }
            let new = self.runs.pop().expect("two runs");
            let old = self.runs.pop().expect("two runs");
            self.runs.push(merge(&old, &new));
        }
    }

    /// Voxels sampled so far.
    pub fn voxels(&self) -> usize {
        let runs: Vec<&[Voxel]> = self.runs.iter().map(Vec::as_slice).collect();
        let mut n = 0;
        merge_all(&runs, |_| n += 1);
        n
    }

    /// Records held in the runs (the accumulation's memory is 44 bytes each).
    pub fn records(&self) -> usize {
        self.runs.iter().map(Vec::len).sum()
    }

    /// The cloud (UTM frame, origin at the scene's UTM origin): x y z, rgb (unless
    /// [`SfmBuilder::without_colour`]), label; at most `max_points` of them when that is set
    /// (a seeded uniform subset, order kept: the same points as in the whole cloud).
    pub fn finish(self, seed: u64, utm_origin: [f64; 3], utm_zone: u8) -> PointCloud {
        let mut rng = stream(seed, Stream::Sfm, 0, 0);
        let sd = self.cfg.noise_m;
        let mut xyz = Vec::new();
        let mut rgb = Vec::new();
        let mut label = Vec::new();
        let runs: Vec<&[Voxel]> = self.runs.iter().map(Vec::as_slice).collect();
        let min_views = self.cfg.min_views;
        merge_all(&runs, |v| {
            if v.views < min_views {
                return;
            }
            let n = v.pos.map(|c| f64::from(c) + normal(&mut rng, 0.0, sd));
            xyz.push(n.map(|c| c as f32));
            rgb.push(
                v.rgb
                    .map(|c| ((c + v.samples / 2) / v.samples).min(255) as u8),
            );
            label.push(v.label);
        });
        let max = self.cfg.max_points;
        if max > 0 && xyz.len() > max {
            let mut rng = stream(seed, Stream::Sfm, 1, 0);
            let mut keep = rand::seq::index::sample(&mut rng, xyz.len(), max).into_vec();
            keep.sort_unstable();
            xyz = keep.iter().map(|&i| xyz[i]).collect();
            rgb = keep.iter().map(|&i| rgb[i]).collect();
            label = keep.iter().map(|&i| label[i]).collect();
        }
        PointCloud {
            origin: utm_origin,
            xyz,
            frame: Frame::Utm {
                zone: utm_zone,
                north: true,
            },
            rgb: self.coloured.then_some(rgb),
            label: Some(label),
            ..Default::default()
        }
    }
}

/// Streams the union of sorted `runs` (oldest first) in key order, each voxel combined over the
/// runs that hold it.
fn merge_all(runs: &[&[Voxel]], mut emit: impl FnMut(&Voxel)) {
    let mut at = vec![0usize; runs.len()];
    loop {
        let mut next: Option<u64> = None;
        for (r, &i) in runs.iter().zip(&at) {
            if let Some(v) = r.get(i) {
                next = Some(next.map_or(v.key(), |n: u64| n.min(v.key())));
            }
        }
        let Some(k) = next else {
            return;
        };
        let mut acc: Option<Voxel> = None;
        for (r, i) in runs.iter().zip(at.iter_mut()) {
            if let Some(v) = r.get(*i)
                && v.key() == k
            {
                match acc.as_mut() {
                    Some(a) => a.absorb(v),
                    None => acc = Some(*v),
                }
                *i += 1;
            }
        }
        if let Some(a) = acc {
            emit(&a);
        }
    }
}

/// Writes a cloud as Fuji-SfM text rows `x y z R G B` (UTM metres, 4 decimals).
pub fn write_txt(path: &std::path::Path, cloud: &PointCloud) -> Result<()> {
    let rgb = cloud.rgb.as_deref().unwrap_or(&[]);
    pointcloud::atomic::write_with(path, |w| {
        // Formatted by hand: `{:.4}` through `fmt` is most of the cost of millions of rows.
        let mut line = Vec::with_capacity(96);
        for i in 0..cloud.len() {
            let p = cloud.position(i);
            let c = rgb.get(i).copied().unwrap_or([0; 3]);
            line.clear();
            for v in p {
                push_fixed4(&mut line, v);
                line.push(b' ');
            }
            for (k, v) in c.iter().enumerate() {
                push_uint(&mut line, u64::from(*v));
                line.push(if k == 2 { b'\n' } else { b' ' });
            }
            w.write_all(&line)?;
        }
        Ok(())
    })?;
    Ok(())
}

fn push_uint(out: &mut Vec<u8>, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut n = 0;
    loop {
        digits[n] = b'0' + (v % 10) as u8;
        n += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend(digits[..n].iter().rev());
}

/// `v` with 4 decimals, as `{:.4}` prints it (rounding `v · 10⁴` to the nearest integer, which
/// differs from exact decimal rounding only within an ulp of a tie).
fn push_fixed4(out: &mut Vec<u8>, v: f64) {
    let scaled = (v.abs() * 1e4).round();
    if !scaled.is_finite() || scaled >= 1e18 {
        out.extend_from_slice(format!("{v:.4}").as_bytes());
        return;
    }
    let i = scaled as u64;
    if v.is_sign_negative() {
        out.push(b'-');
    }
    push_uint(out, i / 10_000);
    out.push(b'.');
    let f = i % 10_000;
    out.extend_from_slice(&[
        b'0' + (f / 1000) as u8,
        b'0' + (f / 100 % 10) as u8,
        b'0' + (f / 10 % 10) as u8,
        b'0' + (f % 10) as u8,
    ]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed4_matches_fmt() {
        for v in [
            0.0,
            1.0,
            -2.5,
            300_123.456_789,
            4_612_345.000_04,
            199.99996,
            -0.00004,
            7e-5,
            123_456_789.987_6,
        ] {
            let mut b = Vec::new();
            push_fixed4(&mut b, v);
            assert_eq!(String::from_utf8(b).unwrap(), format!("{v:.4}"), "{v}");
        }
        let mut b = Vec::new();
        push_uint(&mut b, 0);
        push_uint(&mut b, 255);
        assert_eq!(b, b"0255");
    }
}
