//! Masks (PNG + sidecar, COCO polygons and RLE, VIA CSV/JSON), tiling and stitching, RGB-D.

use project::camera::Camera;
use project::mask::{self, InstanceMask, RegionMasks};
use project::rgbd;
use project::tile::{Box2, TilingConfig, cut_mask, stitch_boxes, stitch_masks};

#[test]
fn png_label_images_round_trip_with_sidecar_scores() {
    let dir = tempfile::tempdir().unwrap();
    let mut m = InstanceMask::new(40, 30);
    m.fill_polygon(&[5.0, 20.0, 20.0, 5.0], &[5.0, 5.0, 15.0, 15.0], 300);
    m.scores.insert(300, 0.97);
    let p = dir.path().join("IMG_1.png");
    mask::write_png(&p, &m).unwrap();
    let back = mask::read_png(&p).unwrap();
    assert_eq!(back, m);
    // Pixel centres inside [5, 20) × [5, 15): 15 × 10 pixels.
    assert_eq!(m.labels.iter().filter(|&&l| l == 300).count(), 150);
    let src = mask::open(dir.path()).unwrap();
    assert_eq!(src.stems(), vec!["IMG_1".to_string()]);
    assert_eq!(src.size("IMG_1"), Some((40, 30)));
    let e = src.load("IMG_1", 41, 30).unwrap_err().to_string();
    assert!(e.contains("40×30") && e.contains("41×30"), "{e}");
    std::fs::write(
        dir.path().join("IMG_1.json"),
        r#"{"detections": [{"id": 0, "score": 1}]}"#,
    )
    .unwrap();
    assert!(
        mask::read_png(&p)
            .unwrap_err()
            .to_string()
            .contains("detections[0]")
    );
}

/// pycocotools' `rleToString` for one stored value (a run, or a run's difference to the run two
/// before).
fn rle_char_code(mut x: i64, out: &mut String) {
    loop {
        let mut c = x & 0x1f;
        x >>= 5;
        let more = if c & 0x10 != 0 { x != -1 } else { x != 0 };
        if more {
            c |= 0x20;
        }
        out.push((c as u8 + 48) as char);
        if !more {
            break;
        }
    }
}

#[test]
fn coco_rle_strings_with_huge_runs_are_errors() {
    // 12 characters (60 bits) per run at most: the 13-character run of fuzz
    // masks_coco/crash-2f3b… made the sign extension shift past 64 bits.
    let mut s = String::new();
    rle_char_code(1 << 58, &mut s);
    assert_eq!(s.len(), 12);
    assert_eq!(mask::rle_from_string(&s).unwrap(), vec![1 << 58]);
    let e = mask::rle_from_string("_eimage_idfiN").unwrap_err();
    assert!(e.contains("at most 12 characters"), "{e}");
    // Differences that sum past 2^63 along one chain of runs.
    let mut s = String::new();
    for _ in 0..3 {
        rle_char_code(1, &mut s);
    }
    for _ in 0..70 {
        rle_char_code((1 << 59) - 1, &mut s);
    }
    let e = mask::rle_from_string(&s).unwrap_err();
    assert!(e.contains("RLE runs below 2^63"), "{e}");
    // Runs that sum to a negative count are refused too.
    let mut s = String::new();
    for x in [1, 1, 1, -5] {
        rle_char_code(x, &mut s);
    }
    let e = mask::rle_from_string(&s).unwrap_err();
    assert!(e.contains("non-negative RLE runs, found -4"), "{e}");
}

#[test]
fn coco_rle_string_and_list_and_polygons() {
    // pycocotools' string form: 5 bits per character + 48, continuation bit 0x20, sign bit 0x10;
    // from the 4th run on, each run is stored as the difference to the run two before.
    assert_eq!(mask::rle_from_string("237").unwrap(), vec![2, 3, 7]);
    assert_eq!(mask::rle_from_string("2371").unwrap(), vec![2, 3, 7, 4]);
    // A negative delta: 4th run 1 = 3 + (−2): −2 → 0x1e → char 48 + 30 = 'N'.
    assert_eq!(mask::rle_from_string("237N").unwrap(), vec![2, 3, 7, 1]);
    assert!(mask::rle_from_string("2~").is_err());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("coco.json");
    std::fs::write(
        &p,
        r#"{"images": [{"id": 7, "file_name": "a/IMG_2.JPG", "width": 4, "height": 3}],
        "annotations": [
          {"image_id": 7, "segmentation": {"size": [3, 4], "counts": [2, 3, 7]}, "score": 0.8},
          {"image_id": 7, "segmentation": [[3.0, 0.0, 4.0, 0.0, 4.0, 1.0, 3.0, 1.0]]}]}"#,
    )
    .unwrap();
    let src = mask::open(&p).unwrap();
    let m = src.load("IMG_2", 4, 3).unwrap().unwrap();
    // Column-major: pixels 2,3,4 → (col 0,row 2), (col 1,row 0), (col 1,row 1).
    assert_eq!(m.get(0, 2), 1);
    assert_eq!(m.get(1, 0), 1);
    assert_eq!(m.get(1, 1), 1);
    assert_eq!(m.get(1, 2), 0);
    assert_eq!(m.get(3, 0), 2);
    assert_eq!(m.score(1), 0.8);
    assert!(src.load("IMG_2", 5, 3).is_err());
}

