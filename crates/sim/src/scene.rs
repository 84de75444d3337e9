//! The synthetic orchard row: tall-spindle trees (central leader, scaffold branches, leaves as
//! bent discs in spurs) carrying apples as spheres, in a local frame
//! **x = east (across the row), y = north (along the row), z = up**, metres, origin at the base
//! of the first trunk. UTM = `utm_origin + (x, y, z)` (zone 31N by default).
//!
//! Everything is drawn from per-tree random streams ([`crate::rng`]): tree *i* is the same
//! whatever the number of trees, and the scene does not depend on the thread count.

use crate::bvh::Prim;
use crate::config::{MaterialConfig, SimConfig};
use crate::geometry::Shape;
use crate::rng::{Stream, normal, std_normal, stream};
use crate::vec3::V3;
use pointcloud::label;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The material of an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    /// An apple.
    Apple,
    /// A leaf.
    Leaf,
    /// Trunk or branch.
    Wood,
    /// The ground.
    Ground,
    /// Orchard hardware: posts, trellis wires, drip line and drippers (`[simulate.clutter]`).
    Hardware,
    /// Retro-reflective tags and labels (`[simulate.clutter]`): bytes above 100.
    Retro,
}

/// One object (an apple, a leaf, a wood segment): the unit that shares one intrinsic ρ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Object {
    /// Material.
    pub material: Material,
    /// Intrinsic reflectance ρ [%].
    pub rho: f32,
    /// Ground-truth label ([`pointcloud::label`]: fruit id ≥ 1, `LEAF`, `WOOD`, `OTHER`).
    pub label: i32,
    /// Tree index (0-based).
    pub tree: u16,
    /// Peak of a specular lobe added at normal incidence [%] (0: none; glossy leaves and wood of
    /// `[simulate.clutter]`).
    pub lobe: f32,
}

/// One apple.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fruit {
    /// Fruit id, ≥ 1, unique in the scene (= its `label`).
    pub id: u32,
    /// Tree index (0-based).
    pub tree: u16,
    /// Centre, local frame [m].
    pub center: V3,
    /// Radius [m].
    pub radius: f64,
    /// Touching group (pair/triple) id: the id of the group's first fruit.
    pub group: u32,
}

/// One tree.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tree {
    /// Name (`Tree01`...).
    pub name: String,
    /// Trunk base, local frame [m].
    pub base: V3,
    /// Along-row extent assigned to its fruit `[y_min, y_max]` [m].
    pub zone_y: [f64; 2],
    /// Number of fruits (the field count).
    pub fruit_count: u32,
}

/// The generated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The configuration it was generated from.
    pub config: SimConfig,
    /// The trees.
    pub trees: Vec<Tree>,
    /// The apples (ids 1..=n in tree order).
    pub fruits: Vec<Fruit>,
    /// Object table; primitives refer to it by index.
    pub objects: Vec<Object>,
    /// All primitives without air displacement.
    pub prims: Vec<Prim>,
}

/// A unit vector uniformly on the sphere.
fn unit<R: Rng + ?Sized>(rng: &mut R) -> V3 {
    loop {
        let v = V3::new(std_normal(rng), std_normal(rng), std_normal(rng));
        let n = v.norm();
        if n > 1e-9 {
            return v * (1.0 / n);
        }
    }
}

/// A point uniformly in the ball of radius `r`.
fn in_ball<R: Rng + ?Sized>(rng: &mut R, r: f64) -> V3 {
    unit(rng) * (r * rng.random::<f64>().cbrt())
}

fn draw_rho<R: Rng + ?Sized>(rng: &mut R, m: &MaterialConfig) -> f32 {
    normal(rng, m.rho_mean, m.rho_sd).clamp(2.0, 98.0) as f32
}

/// A polyline along which spurs may grow, with its cumulative length.
pub(crate) struct Limb {
    pts: Vec<V3>,
    cum: Vec<f64>,
}

impl Limb {
    fn new(pts: Vec<V3>) -> Limb {
        let mut cum = vec![0.0];
        for w in pts.windows(2) {
            cum.push(cum.last().unwrap() + (w[1] - w[0]).norm());
        }
        Limb { pts, cum }
    }
    pub(crate) fn len(&self) -> f64 {
        *self.cum.last().unwrap()
    }
    pub(crate) fn at(&self, s: f64) -> V3 {
        let k = self
            .cum
            .partition_point(|&c| c < s)
            .clamp(1, self.pts.len() - 1);
        let (a, b) = (self.pts[k - 1], self.pts[k]);
        let l = self.cum[k] - self.cum[k - 1];
        let f = if l > 0.0 {
            ((s - self.cum[k - 1]) / l).clamp(0.0, 1.0)
        } else {
            0.0
        };
        a + (b - a) * f
    }
}

