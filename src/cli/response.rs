//! `response`: the unbalance response at probes over a speed sweep, its peaks with
//! the API 684 half-power AF and separation margins; optionally a Bode + polar figure.
//! With `--excitation mesh|both`, also the gear-mesh response (STE and stiffness
//! ripple): dynamic mesh and bearing forces per gear set and harmonic, and their peaks.

use super::format::Format;
use super::sweep::{num, CommonArgs, Progress, SpeedSweepArgs};
use crate::analysis::mesh_response::{MeshResponse, RippleShape};
use crate::analysis::response::Response;
use crate::plot::{mesh_response_plot, response_plot, ResponsePlotOptions};
use crate::report::{self, Excitation, ResponseRequest};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub sweep: SpeedSweepArgs,
    /// Unbalance SHAFT:NODE:G_MM[:PHASE_DEG] (NODE as in the file's `at:`; m·e in g·mm;
    /// phase from +x towards +y at t = 0, default 0); repeatable; needed for
    /// `--excitation unbalance|both`.
    #[arg(long = "unbalance")]
    pub unbalances: Vec<String>,
    /// Probe SHAFT:NODE[:x|y|major] (default x); repeatable; needed for the unbalance
    /// response, optional for the mesh response.
    #[arg(long = "probe")]
    pub probes: Vec<String>,
    /// What drives the response.
    #[arg(long, value_enum, default_value_t = ExcitationArg::Unbalance)]
    pub excitation: ExcitationArg,
    /// Static transmission error A[:H]: amplitude in µm along the tooth normal at mesh
    /// harmonic H (default 1), on every helix of the chosen gear sets; repeatable.
    #[arg(long = "ste-um")]
    pub ste_um: Vec<String>,
    /// Gear set to excite (by name); repeatable [default: every gear set].
    #[arg(long = "gear-set")]
    pub gear_sets: Vec<String>,
    /// Leave out the mesh-stiffness ripple (the model's `variation`).
    #[arg(long)]
    pub no_ripple: bool,
    /// Shape of the stiffness ripple over a mesh cycle.
    #[arg(long, value_enum, default_value_t = RippleArg::Cosine)]
    pub ripple_shape: RippleArg,
    /// Write the Bode and polar plots to this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Local maxima below this fraction of a probe's largest amplitude are not listed
    /// as peaks.
    #[arg(long, default_value_t = 0.01)]
    pub min_peak_fraction: f64,
}

/// What drives the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExcitationArg {
    Unbalance,
    Mesh,
    Both,
}

/// Mesh-stiffness ripple shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RippleArg {
    /// ½·peak-to-peak·cos: mesh harmonic 1 only.
    Cosine,
    /// The contact-ratio rectangular wave of `simulate --variation model`.
    Rectangular,
}