#[test]
fn via_csv_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("via.csv");
    std::fs::write(&csv, "filename,file_size,file_attributes,region_count,region_id,region_shape_attributes,region_attributes\n\
        IMG_3.JPG,1,\"{}\",2,0,\"{\"\"name\"\":\"\"polygon\"\",\"\"all_points_x\"\":[1,9,9,1],\"\"all_points_y\"\":[1,1,5,5]}\",\"{}\"\n\
        IMG_3.JPG,1,\"{}\",2,1,\"{\"\"name\"\":\"\"circle\"\",\"\"cx\"\":15,\"\"cy\"\":10,\"\"r\"\":3}\",\"{\"\"score\"\":\"\"0.7\"\"}\"\n").unwrap();
    let r = RegionMasks::read_via(&csv).unwrap();
    let m = r.rasterize("IMG_3", 20, 15).unwrap().unwrap();
    assert_eq!(m.labels.iter().filter(|&&l| l == 1).count(), 8 * 4);
    let disc = m.labels.iter().filter(|&&l| l == 2).count();
    assert!(
        (disc as f64 - std::f64::consts::PI * 9.0).abs() < 5.0,
        "{disc}"
    );
    assert_eq!(m.score(2), 0.7);
    let js = dir.path().join("via.json");
    std::fs::write(&js, r#"{"_via_img_metadata": {"IMG_4.JPG123": {"filename": "IMG_4.JPG", "size": 123,
        "regions": [{"shape_attributes": {"name": "rect", "x": 2, "y": 3, "width": 4, "height": 2}, "region_attributes": {}}]}}}"#).unwrap();
    let m = mask::open(&js)
        .unwrap()
        .load("IMG_4", 10, 10)
        .unwrap()
        .unwrap();
    assert_eq!(m.labels.iter().filter(|&&l| l == 1).count(), 8);
    std::fs::write(&js, r#"{"IMG_5.JPG": {"filename": "IMG_5.JPG", "regions": [{"shape_attributes": {"name": "point", "cx": 1, "cy": 1}}]}}"#).unwrap();
    assert!(
        mask::open(&js)
            .err()
            .unwrap()
            .to_string()
            .contains("\"point\"")
    );
}

#[test]
fn p7_and_p6_tilings() {
    let t = TilingConfig::p7().tiles(5184, 3456).unwrap();
    assert_eq!(t.len(), 24);
    let xs: Vec<u32> = t.iter().take(6).map(|t| t.x0).collect();
    let ys: Vec<u32> = t.iter().step_by(6).map(|t| t.y0).collect();
    assert_eq!(xs, vec![0, 832, 1664, 2496, 3328, 4160]);
    assert_eq!(ys, vec![0, 811, 1621, 2432]);
    assert_eq!(1024 - (xs[1] - xs[0]), 192);
    assert_eq!(1024 - (ys[1] - ys[0]), 213);
    let t6 = TilingConfig::p6().tiles(1600, 1080).unwrap();
    assert_eq!(t6.len(), 9);
    assert_eq!(548 - t6[1].x0, 22);
    assert!(TilingConfig::p7().tiles(1000, 1000).is_err());
}