struct Builder<'a> {
    cfg: &'a SimConfig,
    objects: Vec<Object>,
    prims: Vec<Prim>,
    /// The tree's clutter stream (glossy spurs and wood), when `[simulate.clutter]` is on: its
    /// own stream, so the tree geometry does not depend on the clutter.
    clutter: Option<ChaCha8Rng>,
}

impl Builder<'_> {
    fn object(&mut self, material: Material, rho: f32, label: i32, tree: u16) -> u32 {
        self.objects.push(Object {
            material,
            rho,
            label,
            tree,
            lobe: 0.0,
        });
        (self.objects.len() - 1) as u32
    }

    /// A lobe peak for a new glossy object: `share` of the draws get U(lobe) [%], the rest 0
    /// (always 0 without clutter).
    fn glossy(&mut self, share: f64, lobe: [f64; 2]) -> f32 {
        let Some(rng) = self.clutter.as_mut() else {
            return 0.0;
        };
        let u: f64 = rng.random();
        let v: f64 = rng.random();
        if u < share {
            (lobe[0] + (lobe[1] - lobe[0]).max(0.0) * v) as f32
        } else {
            0.0
        }
    }

    /// Wood along a polyline, radius tapering from `r0` to `r1`, one ρ per `wood_segment_m`.
    fn wood<R: Rng + ?Sized>(&mut self, rng: &mut R, pts: &[V3], r0: f64, r1: f64, tree: u16) {
        let cfg = self.cfg;
        let total: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let seg_len = self.cfg.reflectance.wood_segment_m.max(0.01);
        let mut s = 0.0;
        let mut obj = u32::MAX;
        let mut next_rho_at = 0.0;
        for w in pts.windows(2) {
            let d = w[1] - w[0];
            let h = d.norm();
            if h < 1e-6 {
                continue;
            }
            if s >= next_rho_at {
                let rho = draw_rho(rng, &self.cfg.reflectance.wood);
                obj = self.object(Material::Wood, rho, label::WOOD, tree);
                let c = &cfg.clutter;
                let lobe = self.glossy(c.glossy_wood_share, c.glossy_wood_lobe);
                self.objects[obj as usize].lobe = lobe;
                next_rho_at += seg_len;
            }
            let f = if total > 0.0 { s / total } else { 0.0 };
            let r = r0 + (r1 - r0) * f;
            self.prims.push(Prim {
                shape: Shape::Cylinder {
                    a: w[0],
                    u: d * (1.0 / h),
                    h,
                    r,
                },
                object: obj,
            });
            s += h;
        }
    }
}

impl<'a> Builder<'a> {
    fn clutter_sink(&mut self) -> crate::clutter::Sink<'_> {
        crate::clutter::Sink {
            cfg: &self.cfg.clutter,
            objects: &mut self.objects,
            prims: &mut self.prims,
        }
    }
}

/// A polyline from `a` in direction `dir` (unit) of length `len`, drooping by `droop` metres at
/// its tip, in steps of at most `step`.
fn curve(a: V3, dir: V3, len: f64, droop: f64, step: f64) -> Vec<V3> {
    let n = ((len / step).ceil() as usize).max(1);
    (0..=n)
        .map(|i| {
            let f = i as f64 / n as f64;
            a + dir * (len * f) - V3::new(0.0, 0.0, droop * f * f)
        })
        .collect()
}

