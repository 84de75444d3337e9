//! The georeferencing engine: sensor-frame timed points + GNSS track → UTM points, streaming in
//! blocks, parallel (rayon) and deterministic (every point's result depends on that point, its
//! frame and the track only; blocks are reassembled in input order).
//!
//! Per point i with sensor position pᵢ and time tᵢ (Unix UTC):
//! 1. the sensor-frame filters ([`crate::filter`]) — removed points are counted by filter;
//! 2. q = tᵢ + time_offset_s (point mode) or the time of its chunk's middle point (chunk mode:
//!    the frame's kept points, in order, cut into `chunks_per_frame` equal runs
//!    ⌊jN/8⌋ .. ⌊(j+1)N/8⌋, middle = run start + ⌈len/2⌉ − 1, as `cloud_formation_velodyne.m`);
//! 3. the antenna a(q) linearly interpolated on the smoothed track ([`crate::track`]); q outside
//!    the track or in a gap → dropped and counted;
//! 4. p_world = R·(pᵢ − τ) + a(q) ([`crate::mount`]), R constant (reference) or per track interval
//!    (segment mode).
//!
//! Output: `Frame::Utm`, f64 origin = the floor of the first usable antenna position of the span,
//! f32 offsets; every input column is kept for the kept points (time stays the LiDAR's UnixUtc).

use crate::config::{GeorefConfig, Interpolation, Orientation};
use crate::error::{Error, Result};
use crate::filter::{Removed, SensorFilters};
use crate::mount::{Attitude, apply};
use crate::summary::{AttitudeReport, BoundingBox, GeorefSummary, PointCounts, TravelReport};
use crate::time::{Span, iso_utc};
use crate::track::{Locate, Track, TrackReport};
use pointcloud::{ExtraColumn, Frame, PointCloud, TimeReference};
use rayon::prelude::*;

/// Points per parallel work unit.
const BLOCK: usize = 32 * 1024;
/// Speed above which the platform counts as moving [m/s].
pub const MOVING_SPEED_M_S: f64 = 0.1;
/// Below this heading baseline the constant yaw is flagged as uncertain [m].
const SHORT_BASELINE_M: f64 = 0.2;

/// A prepared georeferencing of one pass: call [`Georeferencer::process`] on consecutive blocks
/// of the capture (any size; in chunk mode the last frame of a block is held back until the next
/// block or [`Georeferencer::finish`]).
pub struct Georeferencer {
    cfg: GeorefConfig,
    raw: Track,
    track: Track,
    report: TrackReport,
    lidar: Span,
    overlap: Span,
    constant: Attitude,
    baseline_m: f64,
    /// Rotation of track interval k (between samples k−1 and k), row-major; index 0 unused.
    rots: Vec<[[f64; 3]; 3]>,
    segment_bearings: Option<[f64; 2]>,
    origin: [f64; 3],
    counts: PointCounts,
    bbox: Option<BoundingBox>,
    pending: Option<PointCloud>,
    warnings: Vec<String>,
}

/// The result of one work unit: the points `base .. base + len` of the input.
struct BlockOut {
    base: usize,
    len: usize,
    /// Kept points, offsets from `base`, increasing.
    kept: Vec<u32>,
    /// Their output positions.
    xyz: Vec<[f32; 3]>,
    counts: PointCounts,
    bbox: Option<BoundingBox>,
}

impl BlockOut {
    /// An empty unit of `len` input points at `base`, `xyz_capacity` output positions reserved.
    fn new(base: usize, len: usize, xyz_capacity: usize) -> BlockOut {
        BlockOut {
            base,
            len,
            kept: Vec::with_capacity(len),
            xyz: Vec::with_capacity(xyz_capacity),
            counts: PointCounts {
                input: len as u64,
                ..Default::default()
            },
            bbox: None,
        }
    }
}

/// What point mode needs to pose one point (borrowed from a [`Georeferencer`]).
struct PointPoser<'a> {
    filters: SensorFilters,
    lever_arm: [f64; 3],
    max_gap_s: f64,
    time_offset_s: f64,
    track: &'a Track,
    rots: &'a [[[f64; 3]; 3]],
    origin: [f64; 3],
}

