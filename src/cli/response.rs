//! `response`: the unbalance response at probes over a speed sweep, its peaks with
//! the API 684 half-power AF and separation margins; optionally a Bode + polar figure.

use super::format::{json_number, Format};
use super::sweep::{num, CommonArgs, Progress, SpeedSweepArgs};
use crate::analysis::linspace;
use crate::analysis::response::{
    unbalance_response, Probe, ProbeDirection, Response, ResponseOptions, Unbalance,
};
use crate::model::{Model, NodeId};
use crate::plot::{response_plot, ResponsePlotOptions};
use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub sweep: SpeedSweepArgs,
    /// Unbalance SHAFT:NODE:G_MM[:PHASE_DEG] (NODE as in the file's `at:`; m·e in g·mm;
    /// phase from +x towards +y at t = 0, default 0); repeatable.
    #[arg(long = "unbalance", required = true)]
    pub unbalances: Vec<String>,
    /// Probe SHAFT:NODE[:x|y|major] (default x); repeatable.
    #[arg(long = "probe", required = true)]
    pub probes: Vec<String>,
    /// Write the Bode and polar plots to this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Local maxima below this fraction of a probe's largest amplitude are not listed
    /// as peaks.
    #[arg(long, default_value_t = 0.01)]
    pub min_peak_fraction: f64,
}

pub(super) fn node_of(
    model: &Model,
    shaft: &str,
    node: &str,
    what: &str,
) -> anyhow::Result<(usize, NodeId)> {
    let s = model
        .shafts
        .iter()
        .position(|s| s.name == shaft)
        .with_context(|| {
            let known: Vec<&str> = model.shafts.iter().map(|s| s.name.as_str()).collect();
            format!("{what}: no shaft {shaft:?} (known: {})", known.join(", "))
        })?;
    let k: usize = node
        .parse()
        .with_context(|| format!("{what}: node {node:?} is not a node number"))?;
    let n = model.shafts[s].file_node(k).with_context(|| {
        format!(
            "{what}: shaft {shaft:?} has nodes 0..={}, not {k}",
            model.shafts[s].file_nodes.len().saturating_sub(1)
        )
    })?;
    Ok((s, n))
}

/// Parses `SHAFT:NODE:G_MM[:PHASE_DEG]`.
pub fn parse_unbalance(model: &Model, text: &str) -> anyhow::Result<Unbalance> {
    let what = format!("--unbalance {text}");
    let parts: Vec<&str> = text.split(':').collect();
    if !(3..=4).contains(&parts.len()) {
        anyhow::bail!("{what}: expected SHAFT:NODE:G_MM[:PHASE_DEG]");
    }
    let (shaft, node) = node_of(model, parts[0], parts[1], &what)?;
    let g_mm: f64 = parts[2]
        .parse()
        .with_context(|| format!("{what}: m·e {:?} is not a number (g·mm)", parts[2]))?;
    let phase_deg: f64 = match parts.get(3) {
        Some(p) => p
            .parse()
            .with_context(|| format!("{what}: phase {p:?} is not a number (degrees)"))?,
        None => 0.0,
    };
    if !g_mm.is_finite() || g_mm < 0.0 || !phase_deg.is_finite() {
        anyhow::bail!("{what}: need a finite m·e ≥ 0 g·mm and a finite phase");
    }
    Ok(Unbalance {
        shaft,
        node,
        mass_eccentricity_kg_m: g_mm * 1e-6,
        phase_deg,
    })
}

/// Parses `SHAFT:NODE[:x|y|major]`.
pub fn parse_probe(model: &Model, text: &str) -> anyhow::Result<Probe> {
    let what = format!("--probe {text}");
    let parts: Vec<&str> = text.split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        anyhow::bail!("{what}: expected SHAFT:NODE[:x|y|major]");
    }
    let (_, node) = node_of(model, parts[0], parts[1], &what)?;
    let direction = match parts.get(2).copied().unwrap_or("x") {
        "x" => ProbeDirection::X,
        "y" => ProbeDirection::Y,
        "major" => ProbeDirection::Major,
        other => anyhow::bail!("{what}: direction {other:?} is not x, y or major"),
    };
    Ok(Probe {
        name: format!("{}:{}:{}", parts[0], parts[1], direction.as_str()),
        node,
        direction,
    })
}