impl Scene {
    /// Generates the scene of `cfg` (deterministic in `cfg.seed`).
    pub fn generate(cfg: &SimConfig) -> Scene {
        let sc = &cfg.scene;
        let mut b = Builder {
            cfg,
            objects: Vec::new(),
            prims: Vec::new(),
            clutter: None,
        };
        // Trunk positions along the row.
        let mut srng = stream(cfg.seed, Stream::Spacing, 0, 0);
        let mut ys = vec![0.0];
        for _ in 1..sc.trees {
            let (lo, hi) = (
                sc.tree_spacing_m[0],
                sc.tree_spacing_m[1].max(sc.tree_spacing_m[0]),
            );
            let gap = if hi > lo {
                srng.random_range(lo..=hi)
            } else {
                lo
            };
            ys.push(ys.last().unwrap() + gap);
        }
        let mut trees = Vec::new();
        let mut fruits: Vec<Fruit> = Vec::new();
        let mut leaves: Vec<(V3, V3, f64, f64, u32)> = Vec::new(); // c, n, r, bend, object
        for (i, &y) in ys.iter().enumerate() {
            let mut rng = stream(cfg.seed, Stream::Tree, i as u64, 0);
            let tree = i as u16;
            let half_prev = if i > 0 { (y - ys[i - 1]) / 2.0 } else { 0.475 };
            let half_next = if i + 1 < ys.len() {
                (ys[i + 1] - y) / 2.0
            } else {
                0.475
            };
            let base = V3::new(normal(&mut rng, 0.0, 0.01), y, 0.0);
            let count = if sc.fruit.counts.is_empty() {
                0
            } else {
                sc.fruit.counts[i % sc.fruit.counts.len()]
            };
            trees.push(Tree {
                name: format!("Tree{:02}", i + 1),
                base,
                zone_y: [y - half_prev, y + half_next],
                fruit_count: count,
            });
            b.clutter =
                (!cfg.clutter.is_off()).then(|| stream(cfg.seed, Stream::Clutter, i as u64, 0));
            let limbs = Self::grow_wood(&mut b, &mut rng, base, tree);
            let first_id = fruits.len() as u32 + 1;
            Self::place_fruit(
                &mut b,
                &mut rng,
                &mut fruits,
                first_id,
                tree,
                base,
                [y - half_prev, y + half_next],
                count,
            );
            Self::grow_leaves(&mut b, &mut rng, &limbs, tree, base, &mut leaves);
            if !cfg.clutter.is_off() {
                let mut crng = stream(cfg.seed, Stream::Clutter, i as u64, 1);
                crate::clutter::twigs(&mut b.clutter_sink(), &mut crng, &limbs, tree);
                crate::clutter::tags(&mut b.clutter_sink(), &mut crng, &limbs, tree);
            }
            b.clutter = None;
        }
        // Nudge leaves off the fruit they would pierce (a leaf lies on an apple, not through it).
        push_leaves_off_fruit(&mut leaves, &fruits);
        for (c, n, r, bend, obj) in leaves {
            b.prims.push(Prim {
                shape: Shape::Disc { c, n, r, bend },
                object: obj,
            });
        }
        if !cfg.clutter.is_off() {
            let trunks: Vec<V3> = trees.iter().map(|t| t.base).collect();
            let mut crng = stream(cfg.seed, Stream::Clutter, u64::MAX, 0);
            let h = sc.canopy.half_length_m;
            crate::clutter::hardware(&mut b.clutter_sink(), &mut crng, &trunks, h);
        }
        // Ground: 0.5 m tiles with their own ρ.
        let w = sc.ground_half_width_m;
        if w > 0.0 {
            // Ground is traced analytically; one object carries its mean ρ.
            b.object(
                Material::Ground,
                cfg.reflectance.ground.rho_mean as f32,
                label::OTHER,
                u16::MAX,
            );
        }
        Scene {
            config: cfg.clone(),
            trees,
            fruits,
            objects: b.objects,
            prims: b.prims,
        }
    }

