//! The scan batcher: splits the stream of firings into rotations (frames) at a cut azimuth,
//! separate from the packet decoder (which asks it for the frame of every firing).
//!
//! A new frame starts at the first firing whose azimuth has passed the cut azimuth `c` since the
//! previous firing: with `rel(a) = (a − c) mod 360`, a cut happens when `rel` decreases by more
//! than 180° (a wrap, not jitter). The cut defaults to the azimuth of the first firing, so frame 0
//! is a whole rotation; an explicit cut makes frame 0 the (partial) part before the first cut.
//! Firings are observed whether or not their returns survive the filters, so windows and range
//! cuts never change the frame boundaries.

use crate::packet::Point;

/// Assigns frame (rotation) indices to firings.
#[derive(Debug, Clone)]
pub struct ScanBatcher {
    cut_deg: Option<f64>,
    prev_rel: Option<f64>,
    frame: u32,
}

impl ScanBatcher {
    /// A batcher cutting at `cut_azimuth_deg` (`None`: at the first firing's azimuth).
    pub fn new(cut_azimuth_deg: Option<f64>) -> Self {
        ScanBatcher {
            cut_deg: cut_azimuth_deg.map(|c| c.rem_euclid(360.0)),
            prev_rel: None,
            frame: 0,
        }
    }

    /// The frame of a firing at azimuth `azimuth_deg` [°].
    #[inline]
    pub fn observe(&mut self, azimuth_deg: f64) -> u32 {
        let cut = *self.cut_deg.get_or_insert(azimuth_deg);
        let mut rel = azimuth_deg - cut;
        if rel < 0.0 {
            rel += 360.0;
        }
        if let Some(prev) = self.prev_rel
            && rel < prev - 180.0
        {
            self.frame += 1;
        }
        self.prev_rel = Some(rel);
        self.frame
    }

    /// The frame of the last firing observed.
    pub fn frame(&self) -> u32 {
        self.frame
    }

    /// The cut azimuth in use (`None` until the first firing when it defaults).
    pub fn cut_azimuth_deg(&self) -> Option<f64> {
        self.cut_deg
    }
}

/// One rotation of points, in a buffer `B`: `Vec<Point>` (structs, the default) or
/// [`crate::PointColumns`] (columns, the fast path).
#[derive(Debug, Clone, PartialEq)]
pub struct Scan<B = Vec<Point>> {
    /// The frame index.
    pub frame: u32,
    /// Its points in firing order.
    pub points: B,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_once_per_turn_and_ignores_jitter() {
        let mut b = ScanBatcher::new(Some(0.0));
        let mut frames = Vec::new();
        let mut a: f64 = 350.0;
        for _ in 0..2000 {
            frames.push(b.observe(a));
            a = (a + 0.4) % 360.0;
        }
        // 350 → 360 is frame 0, then 800 firings a turn.
        assert_eq!(frames[0], 0);
        assert_eq!(*frames.last().unwrap(), 1 + (2000 - 25) / 900);
        let mut j = ScanBatcher::new(Some(0.0));
        assert_eq!(j.observe(10.0), 0);
        assert_eq!(j.observe(9.99), 0, "small backward step is jitter");
        assert_eq!(j.observe(359.0), 0);
        assert_eq!(j.observe(1.0), 1);
    }

    #[test]
    fn default_cut_is_first_azimuth() {
        let mut b = ScanBatcher::new(None);
        assert_eq!(b.observe(123.0), 0);
        assert_eq!(b.observe(300.0), 0);
        assert_eq!(b.observe(122.9), 0);
        assert_eq!(b.observe(123.1), 1);
    }
}
