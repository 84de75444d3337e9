//! Seed corpora, made with fruitcloud's own writers (never copied from recordings): small but
//! valid files of every format, so the fuzzer starts inside each parser's deep paths.
//! [`write_all`] writes them to `<dir>/<target>/<name>`; the `make_seeds` target calls it.

use crate::join;
use pcap_velodyne::encode::{
    BlockData, ChannelReturn, McapWriter, NavSatFix, PcapWriter, encode_data_packet,
    encode_position_packet, nmea_gprmc,
};
use pcap_velodyne::types::{DATA_PACKET_BYTES, DEFAULT_DATA_PORT, DEFAULT_POSITION_PORT};
use pcap_velodyne::{Model, PpsStatus, ReturnMode};
use pointcloud::{ExtraColumn, Frame, GtFruit, PointCloud, TimeReference};
use project::camera::{Camera, CameraModel, CameraSet, Intrinsics, SparsePoint};
use project::mask::InstanceMask;
use std::io::Cursor;
use std::path::Path;

/// One seed: target, file name, bytes.
pub type Seed = (&'static str, String, Vec<u8>);

/// 2016-10-05 09:00 UTC.
const T0: f64 = 1_475_658_000.0;

fn packets(model: Model, mode: ReturnMode, n: usize) -> Vec<(f64, [u8; DATA_PACKET_BYTES])> {
    (0..n)
        .map(|k| {
            let mut blocks = [BlockData::default(); 12];
            for (b, blk) in blocks.iter_mut().enumerate() {
                // Dual mode: blocks in pairs with one azimuth.
                let slot = if mode == ReturnMode::Dual { b / 2 } else { b };
                blk.azimuth_centideg = ((k * 12 + slot) * 40 % 36000) as u16;
                for (c, ch) in blk.channels.iter_mut().enumerate() {
                    *ch = ChannelReturn {
                        distance_m: if (c + b + k) % 7 == 0 {
                            0.0
                        } else {
                            1.0 + ((c * 13 + b * 7 + k) % 90) as f32 * 0.05
                        },
                        reflectivity: ((c * 11 + k) % 256) as u8,
                    };
                }
            }
            let t_us = (k as f64 * 1327.104) as u32;
            (
                T0 + k as f64 * 1.327104e-3,
                encode_data_packet(&blocks, t_us, mode, model),
            )
        })
        .collect()
}

fn position(t: f64) -> [u8; 512] {
    let us = ((t - (t / 3600.0).floor() * 3600.0) * 1e6) as u32;
    encode_position_packet(us, PpsStatus::Locked, &nmea_gprmc(t, 41.61, 0.63))
}

/// A classic pcap of `pk` with a position packet every 25 data packets.
fn pcap(pk: &[(f64, [u8; DATA_PACKET_BYTES])]) -> Vec<u8> {
    let mut w = PcapWriter::new(Vec::new()).expect("pcap header");
    for (i, (t, p)) in pk.iter().enumerate() {
        if i % 25 == 0 {
            w.write_udp(*t, DEFAULT_POSITION_PORT, &position(*t))
                .expect("record");
        }
        w.write_udp(*t, DEFAULT_DATA_PORT, p).expect("record");
    }
    w.finish().expect("pcap")
}

/// The same records as pcapng: a section header, one Ethernet interface (µs), one enhanced packet
/// block per frame (the classic pcap's frames, re-framed).
fn pcapng_from_pcap(pcap: &[u8]) -> Vec<u8> {
    fn block(out: &mut Vec<u8>, ty: u32, body: &[u8]) {
        let pad = (4 - body.len() % 4) % 4;
        let len = (12 + body.len() + pad) as u32;
        out.extend_from_slice(&ty.to_le_bytes());
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(body);
        out.extend(std::iter::repeat_n(0u8, pad));
        out.extend_from_slice(&len.to_le_bytes());
    }
    let mut out = Vec::new();
    let mut shb = Vec::new();
    shb.extend_from_slice(&0x1a2b_3c4du32.to_le_bytes());
    shb.extend_from_slice(&1u16.to_le_bytes());
    shb.extend_from_slice(&0u16.to_le_bytes());
    shb.extend_from_slice(&(-1i64).to_le_bytes());
    block(&mut out, 0x0a0d_0d0a, &shb);
    let mut idb = Vec::new();
    idb.extend_from_slice(&1u16.to_le_bytes()); // LINKTYPE_ETHERNET
    idb.extend_from_slice(&0u16.to_le_bytes());
    idb.extend_from_slice(&65535u32.to_le_bytes());
    block(&mut out, 1, &idb);
    let mut off = 24;
    while off + 16 <= pcap.len() {
        let u = |o: usize| u32::from_le_bytes(pcap[o..o + 4].try_into().expect("4 bytes"));
        let (sec, usec, incl, orig) = (u(off), u(off + 4), u(off + 8), u(off + 12));
        let frame = &pcap[off + 16..off + 16 + incl as usize];
        let ts = u64::from(sec) * 1_000_000 + u64::from(usec);
        let mut epb = Vec::new();
        epb.extend_from_slice(&0u32.to_le_bytes());
        epb.extend_from_slice(&((ts >> 32) as u32).to_le_bytes());
        epb.extend_from_slice(&(ts as u32).to_le_bytes());
        epb.extend_from_slice(&incl.to_le_bytes());
        epb.extend_from_slice(&orig.to_le_bytes());
        epb.extend_from_slice(frame);
        let pad = (4 - frame.len() % 4) % 4;
        epb.extend(std::iter::repeat_n(0u8, pad));
        block(&mut out, 6, &epb);
        off += 16 + incl as usize;
    }
    out
}

fn fix(t: f64, k: usize) -> NavSatFix {
    NavSatFix {
        stamp_unix_s: t,
        status: 2,
        service: 1,
        latitude_deg: 41.61 + k as f64 * 1e-6,
        longitude_deg: 0.63,
        altitude_m: 250.0,
        position_covariance: [0.0004, 0.0, 0.0, 0.0, 0.0004, 0.0, 0.0, 0.0, 0.0009],
        position_covariance_type: 2,
    }
}

fn mcap(pk: &[(f64, [u8; DATA_PACKET_BYTES])], per_scan: usize, fixes: usize) -> Vec<u8> {
    let mut w = McapWriter::new(Cursor::new(Vec::new()), "/velodyne_packets", "/gnss/fix")
        .expect("mcap header");
    for (k, chunk) in pk.chunks(per_scan.max(1)).enumerate() {
        w.write_scan(chunk[0].0, "velodyne", chunk).expect("scan");
        if k < fixes {
            w.write_navsatfix(&fix(chunk[0].0, k), "gps").expect("fix");
        }
    }
    for k in pk.len().div_ceil(per_scan.max(1))..fixes {
        w.write_navsatfix(&fix(T0 + k as f64 * 0.05, k), "gps")
            .expect("fix");
    }
    w.finish().expect("mcap").into_inner()
}

fn velodyne_records(pk: &[(f64, [u8; DATA_PACKET_BYTES])]) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, (t, p)) in pk.iter().enumerate() {
        if i % 10 == 0 {
            out.push(1);
            out.extend_from_slice(&0u16.to_le_bytes());
            out.extend_from_slice(&position(*t));
        }
        out.push(0);
        out.extend_from_slice(&1u16.to_le_bytes());
        out.extend_from_slice(p);
    }
    out
}

