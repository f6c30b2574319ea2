//! Recorded runs through the monitor engine offline, with the library built
//! without DDS (`--no-default-features --features bag`): one bag replayed as
//! `geared_rotor_monitor replay` does it, then every bag given as a campaign in
//! parallel (each with an engine of its own), from a program of one's own.
//! `.ci/run` runs it to show the offline shell needs no DDS crate.
//!
//! ```sh
//! cargo run --no-default-features --features bag --example offline_replay -- \
//!     config/monitor.params.yaml target/offline_replay tests/data/runup tests/data/steady.mcap
//! ```

use geared_rotor_monitor::params::{MonitorParams, DEFAULT_NODE_NAME};
use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
use geared_rotor_monitor::session::{campaign, EnginePort, MonitorPort};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [params, out, bags @ ..] = &args[..] else {
        eprintln!("usage: offline_replay PARAMS_FILE OUT_DIR BAG...");
        return ExitCode::from(1);
    };
    if bags.is_empty() {
        eprintln!("usage: offline_replay PARAMS_FILE OUT_DIR BAG...");
        return ExitCode::from(1);
    }
    match run(params, out, bags) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(params: &str, out: &str, bags: &[String]) -> anyhow::Result<ExitCode> {
    let node = format!("/{DEFAULT_NODE_NAME}");
    let params = MonitorParams::load(&node, &[PathBuf::from(params)], &[])?;
    let out = PathBuf::from(out);
    if out.exists() {
        std::fs::remove_dir_all(&out)?;
    }
    // One bag, as `replay BAG` runs it.
    let report = replay(
        &PathBuf::from(&bags[0]),
        &params,
        Box::new(EnginePort::from_params(&params)?),
        &out.join("single"),
        &ReplayOptions::default(),
        &mut |_, _| {},
    )?;
    if let Some(why) = report.no_verdict() {
        println!("no verdict: {why}");
        return Ok(ExitCode::from(3));
    }
    let [ok, warn, error, stale] = report.margins_at_level;
    println!(
        "{}: {} speed and {} load samples; margins messages OK {ok}, WARN {warn}, ERROR {error}, STALE {stale}; {} alert transitions",
        bags[0],
        report.speed_samples,
        report.load_samples,
        report.transitions.len(),
    );
    // Every bag as a campaign, two at a time.
    let inputs: Vec<PathBuf> = bags.iter().map(PathBuf::from).collect();
    let planned = campaign::plan(&inputs, &out.join("campaign"))?;
    let make_port = |p: &MonitorParams| -> anyhow::Result<Box<dyn MonitorPort>> {
        Ok(Box::new(EnginePort::from_params(p)?))
    };
    let summaries = campaign::run(
        &planned,
        &params,
        &ReplayOptions::default(),
        2,
        &make_port,
        &|_| {},
    );
    let mut failed = false;
    for s in &summaries {
        println!(
            "campaign: {} {} ({:.1} s, {} changes to WARN, {} to ERROR)",
            s.bag.display(),
            s.status,
            s.duration_s,
            s.to_warn,
            s.to_error
        );
        failed |= s.status != "ok";
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
