//! The camera readers on the inputs the fuzzers found hanging or crashing them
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
