//! A recorded run through the monitor engine offline, with the library built
//! without DDS (`--no-default-features --features bag`): the same session,
//! engine and output bag as `geared_rotor_monitor replay`, from a program of
//! one's own. `.ci/run` runs it to show the offline shell needs no DDS crate.
//!
//! ```sh
//! cargo run --no-default-features --features bag --example offline_replay -- \
//!     tests/data/runup config/monitor.params.yaml target/offline_replay
//! ```

use geared_rotor_monitor::params::{MonitorParams, DEFAULT_NODE_NAME};
use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
use geared_rotor_monitor::session::EnginePort;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [bag, params, out] = &args[..] else {
        eprintln!("usage: offline_replay BAG PARAMS_FILE OUT_DIR");
        return ExitCode::from(1);
    };
    match run(bag, params, out) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(bag: &str, params: &str, out: &str) -> anyhow::Result<ExitCode> {
    let node = format!("/{DEFAULT_NODE_NAME}");
    let params = MonitorParams::load(&node, &[PathBuf::from(params)], &[])?;
    let port = EnginePort::from_params(&params)?;
    let out = PathBuf::from(out);
    if out.exists() {
        std::fs::remove_dir_all(&out)?;
    }
    let report = replay(
        &PathBuf::from(bag),
        &params,
        Box::new(port),
        &out,
        &ReplayOptions::default(),
        &mut |_, _| {},
    )?;
    if let Some(why) = report.no_verdict() {
        println!("no verdict: {why}");
        return Ok(ExitCode::from(3));
    }
    let [ok, warn, error, stale] = report.margins_at_level;
    println!(
        "{} speed and {} load samples; margins messages OK {ok}, WARN {warn}, ERROR {error}, STALE {stale}; {} alert transitions; wrote {}",
        report.speed_samples,
        report.load_samples,
        report.transitions.len(),
        report.out_dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
