//! The virtual MTLS: a VLP-16 mounted vertically on a platform driven along the row (P1 §2.3),
//! one ray per laser firing at the sensor's real timing (METHODS §1.1), 10 Hz, 0.125 m/s, 2.4 m
//! from the row, East and West sides, sensor heights H1 = 1.8 m and H2 = 2.5 m.
//!
//! ## Timing (VLP-16, single return)
//! Packet `k` of a pass is stamped `ts_k = round(ts_0 + k · 1327.104 µs)` µs past the UTC hour
//! (PPS-locked clock); channel `c` of block `b` fires at
//! `ts_k + b · 110.592 + ⌊c/16⌋ · 55.296 + (c mod 16) · 2.304 µs`. The block azimuth is the
//! rotor angle at the block's first firing, quantised to 0.01°; every firing is cast along the
//! azimuth the decoder will interpolate (`pcap_velodyne::firing_azimuths`, velodyne_decoder's
//! packet-rate rule) and the laser's ray from `Calibration::ray` (vertical offsets applied),
//! so decoding the written packets gives back the simulated points (within the 2 mm range unit).
//!
//! ## Pose
//! The platform moves on a straight line at constant speed and height. With `a = ΔE, b = ΔN,
//! c = Δh` of the pass (first → last position), yaw θ and pitch φ follow the reference code:
//! θ = 180 − atand(a/b) (b > 0), atand(−a/b) (b < 0), 90 / 270 (b = 0, a ≷ 0);
//! φ = atand(d/c) (c > 0), 180 + atand(d/c) (c < 0), 90 (c = 0), `d = √(a² + b²)`;
//! `R = [[cθ, −sθcφ, sθsφ], [sθ, cθcφ, −cθsφ], [0, sφ, cφ]]` and
//! `p_world = R · (p_sensor − τ) + antenna(t)`. So sensor Z points along the travel, Y up, X to
//! the left: the East pass drives north, the West pass south, both with the row on the left.

use crate::bvh::Bvh;
use crate::config::{MaterialConfig, SimConfig};
use crate::error::{Error, Result};
use crate::geometry::{Ray, intersect_ground};
use crate::reflectance;
use crate::rng::{Stream, stream};
use crate::scene::{Material, Scene};
use crate::vec3::V3;
use pcap_velodyne::calib::Calibration;
use pcap_velodyne::types::{
    BLOCKS_PER_PACKET, CHANNELS_PER_BLOCK, Model, ReturnMode, VLP16_BLOCK_US,
};
use pcap_velodyne::{AzimuthInterpolation, firing_azimuths};
use rayon::prelude::*;
use serde::Serialize;

/// The modelled scanner.
pub const MODEL: Model = Model::Vlp16;
/// Range unit of the packets [m].
pub const DISTANCE_UNIT_M: f64 = 0.002;
/// Packets simulated per parallel batch (bounded memory, ordered output).
const BATCH: u64 = 1024;

/// Sensor height of a pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Height {
    /// 1.8 m (lever arm [0, 1.768, 0.058] m).
    H1,
    /// 2.5 m (lever arm [0, 1.07, 0.058] m).
    H2,
}

/// Side of the row scanned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Side {
    /// East side, driving north.
    East,
    /// West side, driving south.
    West,
}

/// One acquisition pass: `h1-e`, `h2-w-af`...
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PassSpec {
    /// Sensor height.
    pub height: Height,
    /// Side of the row.
    pub side: Side,
    /// Forced air on (leaves displaced, LFuji-air `af`).
    pub air: bool,
}

impl PassSpec {
    /// Parses `h1-e`, `h1-w`, `h2-e`, `h2-w`, each optionally followed by `-af`.
    pub fn parse(name: &str) -> Result<PassSpec> {
        let bad = || Error::Pass {
            name: name.to_string(),
        };
        let lower = name.trim().to_ascii_lowercase();
        let mut parts = lower.split('-');
        let height = match parts.next() {
            Some("h1") => Height::H1,
            Some("h2") => Height::H2,
            _ => return Err(bad()),
        };
        let side = match parts.next() {
            Some("e") => Side::East,
            Some("w") => Side::West,
            _ => return Err(bad()),
        };
        let air = match parts.next() {
            None => false,
            Some("af") => true,
            _ => return Err(bad()),
        };
        if parts.next().is_some() {
            return Err(bad());
        }
        Ok(PassSpec { height, side, air })
    }

