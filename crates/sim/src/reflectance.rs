//! Apparent reflectance at 905 nm, the physical model of METHODS §6, measured there to reproduce
//! both P4 Table 1 (apples ~N(44, 17) %, leaves ~N(29, 14), trunks ~N(29, 15)) and the P5
//! detection rates:
//!
//! ```text
//! R = clip(s · (ρ_obj · cos(α)^k · f_edge + N(0, σ)), 0, 100)
//! f_edge = 0.5 + 0.5 · min(d_edge / w_edge, 1)
//! ```
//!
//! `ρ_obj` is drawn per object (per apple, per leaf, per wood segment), `α` is the incidence
//! angle between the beam and the shading normal, `s` the sensor's calibration factor (1 by
//! default), `d_edge` the distance of the hit inside the
//! object's silhouette (partial beam cover near a rim). A share of the edge returns
//! (`d_edge < w_edge`) are *mixed pixels*: the range is pushed back along the ray by U(2, 20) cm
//! and R scaled by U(0.2, 0.8). The sensor reports R as an integer byte (VLP-16 calibrated
//! reflectivity, 0-100 for diffuse targets).
//!
//! With `[simulate.clutter]` on ([`crate::clutter`]), [`apparent_with`] adds a specular lobe
//! `lobe · cos(α)^n` inside the bracket for glossy leaves and bark, and retro-reflective tags
//! read above 100 (the VLP-16 reports retro-reflectors as bytes 101-255), clipped to 255.
//! That profile's calibration against P4 Table 2 / P5 Table 2 (the false positives of a real
//! row, with P4 Table 1's class statistics kept: apples 45.0/18.7 %, leaves 27.9/14.0 %, wood
//! 28.2/16.1 % over all points) is `benches/cluster/fp-calibration.md`, checked by
//! `benches/cluster/fp-calibration.sh`.

use crate::config::{MaterialConfig, ReflectanceConfig};
use crate::rng::std_normal;
use rand::Rng;

/// The measured return of one beam on one surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Return {
    /// Apparent reflectance, before quantisation [%].
    pub reflectance: f64,
    /// Extra range of a mixed pixel [m] (0 for a clean return).
    pub range_push_m: f64,
}

impl Return {
    /// The reflectivity byte the VLP-16 would report (0..=100 for diffuse targets, 101..=255
    /// for the retro-reflectors of `[simulate.clutter]`).
    pub fn byte(&self) -> u8 {
        self.reflectance.round().clamp(0.0, 255.0) as u8
    }
}

/// The object-specific terms of [`apparent_with`] beyond the material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// The object's intrinsic ρ [%] (above 100 for a retro-reflector).
    pub rho: f64,
    /// Peak of the specular lobe at normal incidence [%] (0: none).
    pub lobe: f64,
    /// Exponent `n` of the lobe's `cos(α)^n`.
    pub lobe_exponent: f64,
    /// Largest apparent reflectance (100 for diffuse targets, 255 for retro-reflectors).
    pub max: f64,
}

/// Applies the model to a hit: `rho` the object's intrinsic ρ [%], `cos_incidence` = |n·d|,
/// `d_edge` [m].
pub fn apparent<R: Rng + ?Sized>(
    cfg: &ReflectanceConfig,
    material: &MaterialConfig,
    rho: f64,
    cos_incidence: f64,
    d_edge: f64,
    rng: &mut R,
) -> Return {
    let surface = Surface {
        rho,
        lobe: 0.0,
        lobe_exponent: 1.0,
        max: 100.0,
    };
    apparent_with(cfg, material, &surface, cos_incidence, d_edge, rng)
}

