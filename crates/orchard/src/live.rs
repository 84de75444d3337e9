//! `fruitcloud live`: in-field fruit counts while the platform drives, and on stop the files the
//! offline commands write.
//!
//! ## Identical to offline by construction
//! The receive side spools what arrives: every data and position payload goes into a classic
//! pcap `OUTDIR/capture.pcap` (Ethernet/IPv4/UDP frames to the decoder's data and position
//! ports — `[decode] data_port`/`position_port`, 2368/8308 by default, whatever port the packets
//! came to — timestamped with the receive time, flushed every `flush_interval_s`: a crash leaves a
//! readable prefix), every NMEA sentence into `OUTDIR/gnss.nmea` (for `--gnss FILE`, that file
//! is used as it is). On stop (idle timeout or the stop flag) [`georef_capture`] and
//! [`detect_cloud`] run the library calls of `fruitcloud georef --lidar OUTDIR/capture.pcap
//! --gnss OUTDIR/gnss.nmea … -o OUTDIR/cloud.las` and `fruitcloud detect OUTDIR/cloud.las
//! --no-cloud -o OUTDIR/detections.json`, so those two files are the offline commands' bytes.
//! The decoder takes the capture timestamp only for the hour when no position packet gives it
//! (and for summary fields): with position packets the spool decodes to the points of the
//! original capture (`tests/live_run.rs` checks both).
//!
//! ## Provisional per-tree lines
//! While packets arrive, each rotation is decoded ([`pcap_velodyne::Scans`] over the live feed),
//! dated in Unix UTC, and posed by a [`georef::Georeferencer`] built on the track received so
//! far (the last `track_window_s`; the constant attitude spans the points so far) once the
//! smoothed track reaches past the rotation's last point. The along-row axis is fixed once the
//! platform has moved `axis_baseline_m`: through the offline origin, along the attitude so far.
//! Trees are cut along it by the boundaries of `--split-trees FILE`, or (`auto`, and without
//! `--split-trees`) by [`OnlineTrunks`]: the trunk-peak rule of [`georef::split`] on an
//! along-row profile of the trunk band built as points arrive, a peak being final once the
//! platform is `min_tree_spacing_m` + the pass margin past it. The pass margin is the scanner's
//! along-row reach — how far behind the antenna the held points have been seen so far, its
//! `reach_quantile` (0.999; the VLP-16's ±15° fan: ~0.7-0.9 m at the simulated 2.4 m from the
//! row) — plus `pass_margin_m` (0). When the platform (the antenna at the latest posed time) is
//! the pass margin past a tree's far boundary, no more points of that tree are expected: its
//! points (only
//! those at or above the loosest reflectance threshold are held) go through
//! [`cluster::pipeline::detect_with_histogram`] with the reflectance histogram so far, one
//! [`TreeLine`] is reported and the points are freed. Points that arrive for a tree already
//! reported are counted (`late_points`). The lines are provisional: the final files are the
//! exact ones, and their count can differ (the final attitude, trunks and threshold use the
//! whole pass).
//!
//! Latency of a line: from the receive time of the latest packet that gave the tree a point to
//! the line.
//!
//! Memory: the points held for the trees not yet passed, the profile window, the track window,
//! the queues of the receivers; the spools are on disk.

use crate::error::{Error, Result};
use cluster::filter::{ReflectanceHistogram, reflectance_mask};
use cluster::pipeline::DetectConfig;
use georef::gnss::live::{NmeaCounts, NmeaInput, NmeaReceiver, OnlineCounts, OnlineNmea, Sentence};
use georef::split::{RowAxis, SplitConfig, boundaries_around, read_boundaries};
use georef::stream::BlockSource;
use georef::{GeorefConfig, Georeferencer, Pass, StreamOptions, Track, TrackReport, TreeSplit};
use pcap_velodyne::container::{Captured, PacketFeed};
use pcap_velodyne::encode::PcapWriter;
use pcap_velodyne::udp::{ListenConfig, ListenReport, StreamCounts, UdpSource};
use pcap_velodyne::{DecodeConfig, PacketSource, PointColumns, Scans};
use pointcloud::PointCloud;
use pointcloud::io::WriteOptions;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Bin of the along-row record of packet receive times [m].
const SEEN_BIN_M: f64 = 0.1;
/// Height bin of the trunk profile [m].
const Z_BIN_M: f64 = 0.02;
/// Bin of the along-row reach histogram [m].
const REACH_BIN_M: f64 = 0.01;
/// Bins of the reach histogram (the last one holds everything beyond 100 m).
const REACH_BINS: usize = 10_000;

/// The upper edge of the bin that holds the `q` quantile of `hist` (`REACH_BIN_M` bins) [m].
fn reach_quantile(hist: &[u64], q: f64) -> f64 {
    let n: u64 = hist.iter().sum();
    if n == 0 {
        return 0.0;
    }
    let want = ((q * n as f64).ceil() as u64).clamp(1, n);
    let mut acc = 0;
    for (i, &c) in hist.iter().enumerate() {
        acc += c;
        if acc >= want {
            return (i + 1) as f64 * REACH_BIN_M;
        }
    }
    hist.len() as f64 * REACH_BIN_M
}
/// Heights of the trunk profile around the origin's height [m] (either side).
const Z_RANGE_M: f64 = 20.0;

/// Parameters of the live run (`[live]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveConfig {
    /// How far past a tree's far boundary, beyond the scanner's along-row reach (see
    /// `reach_quantile`), the platform must be before the tree's line [m].
    pub pass_margin_m: f64,
    /// The scanner's along-row reach is this quantile of how far behind the antenna the held
    /// points have been seen so far (1: the farthest). Points seen farther behind than the
    /// reach of a tree already reported are counted (`late_points`), not lost from the final
    /// files; below 1 the line of a tree does not wait for the few farthest points.
    pub reach_quantile: f64,
    /// Seconds of GNSS track kept for the online poses.
    pub track_window_s: f64,
    /// Travel after which the along-row axis is fixed [m].
    pub axis_baseline_m: f64,
    /// How often the spools are flushed to disk [s].
    pub flush_interval_s: f64,
    /// Points held longer than this behind the platform without a tree to go to are dropped
    /// (counted): bounds memory where no trunk is found [m].
    pub max_tree_length_m: f64,
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            pass_margin_m: 0.0,
            reach_quantile: 0.999,
            track_window_s: 600.0,
            axis_baseline_m: 2.0,
            flush_interval_s: 0.2,
            max_tree_length_m: 10.0,
        }
    }
}