    /// Parses a comma-separated list of pass names.
    pub fn parse_list(list: &str) -> Result<Vec<PassSpec>> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(PassSpec::parse)
            .collect()
    }

    /// The canonical name (`h1-e`, `h2-w-af`).
    pub fn name(&self) -> String {
        format!(
            "{}-{}{}",
            match self.height {
                Height::H1 => "h1",
                Height::H2 => "h2",
            },
            match self.side {
                Side::East => "e",
                Side::West => "w",
            },
            if self.air { "-af" } else { "" }
        )
    }

    /// A stable numeric id (the `pass_id` column): 1 h1-e, 2 h1-w, 3 h2-e, 4 h2-w, +4 with air.
    pub fn code(&self) -> u16 {
        1 + match self.height {
            Height::H1 => 0,
            Height::H2 => 2,
        } + match self.side {
            Side::East => 0,
            Side::West => 1,
        } + if self.air { 4 } else { 0 }
    }
}

/// Yaw θ and pitch φ [deg] of a displacement (ΔE, ΔN, Δh), the reference code's convention.
pub fn travel_angles(a: f64, b: f64, c: f64) -> (f64, f64) {
    let theta = if b > 0.0 {
        180.0 - (a / b).atan().to_degrees()
    } else if b < 0.0 {
        (-a / b).atan().to_degrees()
    } else if a > 0.0 {
        90.0
    } else {
        270.0
    };
    let d = (a * a + b * b).sqrt();
    let phi = if c > 0.0 {
        (d / c).atan().to_degrees()
    } else if c < 0.0 {
        180.0 + (d / c).atan().to_degrees()
    } else {
        90.0
    };
    (theta, phi)
}

/// `R(θ, φ)` (rows), world from sensor.
pub fn rotation(theta_deg: f64, phi_deg: f64) -> [[f64; 3]; 3] {
    let (st, ct) = theta_deg.to_radians().sin_cos();
    let (sp, cp) = phi_deg.to_radians().sin_cos();
    [
        [ct, -st * cp, st * sp],
        [st, ct * cp, -ct * sp],
        [0.0, sp, cp],
    ]
}

fn mul(r: &[[f64; 3]; 3], v: V3) -> V3 {
    V3::new(
        r[0][0] * v.x + r[0][1] * v.y + r[0][2] * v.z,
        r[1][0] * v.x + r[1][1] * v.y + r[1][2] * v.z,
        r[2][0] * v.x + r[2][1] * v.y + r[2][2] * v.z,
    )
}

/// The trajectory and clock of one pass.
#[derive(Debug, Clone, Serialize)]
pub struct PassPlan {
    /// Which pass.
    pub spec: PassSpec,
    /// UTC of the pass start (the first packet's first firing, before µs rounding) [Unix s].
    pub start_unix_s: f64,
    /// Number of data packets.
    pub packets: u64,
    /// Sensor origin at the start, local frame [m].
    pub start: V3,
    /// Unit direction of travel, local frame.
    pub dir: V3,
    /// Speed [m/s].
    pub speed_m_s: f64,
    /// Yaw θ [deg].
    pub theta_deg: f64,
    /// Pitch φ [deg].
    pub phi_deg: f64,
    /// World (local) from sensor rotation R(θ, φ).
    pub rot: [[f64; 3]; 3],
    /// Lever arm τ, sensor → antenna, sensor frame [m].
    pub lever_arm: [f64; 3],
    /// Rotor azimuth at the start [deg].
    pub start_azimuth_deg: f64,
    /// Rotation rate [deg/s].
    pub azimuth_rate_deg_s: f64,
}

impl PassPlan {
    /// Plans `spec` over `scene`'s row, starting at `start_unix_s`.
    pub fn new(scene: &Scene, spec: PassSpec, start_unix_s: f64) -> Result<PassPlan> {
        let m = &scene.config.mtls;
        if !(m.speed_m_s > 0.0 && m.rpm > 0.0 && m.distance_from_row_m > 0.0) {
            return Err(Error::Config(
                "mtls.speed_m_s, mtls.rpm and mtls.distance_from_row_m must be > 0".into(),
            ));
        }
        let hi = match spec.height {
            Height::H1 => 0,
            Height::H2 => 1,
        };
        let h = m.heights_m[hi];
        let [y0, y1] = scene.row_extent_y();
        // Beyond the canopy ends by the ±15° beam fan at the far side of the canopy.
        let reach = (m.distance_from_row_m + scene.config.scene.canopy.half_width_m)
            * 15f64.to_radians().tan()
            + m.run_in_m;
        let (x, ya, yb) = match spec.side {
            Side::East => (m.distance_from_row_m, y0 - reach, y1 + reach),
            Side::West => (-m.distance_from_row_m, y1 + reach, y0 - reach),
        };
        let start = V3::new(x, ya, h);
        let end = V3::new(x, yb, h);
        let delta = end - start;
        let length = delta.norm();
        let (theta, phi) = travel_angles(delta.x, delta.y, delta.z);
        let packet_us = MODEL.packet_interval_us(ReturnMode::Strongest);
        let packets = (length / m.speed_m_s * 1e6 / packet_us).ceil() as u64;
        Ok(PassPlan {
            spec,
            start_unix_s,
            packets,
            start,
            dir: delta * (1.0 / length),
            speed_m_s: m.speed_m_s,
            theta_deg: theta,
            phi_deg: phi,
            rot: rotation(theta, phi),
            lever_arm: m.lever_arms_m[hi],
            start_azimuth_deg: m.start_azimuth_deg,
            azimuth_rate_deg_s: m.rpm * 6.0,
        })
    }

