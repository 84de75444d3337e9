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
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            assert!(e.to_string().contains(&name), "{e}");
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

/// A LAZ chunk table declaring 2812782503 chunks: `laz` 0.12 reserved 16 bytes for each (a
/// 45 GB allocation, an abort). The chunk count is refused first: each chunk starts with a raw
/// 48-byte point, and 299 bytes of point data come before the table.
#[test]
fn cloud_laz_crash_370580d69866e7af10eea70d4dd8c006c75e966c() {
    let input = "crash-370580d69866e7af10eea70d4dd8c006c75e966c";
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions/cloud_laz")
        .join(input);
    let e = read(&p, Some(Format::Laz))
        .expect_err("an impossible chunk count")
        .to_string();
    assert!(e.contains(input), "{e}");
    assert!(e.contains("byte offset 2035"), "{e}");
    assert!(
        e.contains("a LAZ chunk table of at most 7 chunks") && e.contains("2812782503 chunks"),
        "{e}"
    );
}

fn regression_error(target: &str, input: &str, format: Format) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target)
        .join(input);
    let e = read(&p, Some(format))
        .expect_err("a hostile input")
        .to_string();
    assert!(e.contains(input), "{e}");
    e
}

/// An npy of shape (0, 2^64 − 1): the unnamed column layout overflowed its capacity (a panic).
/// A row of K values must now fit in the file, even for N = 0.
#[test]
fn cloud_npy_crash_d180e83ff196fad7eac934ed243f8a9ecb0e4c36() {
    let e = regression_error(
        "cloud_npy",
        "crash-d180e83ff196fad7eac934ed243f8a9ecb0e4c36",
        Format::Npy,
    );
    assert!(
        e.contains("a row of K values of 8 bytes within the file of 135 bytes"),
        "{e}"
    );
}

/// A MAT variable of 0×10944768 (an empty matrix with 11 million columns): the column layout
/// grew past libFuzzer's 2 GB limit. Numeric variables now have at most 65536 columns.
#[test]
fn cloud_mat_oom_ecfb3e18f5459d033792b7a1d510bffb1559858d() {
    let e = regression_error(
        "cloud_mat",
        "oom-ecfb3e18f5459d033792b7a1d510bffb1559858d",
        Format::Mat,
    );
    assert!(e.contains("a matrix of at most 65536 columns"), "{e}");
}

/// Corrupt Point14 data on which `laz` 0.12 multiplies a GPS time difference by 500 in `i32`
/// (`point6.rs:788`): with overflow checks (this debug build, cargo-fuzz) a panic, which the
/// reader's guard turns into a format error; release builds wrap as LASzip does. Either way no
/// panic leaves the reader.
#[test]
fn cloud_laz_crash_1769bd425712db7c862967f48cbcb9613dca8d68() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions/cloud_laz/crash-1769bd425712db7c862967f48cbcb9613dca8d68");
    if let Err(e) = read(&p, Some(Format::Laz)) {
        assert!(e.to_string().contains("crash-1769"), "{e}");
    }
}

/// Corrupt Point14 data on which `laz` 0.12's arithmetic decoder reads a 16-bit symbol of 2^16 or
/// more (`decoders.rs:284`, `debug_assert!(sym < (1 << 16))`): with debug assertions (this test
/// build, cargo-fuzz) a panic, which the reader's guard turns into a format error; a release
/// build truncates the symbol as LASzip does and ends in `point record 0 of 40 … failed to fill
/// whole buffer`. Either way an error naming the file, and no panic leaves the reader.
#[test]
fn cloud_laz_crash_a99d573110faebe56679ead921bdd44ea0208ff8() {
    let e = regression_error(
        "cloud_laz",
        "crash-a99d573110faebe56679ead921bdd44ea0208ff8",
        Format::Laz,
    );
    assert!(e.contains("crash-a99d"), "{e}");
}

/// A LASzip VLR whose items do not describe the point record: a Point14 item of 23 bytes (30
/// by definition) and 18 extra bytes, 41 bytes for a 48-byte record. `laz` 0.12 split each
/// record by the item sizes and panicked (`mid > len` in `byteslice.rs:75`, release builds too).
/// Refused at the item's size field, as LASzip's own item check does.
#[test]
fn cloud_laz_crash_2e9d3c7086c8aae37783317b6649deb5cea3cfe6() {
    let e = regression_error(
        "cloud_laz",
        "crash-2e9d3c7086c8aae37783317b6649deb5cea3cfe6",
        Format::Laz,
    );
    assert!(e.contains("byte offset 2397"), "{e}");
    assert!(
        e.contains("expected a LASzip Point14 item (type 10) of 30 bytes, found 23 bytes"),
        "{e}"
    );
}

/// A 2 kB TXT file whose header line holds ~1500 empty names: each repeat searched for a free
/// `_k` suffix from `_2` through a list, O(k³) in all (over 10 s with debug assertions, the
/// fuzzer's timeout). Now a quick error (the header names no x) with the same unique names.
#[test]
fn cloud_txt_timeout_d39d83296aaf6fbfdfb7629e287475e634feeb94() {
    let t0 = std::time::Instant::now();
    let e = regression_error(
        "cloud_txt",
        "timeout-d39d83296aaf6fbfdfb7629e287475e634feeb94",
        Format::Txt,
    );
    let secs = t0.elapsed().as_secs_f64();
    assert!(secs < 1.0, "{secs:.2} s for 2 kB");
    assert!(e.contains("line 1"), "{e}");
    assert!(
        e.contains("a header row naming columns x, y and z (no column x)"),
        "{e}"
    );
}

