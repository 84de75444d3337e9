//! A uniform cell grid with the points **sorted by cell** (shared by DBSCAN and the outlier
//! filter).
//!
//! A finite point `p` falls in the integer cell `c_a = ⌊(p_a − lo_a)/s⌋ + reach` on each axis `a`
//! (s the cell side, `lo` the lower corner of the finite points' box, `reach` a margin of empty
//! cells so that every cell within `reach` cells of an occupied one has non-negative coordinates
//! inside `dims`). Cells are keyed `key = (c_x·N_y + c_y)·N_z + c_z`, so the cells of one
//! (x, y) column are consecutive in key order: the neighbours of a cell within `r ≤ reach` cells
//! are `(2r + 1)²` key intervals `[key + Δ − r, key + Δ + r]`, `Δ = d_x·N_y·N_z + d_y·N_z`, i.e.
//! `(2r + 1)²` contiguous runs of sorted points, found without hashing by pointers that only move
//! forward while the cells are visited in key order ([`Walker`]).
//!
//! The sort is a stable LSD radix sort of `key << b | index` packed in one `u64` (`b` bits for the
//! index; the index bits are never sorted since the input is already in index order), so points
//! of one cell stay in input order. Keys that do not fit fall back to a comparison sort of
//! `(key, index)` pairs; the result is the same. Coordinates are kept as three f32 columns (SoA)
//! for vectorised distance loops.
//!
//! Memory: 8 B/point for the packed keys plus 8 B/point radix buffer while sorting; afterwards
//! 16 B/point (x, y, z, index) plus 20 B per occupied cell.

use rayon::prelude::*;

/// Points sorted by cell; see the module docs.
pub(crate) struct SortedGrid {
    /// Cell side [m].
    pub cell: f64,
    /// Lower corner of the finite points' box [m].
    pub lo: [f64; 3],
    /// Margin of cells kept free on each side.
    pub reach: i64,
    /// Cells per axis (margins included).
    pub dims: [u64; 3],
    /// Sorted position → input index.
    pub order: Vec<u32>,
    /// x of the sorted points.
    pub x: Vec<f32>,
    /// y of the sorted points.
    pub y: Vec<f32>,
    /// z of the sorted points.
    pub z: Vec<f32>,
    /// Cell `c` holds sorted positions `starts[c]..starts[c + 1]`.
    pub starts: Vec<u32>,
    /// Key of each occupied cell, increasing.
    pub keys: Vec<u128>,
}

fn finite(p: &[f32; 3]) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[2].is_finite()
}

/// Lower and upper corner of the finite points (infinite when there are none).
pub(crate) fn bounds(points: &[[f32; 3]]) -> ([f64; 3], [f64; 3]) {
    points
        .par_chunks(1 << 15)
        .map(|ch| {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in ch.iter().filter(|p| finite(p)) {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            (lo.map(f64::from), hi.map(f64::from))
        })
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |a, b| {
                (
                    [a.0[0].min(b.0[0]), a.0[1].min(b.0[1]), a.0[2].min(b.0[2])],
                    [a.1[0].max(b.1[0]), a.1[1].max(b.1[1]), a.1[2].max(b.1[2])],
                )
            },
        )
}

