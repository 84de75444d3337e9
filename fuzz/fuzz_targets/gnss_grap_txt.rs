#![no_main]
//! GRAP TXT GNSS tracks.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::gnss(
    georef::GnssFormat::GrapTxt,
    "txt",
    data
));
