//! Cameras of a photo set: one [`Camera`] type for every source (COLMAP models, Agisoft
//! Metashape/PhotoScan XML, Bundler .out), with `project(point) → pixel` and `ray(pixel)`.
//!
//! ## Frames and conventions
//! - `camera_from_world` is a rigid transform (rotation quaternion + translation, COLMAP's
//!   `cam_from_world`): `p_cam = R · p_world + t`, metres. The camera frame is COLMAP's/OpenCV's:
//!   x right, y down, z forward (the viewing direction). The camera centre in the world is
//!   `C = −Rᵀ t`.
//! - Pixels follow COLMAP: the top-left corner of the image is (0, 0), the centre of the top-left
//!   pixel is (0.5, 0.5); `project` returns continuous coordinates, pixel `(⌊u⌋, ⌊v⌋)` holds it.
//! - Bundler's cameras look down −z with y up and pixels from the image centre; Metashape's
//!   cameras carry camera→chunk transforms and a chunk→world similarity. The readers convert both
//!   to the convention above (see [`bundler`] and [`metashape`]).
//!
//! P7 §2 (METHODS §4.3): the reference code projects with `p = K [R | T] x`; the models here add the
//! lens distortion that the SfM software estimated.

pub mod bundler;
pub mod colmap;
pub mod metashape;
pub mod model;

pub use model::{CameraModel, Intrinsics};

use crate::error::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

/// A sparse 3D point of an SfM model (COLMAP points3D, Bundler points).
#[derive(Debug, Clone, PartialEq)]
pub struct SparsePoint {
    /// The point's id in its file (COLMAP id; 0-based index for Bundler).
    pub id: u64,
    /// Position, world frame [m].
    pub xyz: [f64; 3],
    /// Colour.
    pub rgb: [u8; 3],
    /// Mean reprojection error [pixels] (−1 when unknown).
    pub error: f64,
}

/// A camera that a reader found but could not use (not aligned, no size...), with the reason.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SkippedCamera {
    /// Image name or label.
    pub name: String,
    /// Why it was skipped.
    pub reason: String,
}

/// The cameras of a photo set as read from one SfM file or model directory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraSet {
    /// The usable cameras, in the file's order (COLMAP: by image id).
    pub cameras: Vec<Camera>,
    /// The sparse points of the model, when the format has them.
    pub points: Vec<SparsePoint>,
    /// Cameras present in the file but unusable (unaligned...), with the reason.
    pub skipped: Vec<SkippedCamera>,
}

/// One photo's camera: image name, size, intrinsics and pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The image file name (as in the camera file; masks are matched to it by file stem).
    pub image_name: String,
    /// Image width [pixels].
    pub width: u32,
    /// Image height [pixels].
    pub height: u32,
    /// Lens model and parameters.
    pub intrinsics: Intrinsics,
    /// Pose: `p_cam = camera_from_world · p_world` (COLMAP `cam_from_world`).
    pub camera_from_world: Isometry3<f64>,
}

impl Camera {
    /// A camera from its parts; checks the size and the intrinsics.
    pub fn new(
        image_name: impl Into<String>,
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        camera_from_world: Isometry3<f64>,
    ) -> Result<Self> {
        let image_name = image_name.into();
        if width == 0 || height == 0 {
            return Err(Error::Invalid(format!(
                "camera {image_name:?}: image size {width}×{height} must be positive"
            )));
        }
        let intrinsics = Intrinsics::new(intrinsics.model, intrinsics.params)?;
        Ok(Camera {
            image_name,
            width,
            height,
            intrinsics,
            camera_from_world,
        })
    }

