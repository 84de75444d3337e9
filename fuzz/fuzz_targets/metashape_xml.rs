#![no_main]
//! Metashape / PhotoScan camera XML.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::metashape_xml(data));
