//! Fuzz target `calibration_yaml`: see `entry::calibration_yaml`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::calibration_yaml(data));
