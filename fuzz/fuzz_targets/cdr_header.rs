//! Fuzz target `cdr_header`: see `entry::cdr_header`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::cdr_header(data));
