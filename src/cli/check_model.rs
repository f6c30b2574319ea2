//! `check-model`: validate a machine description and summarise it, as a table for
//! people or as JSON for scripts (the same facts in both).

use super::format::TableOrJson;
use crate::model::Model;
use crate::plot::{geometry_figure_size, geometry_plot, GeometryPlotOptions};
use crate::report::{self, CheckModelReport, CheckModelRequest, ModelSummary, Verdict};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CheckModelArgs {
    /// Machine description file (YAML).
    #[arg(required_unless_present = "model", conflicts_with = "model")]
    file: Option<PathBuf>,
    /// The machine description file, as the analysis commands take it.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Draw the rotor geometry to FILE (.svg or .png): each shaft's profile with its
    /// elements, layers, nodes, rigid bodies, gears and bearings.
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// `table` for people; `json`: one object on stdout (`"valid": false` and the
    /// `"error"` when the file is invalid).
    #[arg(long, value_enum, default_value_t = TableOrJson::Table)]
    format: TableOrJson,
    /// No progress output on stderr (check-model has none; accepted as by every
    /// analysis command). Warnings and errors still print.
    #[arg(long)]
    quiet: bool,
}

impl CheckModelArgs {
    fn file(&self) -> &Path {
        self.model
            .as_deref()
            .or(self.file.as_deref())
            .unwrap_or_else(|| Path::new(""))
    }
}

pub fn run(args: &CheckModelArgs) -> anyhow::Result<ExitCode> {
    let file = args.file();
    let req = CheckModelRequest::default();
    let (model, mut report) = match super::format::read_model(file) {
        Ok(f) => {
            let report = report::check_model(&f, &req, &|| {})?;
            (Some(f.model), report)
        }
        Err(e) => (None, CheckModelReport::invalid(file, e.to_string())),
    };
    let (Some(model), Verdict::Valid(summary)) = (&model, &mut report.verdict) else {
        if let Verdict::Invalid { error } = &report.verdict {
            eprintln!("invalid: {error}");
        }
        if args.format == TableOrJson::Json {
            println!("{}", report.to_json_pretty()?);
        }
        return Ok(ExitCode::from(1));
    };
    if let Some(w) = summary.support_warning() {
        eprintln!("warning: {w}");
    }
    match args.format {
        TableOrJson::Table => {
            print_table(summary, req.count_rigid_max_dof);
            if let Some(out) = &args.plot {
                draw(out, model)?;
                println!("  geometry plot: {}", out.display());
            }
        }
        TableOrJson::Json => {
            let drawn = args.plot.as_deref().map(|out| draw(out, model));
            if let Some(Ok(())) = drawn {
                summary.geometry_plot = args.plot.as_ref().map(|p| p.display().to_string());
            }
            println!("{}", report.to_json_pretty()?);
            if let Some(Err(e)) = drawn {
                return Err(e);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn draw(out: &Path, model: &Model) -> anyhow::Result<()> {
    let (width_px, height_px) = geometry_figure_size(model, 1400);
    geometry_plot(
        out,
        model,
        &GeometryPlotOptions {
            title: format!("{}: rotor geometry", model.name),
            width_px,
            height_px,
        },
    )
    .with_context(|| format!("writing the geometry plot {}", out.display()))
}

fn print_table(s: &ModelSummary, count_rigid_max_dof: usize) {
    println!("model '{}' ({}): valid", s.model, s.file);
    println!(
        "  {} shaft(s), {} nodes, {} DOF",
        s.shafts.len(),
        s.node_count,
        s.dof
    );
    for sh in &s.shafts {
        let features = match (sh.conical_elements, sh.layered_elements) {
            (0, 0) => String::new(),
            (c, l) => format!(" ({c} conical, {l} with layers)"),
        };
        println!(
            "  shaft '{}': {} elements{features}, nodes {}:0..={} ({} in the assembly), length {:.1} mm, mass {:.3} kg, speed ratio {:+.6}{}",
            sh.name,
            sh.elements,
            sh.name,
            sh.last_file_node,
            sh.assembly_nodes,
            sh.length_mm,
            sh.mass_kg,
            sh.speed_ratio,
            if sh.reference { " (reference)" } else { "" }
        );
    }
    for b in &s.rigid_bodies {
        println!(
            "  body '{}' at node {}: {:.3} kg, J_d {:.4e}, J_p {:.4e} kg·m²",
            b.name, b.node, b.mass_kg, b.diametral_inertia_kg_m2, b.polar_inertia_kg_m2
        );
    }
    for b in &s.bearings {
        println!(
            "  bearing '{}' at node {}: k_xx {:.3e} N/m, k_zz {:.3e} N/m{}{}",
            b.name,
            b.node,
            b.k_xx_n_per_m,
            b.k_zz_n_per_m,
            if b.added_mass_xx_kg != 0.0 || b.added_mass_yy_kg != 0.0 {
                format!(", added mass m_xx {:.3} kg", b.added_mass_xx_kg)
            } else {
                String::new()
            },
            if b.speed_dependent {
                ", speed-dependent"
            } else {
                ""
            }
        );
        if let Some(p) = &b.pedestal {
            let [dx, dy] = p.dofs;
            println!(
                "    on a pedestal: {:.3} kg, k_xx {:.3e} N/m, k_yy {:.3e} N/m to ground (DOFs {dx}, {dy}: x, y)",
                p.mass_kg, p.k_xx_n_per_m, p.k_yy_n_per_m
            );
        }
    }
    for gs in &s.gear_sets {
        println!(
            "  gear set '{}': {}/{} teeth ({} → {}), ratio {:.4}, {} helix/helices",
            gs.name,
            gs.teeth_a,
            gs.teeth_b,
            gs.shaft_a,
            gs.shaft_b,
            gs.ratio,
            gs.helices.len()
        );
        for h in &gs.helices {
            println!(
                "    helix '{}': nodes {}–{}, base radii {:.2}/{:.2} mm, α_t {:.3}°, β_b {:.3}°, ε_α {:.3}, ε_β {:.3}",
                h.name,
                h.node_a,
                h.node_b,
                h.base_radius_a_mm,
                h.base_radius_b_mm,
                h.transverse_pressure_angle_deg,
                h.base_helix_angle_deg,
                h.transverse_contact_ratio,
                h.overlap_ratio
            );
        }
    }
    let o = &s.operating;
    println!(
        "  operating: {:.0}–{:.0} rpm (trip {:.0}), rated load {:.1} N·m",
        o.min_speed_rpm, o.max_continuous_speed_rpm, o.trip_speed_rpm, o.rated_load_nm
    );
    let expected = s.expected_rigid_body_modes;
    match s.rigid_body_modes {
        Some(n) => println!(
            "  rigid-body modes at standstill: {n} (expected {expected}: the free rotation of each drive train)"
        ),
        None => println!("  rigid-body modes: not counted above {count_rigid_max_dof} DOF"),
    }
}
