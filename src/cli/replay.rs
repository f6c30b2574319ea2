//! `replay`: the monitor engine over a bag, offline and as fast as the CPU
//! allows; writes an MCAP bag with inputs and outputs plus margins.csv, and
//! prints the alert transitions and the minimum margin per critical speed.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use crate::ros::diagnostics::level_name;
use crate::ros::MonitorParams;
use crate::session::replay::{self, ReplayOptions, ReplayReport};
use crate::session::EnginePort;

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Bag directory, .mcap or .db3 file.
    bag: PathBuf,
    /// Node parameters (ROS 2 params file, as for `node --params-file`).
    #[arg(long)]
    params: Vec<PathBuf>,
    /// Output bag directory (must not exist or be empty); margins.csv goes inside.
    #[arg(long)]
    out: PathBuf,
    /// Bag topic of the speed (default: the one `…/shaft_speed` topic of the
    /// configured `speed_topic_type`).
    #[arg(long)]
    speed_topic: Option<String>,
    /// Bag topic of the load (default: the one `…/mesh_load` topic of the
    /// configured `load_topic_type`, in the speed topic's namespace when several).
    #[arg(long)]
    load_topic: Option<String>,
    /// Namespace of the output topics (default: the speed topic's).
    #[arg(long)]
    namespace: Option<String>,
    /// Override a parameter: NAME:=VALUE (repeatable), as `-p` of the node.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    param: Vec<String>,
}

/// The monitor parameters of `files` and `-p NAME:=VALUE` overrides (as the node
/// would load them in the root namespace).
pub fn load_params(files: &[PathBuf], param: &[String]) -> anyhow::Result<MonitorParams> {
    let mut overrides = Vec::new();
    for p in param {
        let (k, v) = p
            .split_once(":=")
            .with_context(|| format!("-p '{p}': expected NAME:=VALUE"))?;
        let value = crate::ros::args::param_value_from_text(v)
            .map_err(|e| anyhow::anyhow!("-p '{p}': {e}"))?;
        overrides.push((k.to_string(), value));
    }
    let fqn = format!("/{}", crate::ros::DEFAULT_NODE_NAME);
    Ok(MonitorParams::load(&fqn, files, &overrides)?)
}

fn print_report(r: &ReplayReport, wall_s: f64) {
    let bag_s = (r.bag_end_ns - r.bag_start_ns) as f64 * 1e-9;
    println!(
        "replayed {} messages ({} speed, {} load samples, {} undecodable) covering {:.1} s in {:.2} s ({:.0}× real time)",
        r.messages_read,
        r.speed_samples,
        r.load_samples,
        r.decode_failures,
        bag_s,
        wall_s,
        if wall_s > 0.0 { bag_s / wall_s } else { f64::INFINITY }
    );
    println!(
        "wrote {} ({} output messages) and {}",
        r.out_dir.display(),
        r.outputs_written,
        r.csv_path.display()
    );
    let counters: Vec<String> = r
        .final_diagnostics
        .iter()
        .filter(|(k, v)| {
            matches!(
                k.as_str(),
                "solves" | "solve_failures" | "critical_searches" | "last_critical_search_ms"
            ) || (k.starts_with("rejected_") && v != "0")
        })
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!("engine: {}", counters.join(", "));
    if r.skipped_out_of_order + r.skipped_implausible + r.gaps_skipped > 0 {
        println!(
            "bag time: {} messages out of order and {} with implausible log times skipped; {} silences longer than stale_timeout_s jumped",
            r.skipped_out_of_order, r.skipped_implausible, r.gaps_skipped
        );
    }
    if let Some(mb) = peak_resident_mb() {
        println!("peak resident memory: {mb:.1} MB");
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    let raised: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.level != t.previous_level)
        .collect();
    println!("alert transitions: {}", raised.len());
    for t in raised {
        println!(
            "  {:9.3} s  {:<18} mode {:>3}  {:>5} -> {:<5} at {:.0} rpm, margin {:.2} %",
            t.bag_time_s,
            t.order,
            t.mode_index,
            level_name(t.previous_level),
            level_name(t.level),
            t.speed_rpm,
            t.speed_margin_percent
        );
    }
    println!("minimum margin per critical speed:");
    for m in &r.minimum_margins {
        println!(
            "  {:<18} mode {:>3}  critical {:7.0} rpm  min |margin| {:6.2} % (required {:.1} %) at {:.3} s, {:.0} rpm",
            m.order,
            m.mode_index,
            m.critical_speed_rpm,
            m.speed_margin_percent.abs(),
            m.required_margin_percent,
            m.bag_time_s,
            m.speed_rpm
        );
    }
}

/// The process's peak resident set (VmHWM), MB; `None` where /proc is absent.
/// Printed so a long replay shows whether memory stayed flat.
fn peak_resident_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    let params = load_params(&args.params, &args.param)?;
    let port = EnginePort::from_params_cold(&params)?;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} messages {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let options = ReplayOptions {
        speed_topic: args.speed_topic.clone(),
        load_topic: args.load_topic.clone(),
        output_namespace: args.namespace.clone(),
        ..ReplayOptions::default()
    };
    let start = Instant::now();
    let report = replay::replay(
        &args.bag,
        &params,
        Box::new(port),
        &args.out,
        &options,
        &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
    )
    .with_context(|| format!("replaying {}", args.bag.display()))?;
    bar.finish_and_clear();
    print_report(&report, start.elapsed().as_secs_f64());
    if let Some(e) = &report.bag_error {
        eprintln!("error: the bag could only be read in part: {e}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
