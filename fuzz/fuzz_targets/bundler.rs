#![no_main]
//! Bundler v0.3 .out files with their image list.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::bundler(data));
