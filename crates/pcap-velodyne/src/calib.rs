//! Per-laser calibrations: elevation ω, azimuth offset and vertical offset of every laser, shipped
//! as data files (`calibrations/*.csv`, from the user manuals) and read with
//! [`Calibration::from_str`] / [`Calibration::from_path`].
//!
//! ## Geometry (sensor frame, VeloView axes)
//! For laser `l` fired at azimuth `a` (the firing azimuth interpolated inside the block, degrees,
//! clockwise from +Y seen from above), with `α = a + azimuth_offset_deg[l]`, `ω = elevation_deg[l]`,
//! `v = vertical_offset_m[l]` and measured range `r`:
//!
//! ```text
//! dir    = ( cos ω · sin α,  cos ω · cos α,  sin ω )   (unit vector)
//! origin = ( 0, 0, v )                                 (zero without vertical correction)
//! p      = origin + r · dir
//! ```
//!
//! i.e. each laser's beam leaves from a point `v` above (or below) the optical centre on the
//! rotation axis: the VLP-16 and Puck Hi-Res manuals' "vertical correction" added to Z, as
//! velodyne_decoder 3 applies it (ROS 1 and VeloView ≥ 4 apply `v` perpendicular to the beam
//! instead, which moves points by `v(1 − cos ω)` in height and `v sin ω` in range: ≤ 0.4 mm and
//! ≤ 2.9 mm on a VLP-16). VeloView 3.5 applies no vertical correction: decode with
//! `vertical_correction = false` to reproduce it.
//! velodyne_decoder and ROS use other axes: `x_ros = Y`, `y_ros = −X`, `z_ros = Z`.

use crate::error::{Error, Result};
use crate::types::{AZIMUTH_PER_TURN, AZIMUTH_UNIT_DEG, Model};
use std::path::Path;
use std::sync::OnceLock;

/// `(sin α, cos α)` of every whole azimuth step `α = k · 0.01°`, `k = 0..36000`, computed as
/// `(k · 0.01°).to_radians().sin_cos()` — bit for bit what [`Calibration::ray`] computes for a
/// laser without azimuth offset at that azimuth. 36000 × 16 bytes, built once per process.
pub fn azimuth_sin_cos_table() -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..AZIMUTH_PER_TURN)
            .map(|k| (f64::from(k) * AZIMUTH_UNIT_DEG).to_radians().sin_cos())
            .collect()
    })
}

/// One laser's calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserCalibration {
    /// Elevation (vertical angle) ω [°], positive up.
    pub elevation_deg: f64,
    /// Azimuth offset added to the firing azimuth [°].
    pub azimuth_offset_deg: f64,
    /// Vertical offset of the beam origin [m] (see the module docs).
    pub vertical_offset_m: f64,
    /// `sin ω`, precomputed.
    pub sin_elevation: f64,
    /// `cos ω`, precomputed.
    pub cos_elevation: f64,
}

impl LaserCalibration {
    /// A laser from its angles [°] and vertical offset [m].
    pub fn new(elevation_deg: f64, azimuth_offset_deg: f64, vertical_offset_m: f64) -> Self {
        let (s, c) = elevation_deg.to_radians().sin_cos();
        LaserCalibration {
            elevation_deg,
            azimuth_offset_deg,
            vertical_offset_m,
            sin_elevation: s,
            cos_elevation: c,
        }
    }
}

/// A sensor's calibration: one [`LaserCalibration`] per laser id.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Lasers by laser id.
    pub lasers: Vec<LaserCalibration>,
}

const VLP16_CSV: &str = include_str!("../calibrations/vlp16.csv");
const VLP16_HIRES_CSV: &str = include_str!("../calibrations/vlp16_hires.csv");
const HDL32E_CSV: &str = include_str!("../calibrations/hdl32e.csv");
const VLP32C_CSV: &str = include_str!("../calibrations/vlp32c.csv");

impl Calibration {
    /// The manual's calibration of `model` (the data files shipped with the crate).
    pub fn for_model(model: Model) -> Calibration {
        let (name, text) = match model {
            Model::Vlp16 => ("vlp16.csv", VLP16_CSV),
            Model::Vlp16HiRes => ("vlp16_hires.csv", VLP16_HIRES_CSV),
            Model::Hdl32e => ("hdl32e.csv", HDL32E_CSV),
            Model::Vlp32c => ("vlp32c.csv", VLP32C_CSV),
        };
        let c = Calibration::from_str(text, Path::new(name))
            .expect("shipped calibration files are valid (tested)");
        debug_assert_eq!(c.lasers.len(), model.lasers());
        c
    }

