#![no_main]
//! Laser calibration CSV files.
libfuzzer_sys::fuzz_target!(|data: &[u8]| fruitcloud_fuzz::velodyne_calibration(data));
