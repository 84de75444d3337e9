#![no_main]
//! pcapng captures (seeds: pcapng files), decoded whole.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::capture(data));