fn sample_cloud(n: usize, georeferenced: bool) -> PointCloud {
    let xyz: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let f = i as f32;
            [f * 0.01, (f * 0.37).sin(), 1.0 + (f * 0.11).cos()]
        })
        .collect();
    let mut c = PointCloud::from_xyz(
        if georeferenced {
            Frame::Utm {
                zone: 31,
                north: true,
            }
        } else {
            Frame::Sensor
        },
        xyz,
    );
    if georeferenced {
        c.origin = [300_000.0, 4_610_000.0, 200.0];
    }
    c.reflectance = Some((0..n).map(|i| (i % 100) as f32 * 0.5).collect());
    c.time = Some((0..n).map(|i| T0 + i as f64 * 1e-4).collect());
    c.time_reference = TimeReference::UnixUtc;
    c.laser_id = Some((0..n).map(|i| (i % 16) as u8).collect());
    c.return_type = Some((0..n).map(|i| 1 + (i % 3) as u8).collect());
    c.scan_id = Some((0..n).map(|i| (i / 10) as u32).collect());
    c.extra.push(ExtraColumn {
        name: "range".into(),
        values: (0..n).map(|i| 2.0 + i as f64 * 0.001).collect(),
    });
    c
}

fn with_temp<T>(f: impl FnOnce(&Path) -> T) -> T {
    let dir = std::env::temp_dir().join(format!("fruitcloud-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("seed scratch directory");
    let r = f(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    r
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn clouds(seeds: &mut Vec<Seed>) {
    with_temp(|dir| {
        let small = sample_cloud(5, false);
        let geo = sample_cloud(40, true);
        let mut plain =
            PointCloud::from_xyz(Frame::Unknown, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        plain.reflectance = Some(vec![10.0, 20.0]);
        let mut rgb = PointCloud::from_xyz(Frame::Local, vec![[0.5, 0.25, 0.125]; 3]);
        rgb.rgb = Some(vec![[255, 0, 0], [0, 255, 0], [0, 0, 255]]);
        for (target, ext, format) in [
            ("cloud_las", "las", pointcloud::io::Format::Las),
            ("cloud_laz", "laz", pointcloud::io::Format::Laz),
            ("cloud_ply", "ply", pointcloud::io::Format::Ply),
            ("cloud_ply", "ply", pointcloud::io::Format::PlyAscii),
            ("cloud_mat", "mat", pointcloud::io::Format::Mat),
            ("cloud_txt", "txt", pointcloud::io::Format::Txt),
            ("cloud_npy", "npy", pointcloud::io::Format::Npy),
        ] {
            for (name, cloud) in [
                ("small", &small),
                ("geo", &geo),
                ("plain", &plain),
                ("rgb", &rgb),
            ] {
                let p = dir.join(format!("{name}.{ext}"));
                pointcloud::io::write(&p, cloud, Some(format))
                    .unwrap_or_else(|e| panic!("seed {target}/{name}: {e}"));
                seeds.push((target, format!("{name}-{format:?}.{ext}"), read(&p)));
            }
        }
        let mut opts = pointcloud::io::WriteOptions {
            las_minor_version: 2,
            ..Default::default()
        };
        let p = dir.join("geo12.las");
        pointcloud::io::write_with_options(&p, &geo, None, &opts).expect("LAS 1.2 seed");
        seeds.push(("cloud_las", "geo-1.2.las".into(), read(&p)));
        opts.txt_header = true;
        opts.txt_delimiter = ",".into();
        let p = dir.join("geo.csv");
        pointcloud::io::write_with_options(&p, &geo, None, &opts).expect("CSV seed");
        seeds.push(("cloud_txt", "geo-header.csv".into(), read(&p)));
    });
}

fn cameras() -> CameraSet {
    let mk = |name: &str, intr: Intrinsics, eye: [f64; 3]| {
        Camera::look_at(name, 64, 48, intr, eye, [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]).expect("camera")
    };
    let radial = Intrinsics::new(
        CameraModel::from_name("RADIAL").expect("model"),
        vec![50.0, 32.0, 24.0, 0.01, -0.001],
    )
    .expect("radial");
    CameraSet {
        cameras: vec![
            mk(
                "IMG_0001.jpg",
                Intrinsics::pinhole(50.0, 51.0, 32.0, 24.0),
                [3.0, 0.0, 1.0],
            ),
            mk("photos/IMG_0002.jpg", radial, [0.0, 3.0, 1.2]),
        ],
        points: (0..4)
            .map(|i| SparsePoint {
                id: i + 1,
                xyz: [0.1 * i as f64, 0.0, 1.0],
                rgb: [200, 30, 30],
                error: 0.5,
            })
            .collect(),
        skipped: Vec::new(),
    }
}

fn sfm(seeds: &mut Vec<Seed>) {
    with_temp(|dir| {
        let set = cameras();
        let t = dir.join("text");
        project::camera::colmap::write_text(&t, &set).expect("COLMAP text seed");
        let parts: Vec<Vec<u8>> = ["cameras.txt", "images.txt", "points3D.txt"]
            .iter()
            .map(|f| read(&t.join(f)))
            .collect();
        seeds.push((
            "colmap_text",
            "model".into(),
            join(&parts.iter().map(Vec::as_slice).collect::<Vec<_>>()),
        ));
        let b = dir.join("bin");
        project::camera::colmap::write_binary(&b, &set).expect("COLMAP binary seed");
        let parts: Vec<Vec<u8>> = ["cameras.bin", "images.bin", "points3D.bin"]
            .iter()
            .map(|f| read(&b.join(f)))
            .collect();
        seeds.push((
            "colmap_binary",
            "model".into(),
            join(&parts.iter().map(Vec::as_slice).collect::<Vec<_>>()),
        ));

        let x = dir.join("cameras.xml");
        let pinhole_only = &set.cameras[..1];
        let sim = project::camera::metashape::Similarity {
            scale: 2.0,
            translation: [300_000.0, 4_610_000.0, 200.0],
            ..Default::default()
        };
        project::camera::metashape::write_xml(&x, &set.cameras, &sim).expect("Metashape seed");
        seeds.push(("metashape_xml", "chunk.xml".into(), read(&x)));
        project::camera::metashape::write_xml(&x, pinhole_only, &Default::default())
            .expect("Metashape seed");
        seeds.push(("metashape_xml", "one.xml".into(), read(&x)));

        // Bundler: principal point at the centre, f = fx = fy.
        let bcams: Vec<Camera> = set
            .cameras
            .iter()
            .map(|c| {
                let mut c = c.clone();
                c.intrinsics = Intrinsics::new(
                    CameraModel::from_name("RADIAL").expect("model"),
                    vec![50.0, 32.0, 24.0, 0.02, 0.0],
                )
                .expect("radial");
                c
            })
            .collect();
        let (o, l) = (dir.join("bundle.out"), dir.join("list.txt"));
        project::camera::bundler::write_out(&o, &l, &bcams, &set.points).expect("Bundler seed");
        seeds.push(("bundler", "bundle".into(), join(&[&read(&o), &read(&l)])));
    });
}

const COCO: &str = r#"{"images": [{"id": 1, "file_name": "IMG_0001.jpg", "width": 64, "height": 48},
 {"id": 2, "file_name": "dir/IMG_0002.jpg", "width": 64, "height": 48}],
 "annotations": [
  {"id": 1, "image_id": 1, "category_id": 1, "segmentation": [[10, 10, 30, 10, 30, 25, 10, 25]], "score": 0.97},
  {"id": 2, "image_id": 1, "category_id": 1, "segmentation": {"size": [48, 64], "counts": [100, 20, 28, 20, 2904]}},
  {"id": 3, "image_id": 2, "category_id": 1, "segmentation": {"size": [48, 64], "counts": "PP0b0N2O1N1000000"}, "score": 0.4}],
 "categories": [{"id": 1, "name": "apple"}]}"#;

const VIA_JSON: &str = r#"{"_via_settings": {}, "_via_img_metadata": {"IMG_0001.jpg123": {"filename": "IMG_0001.jpg", "size": 123, "regions": [
 {"shape_attributes": {"name": "polygon", "all_points_x": [5, 20, 12], "all_points_y": [5, 6, 30]}, "region_attributes": {"score": "0.9"}},
 {"shape_attributes": {"name": "rect", "x": 30, "y": 10, "width": 10, "height": 8}, "region_attributes": {}},
 {"shape_attributes": {"name": "circle", "cx": 50, "cy": 30, "r": 6}, "region_attributes": {"score": 0.6}},
 {"shape_attributes": {"name": "ellipse", "cx": 20, "cy": 40, "rx": 8, "ry": 4, "theta": 0.5}, "region_attributes": {}}]}}}"#;

