#![no_main]
//! TXT cloud files through the chunked reader.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::cloud("txt", data));
