//! Fuzz target `cdr_wrench_stamped`: see `entry::cdr_wrench_stamped`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::cdr_wrench_stamped(data));