/// Stable LSD radix sort of `v` on bits `shift .. shift + bits`.
fn radix_sort(v: &mut Vec<u64>, shift: u32, bits: u32) {
    if bits == 0 || v.len() < 2 {
        return;
    }
    let passes = bits.div_ceil(12);
    let width = bits.div_ceil(passes);
    let mut buf = vec![0u64; v.len()];
    let mut lo_bit = shift;
    let end = shift + bits;
    while lo_bit < end {
        let w = width.min(end - lo_bit);
        let mask = (1u64 << w) - 1;
        let mut count = vec![0usize; (1usize << w) + 1];
        for &x in v.iter() {
            count[((x >> lo_bit) & mask) as usize + 1] += 1;
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        for &x in v.iter() {
            let d = ((x >> lo_bit) & mask) as usize;
            buf[count[d]] = x;
            count[d] += 1;
        }
        std::mem::swap(v, &mut buf);
        lo_bit += w;
    }
}

impl SortedGrid {
    /// Sorts the finite points of `points` into cells of side `cell`, with `reach` free cells
    /// on each side.
    pub fn build(points: &[[f32; 3]], cell: f64, reach: i64) -> SortedGrid {
        let (lo, hi) = bounds(points);
        let mut dims = [1u64; 3];
        if lo[0].is_finite() {
            for k in 0..3 {
                let span = ((hi[k] - lo[k]) / cell).floor().max(0.0) as u64;
                dims[k] = span.saturating_add(1 + 2 * reach as u64);
            }
        }
        let total = u128::from(dims[0]) * u128::from(dims[1]) * u128::from(dims[2]);
        let key_bits = 128 - total.leading_zeros();
        // p ≥ lo on every axis, so truncation is the floor (and needs no libm call).
        let coord = move |p: &[f32; 3], k: usize| -> u64 {
            let c = ((f64::from(p[k]) - lo[k]) / cell) as u64 + reach as u64;
            c.min(dims[k] - 1)
        };
        let key64 =
            move |p: &[f32; 3]| (coord(p, 0) * dims[1] + coord(p, 1)) * dims[2] + coord(p, 2);
        let (ny, nz) = (u128::from(dims[1]), u128::from(dims[2]));
        let key_of = move |p: &[f32; 3]| {
            (u128::from(coord(p, 0)) * ny + u128::from(coord(p, 1))) * nz + u128::from(coord(p, 2))
        };
        let n = points.len();
        let idx_bits = 64 - (n.max(1) as u64).leading_zeros();
        let (order, cells): (Vec<u32>, Vec<(u128, u32)>) = if key_bits + idx_bits <= 64 {
            let mut packed: Vec<u64> = points
                .par_iter()
                .enumerate()
                .filter(|(_, p)| finite(p))
                .map(|(i, p)| (key64(p) << idx_bits) | i as u64)
                .collect();
            radix_sort(&mut packed, idx_bits, key_bits);
            let mask = (1u64 << idx_bits) - 1;
            let order = packed.par_iter().map(|&v| (v & mask) as u32).collect();
            let keys = Self::cell_keys(&packed, |v| u128::from(v >> idx_bits));
            (order, keys)
        } else {
            let mut pairs: Vec<(u128, u32)> = points
                .par_iter()
                .enumerate()
                .filter(|(_, p)| finite(p))
                .map(|(i, p)| (key_of(p), i as u32))
                .collect();
            pairs.par_sort_unstable();
            let order = pairs.par_iter().map(|p| p.1).collect();
            let keys = Self::cell_keys(&pairs, |v| v.0);
            (order, keys)
        };
        let (starts, keys) = Self::split_cells(cells);
        let x = order.par_iter().map(|&i| points[i as usize][0]).collect();
        let y = order.par_iter().map(|&i| points[i as usize][1]).collect();
        let z = order.par_iter().map(|&i| points[i as usize][2]).collect();
        SortedGrid {
            cell,
            lo,
            reach,
            dims,
            order,
            x,
            y,
            z,
            starts,
            keys,
        }
    }

    /// Run-length encoding of the sorted keys: (key, first sorted position) of each cell.
    fn cell_keys<T: Sync>(sorted: &[T], key: impl Fn(&T) -> u128 + Sync) -> Vec<(u128, u32)> {
        let chunk = 1 << 16;
        sorted
            .par_chunks(chunk)
            .enumerate()
            .flat_map_iter(|(b, ch)| {
                let base = b * chunk;
                let mut last = (base > 0).then(|| key(&sorted[base - 1]));
                let mut out = Vec::new();
                for (j, v) in ch.iter().enumerate() {
                    let k = key(v);
                    if last != Some(k) {
                        out.push((k, (base + j) as u32));
                        last = Some(k);
                    }
                }
                out.into_iter()
            })
            .collect()
    }

    fn split_cells(cells: Vec<(u128, u32)>) -> (Vec<u32>, Vec<u128>) {
        let mut starts = Vec::with_capacity(cells.len() + 1);
        let mut keys = Vec::with_capacity(cells.len());
        for (k, s) in cells {
            keys.push(k);
            starts.push(s);
        }
        (starts, keys)
    }

    /// Appends the end sentinel (called once the number of points is known).
    fn finish(mut self) -> Self {
        self.starts.push(self.order.len() as u32);
        self
    }

    /// Number of occupied cells.
    #[inline]
    pub fn n_cells(&self) -> usize {
        self.keys.len()
    }

    /// Sorted positions of cell `c`.
    #[inline]
    pub fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.starts[c] as usize..self.starts[c + 1] as usize
    }

    /// Integer coordinates of cell `c`.
    #[inline]
    pub fn coords(&self, c: usize) -> [i64; 3] {
        let k = self.keys[c];
        let (ny, nz) = (u128::from(self.dims[1]), u128::from(self.dims[2]));
        [
            (k / (ny * nz)) as i64,
            ((k / nz) % ny) as i64,
            (k % nz) as i64,
        ]
    }

    /// Key offsets of the `(2r + 1)²` columns within `r` cells in x and y, nearest first.
    pub fn column_offsets(&self, r: i64) -> Vec<i128> {
        let (ny, nz) = (i128::from(self.dims[1]), i128::from(self.dims[2]));
        let mut d: Vec<(i64, i64, i64)> = (-r..=r)
            .flat_map(|dx| (-r..=r).map(move |dy| (dx * dx + dy * dy, dx, dy)))
            .collect();
        d.sort_unstable();
        d.iter()
            .map(|&(_, dx, dy)| i128::from(dx) * ny * nz + i128::from(dy) * nz)
            .collect()
    }

    /// First cell with key ≥ `k`.
    #[inline]
    pub fn lower_bound(&self, k: i128) -> usize {
        if k <= 0 {
            return 0;
        }
        self.keys.partition_point(|&v| (v as i128) < k)
    }
}

