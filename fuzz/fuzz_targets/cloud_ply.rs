#![no_main]
//! PLY cloud files through the chunked reader.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::cloud("ply", data));
