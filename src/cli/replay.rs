//! `replay`: the monitor engine over a bag, offline and as fast as the CPU
//! allows; writes an MCAP bag with inputs and outputs plus margins.csv, and
//! prints the alert transitions and the minimum margin per critical speed.
//! With `--vibration-topic` also the resonance peaks of the run-up
//! (resonances.csv), named on the order `--resonance-order`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use crate::analysis::resonance_peaks::PeakRule;
use crate::msgs::{EXCITATION_EXCITED, EXCITATION_NOT_EXCITED, EXCITATION_UNKNOWN};
use crate::params::MonitorParams;
use crate::session::campaign::{self, BagSummary};
use crate::session::diagnostics::level_name;
use crate::session::replay::{self, MinimumMargin, ReplayOptions, ReplayReport, VibrationInput};
use crate::session::EnginePort;

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Bag directory, .mcap or .db3 file. Several bags, or a folder of bags, make a
    /// campaign: each replayed in parallel into `OUT/<bag name>/`, with
    /// `OUT/summary.csv`, `OUT/minimum_margins.csv` and `OUT/summary.json`.
    #[arg(required = true, num_args = 1..)]
    bag: Vec<PathBuf>,
    /// Bags replayed at once in a campaign (default: the number of CPUs).
    #[arg(long)]
    jobs: Option<usize>,
    /// Node parameters (ROS 2 params file, as for `node --params-file`).
    #[arg(long)]
    params: Vec<PathBuf>,
    /// Output bag directory (must not exist or be empty); margins.csv goes inside.
    /// For a campaign, the directory of the per-bag outputs and the summary.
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
    /// Vibration amplitude topic (std_msgs/msg/Float64 or Float32): each sample is
    /// paired with the latest speed before it, and the resonance peaks of amplitude
    /// against speed go to `OUT/resonances.csv` (targets for `calibrate`).
    #[arg(long, value_name = "TOPIC")]
    vibration_topic: Option<String>,
    /// Excitation order written as the peaks' `critical_order` (default: the
    /// model's first shaft 1×, e.g. "rotor shaft 1×").
    #[arg(long, value_name = "NAME", requires = "vibration_topic")]
    resonance_order: Option<String>,
    /// Width of the speed bins of the resonance search, rpm [default: 10].
    #[arg(long, value_name = "W", requires = "vibration_topic")]
    speed_bin_rpm: Option<f64>,
    /// Namespace of the output topics (default: the speed topic's).
    #[arg(long)]
    namespace: Option<String>,
    /// Run every critical-speed search when a sample needs it, on the replay's own
    /// thread, instead of reading the bag's loads first and running their searches
    /// ahead on a thread of their own (same outputs; slower on several cores).
    #[arg(long)]
    no_search_ahead: bool,
    /// Override a parameter: NAME:=VALUE (repeatable), as `-p` of the node.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    param: Vec<String>,
    /// Show the replay live on a Foxglove WebSocket dashboard on this port (default
    /// 8765; 0 = any free port), paced at `--live-rate` × bag time.
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    live: Option<u16>,
    /// Interface of the live dashboard.
    #[arg(long, default_value = "127.0.0.1", requires = "live")]
    live_host: String,
    /// Bag seconds per wall second of the live replay (0 = unpaced).
    #[arg(
        long,
        default_value_t = 1.0,
        requires = "live",
        allow_negative_numbers = true
    )]
    live_rate: f64,
    /// Seconds to wait for a client to subscribe before the live replay starts.
    #[arg(
        long,
        default_value_t = 60.0,
        requires = "live",
        allow_negative_numbers = true
    )]
    live_wait_s: f64,
}

