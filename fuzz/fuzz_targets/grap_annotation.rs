#![no_main]
//! GRAP annotation TXT files and field-count CSVs.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::grap_annotation(data));