impl PointPoser<'_> {
    /// The output position (relative to the origin) of sensor point `p` taken at `t`, or
    /// `None` with the reason counted in `counts`. The times are sorted in a capture: the
    /// track cursor `hint` moves forward (one comparison per point; a binary search only on a
    /// jump).
    #[inline]
    fn pose(
        &self,
        p: [f32; 3],
        t: f64,
        hint: &mut usize,
        counts: &mut PointCounts,
    ) -> Option<[f32; 3]> {
        if let Some(r) = self.filters.test(p) {
            count_removed(counts, r);
            return None;
        }
        match self
            .track
            .locate(t + self.time_offset_s, self.max_gap_s, *hint)
        {
            Locate::At { k, w } => {
                *hint = k;
                let a = self.track.lerp(k, w);
                let o = self.origin;
                let a = [a[0] - o[0], a[1] - o[1], a[2] - o[2]];
                let q = apply(&self.rots[k], p.map(f64::from), self.lever_arm, a);
                Some([q[0] as f32, q[1] as f32, q[2] as f32])
            }
            Locate::Gap => {
                counts.dropped_gap += 1;
                None
            }
            Locate::Outside => {
                counts.dropped_outside_track += 1;
                None
            }
        }
    }
}

fn count_removed(c: &mut PointCounts, r: Removed) {
    match r {
        Removed::Range => c.removed_range += 1,
        Removed::Lateral => c.removed_lateral += 1,
        Removed::Platform => c.removed_platform += 1,
        Removed::Floor => c.removed_floor += 1,
    }
}

/// Bounds of output offsets (relative to the origin), as written (f32).
fn bbox_f32(xyz: &[[f32; 3]]) -> Option<BoundingBox> {
    let first = xyz.first()?;
    let (mut lo, mut hi) = (*first, *first);
    for p in xyz {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    Some(BoundingBox {
        min: lo.map(f64::from),
        max: hi.map(f64::from),
    })
}

/// The values of the kept points of every work unit, in order (`total` of them), each unit
/// copying its own run in parallel (a straight copy when it kept everything).
fn gather<T: Copy + Default + Send + Sync>(src: &[T], outs: &[BlockOut], total: usize) -> Vec<T> {
    let mut v = vec![T::default(); total];
    let mut rest: &mut [T] = &mut v;
    let mut pieces = Vec::with_capacity(outs.len());
    for o in outs {
        let (head, tail) = rest.split_at_mut(o.kept.len());
        pieces.push((head, o));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(dst, o)| {
        let run = &src[o.base..o.base + o.len];
        if o.kept.len() == o.len {
            dst.copy_from_slice(run);
        } else {
            for (d, &i) in dst.iter_mut().zip(&o.kept) {
                *d = run[i as usize];
            }
        }
    });
    v
}

/// Keeps the kept points of every work unit, in order, at the front of `v` (in place: the
/// output index of a point never exceeds its input index), and drops the rest.
fn compact_in_place<T: Copy>(v: &mut Vec<T>, outs: &[BlockOut]) {
    let mut w = 0;
    for o in outs {
        let n = o.kept.len();
        if n == o.len {
            if w != o.base {
                v.copy_within(o.base..o.base + n, w);
            }
        } else {
            for (j, &i) in o.kept.iter().enumerate() {
                v[w + j] = v[o.base + i as usize];
            }
        }
        w += n;
    }
    v.truncate(w);
}

fn hdist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
}

