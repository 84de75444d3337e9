#![no_main]
//! COLMAP text models (cameras.txt, images.txt, points3D.txt).
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::colmap_text(data));
