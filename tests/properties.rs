//! Property tests (proptest) of the engines against their definitions: DBSCAN against a brute
//! force O(n²) implementation of the module's definition, K-means' fixed-point invariants, the
//! georeferencing transform and its inverse, UTM forward/inverse, camera project/unproject,
//! tiling cut → stitch identity, and cloud format round trips. Case counts are kept small so the
//! whole file runs in seconds; `PROPTEST_CASES=1000 cargo test -p fruitcloud --test properties`
//! runs more.

use cluster::dbscan::{DbscanConfig, dbscan_full};
use cluster::kmeans::{MAX_ITER, kmeans};
use georef::mount::{Attitude, apply, sensor_from_world, world_from_sensor};
use pointcloud::io::{Format, WriteOptions};
use pointcloud::utm::{UtmZone, from_utm, to_utm};
use pointcloud::{ExtraColumn, Frame, PointCloud, TimeReference};
use project::camera::{Camera, CameraModel, Intrinsics};
use project::mask::InstanceMask;
use project::tile::{TilingConfig, cut_mask, stitch_masks};
use proptest::prelude::*;
use std::collections::BTreeMap;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// DBSCAN
// ---------------------------------------------------------------------------------------------

/// The module's definition, brute force: `d² = (Δx² + Δy²) + Δz²` in f64 from the f32
/// coordinates, neighbours when `d² ≤ ε²`, core when ≥ `min_samples` neighbours (self included),
/// clusters = components of the core graph numbered by lowest core index, borders to their
/// lowest-index core neighbour's cluster, the rest −1.
fn dbscan_brute(points: &[[f32; 3]], eps: f64, min_samples: usize) -> (Vec<bool>, Vec<i32>) {
    let n = points.len();
    let eps2 = eps * eps;
    let near = |i: usize, j: usize| {
        let (p, q) = (points[i], points[j]);
        let dx = f64::from(p[0]) - f64::from(q[0]);
        let dy = f64::from(p[1]) - f64::from(q[1]);
        let dz = f64::from(p[2]) - f64::from(q[2]);
        (dx * dx + dy * dy) + dz * dz <= eps2
    };
    let finite = |i: usize| points[i].iter().all(|v| v.is_finite());
    let core: Vec<bool> = (0..n)
        .map(|i| finite(i) && (0..n).filter(|&j| finite(j) && near(i, j)).count() >= min_samples)
        .collect();
    let mut labels = vec![-1i32; n];
    let mut next = 0;
    for s in 0..n {
        if !core[s] || labels[s] >= 0 {
            continue;
        }
        // s is the lowest-index core point of a new component.
        labels[s] = next;
        let mut stack = vec![s];
        while let Some(i) = stack.pop() {
            for j in 0..n {
                if core[j] && labels[j] < 0 && near(i, j) {
                    labels[j] = next;
                    stack.push(j);
                }
            }
        }
        next += 1;
    }
    for i in 0..n {
        if !core[i]
            && finite(i)
            && let Some(j) = (0..n).find(|&j| core[j] && near(i, j))
        {
            labels[i] = labels[j];
        }
    }
    (core, labels)
}

