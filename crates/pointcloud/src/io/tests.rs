//! Round trips and malformed inputs of every format.

use super::*;
use crate::cloud::{ExtraColumn, Frame, PointCloud, TimeReference};
use std::path::PathBuf;

/// A deterministic xorshift generator (no dependency needed for test data).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A georeferenced cloud with every column.
fn full_cloud(n: usize, seed: u64) -> PointCloud {
    let mut r = Rng(seed | 1);
    let positions: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            [
                300_000.0 + 40.0 * r.unit(),
                4_600_000.0 + 40.0 * r.unit(),
                200.0 + 4.0 * r.unit(),
            ]
        })
        .collect();
    let mut c = PointCloud::from_positions(
        Frame::Utm {
            zone: 31,
            north: true,
        },
        &positions,
    );
    c.time_reference = TimeReference::UnixUtc;
    c.reflectance = Some((0..n).map(|_| (100.0 * r.unit()) as f32).collect());
    c.rgb = Some(
        (0..n)
            .map(|_| [r.next() as u8, r.next() as u8, r.next() as u8])
            .collect(),
    );
    c.time = Some(
        (0..n)
            .map(|i| 1.533e9 + i as f64 * 1.1e-6 + r.unit() * 1e-7)
            .collect(),
    );
    c.laser_id = Some((0..n).map(|_| (r.next() % 16) as u8).collect());
    c.return_type = Some((0..n).map(|_| 1 + (r.next() % 3) as u8).collect());
    c.scan_id = Some((0..n).map(|i| (i / 1000) as u32 + 70_000).collect());
    c.pass_id = Some((0..n).map(|_| (r.next() % 4) as u16).collect());
    c.cluster_id = Some((0..n).map(|_| (r.next() % 50) as i32 - 1).collect());
    c.label = Some((0..n).map(|_| (r.next() % 10) as i32 - 3).collect());
    c.extra.push(ExtraColumn {
        name: "azimuth_deg".into(),
        values: (0..n).map(|_| 360.0 * r.unit()).collect(),
    });
    c.extra.push(ExtraColumn {
        name: "distance_m".into(),
        values: (0..n).map(|_| 0.5 + 5.0 * r.unit()).collect(),
    });
    c
}

/// A sensor-frame cloud with reflectance only.
fn sensor_cloud(n: usize, seed: u64) -> PointCloud {
    let mut r = Rng(seed | 1);
    let xyz = (0..n)
        .map(|_| {
            [
                (8.0 * r.unit() - 4.0) as f32,
                (10.0 * r.unit()) as f32,
                (3.0 * r.unit() - 1.0) as f32,
            ]
        })
        .collect();
    let mut c = PointCloud::from_xyz(Frame::Sensor, xyz);
    c.reflectance = Some((0..n).map(|_| (r.next() % 101) as f32).collect());
    c
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Positions equal within `tol` [m], every other column equal.
fn assert_same(a: &PointCloud, b: &PointCloud, tol: f64) {
    assert_eq!(a.len(), b.len(), "point count");
    assert_eq!(a.column_names(), b.column_names(), "columns");
    for i in 0..a.len() {
        let (p, q) = (a.position(i), b.position(i));
        for k in 0..3 {
            assert!(
                (p[k] - q[k]).abs() <= tol,
                "point {i} axis {k}: {} vs {}",
                p[k],
                q[k]
            );
        }
    }
    assert_eq!(a.reflectance, b.reflectance, "reflectance");
    assert_eq!(a.rgb, b.rgb, "rgb");
    assert_eq!(a.time, b.time, "time");
    assert_eq!(a.laser_id, b.laser_id, "laser_id");
    assert_eq!(a.return_type, b.return_type, "return_type");
    assert_eq!(a.scan_id, b.scan_id, "scan_id");
    assert_eq!(a.pass_id, b.pass_id, "pass_id");
    assert_eq!(a.cluster_id, b.cluster_id, "cluster_id");
    assert_eq!(a.label, b.label, "label");
    assert_eq!(a.extra, b.extra, "extra columns");
}

fn roundtrip(
    cloud: &PointCloud,
    name: &str,
    format: Option<Format>,
    options: &WriteOptions,
) -> PointCloud {
    let dir = tmp();
    let p = dir.path().join(name);
    write_with_options(&p, cloud, format, options).unwrap();
    let back = read(&p, format).unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temp file left"
    );
    back
}