/// `--live`: a dashboard started once the replay knows its output namespace.
#[cfg(feature = "dashboard")]
fn live_replay(
    args: &ReplayArgs,
    params: &MonitorParams,
) -> anyhow::Result<Option<crate::session::live::LiveReplay>> {
    use crate::dashboard::{self, Dashboard, DashboardConfig, DashboardTopics, ReplayDashboard};
    let Some(port) = args.live else {
        return Ok(None);
    };
    if !(args.live_rate.is_finite() && args.live_rate >= 0.0) {
        anyhow::bail!(
            "--live-rate {}: must be a finite number ≥ 0",
            args.live_rate
        );
    }
    if !(args.live_wait_s.is_finite() && args.live_wait_s >= 0.0) {
        anyhow::bail!(
            "--live-wait-s {}: must be a finite number ≥ 0",
            args.live_wait_s
        );
    }
    let host = args.live_host.clone();
    let wait = std::time::Duration::from_secs_f64(args.live_wait_s);
    let params = params.clone();
    let start = move |ns: &str| -> Result<Box<dyn crate::session::live::LiveView>, String> {
        let board = Dashboard::start(DashboardConfig {
            host: host.clone(),
            port,
            topics: DashboardTopics::in_namespace(ns),
            campbell: dashboard::campbell_source(&params).map_err(|e| format!("{e:#}"))?,
        })
        .map_err(|e| e.to_string())?;
        eprintln!("replay: Foxglove dashboard on {}", board.url());
        Ok(Box::new(ReplayDashboard { board, wait }))
    };
    Ok(Some(crate::session::live::LiveReplay {
        start: std::sync::Arc::new(start),
        rate: args.live_rate,
    }))
}

#[cfg(not(feature = "dashboard"))]
fn live_replay(
    args: &ReplayArgs,
    _: &MonitorParams,
) -> anyhow::Result<Option<crate::session::live::LiveReplay>> {
    match args.live {
        None => Ok(None),
        Some(_) => anyhow::bail!("--live: this build has no dashboard (cargo feature `dashboard`)"),
    }
}

