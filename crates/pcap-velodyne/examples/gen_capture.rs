//! Writes a synthetic Velodyne capture of about SIZE megabytes with the packet encoder, for the
//! decode benchmark (benches/decode): `gen_capture OUT.pcap SIZE_MB [vlp16|hdl32|vlp32c]
//! [strongest|last|dual]`.
//!
//! The sensor spins at 10 Hz inside a 40 m × 60 m box (walls 4 m high, ground 1.8 m below the
//! sensor); every laser ray is intersected with it, beams that leave the box return nothing.
//! Reflectivity follows the surface (ground 12 %, walls by height, a retro-reflective band).
//! Packets follow the model's timing (one every 12 blocks), position packets ($GPRMC, PPS locked)
//! arrive every 5 data packets, the clock starts 50 minutes past the hour so that a long capture
//! crosses an hour rollover. Deterministic: the same arguments give the same bytes.
use pcap_velodyne::encode::{
    BlockData, ChannelReturn, PcapWriter, encode_data_packet, encode_position_packet, nmea_gprmc,
};
use pcap_velodyne::{Calibration, Model, PpsStatus, ReturnMode};
use std::io::BufWriter;

/// Range [m] along `dir` from `origin` to the box, or 0 when the ray escapes it.
fn box_range(o: [f64; 3], d: [f64; 3]) -> f64 {
    let (hx, hy, floor, ceil) = (20.0, 30.0, -1.8, 2.2);
    let mut t = f64::INFINITY;
    for (k, lo, hi) in [(0, -hx, hx), (1, -hy, hy)] {
        if d[k] != 0.0 {
            let w = if d[k] > 0.0 { hi } else { lo };
            t = t.min((w - o[k]) / d[k]);
        }
    }
    if d[2] < 0.0 {
        t = t.min((floor - o[2]) / d[2]);
    }
    let z = o[2] + t * d[2];
    if z > ceil || !(t > 0.3 && t < 120.0) {
        0.0
    } else {
        t
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: gen_capture OUT.pcap SIZE_MB [vlp16|hdl32|vlp32c] [strongest|last|dual]");
        std::process::exit(2);
    }
    let out = std::path::Path::new(&args[1]);
    let size_mb: f64 = args[2].parse().expect("SIZE_MB");
    let model = args
        .get(3)
        .map_or(Some(Model::Vlp16), |m| Model::from_name(m))
        .expect("model");
    let mode = args
        .get(4)
        .map_or(Some(ReturnMode::Strongest), |m| ReturnMode::from_name(m))
        .expect("return mode");
    let calib = Calibration::for_model(model);
    let f = std::fs::File::create(out).expect("create output");
    let mut w = PcapWriter::new(BufWriter::with_capacity(1 << 20, f)).expect("pcap header");
    let dt_us = model.packet_interval_us(mode);
    let block_us = model.block_duration_us();
    let deg_per_us = 360.0 * 10.0 / 1e6; // 10 Hz
    let hour0_unix = 1_533_110_400.0 + 8.0 * 3600.0; // 2018-08-01 08:00 UTC
    let t_start_us = 50.0 * 60e6;
    let target = (size_mb * 1e6) as u64;
    let (mut written, mut k) = (24u64, 0u64);
    while written < target {
        let t_us = t_start_us + k as f64 * dt_us;
        let mut blocks = [BlockData::default(); 12];
        let slots = if mode == ReturnMode::Dual { 6 } else { 12 };
        for s in 0..slots {
            let ts = t_us + s as f64 * block_us;
            let az = (ts * deg_per_us).rem_euclid(360.0);
            let az_c = ((az * 100.0).round() as u32 % 36000) as u16;
            let mut blk = BlockData {
                azimuth_centideg: az_c,
                ..Default::default()
            };
            let mut second = blk;
            for c in 0..32 {
                let laser = model.laser_of_channel(c);
                let a = az + model.channel_offset_us(c) * deg_per_us;
                let (o, d) = calib.ray(laser, a, true);
                let r = box_range(o, d);
                let z = o[2] + r * d[2];
                let refl = if r == 0.0 {
                    0
                } else if d[2] < 0.0 && z < -1.79 {
                    12
                } else if (1.0..1.2).contains(&z) {
                    200
                } else {
                    (30.0 + 20.0 * z) as u8
                };
                blk.channels[c] = ChannelReturn {
                    distance_m: r as f32,
                    reflectivity: refl,
                };
                // Dual: the strongest return is a nearer leaf on one laser in four.
                second.channels[c] = if laser % 4 == 1 && r > 2.0 {
                    ChannelReturn {
                        distance_m: (r * 0.6) as f32,
                        reflectivity: refl / 2 + 40,
                    }
                } else {
                    blk.channels[c]
                };
            }
            if mode == ReturnMode::Dual {
                blocks[2 * s] = blk;
                blocks[2 * s + 1] = second;
            } else {
                blocks[s] = blk;
            }
        }
        let stamp = (t_us.round() as u64 % 3_600_000_000) as u32;
        let pkt = encode_data_packet(&blocks, stamp, mode, model);
        let capture = hour0_unix + t_us * 1e-6 + 0.0015;
        w.write_udp(capture, 2368, &pkt).expect("write");
        written += 16 + 42 + pkt.len() as u64;
        if k % 5 == 0 {
            let unix = hour0_unix + t_us * 1e-6;
            let nmea = nmea_gprmc(unix, 41.6669, 0.4575);
            let pos = encode_position_packet(stamp, PpsStatus::Locked, &nmea);
            w.write_udp(capture, 8308, &pos).expect("write");
            written += 16 + 42 + pos.len() as u64;
        }
        k += 1;
    }
    w.finish().expect("flush");
    eprintln!(
        "{}: {k} data packets, {:.1} MB, {:.1} s of {} {:?}",
        out.display(),
        written as f64 / 1e6,
        k as f64 * dt_us * 1e-6,
        model.name(),
        mode
    );
}
