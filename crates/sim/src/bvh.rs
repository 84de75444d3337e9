//! A bounding-volume hierarchy over the scene primitives, built with a binned surface-area
//! heuristic and traversed front to back for the nearest hit. Purpose-built for the orchard:
//! ~10⁵ small primitives, 10⁷-10⁸ rays per pass.
//!
//! Speed (every LiDAR firing and camera pixel goes through here): the binary SAH tree is
//! collapsed into a 4-wide one whose nodes hold their children's bounds as f32 structure of
//! arrays (128 bytes, one slab test for 4 boxes, vectorised); the bounds are rounded outwards
//! and padded by [`PAD_M`] (more than the f32 rounding of the ray), so the test never rejects a
//! box the exact one would keep and the hits are those of an exact traversal. A ray's inverse
//! direction and near/far planes are computed once; children are visited nearest first and
//! pushed with their entry distance, so a popped node beyond the nearest hit so far is skipped
//! without a new test; candidates get the cheap `t`-only test ([`Shape::hit_t`], f64) and only
//! the winner its normal and edge distance ([`Shape::hit_at`]). Shadow rays stop at the first
//! occluder ([`Bvh::first_hit`]).

use crate::geometry::{Hit, Ray, Shape};
use crate::vec3::V3;
use std::mem::MaybeUninit;

/// One primitive with the index of the scene object it belongs to.
#[derive(Debug, Clone, Copy)]
pub struct Prim {
    /// The geometry.
    pub shape: Shape,
    /// Index of the owning object in the scene's object table.
    pub object: u32,
}

/// A node: f32 bounds `[lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]` rounded outwards.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Node {
    b: [f32; 6],
    /// Leaf: first primitive; interior: index of the right child (the left one follows).
    index: u32,
    /// Leaf: number of primitives (> 0); interior: 0.
    count: u32,
}

/// The largest f32 ≤ `v`.
fn f32_down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v { f.next_down() } else { f }
}

/// The smallest f32 ≥ `v`.
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v { f.next_up() } else { f }
}

const LANES: usize = 4;
/// Child slot of a wide node: a leaf (first primitive in the low bits).
const LEAF_BIT: u32 = 1 << 31;
/// Child slot of a wide node: empty.
const EMPTY: u32 = u32::MAX;
/// Padding of the wide nodes' f32 bounds [m]: far above the f32 rounding of ray origins and
/// slab distances in a scene of a few hundred metres (~3·10⁻⁵ m).
pub const PAD_M: f64 = 2e-4;

/// A 4-wide node: the bounds of up to 4 children, per axis and lane (empty lanes: lo = +∞,
/// hi = −∞, never entered).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    lo: [[f32; LANES]; 3],
    hi: [[f32; LANES]; 3],
    /// Interior child: wide node index; leaf: `LEAF_BIT | first primitive`; `EMPTY`.
    child: [u32; LANES],
    /// Leaf: primitive count.
    count: [u32; LANES],
}

/// Per-ray constants of the wide slab test (f32).
struct RayPre {
    o: [f32; 3],
    inv: [f32; 3],
    /// Per axis: true when the ray runs towards −axis (enters through `hi`).
    neg: [bool; 3],
}

impl RayPre {
    #[inline]
    fn new(ray: &Ray) -> RayPre {
        // A zero component would give 0·∞ on a face; a tiny one keeps every product finite.
        let d = ray.d.to_array().map(|v| {
            if v.abs() < 1e-20 {
                1e-20f64.copysign(v)
            } else {
                v
            }
        });
        RayPre {
            o: ray.o.to_array().map(|v| v as f32),
            inv: d.map(|v| (1.0 / v) as f32),
            neg: d.map(|v| v < 0.0),
        }
    }

