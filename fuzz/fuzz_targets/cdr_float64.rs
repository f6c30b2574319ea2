//! Fuzz target `cdr_float64`: see `entry::cdr_float64`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::cdr_float64(data));