    /// Duration [s].
    pub fn duration_s(&self) -> f64 {
        self.packets as f64 * MODEL.packet_interval_us(ReturnMode::Strongest) * 1e-6
    }

    /// UTC of the pass end [Unix s].
    pub fn end_unix_s(&self) -> f64 {
        self.start_unix_s + self.duration_s()
    }

    /// The UTC hour the sensor clock counts from [Unix s].
    pub fn hour_start_unix_s(&self) -> f64 {
        (self.start_unix_s / 3600.0).floor() * 3600.0
    }

    /// Timestamp of packet `k`: µs since [`PassPlan::hour_start_unix_s`] (may exceed one hour;
    /// the packet stores it modulo the hour).
    pub fn packet_us(&self, k: u64) -> u64 {
        let t0 = (self.start_unix_s - self.hour_start_unix_s()) * 1e6;
        (t0 + k as f64 * MODEL.packet_interval_us(ReturnMode::Strongest)).round() as u64
    }

    /// UTC of packet `k`'s timestamp [Unix s].
    pub fn packet_unix_s(&self, k: u64) -> f64 {
        self.hour_start_unix_s() + self.packet_us(k) as f64 * 1e-6
    }

    /// Sensor origin at UTC `t`, local frame [m].
    pub fn sensor_at(&self, t: f64) -> V3 {
        self.start + self.dir * (self.speed_m_s * (t - self.start_unix_s))
    }

    /// GNSS antenna at UTC `t`, local frame [m]: `sensor + R·τ`.
    pub fn antenna_at(&self, t: f64) -> V3 {
        self.sensor_at(t) + mul(&self.rot, V3::from_array(self.lever_arm))
    }

    /// A sensor-frame point at UTC `t` in the local frame: `R·p + sensor(t)`.
    pub fn world_from_sensor(&self, p: V3, t: f64) -> V3 {
        mul(&self.rot, p) + self.sensor_at(t)
    }

    fn azimuth_centideg(&self, t: f64) -> u16 {
        let a = self.start_azimuth_deg + self.azimuth_rate_deg_s * (t - self.start_unix_s);
        ((a * 100.0).round() as i64).rem_euclid(36_000) as u16
    }
}

/// One return of the ground truth: where the beam really hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPoint {
    /// True hit position, local frame [m].
    pub local: [f32; 3],
    /// The position the sensor reports (quantised range with noise along the true ray), local
    /// frame [m]: what a decoder + exact georeferencing gives back.
    pub measured: [f32; 3],
    /// Reported minus true range [m] (noise, quantisation, mixed-pixel push).
    pub range_error_m: f32,
    /// Reflectivity byte written in the packet [%].
    pub reflectance: u8,
    /// Ground-truth label (fruit id ≥ 1, leaf, wood, other).
    pub label: i32,
    /// Firing time [Unix s].
    pub time: f64,
    /// Laser id 0..15.
    pub laser: u8,
    /// Rotation index since the pass start.
    pub rotation: u32,
    /// True when the return is a mixed pixel (range pushed back).
    pub mixed: bool,
}

/// One simulated data packet.
#[derive(Debug, Clone)]
pub struct SimPacket {
    /// Index in the pass.
    pub index: u64,
    /// µs past the hour (the sensor clock), as written.
    pub timestamp_us: u32,
    /// UTC of the timestamp [Unix s].
    pub unix_s: f64,
    /// Block azimuths [0.01°].
    pub azimuth: [u16; BLOCKS_PER_PACKET],
    /// `(distance in 2 mm units, reflectivity)` per block and channel; 0 = no return.
    pub returns: [[(u16, u8); CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET],
    /// The true points of the returns, in firing order.
    pub truth: Vec<TruthPoint>,
}

/// What a pass produced.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PassStats {
    /// Data packets.
    pub packets: u64,
    /// Laser firings.
    pub firings: u64,
    /// Returns (points).
    pub returns: u64,
    /// Returns on apples.
    pub apple_returns: u64,
    /// Returns on leaves.
    pub leaf_returns: u64,
    /// Returns on wood.
    pub wood_returns: u64,
    /// Returns on the ground.
    pub ground_returns: u64,
}