impl Georeferencer {
    /// Prepares the pass: `raw` is the checked track (see [`crate::gnss::load_track`]), `lidar`
    /// the span of the LiDAR point times (Unix UTC, before the offset). Refuses with
    /// [`Error::NoOverlap`] when the LiDAR span (+ offset) misses the smoothed track.
    pub fn new(raw: Track, report: TrackReport, lidar: Span, cfg: &GeorefConfig) -> Result<Self> {
        cfg.validate()?;
        if raw.len() < 2 {
            return Err(Error::Input(format!(
                "GNSS track {} has {} sample(s); at least 2 are needed",
                report.path.display(),
                raw.len()
            )));
        }
        let track = raw.smoothed(cfg.smooth);
        if track.len() < 2 {
            return Err(Error::Config(format!(
                "smoothing over {} samples leaves {} of the {} track samples; lower smooth",
                cfg.smooth,
                track.len(),
                raw.len()
            )));
        }
        let q = Span {
            start: lidar.start + cfg.time_offset_s,
            end: lidar.end + cfg.time_offset_s,
        };
        let usable = Span {
            start: track.t[0],
            end: track.t[track.len() - 1],
        };
        let Some(overlap) = q.intersect(&usable) else {
            let gnss = Span {
                start: raw.t[0] - cfg.time_offset_s,
                end: raw.t[raw.len() - 1] - cfg.time_offset_s,
            };
            return Err(Error::NoOverlap {
                path: report.path.clone(),
                lidar: lidar.describe(),
                gnss: format!(
                    "{} on the LiDAR clock{}",
                    gnss.describe(),
                    if cfg.smooth > 1 {
                        format!(
                            ", less {} samples at each end for smoothing",
                            cfg.smooth / 2
                        )
                    } else {
                        String::new()
                    }
                ),
            });
        };
        let mut warnings = Vec::new();
        if overlap.duration() < q.duration() {
            warnings.push(format!(
                "the GNSS track covers only {:.1} % of the LiDAR span; points outside it are \
                 dropped",
                100.0 * overlap.duration() / q.duration().max(1e-12)
            ));
        }
        // Reference attitude: smoothed positions at the kept track's ends, i.e. one sample
        // before the last sample earlier than the first LiDAR time, and the first sample at or
        // after the last LiDAR time (track_formation_GPS.m).
        let k0 = track
            .last_before(q.start)
            .map(|i| i.saturating_sub(1))
            .unwrap_or(0);
        let k1 = track.first_at_or_after(q.end).unwrap_or(track.len() - 1);
        let (a, b) = (track.p[k0], track.p[k1]);
        let (de, dn, dh) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
        let baseline_m = (de * de + dn * dn).sqrt();
        if baseline_m == 0.0 {
            warnings.push(
                "the platform did not move over the LiDAR span: yaw set to 180° (travel north)"
                    .into(),
            );
        } else if baseline_m < SHORT_BASELINE_M {
            warnings.push(format!(
                "the constant attitude rests on {:.3} m of travel: its yaw is uncertain",
                baseline_m
            ));
        }
        let constant = Attitude::from_displacement(de, dn, dh);
        let rc = constant.rotation();
        let mut rots = vec![rc; track.len()];
        let mut segment_bearings = None;
        if cfg.orientation == Orientation::Segment {
            let n = track.len();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let mut fallback = 0usize;
            #[allow(clippy::needless_range_loop)] // k indexes the track and rots alike
            for k in 1..n {
                let (mut j0, mut j1) = (k - 1, k);
                let mut steps = 0;
                while hdist(track.p[j0], track.p[j1]) < cfg.segment_length_m && steps < 400 {
                    if j0 == 0 && j1 == n - 1 {
                        break;
                    }
                    j0 = j0.saturating_sub(1);
                    if j1 < n - 1 && hdist(track.p[j0], track.p[j1]) < cfg.segment_length_m {
                        j1 += 1;
                    }
                    steps += 1;
                }
                let (a, b) = (track.p[j0], track.p[j1]);
                if hdist(a, b) >= cfg.segment_length_m {
                    let att = Attitude::from_displacement(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
                    rots[k] = att.rotation();
                    if track.t[k] >= overlap.start && track.t[k - 1] <= overlap.end {
                        let br = att.bearing_deg();
                        lo = lo.min(br);
                        hi = hi.max(br);
                    }
                } else if track.t[k] >= overlap.start && track.t[k - 1] <= overlap.end {
                    fallback += 1;
                }
            }
            if lo <= hi {
                segment_bearings = Some([lo, hi]);
            }
            if fallback > 0 {
                warnings.push(format!(
                    "{fallback} track interval(s) in the span had less than {} m of travel \
                     around them and use the constant attitude",
                    cfg.segment_length_m
                ));
            }
        }
        let first = track.position_at(overlap.start, 0.0).unwrap_or(track.p[0]);
        let origin = first.map(f64::floor);
        if report.duplicates_dropped > 0 {
            warnings.push(format!(
                "{} duplicated GNSS sample(s) dropped",
                report.duplicates_dropped
            ));
        }
        if report.reordered > 0 {
            warnings.push(format!("{} GNSS sample(s) reordered", report.reordered));
        }
        Ok(Georeferencer {
            cfg: cfg.clone(),
            raw,
            track,
            report,
            lidar,
            overlap,
            constant,
            baseline_m,
            rots,
            segment_bearings,
            origin,
            counts: PointCounts::default(),
            bbox: None,
            pending: None,
            warnings,
        })
    }

    /// The configuration of the pass.
    pub fn config(&self) -> &GeorefConfig {
        &self.cfg
    }

    /// Forgets the points processed so far (counts, bounding box, held-back frame) so the same
    /// input can be streamed again from its start: the streaming driver ([`crate::stream`]) reads
    /// a capture several times with one prepared pass.
    pub fn reset(&mut self) {
        self.counts = PointCounts::default();
        self.bbox = None;
        self.pending = None;
    }

    /// The smoothed track used.
    pub fn track(&self) -> &Track {
        &self.track
    }

    /// The constant (reference) attitude.
    pub fn attitude(&self) -> Attitude {
        self.constant
    }

    /// The output frame.
    pub fn frame(&self) -> Frame {
        self.track.zone.frame()
    }

    /// The f64 origin of every output block.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    fn check_input(&self, c: &PointCloud) -> Result<()> {
        match c.frame {
            Frame::Sensor | Frame::Unknown => {}
            ref f => {
                return Err(Error::Input(format!(
                    "points must be in the sensor frame (VeloView axes), found {f:?}"
                )));
            }
        }
        if c.time.is_none() {
            return Err(Error::Input(
                "points have no time column; georeferencing needs each point's time".into(),
            ));
        }
        if c.time_reference != TimeReference::UnixUtc {
            return Err(Error::Input(format!(
                "point times must be Unix UTC seconds, found {:?} (convert past-the-hour sensor \
                 times with the position packets' date and hour first)",
                c.time_reference
            )));
        }
        if self.cfg.interpolation == Interpolation::Chunk && c.scan_id.is_none() {
            return Err(Error::Input(
                "chunk interpolation needs a scan_id (frame) column".into(),
            ));
        }
        c.validate()?;
        Ok(())
    }

