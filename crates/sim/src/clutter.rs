//! The false-positive sources of a real row (`[simulate.clutter]`, [`ClutterConfig`]; issue 17):
//! what makes real clusters that are not fruit, which the clean simulator lacks.
//!
//! - **Glossy foliage and bark** (in [`crate::scene`]): a share of leaf spurs and of wood
//!   segments carry a specular lobe, `R += lobe · cos(α)^n` ([`crate::reflectance`]), bright
//!   only near normal incidence: a few neighbouring leaves of one spur facing the scanner give a
//!   fruit-sized bright blob, a single leaf a flat patch, a branch a bright stripe.
//! - **Bright twigs** ([`twigs`]): thin straight cylinders (r 3-8 mm) with pale bark hanging off
//!   the limbs: linear clusters.
//! - **Tags** ([`tags`]): retro-reflective cards on the scaffolds (bytes 101-255): flat, very
//!   bright clusters.
//! - **Orchard hardware** ([`hardware`]): trellis posts (8-12 cm, a cut top), trellis wires
//!   (2-4 mm) and the drip line with its drippers along the row centre line.
//!
//! Mixed pixels at silhouettes are part of the reflectance model already
//! (`[simulate.reflectance] mixed_pixel_fraction`).

use crate::bvh::Prim;
use crate::config::ClutterConfig;
use crate::geometry::Shape;
use crate::rng::{normal, std_normal};
use crate::scene::{Limb, Material, Object};
use crate::vec3::V3;
use pointcloud::label;
use rand::Rng;

/// Where the clutter's objects and primitives go (the scene's tables).
pub(crate) struct Sink<'a> {
    pub(crate) cfg: &'a ClutterConfig,
    pub(crate) objects: &'a mut Vec<Object>,
    pub(crate) prims: &'a mut Vec<Prim>,
}

impl Sink<'_> {
    fn object(&mut self, material: Material, rho: f64, label: i32, tree: u16) -> u32 {
        let max = if material == Material::Retro {
            255.0
        } else {
            98.0
        };
        self.objects.push(Object {
            material,
            rho: rho.clamp(2.0, max) as f32,
            label,
            tree,
            lobe: 0.0,
        });
        (self.objects.len() - 1) as u32
    }

    fn prim(&mut self, shape: Shape, object: u32) {
        self.prims.push(Prim { shape, object });
    }

    /// Cylinder segments of at most `seg` metres from `a` to `b`, one object (and ρ) each.
    #[allow(clippy::too_many_arguments)]
    fn rod<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        a: V3,
        b: V3,
        r: f64,
        seg: f64,
        rho: [f64; 2],
        material: Material,
        label: i32,
    ) {
        let d = b - a;
        let len = d.norm();
        if len < 1e-6 || r <= 0.0 {
            return;
        }
        let u = d * (1.0 / len);
        let n = (len / seg).ceil().max(1.0) as usize;
        let h = len / n as f64;
        for k in 0..n {
            let obj = self.object(material, normal(rng, rho[0], rho[1]), label, u16::MAX);
            self.prim(
                Shape::Cylinder {
                    a: a + u * (h * k as f64),
                    u,
                    h,
                    r,
                },
                obj,
            );
        }
    }
}

fn uniform<R: Rng + ?Sized>(rng: &mut R, [lo, hi]: [f64; 2]) -> f64 {
    lo + (hi - lo).max(0.0) * rng.random::<f64>()
}

fn unit<R: Rng + ?Sized>(rng: &mut R) -> V3 {
    loop {
        let v = V3::new(std_normal(rng), std_normal(rng), std_normal(rng));
        let n = v.norm();
        if n > 1e-9 {
            return v * (1.0 / n);
        }
    }
}

/// A random point on the limbs (by length) and the limb's direction there.
fn on_limbs<R: Rng + ?Sized>(rng: &mut R, limbs: &[Limb]) -> Option<(V3, V3)> {
    let total: f64 = limbs.iter().map(Limb::len).sum();
    if total <= 0.0 {
        return None;
    }
    let mut s = rng.random::<f64>() * total;
    for l in limbs {
        if s <= l.len() {
            let p = l.at(s);
            let q = l.at((s + 0.02).min(l.len()));
            let d = q - p;
            let dir = if d.norm() > 1e-9 {
                d.normalize()
            } else {
                V3::new(0.0, 0.0, 1.0)
            };
            return Some((p, dir));
        }
        s -= l.len();
    }
    None
}