#[test]
fn ply_binary_and_ascii_roundtrip_exactly() {
    for cloud in [full_cloud(3000, 1), sensor_cloud(3000, 2)] {
        for (name, f) in [("a.ply", None), ("b.ply", Some(Format::PlyAscii))] {
            let back = roundtrip(&cloud, name, f, &WriteOptions::default());
            assert_same(&cloud, &back, 0.0);
            assert_eq!(back.origin, cloud.origin);
            assert_eq!(back.xyz, cloud.xyz, "f32 offsets bit-exact");
            assert_eq!(back.frame, cloud.frame);
            assert_eq!(back.time_reference, cloud.time_reference);
        }
    }
}

#[test]
fn las_and_laz_roundtrip() {
    let scale = WriteOptions::default().las_scale;
    for minor in [2u8, 4] {
        for name in ["a.las", "b.laz"] {
            let o = WriteOptions {
                las_minor_version: minor,
                ..Default::default()
            };
            for cloud in [full_cloud(3000, 3), sensor_cloud(1000, 4)] {
                let back = roundtrip(&cloud, name, None, &o);
                // Quantised to the LAS scale, then to f32 offsets.
                assert_same(&cloud, &back, scale / 2.0 + 1e-5);
                assert_eq!(back.frame, cloud.frame, "{name} 1.{minor}");
                assert_eq!(back.origin, cloud.origin);
            }
        }
    }
}

#[test]
fn las_crs_is_standard_wkt_or_geotiff() {
    let cloud = full_cloud(10, 5);
    let dir = tmp();
    for minor in [2u8, 4] {
        let p = dir.path().join(format!("c{minor}.las"));
        let o = WriteOptions {
            las_minor_version: minor,
            ..Default::default()
        };
        write_with_options(&p, &cloud, None, &o).unwrap();
        let r = ::las::Reader::from_path(&p).unwrap();
        let h = r.header();
        assert_eq!(h.version().minor, minor);
        if minor == 4 {
            let wkt = String::from_utf8_lossy(h.get_wkt_crs_bytes().unwrap()).into_owned();
            assert!(wkt.contains("UTM zone 31N"), "{wkt}");
        } else {
            let g = h.all_vlrs().find(|v| v.record_id == 34735).unwrap();
            assert_eq!(super::las::epsg_from_geotiff(&g.data), Some(32631));
        }
        // Intensity holds round(R·256).
        let mut r = r;
        let p0 = r.read_point().unwrap().unwrap();
        let want = (f64::from(cloud.reflectance.as_ref().unwrap()[0]) * 256.0).round() as u16;
        assert_eq!(p0.intensity, want);
        assert_eq!(p0.gps_time, Some(cloud.time.as_ref().unwrap()[0]));
        // Every record as the `las` crate decodes it agrees with ours (hand-written records).
        let mut rest = vec![p0];
        r.read_all_points_into(&mut rest).unwrap();
        assert_eq!(r.header().number_of_points(), 10);
        let b = r.header().bounds();
        let (lo, hi) = cloud.bounds().unwrap();
        assert!((b.min.x - lo[0]).abs() < 1e-4 && (b.max.z - hi[2]).abs() < 1e-4);
        let ours = read(&p, None).unwrap();
        for (i, q) in rest.iter().enumerate() {
            let pos = ours.position(i);
            assert!(
                (q.x - pos[0]).abs() < 1e-6
                    && (q.y - pos[1]).abs() < 1e-6
                    && (q.z - pos[2]).abs() < 1e-6
            );
            let c = cloud.rgb.as_ref().unwrap()[i];
            assert_eq!(q.color.unwrap().red, u16::from(c[0]) * 257);
            assert_eq!(q.user_data, cloud.laser_id.as_ref().unwrap()[i]);
            assert_eq!(q.point_source_id, cloud.pass_id.as_ref().unwrap()[i]);
            assert_eq!((q.return_number, q.number_of_returns), (1, 1));
            let refl = f32::from_le_bytes(q.extra_bytes[..4].try_into().unwrap());
            assert_eq!(refl, cloud.reflectance.as_ref().unwrap()[i]);
        }
    }
}