#[test]
fn stitching_merges_the_duplicates_of_overlaps() {
    // A photo with two discs; one straddles the vertical overlap of two tiles.
    let (w, h) = (300u32, 200u32);
    let mut photo = InstanceMask::new(w, h);
    let disc = |m: &mut InstanceMask, cx: f64, cy: f64, r: f64, id| {
        let xs: Vec<f64> = (0..48)
            .map(|k| cx + r * (k as f64 / 48.0 * std::f64::consts::TAU).cos())
            .collect();
        let ys: Vec<f64> = (0..48)
            .map(|k| cy + r * (k as f64 / 48.0 * std::f64::consts::TAU).sin())
            .collect();
        m.fill_polygon(&xs, &ys, id);
    };
    disc(&mut photo, 150.0, 100.0, 20.0, 1);
    disc(&mut photo, 40.0, 40.0, 15.0, 2);
    photo.scores.insert(1, 0.9);
    let cfg = TilingConfig {
        tile_width: 180,
        tile_height: 200,
        nx: 2,
        ny: 1,
        merge_threshold: 0.5,
    };
    let tiles = cfg.tiles(w, h).unwrap();
    let cut = cut_mask(&photo, &tiles);
    let back = stitch_masks(
        &tiles.iter().copied().zip(cut).collect::<Vec<_>>(),
        w,
        h,
        0.5,
    )
    .unwrap();
    assert_eq!(back.max_label(), 2, "the straddling disc must be merged");
    // Same partition of pixels as the original.
    for (a, b) in photo.labels.iter().zip(&back.labels) {
        assert_eq!(*a == 0, *b == 0);
    }
    let boxes = stitch_boxes(
        &[
            (
                tiles[0],
                vec![Box2 {
                    x0: 120.0,
                    y0: 80.0,
                    x1: 180.0,
                    y1: 120.0,
                    score: 0.8,
                }],
            ),
            (
                tiles[1],
                vec![Box2 {
                    x0: 10.0,
                    y0: 80.0,
                    x1: 50.0,
                    y1: 120.0,
                    score: 0.9,
                }],
            ),
        ],
        0.5,
    );
    assert_eq!(boxes.len(), 1);
    assert_eq!(
        (boxes[0].x0, boxes[0].x1, boxes[0].score),
        (120.0, 180.0, 0.9)
    );
}

#[test]
fn rgbd_range_correction_projection_and_location_by_hand() {
    // S = E·R²: E = 2 at (1, 2, 2) m → R² = 9 → S = 18.
    assert_eq!(
        rgbd::range_corrected(&[2.0], &[[1.0, 2.0, 2.0]]).unwrap(),
        vec![18.0]
    );
    // A pinhole camera at the origin looking along +z (f = 100, c = (50, 40), 100×80).
    let cam = Camera::new(
        "k.png",
        100,
        80,
        project::Intrinsics::pinhole(100.0, 100.0, 50.0, 40.0),
        nalgebra::Isometry3::identity(),
    )
    .unwrap();
    // (0.1, −0.05, 2) → u = 50 + 100·0.05 = 55, v = 40 − 2.5 = 37.5 → pixel (55, 37);
    // a farther point on the same pixel loses the z-buffer.
    let mut cloud = pointcloud::PointCloud::from_positions(
        pointcloud::Frame::Local,
        &[[0.1, -0.05, 2.0], [0.2, -0.1, 4.0]],
    );
    cloud.rgb = Some(vec![[10, 20, 30], [1, 1, 1]]);
    let p = rgbd::project_cloud(&cloud, &[7.0, 9.0], &cam, 0).unwrap();
    let k = 37 * 100 + 55;
    assert_eq!((p.rgb[k], p.s[k], p.point[k]), ([10, 20, 30], 7.0, 0));
    assert!((p.d[k] - 2.0).abs() < 1e-6);
    assert_eq!(p.point.iter().filter(|&&i| i != u32::MAX).count(), 1);
    assert_eq!(
        rgbd::normalize(&[1.0, 3.0, f64::NAN, 2.0], rgbd::NormRange::MinMax),
        vec![0, 255, 0, 128]
    );
    // Location: a sphere of points at z = 2 plus a background plane at z = 3 inside the box.
    let mut pts = Vec::new();
    for i in 0..200 {
        let a = i as f64 * 0.7;
        let b = (i as f64 / 200.0 - 0.5) * 3.0;
        pts.push([
            0.04 * b.cos() * a.cos(),
            0.04 * b.cos() * a.sin(),
            2.0 - 0.04 * b.sin().abs(),
        ]);
        pts.push([
            (i % 20) as f64 * 0.01 - 0.1,
            (i / 20) as f64 * 0.01 - 0.05,
            3.0,
        ]);
    }
    let cloud = pointcloud::PointCloud::from_positions(pointcloud::Frame::Local, &pts);
    let d = rgbd::locate_boxes(
        &cloud,
        &cam,
        &[Box2 {
            x0: 47.0,
            y0: 37.0,
            x1: 53.0,
            y1: 43.0,
            score: 0.9,
        }],
        &rgbd::LocateConfig::default(),
    );
    let d = d[0].as_ref().unwrap();
    assert!(
        d.point_indices.iter().all(|&i| i % 2 == 0),
        "background taken"
    );
    assert!(d.centroid[2] < 2.0 && d.centroid[2] > 1.95);
    let dir = tempfile::tempdir().unwrap();
    let img = rgbd::FiveChannel::new(2, 1, &[1, 2, 3, 4, 5, 6], &[7, 8], &[9, 10]).unwrap();
    rgbd::write_training_tile(dir.path(), "t", &img, &[]).unwrap();
    let npy = std::fs::read(dir.path().join("t.npy")).unwrap();
    assert_eq!(&npy[npy.len() - 10..], &[1, 2, 3, 7, 9, 4, 5, 6, 8, 10]);
    assert_eq!(npy.len() % 64, 10, "header padded to 64 bytes");
}