    /// Georeferences one block of the capture, returning the kept points in UTM (in chunk mode,
    /// without the block's last frame, which waits for the next call).
    pub fn process(&mut self, block: &PointCloud) -> Result<PointCloud> {
        self.check_input(block)?;
        match self.cfg.interpolation {
            Interpolation::Point => Ok(self.process_points(block)),
            Interpolation::Chunk => {
                let joined;
                let cloud = match self.pending.take() {
                    Some(p) => {
                        joined = PointCloud::concat(&[p, block.clone()], None)?;
                        &joined
                    }
                    None => block,
                };
                let scans = cloud.scan_id.as_ref().expect("checked");
                let n = cloud.len();
                let mut cut = n;
                if let Some(&last) = scans.last() {
                    while cut > 0 && scans[cut - 1] == last {
                        cut -= 1;
                    }
                }
                let (done, rest) = if cut == 0 {
                    (PointCloud::default(), cloud.clone())
                } else if cut == n {
                    (cloud.clone(), PointCloud::default())
                } else {
                    let idx: Vec<usize> = (0..cut).collect();
                    let ridx: Vec<usize> = (cut..n).collect();
                    (cloud.select(&idx), cloud.select(&ridx))
                };
                if !rest.is_empty() {
                    self.pending = Some(rest);
                }
                if done.is_empty() {
                    return Ok(self.empty_like(cloud));
                }
                Ok(self.process_frames(&done))
            }
        }
    }