#[test]
fn mat_roundtrip_keeps_every_column() {
    let cloud = full_cloud(2000, 6);
    let back = roundtrip(&cloud, "Tree01_H1_n_E.mat", None, &WriteOptions::default());
    assert_same(&cloud, &back, 1e-5);
    let cloud = sensor_cloud(500, 7);
    let back = roundtrip(&cloud, "s.mat", None, &WriteOptions::default());
    assert_same(&cloud, &back, 0.0);
}

#[test]
fn npy_roundtrip() {
    let cloud = sensor_cloud(2000, 8);
    let back = roundtrip(&cloud, "a.npy", None, &WriteOptions::default());
    assert_same(&cloud, &back, 0.0);
    // Without names, other columns come back as numbers in column_names() order.
    let cloud = full_cloud(500, 9);
    let back = roundtrip(&cloud, "b.npy", None, &WriteOptions::default());
    assert_eq!(back.len(), cloud.len());
    let n_cols = cloud.column_names().len() + 2; // rgb is three columns
    assert_eq!(back.column_names().len(), 4 + (n_cols - 4));
    assert_eq!(back.reflectance, cloud.reflectance);
    assert_eq!(
        back.extra("col_5").unwrap()[7],
        f64::from(cloud.rgb.as_ref().unwrap()[7][0])
    );
    for i in 0..cloud.len() {
        for k in 0..3 {
            assert!((back.position(i)[k] - cloud.position(i)[k]).abs() < 1e-5);
        }
    }
}

#[test]
fn txt_and_csv_roundtrip() {
    let with_header = WriteOptions {
        txt_header: true,
        ..Default::default()
    };
    let cloud = full_cloud(1500, 10);
    for name in ["a.txt", "a.csv", "a.xyz"] {
        let back = roundtrip(&cloud, name, None, &with_header);
        assert_same(&cloud, &back, 0.5e-4 + 1e-6);
        assert_eq!(back.frame, cloud.frame);
    }
    // Headerless X Y Z R (LFuji) and x y z R G B (Fuji-SfM).
    let mut s = sensor_cloud(700, 11);
    let back = roundtrip(&s, "l.txt", None, &WriteOptions::default());
    assert_same(&s, &back, 0.5e-4 + 1e-6);
    s.reflectance = None;
    s.rgb = Some((0..700).map(|i| [(i % 256) as u8, 3, 255]).collect());
    let back = roundtrip(&s, "f.txt", None, &WriteOptions::default());
    assert_same(&s, &back, 0.5e-4 + 1e-6);
    let d = tmp();
    let p = d.path().join("c.csv");
    write(&p, &s, None).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        text.lines().next().unwrap().split(',').count() == 6,
        "csv uses commas"
    );
}

#[test]
fn csv_always_has_a_header_row_txt_only_when_asked() {
    let cloud = full_cloud(300, 12);
    let names = cloud.column_names();
    let header = "x,y,z,reflectance,red,green,blue,time,laser_id,return_type,scan_id,pass_id,cluster_id,label,azimuth_deg,distance_m";
    // CSV, default options: the header row first, no comment line, and every name read back.
    let d = tmp();
    let p = d.path().join("c.csv");
    write(&p, &cloud, None).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().next(), Some(header));
    assert!(!text.contains('#'), "no comment in a plain CSV");
    let back = read(&p, None).unwrap();
    assert_eq!(back.column_names(), names);
    assert!(!back.column_names().iter().any(|n| n.starts_with("col_")));
    assert_same(&cloud, &back, 0.5e-4 + 1e-5);
    // CSV with txt_header: the metadata comment, then the same header row; the frame survives.
    let with_header = WriteOptions {
        txt_header: true,
        ..Default::default()
    };
    write_with_options(&p, &cloud, None, &with_header).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("# fruitcloud {"));
    assert_eq!(lines.next(), Some(header));
    assert_eq!(read(&p, None).unwrap().frame, cloud.frame);
    // TXT and XYZ: bare numbers by default (GRAP, CloudCompare), a header row when asked.
    for name in ["t.txt", "t.xyz"] {
        let p = d.path().join(name);
        write(&p, &cloud, None).unwrap();
        let first = std::fs::read_to_string(&p).unwrap();
        let first = first.lines().next().unwrap().to_string();
        assert!(
            first.split(' ').all(|f| f.parse::<f64>().is_ok()),
            "{name}: {first}"
        );
        write_with_options(&p, &cloud, None, &with_header).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().nth(1), Some(header.replace(',', " ").as_str()));
        assert_eq!(read(&p, None).unwrap().column_names(), names, "{name}");
    }
}