    /// Reads a calibration file (CSV, `#` comments, header
    /// `laser_id,elevation_deg,azimuth_offset_deg,vertical_offset_mm`, one row per laser in id order).
    pub fn from_path(path: &Path) -> Result<Calibration> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Calibration::from_str(&text, path)
    }

    /// Parses calibration CSV text; `path` names it in errors.
    #[allow(clippy::should_implement_trait)] // needs the path for its error messages
    pub fn from_str(text: &str, path: &Path) -> Result<Calibration> {
        let bad = |line: usize, expected: &str, found: &str| Error::Text {
            path: path.to_path_buf(),
            line: line as u64,
            expected: expected.to_string(),
            found: found.to_string(),
        };
        let mut lasers = Vec::new();
        let mut header_seen = false;
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            if !header_seen {
                if line.replace(' ', "")
                    != "laser_id,elevation_deg,azimuth_offset_deg,vertical_offset_mm"
                {
                    return Err(bad(
                        i + 1,
                        "header laser_id,elevation_deg,azimuth_offset_deg,vertical_offset_mm",
                        line,
                    ));
                }
                header_seen = true;
                continue;
            }
            let f: Vec<&str> = line.split(',').map(str::trim).collect();
            if f.len() != 4 {
                return Err(bad(i + 1, "4 comma-separated fields", line));
            }
            let id: usize = f[0]
                .parse()
                .map_err(|_| bad(i + 1, "an integer laser id", f[0]))?;
            if id != lasers.len() {
                return Err(bad(
                    i + 1,
                    &format!("laser id {} (rows in id order)", lasers.len()),
                    f[0],
                ));
            }
            let num = |k: usize| -> Result<f64> {
                f[k].parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(i + 1, "a finite number", f[k]))
            };
            let (e, a, v) = (num(1)?, num(2)?, num(3)?);
            if !(-90.0..=90.0).contains(&e) {
                return Err(bad(i + 1, "an elevation within ±90°", f[1]));
            }
            lasers.push(LaserCalibration::new(e, a, v / 1000.0));
        }
        if lasers.is_empty() {
            return Err(bad(text.lines().count(), "at least one laser row", "none"));
        }
        Ok(Calibration { lasers })
    }

    /// The beam of `laser` fired at firing azimuth `azimuth_deg`: `(origin, unit direction)` in the
    /// sensor frame (VeloView axes, metres). The decoder computes every point as
    /// `origin + r · dir` with exactly this function, so a ray-caster that hits a surface at range
    /// `r` along it and encodes `r` gets its hit point back (within the distance quantisation).
    #[inline]
    pub fn ray(
        &self,
        laser: usize,
        azimuth_deg: f64,
        vertical_correction: bool,
    ) -> ([f64; 3], [f64; 3]) {
        let l = &self.lasers[laser];
        let (sa, ca) = self.azimuth_sin_cos(laser, azimuth_deg);
        let (sw, cw) = (l.sin_elevation, l.cos_elevation);
        let dir = [cw * sa, cw * ca, sw];
        let origin = if vertical_correction {
            [0.0, 0.0, l.vertical_offset_m]
        } else {
            [0.0; 3]
        };
        (origin, dir)
    }

    /// The azimuth offset of `laser` in whole 0.01° steps, in `0..36000`, when it is one
    /// (within 1e-9°); `None` for offsets between steps (those take the `sin_cos` path).
    pub fn azimuth_offset_steps(&self, laser: usize) -> Option<u32> {
        let off = self.lasers[laser].azimuth_offset_deg / AZIMUTH_UNIT_DEG;
        let k = off.round();
        ((off - k).abs() < 1e-7).then(|| (k as i64).rem_euclid(i64::from(AZIMUTH_PER_TURN)) as u32)
    }

    /// `(sin α, cos α)` of `α = azimuth_deg + azimuth_offset_deg[laser]`: from
    /// [`azimuth_sin_cos_table`] when `azimuth_deg` is exactly a whole 0.01° step `k · 0.01` (as
    /// the decoder's packet-rate azimuths are) and the offset is whole steps, else `sin_cos`.
    /// The decoder uses the same rule, so both give the same bits.
    #[inline]
    pub fn azimuth_sin_cos(&self, laser: usize, azimuth_deg: f64) -> (f64, f64) {
        let k = (azimuth_deg * 100.0).round();
        if (0.0..f64::from(AZIMUTH_PER_TURN)).contains(&k)
            && k * AZIMUTH_UNIT_DEG == azimuth_deg
            && let Some(o) = self.azimuth_offset_steps(laser)
        {
            let i = (k as u32 + o) % u32::from(AZIMUTH_PER_TURN);
            return azimuth_sin_cos_table()[i as usize];
        }
        (azimuth_deg + self.lasers[laser].azimuth_offset_deg)
            .to_radians()
            .sin_cos()
    }

    /// The point at range `r` [m] along [`Calibration::ray`].
    #[inline]
    pub fn point(
        &self,
        laser: usize,
        azimuth_deg: f64,
        r: f64,
        vertical_correction: bool,
    ) -> [f64; 3] {
        let (o, d) = self.ray(laser, azimuth_deg, vertical_correction);
        [o[0] + r * d[0], o[1] + r * d[1], o[2] + r * d[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_files_parse_with_the_right_laser_counts() {
        for m in Model::ALL {
            assert_eq!(Calibration::for_model(m).lasers.len(), m.lasers(), "{m}");
        }
        let c = Calibration::for_model(Model::Vlp16);
        let el: Vec<f64> = c.lasers.iter().map(|l| l.elevation_deg).collect();
        assert_eq!(
            el,
            [
                -15., 1., -13., 3., -11., 5., -9., 7., -7., 9., -5., 11., -3., 13., -1., 15.
            ]
        );
        assert!((c.lasers[0].vertical_offset_m - 0.0112).abs() < 1e-12);
    }

    #[test]
    fn ray_is_unit_and_veloview_axes() {
        let c = Calibration::for_model(Model::Vlp16);
        // laser 1 (ω = 1°) at azimuth 90° looks along +X.
        let (o, d) = c.ray(1, 90.0, false);
        assert_eq!(o, [0.0; 3]);
        assert!((d[0] - 1f64.to_radians().cos()).abs() < 1e-12 && d[1].abs() < 1e-12);
        let (o, d) = c.ray(0, 33.0, true);
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((n - 1.0).abs() < 1e-12);
        // The origin sits on the rotation axis, v above the centre.
        assert_eq!(o, [0.0, 0.0, 0.0112]);
    }

    #[test]
    fn bad_rows_name_the_line() {
        let e = Calibration::from_str(
            "laser_id,elevation_deg,azimuth_offset_deg,vertical_offset_mm\n0,1,x,0\n",
            Path::new("c.csv"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.csv") && e.contains("line 2"), "{e}");
        assert!(Calibration::from_str("0,1,2,3\n", Path::new("c.csv")).is_err());
    }
}
