#![no_main]
//! CSV GNSS tracks with named columns.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::gnss(
    georef::GnssFormat::Csv,
    "csv",
    data
));