/// Small clouds in a few blobs, with points snapped to a lattice of step ε/2 (exact ε distances
/// and duplicates) some of the time.
fn blob_cloud() -> impl Strategy<Value = (Vec<[f32; 3]>, f64, usize)> {
    (
        prop::collection::vec(
            (
                0u8..4,
                -1.0f32..1.0,
                -1.0f32..1.0,
                -1.0f32..1.0,
                any::<bool>(),
            ),
            0..120,
        ),
        0.05f64..0.6,
        1usize..8,
    )
        .prop_map(|(raw, eps, min_samples)| {
            let h = (eps / 2.0) as f32;
            let pts = raw
                .into_iter()
                .map(|(blob, x, y, z, snap)| {
                    let c = f32::from(blob) * 1.5;
                    let mut p = [c + x * 0.4, y * 0.4, z * 0.4];
                    if snap {
                        for v in &mut p {
                            *v = (*v / h).round() * h;
                        }
                    }
                    p
                })
                .collect();
            (pts, eps, min_samples)
        })
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn dbscan_equals_the_brute_force_definition((points, eps, min_samples) in blob_cloud()) {
        let got = dbscan_full(&points, &DbscanConfig { eps, min_samples });
        let (core, labels) = dbscan_brute(&points, eps, min_samples);
        prop_assert_eq!(&got.core, &core, "core sets");
        prop_assert_eq!(&got.labels, &labels, "labels (core partition, numbering, borders)");
        prop_assert_eq!(got.stats.core, core.iter().filter(|&&c| c).count());
        prop_assert_eq!(got.stats.noise, labels.iter().filter(|&&l| l < 0).count());
    }
}

// ---------------------------------------------------------------------------------------------
// K-means
// ---------------------------------------------------------------------------------------------

fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn kmeans_is_a_deterministic_lloyd_fixed_point(
        points in prop::collection::vec(prop::array::uniform3(-2.0f64..2.0), 1..80),
        k in 0usize..8,
        seed in any::<u64>(),
    ) {
        let r = kmeans(&points, k, seed);
        let k_eff = k.clamp(1, points.len());
        prop_assert_eq!(r.labels.len(), points.len());
        prop_assert_eq!(r.centroids.len(), k_eff);
        prop_assert!(r.labels.iter().all(|&l| (l as usize) < k_eff));
        prop_assert!(r.iterations >= 1 && r.iterations <= MAX_ITER);
        prop_assert_eq!(&r, &kmeans(&points, k, seed), "same seed, same result");
        let inertia: f64 = r.labels.iter().zip(&points).map(|(&l, p)| d2(p, &r.centroids[l as usize])).sum();
        prop_assert!((inertia - r.inertia).abs() <= 1e-9 * (1.0 + inertia));
        if r.iterations < MAX_ITER {
            // Converged: every point is at its nearest centroid (ties to the lowest index) ...
            for (p, &l) in points.iter().zip(&r.labels) {
                let best = (0..k_eff)
                    .min_by(|&a, &b| d2(p, &r.centroids[a]).partial_cmp(&d2(p, &r.centroids[b])).unwrap())
                    .unwrap();
                prop_assert!(
                    d2(p, &r.centroids[l as usize]) <= d2(p, &r.centroids[best]),
                    "point {:?} labelled {} but nearest is {}", p, l, best
                );
            }
            // ... and every non-empty cluster's centroid is its mean.
            for j in 0..k_eff {
                let members: Vec<&[f64; 3]> = points.iter().zip(&r.labels).filter(|&(_, &l)| l as usize == j).map(|(p, _)| p).collect();
                if members.is_empty() || r.iterations == 1 {
                    continue;
                }
                for a in 0..3 {
                    let mean = members.iter().map(|p| p[a]).sum::<f64>() / members.len() as f64;
                    prop_assert!((mean - r.centroids[j][a]).abs() <= 1e-9, "centroid {} axis {}", j, a);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Georeferencing transforms
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn world_from_sensor_and_its_inverse(
        bearing in 0.0f64..360.0,
        slope in -20.0f64..20.0,
        p in prop::array::uniform3(-30.0f64..30.0),
        lever in prop::array::uniform3(-3.0f64..3.0),
        de in -500.0f64..500.0,
        dn in -500.0f64..500.0,
        h in 0.0f64..500.0,
    ) {
        let att = Attitude::from_bearing(bearing, slope);
        let antenna = [300_000.0 + de, 4_600_000.0 + dn, h];
        let r = att.rotation();
        // R is a rotation: orthonormal, determinant +1.
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
                let id = if i == j { 1.0 } else { 0.0 };
                prop_assert!((dot - id).abs() < 1e-12, "R^T R [{}][{}]", i, j);
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        prop_assert!((det - 1.0).abs() < 1e-12);
        let w = apply(&r, p, lever, antenna);
        let iso = world_from_sensor(&att, antenna, lever);
        let wi = iso * nalgebra::Point3::from(p);
        for k in 0..3 {
            prop_assert!((w[k] - wi[k]).abs() < 1e-6, "apply vs Isometry axis {}", k);
        }
        let back = sensor_from_world(&r, w, lever, antenna);
        for k in 0..3 {
            prop_assert!((back[k] - p[k]).abs() < 1e-8, "sensor_from_world ∘ world_from_sensor axis {}", k);
        }
        prop_assert!((att.bearing_deg() - bearing).abs() < 1e-9 || (att.bearing_deg() - bearing).abs() > 360.0 - 1e-9);
        prop_assert!((att.slope_deg() - slope).abs() < 1e-9);
    }

    #[test]
    fn attitude_from_displacement_points_along_travel(
        a in -5.0f64..5.0,
        b in -5.0f64..5.0,
        c in -1.0f64..1.0,
    ) {
        prop_assume!(a.hypot(b) > 1e-3);
        let att = Attitude::from_displacement(a, b, c);
        // The sensor's Z axis (its rotation axis) points along the displacement.
        let r = att.rotation();
        let z = [r[0][2], r[1][2], r[2][2]];
        let n = (a * a + b * b + c * c).sqrt();
        for (k, v) in [a, b, c].iter().enumerate() {
            prop_assert!((z[k] - v / n).abs() < 1e-9, "axis {}: {} vs {}", k, z[k], v / n);
        }
    }

    #[test]
    fn utm_forward_inverse_round_trip(lat in -79.5f64..83.5, lon in -180.0f64..180.0) {
        let zone = UtmZone::of(lat, lon);
        let (e, n) = to_utm(lat, lon, zone);
        let (lat2, lon2) = from_utm(e, n, zone);
        prop_assert!((lat2 - lat).abs() < 1e-9, "lat {} → {}", lat, lat2);
        let dlon = (lon2 - lon + 540.0).rem_euclid(360.0) - 180.0;
        prop_assert!(dlon.abs() < 1e-9, "lon {} → {}", lon, lon2);
        // A point of its own zone lies within the zone's usual easting range.
        prop_assert!((100_000.0..900_000.0).contains(&e), "easting {}", e);
    }
}

// ---------------------------------------------------------------------------------------------
// Cameras
// ---------------------------------------------------------------------------------------------

fn intrinsics() -> impl Strategy<Value = Intrinsics> {
    (
        0usize..5,
        40.0f64..120.0,
        0.9f64..1.1,
        -3.0f64..3.0,
        -3.0f64..3.0,
        prop::array::uniform4(-0.05f64..0.05),
    )
        .prop_map(|(m, f, aspect, dcx, dcy, d)| {
            let (cx, cy) = (32.0 + dcx, 24.0 + dcy);
            match m {
                0 => Intrinsics::new(CameraModel::SimplePinhole, vec![f, cx, cy]),
                1 => Intrinsics::new(CameraModel::Pinhole, vec![f, f * aspect, cx, cy]),
                2 => Intrinsics::new(CameraModel::SimpleRadial, vec![f, cx, cy, d[0]]),
                3 => Intrinsics::new(CameraModel::Radial, vec![f, cx, cy, d[0], d[1] * 0.2]),
                _ => Intrinsics::new(
                    CameraModel::OpenCv,
                    vec![
                        f,
                        f * aspect,
                        cx,
                        cy,
                        d[0],
                        d[1] * 0.2,
                        d[2] * 0.02,
                        d[3] * 0.02,
                    ],
                ),
            }
            .expect("valid intrinsics")
        })
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn camera_unproject_then_project_returns_the_pixel(
        intr in intrinsics(),
        eye in prop::array::uniform3(-5.0f64..5.0),
        look in prop::array::uniform3(-1.0f64..1.0),
        px in 0.0f64..64.0,
        py in 0.0f64..48.0,
        depth in 0.3f64..40.0,
    ) {
        let target = [eye[0] + 3.0 + look[0], eye[1] + look[1], eye[2] + look[2]];
        let cam = Camera::look_at("p.jpg", 64, 48, intr, eye, target, [0.0, 0.0, 1.0]).unwrap();
        let (o, d) = cam.ray([px, py]).expect("undistortion converges inside the image");
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        prop_assert!((n - 1.0).abs() < 1e-12, "unit direction");
        let c = cam.center();
        for k in 0..3 {
            prop_assert!((o[k] - c[k]).abs() < 1e-12);
        }
        let p = [o[0] + depth * d[0], o[1] + depth * d[1], o[2] + depth * d[2]];
        let back = cam.project(p).expect("in front of the camera");
        prop_assert!((back[0] - px).abs() < 1e-6 && (back[1] - py).abs() < 1e-6, "{:?} → {:?}", [px, py], back);
    }

    #[test]
    fn camera_project_then_unproject_lies_on_the_ray(
        intr in intrinsics(),
        rel in prop::array::uniform3(-1.0f64..1.0),
        depth in 0.5f64..30.0,
    ) {
        let cam = Camera::look_at("p.jpg", 64, 48, intr, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]).unwrap();
        // A point near the optical axis (inside the image for these focal lengths).
        let p = [depth, depth * rel[0] * 0.2, depth * rel[1] * 0.15];
        let px = cam.project(p).expect("in front");
        prop_assume!(cam.contains(px));
        let (o, d) = cam.ray(px).expect("undistortion converges");
        let v = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        let t: f64 = (0..3).map(|k| v[k] * d[k]).sum();
        let off: f64 = (0..3).map(|k| (v[k] - t * d[k]).powi(2)).sum::<f64>().sqrt();
        prop_assert!(t > 0.0 && off < 1e-6 * depth, "distance from the ray {}", off);
    }
}

// ---------------------------------------------------------------------------------------------
// Tiling
// ---------------------------------------------------------------------------------------------

/// A photo with disjoint rectangular instances (random scores), and a tiling whose neighbouring
/// tiles overlap by at least one pixel.
fn tiled_photo() -> impl Strategy<Value = (InstanceMask, TilingConfig)> {
    (
        20u32..90,
        20u32..70,
        1u32..4,
        1u32..4,
        0u32..6,
        0u32..6,
        prop::collection::vec(
            (0.0f64..1.0, 0.0f64..1.0, 1u32..25, 1u32..25, 0.0f64..1.0),
            0..12,
        ),
    )
        .prop_map(|(w, h, nx, ny, ex, ey, rects)| {
            let size = |n: u32, extra: u32, full: u32| {
                if n == 1 {
                    full
                } else {
                    (full + 2 * n).div_ceil(n).saturating_add(extra).min(full)
                }
            };
            let cfg = TilingConfig {
                tile_width: size(nx, ex, w),
                tile_height: size(ny, ey, h),
                nx,
                ny,
                merge_threshold: 0.5,
            };
            let mut m = InstanceMask::new(w, h);
            let mut id = 0u16;
            for (fx, fy, rw, rh, score) in rects {
                let x0 = (fx * f64::from(w)) as u32;
                let y0 = (fy * f64::from(h)) as u32;
                let (x1, y1) = ((x0 + rw).min(w), (y0 + rh).min(h));
                if (y0..y1).any(|r| (x0..x1).any(|c| m.get(c, r) != 0)) {
                    continue;
                }
                id += 1;
                for r in y0..y1 {
                    for c in x0..x1 {
                        m.labels[(r * w + c) as usize] = id;
                    }
                }
                m.scores.insert(id, score);
            }
            (m, cfg)
        })
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn cut_then_stitch_is_the_identity_up_to_renumbering((mask, cfg) in tiled_photo()) {
        let tiles = cfg.tiles(mask.width, mask.height).expect("tiling covers the photo");
        let parts = cut_mask(&mask, &tiles);
        let pairs: Vec<_> = tiles.iter().copied().zip(parts).collect();
        let out = stitch_masks(&pairs, mask.width, mask.height, cfg.merge_threshold).unwrap();
        prop_assert_eq!((out.width, out.height), (mask.width, mask.height));
        let mut fwd: BTreeMap<u16, u16> = BTreeMap::new();
        let mut inv: BTreeMap<u16, u16> = BTreeMap::new();
        for (&a, &b) in mask.labels.iter().zip(&out.labels) {
            prop_assert_eq!(a == 0, b == 0, "background kept");
            if a == 0 {
                continue;
            }
            prop_assert_eq!(*fwd.entry(a).or_insert(b), b, "instance {} split", a);
            prop_assert_eq!(*inv.entry(b).or_insert(a), a, "instances merged into {}", b);
        }
        for (&a, &b) in &fwd {
            prop_assert_eq!(out.score(b), mask.score(a), "score of instance {}", a);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Cloud formats
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
struct Columns {
    reflectance: bool,
    rgb: bool,
    time: bool,
    ids: bool,
    extra: bool,
}

fn random_cloud() -> impl Strategy<Value = PointCloud> {
    (
        prop::collection::vec(
            (
                prop::array::uniform3(-50.0f64..50.0),
                0.0f32..255.0,
                any::<[u8; 3]>(),
                0.0f64..0.2,
                any::<(u8, u8, u32, u16, i32, i32)>(),
                -1e6f64..1e6,
            ),
            1..40,
        ),
        any::<bool>(),
        (
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
        ),
    )
        .prop_map(|(rows, geo, (reflectance, rgb, time, ids, extra))| {
            let cols = Columns {
                reflectance,
                rgb,
                time,
                ids,
                extra,
            };
            let n = rows.len();
            let positions: Vec<[f64; 3]> = rows
                .iter()
                .map(|r| {
                    if geo {
                        [300_000.0 + r.0[0], 4_600_000.0 + r.0[1], 200.0 + r.0[2]]
                    } else {
                        r.0
                    }
                })
                .collect();
            let frame = if geo {
                Frame::Utm {
                    zone: 31,
                    north: true,
                }
            } else {
                Frame::Local
            };
            let mut c = PointCloud::from_positions(frame, &positions);
            if cols.reflectance {
                c.reflectance = Some(rows.iter().map(|r| r.1).collect());
            }
            if cols.rgb {
                c.rgb = Some(rows.iter().map(|r| r.2).collect());
            }
            if cols.time {
                c.time_reference = TimeReference::UnixUtc;
                c.time = Some(
                    rows.iter()
                        .enumerate()
                        .map(|(i, r)| 1.533e9 + i as f64 * 1e-3 + r.3)
                        .collect(),
                );
            }
            if cols.ids {
                c.laser_id = Some(rows.iter().map(|r| r.4.0 % 32).collect());
                c.return_type = Some(rows.iter().map(|r| 1 + r.4.1 % 3).collect());
                c.scan_id = Some(rows.iter().map(|r| r.4.2 % 1_000_000).collect());
                c.pass_id = Some(rows.iter().map(|r| r.4.3 % 8).collect());
                c.cluster_id = Some(rows.iter().map(|r| r.4.4.rem_euclid(1000) - 1).collect());
                c.label = Some(rows.iter().map(|r| r.4.5.rem_euclid(20) - 3).collect());
            }
            if cols.extra {
                c.extra.push(ExtraColumn {
                    name: "range_m".into(),
                    values: rows.iter().map(|r| r.5).collect(),
                });
            }
            assert_eq!(c.len(), n);
            c
        })
}

/// Positions within `tol` [m], every other column equal (as the crate's own round-trip tests).
fn same(a: &PointCloud, b: &PointCloud, tol: f64) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.len(), b.len());
    prop_assert_eq!(a.column_names(), b.column_names());
    for i in 0..a.len() {
        let (p, q) = (a.position(i), b.position(i));
        for k in 0..3 {
            prop_assert!(
                (p[k] - q[k]).abs() <= tol,
                "point {} axis {}: {} vs {}",
                i,
                k,
                p[k],
                q[k]
            );
        }
    }
    prop_assert_eq!(&a.reflectance, &b.reflectance);
    prop_assert_eq!(&a.rgb, &b.rgb);
    prop_assert_eq!(&a.time, &b.time);
    prop_assert_eq!(&a.laser_id, &b.laser_id);
    prop_assert_eq!(&a.return_type, &b.return_type);
    prop_assert_eq!(&a.scan_id, &b.scan_id);
    prop_assert_eq!(&a.pass_id, &b.pass_id);
    prop_assert_eq!(&a.cluster_id, &b.cluster_id);
    prop_assert_eq!(&a.label, &b.label);
    prop_assert_eq!(&a.extra, &b.extra);
    Ok(())
}

fn round_trip(
    cloud: &PointCloud,
    name: &str,
    format: Format,
    options: &WriteOptions,
) -> PointCloud {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    pointcloud::io::write_with_options(&p, cloud, Some(format), options).unwrap();
    let back = pointcloud::io::read(&p, Some(format)).unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temp file left beside {name}"
    );
    back
}

proptest! {
    #![proptest_config(config(40))]

    #[test]
    fn ply_round_trips_bit_exactly(cloud in random_cloud()) {
        for format in [Format::Ply, Format::PlyAscii] {
            let back = round_trip(&cloud, "c.ply", format, &WriteOptions::default());
            same(&cloud, &back, 0.0)?;
            prop_assert_eq!(&back.xyz, &cloud.xyz);
            prop_assert_eq!(back.origin, cloud.origin);
            prop_assert_eq!(&back.frame, &cloud.frame);
        }
    }

    #[test]
    fn las_and_laz_round_trip_within_the_scale(cloud in random_cloud(), minor in prop::sample::select(vec![2u8, 4])) {
        let options = WriteOptions { las_minor_version: minor, ..Default::default() };
        for (name, format) in [("c.las", Format::Las), ("c.laz", Format::Laz)] {
            let back = round_trip(&cloud, name, format, &options);
            same(&cloud, &back, options.las_scale / 2.0 + 1e-5)?;
            prop_assert_eq!(&back.frame, &cloud.frame);
        }
    }

    #[test]
    fn mat_round_trip_keeps_every_column(cloud in random_cloud()) {
        let back = round_trip(&cloud, "c.mat", Format::Mat, &WriteOptions::default());
        same(&cloud, &back, 1e-5)?;
    }

    #[test]
    fn txt_with_header_round_trips_to_its_decimals(cloud in random_cloud()) {
        let options = WriteOptions { txt_header: true, ..Default::default() };
        for name in ["c.txt", "c.csv"] {
            let back = round_trip(&cloud, name, Format::Txt, &options);
            // Rounding to 4 decimals (≤ 0.5e-4 m), then the reader's f32 offset from its own
            // origin (≤ half an f32 ulp at 100 m, 3.8e-6 m): one ulp of slack.
            same(&cloud, &back, 0.5e-4 + 7.7e-6)?;
        }
    }

    #[test]
    fn npy_round_trips_xyz_and_reflectance(cloud in random_cloud()) {
        let mut c = PointCloud::from_xyz(Frame::Local, cloud.xyz.clone());
        c.reflectance = cloud.reflectance.clone();
        let back = round_trip(&c, "c.npy", Format::Npy, &WriteOptions::default());
        same(&c, &back, 0.0)?;
    }
}
