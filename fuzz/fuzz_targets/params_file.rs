//! Fuzz target `params_file`: see `entry::params_file`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::params_file(data));