#[test]
fn header_names_never_split_or_comment() {
    // Extra names a PLY or LAS may carry but a delimited header row cannot: spaces, the
    // delimiter, `#`. Each becomes `_`, and the header reads back to as many columns.
    let mut cloud = sensor_cloud(50, 13);
    for name in ["range m", "a,b", "c#d", "e;f"] {
        cloud.extra.push(ExtraColumn {
            name: name.into(),
            values: (0..50).map(|i| i as f64 * 0.5).collect(),
        });
    }
    let d = tmp();
    for (file, options) in [
        ("n.csv", WriteOptions::default()),
        (
            "n.txt",
            WriteOptions {
                txt_header: true,
                ..Default::default()
            },
        ),
        (
            "s.txt",
            WriteOptions {
                txt_header: true,
                txt_delimiter: ";".into(),
                ..Default::default()
            },
        ),
    ] {
        let p = d.path().join(file);
        write_with_options(&p, &cloud, None, &options).unwrap();
        let back = read(&p, None).unwrap();
        assert_eq!(
            back.column_names(),
            ["x", "y", "z", "reflectance", "range_m", "a_b", "c_d", "e_f"],
            "{file}"
        );
        assert_eq!(back.extra("a_b"), cloud.extra("a,b"), "{file}");
    }
}

#[test]
fn txt_reads_lfuji_and_fuji_sfm_layouts() {
    let dir = tmp();
    let p = dir.path().join("t.txt");
    std::fs::write(
        &p,
        "# comment\n1.5 2.5 3.5 61.0 7\n\n2 3 4 70 8 # trailing\n",
    )
    .unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.column_names(), ["x", "y", "z", "reflectance", "col_5"]);
    assert_eq!(c.reflectance, Some(vec![61.0, 70.0]));
    assert_eq!(c.extra("col_5"), Some(&[7.0, 8.0][..]));
    std::fs::write(&p, "1 2 3 255 0 12\n4 5 6 1 2 3\n").unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.rgb, Some(vec![[255, 0, 12], [1, 2, 3]]));
    // A header overrides the heuristic.
    std::fs::write(&p, "x,y,z,nx,ny,nz\n1,2,3,0,0,1\n").unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.column_names(), ["x", "y", "z", "nx", "ny", "nz"]);
    std::fs::write(&p, "//X;Y;Z;Intensity\n1;2;3;9\n").unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.reflectance, Some(vec![9.0]));
}

#[test]
fn ply_reads_foreign_layouts() {
    let dir = tmp();
    let p = dir.path().join("f.ply");
    // Big-endian, a face element before the vertices, a list property, ushort colour.
    let mut b = b"ply\r\nformat binary_big_endian 1.0\r\ncomment other tool\r\nelement face 2\r\nproperty list uchar int vertex_indices\r\nelement vertex 2\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty ushort red\r\nproperty ushort green\r\nproperty ushort blue\r\nproperty list uchar float junk\r\nproperty float scalar_Intensity\r\nend_header\r\n".to_vec();
    for f in [[0i32, 1, 2], [2, 1, 0]] {
        b.push(3);
        for v in f {
            b.extend_from_slice(&v.to_be_bytes());
        }
    }
    for (i, p) in [[1.0f64, 2.0, 3.0], [4.0, 5.0, 6.0]].iter().enumerate() {
        for v in p {
            b.extend_from_slice(&v.to_be_bytes());
        }
        for c in [65535u16, 257, 0] {
            b.extend_from_slice(&c.to_be_bytes());
        }
        b.push(i as u8);
        for _ in 0..i {
            b.extend_from_slice(&1.0f32.to_be_bytes());
        }
        b.extend_from_slice(&(40.0f32 + i as f32).to_be_bytes());
    }
    b.extend_from_slice(b"trailing element data is not read");
    std::fs::write(&p, &b).unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c.position(1), [4.0, 5.0, 6.0]);
    assert_eq!(c.rgb, Some(vec![[255, 1, 0], [255, 1, 0]]));
    assert_eq!(c.reflectance, Some(vec![40.0, 41.0]));
}

