//! Columnar (structure-of-arrays) point buffers, the fast output of the decoder.
//!
//! The packet decoder writes every return through a [`PointSink`]; it is generic over the sink,
//! so the per-point code is monomorphised for each buffer type and the [`Point`] it builds is
//! spread straight into the columns (no per-point allocation, no intermediate struct array).
//! [`PointColumns`] holds one `Vec` per column, in the layout of [`pointcloud::PointCloud`]
//! (`xyz` as `[f32; 3]`), so [`PointColumns::into_cloud`] moves them without copying, and the
//! Python wheel can hand each `Vec` to numpy as is. `Vec<Point>` is a sink too (the
//! array-of-structs layout of [`crate::Scan`]).
//!
//! [`ScanBuffer`] adds what the scan batcher of [`crate::stream::Scans`] needs to cut a buffer
//! into rotations (frame lookup, split, truncate).

use crate::packet::Point;
use pointcloud::{Frame, PointCloud, TimeReference};

/// Receives decoded points.
pub trait PointSink {
    /// Appends one point.
    fn push_point(&mut self, p: Point);
    /// Appends points (in bulk: column by column for [`PointColumns`]).
    fn push_points(&mut self, points: &[Point]);
    /// Makes room for `additional` more points.
    fn reserve_points(&mut self, additional: usize);
    /// Points held.
    fn point_count(&self) -> usize;
    /// False when the sink ignores the positions (`xyz`): the decoder may then skip them
    /// ([`crate::PacketDecoder::decode_with`]).
    const POSITIONS: bool = true;
}

impl PointSink for Vec<Point> {
    #[inline]
    fn push_point(&mut self, p: Point) {
        self.push(p);
    }
    fn push_points(&mut self, points: &[Point]) {
        self.extend_from_slice(points);
    }
    #[inline]
    fn reserve_points(&mut self, additional: usize) {
        self.reserve(additional);
    }
    #[inline]
    fn point_count(&self) -> usize {
        self.len()
    }
}

/// A point buffer that [`crate::stream::Scans`] can cut into rotations.
pub trait ScanBuffer: PointSink + Default {
    /// The frame of point `i`.
    fn frame_at(&self, i: usize) -> u32;
    /// The time of point `i` [s past the first packet's hour].
    fn time_at(&self, i: usize) -> f64;
    /// Keeps the first `n` points.
    fn truncate_points(&mut self, n: usize);
    /// Removes the first `n` points.
    fn drain_front(&mut self, n: usize);
    /// Moves the points from `at` on into a new buffer with room for `capacity` points.
    fn split_tail(&mut self, at: usize, capacity: usize) -> Self;
    /// Moves every point of `other` to the end of `self`.
    fn append_points(&mut self, other: &mut Self);
    /// The number of runs of equal frames (the rotations held, frames never decreasing).
    fn frame_runs(&self) -> u64 {
        let n = self.point_count();
        (1..n)
            .filter(|&i| self.frame_at(i) != self.frame_at(i - 1))
            .count() as u64
            + u64::from(n > 0)
    }
}

impl ScanBuffer for Vec<Point> {
    #[inline]
    fn frame_at(&self, i: usize) -> u32 {
        self[i].frame
    }
    #[inline]
    fn time_at(&self, i: usize) -> f64 {
        self[i].time_s
    }
    fn truncate_points(&mut self, n: usize) {
        self.truncate(n);
    }
    fn drain_front(&mut self, n: usize) {
        self.drain(..n);
    }
    fn split_tail(&mut self, at: usize, capacity: usize) -> Self {
        let mut tail = Vec::with_capacity(capacity.max(self.len() - at));
        tail.extend_from_slice(&self[at..]);
        self.truncate(at);
        tail
    }
    fn append_points(&mut self, other: &mut Self) {
        self.append(other);
    }
}

