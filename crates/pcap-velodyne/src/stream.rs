//! The streaming decoder: packets → points (with frame ids) → scans, with bounded memory
//! (one scan plus a 16-packet look-ahead for model detection), whatever the file size.
//!
//! [`StreamDecoder`] takes packets one at a time (from any source) and appends points;
//! [`Scans`] drives it from a [`PacketSource`] and yields one [`Scan`] per rotation;
//! [`Points`] flattens that. [`crate::decode_file`] is built on [`Scans`].
//!
//! ## Model detection
//! The product-id byte names the model, but real VLP-16s have shipped with 0x21 (the HDL-32E id).
//! The packet timing tells them apart: 12 blocks per packet last 12 × 110.592 = 1327.1 µs on a
//! VLP-16 (two 55.296 µs firing sequences per block), 12 × 46.08 = 553.0 µs on an HDL-32E and
//! 12 × 55.296 = 663.6 µs on a VLP-32C (halved in dual mode, where blocks come in pairs). The
//! median interval between the first 16 data packets is compared with each model's; when it
//! contradicts the byte the decoder warns and follows the timing, unless `model` is set.
//! The VLP-32A and VLP-32B share product id 0x23: without `model` the decoder warns and decodes
//! as the VLP-32B. The HDL-64E writes no product id: `model` must name it, and a calibration
//! file is required (an error otherwise).

use crate::calib::Calibration;
use crate::columns::{PointColumns, PointSink, ScanBuffer};
use crate::container::{Captured, PacketSource};
use crate::decode::{DecodeConfig, DecodeSummary, iso_utc};
use crate::error::{Error, Result};
use crate::packet::{DataPacket, PacketDecoder, Point, PointFilter};
use crate::position::{NmeaKind, PositionPacket, parse_nmea};
use crate::scan::{Scan, ScanBatcher};
use crate::types::*;
use std::collections::VecDeque;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Data packets looked at before choosing the model.
const DETECT_PACKETS: usize = 16;
/// Relative tolerance of the packet-interval match.
const TIMING_TOLERANCE: f64 = 0.05;
/// Capture-minus-sensor samples kept for the median.
const OFFSET_SAMPLES: usize = 4096;

/// Packet-clock unwrapping across hour rollovers.
#[derive(Debug, Clone, Default)]
struct Unwrap {
    last: Option<u32>,
    hour: u64,
    rollovers: u32,
}

impl Unwrap {
    /// Unwrapped µs past the first packet's hour.
    fn unwrap(&mut self, ts: u32) -> u64 {
        let half = (HOUR_US / 2) as i64;
        match self.last {
            None => {
                self.last = Some(ts);
                u64::from(ts)
            }
            Some(last) => {
                let d = i64::from(ts) - i64::from(last);
                if d < -half {
                    self.hour += HOUR_US;
                    self.rollovers += 1;
                    self.last = Some(ts);
                    self.hour + u64::from(ts)
                } else if d > half && self.hour >= HOUR_US {
                    // A late packet from before the rollover.
                    self.hour - HOUR_US + u64::from(ts)
                } else {
                    if d > 0 {
                        self.last = Some(ts);
                    }
                    self.hour + u64::from(ts)
                }
            }
        }
    }
}

/// The return mode of a packet of `model`: its byte, or on the HDL-64E (whose bytes 1204-1205
/// are status) dual when blocks 0 and 2 share their azimuth (velodyne_decoder 3.1's test).
fn packet_mode(model: Model, pkt: &DataPacket<'_>) -> Option<ReturnMode> {
    if model == Model::Hdl64eS1 {
        return Some(ReturnMode::Strongest);
    }
    if model.is_hdl64e() {
        return Some(if pkt.block_azimuth(0) == pkt.block_azimuth(2) {
            ReturnMode::Dual
        } else {
            ReturnMode::Strongest
        });
    }
    ReturnMode::from_byte(pkt.return_mode_byte())
}

/// A data packet waiting for model detection.
struct Pending {
    capture: f64,
    time_us: u64,
    bytes: Box<[u8; DATA_PACKET_BYTES]>,
}