pub fn run(args: &ResponseArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.common.model)?;
    let req = ResponseRequest {
        load_nm: args.common.load_nm,
        from_rpm: args.sweep.from_rpm,
        to_rpm: args.sweep.to_rpm,
        steps: args.sweep.steps,
        unbalances: args.unbalances.clone(),
        probes: args.probes.clone(),
        excitation: match args.excitation {
            ExcitationArg::Unbalance => Excitation::Unbalance,
            ExcitationArg::Mesh => Excitation::Mesh,
            ExcitationArg::Both => Excitation::Both,
        },
        ste_um: args.ste_um.clone(),
        gear_sets: args.gear_sets.clone(),
        ripple: (!args.no_ripple).then_some(match args.ripple_shape {
            RippleArg::Cosine => RippleShape::Cosine,
            RippleArg::Rectangular => RippleShape::Rectangular,
        }),
        min_peak_fraction: args.min_peak_fraction,
    };
    let progress = Progress::new(1, args.common.quiet, "response");
    let report = report::response(&file, &req, &|| progress.tick());
    progress.finish();
    let report = report?;
    let model = &file.model;
    if let Some(path) = &args.plot {
        if let Some(r) = &report.unbalance {
            response_plot(
                path,
                r,
                &ResponsePlotOptions {
                    title: format!(
                        "Unbalance response: {} at {:.0} N·m",
                        model.name, report.load_nm
                    ),
                    width_px: 1500,
                    height_px: 850,
                    envelope: Some(model.operating),
                },
            )?;
        }
        if let Some(m) = &report.mesh {
            let target = if report.unbalance.is_some() {
                mesh_plot_path(path)
            } else {
                path.clone()
            };
            mesh_response_plot(
                &target,
                m,
                &ResponsePlotOptions {
                    title: format!("Mesh response: {} at {:.0} N·m", model.name, report.load_nm),
                    width_px: 1500,
                    height_px: 850,
                    envelope: Some(model.operating),
                },
            )?;
        }
    }
    match args.common.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => print_csv(
            &report.speeds_rpm,
            report.unbalance.as_ref(),
            report.mesh.as_ref(),
        ),
        Format::Table => {
            if let Some(r) = &report.unbalance {
                print_table(r);
            }
            if let Some(m) = &report.mesh {
                print_mesh_table(m);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `fig.svg` → `fig_mesh.svg`: where the mesh figure goes beside the unbalance one.
fn mesh_plot_path(path: &std::path::Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}_mesh{ext}"))
}

fn print_mesh_table(m: &MeshResponse) {
    println!(
        "mesh response {:.0}–{:.0} rpm, {} speeds, {} lines (gear set × harmonic)",
        m.speeds_rpm.first().copied().unwrap_or(0.0),
        m.speeds_rpm.last().copied().unwrap_or(0.0),
        m.speeds_rpm.len(),
        m.lines.len()
    );
    let largest = |v: &[f64]| {
        v.iter()
            .enumerate()
            .fold((0, 0.0), |b, (k, &a)| if a > b.1 { (k, a) } else { b })
    };
    for l in &m.lines {
        let (k, f) = largest(&l.set_force_n);
        // The refined peak where one stands above the grid's largest value (the grid
        // steps over the top of a sharp resonance).
        let refined = m
            .peaks
            .iter()
            .filter(|p| p.gear_set == l.gear_set && p.harmonic == l.harmonic && p.force_n > f)
            .max_by(|a, b| a.force_n.total_cmp(&b.force_n));
        match refined {
            Some(p) => println!(
                "  {} h{}: largest set force {:.1} N at {:.1} rpm ({:.1} Hz, refined peak; {:.1} N on the grid)",
                l.gear_set, l.harmonic, p.force_n, p.speed_rpm, p.frequency_hz, f
            ),
            None => println!(
                "  {} h{}: largest set force {:.1} N at {:.0} rpm ({:.1} Hz)",
                l.gear_set,
                l.harmonic,
                f,
                m.speeds_rpm.get(k).copied().unwrap_or(0.0),
                l.frequency_hz.get(k).copied().unwrap_or(0.0)
            ),
        }
        for b in &l.bearings {
            let (k, f) = largest(&b.force_n);
            println!(
                "    bearing {}: largest {:.1} N at {:.0} rpm",
                b.name,
                f,
                m.speeds_rpm.get(k).copied().unwrap_or(0.0)
            );
        }
    }
    if m.peaks.is_empty() {
        println!("no mesh-force peak inside the sweep");
        return;
    }
    println!(
        "{:<10} {:>3} {:>10} {:>10} {:>12} {:>8} {:>10} {:>8}",
        "gear set", "h", "peak rpm", "freq Hz", "force N", "AF", "mode Hz", "mode ζ"
    );
    for k in &m.peaks {
        println!(
            "{:<10} {:>3} {:>10.1} {:>10.1} {:>12.2} {:>8} {:>10} {:>8}",
            k.gear_set,
            k.harmonic,
            k.speed_rpm,
            k.frequency_hz,
            k.force_n,
            k.amplification_factor.map_or("-".into(), |a| num(a, 2)),
            k.nearest_mode
                .map_or("-".into(), |m| num(m.frequency_hz, 1)),
            k.nearest_mode
                .map_or("-".into(), |m| num(m.damping_ratio, 4)),
        );
    }
}

fn print_csv(speeds_rpm: &[f64], r: Option<&Response>, m: Option<&MeshResponse>) {
    let mut header = vec!["speed_rpm".to_string()];
    if let Some(r) = r {
        for p in &r.probes {
            header.push(format!("{} amplitude_um", p.name));
            header.push(format!("{} phase_deg", p.name));
        }
    }
    if let Some(m) = m {
        for l in &m.lines {
            let tag = format!("{} h{}", l.gear_set, l.harmonic);
            header.push(format!("{tag} set_force_n"));
            for h in &l.helices {
                header.push(format!("{tag} {} force_n", h.name));
                header.push(format!("{tag} {} dte_um", h.name));
            }
            for b in &l.bearings {
                header.push(format!("{tag} bearing {} force_n", b.name));
            }
        }
    }
    println!("{}", header.join(","));
    for (k, n) in speeds_rpm.iter().enumerate() {
        let mut row = vec![format!("{n:.3}")];
        if let Some(r) = r {
            for p in &r.probes {
                row.push(format!("{:.6e}", p.amplitude_m[k] * 1e6));
                row.push(num(p.phase_deg[k], 3));
            }
        }
        if let Some(m) = m {
            for l in &m.lines {
                row.push(format!("{:.6e}", l.set_force_n[k]));
                for h in &l.helices {
                    row.push(format!("{:.6e}", h.force_n[k]));
                    row.push(format!("{:.6e}", h.dte_m[k] * 1e6));
                }
                for b in &l.bearings {
                    row.push(format!("{:.6e}", b.force_n[k]));
                }
            }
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
            "  {}: largest {} µm at {:.0} rpm",
            p.name,
            crate::plot::response::tick(a * 1e6),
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
