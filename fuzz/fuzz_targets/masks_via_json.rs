#![no_main]
//! VIA JSON region files, rasterised.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::masks_via("json", data));