/// Decoded points as columns (see the module docs). Column `i` of every `Vec` is point `i`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointColumns {
    /// Position in the sensor frame (VeloView axes) [m].
    pub xyz: Vec<[f32; 3]>,
    /// Reflectivity byte (0-100 diffuse reflectance %, 101-255 retro-reflectors).
    pub reflectivity: Vec<u8>,
    /// Laser id (the channel's firing index within its sequence).
    pub laser_id: Vec<u8>,
    /// 1 strongest, 2 last, 3 both.
    pub return_type: Vec<u8>,
    /// Rotation (frame) index.
    pub frame: Vec<u32>,
    /// Time [s] past the top of the hour of the capture's first packet.
    pub time_s: Vec<f64>,
    /// Firing azimuth before the laser's azimuth offset [°], in [0, 360).
    pub azimuth_deg: Vec<f64>,
    /// Measured range [m].
    pub distance_m: Vec<f64>,
}

macro_rules! each_column {
    ($s:expr, $v:ident => $e:expr) => {{
        {
            let $v = &mut $s.xyz;
            $e;
        }
        {
            let $v = &mut $s.reflectivity;
            $e;
        }
        {
            let $v = &mut $s.laser_id;
            $e;
        }
        {
            let $v = &mut $s.return_type;
            $e;
        }
        {
            let $v = &mut $s.frame;
            $e;
        }
        {
            let $v = &mut $s.time_s;
            $e;
        }
        {
            let $v = &mut $s.azimuth_deg;
            $e;
        }
        {
            let $v = &mut $s.distance_m;
            $e;
        }
    }};
}

impl PointColumns {
    /// Empty columns with room for `n` points.
    pub fn with_capacity(n: usize) -> Self {
        let mut c = PointColumns::default();
        c.reserve_points(n);
        c
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// Point `i` as a struct.
    pub fn point(&self, i: usize) -> Point {
        Point {
            xyz: self.xyz[i],
            time_s: self.time_s[i],
            azimuth_deg: self.azimuth_deg[i],
            distance_m: self.distance_m[i],
            reflectivity: self.reflectivity[i],
            laser_id: self.laser_id[i],
            return_type: self.return_type[i],
            frame: self.frame[i],
        }
    }

    /// The points as structs, in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = Point> + '_ {
        (0..self.len()).map(|i| self.point(i))
    }

    /// Removes every point, keeping the allocations.
    pub fn clear(&mut self) {
        each_column!(self, v => v.clear());
    }

    /// The cloud of [`crate::decode`] (sensor frame, `PastHour` times; columns moved, not
    /// copied, except the reflectivity bytes that become the f32 `reflectance` column).
    pub fn into_cloud(self) -> PointCloud {
        let mut c = PointCloud::from_xyz(Frame::Sensor, self.xyz);
        c.reflectance = Some(self.reflectivity.iter().map(|&r| f32::from(r)).collect());
        c.laser_id = Some(self.laser_id);
        c.return_type = Some(self.return_type);
        c.scan_id = Some(self.frame);
        c.time = Some(self.time_s);
        c.time_reference = TimeReference::PastHour;
        c.set_extra("azimuth_deg", self.azimuth_deg);
        c.set_extra("distance_m", self.distance_m);
        c
    }
}

impl PointSink for PointColumns {
    #[inline]
    fn push_point(&mut self, p: Point) {
        self.xyz.push(p.xyz);
        self.reflectivity.push(p.reflectivity);
        self.laser_id.push(p.laser_id);
        self.return_type.push(p.return_type);
        self.frame.push(p.frame);
        self.time_s.push(p.time_s);
        self.azimuth_deg.push(p.azimuth_deg);
        self.distance_m.push(p.distance_m);
    }
    fn push_points(&mut self, points: &[Point]) {
        self.xyz.extend(points.iter().map(|p| p.xyz));
        self.reflectivity
            .extend(points.iter().map(|p| p.reflectivity));
        self.laser_id.extend(points.iter().map(|p| p.laser_id));
        self.return_type
            .extend(points.iter().map(|p| p.return_type));
        self.frame.extend(points.iter().map(|p| p.frame));
        self.time_s.extend(points.iter().map(|p| p.time_s));
        self.azimuth_deg
            .extend(points.iter().map(|p| p.azimuth_deg));
        self.distance_m.extend(points.iter().map(|p| p.distance_m));
    }
    fn reserve_points(&mut self, additional: usize) {
        each_column!(self, v => v.reserve(additional));
    }
    #[inline]
    fn point_count(&self) -> usize {
        self.xyz.len()
    }
}