/// Decodes packets one at a time (see the module docs).
pub struct StreamDecoder {
    cfg: DecodeConfig,
    calib_override: Option<Calibration>,
    decoder: Option<PacketDecoder>,
    batcher: ScanBatcher,
    pending: Vec<Pending>,
    unwrap: Unwrap,
    s: DecodeSummary,
    hour_fix: Option<(f64, &'static str)>,
    gga_tod: Option<(f64, f64, f64)>,
    offsets: Vec<f64>,
    warned_return: bool,
    last_data_us: Option<u64>,
    /// One packet's points, spread into the caller's sink in bulk.
    stage: Vec<Point>,
    /// Data packets per return mode (`ReturnMode as usize`), for `return_modes`.
    mode_packets: [u64; 3],
}

impl StreamDecoder {
    /// A decoder for `cfg`; `path` names the input in the summary.
    pub fn new(cfg: &DecodeConfig, path: &Path) -> Result<Self> {
        cfg.validate()?;
        let calib_override = match &cfg.calibration {
            Some(p) => Some(Calibration::from_path(p)?),
            None => None,
        };
        if let Some(m) = cfg.model.filter(|m| m.is_hdl64e()) {
            // Every HDL-64E has its own calibration (the nominal table is for the encoder).
            match &calib_override {
                None => {
                    return Err(Error::Config(format!(
                        "{m} needs the unit's calibration: set calibration (--calibration FILE, a VeloView XML or ROS / velodyne_decoder YAML)"
                    )));
                }
                Some(c) if c.lasers.len() != m.lasers() => {
                    return Err(Error::Config(format!(
                        "{m} has {} lasers, the calibration file {} has {}",
                        m.lasers(),
                        cfg.calibration.as_ref().expect("read").display(),
                        c.lasers.len()
                    )));
                }
                Some(_) => {}
            }
        }
        let s = DecodeSummary {
            file: path.display().to_string(),
            vertical_correction: cfg.vertical_correction,
            ..Default::default()
        };
        Ok(StreamDecoder {
            cfg: cfg.clone(),
            calib_override,
            decoder: None,
            batcher: ScanBatcher::new(cfg.cut_azimuth_deg),
            pending: Vec::new(),
            unwrap: Unwrap::default(),
            s,
            hour_fix: None,
            gga_tod: None,
            offsets: Vec::new(),
            warned_return: false,
            last_data_us: None,
            stage: Vec::with_capacity(BLOCKS_PER_PACKET * CHANNELS_PER_BLOCK),
            mode_packets: [0; 3],
        })
    }

    fn return_filter_bits(&self) -> u8 {
        match self.cfg.return_mode {
            None | Some(ReturnMode::Dual) => 0b1110,
            Some(ReturnMode::Strongest) => (1 << RETURN_STRONGEST) | (1 << RETURN_BOTH),
            Some(ReturnMode::Last) => (1 << RETURN_LAST) | (1 << RETURN_BOTH),
        }
    }

    /// Feeds one 1206-byte data packet; appends its points to `out`.
    pub fn push_data<S: PointSink>(
        &mut self,
        capture_unix_s: f64,
        payload: &[u8],
        out: &mut S,
    ) -> Result<()> {
        let Some(pkt) = DataPacket::new(payload) else {
            self.s.skipped.wrong_size += 1;
            return Ok(());
        };
        if (0..BLOCKS_PER_PACKET).all(|b| pkt.block_bank(b).is_none()) {
            self.s.skipped.all_blocks_corrupt += 1;
            return Ok(());
        }
        let t = self.unwrap.unwrap(pkt.timestamp_us());
        if self.last_data_us.is_some_and(|prev| t + 1_000_000 < prev) {
            self.s.skipped.time_jumps += 1;
        }
        self.last_data_us = Some(t);
        if capture_unix_s.is_finite() && self.offsets.len() < OFFSET_SAMPLES {
            self.offsets.push(capture_unix_s - t as f64 * 1e-6);
        }
        if self.s.product_id.is_none() {
            self.s.product_id = Some(format!("0x{:02x}", pkt.product_id()));
        }
        if self.decoder.is_none() {
            self.pending.push(Pending {
                capture: capture_unix_s,
                time_us: t,
                bytes: Box::new(*pkt.bytes()),
            });
            if self.pending.len() >= DETECT_PACKETS {
                self.detect_and_flush(out);
            }
            return Ok(());
        }
        self.decode_one(&pkt, t, out);
        Ok(())
    }

