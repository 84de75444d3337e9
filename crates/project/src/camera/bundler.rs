//! Bundler v0.3 `.out` files and their image list (`list.txt`) — what the P7 reference code
//! (`SfM_3D_fruit_detection`) reads.
//!
//! ```text
//! # Bundle file v0.3
//! <num_cameras> <num_points>
//! per camera:  f k1 k2 / R (3 rows of 3) / t (3)
//! per point:   x y z / r g b / n (image key x y)×n
//! ```
//! Bundler's camera looks down −z with y up, and image coordinates are measured from the image
//! centre with y up: `P = R·X + t`, `p = −P/P.z`, `p' = f·(1 + k1‖p‖² + k2‖p‖⁴)·p`. In COLMAP's
//! convention this is the `RADIAL` model with `cx = w/2`, `cy = h/2` and the camera frame flipped
//! by `diag(1, −1, −1)`: `R_colmap = diag(1,−1,−1)·R`, `t_colmap = diag(1,−1,−1)·t`; then the pixel
//! is `(w/2 + p'.x, h/2 − p'.y)`. A camera with `f = 0` was not registered by Bundler and is
//! skipped. Bundler stores no image sizes; the caller supplies them (from the photos or masks).
//! The list has one image path per line (optionally followed by `0 focal`), in camera order.

use super::{Camera, CameraModel, CameraSet, Intrinsics, SkippedCamera, SparsePoint};
use crate::error::{Error, Location, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// Reads a Bundler `.out` and its image list. `image_size(name)` gives each image's size
/// (`None` skips the camera with that reason).
pub fn read_out(
    out: &Path,
    list: &Path,
    image_size: &dyn Fn(&str) -> Option<(u32, u32)>,
) -> Result<CameraSet> {
    let ltext = std::fs::read_to_string(list).map_err(|e| Error::io(list, e))?;
    let names: Vec<String> = ltext
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect();
    let text = std::fs::read_to_string(out).map_err(|e| Error::io(out, e))?;
    // Tokens with their line numbers, after the header comment lines.
    let mut toks = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#'))
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i as u64 + 1, t)));
    let mut last_line = 1;
    let mut next = |what: &str| -> Result<f64> {
        match toks.next() {
            None => Err(Error::format(
                out,
                Location::Line(last_line),
                what.to_string(),
                "end of file",
            )),
            Some((ln, t)) => {
                last_line = ln;
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        Error::format(out, Location::Line(ln), what.to_string(), format!("{t:?}"))
                    })
            }
        }
    };
    let nc = next("the number of cameras")?;
    let np = next("the number of points")?;
    if nc < 0.0 || np < 0.0 || nc.fract() != 0.0 || np.fract() != 0.0 {
        return Err(Error::format(
            out,
            Location::Line(1),
            "non-negative integer camera and point counts",
            format!("{nc} {np}"),
        ));
    }
    let (nc, np) = (nc as usize, np as usize);
    if names.len() < nc {
        return Err(Error::format(
            list,
            Location::Line(names.len() as u64 + 1),
            format!("{nc} image names (one per camera of {})", out.display()),
            format!("{} names", names.len()),
        ));
    }
    let mut set = CameraSet::default();
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    for (i, name) in names.iter().enumerate().take(nc) {
        let f = next("a focal length")?;
        let k1 = next("k1")?;
        let k2 = next("k2")?;
        let mut r = [0.0; 9];
        for v in &mut r {
            *v = next("a rotation element")?;
        }
        let mut t = [0.0; 3];
        for v in &mut t {
            *v = next("a translation element")?;
        }
        if f == 0.0 {
            set.skipped.push(SkippedCamera {
                name: name.clone(),
                reason: "not registered by Bundler (f = 0)".into(),
            });
            continue;
        }
        let Some((w, h)) = image_size(name) else {
            set.skipped.push(SkippedCamera {
                name: name.clone(),
                reason: "image size unknown".into(),
            });
            continue;
        };
        let rm = flip * Matrix3::from_row_slice(&r);
        if !super::is_rotation(
            &[
                [rm[(0, 0)], rm[(0, 1)], rm[(0, 2)]],
                [rm[(1, 0)], rm[(1, 1)], rm[(1, 2)]],
                [rm[(2, 0)], rm[(2, 1)], rm[(2, 2)]],
            ],
            1e-4,
        ) {
            return Err(Error::format(
                out,
                Location::Line(last_line),
                format!("camera {i} ({name}): a rotation matrix"),
                format!("{r:?}"),
            ));
        }
        let tv = flip * Vector3::from(t);
        let iso = Isometry3::from_parts(Translation3::from(tv), UnitQuaternion::from_matrix(&rm));
        let intr = Intrinsics::new(
            CameraModel::Radial,
            vec![f, w as f64 / 2.0, h as f64 / 2.0, k1, k2],
        )?;
        set.cameras
            .push(Camera::new(name.clone(), w, h, intr, iso)?);
    }
    for id in 0..np {
        let mut xyz = [0.0; 3];
        for v in &mut xyz {
            *v = next("a point coordinate")?;
        }
        let mut rgb = [0u8; 3];
        for v in &mut rgb {
            *v = next("a colour")?.clamp(0.0, 255.0) as u8;
        }
        let nv = next("a view count")?;
        // A hostile count ends at the file's last token (the `next` error), not in an overflow.
        for _ in 0..(nv.max(0.0) as usize).saturating_mul(4) {
            next("a view (image, key, x, y)")?;
        }
        set.points.push(SparsePoint {
            id: id as u64,
            xyz,
            rgb,
            error: -1.0,
        });
    }
    Ok(set)
}

