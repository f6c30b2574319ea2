//! Fuzz target `model_file`: see `entry::model_file`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::model_file(data));