    fn decode_one<S: PointSink>(&mut self, pkt: &DataPacket<'_>, t_us: u64, out: &mut S) {
        let dec = self.decoder.as_mut().expect("decoder chosen");
        let mode = match packet_mode(dec.model(), pkt) {
            Some(m) => m,
            None => {
                self.s.skipped.unknown_return_mode += 1;
                ReturnMode::Strongest
            }
        };
        if self.s.return_mode != Some(mode) {
            self.s.return_mode = Some(mode);
        }
        // Counted per mode here, named in `summary` (no string per packet).
        self.mode_packets[mode as usize] += 1;
        if let Some(want) = self.cfg.return_mode
            && !self.warned_return
            && mode != ReturnMode::Dual
            && want != ReturnMode::Dual
            && want != mode
        {
            self.s.warnings.push(
                format!("the packets are {mode:?}-return; return mode {want:?} keeps none of their points")
                    .to_lowercase(),
            );
            self.warned_return = true;
        }
        self.s.data_packets += 1;
        self.stage.clear();
        let c = dec.decode_with(
            pkt,
            mode,
            t_us as f64,
            &mut self.batcher,
            &mut self.stage,
            S::POSITIONS,
        );
        out.push_points(&self.stage);
        self.s.corrupt_blocks += u64::from(c.corrupt_blocks);
        self.s.returns_filtered += u64::from(c.filtered);
    }

    fn detect_and_flush<S: PointSink>(&mut self, out: &mut S) {
        let pending = std::mem::take(&mut self.pending);
        let Some(first) = pending.first() else { return };
        let first_pkt = DataPacket::new(&first.bytes[..]).expect("1206 bytes");
        let mode = packet_mode(self.cfg.model.unwrap_or(Model::Vlp16), &first_pkt)
            .unwrap_or(ReturnMode::Strongest);
        let byte = first_pkt.product_id();
        let mut dts: Vec<f64> = pending
            .windows(2)
            .filter_map(|w| {
                let d = w[1].time_us as f64 - w[0].time_us as f64;
                (d > 0.0 && d < 5000.0).then_some(d)
            })
            .collect();
        dts.sort_by(f64::total_cmp);
        let observed = (!dts.is_empty()).then(|| dts[dts.len() / 2]);
        self.s.packet_interval_us = observed;
        let fits = |m: Model| {
            observed.is_none_or(|o| {
                ((o - m.packet_interval_us(mode)) / m.packet_interval_us(mode)).abs()
                    < TIMING_TOLERANCE
            })
        };
        let describe = |m: Model| format!("{} ({:.1} µs)", m.name(), m.packet_interval_us(mode));
        let claimed = Model::from_product_id(byte);
        let (model, source) = if let Some(m) = self.cfg.model {
            if !fits(m) {
                self.s.warnings.push(format!(
                    "packets arrive every {:.1} µs, which does not fit the requested model {}; following the override",
                    observed.unwrap_or(f64::NAN), describe(m)
                ));
            }
            (m, "override")
        } else {
            let by_timing = [Model::Vlp16, Model::Hdl32e, Model::Vlp32c]
                .into_iter()
                .find(|&m| fits(m));
            match (claimed, by_timing) {
                (None, _) if byte == PRODUCT_ID_VLP32AB => {
                    self.s.warnings.push(format!(
                        "product id 0x{byte:02x} is a VLP-32A or a VLP-32B (the packets do not say which); decoding as vlp32b (set the model to vlp32a or vlp32b)"
                    ));
                    (Model::Vlp32b, "default")
                }
                (Some(c), _) if fits(c) => (c, "product-id"),
                (Some(c), Some(t)) => {
                    self.s.warnings.push(format!(
                        "product id 0x{byte:02x} says {}, but packets arrive every {:.1} µs: that is {} timing, not {}; decoding as {} (set the model to override)",
                        c.name(), observed.unwrap_or(f64::NAN), describe(t), describe(c), t.name()
                    ));
                    (t, "timing")
                }
                (Some(c), None) => {
                    self.s.warnings.push(format!(
                        "packets arrive every {:.1} µs, which fits no model; decoding as {} from product id 0x{byte:02x}",
                        observed.unwrap_or(f64::NAN), describe(c)
                    ));
                    (c, "product-id")
                }
                (None, Some(t)) => {
                    self.s.warnings.push(format!(
                        "unknown product id 0x{byte:02x}; the packet timing fits {}",
                        describe(t)
                    ));
                    (t, "timing")
                }
                (None, None) => {
                    self.s.warnings.push(format!("unknown product id 0x{byte:02x} and timing; decoding as vlp16 (set the model)"));
                    (Model::Vlp16, "default")
                }
            }
        };
        let calib = match &self.calib_override {
            Some(c) => {
                if c.lasers.len() != model.lasers() {
                    self.s.warnings.push(format!("the calibration file has {} lasers, {} has {}; using the shipped calibration", c.lasers.len(), model.name(), model.lasers()));
                    Calibration::for_model(model)
                } else {
                    c.clone()
                }
            }
            None => Calibration::for_model(model),
        };
        let filter = PointFilter {
            min_range_m: self.cfg.min_range_m,
            max_range_m: self.cfg.max_range_m,
            azimuth_window_deg: (self.cfg.min_azimuth_deg, self.cfg.max_azimuth_deg),
            return_types: self.return_filter_bits(),
        };
        let mut decoder = PacketDecoder::new(
            model,
            calib,
            self.cfg.vertical_correction,
            filter,
            self.cfg.azimuth_interpolation,
        );
        if model == Model::Vls128
            && let Some(o) = observed
        {
            // Firmware 5.1 fires a group every 8/3 µs: a packet every 160 µs, not 173.4 µs
            // (per firing sequence in dual mode: 53.3 µs, not 57.8 µs).
            let per_packet = if mode == ReturnMode::Dual { 3.0 * o } else { o };
            if per_packet > 153.0 && per_packet < 167.0 {
                decoder.set_vls128_group_us(VLS128_GROUP_US_OLD);
            }
        }
        self.decoder = Some(decoder);
        self.s.model = Some(model);
        self.s.model_source = Some(source.to_string());
        for p in &pending {
            let pkt = DataPacket::new(&p.bytes[..]).expect("1206 bytes");
            let _ = p.capture;
            self.decode_one(&pkt, p.time_us, out);
        }
    }