impl LiveConfig {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.pass_margin_m)
            && self.reach_quantile > 0.0
            && self.reach_quantile <= 1.0
            && ok(self.flush_interval_s)
            && self.track_window_s.is_finite()
            && self.track_window_s > 0.0
            && self.axis_baseline_m.is_finite()
            && self.axis_baseline_m > 0.0
            && self.max_tree_length_m.is_finite()
            && self.max_tree_length_m > 0.0)
        {
            return Err(Error::Parameter(format!(
                "[live]: pass_margin_m and flush_interval_s must be ≥ 0, reach_quantile in \
                 (0, 1], track_window_s, axis_baseline_m and max_tree_length_m > 0 (got \
                 {self:?})"
            )));
        }
        Ok(())
    }
}

/// Everything a live run needs.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The data socket.
    pub lidar: SocketAddr,
    /// The position socket.
    pub position: Option<SocketAddr>,
    /// Where the NMEA comes from.
    pub gnss: NmeaInput,
    /// Sockets, idle timeout.
    pub listen: ListenConfig,
    /// Decoding (`[decode]`).
    pub decode: DecodeConfig,
    /// Georeferencing (`[georef]` and the georef flags).
    pub georef: GeorefConfig,
    /// Detection (`[detect]`, transfer preset by default).
    pub detect: DetectConfig,
    /// `--split-trees` (also given to the final georeference).
    pub split: Option<TreeSplit>,
    /// Writer options of the final cloud (`[convert]`).
    pub write: WriteOptions,
    /// The output folder.
    pub out_dir: PathBuf,
    /// `[live]`.
    pub live: LiveConfig,
}

/// One provisional line: a tree the platform has passed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeLine {
    /// Always `tree`.
    pub event: String,
    /// Tree number along the row, from 1.
    pub tree: usize,
    /// Detections on it.
    pub detections: usize,
    /// Detections on every tree so far.
    pub total: usize,
    /// From the receive time of its latest packet to this line [s].
    pub latency_s: f64,
    /// Its along-row boundaries [m].
    pub s_m: [f64; 2],
    /// Its points at or above the loosest reflectance threshold.
    pub points_held: u64,
}

/// What [`run`] reports as it goes.
#[derive(Debug)]
pub enum Event<'a> {
    /// The sockets are bound.
    Listening {
        /// Data socket.
        lidar: SocketAddr,
        /// Position socket.
        position: Option<SocketAddr>,
        /// NMEA socket (none for a file).
        gnss: Option<SocketAddr>,
    },
    /// A tree was passed.
    Tree(&'a TreeLine),
    /// Receiving has ended; the offline outputs are being written.
    Stopped(&'a str),
    /// Progress of the final outputs.
    Progress(&'a str),
}

/// Output files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiveOutputs {
    /// The spooled packets.
    pub capture: PathBuf,
    /// The GNSS track used (the spooled sentences, or `--gnss FILE`).
    pub gnss: PathBuf,
    /// The georeferenced cloud.
    pub cloud: PathBuf,
    /// The detections.
    pub detections: PathBuf,
}

/// Packet counters of both sockets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PacketCounts {
    /// Data packets.
    pub data: StreamCounts,
    /// Position packets.
    pub position: StreamCounts,
}

/// The final summary.
#[derive(Debug, Clone, Serialize)]
pub struct LiveSummary {
    /// Always `live`.
    pub command: String,
    /// Trees reported online.
    pub trees: usize,
    /// Detections in the final `detections.json`.
    pub detections: usize,
    /// Sum of the provisional per-tree counts.
    pub online_detections: usize,
    /// The provisional lines.
    pub tree_lines: Vec<TreeLine>,
    /// Packets received per socket (lost, duplicated, reordered, corrupt).
    pub packets: PacketCounts,
    /// NMEA sentences received (or read from the file).
    pub nmea_sentences: u64,
    /// The NMEA receiver's counts (none for a file).
    pub nmea: Option<NmeaCounts>,
    /// The online track's counts.
    pub nmea_track: OnlineCounts,
    /// Largest line latency [s].
    pub latency_s_max: Option<f64>,
    /// Mean line latency [s].
    pub latency_s_mean: Option<f64>,
    /// Points (at or above the loosest threshold) that came for trees already reported.
    pub late_points: u64,
    /// Points posed online.
    pub points_posed: u64,
    /// Held points dropped `max_tree_length_m` behind the platform with no tree to go to, and
    /// rotations dropped unposed after `track_window_s` without a track.
    pub points_dropped: u64,
    /// Most points held at once for trees not yet passed.
    pub points_held_max: u64,
    /// The scanner's along-row reach at the end: the `reach_quantile` of how far behind the
    /// antenna the held points were seen (the pass margin's base) [m].
    pub reach_m: f64,
    /// The receiver's report (buffers, queue, stop reason).
    pub listen: ListenReport,
    /// The final georeference's summary.
    pub georef: georef::GeorefSummary,
    /// Points of the final cloud.
    pub cloud_points: u64,
    /// The files.
    pub outputs: LiveOutputs,
    /// Warnings (online and final).
    pub warnings: Vec<String>,
}

fn step(step: &str, e: impl std::fmt::Display) -> Error {
    Error::Step {
        row: "live".into(),
        step: step.into(),
        message: e.to_string(),
    }
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(f64::NAN, |d| d.as_secs_f64())
}

/// What the spooling feed shares with the run.
#[derive(Debug, Default)]
struct SpoolState {
    /// Receive times of the last two data packets (the newest last).
    last_data: [f64; 2],
    error: Option<String>,
}

/// The live feed, spooling every packet to the pcap before handing it on.
struct SpoolFeed {
    inner: UdpSource,
    pcap: PcapWriter<BufWriter<File>>,
    path: PathBuf,
    ports: (u16, u16),
    flushed: Instant,
    every: Duration,
    state: Arc<Mutex<SpoolState>>,
}

