//! `simulate`: nonlinear time-domain response at constant speed or over a run-up.
//!
//! Maps the arguments to a `report::SimulateRequest`, runs it, and writes what was
//! asked: a CSV of the traces, an SVG/PNG plot, a summary JSON and a synthetic
//! rosbag2 MCAP recording of the rig. No physics here.

use super::format::TableOrJson;
use crate::bag::{BagWriter, QosProfile};
use crate::fem::Dof;
use crate::msgs::Float64;
use crate::report::{SimulateRequest, SimulationRun, StiffnessVariation};
use crate::sim::{SimResult, SpeedProfile};
use anyhow::{anyhow, Context};
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Which time-varying mesh stiffness to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VariationArg {
    /// Rectangular wave of ε_α with the model's peak-to-peak fraction.
    Model,
    /// Constant mean stiffness.
    Constant,
    /// Rectangular wave of ε_α with peak-to-peak 1/ε_α (contact-ratio model).
    Rectangular,
    /// Contact-line length model in ε_α, ε_β.
    ContactLine,
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Machine description file (YAML).
    #[arg(long)]
    model: PathBuf,
    /// Reference-shaft speed (at the start of a run-up).
    #[arg(long, allow_negative_numbers = true)]
    speed_rpm: f64,
    /// End speed of a linear run-up over the whole duration.
    #[arg(long, allow_negative_numbers = true)]
    to_rpm: Option<f64>,
    /// Simulated time, s.
    #[arg(long = "duration-s", visible_alias = "duration")]
    duration_s: f64,
    /// Input torque on the reference shaft; default the model's rated load.
    #[arg(long, allow_negative_numbers = true)]
    load_nm: Option<f64>,
    /// Backlash B per helix (half play along the tooth normal); default the model's.
    #[arg(long)]
    backlash_um: Option<f64>,
    /// Static transmission error amplitude at the mesh order, every helix.
    #[arg(long, default_value_t = 0.0)]
    ste_um: f64,
    /// Time-varying mesh stiffness model.
    #[arg(long, value_enum, default_value_t = VariationArg::Model)]
    stiffness_variation: VariationArg,
    /// Time steps per mesh cycle at the highest speed.
    #[arg(long, default_value_t = 40.0)]
    steps_per_mesh_cycle: f64,
    /// CSV of the traces.
    #[arg(long)]
    out: PathBuf,
    /// Plot of mesh force, DTE and spectrum (.svg or .png).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write the summary as JSON to this file as well.
    #[arg(long)]
    summary_json: Option<PathBuf>,
    /// `table`: one summary line; `json`: the summary object (as `--summary-json`
    /// writes it) on stdout.
    #[arg(long, value_enum, default_value_t = TableOrJson::Table)]
    format: TableOrJson,
    /// No progress bar (it is also off when stderr is not a terminal).
    #[arg(long)]
    quiet: bool,
    /// Write a synthetic recorded rosbag2 (MCAP) directory of the rig.
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Rate of the simulated mesh-force topics in the bag.
    #[arg(long, default_value_t = 1000.0)]
    bag_vibration_rate_hz: f64,
    /// Record a displacement as extra CSV columns: SHAFT:NODE:DOF with DOF one of
    /// x, y, z (µm) or rx, ry, rz (µrad); NODE is the shaft's local node. Repeatable.
    #[arg(long = "probe")]
    probes: Vec<String>,
    /// Fraction of the run left out of the RMS and spectrum (start-up transient);
    /// default 0.2 at constant speed, 0 for a run-up.
    #[arg(long)]
    settle_fraction: Option<f64>,
}

