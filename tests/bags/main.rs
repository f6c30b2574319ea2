//! rosbag2 I/O and the offline monitor: reading, writing and damaged bags, `replay`
//! and campaigns, and flat memory over long bags.
//!
//! One test binary (one link of the library) for all of these; each module is
//! the former test file of that name.

#[path = "../common/mod.rs"]
mod common;

mod bag_damaged;
mod bag_read;
mod bag_write;
mod fuzz_corpus;
mod replay_bags;
mod replay_campaign;
mod replay_memory;