impl PacketFeed for SpoolFeed {
    fn next_packet(&mut self) -> pcap_velodyne::Result<Option<Captured<'_>>> {
        let p = self.inner.next_packet()?;
        let Some(p) = p else {
            let r = sync_spool(&mut self.pcap, &self.path);
            if let Err(e) = r
                && let Ok(mut s) = self.state.lock()
            {
                s.error.get_or_insert(e);
            }
            return Ok(None);
        };
        let (t, port, payload) = match p {
            Captured::Data {
                capture_unix_s,
                payload,
            } => (capture_unix_s, self.ports.0, payload),
            Captured::Position {
                capture_unix_s,
                payload,
            } => (capture_unix_s, self.ports.1, payload),
        };
        let mut err = self
            .pcap
            .write_udp(t, port, payload)
            .err()
            .map(|e| format!("{}: {e}", self.path.display()));
        if self.flushed.elapsed() >= self.every {
            self.flushed = Instant::now();
            if let Err(e) = self.pcap.flush() {
                err.get_or_insert(format!("{}: {e}", self.path.display()));
            }
        }
        if let Ok(mut s) = self.state.lock() {
            if port == self.ports.0 {
                s.last_data = [s.last_data[1], t];
            }
            if let Some(e) = err {
                s.error.get_or_insert(e);
            }
        }
        Ok(Some(p))
    }

    fn bytes(&self) -> u64 {
        self.inner.bytes()
    }
}

