//! Every bench of the crate in one binary (one link of the library, not eight): one
//! module per subject, each a criterion group named `benches`.
//!
//! Run all: `cargo bench --bench benches`; some: `GRM_BENCH=monitor,online cargo bench
//! --bench benches` (the module names, the "bench" column of README.md's Performance
//! table); criterion's own filter follows `--` as usual.

use std::process::ExitCode;

// What several benches share (and the physics tests, by path).
#[path = "support/campbell_steps.rs"]
mod campbell_steps;
#[path = "support/ratio.rs"]
mod ratio;
#[path = "support/gearbox.rs"]
mod support_gearbox;

mod campbell;
mod gearbox;
mod large_model;
mod modal;
mod monitor;
mod node_latency;
mod online;
mod simulate;

/// The modules, by name.
const BENCHES: [(&str, fn()); 8] = [
    ("campbell", campbell::benches),
    ("gearbox", gearbox::benches),
    ("large_model", large_model::benches),
    ("modal", modal::benches),
    ("monitor", monitor::benches),
    ("node_latency", node_latency::benches),
    ("online", online::benches),
    ("simulate", simulate::benches),
];

fn main() -> ExitCode {
    let wanted = std::env::var("GRM_BENCH").unwrap_or_default();
    let wanted: Vec<&str> = wanted
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if let Some(unknown) = wanted
        .iter()
        .find(|w| !BENCHES.iter().any(|(name, _)| name == *w))
    {
        let known: Vec<&str> = BENCHES.iter().map(|(name, _)| *name).collect();
        eprintln!(
            "GRM_BENCH: no bench '{unknown}' (known: {})",
            known.join(", ")
        );
        return ExitCode::from(2);
    }
    for (name, run) in BENCHES {
        if wanted.is_empty() || wanted.contains(&name) {
            run();
        }
    }
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    ExitCode::SUCCESS
}
