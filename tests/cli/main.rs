//! The command-line binary end to end: every analysis command, its formats and
//! errors, figures, closed pipes, the README examples and the ROSS comparison.
//!
//! One test binary (one link of the library) for all of these; each module is
//! the former test file of that name.

#[path = "../common/mod.rs"]
mod common;
#[path = "../sim_support/mod.rs"]
mod sim_support;

mod cli_analysis;
mod cli_modal;
mod cli_shapes_pipes;
mod peer_ross;
mod readme_examples;
mod sim_cli;
