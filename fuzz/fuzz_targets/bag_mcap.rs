//! Fuzz target `bag_mcap`: see `entry::bag_mcap`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::bag_mcap(data));