fn dof_name(d: Dof) -> &'static str {
    match d {
        Dof::X => "x_um",
        Dof::Y => "y_um",
        Dof::Z => "z_um",
        Dof::ThetaX => "rx_urad",
        Dof::ThetaY => "ry_urad",
        Dof::ThetaZ => "rz_urad",
    }
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.model)?;
    let req = SimulateRequest {
        speed_rpm: args.speed_rpm,
        to_rpm: args.to_rpm,
        duration_s: args.duration_s,
        load_nm: args.load_nm,
        backlash_um: args.backlash_um,
        ste_um: args.ste_um,
        stiffness_variation: match args.stiffness_variation {
            VariationArg::Model => StiffnessVariation::Model,
            VariationArg::Constant => StiffnessVariation::Constant,
            VariationArg::Rectangular => StiffnessVariation::Rectangular,
            VariationArg::ContactLine => StiffnessVariation::ContactLine,
        },
        steps_per_mesh_cycle: args.steps_per_mesh_cycle,
        probes: args.probes.clone(),
        settle_fraction: args.settle_fraction,
    };
    let run = SimulationRun::prepare(&file, &req)?;
    if !(args.bag_vibration_rate_hz.is_finite() && args.bag_vibration_rate_hz > 0.0) {
        return Err(anyhow!(
            "--bag-vibration-rate-hz {} must be > 0",
            args.bag_vibration_rate_hz
        ));
    }
    // The bar, made at the first report of the step count: shown on a terminal for
    // runs of more than 20,000 steps.
    let mut bar: Option<indicatif::ProgressBar> = None;
    let report = run.run(&mut |done, total| {
        bar.get_or_insert_with(|| progress_bar(total, args.quiet))
            .set_position(done)
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let report = report?;
    let model = &file.model;
    let result = &report.result;
    let summary = &report.summary;
    write_csv(&args.out, result)?;
    if let Some(p) = &args.plot {
        crate::plot::simulation_plot(p, model, result, summary, report.settle_fraction)
            .with_context(|| format!("writing the plot {}", p.display()))?;
    }
    if let Some(p) = &args.summary_json {
        let text = report.to_json_pretty().context("encoding the summary")?;
        super::format::create_parent(p)?;
        std::fs::write(p, text + "\n")
            .with_context(|| format!("writing the summary {}", p.display()))?;
    }
    if let Some(dir) = &args.bag {
        write_bag(
            dir,
            result,
            report.speed,
            report.load_nm,
            args.duration_s,
            args.bag_vibration_rate_hz,
        )
        .with_context(|| format!("writing the bag {}", dir.display()))?;
    }
    if args.format == TableOrJson::Json {
        println!("{}", report.to_json_pretty()?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "simulated {} s in {} steps: contact loss {:.4}, max mesh force {:.1} N, RMS DTE {:.3} µm{}",
        args.duration_s,
        result.stats.output_steps,
        summary.contact_loss_fraction,
        summary.max_mesh_force_n,
        summary.rms_dte_um,
        match summary.contact_loss_onset_speed_rpm {
            Some(n) => format!(", contact lost first at {n:.1} rpm"),
            None => String::new(),
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// The progress bar of a run of `total` steps: drawn on a terminal for more than
/// 20,000 steps, unless `--quiet`.
fn progress_bar(total: u64, quiet: bool) -> indicatif::ProgressBar {
    if !quiet && std::io::stderr().is_terminal() && total > 20_000 {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "simulating {bar:40} {pos}/{len} steps ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// The CSV column names: time, speed, then per helix force, DTE and contact flag.
pub fn csv_header(result: &SimResult) -> String {
    let mut cols = vec!["time_s".to_string(), "speed_rpm".to_string()];
    for h in &result.helices {
        cols.push(format!("{}_mesh_force_n", h.name));
        cols.push(format!("{}_dte_um", h.name));
        cols.push(format!("{}_in_contact", h.name));
    }
    for p in &result.probes {
        cols.push(format!("probe_node{}_{}", p.node.0, dof_name(p.dof)));
    }
    cols.join(",")
}

fn write_csv(path: &Path, r: &SimResult) -> anyhow::Result<()> {
    super::format::create_parent(path)?;
    let file = std::fs::File::create(path)
        .with_context(|| format!("creating the CSV {}", path.display()))?;
    let mut w = BufWriter::new(file);
    let io = |e: std::io::Error| anyhow!("writing the CSV {}: {e}", path.display());
    writeln!(w, "{}", csv_header(r)).map_err(io)?;
    for k in 0..r.time_s.len() {
        write!(w, "{:.9},{:.3}", r.time_s[k], r.speed_rpm[k]).map_err(io)?;
        for h in &r.helices {
            write!(
                w,
                ",{:.4},{:.6},{}",
                h.force_n[k],
                h.dte_m[k] * 1e6,
                u8::from(!h.contact[k].is_loss())
            )
            .map_err(io)?;
        }
        for p in &r.probes {
            write!(w, ",{:.6}", p.displacement[k] * 1e6).map_err(io)?;
        }
        writeln!(w).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Nanoseconds of the synthetic recording's t = 0 (2023-11-14T22:13:20Z).
const BAG_START_NS: i64 = 1_700_000_000_000_000_000;

/// Message count of a topic at `rate_hz` over `duration_s`: samples at k/rate, k = 0, 1, …,
/// up to and including the end.
pub fn bag_message_count(duration_s: f64, rate_hz: f64) -> usize {
    (duration_s * rate_hz + 1e-9).floor() as usize + 1
}

fn write_bag(
    dir: &Path,
    r: &SimResult,
    speed: SpeedProfile,
    load_nm: f64,
    duration_s: f64,
    vibration_rate_hz: f64,
) -> anyhow::Result<()> {
    let mut w = BagWriter::create_dir(dir)?;
    let qos = [QosProfile::reliable_volatile(10)];
    let speed_topic = w.add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)?;
    let load_topic = w.add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)?;
    let force_topics = (0..r.helices.len())
        .map(|h| {
            w.add_topic(
                &format!("/rig/mesh_force/helix_{}", h + 1),
                "std_msgs/msg/Float64",
                &qos,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let stamp = |t: f64| BAG_START_NS + (t * 1e9).round() as i64;
    // Merge the three rates in time order.
    let mut items: Vec<(i64, usize, f64)> = Vec::new();
    for k in 0..bag_message_count(duration_s, 50.0) {
        let t = k as f64 / 50.0;
        items.push((stamp(t), 0, speed.speed_rpm(t)));
    }
    for k in 0..bag_message_count(duration_s, 10.0) {
        items.push((stamp(k as f64 / 10.0), 1, load_nm));
    }
    let dt = if r.time_s.len() > 1 {
        r.time_s[1] - r.time_s[0]
    } else {
        r.time_step_s
    };
    let last = r.time_s.len().saturating_sub(1);
    for k in 0..bag_message_count(duration_s, vibration_rate_hz) {
        let t = k as f64 / vibration_rate_hz;
        let i = ((t / dt).round() as usize).min(last);
        for (h, trace) in r.helices.iter().enumerate() {
            items.push((stamp(t), 2 + h, trace.force_n[i]));
        }
    }
    items.sort_by_key(|&(t, topic, _)| (t, topic));
    for (t, topic, value) in items {
        let id = match topic {
            0 => speed_topic,
            1 => load_topic,
            h => force_topics[h - 2],
        };
        w.write(id, t, &Float64 { data: value })?;
    }
    w.finish()?;
    Ok(())
}
