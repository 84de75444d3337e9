//! A simulated instance segmenter (the Mask R-CNN of P7 §2, METHODS §4): turns a photo's
//! error-free instance labels into the masks a real detector would give, with the error kinds a
//! demanding user tunes the 3D step against ([`crate::config::SegmenterConfig`]):
//!
//! 1. **Missed fruit**: never detected below `min_pixels` visible pixels or `min_visible_share`
//!    of the fruit's unoccluded footprint; otherwise missed with probability
//!    `miss_rate + miss_occluded · (1 − share)`.
//! 2. **Merged neighbours**: each pair of detected fruits whose masks touch (4-neighbourhood)
//!    becomes one instance with probability `merge_rate` (transitively: a triple may merge).
//! 3. **Border noise**: each instance is eroded (k < 0) or dilated (k > 0) by
//!    `|k| = round(|N(0, border_sd · r)|)` pixels, `r = √(area/π)` (dilation only into background),
//!    then every border pixel flips (in or out) with probability `border_flip`.
//! 4. **False blobs**: `Poisson(false_blobs_per_photo)` elliptic blobs on foliage, of an apple's
//!    image radius at that depth (`f · 40 mm / z`) times U(`false_blob_radius`).
//! 5. **Scores**: `score_max − score_occluded · (1 − share) − |N(0, score_sd)|` for a fruit, the
//!    members' mean − 0.05 for a merged instance, U(`false_blob_score`) for a false blob, clamped
//!    to [0.05, 0.999].
//!
//! Instance ids are `1..n`: fruit instances ordered by their smallest fruit id, then false blobs.
//! Every random draw comes from one stream per photo, in a fixed order.

use crate::config::SegmenterConfig;
use crate::render::{NONE, Render, View, World};
use crate::rng::normal;
use crate::scene::Material;
use rand::Rng;
use rand_distr::{Distribution, Poisson};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// What a detection is, in truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionKind {
    /// One fruit.
    Fruit,
    /// Several touching fruits segmented as one.
    Merged,
    /// A blob on foliage (no fruit).
    FalseBlob,
}

/// One instance of a simulated mask.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    /// Instance id in the mask (1..).
    pub id: u16,
    /// Confidence.
    pub score: f64,
    /// What it is.
    pub kind: DetectionKind,
    /// The fruit ids it covers (empty for a false blob).
    pub fruits: Vec<u32>,
    /// Pixels.
    pub pixels: u32,
}

/// A simulated segmenter output for one photo.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// Instance ids per pixel (0 background), row-major.
    pub labels: Vec<u16>,
    /// The instances, by id.
    pub detections: Vec<Detection>,
    /// Fruit visible in the photo (≥ 1 pixel) that no instance covers.
    pub missed: Vec<u32>,
}

/// Apple radius used to size false blobs [m].
const BLOB_APPLE_RADIUS_M: f64 = 0.04;

fn find(parent: &mut BTreeMap<u32, u32>, x: u32) -> u32 {
    let mut r = x;
    while parent[&r] != r {
        r = parent[&r];
    }
    let mut y = x;
    while parent[&y] != r {
        let next = parent[&y];
        parent.insert(y, r);
        y = next;
    }
    r
}

