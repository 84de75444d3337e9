//! The camera and mask readers on the inputs the fuzzers found hanging or crashing them
//! (`fuzz/regressions/`): each must end quickly in an error naming the file and the place.

use std::path::Path;
use std::time::Instant;

fn input(target: &str, name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target)
        .join(name)
}

/// Camera IMG_0001's `<transform>` is no rotation times a scale (one entry is -6.7e16): it made
/// `UnitQuaternion::from_matrix` iterate for more than 10 s; now it is refused at once.
#[test]
fn metashape_xml_timeout_e74e7471a18e5749de0308c2ae5e57968b993126() {
    let name = "timeout-e74e7471a18e5749de0308c2ae5e57968b993126";
    let t0 = Instant::now();
    let e = project::camera::metashape::read_xml(&input("metashape_xml", name))
        .expect_err("a non-rotation camera transform")
        .to_string();
    let secs = t0.elapsed().as_secs_f64();
    assert!(secs < 1.0, "{secs:.1} s for 1.6 kB");
    assert!(e.contains(name), "{e}");
    assert!(e.contains("IMG_0001"), "{e}");
    assert!(e.contains("a rotation times a scale in <transform>"), "{e}");
}

/// A chunk `<rotation>` that is no rotation is refused the same way (it would hang the same
/// quaternion conversion once multiplied into every camera).
#[test]
fn metashape_xml_chunk_rotation_must_be_a_rotation() {
    let d = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(input(
        "metashape_xml",
        "timeout-e74e7471a18e5749de0308c2ae5e57968b993126",
    ))
    .unwrap();
    let bad = src.replace(
        "<rotation locked=\"false\">1.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 1.0</rotation>",
        "<rotation locked=\"false\">1.0 3.0 0.0 0.0 1.0 0.0 0.0 0.0 1.0</rotation>",
    );
    assert_ne!(bad, src);
    let p = d.path().join("cameras.xml");
    std::fs::write(&p, bad).unwrap();
    let e = project::camera::metashape::read_xml(&p)
        .expect_err("a skewed chunk rotation")
        .to_string();
    assert!(e.contains("cameras.xml"), "{e}");
    assert!(e.contains("a rotation matrix"), "{e}");
}

/// A COCO RLE string with a run of 13 characters: the sign extension of its last character
/// shifted -1 by 65 bits (`attempt to shift left with overflow` in `mask::rle_from_string`).
#[test]
fn masks_coco_crash_2f3b7e9e6ae0160f346c7561b6085b3b3bb8e031() {
    let name = "crash-2f3b7e9e6ae0160f346c7561b6085b3b3bb8e031";
    let e = project::mask::RegionMasks::read_coco(&input("masks_coco", name))
        .expect_err("an RLE run of 13 characters")
        .to_string();
    assert!(e.contains(name), "{e}");
    assert!(e.contains("annotations[0].segmentation.counts"), "{e}");
    assert!(e.contains("RLE runs of at most 12 characters"), "{e}");
}
