//! Fuzz target `cdr_joint_state`: see `entry::cdr_joint_state`.
#![no_main]

#[path = "../entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::cdr_joint_state(data));