    /// Feeds one 512-byte position packet.
    pub fn push_position(&mut self, capture_unix_s: f64, payload: &[u8]) {
        let Some(p) = PositionPacket::parse(payload) else {
            self.s.skipped.wrong_size += 1;
            return;
        };
        self.s.position_packets += 1;
        let tau = self.unwrap.unwrap(p.timestamp_us) as f64 * 1e-6;
        match p.pps {
            Some(PpsStatus::Absent) => self.s.pps.absent += 1,
            Some(PpsStatus::Synchronizing) => self.s.pps.synchronizing += 1,
            Some(PpsStatus::Locked) => self.s.pps.locked += 1,
            Some(PpsStatus::Error) => self.s.pps.error += 1,
            None => self.s.pps.invalid += 1,
        }
        let Some(sentence) = p.nmea else { return };
        match parse_nmea(&sentence) {
            Ok(fix) => {
                self.s.nmea_sentences += 1;
                if self.s.nmea_first.is_none() {
                    self.s.nmea_first = Some(sentence.clone());
                    self.s.nmea_kind = Some(fix.kind);
                }
                if let (None, Some(la), Some(lo)) =
                    (self.s.nmea_lat_lon_deg, fix.lat_deg, fix.lon_deg)
                {
                    self.s.nmea_lat_lon_deg = Some([la, lo]);
                }
                match fix.kind {
                    NmeaKind::Rmc => {
                        let better = match self.hour_fix {
                            None => true,
                            Some((_, src)) => src != "nmea-rmc-valid" && fix.valid,
                        };
                        if better {
                            let t = fix.unix_time_s().expect("RMC has a date");
                            let h = ((t - tau) / 3600.0).round() * 3600.0;
                            self.hour_fix = Some((
                                h,
                                if fix.valid {
                                    "nmea-rmc-valid"
                                } else {
                                    "nmea-rmc"
                                },
                            ));
                        }
                    }
                    NmeaKind::Gga => {
                        if self.gga_tod.is_none() {
                            self.gga_tod = Some((fix.time_of_day_s, tau, capture_unix_s));
                        }
                    }
                }
            }
            Err(_) => self.s.nmea_invalid += 1,
        }
    }

    /// Flushes the look-ahead (short captures) into `out`.
    pub fn finish<S: PointSink>(&mut self, out: &mut S) {
        if self.decoder.is_none() && !self.pending.is_empty() {
            self.detect_and_flush(out);
        }
    }

