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
//! With the automatic stride (`pixel_stride = 0`), a photo samples about once per `spacing_m` at
//! the row centre: `stride = max(1, ⌊spacing · f_px / distance⌋)`.

use crate::config::SfmConfig;
use crate::error::{Error, Result};
use crate::render::{NONE, Render, View, World};
use crate::rng::{Stream, normal, stream};
use pointcloud::{Frame, PointCloud};
use std::collections::HashMap;

#[derive(Debug, Clone, Copy)]
struct Voxel {
    pos: [f32; 3],
    label: i32,
    rgb: [u32; 3],
    samples: u32,
    last_view: u32,
    views: u32,
}

/// Accumulates photo samples into the voxel grid.
#[derive(Debug)]
pub struct SfmBuilder {
    cfg: SfmConfig,
    stride: usize,
    voxels: HashMap<u64, Voxel>,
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
            voxels: HashMap::new(),
        })
    }

    /// The pixel stride in use.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Adds the samples of photo number `view_index` (photos must come in increasing order).
    pub fn add(&mut self, world: &World, view_index: u32, view: &View, render: &Render) {
        let (w, h) = (render.width as usize, render.height as usize);
        let s = self.cfg.spacing_m;
        for row in (self.stride / 2..h).step_by(self.stride) {
            for col in (self.stride / 2..w).step_by(self.stride) {
                let i = row * w + col;
                if render.object[i] == NONE {
                    continue;
                }
                let Some(ray) = view.ray(col as u32, row as u32) else {
                    continue;
                };
                let p = ray.o + ray.d * f64::from(render.t[i]);
                let Some(k) = key(p.to_array(), s) else {
                    continue;
                };
                let rgb = [
                    u32::from(render.rgb[3 * i]),
                    u32::from(render.rgb[3 * i + 1]),
                    u32::from(render.rgb[3 * i + 2]),
                ];
                self.voxels
                    .entry(k)
                    .and_modify(|v| {
                        for (a, b) in v.rgb.iter_mut().zip(rgb) {
                            *a += b;
                        }
                        v.samples += 1;
                        if v.last_view != view_index {
                            v.last_view = view_index;
                            v.views += 1;
                        }
                    })
                    .or_insert(Voxel {
                        pos: [p.x as f32, p.y as f32, p.z as f32],
                        label: world.label(render.object[i]),
                        rgb,
                        samples: 1,
                        last_view: view_index,
                        views: 1,
                    });
            }
        }
    }

    /// Voxels sampled so far.
    pub fn voxels(&self) -> usize {
        self.voxels.len()
    }

    /// The cloud (UTM frame, origin at the scene's UTM origin): x y z, rgb, label.
    pub fn finish(self, seed: u64, utm_origin: [f64; 3], utm_zone: u8) -> PointCloud {
        let mut keep: Vec<(u64, Voxel)> = self
            .voxels
            .into_iter()
            .filter(|(_, v)| v.views >= self.cfg.min_views)
            .collect();
        keep.sort_unstable_by_key(|(k, _)| *k);
        let mut rng = stream(seed, Stream::Sfm, 0, 0);
        let sd = self.cfg.noise_m;
        let mut xyz = Vec::with_capacity(keep.len());
        let mut rgb = Vec::with_capacity(keep.len());
        let mut label = Vec::with_capacity(keep.len());
        for (_, v) in &keep {
            let n = v.pos.map(|c| f64::from(c) + normal(&mut rng, 0.0, sd));
            xyz.push(n.map(|c| c as f32));
            rgb.push(
                v.rgb
                    .map(|c| ((c + v.samples / 2) / v.samples).min(255) as u8),
            );
            label.push(v.label);
        }
        PointCloud {
            origin: utm_origin,
            xyz,
            frame: Frame::Utm {
                zone: utm_zone,
                north: true,
            },
            rgb: Some(rgb),
            label: Some(label),
            ..Default::default()
        }
    }
}

/// Writes a cloud as Fuji-SfM text rows `x y z R G B` (UTM metres, 4 decimals).
pub fn write_txt(path: &std::path::Path, cloud: &PointCloud) -> Result<()> {
    let rgb = cloud.rgb.as_deref().unwrap_or(&[]);
    pointcloud::atomic::write_with(path, |w| {
        for i in 0..cloud.len() {
            let p = cloud.position(i);
            let c = rgb.get(i).copied().unwrap_or([0; 3]);
            writeln!(
                w,
                "{:.4} {:.4} {:.4} {} {} {}",
                p[0], p[1], p[2], c[0], c[1], c[2]
            )?;
        }
        Ok(())
    })?;
    Ok(())
}