fn expect_format_err(p: &std::path::Path, format: Option<Format>, needle: &str) -> String {
    let e = read(p, format).expect_err("malformed input must fail");
    assert!(e.is_format(), "{e}");
    let msg = e.to_string();
    let name = p.file_name().unwrap().to_string_lossy().into_owned();
    assert!(msg.contains(&name), "message names the file: {msg}");
    assert!(msg.contains(needle), "message contains {needle:?}: {msg}");
    assert!(msg.contains("expected"), "{msg}");
    msg
}

fn written(dir: &std::path::Path, name: &str, cloud: &PointCloud) -> (PathBuf, Vec<u8>) {
    let p = dir.join(name);
    write(&p, cloud, None).unwrap();
    let b = std::fs::read(&p).unwrap();
    (p, b)
}

#[test]
fn malformed_inputs_name_file_and_location() {
    let dir = tmp();
    let d = dir.path();
    let cloud = sensor_cloud(100, 12);
    // PLY: truncated binary, wrong magic, bad property type, non-numeric ascii.
    let (p, b) = written(d, "t.ply", &cloud);
    std::fs::write(&p, &b[..b.len() - 7]).unwrap();
    expect_format_err(&p, None, "byte offset");
    std::fs::write(&p, b"plx\nformat ascii 1.0\n").unwrap();
    expect_format_err(&p, None, "line 1");
    std::fs::write(
        &p,
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n1\n",
    )
    .unwrap();
    expect_format_err(&p, None, "line 4");
    std::fs::write(&p, b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n1 two 3\n").unwrap();
    expect_format_err(&p, None, "line 9");
    std::fs::write(&p, b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n").unwrap();
    expect_format_err(&p, None, "truncated");
    // LAS: truncated, wrong signature.
    let (p, b) = written(d, "t.las", &cloud);
    std::fs::write(&p, &b[..b.len() - 10]).unwrap();
    let m = expect_format_err(&p, None, "byte offset");
    assert!(m.contains("truncated"), "{m}");
    let mut bad = b.clone();
    bad[..4].copy_from_slice(b"LASX");
    std::fs::write(&p, &bad).unwrap();
    expect_format_err(&p, None, "byte offset 0");
    std::fs::write(&p, &b[..100]).unwrap();
    expect_format_err(&p, None, "byte offset");
    // MAT: truncated, wrong endian indicator.
    let (p, b) = written(d, "t.mat", &cloud);
    std::fs::write(&p, &b[..b.len() / 2]).unwrap();
    expect_format_err(&p, None, "truncated");
    let mut bad = b.clone();
    bad[126..128].copy_from_slice(b"XX");
    std::fs::write(&p, &bad).unwrap();
    expect_format_err(&p, None, "byte offset 126");
    // TXT: non-numeric row, wrong column count.
    let p = d.join("t.txt");
    std::fs::write(&p, "1 2 3 4\n5 6 x 8\n").unwrap();
    let m = expect_format_err(&p, None, "line 2");
    assert!(m.contains("column 3"), "{m}");
    std::fs::write(&p, "1 2 3 4\n5 6 7\n").unwrap();
    let m = expect_format_err(&p, None, "line 2");
    assert!(m.contains("4 fields"), "{m}");
    std::fs::write(&p, "a,b,c\n1,2,3\n").unwrap();
    expect_format_err(&p, None, "line 1");
    // NPY: truncated, bad magic, wrong shape.
    let (p, b) = written(d, "t.npy", &cloud);
    std::fs::write(&p, &b[..b.len() - 3]).unwrap();
    expect_format_err(&p, None, "truncated");
    std::fs::write(&p, b"NUMPY\x01\x00\x00\x00").unwrap();
    expect_format_err(&p, None, "byte offset 0");
}

/// Truncations and byte flips of valid files never panic and never allocate wildly.
#[test]
fn corrupted_files_never_panic() {
    let dir = tmp();
    let cloud = full_cloud(200, 13);
    let mut r = Rng(99);
    let opts_txt = WriteOptions {
        txt_header: true,
        ..Default::default()
    };
    for (name, f) in [
        ("c.ply", None),
        ("c_ascii.ply", Some(Format::PlyAscii)),
        ("c.las", None),
        ("c.laz", None),
        ("c.mat", None),
        ("c.npy", None),
        ("c.txt", None),
    ] {
        let p = dir.path().join(name);
        write_with_options(&p, &cloud, f, &opts_txt).unwrap();
        let good = std::fs::read(&p).unwrap();
        let q = dir.path().join(format!("bad_{name}"));
        for trial in 0..60 {
            let mut b = good.clone();
            if trial % 3 == 0 {
                b.truncate((r.next() as usize) % b.len());
            } else {
                for _ in 0..1 + trial % 5 {
                    let i = (r.next() as usize)
                        % b.len().min(if trial % 2 == 0 { 400 } else { usize::MAX });
                    b[i] = r.next() as u8;
                }
            }
            std::fs::write(&q, &b).unwrap();
            let _ = read(&q, f);
        }
    }
}

#[test]
fn convert_streams_ply_to_las_with_progress() {
    let dir = tmp();
    let cloud = full_cloud(150_000, 14);
    let a = dir.path().join("a.ply");
    write(&a, &cloud, None).unwrap();
    let b = dir.path().join("b.las");
    let mut calls = Vec::new();
    let s = convert(&a, None, &b, None, &WriteOptions::default(), &mut |d, t| {
        calls.push((d, t))
    })
    .unwrap();
    assert_eq!(s.points, 150_000);
    assert!(calls.len() >= 3, "progress per chunk: {calls:?}");
    assert_eq!(*calls.last().unwrap(), (150_000, Some(150_000)));
    let back = read(&b, None).unwrap();
    assert_same(
        &cloud,
        &back,
        WriteOptions::default().las_scale / 2.0 + 1e-5,
    );
    // A failed read leaves no output.
    let bytes = std::fs::read(&a).unwrap();
    std::fs::write(&a, &bytes[..bytes.len() / 2]).unwrap();
    let c = dir.path().join("c.las");
    assert!(convert(&a, None, &c, None, &WriteOptions::default(), &mut |_, _| {}).is_err());
    assert!(!c.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

/// 2M points through LAS and PLY (the scale the issue asks for).
#[test]
fn two_million_points_las_and_ply() {
    let cloud = full_cloud(2_000_000, 15);
    let back = roundtrip(&cloud, "big.ply", None, &WriteOptions::default());
    assert_same(&cloud, &back, 0.0);
    drop(back);
    let back = roundtrip(&cloud, "big.las", None, &WriteOptions::default());
    assert_same(
        &cloud,
        &back,
        WriteOptions::default().las_scale / 2.0 + 1e-5,
    );
}

#[test]
fn empty_clouds_roundtrip() {
    let mut c = sensor_cloud(0, 16);
    c.reflectance = Some(vec![]);
    for name in ["e.ply", "e.las", "e.laz", "e.mat", "e.npy", "e.txt"] {
        let back = roundtrip(&c, name, None, &WriteOptions::default());
        assert_eq!(back.len(), 0, "{name}");
    }
}

/// The bytes of the per-value writers before the bulk encoders (issue 21): one value at a time
/// through `columns::value`, converted as each format's field type.
fn reference_records(c: &PointCloud, ply_double_xyz: Option<bool>) -> Vec<u8> {
    use super::columns::{Col, cloud_columns, extra_indices, value};
    let cols = cloud_columns(c);
    let idx = extra_indices(c, &cols);
    let mut b = Vec::new();
    for i in 0..c.len() {
        for (j, col) in cols.iter().enumerate() {
            let v = value(c, col, idx[j], i);
            let Some(double) = ply_double_xyz else {
                b.extend_from_slice(&v.to_le_bytes());
                continue;
            };
            match col {
                Col::X | Col::Y | Col::Z if !double => {
                    b.extend_from_slice(&(v as f32).to_le_bytes())
                }
                Col::Reflectance => b.extend_from_slice(&(v as f32).to_le_bytes()),
                Col::Red | Col::Green | Col::Blue | Col::LaserId | Col::ReturnType => {
                    b.push(v as u8)
                }
                Col::ScanId => b.extend_from_slice(&(v as u32).to_le_bytes()),
                Col::PassId => b.extend_from_slice(&(v as u16).to_le_bytes()),
                Col::ClusterId | Col::Label => b.extend_from_slice(&(v as i32).to_le_bytes()),
                _ => b.extend_from_slice(&v.to_le_bytes()),
            }
        }
    }
    b
}

#[test]
fn bulk_binary_writers_give_the_per_value_bytes_on_any_thread_count() {
    // More points than one encoding task and than one write block, with every column, written
    // in two chunks; with 1 and 3 threads.
    let n = 70_001;
    let georef = full_cloud(n, 21);
    let mut sensor = sensor_cloud(n, 22);
    sensor.xyz[5] = [-0.0, 0.0, -0.0];
    for (cloud, name) in [(&georef, "g"), (&sensor, "s")] {
        let double = cloud.origin != [0.0; 3];
        let mut outs = Vec::new();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let dir = tmp();
            let bytes: Vec<Vec<u8>> = pool.install(|| {
                ["a.ply", "a.npy"]
                    .iter()
                    .map(|f| {
                        let p = dir.path().join(f);
                        let mut w =
                            create_writer(&p, None, cloud, n as u64, &WriteOptions::default())
                                .unwrap();
                        let head: Vec<usize> = (0..40_000).collect();
                        let tail: Vec<usize> = (40_000..n).collect();
                        w.write_chunk(&cloud.select(&head)).unwrap();
                        w.write_chunk(&cloud.select(&tail)).unwrap();
                        w.finish().unwrap();
                        std::fs::read(&p).unwrap()
                    })
                    .collect()
            });
            outs.push(bytes);
        }
        assert_eq!(outs[0], outs[1], "{name}: 1 and 3 threads");
        let (ply, npy) = (&outs[0][0], &outs[0][1]);
        let want = reference_records(cloud, Some(double));
        assert_eq!(
            &ply[ply.len() - want.len()..],
            &want[..],
            "{name}: PLY records"
        );
        let want = reference_records(cloud, None);
        assert_eq!(
            &npy[npy.len() - want.len()..],
            &want[..],
            "{name}: NPY records"
        );
        // And the readers' column-by-column blocks give the cloud back exactly.
        let dir = tmp();
        for f in ["b.ply", "b.npy", "b.txt"] {
            let p = dir.path().join(f);
            write(&p, cloud, None).unwrap();
            let back = read(&p, None).unwrap();
            assert_eq!(back.len(), n, "{f}");
            if f == "b.ply" {
                assert_same(cloud, &back, 0.0);
            }
        }
    }
}

#[test]
fn txt_blocks_keep_line_numbers_and_rows_before_a_bad_line() {
    // Several parse tasks and blocks (> 4 MiB), comments, blank and CRLF lines; a bad line deep
    // in the file is reported with its own line number after the rows before it.
    let dir = tmp();
    let p = dir.path().join("big.txt");
    let mut s = String::from("# comment\nx y z reflectance\n");
    let rows = 200_000;
    for i in 0..rows {
        s.push_str(&format!("{}.25 {} {}.5 {}\r\n", i, i % 7, i % 3, i % 100));
        if i % 1000 == 0 {
            s.push_str("\n# a comment line\n");
        }
    }
    std::fs::write(&p, &s).unwrap();
    let c = read(&p, None).unwrap();
    assert_eq!(c.len(), rows);
    assert_eq!(c.position(123_456), [123_456.25, 4.0, 0.5]);
    assert_eq!(c.reflectance.as_ref().unwrap()[99_999], 99.0);
    // The bad line: its number counted through every kind of line.
    let bad_row: usize = 150_000;
    let line = 3 + bad_row + 2 * bad_row.div_ceil(1000);
    let mut lines: Vec<&str> = s.split('\n').collect();
    let owned = "1 2 oops 4".to_string();
    lines[line - 1] = &owned;
    std::fs::write(&p, lines.join("\n")).unwrap();
    let m = expect_format_err(&p, None, &format!("line {line}"));
    assert!(m.contains("column 3"), "{m}");
    let mut r = open_reader(&p, None).unwrap();
    let first = r.read_chunk(bad_row).unwrap();
    assert_eq!(first.len(), bad_row, "rows before the bad line come first");
    assert!(r.read_chunk(10).is_err());
    // Invalid UTF-8 on a line of a later block.
    let mut b = s.clone().into_bytes();
    let at = b.len() - 10;
    b[at] = 0xff;
    std::fs::write(&p, &b).unwrap();
    expect_format_err(&p, None, "UTF-8");
}