    /// Entry distances of the 4 children and whether each is entered within `(t_min, t_max)`.
    #[inline(always)]
    fn slab4(&self, n: &Node4, t_min: f32, t_max: f32) -> ([f32; LANES], [bool; LANES]) {
        let mut t0 = [t_min; LANES];
        let mut t1 = [t_max; LANES];
        for k in 0..3 {
            let (near, far) = if self.neg[k] {
                (&n.hi[k], &n.lo[k])
            } else {
                (&n.lo[k], &n.hi[k])
            };
            let (o, inv) = (self.o[k], self.inv[k]);
            for l in 0..LANES {
                let a = (near[l] - o) * inv;
                let b = (far[l] - o) * inv;
                t0[l] = if a > t0[l] { a } else { t0[l] };
                t1[l] = if b < t1[l] { b } else { t1[l] };
            }
        }
        let mut hit = [false; LANES];
        for l in 0..LANES {
            hit[l] = t0[l] <= t1[l];
        }
        (t0, hit)
    }
}

/// The hierarchy; owns its (reordered) primitives.
#[derive(Debug, Clone)]
pub struct Bvh {
    wide: Vec<Node4>,
    bounds: Option<(V3, V3)>,
    prims: Vec<Prim>,
}

/// The nearest hit of a ray: the intersection and the primitive hit.
#[derive(Debug, Clone, Copy)]
pub struct TraceHit {
    /// The intersection.
    pub hit: Hit,
    /// Index of the primitive in [`Bvh::prims`].
    pub prim: u32,
}

const LEAF_MAX: usize = 4;
const BINS: usize = 16;
/// Depth below which splits are median splits (≤ 32 more levels for 2³² primitives), which
/// bounds the traversal stack.
const MAX_SAH_DEPTH: usize = 30;

fn area(lo: V3, hi: V3) -> f64 {
    let e = hi - lo;
    if e.x < 0.0 {
        return 0.0;
    }
    e.x * e.y + e.y * e.z + e.z * e.x
}

