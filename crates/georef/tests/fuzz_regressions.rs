//! The GNSS track readers on the inputs the fuzzers found crashing (`fuzz/regressions/`): each
//! must return an error (or a track), never panic.

use std::path::Path;

fn replay(target: &str, name: &str, format: georef::GnssFormat, ext: &str) {
    let input = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target)
        .join(name);
    let data = std::fs::read(&input).unwrap();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join(format!("track.{ext}"));
    std::fs::write(&path, data).unwrap();
    let cfg = georef::GnssConfig {
        format,
        utm_zone: Some("31N".into()),
        ..Default::default()
    };
    if let Err(e) = georef::load_track(&path, &cfg, 1_475_660_000.0) {
        assert!(e.to_string().contains("track."), "names the file: {e}");
    }
}

#[test]
fn gnss_csv_crash_b3f0214eaba70bc9f7206005107e9ac896d0362e() {
    replay(
        "gnss_csv",
        "crash-b3f0214eaba70bc9f7206005107e9ac896d0362e",
        georef::GnssFormat::Csv,
        "csv",
    );
}

#[test]
fn gnss_nmea_crash_db87e4a105f000ed0d461bb9ff167fbd9006f76e() {
    replay(
        "gnss_nmea",
        "crash-db87e4a105f000ed0d461bb9ff167fbd9006f76e",
        georef::GnssFormat::Nmea,
        "nmea",
    );
}

#[test]
fn gnss_navsatfix_crash_a4e2a0c32f4ef3697fb759cd10419a41953e9a86() {
    replay(
        "gnss_navsatfix",
        "crash-a4e2a0c32f4ef3697fb759cd10419a41953e9a86",
        georef::GnssFormat::Navsatfix,
        "mcap",
    );
}

#[test]
fn gnss_navsatfix_crash_f0da6169d3aec3de79d4322bac91093e99406e3d() {
    replay(
        "gnss_navsatfix",
        "crash-f0da6169d3aec3de79d4322bac91093e99406e3d",
        georef::GnssFormat::Navsatfix,
        "mcap",
    );
}
