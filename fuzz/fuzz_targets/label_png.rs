#![no_main]
//! Label PNG images with their sidecar JSON.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::label_png(data));