    /// Records the range of points output (call for every point kept downstream).
    fn note_points<B: ScanBuffer>(&mut self, pts: &B) {
        let n = pts.point_count();
        if n == 0 {
            return;
        }
        self.s.points += n as u64;
        let (mut lo, mut hi) = self
            .s
            .time_range_past_hour_s
            .map_or((f64::INFINITY, f64::NEG_INFINITY), |[a, b]| (a, b));
        for i in 0..n {
            let t = pts.time_at(i);
            lo = lo.min(t);
            hi = hi.max(t);
        }
        self.s.time_range_past_hour_s = Some([lo, hi]);
    }

    /// The summary so far (complete after [`StreamDecoder::finish`]).
    pub fn summary(&self) -> DecodeSummary {
        let mut s = self.s.clone();
        for mode in [ReturnMode::Strongest, ReturnMode::Last, ReturnMode::Dual] {
            let n = self.mode_packets[mode as usize];
            if n > 0 {
                s.return_modes.insert(format!("{mode:?}").to_lowercase(), n);
            }
        }
        s.hour_rollovers = self.unwrap.rollovers;
        let mut offs = self.offsets.clone();
        offs.sort_by(f64::total_cmp);
        let med_capture_minus_tau = (!offs.is_empty()).then(|| offs[offs.len() / 2]);
        let hour = match (self.hour_fix, self.gga_tod) {
            (Some((h, _)), _) => Some((h, "nmea-rmc")),
            (None, Some((tod, tau, cap))) if cap.is_finite() => {
                // Date from the capture clock: the day that puts the GGA time nearest to it.
                let day = ((cap - tod) / 86400.0).round();
                let t = day * 86400.0 + tod;
                Some((((t - tau) / 3600.0).round() * 3600.0, "nmea-gga"))
            }
            _ => med_capture_minus_tau.map(|m| ((m / 3600.0).round() * 3600.0, "capture")),
        };
        if let Some((h, src)) = hour {
            s.hour_start_unix_s = Some(h);
            s.hour_source = Some(src.to_string());
            if let Some([a, b]) = s.time_range_past_hour_s {
                s.utc_start = Some(iso_utc(h + a));
                s.utc_end = Some(iso_utc(h + b));
            }
            s.capture_minus_sensor_s = med_capture_minus_tau.map(|m| m - h);
        }
        s.time_span_s = s.time_range_past_hour_s.map(|[a, b]| b - a);
        s.skipped_total = s.skipped.total();
        let p = &s.pps;
        if s.position_packets > 0 && p.locked < s.position_packets {
            s.warnings.push(format!(
                "PPS not locked in {} of {} position packets (absent {}, synchronizing {}, error {}, invalid {}): the sensor clock may not follow GNSS time, so point times can drift from UTC",
                s.position_packets - p.locked,
                s.position_packets,
                p.absent,
                p.synchronizing,
                p.error,
                p.invalid
            ));
        }
        s
    }
}

/// Scans (rotations) of a capture, streamed, each in a buffer `B` (`Vec<Point>` by default;
/// [`PointColumns`] with [`Scans::open_columns`] / [`Scans::with_buffer`], the fast path).
///
/// Points are decoded straight into the current scan's buffer (reserved to the size of the
/// previous scan, so it does not regrow); when a rotation ends inside a packet, the few points
/// after the cut move to the next scan's buffer. Memory: one scan plus the 16-packet look-ahead.
pub struct Scans<R, B = Vec<Point>> {
    source: PacketSource<R>,
    dec: StreamDecoder,
    buf: B,
    cur_frame: Option<u32>,
    last_scan_len: usize,
    ready: VecDeque<Scan<B>>,
    finished: bool,
    frames_seen: u64,
    frame_range: Option<[u32; 2]>,
    path: PathBuf,
    errored: bool,
    /// A scan is queued at a frame change once it holds this many points ([`Scans::gather`]).
    min_points: usize,
}

impl Scans<std::io::BufReader<std::fs::File>> {
    /// Opens a capture file (scans as `Vec<Point>`).
    pub fn open(path: &Path, cfg: &DecodeConfig) -> Result<Self> {
        Scans::open_with(path, cfg)
    }
}

impl Scans<std::io::BufReader<std::fs::File>, PointColumns> {
    /// Opens a capture file, scans as [`PointColumns`] (the fast path).
    pub fn open_columns(path: &Path, cfg: &DecodeConfig) -> Result<Self> {
        Scans::open_with(path, cfg)
    }
}

impl<B: ScanBuffer> Scans<std::io::BufReader<std::fs::File>, B> {
    /// Opens a capture file, scans in buffers `B`.
    pub fn open_with(path: &Path, cfg: &DecodeConfig) -> Result<Self> {
        cfg.validate()?;
        let source = PacketSource::open(path, cfg.data_port, cfg.position_port, &cfg.mcap_topic)?;
        Scans::with_buffer(source, cfg)
    }
}

impl<R: Read> Scans<R> {
    /// Scans from any packet source (scans as `Vec<Point>`).
    pub fn new(source: PacketSource<R>, cfg: &DecodeConfig) -> Result<Self> {
        Scans::with_buffer(source, cfg)
    }
}

impl<R: Read, B: ScanBuffer> Scans<R, B> {
    /// Scans from any packet source, in buffers `B`.
    pub fn with_buffer(source: PacketSource<R>, cfg: &DecodeConfig) -> Result<Self> {
        let path = source.path().to_path_buf();
        let dec = StreamDecoder::new(cfg, &path)?;
        let mut buf = B::default();
        buf.reserve_points(1 << 14);
        Ok(Scans {
            source,
            dec,
            buf,
            cur_frame: None,
            last_scan_len: 1 << 14,
            ready: VecDeque::new(),
            finished: false,
            frames_seen: 0,
            frame_range: None,
            path,
            errored: false,
            min_points: 0,
        })
    }