    fn grow_wood<R: Rng + ?Sized>(b: &mut Builder, rng: &mut R, base: V3, tree: u16) -> Vec<Limb> {
        let cc = &b.cfg.scene.canopy;
        let top = cc.top_height_m;
        let lean = V3::new(normal(rng, 0.0, 0.04), normal(rng, 0.0, 0.04), 0.0);
        let trunk_pts: Vec<V3> = (0..=((top - 0.1) / 0.15).ceil() as usize)
            .map(|k| {
                let z = (k as f64 * 0.15).min(top - 0.1);
                let f = z / top;
                base + V3::new(0.0, 0.0, z)
                    + lean * f
                    + V3::new(normal(rng, 0.0, 0.008), normal(rng, 0.0, 0.008), 0.0)
                        * f64::from(k > 0)
            })
            .collect();
        b.wood(
            rng,
            &trunk_pts,
            cc.trunk_radius_m,
            cc.trunk_radius_m * 0.3,
            tree,
        );
        let mut limbs = Vec::new();
        // Spurs on the leader within the canopy.
        let leader: Vec<V3> = trunk_pts
            .iter()
            .copied()
            .filter(|p| p.z >= cc.base_height_m)
            .collect();
        if leader.len() >= 2 {
            limbs.push(Limb::new(leader));
        }
        let mut z = cc.base_height_m;
        let mut az: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        while z < top - 0.25 {
            let frac = ((z - cc.base_height_m) / (top - cc.base_height_m)).clamp(0.0, 1.0);
            az += 137.5f64.to_radians() + normal(rng, 0.0, 0.35);
            let (s, c) = az.sin_cos();
            let wx = cc.half_width_m * (1.0 - 0.6 * frac);
            let wy = cc.half_length_m * (1.0 - 0.45 * frac);
            let reach = 1.0 / ((c / wx).powi(2) + (s / wy).powi(2)).sqrt();
            let len = reach * rng.random_range(0.75..1.0);
            let elev = rng.random_range(-5f64..30.0).to_radians();
            let dir = V3::new(c * elev.cos(), s * elev.cos(), elev.sin());
            let droop = len * rng.random_range(0.0..0.15);
            let at = base + lean * (z / top) + V3::new(0.0, 0.0, z);
            let pts = curve(at, dir, len, droop, 0.15);
            let r0 = (0.018 * (1.0 - 0.5 * frac)).max(0.006);
            b.wood(rng, &pts, r0, 0.005, tree);
            let limb = Limb::new(pts);
            // Short laterals carrying fruiting spurs fill the volume between scaffolds.
            let mut s_at = rng.random_range(0.04..0.12);
            while cc.lateral_spacing_m > 0.0 && s_at < limb.len() {
                let from = limb.at(s_at);
                let ldir = (unit(rng) + dir * 0.4 + V3::new(0.0, 0.0, 0.2)).normalize();
                let mut llen = cc.lateral_length_m
                    * rng.random_range(0.4..1.0)
                    * (1.0 - 0.5 * s_at / limb.len());
                // Keep the tip inside the canopy envelope.
                for _ in 0..4 {
                    let tip = from + ldir * llen - base;
                    if (tip.x / wx).powi(2) + (tip.y / wy).powi(2) <= 1.1 {
                        break;
                    }
                    llen *= 0.6;
                }
                let lpts = curve(from, ldir, llen, 0.0, 0.15);
                b.wood(rng, &lpts, 0.005, 0.003, tree);
                limbs.push(Limb::new(lpts));
                s_at += cc.lateral_spacing_m * rng.random_range(0.6..1.4);
            }
            limbs.push(limb);
            z += cc.branch_spacing_m * rng.random_range(0.6..1.4);
        }
        limbs
    }