    /// [`Georeferencer::process`] of a block the caller gives up: in point mode the output
    /// reuses the block's columns, compacted in place, instead of fresh ones (no allocation,
    /// no page faults); the points are the same, bit for bit.
    pub fn process_owned(&mut self, block: PointCloud) -> Result<PointCloud> {
        if self.cfg.interpolation != Interpolation::Point {
            return self.process(&block);
        }
        self.check_input(&block)?;
        Ok(self.process_points_in_place(block))
    }

    /// Flushes the held-back frame (chunk mode); returns its points (empty in point mode).
    pub fn finish(&mut self) -> Result<PointCloud> {
        match self.pending.take() {
            Some(p) => Ok(self.process_frames(&p)),
            None => Ok(PointCloud::new(self.frame())),
        }
    }

    fn empty_like(&self, c: &PointCloud) -> PointCloud {
        self.compact(c, &[])
    }

    /// The per-point pose of point mode: filters, track and rotations of this georeferencer.
    fn poser(&self) -> PointPoser<'_> {
        PointPoser {
            filters: self.cfg.filters,
            lever_arm: self.cfg.lever_arm_m,
            max_gap_s: self.cfg.max_gap_s,
            time_offset_s: self.cfg.time_offset_s,
            track: &self.track,
            rots: &self.rots,
            origin: self.origin,
        }
    }

    fn process_points(&mut self, c: &PointCloud) -> PointCloud {
        let times = c.time.as_ref().expect("checked");
        let poser = self.poser();
        let outs: Vec<BlockOut> = c
            .xyz
            .par_chunks(BLOCK)
            .zip(times.par_chunks(BLOCK))
            .enumerate()
            .map(|(b, (xyz, t))| {
                let mut o = BlockOut::new(b * BLOCK, xyz.len(), xyz.len());
                let mut hint = 1;
                for i in 0..xyz.len() {
                    if let Some(q) = poser.pose(xyz[i], t[i], &mut hint, &mut o.counts) {
                        o.xyz.push(q);
                        o.kept.push(i as u32);
                    }
                }
                o.counts.output = o.xyz.len() as u64;
                o.bbox = bbox_f32(&o.xyz);
                o
            })
            .collect();
        self.assemble(c, outs)
    }

    /// `process_points` writing each unit's output positions over its own input positions
    /// (a kept point's output index never exceeds its input index), then compacting every
    /// column in place.
    fn process_points_in_place(&mut self, mut c: PointCloud) -> PointCloud {
        let poser = self.poser();
        let times = c.time.as_ref().expect("checked");
        let outs: Vec<BlockOut> = c
            .xyz
            .par_chunks_mut(BLOCK)
            .zip(times.par_chunks(BLOCK))
            .enumerate()
            .map(|(b, (xyz, t))| {
                let mut o = BlockOut::new(b * BLOCK, xyz.len(), 0);
                let mut hint = 1;
                for i in 0..xyz.len() {
                    if let Some(q) = poser.pose(xyz[i], t[i], &mut hint, &mut o.counts) {
                        xyz[o.kept.len()] = q;
                        o.kept.push(i as u32);
                    }
                }
                let n = o.kept.len();
                o.counts.output = n as u64;
                o.bbox = bbox_f32(&xyz[..n]);
                o
            })
            .collect();
        for o in &outs {
            self.counts.add(&o.counts);
            if let Some(b) = o.bbox {
                match &mut self.bbox {
                    Some(bb) => bb.union(&b),
                    None => self.bbox = Some(b),
                }
            }
        }
        let total: usize = outs.iter().map(|o| o.kept.len()).sum();
        // The positions are at the front of each unit already.
        let mut w = 0;
        for o in &outs {
            let n = o.kept.len();
            if w != o.base && n > 0 {
                c.xyz.copy_within(o.base..o.base + n, w);
            }
            w += n;
        }
        c.xyz.truncate(total);
        fn col<T: Copy>(v: Option<Vec<T>>, outs: &[BlockOut]) -> Option<Vec<T>> {
            v.map(|mut v| {
                compact_in_place(&mut v, outs);
                v
            })
        }
        let pass_id = match self.cfg.pass_id {
            Some(id) => Some(vec![id; total]),
            None => col(c.pass_id, &outs),
        };
        PointCloud {
            origin: self.origin,
            xyz: c.xyz,
            frame: self.frame(),
            crs_wkt: self.frame().wkt(),
            reflectance: col(c.reflectance, &outs),
            rgb: col(c.rgb, &outs),
            time: col(c.time, &outs),
            time_reference: c.time_reference,
            laser_id: col(c.laser_id, &outs),
            return_type: col(c.return_type, &outs),
            scan_id: col(c.scan_id, &outs),
            pass_id,
            cluster_id: col(c.cluster_id, &outs),
            label: col(c.label, &outs),
            extra: c
                .extra
                .into_iter()
                .map(|mut e| {
                    compact_in_place(&mut e.values, &outs);
                    e
                })
                .collect(),
        }
    }

    fn process_frames(&mut self, c: &PointCloud) -> PointCloud {
        let scans = c.scan_id.as_ref().expect("checked");
        let times = c.time.as_ref().expect("checked");
        let mut frames = Vec::new();
        let mut s = 0;
        for i in 1..=c.len() {
            if i == c.len() || scans[i] != scans[s] {
                frames.push((s, i));
                s = i;
            }
        }
        let off = self.cfg.time_offset_s;
        let (f, tau, gap) = (self.cfg.filters, self.cfg.lever_arm_m, self.cfg.max_gap_s);
        let chunks = self.cfg.chunks_per_frame;
        let (track, rots, origin) = (&self.track, &self.rots, self.origin);
        let outs: Vec<BlockOut> = frames
            .par_iter()
            .map(|&(s, e)| {
                let xyz = &c.xyz[s..e];
                let t = &times[s..e];
                let mut o = BlockOut {
                    base: s,
                    len: e - s,
                    kept: Vec::new(),
                    xyz: Vec::new(),
                    counts: PointCounts {
                        input: xyz.len() as u64,
                        ..Default::default()
                    },
                    bbox: None,
                };
                let mut kept = Vec::with_capacity(xyz.len());
                for (i, p) in xyz.iter().enumerate() {
                    match f.test(*p) {
                        Some(r) => count_removed(&mut o.counts, r),
                        None => kept.push(i),
                    }
                }
                let n = kept.len();
                let m = chunks.min(n);
                let mut positions = vec![None; n];
                for j in 0..m {
                    let (a0, a1) = (j * n / m, (j + 1) * n / m);
                    if a1 <= a0 {
                        continue;
                    }
                    let mid = a0 + (a1 - a0).div_ceil(2) - 1;
                    let q = t[kept[mid]] + off;
                    match track.locate(q, gap, 1) {
                        Locate::At { k, w } => {
                            let a = track.lerp(k, w);
                            let a = [a[0] - origin[0], a[1] - origin[1], a[2] - origin[2]];
                            for slot in &mut positions[a0..a1] {
                                *slot = Some((k, a));
                            }
                        }
                        Locate::Gap => o.counts.dropped_gap += (a1 - a0) as u64,
                        Locate::Outside => o.counts.dropped_outside_track += (a1 - a0) as u64,
                    }
                }
                for (slot, &i) in positions.iter().zip(&kept) {
                    if let Some((k, a)) = slot {
                        let q = apply(&rots[*k], xyz[i].map(f64::from), tau, *a);
                        o.xyz.push([q[0] as f32, q[1] as f32, q[2] as f32]);
                        o.kept.push(i as u32);
                    }
                }
                o.counts.output = o.xyz.len() as u64;
                o.bbox = bbox_f32(&o.xyz);
                o
            })
            .collect();
        self.assemble(c, outs)
    }

    fn assemble(&mut self, c: &PointCloud, outs: Vec<BlockOut>) -> PointCloud {
        for o in &outs {
            self.counts.add(&o.counts);
            if let Some(b) = o.bbox {
                match &mut self.bbox {
                    Some(bb) => bb.union(&b),
                    None => self.bbox = Some(b),
                }
            }
        }
        self.compact(c, &outs)
    }

    /// The output cloud: the kept points' positions and every input column of theirs, gathered
    /// in parallel over the work units (each unit writes its own run of the output).
    fn compact(&self, c: &PointCloud, outs: &[BlockOut]) -> PointCloud {
        let total: usize = outs.iter().map(|o| o.kept.len()).sum();
        let pass_id = match self.cfg.pass_id {
            Some(id) => Some(vec![id; total]),
            None => c.pass_id.as_ref().map(|v| gather(v, outs, total)),
        };
        let mut xyz = vec![[0f32; 3]; total];
        let mut rest: &mut [[f32; 3]] = &mut xyz;
        let mut pieces = Vec::with_capacity(outs.len());
        for o in outs {
            let (head, tail) = rest.split_at_mut(o.xyz.len());
            pieces.push((head, &o.xyz));
            rest = tail;
        }
        pieces
            .into_par_iter()
            .for_each(|(dst, src)| dst.copy_from_slice(src));
        PointCloud {
            origin: self.origin,
            xyz,
            frame: self.frame(),
            crs_wkt: self.frame().wkt(),
            reflectance: c.reflectance.as_ref().map(|v| gather(v, outs, total)),
            rgb: c.rgb.as_ref().map(|v| gather(v, outs, total)),
            time: c.time.as_ref().map(|v| gather(v, outs, total)),
            time_reference: c.time_reference,
            laser_id: c.laser_id.as_ref().map(|v| gather(v, outs, total)),
            return_type: c.return_type.as_ref().map(|v| gather(v, outs, total)),
            scan_id: c.scan_id.as_ref().map(|v| gather(v, outs, total)),
            pass_id,
            cluster_id: c.cluster_id.as_ref().map(|v| gather(v, outs, total)),
            label: c.label.as_ref().map(|v| gather(v, outs, total)),
            extra: c
                .extra
                .iter()
                .map(|e| ExtraColumn {
                    name: e.name.clone(),
                    values: gather(&e.values, outs, total),
                })
                .collect(),
        }
    }

    fn travel(&self) -> TravelReport {
        let q = self.overlap;
        let tr = &self.track;
        let a = tr.position_at(q.start, 0.0).unwrap_or(tr.p[0]);
        let b = tr.position_at(q.end, 0.0).unwrap_or(tr.p[tr.len() - 1]);
        let displacement = hdist(a, b);
        let mut path = 0.0;
        let mut prev = a;
        for (t, p) in tr.t.iter().zip(&tr.p) {
            if *t > q.start && *t < q.end {
                path += hdist(prev, *p);
                prev = *p;
            }
        }
        path += hdist(prev, b);
        let dur = q.duration();
        let raw = &self.raw;
        let mut max_speed: f64 = 0.0;
        let mut moving_from = None;
        for k in 1..raw.len() {
            let (t0, t1) = (raw.t[k - 1], raw.t[k]);
            if t1 < q.start || t0 > q.end {
                continue;
            }
            let v = hdist(raw.p[k - 1], raw.p[k]) / (t1 - t0);
            max_speed = max_speed.max(v);
            if moving_from.is_none() && v > MOVING_SPEED_M_S {
                moving_from = Some((k - 1, t0));
            }
        }
        let moving_speed = moving_from.and_then(|(k, t0)| {
            let end = raw.first_at_or_after(q.end).unwrap_or(raw.len() - 1);
            (end > k).then(|| hdist(raw.p[k], raw.p[end]) / (raw.t[end] - t0))
        });
        let bearing = (displacement > 0.0).then(|| {
            Attitude::from_displacement(b[0] - a[0], b[1] - a[1], b[2] - a[2]).bearing_deg()
        });
        TravelReport {
            bearing_deg: bearing,
            displacement_m: displacement,
            path_length_m: path,
            mean_speed_m_s: if dur > 0.0 { path / dur } else { 0.0 },
            max_speed_m_s: max_speed,
            moving_from_utc: moving_from.map(|(_, t)| iso_utc(t)),
            moving_speed_m_s: moving_speed,
        }
    }

    /// The summary of everything processed so far.
    pub fn summary(&self) -> GeorefSummary {
        let raw_span = Span {
            start: self.raw.t[0],
            end: self.raw.t[self.raw.len() - 1],
        };
        let usable = Span {
            start: self.track.t[0],
            end: self.track.t[self.track.len() - 1],
        };
        let mut warnings = self.warnings.clone();
        if self.counts.dropped_gap > 0 {
            warnings.push(format!(
                "{} point(s) fell in GNSS gaps longer than {} s and were dropped",
                self.counts.dropped_gap, self.cfg.max_gap_s
            ));
        }
        GeorefSummary {
            lidar: self.lidar.into(),
            gnss: raw_span.into(),
            gnss_usable: usable.into(),
            overlap: self.overlap.into(),
            overlap_fraction: if self.lidar.duration() > 0.0 {
                self.overlap.duration() / self.lidar.duration()
            } else {
                1.0
            },
            time_offset_s: self.cfg.time_offset_s,
            track: self.report.clone(),
            smoothing_samples: self.cfg.smooth,
            interpolation: self.cfg.interpolation,
            orientation: self.cfg.orientation,
            lever_arm_m: self.cfg.lever_arm_m,
            attitude: AttitudeReport {
                yaw_deg: self.constant.yaw_deg,
                pitch_deg: self.constant.pitch_deg,
                bearing_deg: self.constant.bearing_deg(),
                slope_deg: self.constant.slope_deg(),
                baseline_m: self.baseline_m,
                segment_bearing_range_deg: self.segment_bearings,
            },
            travel: self.travel(),
            points: self.counts,
            bbox: self.bbox.map(|b| BoundingBox {
                min: [
                    b.min[0] + self.origin[0],
                    b.min[1] + self.origin[1],
                    b.min[2] + self.origin[2],
                ],
                max: [
                    b.max[0] + self.origin[0],
                    b.max[1] + self.origin[1],
                    b.max[2] + self.origin[2],
                ],
            }),
            utm_zone: self.track.zone.to_string(),
            epsg: self.frame().epsg(),
            origin: self.origin,
            warnings,
        }
    }
}

