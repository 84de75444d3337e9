//! Deterministic random streams. Every consumer gets its own ChaCha8 stream keyed by
//! `(master seed, purpose, index)`, so a result never depends on the order in which parallel
//! workers run, and adding trees or passes leaves the existing ones unchanged.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Purposes of random streams (distinct keys).
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Stream {
    /// Tree geometry and fruit placement, per tree.
    Tree = 1,
    /// Tree spacing.
    Spacing = 2,
    /// Leaf displacement by forced air, per pass.
    Air = 3,
    /// Measurement noise of one data packet, per (pass, packet).
    Packet = 4,
    /// GNSS noise, per pass.
    Gnss = 5,
    /// Cameras and photo renders, per (photo, row).
    Camera = 6,
    /// Segmenter errors, per photo.
    Segmenter = 7,
    /// Noise of the SfM-like cloud.
    Sfm = 8,
    /// RGB-D captures, per (capture, row).
    Rgbd = 9,
    /// Object colours.
    Colour = 10,
    /// False-positive sources of `[simulate.clutter]`, per (tree, purpose).
    Clutter = 11,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream `(seed, purpose, a, b)`.
pub fn stream(seed: u64, purpose: Stream, a: u64, b: u64) -> ChaCha8Rng {
    let k = splitmix(splitmix(splitmix(seed) ^ purpose as u64) ^ a.wrapping_mul(0x1000_0001)) ^ b;
    ChaCha8Rng::seed_from_u64(splitmix(k))
}

/// A normal draw `N(mean, sd)` (sd ≤ 0 gives `mean`).
#[inline]
pub fn normal<R: rand::Rng + ?Sized>(rng: &mut R, mean: f64, sd: f64) -> f64 {
    if sd <= 0.0 {
        return mean;
    }
    Normal::new(mean, sd).map(|d| d.sample(rng)).unwrap_or(mean)
}

/// A standard normal draw.
#[inline]
pub fn std_normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    rand_distr::StandardNormal.sample(rng)
}