/// Builds a grid (with the end sentinel in `starts`).
pub(crate) fn build(points: &[[f32; 3]], cell: f64, reach: i64) -> SortedGrid {
    SortedGrid::build(points, cell, reach).finish()
}

/// Cells within `r` cells of the visited cell, as `(2r + 1)²` runs of consecutive cells; valid
/// for cells visited in increasing order (pointers only move forward).
pub(crate) struct Walker<'a> {
    keys: &'a [u128],
    offs: Vec<i128>,
    r: i128,
    /// Per column: first cell of the run.
    pub lo: Vec<usize>,
    /// Per column: one past the last cell of the run.
    pub hi: Vec<usize>,
}

impl<'a> Walker<'a> {
    /// A walker over columns within `r ≤ reach` cells, positioned for cell `c0`.
    pub fn new(g: &'a SortedGrid, r: i64, c0: usize) -> Walker<'a> {
        debug_assert!(r <= g.reach);
        let offs = g.column_offsets(r);
        let k = g.keys[c0] as i128;
        let r = i128::from(r);
        let lo = offs.iter().map(|&o| g.lower_bound(k + o - r)).collect();
        let hi = offs.iter().map(|&o| g.lower_bound(k + o + r + 1)).collect();
        Walker {
            keys: &g.keys,
            offs,
            r,
            lo,
            hi,
        }
    }

    /// Moves the runs to cell `c` (≥ every cell visited before).
    #[inline]
    pub fn seek(&mut self, c: usize) {
        let k = self.keys[c] as i128;
        let n = self.keys.len();
        for j in 0..self.offs.len() {
            let tlo = k + self.offs[j] - self.r;
            let thi = k + self.offs[j] + self.r;
            let mut a = self.lo[j];
            while a < n && (self.keys[a] as i128) < tlo {
                a += 1;
            }
            let mut b = self.hi[j].max(a);
            while b < n && (self.keys[b] as i128) <= thi {
                b += 1;
            }
            self.lo[j] = a;
            self.hi[j] = b;
        }
    }

    /// Key offset of column `j`.
    #[inline]
    pub fn offset(&self, j: usize) -> i128 {
        self.offs[j]
    }

    /// Number of columns.
    #[inline]
    pub fn columns(&self) -> usize {
        self.offs.len()
    }
}

/// Splits `0..ncells` into blocks of about `points_per_block` points (at least one cell each),
/// returned as cell boundaries `b[0] = 0 < b[1] < … = ncells`.
pub(crate) fn blocks(g: &SortedGrid, points_per_block: usize) -> Vec<usize> {
    let mut b = vec![0usize];
    let mut next = points_per_block;
    for c in 0..g.n_cells() {
        if g.starts[c + 1] as usize >= next {
            b.push(c + 1);
            next = g.starts[c + 1] as usize + points_per_block;
        }
    }
    if *b.last().expect("non-empty") != g.n_cells() {
        b.push(g.n_cells());
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorted_cells_and_walker_runs() {
        let mut s = 11u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        };
        let mut pts: Vec<[f32; 3]> = (0..5000).map(|_| [r(), r() * 0.5, r() * 0.3]).collect();
        pts.push([f32::NAN, 0.0, 0.0]);
        let g = build(&pts, 0.05, 2);
        assert_eq!(g.order.len(), 5000);
        // Cells are in key order, points of a cell in input order, every point in its cell.
        for c in 0..g.n_cells() {
            if c > 0 {
                assert!(g.keys[c - 1] < g.keys[c]);
            }
            let rg = g.range(c);
            assert!(!rg.is_empty());
            for i in rg.clone().skip(1) {
                assert!(g.order[i - 1] < g.order[i]);
            }
            let cc = g.coords(c);
            for i in rg {
                let p = pts[g.order[i] as usize];
                for a in 0..3 {
                    let e = ((f64::from(p[a]) - g.lo[a]) / g.cell).floor() as i64 + 2;
                    assert_eq!(e, cc[a]);
                }
            }
        }
        // The walker's runs are exactly the cells within 2 cells (Chebyshev).
        let mut w = Walker::new(&g, 2, 0);
        for c in 0..g.n_cells() {
            w.seek(c);
            let mut got: Vec<usize> = (0..w.columns()).flat_map(|j| w.lo[j]..w.hi[j]).collect();
            got.sort_unstable();
            let cc = g.coords(c);
            let want: Vec<usize> = (0..g.n_cells())
                .filter(|&d| {
                    let dc = g.coords(d);
                    (0..3).all(|a| (dc[a] - cc[a]).abs() <= 2)
                })
                .collect();
            assert_eq!(got, want, "cell {c}");
        }
    }
}
