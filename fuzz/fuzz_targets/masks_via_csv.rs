#![no_main]
//! VIA CSV region files, rasterised.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::masks_via("csv", data));
