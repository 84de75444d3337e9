//! The packet decoder: one 1206-byte data packet → timed points in the sensor frame.
//!
//! Per METHODS §1.1 and the manuals, for block slot `s` (the block index in single-return mode,
//! the block-pair index in dual mode) and channel `c` of a packet stamped `t0` [µs past the hour]:
//!
//! ```text
//! t = t0 + s · T_block + Δt(c)                 (T_block, Δt per model: types::Model)
//! p = origin(l, a) + r · dir(l, a)              (calib::Calibration::ray)
//! ```
//!
//! The firing azimuth `a` of channel `c` is interpolated from the block azimuth `A_s` [0.01°]
//! ([`AzimuthInterpolation`]):
//! - `packet-rate` (default): `a = round(A_s + ρ · Δt(c))` with the packet's mean rotation rate
//!   `ρ = (A_last − A_first) / (t_last − t_first)` (wrapped at 36000), rounded to whole 0.01° —
//!   velodyne_decoder 3's rule, evaluated in the same f32 arithmetic so that the two decoders agree
//!   to the bit on azimuth. The mean rate smooths the ±0.01° jitter of the block azimuths; the
//!   rounding is the convention of ROS, VeloView and velodyne_decoder (at most 0.005°).
//! - `block-gap`: the manuals' formula `a = A_s + gap_s · Δt(c) / T_block`,
//!   `gap_s = A_{s+1} − A_s` (the previous slot's gap for the last slot), unrounded.
//!
//! VLP-16: `Δt(c) = ⌊c/16⌋·55.296 + (c mod 16)·2.304 µs`, `T_block = 110.592 µs`;
//! HDL-32E: `Δt(c) = c·1.152 µs`, `T_block = 46.08 µs`; VLP-32C: `Δt(c) = ⌊c/2⌋·2.304 µs`,
//! `T_block = 55.296 µs`. Dual return: blocks `2s` (last) and `2s+1` (strongest, or second
//! strongest when the last is also the strongest) share azimuth and firing times; a channel whose
//! two distances are equal gives one point flagged "both" (3).
//!
//! A block whose flag is not `FF EE` or whose azimuth is above 36000 is corrupt: it is skipped and
//! counted; the other blocks of the packet are decoded.
#![allow(clippy::needless_range_loop)] // block/slot indices mirror the packet layout

use crate::calib::Calibration;
use crate::columns::PointSink;
use crate::scan::ScanBatcher;
use crate::types::*;
use serde::{Deserialize, Serialize};

/// How firing azimuths are interpolated inside a block (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AzimuthInterpolation {
    /// The packet's mean rotation rate, azimuths rounded to 0.01° (velodyne_decoder 3).
    #[default]
    PacketRate,
    /// The gap to the next block, unrounded (the manuals' formula).
    BlockGap,
}

/// Firing time of channel `c` of block slot `s` after the packet stamp [s], as f32 computed the
/// way velodyne_decoder 3 tabulates it (used only for its azimuth arithmetic).
#[inline]
fn timing_f32(model: Model, s: usize, c: usize) -> f32 {
    let v = match model {
        Model::Vlp16 | Model::Vlp16HiRes => {
            55.296f64 * 1e-6 * (2 * s + c / 16) as f64 + 2.304f64 * 1e-6 * (c % 16) as f64
        }
        Model::Hdl32e => 46.080f64 * 1e-6 * s as f64 + 1.152f64 * 1e-6 * c as f64,
        Model::Vlp32c | Model::Vlp32a | Model::Vlp32b => {
            55.296f64 * 1e-6 * s as f64 + 2.304f64 * 1e-6 * (c / 2) as f64
        }
        // Block `s` of a single-return packet: sequence s / 4, bank s mod 4.
        Model::Vls128 => f64::from(vls128_time_f32(s / 4, 32 * (s % 4) + c)),
        Model::Hdl64eS2 | Model::Hdl64eS3 => f64::from(hdl64e_time_f32(model, s / 2, c)),
        // Not tabulated (the S1's timing is estimated per packet, see `decode_hdl64e_s1`).
        Model::Hdl64eS1 => s as f64 * HDL64E_S1_CYCLE_US * 1e-6,
    };
    v as f32
}

/// HDL-64E: firing time of channel `c` (either bank) of firing `k` after the packet stamp [s] as
/// f32, the way velodyne_decoder 3.1 tabulates it.
#[inline]
fn hdl64e_time_f32(model: Model, k: usize, c: usize) -> f32 {
    let (firing, group, stagger) = if model == Model::Hdl64eS3 {
        (
            HDL64E_S3_FIRING_US,
            HDL64E_S3_GROUP_US,
            HDL64E_S3_STAGGER_US,
        )
    } else {
        (
            HDL64E_S2_FIRING_US,
            HDL64E_S2_GROUP_US,
            HDL64E_S2_STAGGER_US,
        )
    };
    ((firing * k as f64 + group * (c / 4) as f64 + stagger[c % 4]) * 1e-6) as f32
}

/// VLS-128: firing time of laser `l` of sequence `seq` after the packet stamp [s] as f32, the way
/// velodyne_decoder 3.1 tabulates it (with the 2.89 µs firing group; its azimuth arithmetic).
#[inline]
fn vls128_time_f32(seq: usize, l: usize) -> f32 {
    let group = VLS128_GROUP_US * 1e-6;
    let sequence = VLS128_GROUPS_PER_SEQUENCE as f64 * group;
    (seq as f64 * sequence + vls128_group(l) as f64 * group
        - VLS128_STAMP_AFTER_FIRST_FIRING_US * 1e-6) as f32
}