/// [`apparent`] with a specular lobe and another ceiling (`[simulate.clutter]`):
/// `R = clip(s · ((ρ · cos(α)^k + lobe · cos(α)^n) · f_edge + N(0, σ)), 0, max)`.
pub fn apparent_with<R: Rng + ?Sized>(
    cfg: &ReflectanceConfig,
    material: &MaterialConfig,
    surface: &Surface,
    cos_incidence: f64,
    d_edge: f64,
    rng: &mut R,
) -> Return {
    let rho = surface.rho;
    let w = cfg.edge_width_m;
    let f_edge = if w > 0.0 {
        0.5 + 0.5 * (d_edge / w).min(1.0)
    } else {
        1.0
    };
    let cos = cos_incidence.clamp(0.0, 1.0);
    let mut diffuse = rho * cos.powf(material.k);
    if surface.lobe > 0.0 {
        diffuse += surface.lobe * cos.powf(surface.lobe_exponent);
    }
    let mut r = diffuse * f_edge + material.noise_sd.unwrap_or(cfg.noise_sd) * std_normal(rng);
    let mut push = 0.0;
    if d_edge < w
        && cfg.mixed_pixel_fraction > 0.0
        && rng.random::<f64>() < cfg.mixed_pixel_fraction
    {
        let [p0, p1] = cfg.mixed_push_m;
        let [f0, f1] = cfg.mixed_factor;
        push = p0 + (p1 - p0).max(0.0) * rng.random::<f64>();
        r *= f0 + (f1 - f0).max(0.0) * rng.random::<f64>();
    }
    Return {
        reflectance: (r * cfg.scale).clamp(0.0, surface.max),
        range_push_m: push,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn facing_beam_keeps_rho_and_rims_darken() {
        let cfg = ReflectanceConfig {
            noise_sd: 0.0,
            mixed_pixel_fraction: 0.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        // The apple's own (specular) noise off too, then its own noise on.
        let m = MaterialConfig {
            noise_sd: None,
            ..cfg.apple.clone()
        };
        let a = apparent(&cfg, &m, 66.7, 1.0, 0.02, &mut rng);
        assert!((a.reflectance - 66.7).abs() < 1e-9);
        assert_eq!(a.byte(), 67);
        let rim = apparent(&cfg, &m, 66.7, 0.5, 0.0, &mut rng);
        assert!((rim.reflectance - 66.7 * 0.5 * 0.5).abs() < 1e-9);
        let leaf = apparent(&cfg, &cfg.leaf, 48.5, 0.5, 0.01, &mut rng);
        assert!((leaf.reflectance - 48.5 * 0.5f64.powf(1.4)).abs() < 1e-9);
        let noisy: Vec<f64> = (0..2000)
            .map(|_| apparent(&cfg, &cfg.apple, 50.0, 1.0, 0.02, &mut rng).reflectance - 50.0)
            .collect();
        let sd = (noisy.iter().map(|d| d * d).sum::<f64>() / noisy.len() as f64).sqrt();
        assert!(
            (sd - cfg.apple.noise_sd.unwrap()).abs() < 0.5,
            "apple noise sd {sd}"
        );
    }

    #[test]
    fn lobe_brightens_near_normal_and_retro_reads_above_100() {
        let cfg = ReflectanceConfig {
            noise_sd: 0.0,
            mixed_pixel_fraction: 0.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let glossy = Surface {
            rho: 48.5,
            lobe: 30.0,
            lobe_exponent: 20.0,
            max: 100.0,
        };
        let face = apparent_with(&cfg, &cfg.leaf, &glossy, 1.0, 0.02, &mut rng);
        assert!((face.reflectance - 78.5).abs() < 1e-9);
        let c45 = 45f64.to_radians().cos();
        let side = apparent_with(&cfg, &cfg.leaf, &glossy, c45, 0.02, &mut rng);
        let matte = apparent(&cfg, &cfg.leaf, 48.5, c45, 0.02, &mut rng);
        assert!(side.reflectance - matte.reflectance < 0.05);
        let tag = Surface {
            rho: 200.0,
            lobe: 0.0,
            lobe_exponent: 1.0,
            max: 255.0,
        };
        let k = MaterialConfig {
            k: 0.5,
            noise_sd: None,
            ..cfg.wood.clone()
        };
        let r = apparent_with(&cfg, &k, &tag, 0.8, 0.02, &mut rng);
        assert_eq!(r.byte(), (200.0 * 0.8f64.sqrt()).round() as u8);
        let hot = Surface { rho: 400.0, ..tag };
        assert_eq!(
            apparent_with(&cfg, &k, &hot, 1.0, 0.02, &mut rng).byte(),
            255
        );
    }

    #[test]
    fn mixed_pixels_only_at_edges() {
        let cfg = ReflectanceConfig {
            mixed_pixel_fraction: 1.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let inner = apparent(&cfg, &cfg.apple, 66.7, 1.0, 0.01, &mut rng);
        assert_eq!(inner.range_push_m, 0.0);
        let edge = apparent(&cfg, &cfg.apple, 66.7, 1.0, 0.001, &mut rng);
        assert!((0.02..=0.2).contains(&edge.range_push_m));
    }
}