pub fn run(args: &ResponseArgs) -> anyhow::Result<ExitCode> {
    let l = args.common.load()?;
    let (from, to) = args.sweep.range(&l.model)?;
    let unbalances = args
        .unbalances
        .iter()
        .map(|u| parse_unbalance(&l.model, u))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let probes = args
        .probes
        .iter()
        .map(|p| parse_probe(&l.model, p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if !(0.0..1.0).contains(&args.min_peak_fraction) {
        anyhow::bail!(
            "--min-peak-fraction {}: need a value in [0, 1)",
            args.min_peak_fraction
        );
    }
    let progress = Progress::new(1, args.common.quiet, "response");
    let r = unbalance_response(
        &l.system,
        &unbalances,
        &probes,
        &ResponseOptions {
            load_nm: l.load_nm,
            speeds_rpm: linspace(from, to, args.sweep.steps),
            min_peak_fraction: args.min_peak_fraction,
        },
    )
    .with_context(|| {
        format!(
            "unbalance response {from}..{to} rpm of {}",
            args.common.model.display()
        )
    })?;
    progress.finish();
    if let Some(path) = &args.plot {
        response_plot(
            path,
            &r,
            &ResponsePlotOptions {
                title: format!(
                    "Unbalance response: {} at {:.0} N·m",
                    l.model.name, l.load_nm
                ),
                width_px: 1500,
                height_px: 850,
                envelope: Some(l.model.operating),
            },
        )?;
    }
    match args.common.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&to_json(&r))?),
        Format::Csv => print_csv(&r),
        Format::Table => print_table(&r),
    }
    Ok(ExitCode::SUCCESS)
}

/// The documented JSON shape of `response`.
pub fn to_json(r: &Response) -> serde_json::Value {
    let um = |v: f64| json_number(v * 1e6);
    json!({
        "speeds_rpm": r.speeds_rpm,
        "probes": r.probes.iter().map(|p| json!({
            "name": p.name,
            "direction": p.direction.as_str(),
            "amplitude_um": p.amplitude_m.iter().map(|&a| um(a)).collect::<Vec<_>>(),
            "phase_deg": p.phase_deg.iter().map(|&v| json_number(v)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "peaks": r.peaks.iter().map(|k| json!({
            "probe": k.probe,
            "speed_rpm": json_number(k.speed_rpm),
            "amplitude_um": um(k.amplitude_m),
            "amplification_factor": k.amplification_factor.map(json_number),
            "half_power_rpm": k.half_power_rpm.map(|(a, b)| [json_number(a), json_number(b)]),
            "separation_margin_percent": json_number(k.margin.margin_percent),
            "required_margin_percent": json_number(k.margin.required_margin_percent),
            "pass": k.margin.pass,
            "modal_frequency_hz": k.nearest_mode.map(|m| json_number(m.frequency_hz)),
            "modal_damping_ratio": k.nearest_mode.map(|m| json_number(m.damping_ratio)),
            "modal_amplification_factor": k.nearest_mode.map(|m| json_number(m.amplification_factor)),
        })).collect::<Vec<_>>(),
    })
}

fn print_csv(r: &Response) {
    let mut header = vec!["speed_rpm".to_string()];
    for p in &r.probes {
        header.push(format!("{} amplitude_um", p.name));
        header.push(format!("{} phase_deg", p.name));
    }
    println!("{}", header.join(","));
    for (k, n) in r.speeds_rpm.iter().enumerate() {
        let mut row = vec![format!("{n:.3}")];
        for p in &r.probes {
            row.push(format!("{:.6e}", p.amplitude_m[k] * 1e6));
            row.push(num(p.phase_deg[k], 3));
        }
        println!("{}", row.join(","));
    }
}

fn print_table(r: &Response) {
    println!(
        "unbalance response {:.0}–{:.0} rpm, {} speeds, {} probes",
        r.speeds_rpm.first().copied().unwrap_or(0.0),
        r.speeds_rpm.last().copied().unwrap_or(0.0),
        r.speeds_rpm.len(),
        r.probes.len()
    );
    for p in &r.probes {
        let (k, a) = p
            .amplitude_m
            .iter()
            .enumerate()
            .fold((0, 0.0), |b, (k, &a)| if a > b.1 { (k, a) } else { b });
        println!(
            "  {}: largest {:.3} µm at {:.0} rpm",
            p.name,
            a * 1e6,
            r.speeds_rpm.get(k).copied().unwrap_or(0.0)
        );
    }
    if r.peaks.is_empty() {
        println!("no resonance peak inside the sweep");
        return;
    }
    println!(
        "{:<22} {:>10} {:>12} {:>14} {:>8} {:>9} {:>10} {:>10} {:>6}",
        "probe",
        "peak rpm",
        "amp µm",
        "half-power rpm",
        "AF",
        "modal AF",
        "margin %",
        "needed %",
        "pass"
    );
    for k in &r.peaks {
        println!(
            "{:<22} {:>10.1} {:>12.4} {:>14} {:>8} {:>9} {:>10} {:>10} {:>6}",
            k.probe,
            k.speed_rpm,
            k.amplitude_m * 1e6,
            k.half_power_rpm
                .map_or("-".into(), |(a, b)| format!("{a:.0}–{b:.0}")),
            k.amplification_factor.map_or("-".into(), |a| num(a, 2)),
            k.nearest_mode
                .map_or("-".into(), |m| num(m.amplification_factor, 2)),
            num(k.margin.margin_percent, 1),
            num(k.margin.required_margin_percent, 1),
            if k.margin.pass { "yes" } else { "NO" }
        );
    }
}
