#![no_main]
//! COCO instance JSON masks, rasterised.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::masks_coco(data));