/// Flushes the spool and asks the OS to write it to disk.
fn sync_spool(
    pcap: &mut PcapWriter<BufWriter<File>>,
    path: &Path,
) -> std::result::Result<(), String> {
    pcap.flush()
        .and_then(|()| pcap.get_ref().get_ref().sync_data())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The track the online poses use.
enum TrackFeed {
    /// Sentences as they arrive.
    Online(Box<OnlineNmea>),
    /// A file, loaded once the first points date it.
    File(PathBuf, Option<Box<(Track, TrackReport)>>),
}

/// The trunk rule of [`georef::split::auto_boundaries`] on a profile built as points arrive
/// (see the module docs): per along-row bin a histogram of heights, the ground the
/// `ground_percentile` of every height so far.
#[derive(Debug, Clone)]
pub struct OnlineTrunks {
    cfg: SplitConfig,
    z0: f64,
    /// Heights of every point so far.
    ground: Vec<u64>,
    ground_total: u64,
    /// Along-row bin index of `bins[0]`.
    first_bin: i64,
    /// Height histograms of the window's along-row bins.
    bins: VecDeque<Vec<u32>>,
    /// Bins before this one were dropped (final).
    trimmed_to: i64,
    confirmed: Vec<f64>,
    /// Trunk-band counts of the last `ROW_BAND_BINS` along-row bins (the band over the ground
    /// when the points came), for the row's tree spacing ([`georef::split::trunk_spacing`]).
    row_band: VecDeque<f64>,
    /// Along-row bin index of `row_band[0]`.
    row_first: i64,
    /// The least distance between two trunks so far [m].
    spacing: f64,
}

/// Along-row bins of the band profile the online tree spacing is estimated on (100 m).
const ROW_BAND_BINS: usize = 2000;

impl OnlineTrunks {
    /// An empty profile; heights are binned around `z0` [m].
    pub fn new(cfg: &SplitConfig, z0: f64) -> OnlineTrunks {
        OnlineTrunks {
            cfg: cfg.clone(),
            z0,
            ground: vec![0; (2.0 * Z_RANGE_M / Z_BIN_M) as usize],
            ground_total: 0,
            first_bin: i64::MIN,
            bins: VecDeque::new(),
            trimmed_to: i64::MIN,
            confirmed: Vec::new(),
            row_band: VecDeque::new(),
            row_first: i64::MIN,
            spacing: cfg.min_tree_spacing_m,
        }
    }

    fn zbin(&self, z: f64) -> Option<usize> {
        let b = ((z - self.z0 + Z_RANGE_M) / Z_BIN_M).floor();
        (b >= 0.0 && (b as usize) < self.ground.len()).then_some(b as usize)
    }

    /// Adds points at along-row `s` [m] and height `z` [m].
    pub fn add(&mut self, s: &[f64], z: &[f64]) {
        let nz = self.ground.len();
        let band = self
            .ground_z()
            .map(|g| [g + self.cfg.trunk_band_m[0], g + self.cfg.trunk_band_m[1]]);
        for (&si, &zi) in s.iter().zip(z) {
            let Some(zb) = self.zbin(zi) else { continue };
            self.ground[zb] += 1;
            self.ground_total += 1;
            let b = (si / self.cfg.bin_m).floor() as i64;
            if let Some([lo, hi]) = band
                && zi >= lo
                && zi < hi
            {
                self.add_band(b);
            }
            if self.first_bin == i64::MIN {
                self.first_bin = b;
            }
            if b < self.trimmed_to {
                // Behind the window (already final): counts for the ground only.
                continue;
            }
            while b < self.first_bin {
                self.bins.push_front(Vec::new());
                self.first_bin -= 1;
            }
            let k = (b - self.first_bin) as usize;
            if k > 1_000_000 {
                continue;
            }
            while self.bins.len() <= k {
                self.bins.push_back(Vec::new());
            }
            let h = &mut self.bins[k];
            if h.is_empty() {
                h.resize(nz, 0);
            }
            h[zb] += 1;
        }
    }

    /// One more band point in along-row bin `b` of the row profile (bins more than
    /// `ROW_BAND_BINS` behind the newest are dropped).
    fn add_band(&mut self, b: i64) {
        if self.row_first == i64::MIN {
            self.row_first = b;
        }
        if b < self.row_first {
            let ahead = self.row_first - b;
            if ahead as usize + self.row_band.len() > ROW_BAND_BINS {
                return;
            }
            for _ in 0..ahead {
                self.row_band.push_front(0.0);
            }
            self.row_first = b;
        }
        let k = (b - self.row_first) as usize;
        if k >= self.row_band.len() {
            if k - self.row_band.len() > ROW_BAND_BINS {
                // A jump far ahead: start the profile again there.
                self.row_band.clear();
                self.row_first = b;
            } else {
                self.row_band.resize(k + 1, 0.0);
            }
        }
        let k = (b - self.row_first) as usize;
        self.row_band[k] += 1.0;
        while self.row_band.len() > ROW_BAND_BINS {
            self.row_band.pop_front();
            self.row_first += 1;
        }
    }

    /// The ground height so far.
    fn ground_z(&self) -> Option<f64> {
        if self.ground_total == 0 {
            return None;
        }
        let q = (self.cfg.ground_percentile.clamp(0.0, 100.0) / 100.0
            * (self.ground_total - 1) as f64)
            .round() as u64;
        let mut acc = 0;
        for (i, &c) in self.ground.iter().enumerate() {
            acc += c;
            if acc > q {
                return Some(self.z0 - Z_RANGE_M + (i as f64 + 0.5) * Z_BIN_M);
            }
        }
        None
    }

    /// Trunk peaks of the window (strongest first, spaced from the confirmed trunks and each
    /// other), as `s` of the bin centres, sorted.
    fn peaks(&self) -> Vec<f64> {
        let Some(g) = self.ground_z() else {
            return vec![];
        };
        let (lo, hi) = (g + self.cfg.trunk_band_m[0], g + self.cfg.trunk_band_m[1]);
        let band: Vec<f64> = self
            .bins
            .iter()
            .map(|h| {
                h.iter()
                    .enumerate()
                    .filter(|(i, _)| {
                        let z = self.z0 - Z_RANGE_M + (*i as f64 + 0.5) * Z_BIN_M;
                        z >= lo && z < hi
                    })
                    .map(|(_, &c)| f64::from(c))
                    .sum()
            })
            .collect();
        let first = self.first_bin as f64;
        let mut chosen = georef::split::spaced_trunk_peaks_at(
            &band,
            &self.cfg,
            self.spacing,
            |p| (first + p as f64 + 0.5) * self.cfg.bin_m,
            &self.confirmed,
        );
        chosen.sort_by(f64::total_cmp);
        chosen
    }

    /// Confirms the peaks the platform at `platform_s` is the trunk spacing + `margin` past (the
    /// spacing: `min_tree_spacing_m`, or `period_share` of the row's tree spacing once the
    /// profile so far shows one), drops the profile behind the last confirmed trunk; returns
    /// the confirmed trunks.
    pub fn confirm(&mut self, platform_s: f64, margin: f64) -> &[f64] {
        let band: Vec<f64> = self.row_band.iter().copied().collect();
        self.spacing = georef::split::trunk_spacing(&band, &self.cfg);
        let reach = platform_s - margin - self.spacing;
        let new: Vec<f64> = self
            .peaks()
            .into_iter()
            .filter(|&p| p < reach && self.confirmed.last().is_none_or(|&c| p > c))
            .collect();
        self.confirmed.extend(new);
        // A peak further back than two spacings behind the reach can no longer be confirmed nor
        // compete with one that can: the window ends there (and a spacing before the last
        // trunk), so it stays a few metres long over any length of row.
        let mut keep = reach - 2.0 * self.spacing;
        if let Some(&last) = self.confirmed.last() {
            keep = keep.max(last - self.spacing);
        }
        let keep_from = (keep / self.cfg.bin_m).floor() as i64;
        if self.first_bin != i64::MIN {
            while self.first_bin < keep_from && !self.bins.is_empty() {
                self.bins.pop_front();
                self.first_bin += 1;
            }
            self.trimmed_to = self.trimmed_to.max(keep_from.min(self.first_bin));
        }
        &self.confirmed
    }

    /// Every trunk: the confirmed ones and the peaks of the window (at the end of the pass).
    pub fn all(&self) -> Vec<f64> {
        let mut t = self.confirmed.clone();
        t.extend(
            self.peaks()
                .into_iter()
                .filter(|&p| self.confirmed.last().is_none_or(|&c| p > c)),
        );
        t
    }
}

/// How the online trees are cut.
enum Cut {
    /// Boundaries known (from a file, once the axis is fixed).
    File(PathBuf, Option<Vec<f64>>),
    /// Trunks found online.
    Auto(Option<OnlineTrunks>),
}

/// A posed block of points held for the trees not yet passed.
struct Held {
    cloud: PointCloud,
    s: Vec<f64>,
}

/// The online half of a live run: points in, tree lines out.
struct Online {
    georef: GeorefConfig,
    detect: DetectConfig,
    live: LiveConfig,
    track: TrackFeed,
    /// Dated sensor-frame rotations waiting for the track, with their receive time.
    pending: VecDeque<(PointCloud, f64, f64)>,
    lidar_start: Option<f64>,
    origin: Option<[f64; 3]>,
    start_pos: Option<[f64; 3]>,
    axis: Option<RowAxis>,
    unassigned: Vec<(PointCloud, f64, Option<[f64; 3]>)>,
    /// The along-row reach: the `reach_quantile` of `reach_hist` [m].
    reach: f64,
    /// How far behind the antenna the held points were seen, in `REACH_BIN_M` bins.
    reach_hist: Vec<u64>,
    held: Vec<Held>,
    held_points: u64,
    held_max: u64,
    seen: BTreeMap<i64, f64>,
    hist: ReflectanceHistogram,
    cut: Cut,
    /// Boundaries consumed up to (the far boundary of the last tree reported).
    done_to: Option<f64>,
    trees: Vec<TreeLine>,
    total: usize,
    platform_s: f64,
    posed: u64,
    late: u64,
    dropped: u64,
    warnings: Vec<String>,
}

impl Online {
    fn new(opts: &LiveOptions, track: TrackFeed) -> Online {
        let cut = match &opts.split {
            Some(TreeSplit::File(p)) => Cut::File(p.clone(), None),
            _ => Cut::Auto(None),
        };
        Online {
            georef: opts.georef.clone(),
            detect: opts.detect.clone(),
            live: opts.live.clone(),
            track,
            pending: VecDeque::new(),
            lidar_start: None,
            origin: None,
            start_pos: None,
            axis: None,
            unassigned: Vec::new(),
            reach: 0.0,
            reach_hist: Vec::new(),
            held: Vec::new(),
            held_points: 0,
            held_max: 0,
            seen: BTreeMap::new(),
            hist: ReflectanceHistogram::default(),
            cut,
            done_to: None,
            trees: Vec::new(),
            total: 0,
            platform_s: f64::NEG_INFINITY,
            posed: 0,
            late: 0,
            dropped: 0,
            warnings: Vec::new(),
        }
    }

    fn sentence(&mut self, s: &Sentence) {
        if let TrackFeed::Online(o) = &mut self.track {
            o.push(&s.text);
        }
    }

    /// A dated rotation and the receive time of its last packet.
    fn points(&mut self, cloud: PointCloud, received: f64) -> Result<()> {
        let Some(t) = cloud.time.as_ref() else {
            return Ok(());
        };
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &x in t.iter().filter(|x| x.is_finite()) {
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if lo > hi {
            return Ok(());
        }
        if self.lidar_start.is_none() {
            self.lidar_start = Some(lo);
            match &mut self.track {
                TrackFeed::Online(o) => o.set_anchor(lo),
                TrackFeed::File(p, t @ None) => {
                    *t = Some(Box::new(
                        georef::load_track(p, &self.georef.gnss, lo)
                            .map_err(|e| step("gnss", e))?,
                    ));
                }
                TrackFeed::File(..) => {}
            }
        }
        self.pending.push_back((cloud, hi, received));
        // No track for a whole window: the oldest rotations cannot wait for ever.
        while let Some((c, h, _)) = self.pending.front() {
            if hi - h > self.live.track_window_s {
                self.dropped += c.len() as u64;
                self.pending.pop_front();
            } else {
                break;
            }
        }
        Ok(())
    }

    fn current_track(&self, name: &Path) -> Option<(Track, TrackReport)> {
        match &self.track {
            TrackFeed::Online(o) => o.track(name),
            TrackFeed::File(_, t) => t.as_deref().cloned(),
        }
    }

    /// Poses the rotations the track reaches past, cuts and reports the trees passed. `end`:
    /// the stream has ended (pose what the track covers, report every tree).
    fn step(&mut self, end: bool, on: &mut dyn FnMut(Event)) -> Result<()> {
        if let (Some(start), Some(&(_, last_t, _))) = (self.lidar_start, self.pending.back())
            && let Some((track, report)) = self.current_track(Path::new("gnss (live)"))
        {
            let off = self.georef.time_offset_s;
            // The span so far: the attitude rests on the points up to the newest rotation posed.
            let span = georef::time::Span {
                start,
                end: last_t.max(start),
            };
            match Georeferencer::new(track, report, span, &self.georef) {
                Ok(mut g) => {
                    let usable_end = *g.track().t.last().expect("two samples");
                    let origin = *self.origin.get_or_insert(g.origin());
                    let mut posed_to = None;
                    while let Some(&(_, hi, _)) = self.pending.front() {
                        if hi + off > usable_end && !end {
                            break;
                        }
                        let (block, hi, rx) = self.pending.pop_front().expect("front");
                        let mut out = g.process(&block).map_err(|e| step("georef", e))?;
                        let rest = g.finish().map_err(|e| step("georef", e))?;
                        if !rest.is_empty() {
                            pointcloud::io::columns::append(&mut out, rest);
                        }
                        out.set_origin(origin);
                        self.posed += out.len() as u64;
                        posed_to = Some(hi.min(usable_end - off));
                        let at = g.track().position_at(hi.min(usable_end - off) + off, 0.0);
                        self.posed_block(out, rx, at);
                    }
                    if let Some(t) = posed_to
                        && let Some(p) = g.track().position_at(t + off, 0.0)
                    {
                        let sp = *self.start_pos.get_or_insert(p);
                        if self.axis.is_none()
                            && ((p[0] - sp[0]).powi(2) + (p[1] - sp[1]).powi(2)).sqrt()
                                >= self.live.axis_baseline_m
                        {
                            self.fix_axis(origin, g.attitude().bearing_deg())?;
                        }
                        if let Some(a) = &self.axis {
                            self.platform_s = self.platform_s.max(a.s(p[0], p[1]));
                        }
                    }
                }
                Err(georef::Error::NoOverlap { .. }) => {
                    // The track has not reached the points yet, or never will: points before
                    // its start are dropped (as offline) once it has passed them.
                    let first_fix = self.current_track(Path::new("")).map(|(t, _)| t.t[0] - off);
                    while let Some(&(_, hi, _)) = self.pending.front() {
                        if first_fix.is_some_and(|f| hi < f) || end {
                            self.pending.pop_front();
                        } else {
                            break;
                        }
                    }
                }
                Err(e) => return Err(step("georef", e)),
            }
        }
        if end && self.axis.is_none() && !self.unassigned.is_empty() {
            // A pass shorter than the baseline: fix the axis with what there is.
            if let Some((track, report)) = self.current_track(Path::new("gnss (live)"))
                && let Some(start) = self.lidar_start
            {
                let span = georef::time::Span {
                    start,
                    end: start + 1.0,
                };
                if let Ok(g) = Georeferencer::new(track, report, span, &self.georef) {
                    let origin = self.origin.unwrap_or(g.origin());
                    self.fix_axis(origin, g.attitude().bearing_deg())?;
                }
            }
        }
        self.report_passed(end, on)
    }

    fn fix_axis(&mut self, origin: [f64; 3], bearing_deg: f64) -> Result<()> {
        let axis = RowAxis::from_bearing([origin[0], origin[1]], bearing_deg);
        self.axis = Some(axis);
        match &mut self.cut {
            Cut::File(p, b @ None) => {
                *b = Some(read_boundaries(p, &axis).map_err(|e| step("split", e))?);
            }
            Cut::Auto(t @ None) => *t = Some(OnlineTrunks::new(&self.georef.split, origin[2])),
            _ => {}
        }
        for (c, rx, at) in std::mem::take(&mut self.unassigned) {
            self.assign(c, rx, at);
        }
        Ok(())
    }

    /// A posed block: counted into the histogram, held (the points at or above the loosest
    /// threshold) until its trees are passed.
    fn posed_block(&mut self, out: PointCloud, received: f64, at: Option<[f64; 3]>) {
        if out.is_empty() {
            return;
        }
        if self.axis.is_none() {
            self.unassigned.push((out, received, at));
            return;
        }
        self.assign(out, received, at);
    }

    /// `at`: the antenna when the block's last point was taken.
    fn assign(&mut self, out: PointCloud, received: f64, at: Option<[f64; 3]>) {
        let axis = self.axis.expect("fixed");
        let s = axis.s_of(&out);
        let ps = at.map(|p| axis.s(p[0], p[1]));
        if let Cut::Auto(Some(t)) = &mut self.cut {
            let z: Vec<f64> = out
                .xyz
                .iter()
                .map(|p| f64::from(p[2]) + out.origin[2])
                .collect();
            t.add(&s, &z);
        }
        for &si in &s {
            let b = (si / SEEN_BIN_M).floor() as i64;
            let e = self.seen.entry(b).or_insert(received);
            *e = e.max(received);
        }
        let refl = out.reflectance.clone().unwrap_or_default();
        self.hist.add(&refl);
        let mask = reflectance_mask(&refl, &self.detect.reflectance.floor());
        if let Some(ps) = ps {
            for (&k, &si) in mask.iter().zip(&s) {
                if k && ps - si > 0.0 {
                    let b = (((ps - si) / REACH_BIN_M) as usize).min(REACH_BINS - 1);
                    if self.reach_hist.len() <= b {
                        self.reach_hist.resize(b + 1, 0);
                    }
                    self.reach_hist[b] += 1;
                }
            }
            self.reach = reach_quantile(&self.reach_hist, self.live.reach_quantile);
        }
        let mut keep = mask;
        if let Some(d) = self.done_to {
            for (k, &si) in keep.iter_mut().zip(&s) {
                if *k && si < d {
                    *k = false;
                    self.late += 1;
                }
            }
        }
        let cloud = out.filter(&keep);
        if cloud.is_empty() {
            return;
        }
        let s: Vec<f64> = s
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(s, _)| *s)
            .collect();
        self.held_points += cloud.len() as u64;
        self.held_max = self.held_max.max(self.held_points);
        self.held.push(Held { cloud, s });
    }

    /// The boundaries final so far (all of them at the end).
    fn boundaries(&mut self, end: bool) -> Vec<f64> {
        let margin = self.reach + self.live.pass_margin_m;
        let ps = self.platform_s;
        match &mut self.cut {
            Cut::File(_, Some(b)) => b.clone(),
            Cut::File(_, None) | Cut::Auto(None) => vec![],
            Cut::Auto(Some(t)) => {
                let spacing = t.cfg.min_tree_spacing_m;
                if end {
                    boundaries_around(&t.all(), spacing)
                } else {
                    let c = t.confirm(ps, margin).to_vec();
                    let mut b = boundaries_around(&c, spacing);
                    // The last boundary waits for the next trunk.
                    b.pop();
                    if c.len() < 2 {
                        b.clear();
                    }
                    b
                }
            }
        }
    }

    fn report_passed(&mut self, end: bool, on: &mut dyn FnMut(Event)) -> Result<()> {
        let b = self.boundaries(end);
        let margin = self.reach + self.live.pass_margin_m;
        for i in 0..b.len().saturating_sub(1) {
            let (lo, hi) = (b[i], b[i + 1]);
            if self.done_to.is_some_and(|d| hi <= d + 1e-9) {
                continue;
            }
            if !end && self.platform_s < hi + margin {
                break;
            }
            let lo = self.done_to.map_or(lo, |d| d.max(lo));
            self.emit(lo, hi, on)?;
        }
        if !end && self.platform_s.is_finite() {
            let behind = self.platform_s - self.live.max_tree_length_m;
            let mut dropped = 0u64;
            for h in &mut self.held {
                if h.s.iter().any(|&s| s < behind) {
                    let keep: Vec<bool> = h.s.iter().map(|&s| s >= behind).collect();
                    dropped += keep.iter().filter(|&&k| !k).count() as u64;
                    h.cloud = h.cloud.filter(&keep);
                    h.s.retain(|&s| s >= behind);
                }
            }
            if dropped > 0 {
                self.held.retain(|h| !h.s.is_empty());
                self.held_points -= dropped;
                self.dropped += dropped;
            }
            let cut = (behind / SEEN_BIN_M).floor() as i64;
            if self.seen.first_key_value().is_some_and(|(&k, _)| k < cut) {
                self.seen = self.seen.split_off(&cut);
            }
        }
        Ok(())
    }

    /// Detects on the held points in [lo, hi) and reports the tree; frees every point below
    /// `hi`.
    fn emit(&mut self, lo: f64, hi: f64, on: &mut dyn FnMut(Event)) -> Result<()> {
        let mut parts = Vec::new();
        let mut rest = Vec::new();
        for h in std::mem::take(&mut self.held) {
            let inside: Vec<bool> = h.s.iter().map(|&s| s >= lo && s < hi).collect();
            let after: Vec<bool> = h.s.iter().map(|&s| s >= hi).collect();
            if inside.iter().any(|&k| k) {
                parts.push(h.cloud.filter(&inside));
            }
            let n_after = after.iter().filter(|&&k| k).count();
            if n_after == h.s.len() {
                rest.push(h);
            } else if n_after > 0 {
                let s = h.s.iter().copied().filter(|&s| s >= hi).collect();
                rest.push(Held {
                    cloud: h.cloud.filter(&after),
                    s,
                });
            }
        }
        self.held = rest;
        self.held_points = self.held.iter().map(|h| h.s.len() as u64).sum();
        let mut cloud = PointCloud::default();
        for p in parts {
            if cloud.is_empty() {
                cloud = p;
            } else {
                pointcloud::io::columns::append(&mut cloud, p);
            }
        }
        let n = cloud.len() as u64;
        let detections = if cloud.is_empty() {
            0
        } else {
            match cluster::pipeline::detect_with_histogram(
                &cloud,
                &self.detect,
                None,
                Some(&self.hist),
            ) {
                Ok(o) => o.detections.len(),
                Err(e) => {
                    self.warnings.push(format!(
                        "tree {}: online detection failed: {e}",
                        self.trees.len() + 1
                    ));
                    0
                }
            }
        };
        let (blo, bhi) = (
            (lo / SEEN_BIN_M).floor() as i64,
            (hi / SEEN_BIN_M).floor() as i64,
        );
        let last_rx = self
            .seen
            .range(blo..=bhi)
            .map(|(_, &t)| t)
            .fold(f64::NEG_INFINITY, f64::max);
        // Keep the bin of `hi`: the next tree starts in it.
        self.seen = self.seen.split_off(&bhi);
        self.total += detections;
        let line = TreeLine {
            event: "tree".into(),
            tree: self.trees.len() + 1,
            detections,
            total: self.total,
            latency_s: if last_rx.is_finite() {
                (unix_now() - last_rx).max(0.0)
            } else {
                0.0
            },
            s_m: [lo, hi],
            points_held: n,
        };
        self.done_to = Some(hi);
        on(Event::Tree(&line));
        self.trees.push(line);
        Ok(())
    }
}

fn flush_nmea(w: &mut BufWriter<File>, path: &Path) -> Result<()> {
    w.flush().map_err(|e| Error::io(path, e))
}

/// Receives until idle or `stop`, reporting trees as they are passed, then writes the offline
/// outputs (see the module docs).
pub fn run(
    opts: &LiveOptions,
    stop: Arc<AtomicBool>,
    on: &mut dyn FnMut(Event),
) -> Result<LiveSummary> {
    opts.live.validate()?;
    opts.listen.validate().map_err(|e| step("listen", e))?;
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| Error::io(&opts.out_dir, e))?;
    let capture = opts.out_dir.join("capture.pcap");
    let nmea_path = opts.out_dir.join("gnss.nmea");
    let cloud_path = opts.out_dir.join("cloud.las");
    let det_path = opts.out_dir.join("detections.json");
    let pcap_file = File::create(&capture).map_err(|e| Error::io(&capture, e))?;
    let pcap = PcapWriter::new(BufWriter::with_capacity(1 << 20, pcap_file))
        .map_err(|e| Error::io(&capture, e))?;

    let (mut receiver, track, gnss_path) = match &opts.gnss {
        NmeaInput::File(p) => (None, TrackFeed::File(p.clone(), None), p.clone()),
        input => {
            let r = NmeaReceiver::bind(input).map_err(|e| step("gnss", e))?;
            let o = OnlineNmea::new(&opts.georef.gnss, opts.live.track_window_s)
                .map_err(|e| step("gnss", e))?;
            (Some(r), TrackFeed::Online(Box::new(o)), nmea_path.clone())
        }
    };
    let mut nmea_out = match receiver {
        Some(_) => Some(BufWriter::new(
            File::create(&nmea_path).map_err(|e| Error::io(&nmea_path, e))?,
        )),
        None => None,
    };
    let mut nmea_file_sentences = 0u64;
    if let NmeaInput::File(p) = &opts.gnss {
        // The file's NMEA sentences are counted (other formats have none).
        if let Ok(text) = std::fs::read_to_string(p) {
            nmea_file_sentences = text.lines().filter(|l| l.contains('$')).count() as u64;
        }
    }

    let (src, handle) = UdpSource::bind(opts.lidar, opts.position, &opts.listen, stop)
        .map_err(|e| step("listen", e))?;
    on(Event::Listening {
        lidar: handle.data_addr,
        position: handle.position_addr,
        gnss: receiver.as_ref().map(|r| r.local_addr),
    });
    let state = Arc::new(Mutex::new(SpoolState::default()));
    let feed = SpoolFeed {
        inner: src,
        pcap,
        path: capture.clone(),
        ports: (opts.decode.data_port, opts.decode.position_port),
        flushed: Instant::now(),
        every: Duration::from_secs_f64(opts.live.flush_interval_s),
        state: state.clone(),
    };
    let name = PathBuf::from(format!("udp://{}", handle.data_addr));
    let source = PacketSource::from_feed(Box::new(feed), &name);
    let mut scans: Scans<_, PointColumns> =
        Scans::with_buffer(source, &opts.decode).map_err(|e| step("decode", e))?;
    let mut online = Online::new(opts, track);
    let mut last_flush = Instant::now();
    let flush_every = Duration::from_secs_f64(opts.live.flush_interval_s);
    let mut sentences = 0u64;
    let mut past_hour: Vec<(PointCloud, f64)> = Vec::new();
    let mut take_sentences = |online: &mut Online,
                              batch: Vec<Sentence>,
                              out: &mut Option<BufWriter<File>>|
     -> Result<()> {
        for s in &batch {
            if let Some(w) = out.as_mut() {
                w.write_all(s.text.as_bytes())
                    .and_then(|()| w.write_all(b"\n"))
                    .map_err(|e| Error::io(&nmea_path, e))?;
            }
            online.sentence(s);
        }
        sentences += batch.len() as u64;
        Ok(())
    };
    while let Some(scan) = scans.next() {
        let scan = scan.map_err(|e| step("decode", e))?;
        let received = state.lock().map(|s| s.last_data[0]).unwrap_or(f64::NAN);
        if let Some(e) = state.lock().ok().and_then(|s| s.error.clone()) {
            return Err(step("spool", e));
        }
        let mut b = pcap_velodyne::CloudBuilder::default();
        let mut pts = scan.points;
        b.push_columns(&mut pts);
        let cloud = b.finish();
        past_hour.push((cloud, received));
        let summary = scans.summary();
        if summary.hour_start_unix_s.is_some() {
            for (mut c, rx) in past_hour.drain(..) {
                pcap_velodyne::to_unix_utc(&mut c, &summary).map_err(|e| step("decode", e))?;
                online.points(c, rx)?;
            }
        }
        if let Some(r) = receiver.as_mut() {
            let batch = r.drain();
            take_sentences(&mut online, batch, &mut nmea_out)?;
        }
        online.step(false, on)?;
        if last_flush.elapsed() >= flush_every {
            last_flush = Instant::now();
            if let Some(w) = nmea_out.as_mut() {
                flush_nmea(w, &nmea_path)?;
            }
        }
    }
    let decode_summary = scans.summary();
    drop(scans);
    if let Some(e) = state.lock().ok().and_then(|s| s.error.clone()) {
        return Err(step("spool", e));
    }
    let report = handle.report().unwrap_or_default();
    on(Event::Stopped(&report.stopped_by));
    for (mut c, rx) in past_hour.drain(..) {
        pcap_velodyne::to_unix_utc(&mut c, &decode_summary).map_err(|e| step("decode", e))?;
        online.points(c, rx)?;
    }
    let nmea_counts = match receiver.as_mut() {
        Some(r) => {
            let batch = r.stop();
            take_sentences(&mut online, batch, &mut nmea_out)?;
            Some(r.counts())
        }
        None => None,
    };
    if let Some(mut w) = nmea_out.take() {
        flush_nmea(&mut w, &nmea_path)?;
        w.get_ref()
            .sync_data()
            .map_err(|e| Error::io(&nmea_path, e))?;
    }
    online.step(true, on)?;

    on(Event::Progress("georeferencing the spooled capture"));
    let (georef_report, decode_final) = georef_capture(
        &capture,
        &gnss_path,
        &opts.decode,
        &opts.georef,
        opts.split.clone(),
        &opts.write,
        &cloud_path,
        &mut |m| on(Event::Progress(m)),
    )?;
    on(Event::Progress("detecting"));
    let detections = detect_cloud(&cloud_path, &opts.detect, &det_path)?;
    let mut warnings = online.warnings.clone();
    for w in decode_final.warnings.iter().chain(&decode_summary.warnings) {
        if !warnings.contains(w) {
            warnings.push(w.clone());
        }
    }
    let georef = georef_report.summaries[0].clone();
    warnings.extend(georef.warnings.iter().cloned());
    let lat: Vec<f64> = online.trees.iter().map(|t| t.latency_s).collect();
    let nmea_track = match &online.track {
        TrackFeed::Online(o) => o.counts().clone(),
        TrackFeed::File(..) => OnlineCounts::default(),
    };
    Ok(LiveSummary {
        command: "live".into(),
        trees: online.trees.len(),
        detections,
        online_detections: online.total,
        tree_lines: online.trees.clone(),
        packets: PacketCounts {
            data: report.data.clone(),
            position: report.position.clone(),
        },
        nmea_sentences: if receiver.is_some() {
            sentences
        } else {
            nmea_file_sentences
        },
        nmea: nmea_counts,
        nmea_track,
        latency_s_max: lat.iter().copied().reduce(f64::max),
        latency_s_mean: (!lat.is_empty()).then(|| lat.iter().sum::<f64>() / lat.len() as f64),
        late_points: online.late,
        points_posed: online.posed,
        points_dropped: online.dropped,
        points_held_max: online.held_max,
        reach_m: online.reach,
        listen: report,
        georef,
        cloud_points: georef_report.output_points,
        outputs: LiveOutputs {
            capture,
            gnss: gnss_path,
            cloud: cloud_path,
            detections: det_path,
        },
        warnings,
    })
}