/// Bright twigs of one tree: `twigs_per_tree` straight cylinders from points on its limbs,
/// growing outward and up (water sprouts, pruning stubs).
pub(crate) fn twigs<R: Rng + ?Sized>(sink: &mut Sink, rng: &mut R, limbs: &[Limb], tree: u16) {
    let c = sink.cfg.clone();
    for _ in 0..c.twigs_per_tree {
        let Some((p, _)) = on_limbs(rng, limbs) else {
            return;
        };
        let dir = (unit(rng) + V3::new(0.0, 0.0, 0.8)).normalize();
        let len = uniform(rng, c.twig_length_m);
        let r = uniform(rng, c.twig_radius_m);
        let rho = normal(rng, c.twig_rho[0], c.twig_rho[1]);
        let obj = sink.object(Material::Wood, rho, label::WOOD, tree);
        sink.prim(
            Shape::Cylinder {
                a: p,
                u: dir,
                h: len,
                r,
            },
            obj,
        );
    }
}

/// Tags of one tree: `tags_per_tree` retro-reflective round cards hung on its limbs between 0.7
/// and 2.2 m, facing an alley (either side) with some tilt.
pub(crate) fn tags<R: Rng + ?Sized>(sink: &mut Sink, rng: &mut R, limbs: &[Limb], tree: u16) {
    let c = sink.cfg.clone();
    let mut placed = 0;
    for _ in 0..c.tags_per_tree * 50 {
        if placed == c.tags_per_tree {
            break;
        }
        let Some((p, _)) = on_limbs(rng, limbs) else {
            return;
        };
        if !(0.7..=2.2).contains(&p.z) {
            continue;
        }
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let n = (V3::new(side, 0.0, 0.0) + unit(rng) * 0.4).normalize();
        let rho = normal(rng, c.tag_rho[0], c.tag_rho[1]);
        let obj = sink.object(Material::Retro, rho, label::OTHER, tree);
        sink.prim(
            Shape::Disc {
                c: p + n * 0.02 - V3::new(0.0, 0.0, c.tag_radius_m),
                n,
                r: c.tag_radius_m,
                bend: 0.0,
            },
            obj,
        );
        placed += 1;
    }
}

