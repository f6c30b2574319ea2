//! Fuzz target `calibration_csv`: see `entry::calibration_csv`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::calibration_csv(data));