/// Simulates the segmenter on `render` (a photo of `view`); `footprints` are the unoccluded
/// pixel counts per fruit ([`crate::render::fruit_footprints`]), `f_px` the focal length
/// [pixels].
pub fn segment<R: Rng + ?Sized>(
    world: &World,
    view: &View,
    render: &Render,
    footprints: &[(u32, u32)],
    f_px: f64,
    cfg: &SegmenterConfig,
    rng: &mut R,
) -> Segmentation {
    let (w, h) = (render.width as usize, render.height as usize);
    let total: BTreeMap<u32, u32> = footprints.iter().copied().collect();
    let visible = crate::render::label_areas(&render.fruit);
    let share = |id: u32, px: u32| -> f64 {
        total
            .get(&id)
            .map_or(1.0, |&t| f64::from(px) / f64::from(t.max(px)))
    };
    // 1. Detected or missed, in fruit id order.
    let mut detected: BTreeMap<u32, f64> = BTreeMap::new(); // id → share
    let mut missed = Vec::new();
    for &(id, px) in &visible {
        let s = share(id, px);
        let u: f64 = rng.random();
        let p_miss = (cfg.miss_rate + cfg.miss_occluded * (1.0 - s)).clamp(0.0, 1.0);
        if px < cfg.min_pixels || s < cfg.min_visible_share || u < p_miss {
            missed.push(id);
        } else {
            detected.insert(id, s);
        }
    }
    // 2. Touching pairs, merged at random (sorted pairs: deterministic).
    let mut pairs = BTreeSet::new();
    for r in 0..h {
        for c in 0..w {
            let a = u32::from(render.fruit[r * w + c]);
            if a == 0 || !detected.contains_key(&a) {
                continue;
            }
            for (rr, cc) in [(r, c + 1), (r + 1, c)] {
                if rr >= h || cc >= w {
                    continue;
                }
                let b = u32::from(render.fruit[rr * w + cc]);
                if b != 0 && b != a && detected.contains_key(&b) {
                    pairs.insert((a.min(b), a.max(b)));
                }
            }
        }
    }
    let mut parent: BTreeMap<u32, u32> = detected.keys().map(|&k| (k, k)).collect();
    for &(a, b) in &pairs {
        if rng.random::<f64>() < cfg.merge_rate {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent.insert(ra.max(rb), ra.min(rb));
            }
        }
    }
    let mut groups: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for &id in detected.keys() {
        let r = find(&mut parent, id);
        groups.entry(r).or_default().push(id);
    }
    let groups: Vec<Vec<u32>> = groups.into_values().collect();
    let mut group_of: BTreeMap<u32, u16> = BTreeMap::new();
    for (g, members) in groups.iter().enumerate() {
        for &m in members {
            group_of.insert(m, g as u16 + 1);
        }
    }
    // Working labels: group index + 1.
    let mut lab: Vec<u16> = render
        .fruit
        .iter()
        .map(|&f| group_of.get(&u32::from(f)).copied().unwrap_or(0))
        .collect();
    // 3. Border noise per instance, within its box.
    let mut boxes = vec![(usize::MAX, 0usize, usize::MAX, 0usize, 0usize); groups.len() + 1];
    for r in 0..h {
        for c in 0..w {
            let g = lab[r * w + c] as usize;
            if g > 0 {
                let b = &mut boxes[g];
                *b = (b.0.min(r), b.1.max(r), b.2.min(c), b.3.max(c), b.4 + 1);
            }
        }
    }
    for (g, bbox) in boxes.iter().enumerate().skip(1) {
        border_noise(&mut lab, w, h, g as u16, *bbox, cfg, rng);
    }
    // 4. False blobs on foliage.
    let mut blobs = Vec::new();
    let n_blobs = if cfg.false_blobs_per_photo > 0.0 {
        Poisson::new(cfg.false_blobs_per_photo).map_or(0, |p| p.sample(rng) as u32)
    } else {
        0
    };
    let next_free = groups.len() as u32 + 1;
    for b in 0..n_blobs {
        let id = next_free + b;
        if id > u32::from(u16::MAX) {
            break;
        }
        let mut at = None;
        for _ in 0..200 {
            let k = rng.random_range(0..w * h);
            if lab[k] != 0 {
                continue;
            }
            // Traced here when a labels-only render skipped the pixel.
            let (object, t) = render.surface(world, view, k);
            if object != NONE && world.material(object) == Some(Material::Leaf) {
                at = Some((k, t));
                break;
            }
        }
        let Some((k, t)) = at else {
            continue;
        };
        let (r0, c0) = (k / w, k % w);
        let z = view.depth_of(c0 as u32, r0 as u32, f64::from(t));
        let [a, bb] = cfg.false_blob_radius;
        let rad =
            f_px * BLOB_APPLE_RADIUS_M / z.max(0.1) * (a + (bb - a).max(0.0) * rng.random::<f64>());
        let ax = rad * (0.8 + 0.4 * rng.random::<f64>());
        let ay = rad;
        let [s0, s1] = cfg.false_blob_score;
        let score = s0 + (s1 - s0).max(0.0) * rng.random::<f64>();
        let (rr0, rr1) = (
            (r0 as f64 - ay).floor().max(0.0) as usize,
            ((r0 as f64 + ay).ceil() as usize).min(h - 1),
        );
        let (cc0, cc1) = (
            (c0 as f64 - ax).floor().max(0.0) as usize,
            ((c0 as f64 + ax).ceil() as usize).min(w - 1),
        );
        let mut px = 0u32;
        for r in rr0..=rr1 {
            for c in cc0..=cc1 {
                let (dx, dy) = ((c as f64 - c0 as f64) / ax, (r as f64 - r0 as f64) / ay);
                if dx * dx + dy * dy <= 1.0 && lab[r * w + c] == 0 {
                    lab[r * w + c] = id as u16;
                    px += 1;
                }
            }
        }
        if px > 0 {
            blobs.push((id as u16, score));
        }
    }
    // 5. Scores, pixel counts, final ids (compacted, in order).
    let mut pixels: BTreeMap<u16, u32> = BTreeMap::new();
    for &l in &lab {
        if l > 0 {
            *pixels.entry(l).or_default() += 1;
        }
    }
    let mut remap = vec![0u16; next_free as usize + n_blobs as usize + 1];
    let mut detections = Vec::new();
    let mut next = 1u16;
    for (g, members) in groups.iter().enumerate() {
        let tmp = g as u16 + 1;
        let Some(&px) = pixels.get(&tmp) else {
            missed.extend(members.iter().copied());
            continue;
        };
        let scores: Vec<f64> = members
            .iter()
            .map(|m| {
                cfg.score_max
                    - cfg.score_occluded * (1.0 - detected[m])
                    - normal(rng, 0.0, cfg.score_sd).abs()
            })
            .collect();
        let (kind, score) = if members.len() == 1 {
            (DetectionKind::Fruit, scores[0])
        } else {
            (
                DetectionKind::Merged,
                scores.iter().sum::<f64>() / scores.len() as f64 - 0.05,
            )
        };
        remap[tmp as usize] = next;
        detections.push(Detection {
            id: next,
            score: score.clamp(0.05, 0.999),
            kind,
            fruits: members.clone(),
            pixels: px,
        });
        next += 1;
    }
    for (tmp, score) in blobs {
        let Some(&px) = pixels.get(&tmp) else {
            continue;
        };
        remap[tmp as usize] = next;
        detections.push(Detection {
            id: next,
            score: score.clamp(0.05, 0.999),
            kind: DetectionKind::FalseBlob,
            fruits: Vec::new(),
            pixels: px,
        });
        next += 1;
    }
    for l in &mut lab {
        *l = remap[*l as usize];
    }
    missed.sort_unstable();
    Segmentation {
        labels: lab,
        detections,
        missed,
    }
}