impl Bvh {
    /// Builds the hierarchy (deterministic: depends only on the primitive order).
    pub fn build(prims: Vec<Prim>) -> Bvh {
        let n = prims.len();
        let bounds: Vec<(V3, V3)> = prims.iter().map(|p| p.shape.bounds()).collect();
        let cents: Vec<V3> = bounds.iter().map(|(l, h)| (*l + *h) * 0.5).collect();
        let mut idx: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF_MAX + 1);
        if n > 0 {
            build_rec(&mut nodes, &mut idx, 0, n, &bounds, &cents, 0);
        }
        let prims = idx.iter().map(|&i| prims[i as usize]).collect();
        let bounds = nodes.first().map(|n| {
            let b = n.b.map(f64::from);
            (V3::new(b[0], b[1], b[2]), V3::new(b[3], b[4], b[5]))
        });
        let mut wide = Vec::with_capacity(nodes.len() / 2 + 1);
        if !nodes.is_empty() {
            let pad = PAD_M
                + 1e-6
                    * bounds.map_or(0.0, |(l, h)| {
                        [l.x, l.y, l.z, h.x, h.y, h.z]
                            .iter()
                            .fold(0.0f64, |m, v| m.max(v.abs()))
                    });
            collapse(&nodes, 0, pad, &mut wide);
        }
        Bvh {
            wide,
            bounds,
            prims,
        }
    }

    /// The primitives in hierarchy order.
    pub fn prims(&self) -> &[Prim] {
        &self.prims
    }

    /// Bounds of everything, or `None` when empty.
    pub fn bounds(&self) -> Option<(V3, V3)> {
        self.bounds
    }

    /// The nearest hit with `t` in `(t_min, t_max)`.
    pub fn trace(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<TraceHit> {
        self.trace_hint(ray, t_min, t_max, None)
    }

    /// [`Bvh::trace`], testing primitive `hint` first (the previous pixel's hit: neighbouring
    /// rays mostly hit the same primitive, and a near first bound prunes the traversal). The
    /// result is the same nearest hit (up to exact ties in `t`).
    pub fn trace_hint(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        hint: Option<u32>,
    ) -> Option<TraceHit> {
        let pre = RayPre::new(ray);
        let mut best = None;
        let mut t_far = t_max;
        if let Some(h) = hint
            && let Some(p) = self.prims.get(h as usize)
            && let Some(t) = p.shape.hit_t(ray, t_min, t_far)
        {
            t_far = t;
            best = Some(h);
        }
        self.walk(&pre, t_min, &mut t_far, |p, t_far| {
            if let Some(t) = self.prims[p].shape.hit_t(ray, t_min, *t_far) {
                *t_far = t;
                best = Some(p as u32);
            }
            false
        });
        best.map(|p| TraceHit {
            hit: self.prims[p as usize].shape.hit_at(ray, t_far),
            prim: p,
        })
    }

    /// True when anything lies on the ray with `t` in `(t_min, t_max)` (any hit, for shadow
    /// rays): stops at the first intersection found.
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        self.first_hit(ray, t_min, t_max, |_| true).is_some()
    }

    /// The index of some primitive hit by the ray with `t` in `(t_min, t_max)` for which
    /// `accept` holds (not necessarily the nearest: the first found, children nearest first).
    pub fn first_hit(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        accept: impl Fn(&Prim) -> bool,
    ) -> Option<u32> {
        self.first_hit_hint(ray, t_min, t_max, None, accept)
    }

    /// [`Bvh::first_hit`], trying primitive `hint` first (the previous pixel's occluder).
    pub fn first_hit_hint(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        hint: Option<u32>,
        accept: impl Fn(&Prim) -> bool,
    ) -> Option<u32> {
        if let Some(h) = hint
            && let Some(p) = self.prims.get(h as usize)
            && p.shape.hit_t(ray, t_min, t_max).is_some()
            && accept(p)
        {
            return Some(h);
        }
        let pre = RayPre::new(ray);
        let mut found = None;
        let mut t_far = t_max;
        self.walk(&pre, t_min, &mut t_far, |p, t_far| {
            let prim = &self.prims[p];
            if prim.shape.hit_t(ray, t_min, *t_far).is_some() && accept(prim) {
                found = Some(p as u32);
                return true;
            }
            false
        });
        found
    }

    /// Visits the leaves the ray enters within `(t_min, t_far)`, nearest first, calling
    /// `leaf(primitive, &mut t_far)` per primitive (it may shrink `t_far`; `true` stops).
    #[inline(always)]
    fn walk(
        &self,
        pre: &RayPre,
        t_min: f64,
        t_far: &mut f64,
        mut leaf: impl FnMut(usize, &mut f64) -> bool,
    ) {
        if self.wide.is_empty() {
            return;
        }
        let t_lo = f32_down(t_min);
        let mut t_hi = f32_up(*t_far);
        // (slot, count, entry distance); a node pushes at most 4 per level. Left
        // uninitialised: zeroing 3 kB per ray was a tenth of the render time.
        let mut stack = [const { MaybeUninit::<(u32, u32, f32)>::uninit() }; 256];
        stack[0].write((0, 0, t_lo));
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below `sp` were all written (pushes write before `sp` grows).
            let (slot, count, t_in) = unsafe { stack[sp].assume_init() };
            if t_in > t_hi {
                continue;
            }
            if slot & LEAF_BIT != 0 {
                let s = (slot & !LEAF_BIT) as usize;
                for p in s..s + count as usize {
                    if leaf(p, t_far) {
                        return;
                    }
                }
                t_hi = f32_up(*t_far);
                continue;
            }
            let nd = &self.wide[slot as usize];
            let (t0, hit) = pre.slab4(nd, t_lo, t_hi);
            // Entered children, pushed farthest first so the nearest pops next (equal distances:
            // the higher lane first).
            let mut kids = [(0f32, 0usize); LANES];
            let mut m = 0;
            for l in 0..LANES {
                if hit[l] && nd.child[l] != EMPTY {
                    let mut j = m;
                    while j > 0 && kids[j - 1].0 < t0[l] {
                        kids[j] = kids[j - 1];
                        j -= 1;
                    }
                    kids[j] = (t0[l], l);
                    m += 1;
                }
            }
            for &(t, l) in &kids[..m] {
                stack[sp].write((nd.child[l], nd.count[l], t));
                sp += 1;
            }
        }
    }
}