    /// A camera at `eye` looking at `target`, with the image's "up" as close to `up` as possible
    /// (world frame, metres). Handy for synthetic scenes.
    pub fn look_at(
        image_name: impl Into<String>,
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
    ) -> Result<Self> {
        let eye = Vector3::from(eye);
        let z = Vector3::from(target) - eye;
        let up = Vector3::from(up);
        let zn = z
            .try_normalize(1e-12)
            .ok_or_else(|| Error::Invalid("look_at: eye and target coincide".to_string()))?;
        // Image y points down, so the camera x is (−up) × z.
        let x = (-up).cross(&zn).try_normalize(1e-12).ok_or_else(|| {
            Error::Invalid("look_at: viewing direction parallel to up".to_string())
        })?;
        let y = zn.cross(&x);
        // Rows of camera_from_world's rotation are the camera axes in world coordinates.
        let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), zn.transpose()]);
        let rot = UnitQuaternion::from_matrix(&r);
        let t = -(rot * eye);
        Camera::new(
            image_name,
            width,
            height,
            intrinsics,
            Isometry3::from_parts(Translation3::from(t), rot),
        )
    }

    /// The camera centre in the world frame, `C = −Rᵀ t`.
    pub fn center(&self) -> [f64; 3] {
        let c = self.camera_from_world.inverse() * Point3::origin();
        [c.x, c.y, c.z]
    }

    /// The world-frame point in the camera frame.
    pub fn to_camera(&self, p_world: [f64; 3]) -> [f64; 3] {
        let p = self.camera_from_world * Point3::from(p_world);
        [p.x, p.y, p.z]
    }

    /// Pixel coordinates of a world point (COLMAP convention), `None` behind the camera. The
    /// pixel may lie outside the image; see [`Camera::contains`].
    pub fn project(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        self.intrinsics
            .img_from_cam(self.to_camera(p_world), self.width, self.height)
    }

    /// True when the continuous pixel coordinates fall inside the image.
    pub fn contains(&self, pixel: [f64; 2]) -> bool {
        pixel[0] >= 0.0
            && pixel[1] >= 0.0
            && pixel[0] < self.width as f64
            && pixel[1] < self.height as f64
    }

    /// The viewing ray of a pixel: origin (the camera centre) and unit direction, world frame.
    /// `None` when the undistortion does not converge.
    pub fn ray(&self, pixel: [f64; 2]) -> Option<([f64; 3], [f64; 3])> {
        let n = self
            .intrinsics
            .cam_from_img(pixel, self.width, self.height)?;
        let d_cam = Vector3::new(n[0], n[1], 1.0).normalize();
        let d = self.camera_from_world.rotation.inverse() * d_cam;
        Some((self.center(), [d.x, d.y, d.z]))
    }

    /// The rotation matrix `R` of `camera_from_world`, row-major.
    pub fn rotation_matrix(&self) -> [[f64; 3]; 3] {
        let m = self
            .camera_from_world
            .rotation
            .to_rotation_matrix()
            .into_inner();
        [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ]
    }

    /// The file stem of the image name (directories and extension removed): the key masks are
    /// matched by.
    pub fn stem(&self) -> &str {
        image_stem(&self.image_name)
    }
}

/// Reads the cameras of a photo set from `path`: a COLMAP model directory (text or binary), a
/// Metashape/PhotoScan `.xml`, or a Bundler `.out` (its image list is `bundler_list`, else
/// `list.txt` or `<stem>.list.txt` beside it; Bundler has no image sizes, so `image_size(name)`
/// supplies them, e.g. from the masks).
pub fn read(
    path: &std::path::Path,
    bundler_list: Option<&std::path::Path>,
    image_size: &dyn Fn(&str) -> Option<(u32, u32)>,
) -> Result<CameraSet> {
    if path.is_dir() {
        return colmap::read(path);
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "xml" => metashape::read_xml(path),
        "out" => {
            let list = match bundler_list {
                Some(l) => l.to_path_buf(),
                None => {
                    let dir = path.parent().unwrap_or(std::path::Path::new("."));
                    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                    // Bundler's own `list.txt`, and the `<stem>.list.txt` / `<stem>_list.txt`
                    // that exporters (and `fruitcloud simulate`) write beside `<stem>.out`.
                    let tried = [
                        dir.join(format!("{stem}.list.txt")),
                        dir.join(format!("{stem}_list.txt")),
                        dir.join("list.txt"),
                    ];
                    match tried.iter().find(|p| p.exists()) {
                        Some(p) => p.clone(),
                        None => {
                            return Err(Error::Invalid(format!(
                                "{}: no image list beside it (tried {}); give --bundler-list",
                                path.display(),
                                tried
                                    .iter()
                                    .map(|p| p.display().to_string())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )));
                        }
                    }
                }
            };
            bundler::read_out(path, &list, image_size)
        }
        _ => Err(Error::unsupported(
            path,
            "cameras must be a COLMAP model directory, a Metashape .xml or a Bundler .out",
        )),
    }
}

/// The file stem of an image name: the part after the last `/` or `\`, without its extension.
pub fn image_stem(name: &str) -> &str {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    match base.rfind('.') {
        Some(i) if i > 0 => &base[..i],
        _ => base,
    }
}

/// A rigid transform from a row-major rotation matrix and a translation; the matrix is
/// re-orthonormalised (nearest rotation) so slightly noisy files are accepted.
pub fn isometry_from_rt(r: [[f64; 3]; 3], t: [f64; 3]) -> Isometry3<f64> {
    let m = Matrix3::from_fn(|i, j| r[i][j]);
    let rot = UnitQuaternion::from_matrix(&m);
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rot)
}

/// Checks that `r` (row-major) is a rotation within `tol` (orthonormal, det +1).
pub fn is_rotation(r: &[[f64; 3]; 3], tol: f64) -> bool {
    let m = Matrix3::from_fn(|i, j| r[i][j]);
    let e = m * m.transpose() - Matrix3::identity();
    e.iter().all(|v| v.abs() < tol) && (m.determinant() - 1.0).abs() < tol
}
