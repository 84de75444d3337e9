//! Scene primitives and their ray intersections: spheres (apples), slightly bent discs (leaves),
//! finite cylinders (trunk and branch segments) and the ground plane.
//!
//! Every intersection returns the ray parameter `t` [m] (rays have unit directions), the shading
//! normal facing the ray, and the *edge distance* `d_edge` [m]: how far the hit lies inside the
//! primitive's silhouette as seen along the ray. The reflectance model (METHODS §6) uses it for
//! partial beam cover near silhouettes (`f_edge`) and mixed pixels.

use crate::vec3::V3;
use serde::{Deserialize, Serialize};

/// A ray `o + t·d`, `d` a unit vector, `t` in metres.
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    /// Origin [m].
    pub o: V3,
    /// Unit direction.
    pub d: V3,
}

/// The geometry of one primitive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A sphere of centre `c` and radius `r` [m].
    Sphere {
        /// Centre [m].
        c: V3,
        /// Radius [m].
        r: f64,
    },
    /// A flat disc of centre `c`, unit normal `n`, radius `r`; `bend` [1/m] tilts the shading
    /// normal by `bend·q` at in-plane offset `q` (a leaf cupped like a cap of radius 1/bend).
    Disc {
        /// Centre [m].
        c: V3,
        /// Unit normal.
        n: V3,
        /// Radius [m].
        r: f64,
        /// Curvature of the shading normal [1/m].
        bend: f64,
    },
    /// A finite open cylinder from `a` along the unit axis `u` for `h` metres, radius `r`.
    Cylinder {
        /// Base centre [m].
        a: V3,
        /// Unit axis.
        u: V3,
        /// Length [m].
        h: f64,
        /// Radius [m].
        r: f64,
    },
}

/// A ray-primitive intersection.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Ray parameter (range from the ray origin) [m].
    pub t: f64,
    /// Unit shading normal, facing the ray (`n·d ≤ 0`).
    pub n: V3,
    /// Distance of the hit inside the silhouette, as seen along the ray [m].
    pub d_edge: f64,
}

impl Shape {
    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (V3, V3) {
        match *self {
            Shape::Sphere { c, r } => {
                let e = V3::new(r, r, r);
                (c - e, c + e)
            }
            Shape::Disc { c, n, r, .. } => {
                // Extent of a disc along axis k: r·sqrt(1 − n_k²).
                let e = V3::new(
                    r * (1.0 - n.x * n.x).max(0.0).sqrt(),
                    r * (1.0 - n.y * n.y).max(0.0).sqrt(),
                    r * (1.0 - n.z * n.z).max(0.0).sqrt(),
                );
                (c - e, c + e)
            }
            Shape::Cylinder { a, u, h, r } => {
                let b = a + u * h;
                let e = V3::new(
                    r * (1.0 - u.x * u.x).max(0.0).sqrt(),
                    r * (1.0 - u.y * u.y).max(0.0).sqrt(),
                    r * (1.0 - u.z * u.z).max(0.0).sqrt(),
                );
                (a.min(b) - e, a.max(b) + e)
            }
        }
    }

    /// A representative centre (for BVH partitioning).
    pub fn centroid(&self) -> V3 {
        let (lo, hi) = self.bounds();
        (lo + hi) * 0.5
    }

