#![no_main]
//! Classic pcap captures (seeds: pcap files), decoded whole.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::capture(data));
