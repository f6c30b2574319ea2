//! Fuzz target `bag_metadata`: see `entry::bag_metadata`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::bag_metadata(data));