    /// The nearest intersection with `t` in `(t_min, t_max)`: [`Shape::hit_t`] then
    /// [`Shape::hit_at`].
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        self.hit_t(ray, t_min, t_max).map(|t| self.hit_at(ray, t))
    }

    /// The ray parameter of the nearest intersection with `t` in `(t_min, t_max)`, without the
    /// normal and edge distance (the cheap test run on every candidate during traversal).
    #[inline]
    pub fn hit_t(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Shape::Sphere { c, r } => {
                let oc = ray.o - c;
                let b = oc.dot(ray.d);
                let disc = b * b - (oc.dot(oc) - r * r);
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                let mut t = -b - s;
                if t <= t_min {
                    t = -b + s;
                }
                (t > t_min && t < t_max).then_some(t)
            }
            Shape::Disc { c, n, r, .. } => {
                let denom = n.dot(ray.d);
                if denom.abs() < 1e-9 {
                    return None;
                }
                let t = (c - ray.o).dot(n) / denom;
                if t <= t_min || t >= t_max {
                    return None;
                }
                let q = ray.o + ray.d * t - c;
                let qq = q.dot(q);
                // Cheap reject well outside the rim; the exact test on the rim as before.
                if qq > r * r * (1.0 + 1e-9) || qq.sqrt() > r {
                    return None;
                }
                Some(t)
            }
            Shape::Cylinder { a, u, h, r } => {
                // Solve |(o + t d − a) − ((o + t d − a)·u) u|² = r².
                let oa = ray.o - a;
                let du = ray.d.dot(u);
                let ou = oa.dot(u);
                let dp = ray.d - u * du;
                let op = oa - u * ou;
                let qa = dp.dot(dp);
                if qa < 1e-12 {
                    return None;
                }
                let qb = dp.dot(op);
                let qc = op.dot(op) - r * r;
                let disc = qb * qb - qa * qc;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                [(-qb - s) / qa, (-qb + s) / qa].into_iter().find(|&t| {
                    let along = ou + t * du;
                    t > t_min && t < t_max && (0.0..=h).contains(&along)
                })
            }
        }
    }

    /// The full intersection at ray parameter `t` (from [`Shape::hit_t`]): shading normal
    /// facing the ray and edge distance.
    #[inline]
    pub fn hit_at(&self, ray: &Ray, t: f64) -> Hit {
        match *self {
            Shape::Sphere { c, r } => {
                let oc = ray.o - c;
                let b = oc.dot(ray.d);
                let oc2 = oc.dot(oc);
                let p = ray.o + ray.d * t;
                let mut n = (p - c) * (1.0 / r);
                if n.dot(ray.d) > 0.0 {
                    n = -n;
                }
                // Impact parameter = distance of the centre from the ray line.
                let impact = (oc2 - b * b).max(0.0).sqrt();
                Hit {
                    t,
                    n,
                    d_edge: (r - impact).max(0.0),
                }
            }
            Shape::Disc { c, n, r, bend } => {
                let p = ray.o + ray.d * t;
                let q = p - c;
                let qn = q.norm();
                let mut ns = (n + q * bend).normalize();
                if ns.dot(ray.d) > 0.0 {
                    ns = -ns;
                }
                // Distance to the rim, foreshortened along the radial direction as seen on the ray.
                let fore = if qn > 0.0 {
                    let qd = q.dot(ray.d) / qn;
                    (1.0 - qd * qd).max(0.0).sqrt()
                } else {
                    1.0
                };
                Hit {
                    t,
                    n: ns,
                    d_edge: (r - qn) * fore,
                }
            }
            Shape::Cylinder { a, u, h, r } => {
                let oa = ray.o - a;
                let du = ray.d.dot(u);
                let ou = oa.dot(u);
                let op = oa - u * ou;
                let along = ou + t * du;
                let p = ray.o + ray.d * t;
                let mut n = ((p - a) - u * along).normalize();
                if n.dot(ray.d) > 0.0 {
                    n = -n;
                }
                // Distance between the ray line and the axis line.
                let dxu = ray.d.cross(u);
                let l = dxu.norm();
                let dist = if l > 1e-12 {
                    (oa.dot(dxu) / l).abs()
                } else {
                    op.norm()
                };
                let d_edge = (r - dist).max(0.0).min(along.min(h - along).max(0.0));
                Hit { t, n, d_edge }
            }
        }
    }
}

/// The nearest hit of `ray` with the horizontal plane `z = z0` within `|x| ≤ half_width`, or
/// `None`. Its edge distance is infinite (the ground has no silhouette).
pub fn intersect_ground(ray: &Ray, z0: f64, half_width: f64, t_max: f64) -> Option<Hit> {
    if ray.d.z >= -1e-9 {
        return None;
    }
    let t = (z0 - ray.o.z) / ray.d.z;
    if t <= 0.0 || t >= t_max {
        return None;
    }
    let p = ray.o + ray.d * t;
    if p.x.abs() > half_width {
        return None;
    }
    Some(Hit {
        t,
        n: V3::new(0.0, 0.0, 1.0),
        d_edge: f64::INFINITY,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray {
            o: V3::from_array(o),
            d: V3::from_array(d).normalize(),
        }
    }

    #[test]
    fn sphere_hit_range_normal_and_edge() {
        let s = Shape::Sphere {
            c: V3::new(0.0, 2.0, 0.0),
            r: 0.04,
        };
        let h = s
            .intersect(&ray([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 10.0)
            .unwrap();
        assert!((h.t - 1.96).abs() < 1e-12);
        assert!((h.n.y + 1.0).abs() < 1e-12);
        assert!((h.d_edge - 0.04).abs() < 1e-12);
        // Grazing ray: 1 mm inside the silhouette.
        let h = s
            .intersect(&ray([0.039, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 10.0)
            .unwrap();
        assert!((h.d_edge - 0.001).abs() < 1e-9);
        assert!(
            s.intersect(&ray([0.041, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 10.0)
                .is_none()
        );
        // t_max excludes the hit.
        assert!(
            s.intersect(&ray([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 1.0)
                .is_none()
        );
    }

    #[test]
    fn disc_and_cylinder() {
        let d = Shape::Disc {
            c: V3::new(0.0, 1.0, 0.0),
            n: V3::new(0.0, 1.0, 0.0),
            r: 0.02,
            bend: 0.0,
        };
        let h = d
            .intersect(&ray([0.01, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 5.0)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-12 && (h.d_edge - 0.01).abs() < 1e-12);
        assert!(h.n.y < 0.0, "normal faces the ray");
        assert!(
            d.intersect(&ray([0.03, 0.0, 0.0], [0.0, 1.0, 0.0]), 0.0, 5.0)
                .is_none()
        );
        let c = Shape::Cylinder {
            a: V3::new(0.0, 1.0, 0.0),
            u: V3::new(0.0, 0.0, 1.0),
            h: 1.0,
            r: 0.05,
        };
        let h = c
            .intersect(&ray([0.0, 0.0, 0.5], [0.0, 1.0, 0.0]), 0.0, 5.0)
            .unwrap();
        assert!((h.t - 0.95).abs() < 1e-12 && (h.d_edge - 0.05).abs() < 1e-12);
        assert!(
            c.intersect(&ray([0.0, 0.0, 1.5], [0.0, 1.0, 0.0]), 0.0, 5.0)
                .is_none()
        );
        let (lo, hi) = c.bounds();
        assert!(lo.z <= 0.0 && hi.z >= 1.0 && (hi.x - 0.05).abs() < 1e-12);
    }
}
