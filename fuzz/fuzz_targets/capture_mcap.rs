#![no_main]
//! ROS 2 MCAP bags of VelodyneScan messages (seeds: MCAP files), decoded whole.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::capture(data));