    /// Gathers consecutive rotations into each scan until it holds at least `min_points`
    /// points (the last scan may hold fewer), with room for `capacity` points reserved up
    /// front: the points are decoded straight into the buffer that is yielded, instead of one
    /// buffer per rotation appended to another. A scan's `frame` is then its first rotation;
    /// the rotations stay whole and in order, and the summary is that of [`Scans`] one
    /// rotation at a time. `usize::MAX` gathers the whole capture into one scan (memory: the
    /// capture's points, not one rotation).
    pub fn gather(mut self, min_points: usize, capacity: usize) -> Self {
        self.min_points = min_points;
        self.buf
            .reserve_points(capacity.saturating_sub(self.buf.point_count()));
        self.last_scan_len = self.last_scan_len.max(capacity);
        self
    }

    /// Bytes of the input consumed so far (for progress bars).
    pub fn bytes_read(&self) -> u64 {
        self.source.offset()
    }

    /// The summary so far (complete once the iterator has returned `None`).
    pub fn summary(&self) -> DecodeSummary {
        let mut s = self.dec.summary();
        s.container = Some(self.source.kind());
        s.records = self.source.records;
        let k = &self.source.skips;
        let t = &mut s.skipped;
        t.not_ipv4 += k.not_ipv4;
        t.not_udp += k.not_udp;
        t.ip_fragments += k.ip_fragments;
        t.bad_headers += k.bad_headers;
        t.truncated_by_snaplen += k.truncated_by_snaplen;
        t.other_ports += k.other_ports;
        t.wrong_size += k.wrong_size;
        t.truncated_final_record += k.truncated_final_record;
        s.skipped_total = s.skipped.total();
        s.truncated_at_offset = self.source.truncated_at;
        s.frames = self.frames_seen;
        s.frame_range = self.frame_range;
        if let Some((n, other)) = self.source.mcap_messages() {
            s.mcap_messages = Some(n);
            s.mcap_other_topics = other.clone();
        }
        s
    }

    /// Queues the finished scan held in `buf[..at]` (whole rotations); `buf` keeps the rest.
    fn emit(&mut self, at: usize) {
        if self.cur_frame.is_none() || at == 0 {
            return;
        }
        let tail = if self.finished && at == self.buf.point_count() {
            B::default() // the last scan: no room for a next one
        } else {
            self.buf
                .split_tail(at, self.last_scan_len + self.last_scan_len / 8)
        };
        let done = std::mem::replace(&mut self.buf, tail);
        self.last_scan_len = done.point_count();
        self.dec.note_points(&done);
        // Frames never decrease: the rotations of the scan are its runs of equal frames.
        let (first, last) = (done.frame_at(0), done.frame_at(at - 1));
        self.frames_seen += if first == last { 1 } else { done.frame_runs() };
        self.frame_range = Some(match self.frame_range {
            None => [first, last],
            Some([a, _]) => [a, last],
        });
        self.ready.push_back(Scan {
            frame: first,
            points: done,
        });
    }

