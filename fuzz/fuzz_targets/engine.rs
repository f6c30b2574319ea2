//! Fuzz target `engine`: see `entry::engine`. The engine is built (and prewarmed)
//! once, before the first input, outside libFuzzer's per-input timeout.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(init: entry::engine_warm_up(), |data: &[u8]| entry::engine(data));
