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
