//! Fuzz target `bag_sqlite`: see `entry::bag_sqlite`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::bag_sqlite(data));