const VIA1_JSON: &str = r#"{"IMG_0002.jpg4567": {"fileref": "", "size": 4567, "filename": "IMG_0002.jpg", "base64_img_data": "", "file_attributes": {},
 "regions": {"0": {"shape_attributes": {"name": "polygon", "all_points_x": [1, 60, 30], "all_points_y": [1, 2, 45]}, "region_attributes": {}}}}}"#;

const VIA_CSV: &str = "filename,file_size,file_attributes,region_count,region_id,region_shape_attributes,region_attributes\n\
IMG_0001.jpg,123,\"{}\",2,0,\"{\"\"name\"\":\"\"polygon\"\",\"\"all_points_x\"\":[5,20,12],\"\"all_points_y\"\":[5,6,30]}\",\"{\"\"score\"\":\"\"0.8\"\"}\"\n\
IMG_0001.jpg,123,\"{}\",2,1,\"{\"\"name\"\":\"\"circle\"\",\"\"cx\"\":40,\"\"cy\"\":20,\"\"r\"\":5}\",\"{}\"\n\
IMG_0002.jpg,456,\"{}\",0,0,\"{}\",\"{}\"\n";

fn masks(seeds: &mut Vec<Seed>) {
    seeds.push((
        "masks_coco",
        "instances.json".into(),
        COCO.as_bytes().to_vec(),
    ));
    seeds.push((
        "masks_via_json",
        "via2.json".into(),
        VIA_JSON.as_bytes().to_vec(),
    ));
    seeds.push((
        "masks_via_json",
        "via1.json".into(),
        VIA1_JSON.as_bytes().to_vec(),
    ));
    seeds.push((
        "masks_via_csv",
        "via.csv".into(),
        VIA_CSV.as_bytes().to_vec(),
    ));
    with_temp(|dir| {
        for (name, max_id) in [("label8", 3u16), ("label16", 300)] {
            let mut m = InstanceMask::new(32, 24);
            for id in 1..=3 {
                let x0 = f64::from(id) * 7.0;
                m.fill_polygon(
                    &[x0, x0 + 6.0, x0 + 3.0],
                    &[2.0, 4.0, 20.0],
                    if id == 3 { max_id } else { id },
                );
            }
            m.scores.insert(1, 0.9);
            let p = dir.join(format!("{name}.png"));
            project::mask::write_png(&p, &m).expect("label PNG seed");
            let side = p.with_extension("json");
            let png = read(&p);
            seeds.push(("label_png", format!("{name}-png"), png.clone()));
            if side.exists() {
                seeds.push((
                    "label_png",
                    format!("{name}-with-sidecar"),
                    join(&[&png, &read(&side)]),
                ));
            }
        }
    });
}