/// The scanner of one pass over a traced scene.
pub struct Scanner<'a> {
    scene: &'a Scene,
    bvh: &'a Bvh,
    plan: &'a PassPlan,
    calib: Calibration,
    /// Incidence response of the clutter's hardware and tags.
    hardware: MaterialConfig,
    retro: MaterialConfig,
    /// Subsurface depth of apple returns, mean and sd [m] (0 without clutter).
    subsurface_m: [f64; 2],
}

fn ground_rho(cfg: &SimConfig, p: V3) -> f64 {
    // One ρ per 0.5 m tile, from a hash of the tile (deterministic, no state).
    let ix = (p.x / 0.5).floor() as i64 as u64;
    let iy = (p.y / 0.5).floor() as i64 as u64;
    let mut r = stream(
        cfg.seed,
        Stream::Air,
        u64::MAX,
        ix.wrapping_mul(0x9E37_79B9) ^ iy,
    );
    let g = &cfg.reflectance.ground;
    crate::rng::normal(&mut r, g.rho_mean, g.rho_sd).clamp(2.0, 98.0)
}

impl<'a> Scanner<'a> {
    /// A scanner of `plan` over `scene` traced with `bvh` (built from `scene.prims_for(..)`).
    pub fn new(scene: &'a Scene, bvh: &'a Bvh, plan: &'a PassPlan) -> Self {
        let c = &scene.config.clutter;
        let response = |k: f64| MaterialConfig {
            rho_mean: 0.0,
            rho_sd: 0.0,
            k,
            noise_sd: None,
        };
        Scanner {
            scene,
            bvh,
            plan,
            calib: Calibration::for_model(MODEL),
            hardware: response(c.hardware_k),
            retro: response(c.tag_k),
            subsurface_m: if c.is_off() {
                [0.0, 0.0]
            } else {
                c.apple_subsurface_m
            },
        }
    }