/// Erodes or dilates instance `g` of `lab` by a random radius, then flips border pixels.
fn border_noise<R: Rng + ?Sized>(
    lab: &mut [u16],
    w: usize,
    h: usize,
    g: u16,
    bbox: (usize, usize, usize, usize, usize),
    cfg: &SegmenterConfig,
    rng: &mut R,
) {
    let (r0, r1, c0, c1, area) = bbox;
    if area == 0 {
        return;
    }
    let req = (area as f64 / std::f64::consts::PI).sqrt();
    let k = normal(rng, 0.0, cfg.border_sd * req).round() as i64;
    let m = k.unsigned_abs() as usize + 2;
    let (r0, r1) = (r0.saturating_sub(m), (r1 + m).min(h - 1));
    let (c0, c1) = (c0.saturating_sub(m), (c1 + m).min(w - 1));
    let neighbours = |r: usize, c: usize| {
        [
            (r.wrapping_sub(1), c),
            (r + 1, c),
            (r, c.wrapping_sub(1)),
            (r, c + 1),
        ]
        .into_iter()
        .filter(move |&(rr, cc)| rr < h && cc < w)
    };
    for _ in 0..k.unsigned_abs() {
        let mut change = Vec::new();
        for r in r0..=r1 {
            for c in c0..=c1 {
                let i = r * w + c;
                if k > 0 {
                    if lab[i] == 0 && neighbours(r, c).any(|(rr, cc)| lab[rr * w + cc] == g) {
                        change.push((i, g));
                    }
                } else if lab[i] == g && neighbours(r, c).any(|(rr, cc)| lab[rr * w + cc] != g) {
                    change.push((i, 0));
                }
            }
        }
        let inside = (r0..=r1)
            .flat_map(|r| (c0..=c1).map(move |c| r * w + c))
            .filter(|&i| lab[i] == g)
            .count();
        if k < 0 && change.len() >= inside {
            break; // never erode an instance away
        }
        for (i, v) in change {
            lab[i] = v;
        }
    }
    if cfg.border_flip > 0.0 {
        let mut change = Vec::new();
        for r in r0..=r1 {
            for c in c0..=c1 {
                let i = r * w + c;
                let on = lab[i] == g;
                if !(on || lab[i] == 0) {
                    continue;
                }
                let border = neighbours(r, c).any(|(rr, cc)| (lab[rr * w + cc] == g) != on);
                if border && rng.random::<f64>() < cfg.border_flip {
                    change.push((i, if on { 0 } else { g }));
                }
            }
        }
        for (i, v) in change {
            lab[i] = v;
        }
    }
}