    /// Cuts the points appended from `before` on into frames: a change of frame queues the scan
    /// before it; frames before the window are dropped, the first frame past it ends the stream.
    fn absorb(&mut self, before: usize) {
        let window = self.dec.cfg.frames;
        let mut i = before;
        while i < self.buf.point_count() {
            let len = self.buf.point_count();
            let f = self.buf.frame_at(i);
            // Frames never decrease: the run of `f` ends at the first other frame.
            let mut end = if self.buf.frame_at(len - 1) == f {
                len
            } else {
                (i + 1..len)
                    .find(|&k| self.buf.frame_at(k) != f)
                    .unwrap_or(len)
            };
            let mut start = i;
            if self.cur_frame != Some(f) {
                // `buf[..start]` is the whole previous rotation (or rotations, gathered).
                if start > 0 && start >= self.min_points {
                    self.emit(start);
                    end -= start;
                    start = 0;
                }
                self.cur_frame = Some(f);
            }
            if let Some([a, b]) = window {
                if f >= b {
                    self.buf.truncate_points(start);
                    self.finished = true;
                    return;
                }
                if f < a {
                    // Everything before `end` is of frame `f`.
                    self.buf.drain_front(end);
                    i = 0;
                    continue;
                }
            }
            i = end;
        }
    }
}

impl<R: Read, B: ScanBuffer> Iterator for Scans<R, B> {
    type Item = Result<Scan<B>>;

    fn next(&mut self) -> Option<Result<Scan<B>>> {
        loop {
            if let Some(s) = self.ready.pop_front() {
                return Some(Ok(s));
            }
            if self.errored {
                return None;
            }
            if self.finished {
                let n = self.buf.point_count();
                if n > 0 {
                    self.emit(n);
                    continue;
                }
                return None;
            }
            match self.source.next_packet() {
                Err(e) => {
                    self.errored = true;
                    return Some(Err(e));
                }
                Ok(None) => {
                    let before = self.buf.point_count();
                    self.dec.finish(&mut self.buf);
                    self.absorb(before);
                    self.finished = true;
                    if self.dec.s.data_packets == 0 {
                        self.errored = true;
                        let s = self.summary();
                        let hint = if self.source.data_sized_on_other_ports > 0 {
                            format!(
                                "; {} UDP payloads of 1206 bytes arrived on other ports (set the data port)",
                                self.source.data_sized_on_other_ports
                            )
                        } else {
                            String::new()
                        };
                        return Some(Err(Error::NoData {
                            path: self.path.clone(),
                            what: format!(
                                "no Velodyne data packet (1206-byte UDP payload on port {} with valid blocks) in {} records; skipped: {}{hint}",
                                self.dec.cfg.data_port,
                                s.records,
                                serde_json::to_string(&s.skipped).unwrap_or_default()
                            ),
                        }));
                    }
                }
                Ok(Some(Captured::Data {
                    capture_unix_s,
                    payload,
                })) => {
                    let before = self.buf.point_count();
                    if let Err(e) = self.dec.push_data(capture_unix_s, payload, &mut self.buf) {
                        self.errored = true;
                        return Some(Err(e));
                    }
                    if self.buf.point_count() > before {
                        self.absorb(before);
                    }
                }
                Ok(Some(Captured::Position {
                    capture_unix_s,
                    payload,
                })) => {
                    self.dec.push_position(capture_unix_s, payload);
                }
            }
        }
    }
}

/// Points of a capture, streamed (flattens [`Scans`]).
pub struct Points<R> {
    scans: Scans<R>,
    cur: std::vec::IntoIter<Point>,
}

impl Points<std::io::BufReader<std::fs::File>> {
    /// Opens a capture file.
    pub fn open(path: &Path, cfg: &DecodeConfig) -> Result<Self> {
        Ok(Points {
            scans: Scans::open(path, cfg)?,
            cur: Vec::new().into_iter(),
        })
    }
}

impl<R: Read> Points<R> {
    /// The summary so far (complete once the iterator has returned `None`).
    pub fn summary(&self) -> DecodeSummary {
        self.scans.summary()
    }
}

impl<R: Read> Iterator for Points<R> {
    type Item = Result<Point>;

    fn next(&mut self) -> Option<Result<Point>> {
        loop {
            if let Some(p) = self.cur.next() {
                return Some(Ok(p));
            }
            match self.scans.next()? {
                Ok(s) => self.cur = s.points.into_iter(),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}
