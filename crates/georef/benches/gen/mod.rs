//! The synthetic capture shared by the georef benchmarks (`georef.rs`, `micro.rs`): a 10 Hz
//! VLP-16-like sensor-frame scan at 300,000 points/s with Unix UTC times, laser and scan ids,
//! and a straight 20 Hz RTK track at 0.125 m/s covering it with 10 s to spare at both ends.

use georef::track::Track;
use georef::{TrackReport, UtmZone};
use pointcloud::{Frame, PointCloud, TimeReference};

/// `n` points of scan, the track, and its report.
pub fn capture(n: usize) -> (PointCloud, Track, TrackReport) {
    let t0 = 1_533_110_590.0;
    let pts_per_s = 300_000.0;
    let dur = n as f64 / pts_per_s;
    let mut xyz = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    let mut scan = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / pts_per_s;
        let a = (i % 1800) as f32 * 0.2f32.to_radians();
        let r = 2.0 + (i % 7) as f32 * 0.1;
        xyz.push([r * a.sin(), r * a.cos(), (i % 16) as f32 * 0.01 - 0.08]);
        time.push(t0 + t);
        scan.push((t * 10.0) as u32);
    }
    let mut cloud = PointCloud::from_xyz(Frame::Sensor, xyz);
    cloud.time = Some(time);
    cloud.time_reference = TimeReference::UnixUtc;
    cloud.scan_id = Some(scan);
    cloud.reflectance = Some(vec![10.0; n]);
    cloud.laser_id = Some((0..n).map(|i| (i % 16) as u8).collect());
    let k = ((dur + 20.0) * 20.0) as usize;
    let track = Track {
        t: (0..k).map(|j| t0 - 10.0 + j as f64 * 0.05).collect(),
        p: (0..k)
            .map(|j| [288_330.0 + 0.125 * j as f64 * 0.05, 4_615_900.0, 285.0])
            .collect(),
        zone: UtmZone {
            zone: 31,
            north: true,
        },
    };
    let report = TrackReport {
        path: "synthetic".into(),
        format: "synthetic".into(),
        samples_read: k,
        invalid_fixes_skipped: 0,
        records_ignored: 0,
        duplicates_dropped: 0,
        reordered: 0,
        date_from_lidar: false,
        zone: "31N".into(),
        samples: k,
        median_interval_s: 0.05,
        max_interval_s: 0.05,
    };
    (cloud, track, report)
}

/// `cloud` cut into blocks of `block` points, as a streaming reader hands them over.
pub fn blocks(cloud: &PointCloud, block: usize) -> Vec<PointCloud> {
    let n = cloud.len();
    (0..n)
        .step_by(block)
        .map(|s| cloud.select(&(s..(s + block).min(n)).collect::<Vec<_>>()))
        .collect()
}