/// The span of a cloud's times (`Error::Input` without times).
pub fn time_span(cloud: &PointCloud) -> Result<Span> {
    let t = cloud
        .time
        .as_ref()
        .ok_or_else(|| Error::Input("points have no time column".into()))?;
    Span::of(t.iter().copied().filter(|x| x.is_finite()))
        .ok_or_else(|| Error::Input("no point has a finite time".into()))
}

/// Georeferences a whole in-memory cloud in blocks of `cfg.stream_chunk_points`.
pub fn georeference(
    cloud: &PointCloud,
    track: Track,
    report: TrackReport,
    cfg: &GeorefConfig,
) -> Result<(PointCloud, GeorefSummary)> {
    let span = time_span(cloud)?;
    let mut g = Georeferencer::new(track, report, span, cfg)?;
    let mut parts = Vec::new();
    let n = cloud.len();
    if n <= cfg.stream_chunk_points {
        parts.push(g.process(cloud)?);
    } else {
        let mut s = 0;
        while s < n {
            let e = (s + cfg.stream_chunk_points).min(n);
            let idx: Vec<usize> = (s..e).collect();
            parts.push(g.process(&cloud.select(&idx))?);
            s = e;
        }
    }
    parts.push(g.finish()?);
    let mut out = if parts.len() == 1 {
        parts.pop().expect("one part")
    } else {
        let live: Vec<PointCloud> = parts.into_iter().filter(|p| !p.is_empty()).collect();
        if live.is_empty() {
            PointCloud::new(g.frame())
        } else {
            PointCloud::concat(&live, None)?
        }
    };
    out.origin = g.origin();
    out.frame = g.frame();
    out.crs_wkt = g.frame().wkt();
    Ok((out, g.summary()))
}