/// Collapses the binary subtree at `at` (an interior node, or the root leaf) into wide nodes;
/// returns the index of the wide node made.
fn collapse(bin: &[Node], at: usize, pad: f64, out: &mut Vec<Node4>) -> u32 {
    let me = out.len();
    out.push(Node4 {
        lo: [[f32::INFINITY; LANES]; 3],
        hi: [[f32::NEG_INFINITY; LANES]; 3],
        child: [EMPTY; LANES],
        count: [0; LANES],
    });
    let mut kids: Vec<usize> = if bin[at].count > 0 {
        vec![at]
    } else {
        vec![at + 1, bin[at].index as usize]
    };
    // Open the largest interior child until 4 (ties: the first).
    while kids.len() < LANES {
        let mut best: Option<(usize, f64)> = None;
        for (i, &k) in kids.iter().enumerate() {
            if bin[k].count == 0 {
                let b = bin[k].b.map(f64::from);
                let a = area(V3::new(b[0], b[1], b[2]), V3::new(b[3], b[4], b[5]));
                if best.is_none_or(|(_, ba)| a > ba) {
                    best = Some((i, a));
                }
            }
        }
        let Some((i, _)) = best else {
            break;
        };
        let k = kids[i];
        kids.splice(i..=i, [k + 1, bin[k].index as usize]);
    }
    for (l, &k) in kids.iter().enumerate() {
        let b = bin[k].b;
        for ax in 0..3 {
            out[me].lo[ax][l] = f32_down(f64::from(b[ax]) - pad);
            out[me].hi[ax][l] = f32_up(f64::from(b[ax + 3]) + pad);
        }
        if bin[k].count > 0 {
            out[me].child[l] = LEAF_BIT | bin[k].index;
            out[me].count[l] = bin[k].count;
        } else {
            let c = collapse(bin, k, pad, out);
            out[me].child[l] = c;
        }
    }
    me as u32
}

fn build_rec(
    nodes: &mut Vec<Node>,
    idx: &mut [u32],
    start: usize,
    end: usize,
    bounds: &[(V3, V3)],
    cents: &[V3],
    depth: usize,
) -> u32 {
    let me = nodes.len() as u32;
    let mut lo = V3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    let mut clo = lo;
    let mut chi = hi;
    for &i in &idx[start..end] {
        let (l, h) = bounds[i as usize];
        lo = lo.min(l);
        hi = hi.max(h);
        clo = clo.min(cents[i as usize]);
        chi = chi.max(cents[i as usize]);
    }
    nodes.push(Node {
        b: [
            f32_down(lo.x),
            f32_down(lo.y),
            f32_down(lo.z),
            f32_up(hi.x),
            f32_up(hi.y),
            f32_up(hi.z),
        ],
        index: start as u32,
        count: (end - start) as u32,
    });
    let n = end - start;
    if n <= LEAF_MAX {
        return me;
    }
    // Binned SAH over the widest centroid axis.
    let ext = chi - clo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let (c0, c1) = (clo.get(axis), chi.get(axis));
    // Deep in the tree, median splits bound the depth (the traversal stack holds 256 entries).
    let sah = if depth < MAX_SAH_DEPTH {
        sah_split(idx, start, end, axis, c0, c1, bounds, cents)
    } else {
        None
    };
    let mid = match sah {
        Some(m) => m,
        None => {
            idx[start..end].sort_by(|&a, &b| {
                cents[a as usize]
                    .get(axis)
                    .total_cmp(&cents[b as usize].get(axis))
                    .then(a.cmp(&b))
            });
            start + n / 2
        }
    };
    build_rec(nodes, idx, start, mid, bounds, cents, depth + 1);
    let right = build_rec(nodes, idx, mid, end, bounds, cents, depth + 1);
    let node = &mut nodes[me as usize];
    node.index = right;
    node.count = 0;
    me
}

