//! A bounding-volume hierarchy over the scene primitives, built with a binned surface-area
//! heuristic and traversed front to back for the nearest hit. Purpose-built for the orchard:
//! ~10⁵ small primitives, 10⁷-10⁸ rays per pass.
//!
//! Speed (every LiDAR firing and camera pixel goes through here): nodes are 32 bytes (f32
//! bounds rounded outwards, so the f64 slab test on them never rejects a box the exact bounds
//! would keep, and the hits are those of the exact hierarchy); a ray's inverse direction and
//! near/far planes are computed once; children are visited nearest first and the far child is
//! pushed with its entry distance, so a popped node beyond the nearest hit so far is skipped
//! without a new slab test; candidates get the cheap `t`-only test ([`Shape::hit_t`]) and only
//! the winner its normal and edge distance ([`Shape::hit_at`]). Shadow rays stop at the first
//! occluder ([`Bvh::first_hit`]).

use crate::geometry::{Hit, Ray, Shape};
use crate::vec3::V3;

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

/// Per-ray constants of the slab test.
struct RayPre {
    o: [f64; 3],
    inv: [f64; 3],
    /// Index in `Node::b` of the plane entered first / left last, per axis.
    near: [usize; 3],
    far: [usize; 3],
}

impl RayPre {
    #[inline]
    fn new(ray: &Ray) -> RayPre {
        let inv = [1.0 / ray.d.x, 1.0 / ray.d.y, 1.0 / ray.d.z];
        let near = [0, 1, 2].map(|k| if inv[k] >= 0.0 { k } else { k + 3 });
        RayPre {
            o: ray.o.to_array(),
            inv,
            near,
            far: near.map(|k| (k + 3) % 6),
        }
    }

    /// The entry distance into `n` within `(t_min, t_max)`, or `None`.
    #[inline(always)]
    fn slab(&self, n: &Node, t_min: f64, t_max: f64) -> Option<f64> {
        let b = &n.b;
        let e = |k: usize, i: usize| (f64::from(b[i]) - self.o[k]) * self.inv[k];
        // f64::max / min drop a NaN (0·∞ on a face), leaving the interval unchanged.
        let t0 = t_min
            .max(e(0, self.near[0]))
            .max(e(1, self.near[1]))
            .max(e(2, self.near[2]));
        let t1 = t_max
            .min(e(0, self.far[0]))
            .min(e(1, self.far[1]))
            .min(e(2, self.far[2]));
        (t0 <= t1).then_some(t0)
    }
}

/// The hierarchy; owns its (reordered) primitives.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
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
/// Depth below which splits are median splits (≤ 32 more levels for 2³² primitives).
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
        Bvh { nodes, prims }
    }

    /// The primitives in hierarchy order.
    pub fn prims(&self) -> &[Prim] {
        &self.prims
    }

    /// Bounds of everything, or `None` when empty.
    pub fn bounds(&self) -> Option<(V3, V3)> {
        self.nodes.first().map(|n| {
            let b = n.b.map(f64::from);
            (V3::new(b[0], b[1], b[2]), V3::new(b[3], b[4], b[5]))
        })
    }

    /// The nearest hit with `t` in `(t_min, t_max)`.
    pub fn trace(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<TraceHit> {
        let pre = RayPre::new(ray);
        let mut best = None;
        let mut t_far = t_max;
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

    /// Visits the leaves the ray enters within `(t_min, t_far)`, nearest child first, calling
    /// `leaf(primitive, &mut t_far)` per primitive (it may shrink `t_far`; `true` stops).
    #[inline(always)]
    fn walk(
        &self,
        pre: &RayPre,
        t_min: f64,
        t_far: &mut f64,
        mut leaf: impl FnMut(usize, &mut f64) -> bool,
    ) {
        if self.nodes.is_empty() || pre.slab(&self.nodes[0], t_min, *t_far).is_none() {
            return;
        }
        let mut stack = [(0u32, 0f64); 64];
        let mut sp = 0usize;
        let mut node = 0u32;
        loop {
            let nd = &self.nodes[node as usize];
            if nd.count > 0 {
                let s = nd.index as usize;
                for p in s..s + nd.count as usize {
                    if leaf(p, t_far) {
                        return;
                    }
                }
            } else {
                let l = node + 1;
                let r = nd.index;
                let tl = pre.slab(&self.nodes[l as usize], t_min, *t_far);
                let tr = pre.slab(&self.nodes[r as usize], t_min, *t_far);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far, tf) = if a <= b { (l, r, b) } else { (r, l, a) };
                        stack[sp] = (far, tf);
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop, skipping nodes entered beyond the nearest hit so far.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (cand, t_in) = stack[sp];
                if t_in <= *t_far {
                    node = cand;
                    break;
                }
            }
        }
    }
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
    // Deep in the tree, median splits bound the depth (the traversal stack holds 64 nodes).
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
        }
    }
}
