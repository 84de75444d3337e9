//! Inputs the fuzzers (`fuzz/`) found crashing a reader: each must now give a value (a cloud or
//! an error), not a panic.

use pointcloud::io::{Format, read};
use std::path::Path;

fn replay(target: &str, format: Format) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target);
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        // A panic inside the reader fails the test; an error naming the file is the expected end.
        if let Err(e) = read(&p, Some(format)) {
            assert!(e.to_string().contains("crash-"), "{e}");
        }
        n += 1;
    }
    assert!(n > 0, "no regression input under {}", dir.display());
}

#[test]
fn ply_with_a_non_ascii_column_name() {
    replay("cloud_ply", Format::Ply);
}

#[test]
fn mat_with_a_non_ascii_variable_name() {
    replay("cloud_mat", Format::Mat);
}

#[test]
fn npy_with_an_empty_descr() {
    replay("cloud_npy", Format::Npy);
}

/// A LAS 1.4 header whose 64-bit point count × record length passes 2^64: `las` overflows on
/// it, so the header check must refuse it first, at the count's offset — not the panic guard.
fn refuses_overflowing_count(target: &str, input: &str, format: Format) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target)
        .join(input);
    let e = read(&p, Some(format))
        .expect_err("an overflowing point count")
        .to_string();
    assert!(e.contains(input), "{e}");
    assert!(e.contains("byte offset 247"), "{e}");
    assert!(e.contains("fit in 2^64 bytes"), "{e}");
    assert!(!e.contains("made the decoder fail"), "{e}");
}

#[test]
fn cloud_las_crash_1e8af42b302258783a47db4ff92cf58120454462() {
    refuses_overflowing_count(
        "cloud_las",
        "crash-1e8af42b302258783a47db4ff92cf58120454462",
        Format::Las,
    );
}

#[test]
fn cloud_laz_crash_fd0ebca515d20aaddd962d3d476b8b4949febcad() {
    refuses_overflowing_count(
        "cloud_laz",
        "crash-fd0ebca515d20aaddd962d3d476b8b4949febcad",
        Format::Laz,
    );
}

/// A LAS 1.4 layered chunk whose extra-bytes layer starts with FF FF FF FF: `laz` 0.12's symbol
/// decoder then indexed past its table (`index out of bounds` in `decoders.rs:171`; the panic
/// guard caught it, libFuzzer aborts on any panic). The layer walk refuses it at the layer.
#[test]
fn cloud_laz_crash_4fb974a9bf730e76856a1a901f5c661353022aea() {
    let input = "crash-4fb974a9bf730e76856a1a901f5c661353022aea";
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions/cloud_laz")
        .join(input);
    let e = read(&p, Some(Format::Laz))
        .expect_err("a corrupt layer")
        .to_string();
    assert!(e.contains(input), "{e}");
    assert!(
        e.contains("starting with an arithmetic code value below FF FF FF FF"),
        "{e}"
    );
    assert!(!e.contains("made the decoder fail"), "{e}");
}