    #[allow(clippy::too_many_arguments)]
    fn place_fruit<R: Rng + ?Sized>(
        b: &mut Builder,
        rng: &mut R,
        fruits: &mut Vec<Fruit>,
        first_id: u32,
        tree: u16,
        base: V3,
        zone: [f64; 2],
        count: u32,
    ) {
        let fc = b.cfg.scene.fruit.clone();
        let trunk_r = b.cfg.scene.canopy.trunk_radius_m;
        let start = fruits.len();
        let mut objs: Vec<u32> = Vec::new();
        let radius = |rng: &mut R| normal(rng, fc.radius_m[0], fc.radius_m[1]).clamp(0.025, 0.06);
        let ok = |fruits: &[Fruit], c: V3, r: f64| -> bool {
            if c.y - r < zone[0] || c.y + r > zone[1] {
                return false;
            }
            if c.z < fc.height_range_m[0] - 0.1 || c.z > fc.height_range_m[1] + 0.1 {
                return false;
            }
            let dx = c.x - base.x;
            if dx.abs() > fc.cross_row_half_m {
                return false;
            }
            if dx * dx + (c.y - base.y).powi(2) < (r + trunk_r + 0.01).powi(2) {
                return false;
            }
            fruits[start..]
                .iter()
                .all(|f| (f.center - c).norm() >= f.radius + r)
        };
        let mut placed = 0u32;
        while placed < count {
            let u: f64 = rng.random();
            let want = if u < fc.triple_fraction {
                3
            } else if u < fc.triple_fraction + fc.pair_fraction {
                2
            } else {
                1
            }
            .min(count - placed);
            // Seed fruit.
            let mut seed = None;
            for _ in 0..500 {
                let r = radius(rng);
                let z = loop {
                    let z = normal(rng, fc.height_m[0], fc.height_m[1]);
                    if (fc.height_range_m[0]..=fc.height_range_m[1]).contains(&z) {
                        break z;
                    }
                };
                let ax =
                    fc.cross_row_half_m * rng.random::<f64>().powf(1.0 / (1.0 + fc.shell_bias));
                let x = if rng.random::<bool>() { ax } else { -ax };
                let y = rng.random_range(zone[0] + r..(zone[1] - r).max(zone[0] + r + 1e-6));
                let c = V3::new(base.x + x, y, z);
                if ok(fruits, c, r) {
                    seed = Some((c, r));
                    break;
                }
            }
            let Some((c, r)) = seed else {
                break; // no room left (only with absurd counts)
            };
            let id = first_id + placed;
            objs.push(b.object(
                Material::Apple,
                draw_rho(rng, &b.cfg.reflectance.apple),
                id as i32,
                tree,
            ));
            fruits.push(Fruit {
                id,
                tree,
                center: c,
                radius: r,
                group: id,
            });
            placed += 1;
            // Touching neighbours hang beside or below a member of the group.
            for _ in 1..want {
                let group: Vec<Fruit> = fruits[fruits.len() - 1..]
                    .iter()
                    .copied()
                    .chain(
                        fruits
                            .iter()
                            .rev()
                            .skip(1)
                            .take_while(|f| f.group == id)
                            .copied(),
                    )
                    .collect();
                let mut done = false;
                for _ in 0..60 {
                    let m = group[rng.random_range(0..group.len())];
                    let mut d = unit(rng);
                    d.z = d.z.clamp(-0.8, 0.3);
                    let d = d.normalize();
                    let r2 = radius(rng);
                    let c2 = m.center + d * (m.radius + r2 + rng.random_range(0.0..0.002));
                    if ok(fruits, c2, r2) {
                        let id2 = first_id + placed;
                        objs.push(b.object(
                            Material::Apple,
                            draw_rho(rng, &b.cfg.reflectance.apple),
                            id2 as i32,
                            tree,
                        ));
                        fruits.push(Fruit {
                            id: id2,
                            tree,
                            center: c2,
                            radius: r2,
                            group: id,
                        });
                        placed += 1;
                        done = true;
                        break;
                    }
                }
                if !done {
                    break;
                }
            }
        }
        for (f, &obj) in fruits[start..].iter().zip(&objs) {
            b.prims.push(Prim {
                shape: Shape::Sphere {
                    c: f.center,
                    r: f.radius,
                },
                object: obj,
            });
        }
    }

    fn grow_leaves<R: Rng + ?Sized>(
        b: &mut Builder,
        rng: &mut R,
        limbs: &[Limb],
        tree: u16,
        base: V3,
        out: &mut Vec<(V3, V3, f64, f64, u32)>,
    ) {
        let cfg_all = b.cfg;
        let cc = b.cfg.scene.canopy.clone();
        let total: f64 = limbs.iter().map(Limb::len).sum();
        if total <= 0.0 || cc.leaves_per_tree == 0 {
            return;
        }
        let (lmin, lmax) = (
            cc.leaves_per_spur[0].max(1),
            cc.leaves_per_spur[1].max(cc.leaves_per_spur[0]).max(1),
        );
        let mut made = 0usize;
        let up = V3::new(0.0, 0.0, 1.0);
        while made < cc.leaves_per_tree {
            // Choose a limb by length, a position biased to its tip.
            let mut s = rng.random::<f64>() * total;
            let mut limb = &limbs[0];
            for l in limbs {
                if s <= l.len() {
                    limb = l;
                    break;
                }
                s -= l.len();
            }
            let f = rng.random::<f64>().powf(1.0 / (1.0 + cc.spur_tip_bias));
            let spur = limb.at(f * limb.len()) + in_ball(rng, cc.spur_radius_m * 0.5);
            let n_leaves = rng.random_range(lmin..=lmax) as usize;
            let cl = &cfg_all.clutter;
            let lobe = b.glossy(cl.glossy_spur_share, cl.glossy_leaf_lobe);
            for _ in 0..n_leaves.min(cc.leaves_per_tree - made) {
                let c = spur + in_ball(rng, cc.spur_radius_m);
                let out_dir = V3::new((c.x - base.x).signum(), 0.0, 0.0);
                let n =
                    (unit(rng) + up * cc.leaf_up_bias + out_dir * cc.leaf_outward_bias).normalize();
                let r = normal(rng, cc.leaf_radius_m[0], cc.leaf_radius_m[1])
                    .clamp(0.4 * cc.leaf_radius_m[0], 1.8 * cc.leaf_radius_m[0]);
                let (bl, bh) = (
                    cc.leaf_bend_per_m[0],
                    cc.leaf_bend_per_m[1].max(cc.leaf_bend_per_m[0]),
                );
                let bend = if bh > bl {
                    rng.random_range(bl..bh)
                } else {
                    bl
                };
                let obj = b.object(
                    Material::Leaf,
                    draw_rho(rng, &b.cfg.reflectance.leaf),
                    label::LEAF,
                    tree,
                );
                b.objects[obj as usize].lobe = lobe;
                out.push((c, n, r, bend, obj));
                made += 1;
            }
        }
    }