impl ScanBuffer for PointColumns {
    #[inline]
    fn frame_at(&self, i: usize) -> u32 {
        self.frame[i]
    }
    #[inline]
    fn time_at(&self, i: usize) -> f64 {
        self.time_s[i]
    }
    fn truncate_points(&mut self, n: usize) {
        each_column!(self, v => v.truncate(n));
    }
    fn drain_front(&mut self, n: usize) {
        each_column!(self, v => { v.drain(..n); });
    }
    fn split_tail(&mut self, at: usize, capacity: usize) -> Self {
        let cap = capacity.max(self.len() - at);
        let mut tail = PointColumns::with_capacity(cap);
        tail.xyz.extend_from_slice(&self.xyz[at..]);
        tail.reflectivity
            .extend_from_slice(&self.reflectivity[at..]);
        tail.laser_id.extend_from_slice(&self.laser_id[at..]);
        tail.return_type.extend_from_slice(&self.return_type[at..]);
        tail.frame.extend_from_slice(&self.frame[at..]);
        tail.time_s.extend_from_slice(&self.time_s[at..]);
        tail.azimuth_deg.extend_from_slice(&self.azimuth_deg[at..]);
        tail.distance_m.extend_from_slice(&self.distance_m[at..]);
        self.truncate_points(at);
        tail
    }
    fn append_points(&mut self, other: &mut Self) {
        self.xyz.append(&mut other.xyz);
        self.reflectivity.append(&mut other.reflectivity);
        self.laser_id.append(&mut other.laser_id);
        self.return_type.append(&mut other.return_type);
        self.frame.append(&mut other.frame);
        self.time_s.append(&mut other.time_s);
        self.azimuth_deg.append(&mut other.azimuth_deg);
        self.distance_m.append(&mut other.distance_m);
    }
}

/// Only each point's frame and time: the buffer of [`crate::decode::summarize_file`], which
/// needs the point count, the time range and the frames but not the points (12 bytes a point
/// instead of 43, one rotation at a time).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameTimes {
    /// Rotation (frame) index.
    pub frame: Vec<u32>,
    /// Time [s] past the top of the hour of the capture's first packet.
    pub time_s: Vec<f64>,
}

impl PointSink for FrameTimes {
    const POSITIONS: bool = false;
    #[inline]
    fn push_point(&mut self, p: Point) {
        self.frame.push(p.frame);
        self.time_s.push(p.time_s);
    }
    fn push_points(&mut self, points: &[Point]) {
        self.frame.extend(points.iter().map(|p| p.frame));
        self.time_s.extend(points.iter().map(|p| p.time_s));
    }
    fn reserve_points(&mut self, additional: usize) {
        self.frame.reserve(additional);
        self.time_s.reserve(additional);
    }
    #[inline]
    fn point_count(&self) -> usize {
        self.frame.len()
    }
}

impl ScanBuffer for FrameTimes {
    #[inline]
    fn frame_at(&self, i: usize) -> u32 {
        self.frame[i]
    }
    #[inline]
    fn time_at(&self, i: usize) -> f64 {
        self.time_s[i]
    }
    fn truncate_points(&mut self, n: usize) {
        self.frame.truncate(n);
        self.time_s.truncate(n);
    }
    fn drain_front(&mut self, n: usize) {
        self.frame.drain(..n);
        self.time_s.drain(..n);
    }
    fn split_tail(&mut self, at: usize, capacity: usize) -> Self {
        let cap = capacity.max(self.frame.len() - at);
        let mut tail = FrameTimes::default();
        tail.reserve_points(cap);
        tail.frame.extend_from_slice(&self.frame[at..]);
        tail.time_s.extend_from_slice(&self.time_s[at..]);
        self.truncate_points(at);
        tail
    }
    fn append_points(&mut self, other: &mut Self) {
        self.frame.append(&mut other.frame);
        self.time_s.append(&mut other.time_s);
    }
}
