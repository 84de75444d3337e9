#![no_main]
//! NavSatFix messages in MCAP files.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::gnss(
    georef::GnssFormat::Navsatfix,
    "mcap",
    data
));
