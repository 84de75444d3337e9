#![no_main]
//! Raw Velodyne data and position packets through the stream decoder.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::velodyne_packets(data));