fn gnss(seeds: &mut Vec<Seed>) {
    let epochs: Vec<sim::gnss::Epoch> = (0..30)
        .map(|k| {
            let p = [
                301_000.0 + k as f64 * 0.00625,
                4_609_000.0,
                250.0 + (k % 3) as f64 * 0.01,
            ];
            sim::gnss::Epoch {
                unix_s: T0 + k as f64 * 0.05,
                truth: p,
                measured: p,
            }
        })
        .collect();
    with_temp(|dir| {
        let p = dir.join("track.txt");
        sim::gnss::write_grap_txt(&p, &epochs, 2.0).expect("GRAP TXT seed");
        seeds.push(("gnss_grap_txt", "track.txt".into(), read(&p)));
        let p = dir.join("track.nmea");
        sim::gnss::write_nmea(&p, &epochs, 31).expect("NMEA seed");
        let nmea = read(&p);
        seeds.push(("gnss_nmea", "track.nmea".into(), nmea.clone()));
        seeds.push((
            "velodyne_packet",
            "nmea-lines".into(),
            nmea[..nmea.len().min(200)].to_vec(),
        ));
    });
    let mut csv = String::from("time,easting [m],northing [m],height [m]\n");
    let mut geo = String::from("timestamp;lat;lon;alt\n");
    let mut tod = String::from("hhmmss,e,n,h\n");
    for (k, e) in epochs.iter().enumerate() {
        csv += &format!(
            "{:.3},{:.3},{:.3},{:.3}\n",
            e.unix_s, e.measured[0], e.measured[1], e.measured[2]
        );
        geo += &format!(
            "2016-10-05T09:00:{:06.3}Z;41.61{:04};0.63;250.0\n",
            k as f64 * 0.05,
            k
        );
        tod += &format!(
            "{:.2},{:.3},{:.3},{:.3}\n",
            90000.0 + k as f64 * 0.05,
            e.measured[0],
            e.measured[1],
            e.measured[2]
        );
    }
    seeds.push(("gnss_csv", "unix-utm.csv".into(), csv.into_bytes()));
    seeds.push(("gnss_csv", "iso-geo.csv".into(), geo.into_bytes()));
    seeds.push(("gnss_csv", "hhmmss.csv".into(), tod.into_bytes()));
    seeds.push(("gnss_navsatfix", "fixes.mcap".into(), mcap(&[], 1, 20)));
}