/// `fruitcloud georef --lidar CAPTURE --gnss GNSS [--split-trees …] -o OUTPUT` for one capture:
/// the library calls that command makes (scan, track, prepared pass, streamed write).
#[allow(clippy::too_many_arguments)]
pub fn georef_capture(
    capture: &Path,
    gnss: &Path,
    decode: &DecodeConfig,
    cfg: &GeorefConfig,
    split: Option<TreeSplit>,
    write: &WriteOptions,
    output: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<(georef::StreamReport, pcap_velodyne::DecodeSummary)> {
    let mut source = crate::capture::CaptureSource {
        path: capture.to_path_buf(),
        cfg: decode.clone(),
        block_points: cfg.stream_chunk_points,
        summary: None,
    };
    let scan = source.scan().map_err(|e| step("georef", e))?;
    let (track, report) =
        georef::load_track(gnss, &cfg.gnss, scan.span.start).map_err(|e| step("georef", e))?;
    let g = Georeferencer::new(track, report, scan.span, cfg).map_err(|e| step("georef", e))?;
    let decode_summary = source.summary.clone().unwrap_or_default();
    let mut passes = vec![Pass {
        source: &mut source,
        georef: g,
        input_points: scan.points,
    }];
    let opts = StreamOptions {
        output: output.to_path_buf(),
        format: None,
        write: write.clone(),
        split,
    };
    let r = georef::georeference_to_file(&mut passes, &opts, progress)
        .map_err(|e| step("georef", e))?;
    Ok((r, decode_summary))
}

/// `fruitcloud detect CLOUD --no-cloud -o DETECTIONS.json`: streamed prefilter, detection,
/// detections written (JSON). Returns their count.
pub fn detect_cloud(cloud: &Path, cfg: &DetectConfig, output: &Path) -> Result<usize> {
    let paths = [cloud.to_path_buf()];
    let pre = cluster::stream::prefilter(
        &paths,
        &cfg.reflectance,
        cluster::stream::CHUNK_POINTS,
        |_| {},
    )
    .map_err(|e| step("detect", e))?;
    let out =
        cluster::stream::detect_prefiltered(&pre, cfg, None).map_err(|e| step("detect", e))?;
    pointcloud::detection::write_json(output, &out.detections)?;
    Ok(out.detections.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reach_is_a_quantile_of_the_points_seen_behind() {
        // 999 points 0.50-0.51 m behind, one 3 m behind.
        let mut h = vec![0u64; 301];
        h[50] = 999;
        h[300] = 1;
        assert!((reach_quantile(&h, 0.999) - 0.51).abs() < 1e-9);
        assert!((reach_quantile(&h, 1.0) - 3.01).abs() < 1e-9);
        assert_eq!(reach_quantile(&[], 0.999), 0.0);
        let bad = LiveConfig {
            reach_quantile: 0.0,
            ..LiveConfig::default()
        };
        assert!(bad.validate().is_err());
    }

    /// A profile of trunks at s = 1, 2.2, 3.3 m (points in the trunk band) over a ground at
    /// z = 0, with canopy above; the platform drives along s.
    fn feed(t: &mut OnlineTrunks, from: f64, to: f64) {
        let trunks = [1.0, 2.2, 3.3];
        let (mut s, mut z) = (Vec::new(), Vec::new());
        let mut x = from;
        while x < to {
            s.push(x);
            z.push(0.0);
            s.push(x);
            z.push(1.5);
            for &tr in &trunks {
                if (x - tr).abs() < 0.06 {
                    for k in 0..10 {
                        s.push(x);
                        z.push(0.25 + f64::from(k) * 0.03);
                    }
                }
            }
            x += 0.01;
        }
        t.add(&s, &z);
    }

    #[test]
    fn online_trunks_are_confirmed_once_passed_and_match_the_whole_row() {
        let cfg = SplitConfig::default();
        let mut t = OnlineTrunks::new(&cfg, 0.0);
        feed(&mut t, 0.0, 1.8);
        // The platform at 1.8 m: the trunk at 1 m is not yet spacing + margin behind.
        assert!(t.confirm(1.8, 0.5).is_empty());
        feed(&mut t, 1.8, 2.3);
        let c = t.confirm(2.3, 0.5).to_vec();
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0] - 1.0).abs() < 0.06, "{c:?}");
        feed(&mut t, 2.3, 4.2);
        let c = t.confirm(4.2, 0.5).to_vec();
        assert_eq!(c.len(), 2, "{c:?}");
        assert!((c[1] - 2.2).abs() < 0.06, "{c:?}");
        // The window was trimmed behind the confirmed trunks.
        assert!(t.bins.len() < 60, "{} bins", t.bins.len());
        feed(&mut t, 4.2, 4.5);
        // At the end every trunk, as the whole-row rule finds them.
        let all = t.all();
        assert_eq!(all.len(), 3, "{all:?}");
        assert!((all[2] - 3.3).abs() < 0.06, "{all:?}");
        let mut pts = Vec::new();
        let mut whole = OnlineTrunks::new(&cfg, 0.0);
        feed(&mut whole, 0.0, 4.5);
        pts.extend(whole.all());
        for (a, b) in all.iter().zip(&pts) {
            assert!((a - b).abs() < 1e-9, "{all:?} {pts:?}");
        }
    }

    #[test]
    fn live_config_rejects_bad_values() {
        assert!(LiveConfig::default().validate().is_ok());
        let c = LiveConfig {
            track_window_s: 0.0,
            ..Default::default()
        };
        assert!(c.validate().is_err());
        let c = LiveConfig {
            pass_margin_m: f64::NAN,
            ..Default::default()
        };
        assert!(c.validate().is_err());
    }
}