/// Bundler parameters `(f, k1, k2)` of a camera when exactly representable: a COLMAP
/// `SIMPLE_PINHOLE`, `SIMPLE_RADIAL`, `RADIAL` (or `PINHOLE` with `fx = fy`) with the principal point
/// at the image centre.
pub fn to_bundler(c: &Camera) -> Option<[f64; 3]> {
    let p = &c.intrinsics.params;
    let (f, cx, cy, k1, k2) = match c.intrinsics.model {
        CameraModel::SimplePinhole => (p[0], p[1], p[2], 0.0, 0.0),
        CameraModel::Pinhole if p[0] == p[1] => (p[0], p[2], p[3], 0.0, 0.0),
        CameraModel::SimpleRadial => (p[0], p[1], p[2], p[3], 0.0),
        CameraModel::Radial => (p[0], p[1], p[2], p[3], p[4]),
        _ => return None,
    };
    let centred =
        (cx - c.width as f64 / 2.0).abs() < 1e-9 && (cy - c.height as f64 / 2.0).abs() < 1e-9;
    centred.then_some([f, k1, k2])
}

/// Writes a Bundler v0.3 `.out` (cameras and `points`, with empty view lists) and its image list.
pub fn write_out(
    out: &Path,
    list: &Path,
    cameras: &[Camera],
    points: &[SparsePoint],
) -> Result<()> {
    let mut params = Vec::with_capacity(cameras.len());
    for c in cameras {
        params.push(to_bundler(c).ok_or_else(|| {
            Error::unsupported(out, format!("camera {:?}: Bundler stores only f, k1, k2 with the principal point at the image centre; {} {:?} is not representable", c.image_name, c.intrinsics.model, c.intrinsics.params))
        })?);
    }
    pointcloud::atomic::write_with(out, |w| {
        writeln!(w, "# Bundle file v0.3")?;
        writeln!(w, "{} {}", cameras.len(), points.len())?;
        for (c, p) in cameras.iter().zip(&params) {
            writeln!(w, "{:?} {:?} {:?}", p[0], p[1], p[2])?;
            let r = c.rotation_matrix();
            let t = c.camera_from_world.translation.vector;
            for (row, s) in r.iter().zip([1.0, -1.0, -1.0]) {
                writeln!(w, "{:?} {:?} {:?}", s * row[0], s * row[1], s * row[2])?;
            }
            writeln!(w, "{:?} {:?} {:?}", t.x, -t.y, -t.z)?;
        }
        for p in points {
            writeln!(w, "{:?} {:?} {:?}", p.xyz[0], p.xyz[1], p.xyz[2])?;
            writeln!(w, "{} {} {}", p.rgb[0], p.rgb[1], p.rgb[2])?;
            writeln!(w, "0")?;
        }
        Ok(())
    })?;
    pointcloud::atomic::write_with(list, |w| {
        for c in cameras {
            writeln!(w, "{}", c.image_name)?;
        }
        Ok(())
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// fuzz/regressions/bundler/crash-e1cadbfe…: a point's view count of 1e19 overflowed
    /// `count * 4` before reading the views; now the file ends in a named error.
    #[test]
    fn huge_view_count_is_an_error_not_an_overflow() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("bundle.out");
        let list = d.path().join("list.txt");
        std::fs::write(
            &out,
            "# Bundle file v0.3\n1 1\n500 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 0\n\
             0 0 5\n255 0 0\n1e19 0 0 1.0 2.0\n",
        )
        .unwrap();
        std::fs::write(&list, "a.png\n").unwrap();
        let e = read_out(&out, &list, &|_| Some((100, 100))).unwrap_err();
        assert!(e.to_string().contains("bundle.out"), "{e}");
    }
}