/// Partitions `idx[start..end]` at the cheapest of the binned SAH splits along `axis`; returns the
/// split position, or `None` when no split separates the primitives.
#[allow(clippy::too_many_arguments)]
fn sah_split(
    idx: &mut [u32],
    start: usize,
    end: usize,
    axis: usize,
    c0: f64,
    c1: f64,
    bounds: &[(V3, V3)],
    cents: &[V3],
) -> Option<usize> {
    if c1 - c0 < 1e-12 {
        return None;
    }
    let scale = BINS as f64 / (c1 - c0);
    let bin_of = |i: u32| (((cents[i as usize].get(axis) - c0) * scale) as usize).min(BINS - 1);
    let empty = (
        V3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
        V3::new(-f64::INFINITY, -f64::INFINITY, -f64::INFINITY),
    );
    let mut bins = [(empty, 0usize); BINS];
    for &i in &idx[start..end] {
        let b = bin_of(i);
        let (l, h) = bounds[i as usize];
        bins[b].0 = (bins[b].0.0.min(l), bins[b].0.1.max(h));
        bins[b].1 += 1;
    }
    let mut best = (f64::INFINITY, 0usize);
    for split in 1..BINS {
        let (mut la, mut lc, mut ra, mut rc) = (empty, 0, empty, 0);
        for b in &bins[..split] {
            la = (la.0.min(b.0.0), la.1.max(b.0.1));
            lc += b.1;
        }
        for b in &bins[split..] {
            ra = (ra.0.min(b.0.0), ra.1.max(b.0.1));
            rc += b.1;
        }
        if lc == 0 || rc == 0 {
            continue;
        }
        let cost = area(la.0, la.1) * lc as f64 + area(ra.0, ra.1) * rc as f64;
        if cost < best.0 {
            best = (cost, split);
        }
    }
    if !best.0.is_finite() {
        return None;
    }
    // A stable partition keeps the build deterministic.
    let (mut left, mut right): (Vec<u32>, Vec<u32>) =
        idx[start..end].iter().partition(|&&i| bin_of(i) < best.1);
    let mid = start + left.len();
    left.append(&mut right);
    idx[start..end].copy_from_slice(&left);
    Some(mid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut prims = Vec::new();
        for k in 0..3000u32 {
            let c = V3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..3.0),
            );
            let shape = match k % 3 {
                0 => Shape::Sphere { c, r: 0.04 },
                1 => Shape::Disc {
                    c,
                    n: V3::new(rng.random(), rng.random(), 1.0).normalize(),
                    r: 0.03,
                    bend: 5.0,
                },
                _ => Shape::Cylinder {
                    a: c,
                    u: V3::new(rng.random(), 0.3, 1.0).normalize(),
                    h: 0.15,
                    r: 0.01,
                },
            };
            prims.push(Prim { shape, object: k });
        }
        let bvh = Bvh::build(prims.clone());
        for _ in 0..2000 {
            let o = V3::new(3.0, rng.random_range(-1.0..1.0), rng.random_range(0.0..3.0));
            let target = V3::new(0.0, rng.random_range(-1.0..1.0), rng.random_range(0.0..3.0));
            let ray = Ray {
                o,
                d: (target - o).normalize(),
            };
            let brute = prims
                .iter()
                .filter_map(|p| p.shape.intersect(&ray, 0.0, 100.0).map(|h| (h.t, p.object)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = bvh
                .trace(&ray, 0.0, 100.0)
                .map(|h| (h.hit.t, bvh.prims()[h.prim as usize].object));
            assert_eq!(brute, got);
            assert_eq!(bvh.occluded(&ray, 0.0, 100.0), brute.is_some());
            // A hint (right or wrong) changes nothing but the speed.
            let hint = Some(rng.random_range(0..prims.len() as u32));
            let hinted = bvh
                .trace_hint(&ray, 0.0, 100.0, hint)
                .map(|h| (h.hit.t, bvh.prims()[h.prim as usize].object));
            assert_eq!(brute, hinted);
            let any = bvh.first_hit_hint(&ray, 0.0, 100.0, hint, |_| true);
            assert_eq!(any.is_some(), brute.is_some());
        }
        // Axis-aligned rays (zero direction components) and rays starting inside boxes.
        for k in 0..600 {
            let o = V3::new(
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-0.5..3.5),
            );
            let d = [
                V3::new(1.0, 0.0, 0.0),
                V3::new(0.0, -1.0, 0.0),
                V3::new(0.0, 0.0, 1.0),
                V3::new(-0.6, 0.0, 0.8),
            ][k % 4];
            let ray = Ray { o, d };
            let brute = prims
                .iter()
                .filter_map(|p| p.shape.intersect(&ray, 1e-6, 50.0).map(|h| (h.t, p.object)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = bvh
                .trace(&ray, 1e-6, 50.0)
                .map(|h| (h.hit.t, bvh.prims()[h.prim as usize].object));
            assert_eq!(brute, got);
            assert_eq!(bvh.occluded(&ray, 1e-6, 50.0), brute.is_some());
        }
    }
}
