#![no_main]
//! NMEA 0183 GNSS logs.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::gnss(
    georef::GnssFormat::Nmea,
    "nmea",
    data
));