/// Every seed.
pub fn all() -> Vec<Seed> {
    let mut s: Vec<Seed> = Vec::new();
    let vlp = packets(Model::Vlp16, ReturnMode::Strongest, 80);
    let dual = packets(Model::Vlp16, ReturnMode::Dual, 12);
    let hdl = packets(Model::Hdl32e, ReturnMode::Last, 12);
    let v32 = packets(Model::Vlp32c, ReturnMode::Strongest, 12);
    for (name, pk) in [
        ("vlp16-3", &vlp[..3]),
        ("vlp16-80", &vlp[..]),
        ("vlp16-dual", &dual[..]),
        ("hdl32e", &hdl[..]),
        ("vlp32c", &v32[..]),
    ] {
        let p = pcap(pk);
        s.push(("capture_pcap", format!("{name}.pcap"), p.clone()));
        s.push((
            "capture_pcapng",
            format!("{name}.pcapng"),
            pcapng_from_pcap(&p),
        ));
        s.push(("capture_mcap", format!("{name}.mcap"), mcap(pk, 4, 2)));
        s.push((
            "velodyne_packet",
            name.to_string(),
            velodyne_records(&pk[..pk.len().min(12)]),
        ));
    }
    let calib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/pcap-velodyne/calibrations");
    for f in ["vlp16.csv", "vlp16_hires.csv", "hdl32e.csv", "vlp32c.csv"] {
        s.push(("velodyne_calibration", f.into(), read(&calib.join(f))));
    }
    clouds(&mut s);
    with_temp(|dir| {
        let fruit = GtFruit {
            name: "fruit_0001".into(),
            center: [301_000.5, 4_609_000.25, 251.5],
            bbox_min: [301_000.46, 4_609_000.21, 251.46],
            bbox_max: [301_000.54, 4_609_000.29, 251.54],
        };
        let p = dir.join("fruit_0001.txt");
        pointcloud::gt::write_annotation(&p, &fruit).expect("annotation seed");
        s.push(("grap_annotation", "fruit_0001.txt".into(), read(&p)));
        let counts = pointcloud::FieldCounts {
            trees: vec![("Tree01".into(), 120), ("Tree02".into(), 87)],
        };
        let p = dir.join("field_counts.csv");
        counts.write(&p).expect("field counts seed");
        s.push(("grap_annotation", "field_counts.csv".into(), read(&p)));
    });
    sfm(&mut s);
    masks(&mut s);
    gnss(&mut s);
    s
}

/// Writes every seed to `<dir>/<target>/<name>`; returns how many.
pub fn write_all(dir: &Path) -> std::io::Result<usize> {
    let seeds = all();
    for (target, name, bytes) in &seeds {
        let d = dir.join(target);
        std::fs::create_dir_all(&d)?;
        std::fs::write(d.join(name), bytes)?;
    }
    Ok(seeds.len())
}