    /// Simulates data packet `k`.
    #[allow(clippy::needless_range_loop)] // block and channel indices are the firing time
    pub fn packet(&self, k: u64) -> SimPacket {
        let plan = self.plan;
        let cfg = &self.scene.config;
        let mut rng = stream(cfg.seed, Stream::Packet, u64::from(plan.spec.code()), k);
        let us = plan.packet_us(k);
        let unix = plan.packet_unix_s(k);
        let mut azimuth = [0u16; BLOCKS_PER_PACKET];
        for (b, a) in azimuth.iter_mut().enumerate() {
            *a = plan.azimuth_centideg(unix + b as f64 * VLP16_BLOCK_US * 1e-6);
        }
        // Exactly the azimuths the decoder will interpolate (velodyne_decoder's packet-rate rule).
        let az_fire = firing_azimuths(
            MODEL,
            ReturnMode::Strongest,
            &azimuth,
            &[true; BLOCKS_PER_PACKET],
            AzimuthInterpolation::default(),
        );
        let mut returns = [[(0u16, 0u8); CHANNELS_PER_BLOCK]; BLOCKS_PER_PACKET];
        let mut truth = Vec::new();
        let m = &cfg.mtls;
        let rc = &cfg.reflectance;
        let ground_w = cfg.scene.ground_half_width_m;
        let rotations_before = (plan.start_azimuth_deg / 360.0).floor();
        for b in 0..BLOCKS_PER_PACKET {
            for c in 0..CHANNELS_PER_BLOCK {
                let dt = b as f64 * VLP16_BLOCK_US + MODEL.channel_offset_us(c);
                let t = unix + dt * 1e-6;
                let laser = MODEL.laser_of_channel(c);
                let az = az_fire[b][c];
                let (o, d) = self.calib.ray(laser, az, true);
                let ray = Ray {
                    o: plan.world_from_sensor(V3::from_array(o), t),
                    d: mul(&plan.rot, V3::from_array(d)),
                };
                let mut best = self
                    .bvh
                    .trace(&ray, 0.0, m.max_range_m)
                    .map(|h| (h.hit, Some(self.bvh.prims()[h.prim as usize].object)));
                if ground_w > 0.0 {
                    let tmax = best.map_or(m.max_range_m, |b| b.0.t);
                    if let Some(g) = intersect_ground(&ray, 0.0, ground_w, tmax) {
                        best = Some((g, None));
                    }
                }
                let Some((hit, obj)) = best else { continue };
                if hit.t < m.min_range_m {
                    continue;
                }
                let p = ray.o + ray.d * hit.t;
                let (material, rho, label, lobe) = match obj {
                    Some(o) => {
                        let o = &self.scene.objects[o as usize];
                        (o.material, f64::from(o.rho), o.label, f64::from(o.lobe))
                    }
                    None => (
                        Material::Ground,
                        ground_rho(cfg, p),
                        pointcloud::label::OTHER,
                        0.0,
                    ),
                };
                let mat = match material {
                    Material::Apple => &rc.apple,
                    Material::Leaf => &rc.leaf,
                    Material::Wood => &rc.wood,
                    Material::Ground => &rc.ground,
                    Material::Hardware => &self.hardware,
                    Material::Retro => &self.retro,
                };
                let cos_a = -hit.n.dot(ray.d);
                let ret = if lobe > 0.0 || material == Material::Retro {
                    let surface = reflectance::Surface {
                        rho,
                        lobe,
                        lobe_exponent: cfg.clutter.lobe_exponent,
                        max: if material == Material::Retro {
                            255.0
                        } else {
                            100.0
                        },
                    };
                    reflectance::apparent_with(rc, mat, &surface, cos_a, hit.d_edge, &mut rng)
                } else {
                    reflectance::apparent(rc, mat, rho, cos_a, hit.d_edge, &mut rng)
                };
                let mut range =
                    hit.t + ret.range_push_m + crate::rng::normal(&mut rng, 0.0, m.range_noise_m);
                let [sub_mean, sub_sd] = self.subsurface_m;
                if material == Material::Apple && (sub_mean > 0.0 || sub_sd > 0.0) {
                    // Subsurface scattering in the flesh ([simulate.clutter]).
                    range += crate::rng::normal(&mut rng, sub_mean, sub_sd).max(0.0);
                }
                let units = (range / DISTANCE_UNIT_M).round();
                if !(1.0..=65535.0).contains(&units) || range > m.max_range_m {
                    continue;
                }
                let refl = ret.byte();
                returns[b][c] = (units as u16, refl);
                let turns = (plan.start_azimuth_deg
                    + plan.azimuth_rate_deg_s * (t - plan.start_unix_s))
                    / 360.0;
                let q = ray.o + ray.d * (units * DISTANCE_UNIT_M);
                truth.push(TruthPoint {
                    local: [p.x as f32, p.y as f32, p.z as f32],
                    measured: [q.x as f32, q.y as f32, q.z as f32],
                    range_error_m: (units * DISTANCE_UNIT_M - hit.t) as f32,
                    reflectance: refl,
                    label,
                    time: t,
                    laser: laser as u8,
                    rotation: (turns.floor() - rotations_before).max(0.0) as u32,
                    mixed: ret.range_push_m > 0.0,
                });
            }
        }
        SimPacket {
            index: k,
            timestamp_us: (us % pcap_velodyne::types::HOUR_US) as u32,
            unix_s: unix,
            azimuth,
            returns,
            truth,
        }
    }

    /// Simulates every packet of the pass in parallel batches and hands them to `sink` in order
    /// (bounded memory; the result does not depend on the thread count). `progress(done, total)`
    /// is called after each batch.
    pub fn run(
        &self,
        mut sink: impl FnMut(SimPacket) -> Result<()>,
        progress: &dyn Fn(u64, u64),
    ) -> Result<PassStats> {
        let n = self.plan.packets;
        let mut stats = PassStats {
            packets: n,
            firings: n * (BLOCKS_PER_PACKET * CHANNELS_PER_BLOCK) as u64,
            ..Default::default()
        };
        let mut k0 = 0;
        while k0 < n {
            let k1 = (k0 + BATCH).min(n);
            // `collect` keeps the index order whatever the scheduling.
            let batch: Vec<SimPacket> = (k0..k1).into_par_iter().map(|k| self.packet(k)).collect();
            for p in batch {
                for t in &p.truth {
                    stats.returns += 1;
                    match t.label {
                        l if l >= 1 => stats.apple_returns += 1,
                        pointcloud::label::LEAF => stats.leaf_returns += 1,
                        pointcloud::label::WOOD => stats.wood_returns += 1,
                        _ => stats.ground_returns += 1,
                    }
                }
                sink(p)?;
            }
            progress(k1, n);
            k0 = k1;
        }
        Ok(stats)
    }
}