/// The row's hardware: posts (one every `post_every_trees` trees between two trunks and one
/// beyond each end), the trellis wires and the drip line with its drippers along the row centre
/// line, over the row's extent (`trunks`, `half_length` the canopy's half length along the row).
pub(crate) fn hardware<R: Rng + ?Sized>(
    sink: &mut Sink,
    rng: &mut R,
    trunks: &[V3],
    half_length: f64,
) {
    let c = sink.cfg.clone();
    let (Some(first), Some(last)) = (trunks.first(), trunks.last()) else {
        return;
    };
    let y0 = first.y - half_length - 0.1;
    let y1 = last.y + half_length + 0.1;
    if c.post_every_trees > 0 {
        let mut ys = vec![y0];
        let every = c.post_every_trees as usize;
        for i in (every..trunks.len()).step_by(every) {
            ys.push(0.5 * (trunks[i - 1].y + trunks[i].y));
        }
        ys.push(y1);
        for y in ys {
            let r = uniform(rng, c.post_radius_m);
            let rho = normal(rng, c.post_rho[0], c.post_rho[1]);
            let obj = sink.object(Material::Hardware, rho, label::OTHER, u16::MAX);
            let a = V3::new(normal(rng, 0.0, 0.02), y, 0.0);
            sink.prim(
                Shape::Cylinder {
                    a,
                    u: V3::new(0.0, 0.0, 1.0),
                    h: c.post_height_m,
                    r,
                },
                obj,
            );
            sink.prim(
                Shape::Disc {
                    c: a + V3::new(0.0, 0.0, c.post_height_m),
                    n: V3::new(0.0, 0.0, 1.0),
                    r,
                    bend: 0.0,
                },
                obj,
            );
        }
    }
    for &z in &c.wire_heights_m {
        sink.rod(
            rng,
            V3::new(0.0, y0, z),
            V3::new(0.0, y1, z),
            c.wire_radius_m,
            0.5,
            c.wire_rho,
            Material::Hardware,
            label::OTHER,
        );
    }
    if c.drip_height_m > 0.0 {
        let z = c.drip_height_m;
        sink.rod(
            rng,
            V3::new(0.0, y0, z),
            V3::new(0.0, y1, z),
            c.drip_radius_m,
            0.5,
            c.drip_rho,
            Material::Hardware,
            label::OTHER,
        );
        if c.dripper_spacing_m > 0.0 && c.dripper_radius_m > 0.0 {
            let mut y = y0 + c.dripper_spacing_m * rng.random::<f64>();
            while y < y1 {
                let rho = normal(rng, c.dripper_rho[0], c.dripper_rho[1]);
                let obj = sink.object(Material::Hardware, rho, label::OTHER, u16::MAX);
                sink.prim(
                    Shape::Sphere {
                        c: V3::new(0.0, y, z - c.drip_radius_m),
                        r: c.dripper_radius_m,
                    },
                    obj,
                );
                y += c.dripper_spacing_m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::SimConfig;
    use crate::config::ClutterConfig;
    use crate::scene::{Material, Scene};

    fn small() -> SimConfig {
        let mut c = SimConfig::default();
        c.scene.trees = 2;
        c.scene.fruit.counts = vec![30];
        c.scene.canopy.leaves_per_tree = 3000;
        c
    }

    #[test]
    fn clutter_keeps_the_trees_and_adds_its_sources() {
        let clean = Scene::generate(&small());
        let mut cfg = small();
        cfg.clutter = ClutterConfig::thesis();
        let busy = Scene::generate(&cfg);
        // Same trees, fruit and leaves: the clutter has its own random streams.
        assert_eq!(clean.fruits, busy.fruits);
        assert_eq!(clean.leaf_count(), busy.leaf_count());
        assert!(clean.objects.iter().all(|o| o.lobe == 0.0));
        let count = |m: Material| busy.objects.iter().filter(|o| o.material == m).count();
        let c = &cfg.clutter;
        assert_eq!(count(Material::Retro), 2 * c.tags_per_tree as usize);
        assert!(
            count(Material::Hardware) > 20,
            "{}",
            count(Material::Hardware)
        );
        assert!(
            busy.objects
                .iter()
                .filter(|o| o.material == Material::Retro)
                .all(|o| o.rho > 100.0)
        );
        let leaves: Vec<_> = busy
            .objects
            .iter()
            .filter(|o| o.material == Material::Leaf)
            .collect();
        let glossy = leaves.iter().filter(|o| o.lobe > 0.0).count() as f64 / leaves.len() as f64;
        assert!(
            (glossy - c.glossy_spur_share).abs() < 0.03,
            "glossy leaf share {glossy}"
        );
        assert!(leaves.iter().all(|o| {
            o.lobe == 0.0
                || (c.glossy_leaf_lobe[0]..=c.glossy_leaf_lobe[1]).contains(&f64::from(o.lobe))
        }));
        // Twigs are extra wood objects.
        let wood = |s: &Scene| {
            s.objects
                .iter()
                .filter(|o| o.material == Material::Wood)
                .count()
        };
        assert_eq!(wood(&busy), wood(&clean) + 2 * c.twigs_per_tree as usize);
        // Every knob at 0 switches its source off.
        let mut cfg0 = cfg.clone();
        cfg0.clutter = ClutterConfig {
            glossy_spur_share: 0.0,
            glossy_wood_share: 0.0,
            twigs_per_tree: 0,
            post_every_trees: 0,
            wire_heights_m: vec![],
            drip_height_m: 0.0,
            tags_per_tree: 0,
            ..ClutterConfig::thesis()
        };
        let none = Scene::generate(&cfg0);
        let prims = |s: &Scene| -> Vec<_> { s.prims.iter().map(|p| (p.shape, p.object)).collect() };
        assert_eq!(prims(&none), prims(&clean));
        assert!(none.objects.iter().all(|o| o.lobe == 0.0));
    }
}
