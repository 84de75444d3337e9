#![no_main]
//! COLMAP binary models (cameras.bin, images.bin, points3D.bin).
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::colmap_binary(data));