/// `--vibration-topic`: the topic, the order named in resonances.csv (checked
/// against the monitor's model) and the bin width.
fn vibration_input(
    args: &ReplayArgs,
    params: &MonitorParams,
) -> anyhow::Result<Option<VibrationInput>> {
    use crate::analysis::orders::{excitation_orders, find_order};
    let Some(topic) = &args.vibration_topic else {
        return Ok(None);
    };
    let bin_width_rpm = args.speed_bin_rpm.unwrap_or(10.0);
    if !(bin_width_rpm.is_finite() && bin_width_rpm > 0.0) {
        anyhow::bail!("--speed-bin-rpm {bin_width_rpm}: must be a finite number > 0");
    }
    let file = params.model_file.as_ref().context(
        "--vibration-topic: parameter 'model_file' is not set (the peaks are named on an order of the model)",
    )?;
    let model = crate::model::Model::from_file(file)
        .with_context(|| format!("loading the machine model {}", file.display()))?;
    let orders = excitation_orders(&model);
    let known = || {
        (orders.iter())
            .map(|o| o.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let order = match &args.resonance_order {
        Some(name) => find_order(&orders, name).with_context(|| {
            format!(
                "--resonance-order {name:?}: no such order in {} (known: {})",
                file.display(),
                known()
            )
        })?,
        None => {
            let first = model.shafts.first().map(|s| s.name.as_str()).unwrap_or("");
            let name = format!("{first} shaft 1×");
            find_order(&orders, &name).with_context(|| {
                format!(
                    "--vibration-topic: the default order {name:?} (the first shaft's 1×) is not among the orders of {} \
                     (its excitation section has no shaft order 1); name one with --resonance-order (known: {})",
                    file.display(),
                    known()
                )
            })?
        }
    };
    if order.name.contains(',') {
        anyhow::bail!(
            "--resonance-order {:?}: a name with a comma cannot be a cell of resonances.csv; rename the gear set",
            order.name
        );
    }
    Ok(Some(VibrationInput {
        topic: topic.clone(),
        order: order.name.clone(),
        bin_width_rpm,
    }))
}

/// The resonance peaks of `--vibration-topic`, and the summary line.
fn print_resonances(r: &replay::ResonanceReport) {
    let run = &r.run_up;
    let rule = PeakRule::default();
    println!(
        "resonances on {} ({} messages: {} paired with a speed in {} bins of {} rpm, {} before the first speed, {} unusable):",
        r.topic,
        r.messages,
        run.samples,
        run.bins,
        r.bin_width_rpm,
        r.before_speed,
        r.unusable
    );
    let range = run
        .speed_range_rpm
        .map_or("no speed".to_string(), |(lo, hi)| {
            format!("{lo:.0}–{hi:.0} rpm")
        });
    if !run.swept {
        println!(
            "  no run-up found: the speed never moved over {} bins ({range}); {} holds only the header",
            rule.min_sweep_bins,
            r.csv_path.display()
        );
        return;
    }
    for (k, p) in run.peaks.iter().enumerate() {
        let zeta = match (p.damping_ratio, p.half_power_rpm) {
            (Some(z), Some((n1, n2))) => {
                format!("ζ {z:.4} (half-power {n1:.0}–{n2:.0} rpm)")
            }
            _ => "ζ not given (a half-power point outside the run)".to_string(),
        };
        let load = p
            .load_nm
            .map_or("load unknown".into(), |l| format!("load {l:.1} N·m"));
        println!(
            "  {:<14} {:9.1} rpm  amplitude {:.4} (prominence {:.4})  {zeta}  {load}",
            replay::resonance_peak_name(k + 1),
            p.speed_rpm,
            p.amplitude,
            p.prominence
        );
    }
    if run.peaks.is_empty() {
        println!(
            "  no resonance peak stands out over {range} (prominence ≥ {} × the median amplitude {:.4}); {} holds only the header",
            rule.prominence_factor,
            run.median_amplitude,
            r.csv_path.display()
        );
    } else {
        println!(
            "{} resonance peaks over {range} on order {:?}, written to {}",
            run.peaks.len(),
            r.order,
            r.csv_path.display()
        );
    }
}

/// The monitor parameters of `files` and `-p NAME:=VALUE` overrides (as the node
/// would load them in the root namespace).
pub fn load_params(files: &[PathBuf], param: &[String]) -> anyhow::Result<MonitorParams> {
    let mut overrides = Vec::new();
    for p in param {
        let (k, v) = p.split_once(":=").with_context(|| {
            let file_hint = if p.ends_with(".yaml") || p.ends_with(".yml") {
                " (a params file goes with --params FILE)"
            } else {
                ""
            };
            format!("-p/--param '{p}': expected NAME:=VALUE{file_hint}")
        })?;
        let value = crate::params::args::param_value_from_text(v)
            .map_err(|e| anyhow::anyhow!("-p '{p}': {e}"))?;
        overrides.push((k.to_string(), value));
    }
    let fqn = format!("/{}", crate::params::DEFAULT_NODE_NAME);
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

    print_verdict(r);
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
    // Pairs the run never alerted and whose order does not drive them are in
    // margins.csv; listed here, they would bury the ones that matter.
    let (listed, quiet): (Vec<_>, Vec<_>) = r
        .minimum_margins
        .iter()
        .partition(|m| m.worst_level > 0 || m.excitation != EXCITATION_NOT_EXCITED);
    println!(
        "minimum margin per critical speed (alerted or excited; {} more, not excited and never alerted, in margins.csv):",
        quiet.len()
    );
    for m in listed {
        let excited = match m.excitation {
            EXCITATION_EXCITED => "excited",
            EXCITATION_NOT_EXCITED => "not excited",
            _ => "severity unknown",
        };
        println!(
            "  {:<18} mode {:>3}  critical {:7.0} rpm  min |margin| {:6.2} % (required {:.1} %) at {:.3} s, {:.0} rpm; worst {}, {excited}",
            m.order,
            m.mode_index,
            m.critical_speed_rpm,
            m.speed_margin_percent.abs(),
            m.required_margin_percent,
            m.bag_time_s,
            m.speed_rpm,
            level_name(m.worst_level)
        );
    }
    if let Some(res) = &r.resonances {
        print_resonances(res);
    }
}

/// The verdict first: the worst level, the time at each level, the crossings that
/// matter (excited by their order, most severe first), the rest in one line each.
fn print_verdict(r: &ReplayReport) {
    if let Some(why) = r.no_verdict() {
        println!("verdict: NONE — the engine never judged this run: {why}");
        return;
    }
    let worst = (0..4u8)
        .rev()
        .find(|&l| {
            r.time_at_level_s[usize::from(l)] > 0.0 || r.margins_at_level[usize::from(l)] > 0
        })
        .unwrap_or(0);
    let total: f64 = r.time_at_level_s.iter().sum();
    let share = |l: usize| {
        if total > 0.0 {
            100.0 * r.time_at_level_s[l] / total
        } else {
            0.0
        }
    };
    let messages: u64 = r.margins_at_level.iter().sum();
    println!(
        "verdict: worst level {}; time at level OK {:.1} s ({:.0} %), WARN {:.1} s ({:.0} %), ERROR {:.1} s ({:.0} %), STALE {:.1} s ({:.0} %); margins messages at ERROR {} of {messages}",
        level_name(worst),
        r.time_at_level_s[0],
        share(0),
        r.time_at_level_s[1],
        share(1),
        r.time_at_level_s[2],
        share(2),
        r.time_at_level_s[3],
        share(3),
        r.margins_at_level[2],
    );
    println!(
        "  (margin = (N_c − N)/N: positive when the critical speed N_c lies above the speed N; a pair is ERROR when |margin| < error_margin_factor × the required margin, WARN below warn_margin_factor ×)"
    );
    let pairs: Vec<_> = r
        .minimum_margins
        .iter()
        .filter(|m| m.mode_index != crate::session::engine_port::NO_MODE)
        .collect();
    let mut excited: Vec<_> = pairs
        .iter()
        .filter(|m| m.excitation == EXCITATION_EXCITED)
        .collect();
    excited.sort_by(|a, b| b.severity_ratio.total_cmp(&a.severity_ratio));
    let (alerted, clear): (Vec<&MinimumMargin>, Vec<&MinimumMargin>) = excited
        .iter()
        .copied()
        .copied()
        .partition(|m| m.worst_level > 0);
    println!(
        "crossings that matter (excited by their order) alerted in this run, most severe first: {}",
        alerted.len()
    );
    for m in &alerted {
        println!(
            "  {:<18} mode {:>3} at {:7.0} rpm: {}; closest {:.2} % at {:.1} s ({:.0} rpm), required {:.1} %, worst {}",
            m.order,
            m.mode_index,
            m.critical_speed_rpm,
            m.severity,
            m.speed_margin_percent.abs(),
            m.bag_time_s,
            m.speed_rpm,
            m.required_margin_percent,
            level_name(m.worst_level)
        );
    }
    if let Some(nearest) = clear.iter().min_by(|a, b| {
        a.speed_margin_percent
            .abs()
            .total_cmp(&b.speed_margin_percent.abs())
    }) {
        println!(
            "excited crossings the run stayed clear of (OK throughout): {}; the nearest {} mode {} at {:.0} rpm, closest {:.2} % (required {:.1} %)",
            clear.len(),
            nearest.order,
            nearest.mode_index,
            nearest.critical_speed_rpm,
            nearest.speed_margin_percent.abs(),
            nearest.required_margin_percent
        );
    }
    let quiet: Vec<_> = pairs
        .iter()
        .filter(|m| m.excitation == EXCITATION_NOT_EXCITED)
        .collect();
    if let Some(top) = quiet
        .iter()
        .max_by(|a, b| a.severity_ratio.total_cmp(&b.severity_ratio))
    {
        println!(
            "not excited (reported, never alerted): {} crossings; the strongest {} mode {} at {:.0} rpm: {}",
            quiet.len(),
            top.order,
            top.mode_index,
            top.critical_speed_rpm,
            top.severity
        );
    }
    let unknown: Vec<String> = pairs
        .iter()
        .filter(|m| m.excitation == EXCITATION_UNKNOWN)
        .map(|m| {
            format!(
                "{} mode {} ({})",
                m.order,
                m.mode_index,
                level_name(m.worst_level)
            )
        })
        .collect();
    if !unknown.is_empty() {
        println!(
            "severity unknown (no source in the model; the margin alone decides): {}",
            unknown.join(", ")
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

/// Exit status of a replay in which the engine never judged (no margins message): a
/// run without a verdict is never a pass, and not a damaged bag (1) either.
pub const NO_VERDICT_EXIT: u8 = 3;

pub fn run(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    let params = load_params(&args.params, &args.param)?;
    let options = ReplayOptions {
        speed_topic: args.speed_topic.clone(),
        load_topic: args.load_topic.clone(),
        output_namespace: args.namespace.clone(),
        live: live_replay(args, &params)?,
        vibration: vibration_input(args, &params)?,
        search_ahead: !args.no_search_ahead,
        ..ReplayOptions::default()
    };
    let single = match args.bag.as_slice() {
        [one] if campaign::is_bag(one) || !one.is_dir() => Some(one),
        _ => None,
    };
    let Some(bag) = single else {
        if options.live.is_some() {
            anyhow::bail!("--live shows one bag at a time; a campaign replays several");
        }
        return run_campaign(args, &params, &options);
    };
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
    let start = Instant::now();
    let report = replay::replay(
        bag,
        &params,
        Box::new(port),
        &args.out,
        &options,
        &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
    )
    .with_context(|| format!("replaying {}", bag.display()))?;
    bar.finish_and_clear();
    print_report(&report, start.elapsed().as_secs_f64());
    if let Some(e) = &report.bag_error {
        eprintln!("error: the bag could only be read in part: {e}");
        return Ok(ExitCode::from(1));
    }
    if let Some(why) = report.no_verdict() {
        eprintln!("error: no verdict: {why}");
        return Ok(ExitCode::from(NO_VERDICT_EXIT));
    }
    Ok(ExitCode::SUCCESS)
}

/// `summary.json` of a campaign, streamed to the file: building it as a
/// `serde_json::Value` first took ≈ 100 kB per bag (≈ 100 MB at the end of a
/// 1000-bag campaign, `examples/soak.rs`), the text alone is a fraction of that.
fn write_summary_json(
    path: &std::path::Path,
    bags: &[BagSummary],
    wall_time_s: f64,
) -> anyhow::Result<()> {
    use std::io::Write;
    #[derive(serde::Serialize)]
    struct SummaryJson<'a> {
        bags: &'a [BagSummary],
        wall_time_s: f64,
    }
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    serde_json::to_writer_pretty(&mut w, &SummaryJson { bags, wall_time_s })?;
    w.flush()?;
    Ok(())
}

/// A campaign: every bag of the inputs replayed in parallel, each into its own
/// directory under `--out`, and the summary beside them. Exit 1 when a bag failed or
/// was read only in part.
fn run_campaign(
    args: &ReplayArgs,
    params: &MonitorParams,
    options: &ReplayOptions,
) -> anyhow::Result<ExitCode> {
    let planned = campaign::plan(&args.bag, &args.out)?;
    if args.out.exists() && std::fs::read_dir(&args.out)?.next().is_some() {
        anyhow::bail!(
            "{}: the campaign directory must not exist or be empty",
            args.out.display()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if jobs == 0 {
        anyhow::bail!("--jobs 0: at least one bag must run at a time");
    }
    eprintln!(
        "campaign: {} bags, {} at a time, into {}",
        planned.len(),
        jobs.min(planned.len()),
        args.out.display()
    );
    let start = Instant::now();
    let make_port = |p: &MonitorParams| -> anyhow::Result<Box<dyn crate::session::MonitorPort>> {
        Ok(Box::new(EnginePort::from_params_cold(p)?))
    };
    let done = |s: &BagSummary| {
        eprintln!(
            "  {}: {}{}",
            s.bag.display(),
            s.status,
            s.error
                .as_deref()
                .map(|e| format!(" ({e})"))
                .unwrap_or_default()
        );
    };
    let summaries = campaign::run(&planned, params, options, jobs, &make_port, &done);
    let (csv, margins_csv) = campaign::write_csv(&args.out, &summaries)
        .with_context(|| format!("writing the summary in {}", args.out.display()))?;
    let json_path = args.out.join("summary.json");
    write_summary_json(&json_path, &summaries, start.elapsed().as_secs_f64())
        .with_context(|| format!("writing {}", json_path.display()))?;
    println!(
        "campaign of {} bags in {:.2} s: {} ok, {} partial, {} no verdict, {} failed",
        summaries.len(),
        start.elapsed().as_secs_f64(),
        summaries.iter().filter(|s| s.status == "ok").count(),
        summaries.iter().filter(|s| s.status == "partial").count(),
        summaries
            .iter()
            .filter(|s| s.status == "no verdict")
            .count(),
        summaries.iter().filter(|s| s.status == "failed").count(),
    );
    for s in &summaries {
        let closest = s
            .closest()
            .map_or("no critical speed met".to_string(), |m| {
                format!(
                    "closest {} mode {} at {:.2} % (required {:.1} %)",
                    m.order,
                    m.mode_index,
                    m.speed_margin_percent.abs(),
                    m.required_margin_percent
                )
            });
        println!(
            "  {:<40} {:<7} {:7.1} s  →WARN {:3} →ERROR {:3}  WARN {:6.1} s ERROR {:6.1} s  {closest}",
            s.bag.display().to_string(),
            s.status,
            s.duration_s,
            s.to_warn,
            s.to_error,
            s.level_times.warn_s,
            s.level_times.error_s,
        );
    }
    println!(
        "wrote {}, {} and {}",
        csv.display(),
        margins_csv.display(),
        json_path.display()
    );
    let all_ok = summaries.iter().all(|s| s.status == "ok");
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