/// A LAZ file with variable-size chunks (chunk size 0) whose chunk table is empty, for 2 points:
/// `laz` 0.12 looked the first chunk's point count up in the table (`index out of bounds: the
/// len is 0 but the index is 0`, `sequential/decompression.rs:153`). Refused at the point data.
#[test]
fn cloud_laz_crash_a521e6e7363a458c07df4125bd0da53f53e0dcde() {
    let e = regression_error(
        "cloud_laz",
        "crash-a521e6e7363a458c07df4125bd0da53f53e0dcde",
        Format::Laz,
    );
    assert!(e.contains("byte offset 906"), "{e}");
    assert!(
        e.contains("a LAZ chunk table of variable-size chunks holding the header's 2 points"),
        "{e}"
    );
    assert!(e.contains("found 0 chunks of 0 points"), "{e}");
}

/// A LASzip VLR with no items whose user id is `laszip encoded\0\x80`: `las` reads user ids up
/// to the first NUL and took it for the LASzip VLR, while the item check wanted all-zero padding
/// and skipped it; `laz` 0.12 then panicked (`There should be at least one LazItem`). Refused at
/// the item count, as `crash-cb1d…`.
#[test]
fn cloud_laz_crash_d5d1568ee7c3d29d348cadb7ca400c9c417cc41b() {
    let e = regression_error(
        "cloud_laz",
        "crash-d5d1568ee7c3d29d348cadb7ca400c9c417cc41b",
        Format::Laz,
    );
    assert!(e.contains("byte offset 636"), "{e}");
    assert!(
        e.contains("a LASzip VLR declaring at least one item"),
        "{e}"
    );
}

/// A LAS 1.4 extended VLR declaring 8.4e18 bytes: `las` 0.9 sized its buffer by it (an abort).
/// Refused at the EVLR's record length field.
#[test]
fn cloud_las_crash_7112c1c2b1ba92edd174f6a6d92e505c017cef2a() {
    let e = regression_error(
        "cloud_las",
        "crash-7112c1c2b1ba92edd174f6a6d92e505c017cef2a",
        Format::Las,
    );
    assert!(e.contains("an extended VLR ending within the file"), "{e}");
}

/// A LASzip VLR declaring no items: `laz` 0.12 panicked (`There should be at least one
/// LazItem`). Refused at the item count.
#[test]
fn cloud_laz_crash_cb1d79cbdec3d19bc0ba4d5cf300a0b11cc8ba45() {
    let e = regression_error(
        "cloud_laz",
        "crash-cb1d79cbdec3d19bc0ba4d5cf300a0b11cc8ba45",
        Format::Laz,
    );
    assert!(
        e.contains("a LASzip VLR declaring at least one item"),
        "{e}"
    );
}

/// A LAZ file declaring LASzip v3 (layered) items with the pointwise compressor (1): `laz` 0.12
/// then reads the layer sizes 4 bytes off from where the chunk walk checks them and zero-fills
/// a 4 GiB layer (out of memory under libFuzzer's 2 GB limit). Refused at the compressor field.
#[test]
fn cloud_laz_oom_45b3fb1c26cdcc54d859880950a93fa97b039ba0() {
    let e = regression_error(
        "cloud_laz",
        "oom-45b3fb1c26cdcc54d859880950a93fa97b039ba0",
        Format::Laz,
    );
    assert!(
        e.contains("a chunked LASzip compressor (2 or 3) for LASzip v3 items")
            && e.contains("compressor 1"),
        "{e}"
    );
}

/// A layered LAZ file of 5 points with a fixed chunk size of 1 whose first chunk stores a count of
/// 5: `laz` 0.12 ignores that count and starts a chunk per point, so the layer walk, which
/// counted by it, stopped after the first chunk while `laz` zero-filled a 4 GiB layer of a later
/// one (out of memory; a release `fruitcloud convert` peaked at 4.1 GB). The walk now counts
/// chunks as `laz` does and refuses the chunk whose layers run past the file.
#[test]
fn cloud_laz_oom_173be5d77767a9088f2d9799f4ccabd205fe8b6b() {
    let e = regression_error(
        "cloud_laz",
        "oom-173be5d77767a9088f2d9799f4ccabd205fe8b6b",
        Format::Laz,
    );
    assert!(
        e.contains("byte offset 2007") && e.contains("the head of LAZ chunk 1"),
        "{e}"
    );
}

/// A LAZ chunk table whose arithmetic-coded entries start with the code value FF FF FF FF: `laz`
/// 0.12's symbol decoder then indexed past its table while the las reader opened the file
/// (`index out of bounds` in `decoders.rs:171`, release builds too; the panic guard caught it).
/// Refused at the table's first code bytes, before `las` opens the file.
#[test]
fn cloud_laz_crash_1c0b4d22aa6c1bd0281bbbdb0b3503fa4e1c1c19() {
    let e = regression_error(
        "cloud_laz",
        "crash-1c0b4d22aa6c1bd0281bbbdb0b3503fa4e1c1c19",
        Format::Laz,
    );
    assert!(
        e.contains("byte offset 3419")
            && e.contains("LAZ chunk table entries starting with an arithmetic code value"),
        "{e}"
    );
}