    /// The primitives of the scene as seen in a pass: leaves displaced by forced air when
    /// `air_pass` is `Some(pass index)` (a fresh displacement per pass), else the calm scene.
    pub fn prims_for(&self, air_pass: Option<u64>) -> Vec<Prim> {
        let Some(pass) = air_pass else {
            return self.prims.clone();
        };
        let air = &self.config.scene.air;
        let mut rng = stream(self.config.seed, Stream::Air, pass, 0);
        let mut leaves = Vec::new();
        let mut out = Vec::with_capacity(self.prims.len());
        for p in &self.prims {
            match p.shape {
                // Leaves only: tags and post tops (`[simulate.clutter]`) are discs too.
                Shape::Disc { c, n, r, bend }
                    if self.objects[p.object as usize].material == Material::Leaf =>
                {
                    let shift = V3::new(
                        normal(&mut rng, 0.0, air.leaf_shift_m),
                        normal(&mut rng, 0.0, air.leaf_shift_m),
                        normal(&mut rng, 0.0, air.leaf_shift_m * 0.5),
                    );
                    let tilt = normal(&mut rng, 0.0, air.leaf_tilt_deg).to_radians();
                    let axis = n.cross(unit(&mut rng)).normalize();
                    // Rodrigues rotation of n about axis (⊥ n): n cos + (axis × n) sin.
                    let n2 = (n * tilt.cos() + axis.cross(n) * tilt.sin()).normalize();
                    leaves.push((c + shift, n2, r, bend, p.object));
                }
                _ => out.push(*p),
            }
        }
        push_leaves_off_fruit(&mut leaves, &self.fruits);
        out.extend(leaves.into_iter().map(|(c, n, r, bend, object)| Prim {
            shape: Shape::Disc { c, n, r, bend },
            object,
        }));
        out
    }

    /// A local position in UTM (easting, northing, height) [m].
    pub fn to_utm(&self, p: V3) -> [f64; 3] {
        let o = self.config.scene.utm_origin;
        [o[0] + p.x, o[1] + p.y, o[2] + p.z]
    }

    /// Along-row extent of everything (trees and canopies) `[y_min, y_max]` [m].
    pub fn row_extent_y(&self) -> [f64; 2] {
        let h = self.config.scene.canopy.half_length_m + 0.1;
        let first = self.trees.first().map_or(0.0, |t| t.base.y);
        let last = self.trees.last().map_or(0.0, |t| t.base.y);
        [first - h, last + h]
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.objects
            .iter()
            .filter(|o| o.material == Material::Leaf)
            .count()
    }
}

/// Moves every leaf whose disc could touch an apple out along the centre line, just clear of it.
fn push_leaves_off_fruit(leaves: &mut [(V3, V3, f64, f64, u32)], fruits: &[Fruit]) {
    const CELL: f64 = 0.2;
    let key = |p: V3| {
        (
            (p.x / CELL).floor() as i64,
            (p.y / CELL).floor() as i64,
            (p.z / CELL).floor() as i64,
        )
    };
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = Default::default();
    for (i, f) in fruits.iter().enumerate() {
        grid.entry(key(f.center)).or_default().push(i);
    }
    for leaf in leaves.iter_mut() {
        for _ in 0..3 {
            let (kx, ky, kz) = key(leaf.0);
            let mut moved = false;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(list) = grid.get(&(kx + dx, ky + dy, kz + dz)) else {
                            continue;
                        };
                        for &i in list {
                            let f = &fruits[i];
                            let v = leaf.0 - f.center;
                            let d = v.norm();
                            let clear = f.radius + leaf.2 + 0.002;
                            if d < clear {
                                let dir = if d > 1e-9 {
                                    v * (1.0 / d)
                                } else {
                                    V3::new(0.0, 0.0, 1.0)
                                };
                                leaf.0 = f.center + dir * clear;
                                moved = true;
                            }
                        }
                    }
                }
            }
            if !moved {
                break;
            }
        }
    }
}