/// Firing timings of a model, tabulated once: the f32 times of velodyne_decoder 3 (for its
/// azimuth arithmetic, bit for bit) and the f64 channel offsets of [`Model::channel_offset_us`].
struct Timing {
    /// `timing_f32(s, 0)` per slot.
    slot_f32: [f32; BLOCKS_PER_PACKET],
    /// `timing_f32(s, c) − timing_f32(s, 0)` per slot and channel.
    dt_f32: [[f32; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
    /// `model.channel_offset_us(c)` [µs].
    channel_us: [f64; CHANNELS_PER_BLOCK],
    /// `model.laser_of_channel(c)`.
    laser: [u8; CHANNELS_PER_BLOCK],
}

fn timing(model: Model) -> &'static Timing {
    static TABLES: std::sync::OnceLock<Vec<Timing>> = std::sync::OnceLock::new();
    let tables = TABLES.get_or_init(|| {
        Model::ALL
            .iter()
            .map(|&m| {
                let mut t = Timing {
                    slot_f32: [0.0; BLOCKS_PER_PACKET],
                    dt_f32: [[0.0; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
                    channel_us: [0.0; CHANNELS_PER_BLOCK],
                    laser: [0; CHANNELS_PER_BLOCK],
                };
                for s in 0..BLOCKS_PER_PACKET {
                    t.slot_f32[s] = timing_f32(m, s, 0);
                    for c in 0..CHANNELS_PER_BLOCK {
                        t.dt_f32[s][c] = timing_f32(m, s, c) - t.slot_f32[s];
                    }
                }
                for c in 0..CHANNELS_PER_BLOCK {
                    t.channel_us[c] = m.channel_offset_us(c);
                    t.laser[c] = m.laser_of_channel(c) as u8;
                }
                t
            })
            .collect()
    });
    &tables[Model::ALL.iter().position(|&m| m == model).expect("in ALL")]
}

/// The packet-rate firing azimuths in whole 0.01° steps (`0..36000`) of every (slot, channel);
/// slots without a valid block are left 0 (see the module docs).
fn firing_steps(
    t: &Timing,
    step: usize,
    azimuth: &[u16; BLOCKS_PER_PACKET],
    ok: &[bool; BLOCKS_PER_PACKET],
    out: &mut [[u16; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
) {
    let n = BLOCKS_PER_PACKET / step;
    // The azimuth of a slot: its first valid block.
    let mut slot_az = [None; BLOCKS_PER_PACKET];
    for s in 0..n {
        let b = s * step;
        slot_az[s] = if ok[b] {
            Some(azimuth[b])
        } else if step == 2 && ok[b + 1] {
            Some(azimuth[b + 1])
        } else {
            None
        };
    }
    let first = (0..n).find(|&s| slot_az[s].is_some());
    let last = (0..n).rev().find(|&s| slot_az[s].is_some());
    let rate: f32 = match (first, last) {
        (Some(s0), Some(s1)) if s1 > s0 => {
            let a0 = i32::from(slot_az[s0].expect("valid"));
            let a1 = i32::from(slot_az[s1].expect("valid"));
            let diff = (a1 - a0 + 36000) % 36000;
            if diff > 500 * (s1 - s0) as i32 {
                0.0 // a glitch or a stopped head: no interpolation
            } else {
                diff as f32 / (t.slot_f32[s1] - t.slot_f32[s0])
            }
        }
        _ => 0.0,
    };
    for s in 0..n {
        let Some(a) = slot_az[s] else { continue };
        let a = f32::from(a);
        for c in 0..CHANNELS_PER_BLOCK {
            let f = (a + rate * t.dt_f32[s][c]) + 36000.0f32;
            // `f.round()` without the libm call: f ∈ [36000, 2^17) is positive and its ulp
            // (≤ 2^-7) divides 0.5, so `f + 0.5` is exact and truncation is round-half-up,
            // which equals round-half-away-from-zero for positive values.
            debug_assert!((32768.0..131072.0).contains(&f));
            let k = (f + 0.5f32) as i32;
            // `k % 36000` for k in [0, 144000), as compares and subtractions (vectorised).
            let k = k
                - 36000 * i32::from(k >= 36000)
                - 36000 * i32::from(k >= 72000)
                - 36000 * i32::from(k >= 108000);
            out[s][c] = k as u16;
        }
    }
}

/// The firing azimuths [°] in [0, 360) of every (slot, channel) of a packet with block azimuths
/// `azimuth` [0.01°] and validity `ok` (see the module docs). Slots are blocks in single-return
/// mode and block pairs in dual mode. Shared by the decoder and the encoder's users (the
/// simulator ray-casts at exactly these azimuths).
pub fn firing_azimuths(
    model: Model,
    mode: ReturnMode,
    azimuth: &[u16; BLOCKS_PER_PACKET],
    ok: &[bool; BLOCKS_PER_PACKET],
    interpolation: AzimuthInterpolation,
) -> [[f64; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET] {
    let step = if mode == ReturnMode::Dual { 2 } else { 1 };
    let n = BLOCKS_PER_PACKET / step;
    let mut out = [[0.0; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET];
    // The azimuth of a slot: its first valid block.
    let slot_az = |s: usize| -> Option<u16> {
        (0..step)
            .map(|k| s * step + k)
            .find(|&b| ok[b])
            .map(|b| azimuth[b])
    };
    match interpolation {
        AzimuthInterpolation::BlockGap => {
            let gaps = slot_gaps(azimuth, ok, step);
            for s in 0..n {
                let Some(a) = slot_az(s) else { continue };
                for c in 0..CHANNELS_PER_BLOCK {
                    out[s][c] = firing_azimuth_deg(model, a, gaps[s], c);
                }
            }
        }
        AzimuthInterpolation::PacketRate => {
            let mut steps = [[0u16; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET];
            firing_steps(timing(model), step, azimuth, ok, &mut steps);
            for s in 0..n {
                if slot_az(s).is_none() {
                    continue;
                }
                for c in 0..CHANNELS_PER_BLOCK {
                    out[s][c] = f64::from(steps[s][c]) * AZIMUTH_UNIT_DEG;
                }
            }
        }
    }
    out
}

/// A view of a 1206-byte data packet.
#[derive(Clone, Copy)]
pub struct DataPacket<'a>(&'a [u8; DATA_PACKET_BYTES]);

impl<'a> DataPacket<'a> {
    /// The view of `bytes` when it is exactly 1206 bytes long.
    pub fn new(bytes: &'a [u8]) -> Option<Self> {
        bytes.try_into().ok().map(DataPacket)
    }

    /// The raw bytes.
    pub fn bytes(&self) -> &'a [u8; DATA_PACKET_BYTES] {
        self.0
    }

    #[inline]
    fn u16_at(&self, o: usize) -> u16 {
        u16::from_le_bytes([self.0[o], self.0[o + 1]])
    }

    /// Timestamp [µs past the top of the hour].
    #[inline]
    pub fn timestamp_us(&self) -> u32 {
        let o = TIMESTAMP_OFFSET;
        u32::from_le_bytes([self.0[o], self.0[o + 1], self.0[o + 2], self.0[o + 3]])
    }

    /// The return-mode byte (0x37, 0x38, 0x39).
    #[inline]
    pub fn return_mode_byte(&self) -> u8 {
        self.0[RETURN_MODE_OFFSET]
    }

    /// The product-id byte.
    #[inline]
    pub fn product_id(&self) -> u8 {
        self.0[PRODUCT_ID_OFFSET]
    }

    /// The flag of block `b` (0xEEFF when valid).
    #[inline]
    pub fn block_flag(&self, b: usize) -> u16 {
        self.u16_at(b * BLOCK_BYTES)
    }

    /// The azimuth of block `b` [0.01°].
    #[inline]
    pub fn block_azimuth(&self, b: usize) -> u16 {
        self.u16_at(b * BLOCK_BYTES + 2)
    }

    /// True when block `b` has the flag `FF EE` and an azimuth ≤ 36000 (real sensors write
    /// 36000 for 0 now and then: VeloView's regression capture has one).
    #[inline]
    pub fn block_ok(&self, b: usize) -> bool {
        self.block_flag(b) == BLOCK_FLAG && self.block_azimuth(b) <= AZIMUTH_PER_TURN
    }

    /// The laser bank (0..4, [`BANK_FLAGS`]) of block `b` when its flag is a bank flag and its
    /// azimuth ≤ 36000; `None` for a corrupt block.
    #[inline]
    pub fn block_bank(&self, b: usize) -> Option<usize> {
        let f = self.block_flag(b);
        BANK_FLAGS
            .iter()
            .position(|&k| k == f)
            .filter(|_| self.block_azimuth(b) <= AZIMUTH_PER_TURN)
    }

    /// Raw distance [model unit] and reflectivity of channel `c` of block `b`.
    #[inline]
    pub fn channel(&self, b: usize, c: usize) -> (u16, u8) {
        let o = b * BLOCK_BYTES + 4 + c * CHANNEL_BYTES;
        (self.u16_at(o), self.0[o + 2])
    }
}

/// One decoded return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Position in the sensor frame (VeloView axes) [m].
    pub xyz: [f32; 3],
    /// Time [s] past the top of the hour of the capture's first packet (continues past 3600 after
    /// an hour rollover).
    pub time_s: f64,
    /// Firing azimuth (interpolated, before the laser's azimuth offset) [°], in [0, 360).
    pub azimuth_deg: f64,
    /// Measured range [m].
    pub distance_m: f64,
    /// Reflectivity byte (0-100 diffuse reflectance %, 101-255 retro-reflectors).
    pub reflectivity: u8,
    /// Laser id (the channel's firing index within its sequence).
    pub laser_id: u8,
    /// 1 strongest, 2 last, 3 both.
    pub return_type: u8,
    /// Rotation (frame) index from the scan batcher.
    pub frame: u32,
}

/// The azimuth gap [0.01°] of each block slot, for interpolation: to the next slot's azimuth,
/// wrapped at 36000; the last slot (or one whose next slot is corrupt) uses the previous gap.
/// Gaps above 5° (a glitch or a stopped head) are taken as 0. `step` is 1 (single return) or
/// 2 (dual); `ok[b]` says whether block `b` is valid. Shared by the decoder and the encoder.
pub fn slot_gaps(
    azimuth: &[u16; BLOCKS_PER_PACKET],
    ok: &[bool; BLOCKS_PER_PACKET],
    step: usize,
) -> [f64; BLOCKS_PER_PACKET] {
    let n = BLOCKS_PER_PACKET / step;
    let mut gaps = [f64::NAN; BLOCKS_PER_PACKET];
    let wrap = |a: u16, b: u16| -> f64 {
        let d = (i32::from(b) - i32::from(a)).rem_euclid(i32::from(AZIMUTH_PER_TURN));
        if d > 500 { 0.0 } else { f64::from(d) }
    };
    for s in 0..n {
        let b = s * step;
        if s + 1 < n && ok[b] && ok[b + step] {
            gaps[s] = wrap(azimuth[b], azimuth[b + step]);
        }
    }
    // Fill the slots without a forward gap from their neighbours (backward first).
    for s in 0..n {
        if gaps[s].is_nan() {
            let prev = (0..s).rev().find(|&k| !gaps[k].is_nan());
            let next = (s + 1..n).find(|&k| !gaps[k].is_nan());
            gaps[s] = prev.or(next).map_or(0.0, |k| gaps[k]);
        }
    }
    gaps
}

/// The firing azimuth [°] in [0, 360) of channel `c` of a block slot with azimuth `az` and
/// `gap` [0.01°] (see the module docs). Shared by the decoder and the encoder.
#[inline]
pub fn firing_azimuth_deg(model: Model, az: u16, gap: f64, c: usize) -> f64 {
    let frac = model.channel_offset_us(c) / model.block_duration_us();
    let a = (f64::from(az) + gap * frac) * AZIMUTH_UNIT_DEG;
    if a >= 360.0 { a - 360.0 } else { a }
}

/// Point filters applied while decoding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointFilter {
    /// Keep ranges ≥ this [m].
    pub min_range_m: f64,
    /// Keep ranges ≤ this [m].
    pub max_range_m: f64,
    /// Keep firing azimuths in `[min, max)` [°]; `min > max` wraps through 0.
    pub azimuth_window_deg: (f64, f64),
    /// Which return types to keep: bit `1 << t` for t = 1, 2, 3.
    pub return_types: u8,
}

impl PointFilter {
    #[inline]
    fn keep_azimuth(&self, a: f64) -> bool {
        let (lo, hi) = self.azimuth_window_deg;
        if lo <= 0.0 && hi >= 360.0 {
            true
        } else if lo <= hi {
            a >= lo && a < hi
        } else {
            a >= lo || a < hi
        }
    }
}

/// Counts from decoding one packet.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PacketCounts {
    /// Blocks skipped for a bad flag or azimuth.
    pub corrupt_blocks: u32,
    /// Returns removed by the range, azimuth or return-type filters.
    pub filtered: u32,
}

/// One laser's geometry as the decoder uses it (from [`Calibration`]).
#[derive(Debug, Clone, Copy)]
struct LaserGeometry {
    cos_elevation: f64,
    sin_elevation: f64,
    /// Height of the beam origin [m] (0 without vertical correction).
    origin_z: f64,
    /// Azimuth offset [°] and, when it is whole 0.01° steps, in steps.
    azimuth_offset_deg: f64,
    azimuth_offset_steps: Option<u32>,
}

/// Decodes data packets of one model with one calibration.
///
/// Speed: the per-point work is a table look-up of `(sin α, cos α)` for the whole 0.01° firing
/// azimuth ([`crate::calib::azimuth_sin_cos_table`]; `sin_cos` only for `block-gap`
/// interpolation or offsets between steps), the laser's precomputed `cos ω`, `sin ω` and origin,
/// and one push into the sink; the loops over 12 blocks × 32 channels are monomorphised for the
/// return mode, the interpolation and the sink type. The results are bit for bit those of
/// [`Calibration::point`] (for lasers whose azimuth offset is zero; within an ulp otherwise).
///
/// The VLS-128 decoder keeps state between packets (velodyne_decoder 3.1's rule, see
/// [`PacketDecoder::decode`]): feed it the packets of one stream in order.
#[derive(Debug, Clone)]
pub struct PacketDecoder {
    model: Model,
    calib: Calibration,
    vertical_correction: bool,
    filter: PointFilter,
    unit_m: f64,
    interpolation: AzimuthInterpolation,
    geometry: Vec<LaserGeometry>,
    vls: Vls128State,
    /// The calibration has distance, horizontal-offset or intensity corrections.
    advanced: bool,
}

/// What the VLS-128 decoder carries from packet to packet.
#[derive(Debug, Clone, Copy)]
struct Vls128State {
    /// Azimuth of the previous packet's first block [0.01°].
    prev_azimuth: Option<u16>,
    /// The rotation rate last accepted [0.01° / s] (0: none yet).
    prev_rate: f32,
    /// Firing-group duration [µs] (2.89, or 8/3 on firmware 5.1).
    group_us: f64,
}

/// Per-packet inputs of the monomorphised slot loop.
struct PacketFacts<'a, 'p> {
    pkt: &'a DataPacket<'p>,
    ok: [bool; BLOCKS_PER_PACKET],
    steps: [[u16; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
    degrees: &'a [[f64; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
    single_type: u8,
    packet_time_us: f64,
}

impl PacketDecoder {
    /// A decoder for `model` with `calib` (one entry per laser of the model).
    pub fn new(
        model: Model,
        calib: Calibration,
        vertical_correction: bool,
        filter: PointFilter,
        interpolation: AzimuthInterpolation,
    ) -> Self {
        let geometry = (0..calib.lasers.len())
            .map(|l| {
                let c = &calib.lasers[l];
                LaserGeometry {
                    cos_elevation: c.cos_elevation,
                    sin_elevation: c.sin_elevation,
                    origin_z: if vertical_correction {
                        c.vertical_offset_m
                    } else {
                        0.0
                    },
                    azimuth_offset_deg: c.azimuth_offset_deg,
                    azimuth_offset_steps: calib.azimuth_offset_steps(l),
                }
            })
            .collect();
        let unit_m = calib
            .distance_unit_m
            .unwrap_or_else(|| model.distance_unit_m());
        let advanced = calib.is_advanced();
        PacketDecoder {
            model,
            calib,
            vertical_correction,
            filter,
            unit_m,
            advanced,
            interpolation,
            geometry,
            vls: Vls128State {
                prev_azimuth: None,
                prev_rate: 0.0,
                group_us: VLS128_GROUP_US,
            },
        }
    }

    /// VLS-128: sets the firing-group duration [µs] ([`VLS128_GROUP_US`], or
    /// [`VLS128_GROUP_US_OLD`] for firmware 5.1, whose packets come every 160 µs).
    pub fn set_vls128_group_us(&mut self, group_us: f64) {
        self.vls.group_us = group_us;
    }

    /// The model decoded.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The calibration used.
    pub fn calibration(&self) -> &Calibration {
        &self.calib
    }

    /// True when vertical corrections are applied.
    pub fn vertical_correction(&self) -> bool {
        self.vertical_correction
    }

    /// Decodes `pkt` in return mode `mode`, its stamp `packet_time_us` [µs past the first packet's
    /// hour, unwrapped]; appends the points to `out` in firing order, frames from `batcher`.
    ///
    /// VLS-128 (see [`crate::types::Model::banked_firing`] for the block layout): laser
    /// `l = 32 · bank + c` of sequence `q` fires at `t = t0 + q · 57.8 + g(l) · 2.89 − 7 µs`,
    /// `g(l) = ⌊l/8⌋ + 2⌊l/64⌋` ([`crate::types::vls128_group`]); its azimuth is
    /// `round(A_block + ρ · g(l) · 2.89 µs)` with the rotation rate `ρ` from the previous packet's
    /// first azimuth to this one's over one packet (3 sequences, or 1 in dual mode), a rate above
    /// 1.8 × the last one (a lost packet) replaced by the last one — velodyne_decoder 3.1's rule,
    /// in its f32 arithmetic. The first packet of a stream takes the rate from its own blocks 0
    /// and 8 in single-return mode (velodyne_decoder: no interpolation, rate 0), 0 in dual mode.
    ///
    /// HDL-64E S2 / S3: channel `c` of the upper (`0xEEFF`, lasers 0-31) or lower (`0xDDFF`,
    /// 32-63) block of firing `k` fires at `t = t0 + k · T + 6⌊c/4⌋ + s[c mod 4]` µs (S2:
    /// `T = 48`, `s = 0, 1.26, 2.46, 3.66`; S3: `T = 57.6`, groups 7.2 µs apart,
    /// `s = 0, 1.3, 2.5, 3.7`); its azimuth is `round(A_block + ρ · (t − t_firing))` with `ρ`
    /// from the packet's blocks 0 and 11. The packets carry no return mode: dual when blocks 0
    /// and 2 share their azimuth (blocks `4k, 4k+1` strongest, `4k+2, 4k+3` last).
    /// Calibrations with distance, offset or intensity corrections go through
    /// [`Calibration::point_advanced`] (any model).
    pub fn decode<S: PointSink>(
        &mut self,
        pkt: &DataPacket<'_>,
        mode: ReturnMode,
        packet_time_us: f64,
        batcher: &mut ScanBatcher,
        out: &mut S,
    ) -> PacketCounts {
        self.decode_with(pkt, mode, packet_time_us, batcher, out, true)
    }

    /// [`PacketDecoder::decode`]; with `positions = false` the single-laser-bank models
    /// (VLP-16, HDL-32E, VLP-32) skip the azimuth look-up of the positions and leave their
    /// horizontal coordinates zero, for callers that need only which returns are kept, their
    /// times, ranges and frames (a summary): everything but `xyz` is as `decode` gives it.
    pub fn decode_with<S: PointSink>(
        &mut self,
        pkt: &DataPacket<'_>,
        mode: ReturnMode,
        packet_time_us: f64,
        batcher: &mut ScanBatcher,
        out: &mut S,
        positions: bool,
    ) -> PacketCounts {
        if self.model == Model::Hdl64eS1 {
            return self.decode_hdl64e_s1(pkt, packet_time_us, batcher, out);
        }
        if self.model.is_banked() {
            return self.decode_banked(pkt, mode, packet_time_us, batcher, out);
        }
        let mut counts = PacketCounts::default();
        let dual = mode == ReturnMode::Dual;
        let mut az = [0u16; BLOCKS_PER_PACKET];
        let mut ok = [false; BLOCKS_PER_PACKET];
        for b in 0..BLOCKS_PER_PACKET {
            az[b] = pkt.block_azimuth(b) % AZIMUTH_PER_TURN;
            ok[b] = pkt.block_ok(b);
            if !ok[b] {
                counts.corrupt_blocks += 1;
            }
        }
        // In dual mode both blocks of a pair must carry the same azimuth.
        if dual {
            for s in 0..BLOCKS_PER_PACKET / 2 {
                let (b0, b1) = (2 * s, 2 * s + 1);
                if ok[b0] && ok[b1] && az[b0] != az[b1] {
                    ok[b1] = false;
                    counts.corrupt_blocks += 1;
                }
            }
        }
        // The degrees are only for `block-gap`; packet-rate reads the steps (no 3 KB array to
        // fill per packet).
        static NO_DEGREES: [[f64; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET] =
            [[0.0; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET];
        let mut facts = PacketFacts {
            pkt,
            ok,
            steps: [[0; CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
            degrees: &NO_DEGREES,
            single_type: if mode == ReturnMode::Last {
                RETURN_LAST
            } else {
                RETURN_STRONGEST
            },
            packet_time_us,
        };
        // At most 384 returns per packet (12 × 32, or 6 pairs × 32 × 2).
        out.reserve_points(BLOCKS_PER_PACKET * CHANNELS_PER_BLOCK);
        let step = if dual { 2 } else { 1 };
        let degrees;
        match (self.interpolation, dual, positions) {
            (AzimuthInterpolation::PacketRate, ..) => {
                firing_steps(timing(self.model), step, &az, &facts.ok, &mut facts.steps);
            }
            (AzimuthInterpolation::BlockGap, ..) => {
                degrees = firing_azimuths(self.model, mode, &az, &facts.ok, self.interpolation);
                facts.degrees = &degrees;
            }
        }
        let f = &facts;
        let c = &mut counts;
        match (self.interpolation, dual, positions) {
            (AzimuthInterpolation::PacketRate, true, true) => {
                self.slots::<true, true, true, S>(f, batcher, out, c)
            }
            (AzimuthInterpolation::PacketRate, false, true) => {
                self.slots::<false, true, true, S>(f, batcher, out, c)
            }
            (AzimuthInterpolation::PacketRate, true, false) => {
                self.slots::<true, true, false, S>(f, batcher, out, c)
            }
            (AzimuthInterpolation::PacketRate, false, false) => {
                self.slots::<false, true, false, S>(f, batcher, out, c)
            }
            (AzimuthInterpolation::BlockGap, true, _) => {
                self.slots::<true, false, true, S>(f, batcher, out, c)
            }
            (AzimuthInterpolation::BlockGap, false, _) => {
                self.slots::<false, false, true, S>(f, batcher, out, c)
            }
        }
        counts
    }

    /// A return of `laser` at firing azimuth `a` [°] with raw distance `raw` (`r` [m]) through
    /// every correction of an advanced calibration ([`Calibration::point_advanced`],
    /// [`crate::calib::LaserCalibration::corrected_intensity`]): the point, the corrected range
    /// and the corrected intensity rounded to the byte.
    #[inline(never)]
    fn advanced_return(
        &self,
        laser: usize,
        a: f64,
        raw: u16,
        r: f64,
        refl: u8,
    ) -> ([f32; 3], f64, u8) {
        let (p, rc) = self
            .calib
            .point_advanced(laser, a, r, self.vertical_correction);
        let i = self.calib.lasers[laser].corrected_intensity(refl, raw);
        (p.map(|v| v as f32), rc, i.round().clamp(0.0, 255.0) as u8)
    }

    /// An HDL-64E (S1) packet. The S1 documents no firing timing; this is velodyne_decoder
    /// 3.1's estimate, in its f32 arithmetic: block `i` lasts one or two cycles of 24.81236 µs,
    /// two when the azimuth step to the next block exceeds 1.5 × the packet's smallest step
    /// (the last block: two when exactly one of blocks 5-10 is); the stamp is the arrival after
    /// the last block; channel `c` fires at `c/32` of its block; the rotation rate is the mean
    /// of steps / durations over blocks 1-10; the first block's step is from the previous
    /// packet's last block (0 on the first packet). Strongest return only.
    fn decode_hdl64e_s1<S: PointSink>(
        &mut self,
        pkt: &DataPacket<'_>,
        packet_time_us: f64,
        batcher: &mut ScanBatcher,
        out: &mut S,
    ) -> PacketCounts {
        let mut counts = PacketCounts::default();
        let az: [u16; BLOCKS_PER_PACKET] = std::array::from_fn(|i| pkt.block_azimuth(i));
        let wrap = |d: i32| ((d + 36000) % 36000) as u16;
        let prev = self.vls.prev_azimuth.unwrap_or(az[0]);
        let delta: [u16; BLOCKS_PER_PACKET] = std::array::from_fn(|i| {
            let p = if i == 0 { prev } else { az[i - 1] };
            wrap(i32::from(az[i]) - i32::from(p))
        });
        self.vls.prev_azimuth = Some(az[BLOCKS_PER_PACKET - 1]);
        let min = *delta[1..].iter().min().expect("11 steps");
        let mut long = [false; BLOCKS_PER_PACKET];
        for i in 0..BLOCKS_PER_PACKET - 1 {
            long[i] = u32::from(delta[i + 1]) > u32::from(min) * 3 / 2;
        }
        long[BLOCKS_PER_PACKET - 1] = long[5..=10].iter().filter(|&&l| l).count() == 1;
        let cycle_f32 = (HDL64E_S1_CYCLE_US * 1e-6) as f32;
        let dur_f32: [f32; BLOCKS_PER_PACKET] =
            std::array::from_fn(|i| (u8::from(long[i]) + 1) as f32 * cycle_f32);
        let dur_us: [f64; BLOCKS_PER_PACKET] =
            std::array::from_fn(|i| f64::from(u8::from(long[i]) + 1) * HDL64E_S1_CYCLE_US);
        let mut rate = 0.0f32;
        for i in 1..BLOCKS_PER_PACKET - 1 {
            rate += f32::from(delta[i]) / dur_f32[i];
        }
        rate /= (BLOCKS_PER_PACKET - 2) as f32;
        let start_us = packet_time_us - dur_us.iter().sum::<f64>();
        let table = crate::calib::azimuth_sin_cos_table();
        let f = self.filter;
        let unit = self.unit_m;
        out.reserve_points(BLOCKS_PER_PACKET * CHANNELS_PER_BLOCK);
        let mut block_us = 0.0;
        for i in 0..BLOCKS_PER_PACKET {
            let Some(bank) = pkt.block_bank(i).filter(|&b| b < 2) else {
                counts.corrupt_blocks += 1;
                block_us += dur_us[i];
                continue;
            };
            for c in 0..CHANNELS_PER_BLOCK {
                let dt = dur_f32[i] * (c as f32 / 32.0f32);
                let fa = (f32::from(az[i] % AZIMUTH_PER_TURN) + rate * dt) + 36000.0f32;
                let steps = ((fa + 0.5f32) as u32 % u32::from(AZIMUTH_PER_TURN)) as u16;
                let a = f64::from(steps) * AZIMUTH_UNIT_DEG;
                let frame = batcher.observe(a);
                let t_s = (start_us + block_us + dur_us[i] * c as f64 / 32.0) * 1e-6;
                let laser = 32 * bank + c;
                let (raw, refl) = pkt.channel(i, c);
                if raw == 0 {
                    continue;
                }
                let r = f64::from(raw) * unit;
                let (xyz, r, refl) = if self.advanced {
                    self.advanced_return(laser, a, raw, r, refl)
                } else {
                    let g = &self.geometry[laser];
                    let (sa, ca) = match g.azimuth_offset_steps {
                        Some(o) => {
                            table[((u32::from(steps) + o) % u32::from(AZIMUTH_PER_TURN)) as usize]
                        }
                        None => (a + g.azimuth_offset_deg).to_radians().sin_cos(),
                    };
                    (
                        [
                            (r * g.cos_elevation * sa) as f32,
                            (r * g.cos_elevation * ca) as f32,
                            (g.origin_z + r * g.sin_elevation) as f32,
                        ],
                        r,
                        refl,
                    )
                };
                if !f.keep_azimuth(a)
                    || r < f.min_range_m
                    || r > f.max_range_m
                    || f.return_types & (1 << RETURN_STRONGEST) == 0
                {
                    counts.filtered += 1;
                    continue;
                }
                out.push_point(Point {
                    xyz,
                    time_s: t_s,
                    azimuth_deg: a,
                    distance_m: r,
                    reflectivity: refl,
                    laser_id: laser as u8,
                    return_type: RETURN_STRONGEST,
                    frame,
                });
            }
            block_us += dur_us[i];
        }
        counts
    }

    /// A VLS-128 or HDL-64E packet (see [`PacketDecoder::decode`]).
    fn decode_banked<S: PointSink>(
        &mut self,
        pkt: &DataPacket<'_>,
        mode: ReturnMode,
        packet_time_us: f64,
        batcher: &mut ScanBatcher,
        out: &mut S,
    ) -> PacketCounts {
        let mut counts = PacketCounts::default();
        let dual = mode == ReturnMode::Dual;
        let model = self.model;
        let hdl = model.is_hdl64e();
        // velodyne_decoder's f32 timing table [s] of (firing or sequence, laser), scaled for
        // VLS-128 firmware 5.1 as it scales it.
        let scale = (self.vls.group_us / VLS128_GROUP_US) as f32;
        let tf = |seq: usize, l: usize| -> f32 {
            if hdl {
                return hdl64e_time_f32(model, seq, l % 32);
            }
            let t = vls128_time_f32(seq, l);
            if scale == 1.0 { t } else { t * scale }
        };
        let wrap = |d: i32| (d + i32::from(AZIMUTH_PER_TURN)) % i32::from(AZIMUTH_PER_TURN);
        let mut rate = 0.0f32;
        if hdl {
            // The packet's own first and last block (velodyne_decoder 3.1, the ROS driver).
            if pkt.block_bank(0).is_some() && pkt.block_bank(11).is_some() {
                let (a0, a11) = (pkt.block_azimuth(0), pkt.block_azimuth(11));
                let last = if dual { 2 } else { 5 };
                let d = wrap(i32::from(a11 % 36000) - i32::from(a0 % 36000));
                if d <= 500 * last as i32 {
                    rate = d as f32 / (tf(last, 0) - tf(0, 0));
                }
            }
        } else {
            let sequence_f32 = tf(1, 0) - tf(0, 0);
            let packet_f32 = if dual {
                sequence_f32
            } else {
                VLS128_SEQUENCES_PER_PACKET as f32 * sequence_f32
            };
            if pkt.block_bank(0).is_some() {
                let a0 = pkt.block_azimuth(0) % AZIMUTH_PER_TURN;
                match self.vls.prev_azimuth {
                    Some(prev) => {
                        rate = wrap(i32::from(a0) - i32::from(prev)) as f32 / packet_f32;
                        if self.vls.prev_rate > 0.0 && rate > self.vls.prev_rate * 1.8 {
                            rate = self.vls.prev_rate;
                        } else {
                            self.vls.prev_rate = rate;
                        }
                    }
                    None if !dual && pkt.block_bank(8).is_some() => {
                        let a8 = pkt.block_azimuth(8) % AZIMUTH_PER_TURN;
                        rate = wrap(i32::from(a8) - i32::from(a0)) as f32 / (tf(2, 0) - tf(0, 0));
                    }
                    None => {}
                }
                self.vls.prev_azimuth = Some(a0);
            } else {
                rate = self.vls.prev_rate;
            }
        }
        let group_us = self.vls.group_us;
        let sequence_us = VLS128_GROUPS_PER_SEQUENCE as f64 * group_us;
        let table = crate::calib::azimuth_sin_cos_table();
        let f = self.filter;
        let unit = self.unit_m;
        let single_type = if mode == ReturnMode::Last {
            RETURN_LAST
        } else {
            RETURN_STRONGEST
        };
        out.reserve_points(BLOCKS_PER_PACKET * CHANNELS_PER_BLOCK);
        // (block read first: the single return, or the dual pair's last; its strongest partner)
        for (b, partner) in model.block_slots(dual) {
            let Some(bank) = pkt.block_bank(b) else {
                counts.corrupt_blocks += 1 + u32::from(dual);
                continue;
            };
            let az = pkt.block_azimuth(b) % AZIMUTH_PER_TURN;
            let second_ok = partner.is_some_and(|p| {
                let ok = pkt.block_bank(p) == Some(bank) && pkt.block_azimuth(p) == az;
                if !ok {
                    counts.corrupt_blocks += 1;
                }
                ok
            });
            let (_, seq) = model.banked_firing(mode, b).expect("block in range");
            let t0 = tf(seq, 0);
            for c in 0..CHANNELS_PER_BLOCK {
                let laser = 32 * bank + c;
                let dt = tf(seq, laser) - t0;
                let fa = (f32::from(az) + rate * dt) + 36000.0f32;
                // Round half up (see `firing_steps`): fa is positive and below 2^17.
                let steps = ((fa + 0.5f32) as u32 % u32::from(AZIMUTH_PER_TURN)) as u16;
                let a = f64::from(steps) * AZIMUTH_UNIT_DEG;
                let frame = batcher.observe(a);
                let t_us = if hdl {
                    packet_time_us
                        + seq as f64 * model.block_duration_us()
                        + hdl64e_channel_us(model, c)
                } else {
                    packet_time_us
                        + seq as f64 * sequence_us
                        + vls128_group(laser) as f64 * group_us
                        - VLS128_STAMP_AFTER_FIRST_FIRING_US
                };
                let t_s = t_us * 1e-6;
                let g = &self.geometry[laser];
                let (sa, ca) = match g.azimuth_offset_steps {
                    Some(o) => {
                        table[((u32::from(steps) + o) % u32::from(AZIMUTH_PER_TURN)) as usize]
                    }
                    None => (a + g.azimuth_offset_deg).to_radians().sin_cos(),
                };
                let keep_az = f.keep_azimuth(a);
                let mut emit = |raw: u16, refl: u8, rt: u8, counts: &mut PacketCounts| {
                    let r = f64::from(raw) * unit;
                    let (xyz, r, refl) = if self.advanced {
                        self.advanced_return(laser, a, raw, r, refl)
                    } else {
                        (
                            [
                                (r * g.cos_elevation * sa) as f32,
                                (r * g.cos_elevation * ca) as f32,
                                (g.origin_z + r * g.sin_elevation) as f32,
                            ],
                            r,
                            refl,
                        )
                    };
                    if !keep_az
                        || r < f.min_range_m
                        || r > f.max_range_m
                        || f.return_types & (1 << rt) == 0
                    {
                        counts.filtered += 1;
                        return;
                    }
                    out.push_point(Point {
                        xyz,
                        time_s: t_s,
                        azimuth_deg: a,
                        distance_m: r,
                        reflectivity: refl,
                        laser_id: laser as u8,
                        return_type: rt,
                        frame,
                    });
                };
                if !dual {
                    let (raw, refl) = pkt.channel(b, c);
                    if raw != 0 {
                        emit(raw, refl, single_type, &mut counts);
                    }
                } else {
                    let last = pkt.channel(b, c);
                    let strong = match partner {
                        Some(p) if second_ok => pkt.channel(p, c),
                        _ => (0, 0),
                    };
                    if last.0 != 0 && last.0 == strong.0 {
                        emit(last.0, last.1, RETURN_BOTH, &mut counts);
                    } else {
                        if last.0 != 0 {
                            emit(last.0, last.1, RETURN_LAST, &mut counts);
                        }
                        if strong.0 != 0 {
                            emit(strong.0, strong.1, RETURN_STRONGEST, &mut counts);
                        }
                    }
                }
            }
        }
        counts
    }

    /// The slot loop, for one return layout (`DUAL`) and azimuth kind (`STEPS`: whole 0.01°
    /// steps with the sin/cos table; else degrees with `sin_cos`).
    #[inline(always)]
    fn slots<const DUAL: bool, const STEPS: bool, const POSITIONS: bool, S: PointSink>(
        &self,
        k: &PacketFacts<'_, '_>,
        batcher: &mut ScanBatcher,
        out: &mut S,
        counts: &mut PacketCounts,
    ) {
        // The batcher's state in a local (registers) for the 384 firings, stored back once.
        let mut local = batcher.clone();
        self.slots_inner::<DUAL, STEPS, POSITIONS, S>(k, &mut local, out, counts);
        *batcher = local;
    }

    #[inline(always)]
    fn slots_inner<const DUAL: bool, const STEPS: bool, const POSITIONS: bool, S: PointSink>(
        &self,
        k: &PacketFacts<'_, '_>,
        batcher: &mut ScanBatcher,
        out: &mut S,
        counts: &mut PacketCounts,
    ) {
        let step = if DUAL { 2 } else { 1 };
        let t = timing(self.model);
        let table = crate::calib::azimuth_sin_cos_table();
        let t_block = self.model.block_duration_us();
        let f = self.filter;
        let unit = self.unit_m;
        let geometry = &self.geometry[..];
        for s in 0..BLOCKS_PER_PACKET / step {
            let b0 = s * step;
            if !(k.ok[b0] || (DUAL && k.ok[b0 + 1])) {
                continue;
            }
            let t_slot = k.packet_time_us + s as f64 * t_block;
            for c in 0..CHANNELS_PER_BLOCK {
                let (a, a_steps) = if STEPS {
                    let st = k.steps[s][c];
                    (f64::from(st) * AZIMUTH_UNIT_DEG, st)
                } else {
                    (k.degrees[s][c], 0)
                };
                let frame = batcher.observe(a);
                let laser = t.laser[c];
                let g = &geometry[usize::from(laser)];
                let t_s = (t_slot + t.channel_us[c]) * 1e-6;
                let keep_az = f.keep_azimuth(a);
                let (sa, ca) = match g.azimuth_offset_steps {
                    // Positions not wanted: the returns' ranges, times and frames only.
                    _ if !POSITIONS && !self.advanced => (0.0, 0.0),
                    Some(o) if STEPS => {
                        let mut i = u32::from(a_steps) + o;
                        if i >= u32::from(AZIMUTH_PER_TURN) {
                            i -= u32::from(AZIMUTH_PER_TURN);
                        }
                        table[i as usize]
                    }
                    _ => (a + g.azimuth_offset_deg).to_radians().sin_cos(),
                };
                let (dx, dy) = (g.cos_elevation * sa, g.cos_elevation * ca);
                let mut emit = |raw: u16, refl: u8, rt: u8, counts: &mut PacketCounts| {
                    let r = f64::from(raw) * unit;
                    let (xyz, r, refl) = if self.advanced {
                        self.advanced_return(usize::from(laser), a, raw, r, refl)
                    } else {
                        (
                            [
                                (0.0 + r * dx) as f32,
                                (0.0 + r * dy) as f32,
                                (g.origin_z + r * g.sin_elevation) as f32,
                            ],
                            r,
                            refl,
                        )
                    };
                    if !keep_az
                        || r < f.min_range_m
                        || r > f.max_range_m
                        || f.return_types & (1 << rt) == 0
                    {
                        counts.filtered += 1;
                        return;
                    }
                    out.push_point(Point {
                        xyz,
                        time_s: t_s,
                        azimuth_deg: a,
                        distance_m: r,
                        reflectivity: refl,
                        laser_id: laser,
                        return_type: rt,
                        frame,
                    });
                };
                if !DUAL {
                    let (raw, refl) = k.pkt.channel(b0, c);
                    if raw != 0 {
                        emit(raw, refl, k.single_type, counts);
                    }
                } else {
                    let last = if k.ok[b0] {
                        k.pkt.channel(b0, c)
                    } else {
                        (0, 0)
                    };
                    let strong = if k.ok[b0 + 1] {
                        k.pkt.channel(b0 + 1, c)
                    } else {
                        (0, 0)
                    };
                    if last.0 != 0 && last.0 == strong.0 {
                        emit(last.0, last.1, RETURN_BOTH, counts);
                    } else {
                        if last.0 != 0 {
                            emit(last.0, last.1, RETURN_LAST, counts);
                        }
                        if strong.0 != 0 {
                            emit(strong.0, strong.1, RETURN_STRONGEST, counts);
                        }
                    }
                }
            }
        }
    }
}
