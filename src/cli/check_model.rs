//! `check-model`: validate a machine description and summarise it, as a table for
//! people or as JSON for scripts (the same facts in both).

use super::format::TableOrJson;
use crate::fem::shaft::TimoshenkoShaft;
use crate::fem::System;
use crate::modal::rigid_body_count;
use crate::model::Model;
use crate::plot::{geometry_figure_size, geometry_plot, GeometryPlotOptions};
use anyhow::Context;
use serde::Serialize;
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

/// What `check-model` reports about a valid model.
#[derive(Debug, Serialize)]
struct Summary {
    model: String,
    file: String,
    valid: bool,
    node_count: usize,
    dof: usize,
    shafts: Vec<ShaftSummary>,
    rigid_bodies: Vec<BodySummary>,
    bearings: Vec<BearingSummary>,
    gear_sets: Vec<GearSetSummary>,
    operating: OperatingSummary,
    /// Rigid-body modes at standstill (the null space of K); `None` above
    /// [`COUNT_RIGID_MAX_DOF`].
    rigid_body_modes: Option<usize>,
    /// One free rotation per drive train.
    expected_rigid_body_modes: usize,
    /// Directions no bearing holds (x, y, z (axial)).
    unheld_directions: Vec<String>,
    /// The model's own warnings and the support warning, as printed on stderr.
    warnings: Vec<String>,
    geometry_plot: Option<String>,
}

#[derive(Debug, Serialize)]
struct ShaftSummary {
    name: String,
    elements: usize,
    conical_elements: usize,
    layered_elements: usize,
    /// File nodes `name:0..=last_file_node`.
    last_file_node: usize,
    assembly_nodes: usize,
    length_mm: f64,
    mass_kg: f64,
    speed_ratio: f64,
    reference: bool,
}

#[derive(Debug, Serialize)]
struct BodySummary {
    name: String,
    node: String,
    mass_kg: f64,
    diametral_inertia_kg_m2: f64,
    polar_inertia_kg_m2: f64,
}

#[derive(Debug, Serialize)]
struct BearingSummary {
    name: String,
    node: String,
    k_xx_n_per_m: f64,
    k_zz_n_per_m: f64,
    added_mass_xx_kg: f64,
    added_mass_yy_kg: f64,
    speed_dependent: bool,
    pedestal: Option<PedestalSummary>,
}

#[derive(Debug, Serialize)]
struct PedestalSummary {
    mass_kg: f64,
    k_xx_n_per_m: f64,
    k_yy_n_per_m: f64,
    /// Global DOF indices of the pedestal's x and y.
    dofs: [usize; 2],
}

#[derive(Debug, Serialize)]
struct GearSetSummary {
    name: String,
    teeth_a: u32,
    teeth_b: u32,
    shaft_a: String,
    shaft_b: String,
    /// Reduction ratio |Ω_a/Ω_b|.
    ratio: f64,
    helices: Vec<HelixSummary>,
}

#[derive(Debug, Serialize)]
struct HelixSummary {
    name: String,
    node_a: String,
    node_b: String,
    base_radius_a_mm: f64,
    base_radius_b_mm: f64,
    transverse_pressure_angle_deg: f64,
    base_helix_angle_deg: f64,
    transverse_contact_ratio: f64,
    overlap_ratio: f64,
}

#[derive(Debug, Serialize)]
struct OperatingSummary {
    min_speed_rpm: f64,
    max_continuous_speed_rpm: f64,
    trip_speed_rpm: f64,
    rated_load_nm: f64,
}

pub fn run(args: &CheckModelArgs) -> anyhow::Result<ExitCode> {
    let file = args.file();
    let invalid = |e: String| -> anyhow::Result<ExitCode> {
        eprintln!("invalid: {e}");
        if args.format == TableOrJson::Json {
            let v = serde_json::json!({ "file": file.display().to_string(), "valid": false, "error": e });
            println!("{}", serde_json::to_string_pretty(&v)?);
        }
        Ok(ExitCode::from(1))
    };
    let model = match super::format::load_model(file) {
        Ok(m) => m,
        Err(e) => return invalid(e.to_string()),
    };
    let system = match System::new(&model) {
        Ok(s) => s,
        Err(e) => return invalid(format!("{}: {e}", file.display())),
    };
    let mut summary = summarise(&model, &system, file)?;
    if let Some(w) = support_warning(&summary) {
        eprintln!("warning: {w}");
    }
    match args.format {
        TableOrJson::Table => {
            print_table(&summary);
            if let Some(out) = &args.plot {
                draw(out, &model)?;
                println!("  geometry plot: {}", out.display());
            }
        }
        TableOrJson::Json => {
            let drawn = args.plot.as_deref().map(|out| draw(out, &model));
            if let Some(Ok(())) = drawn {
                summary.geometry_plot = args.plot.as_ref().map(|p| p.display().to_string());
            }
            println!("{}", serde_json::to_string_pretty(&summary)?);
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

fn summarise(model: &Model, system: &System, file: &Path) -> anyhow::Result<Summary> {
    let shafts = model
        .shafts
        .iter()
        .enumerate()
        .map(|(i, s)| ShaftSummary {
            name: s.name.clone(),
            elements: s.elements.len(),
            conical_elements: s
                .elements
                .iter()
                .filter(|e| e.layers.iter().any(|a| a.is_conical()))
                .count(),
            layered_elements: s.elements.iter().filter(|e| e.layers.len() > 1).count(),
            last_file_node: s.file_nodes.len().saturating_sub(1),
            assembly_nodes: s.node_count(),
            length_mm: s.elements.iter().map(|e| e.length_m).sum::<f64>() * 1e3,
            mass_kg: s
                .elements
                .iter()
                .map(|e| {
                    let em = TimoshenkoShaft::of(e).matrices();
                    // A rigid axial translation: uᵀMu = ∫ρA ds, every layer included.
                    em.mass[(2, 2)] + em.mass[(8, 8)] + 2.0 * em.mass[(2, 8)]
                })
                .sum(),
            speed_ratio: s.speed_ratio,
            reference: i == model.reference_shaft,
        })
        .collect();
    let rigid_bodies = model
        .rigid_bodies
        .iter()
        .map(|b| BodySummary {
            name: b.name.clone(),
            node: model.node_name(b.node),
            mass_kg: b.mass_kg,
            diametral_inertia_kg_m2: b.diametral_inertia_kg_m2,
            polar_inertia_kg_m2: b.polar_inertia_kg_m2,
        })
        .collect();
    let bearings = model
        .bearings
        .iter()
        .map(|b| {
            let (k, _) = b.at(0.0);
            BearingSummary {
                name: b.name.clone(),
                node: model.node_name(b.node),
                k_xx_n_per_m: k[0][0],
                k_zz_n_per_m: k[2][2],
                added_mass_xx_kg: b.mass_at(0.0)[0][0],
                added_mass_yy_kg: b.mass_at(0.0)[1][1],
                speed_dependent: b.is_speed_dependent(),
                pedestal: b.pedestal.as_ref().map(|p| PedestalSummary {
                    mass_kg: p.mass_kg,
                    k_xx_n_per_m: p.stiffness[0][0],
                    k_yy_n_per_m: p.stiffness[1][1],
                    dofs: model.pedestal_dofs(p),
                }),
            }
        })
        .collect();
    let gear_sets = model
        .gear_sets
        .iter()
        .map(|gs| GearSetSummary {
            name: gs.name.clone(),
            teeth_a: gs.teeth_a,
            teeth_b: gs.teeth_b,
            shaft_a: model.shafts[gs.shaft_a].name.clone(),
            shaft_b: model.shafts[gs.shaft_b].name.clone(),
            // The base radii's ratio (the teeth's with one module).
            ratio: 1.0 / gs.speed_ratio_b_over_a.abs(),
            helices: gs
                .helices
                .iter()
                .map(|&h| {
                    let m = &model.meshes[h];
                    let g = &m.geometry;
                    HelixSummary {
                        name: m.name.clone(),
                        node_a: model.node_name(m.node_a),
                        node_b: model.node_name(m.node_b),
                        base_radius_a_mm: g.base_radius_a_m() * 1e3,
                        base_radius_b_mm: g.base_radius_b_m() * 1e3,
                        transverse_pressure_angle_deg: g
                            .transverse_pressure_angle_rad()
                            .to_degrees(),
                        base_helix_angle_deg: g.base_helix_angle_rad().to_degrees(),
                        transverse_contact_ratio: g.transverse_contact_ratio(),
                        overlap_ratio: g.overlap_ratio(),
                    }
                })
                .collect(),
        })
        .collect();
    let o = &model.operating;
    let dof = model.dof_count();
    let rigid_body_modes = if dof <= COUNT_RIGID_MAX_DOF {
        let op = system.operating_point(0.0, o.rated_load_nm)?;
        Some(rigid_body_count(system, &op)?)
    } else {
        None
    };
    let mut summary = Summary {
        model: model.name.clone(),
        file: file.display().to_string(),
        valid: true,
        node_count: model.node_count,
        dof,
        shafts,
        rigid_bodies,
        bearings,
        gear_sets,
        operating: OperatingSummary {
            min_speed_rpm: o.min_speed_rpm,
            max_continuous_speed_rpm: o.max_continuous_speed_rpm,
            trip_speed_rpm: o.trip_speed_rpm,
            rated_load_nm: o.rated_load_nm,
        },
        rigid_body_modes,
        expected_rigid_body_modes: drive_trains(model),
        unheld_directions: [(0, "x"), (1, "y"), (2, "z (axial)")]
            .into_iter()
            .filter(|&(d, _)| model.bearings.iter().all(|b| b.at(0.0).0[d][d] == 0.0))
            .map(|(_, name)| name.to_string())
            .collect(),
        warnings: model.warnings.clone(),
        geometry_plot: None,
    };
    if let Some(w) = support_warning(&summary) {
        summary.warnings.push(w);
    }
    Ok(summary)
}

/// The warning for a model with more rigid-body modes than its drive trains' free
/// rotations: a shaft or the whole machine is not held in some direction, and every
/// analysis will show those zero-frequency modes.
fn support_warning(s: &Summary) -> Option<String> {
    let expected = s.expected_rigid_body_modes;
    let extra = s.rigid_body_modes.is_some_and(|n| n > expected);
    if !extra && s.unheld_directions.is_empty() {
        return None;
    }
    let n = s
        .rigid_body_modes
        .map_or_else(|| "extra".to_string(), |n| n.to_string());
    let why = if s.unheld_directions.is_empty() {
        "a shaft is held at too few points or directions (one bearing leaves it free to tilt)"
            .to_string()
    } else {
        format!(
            "no bearing has stiffness in {}",
            s.unheld_directions.join(", ")
        )
    };
    Some(format!(
        "{n} rigid-body modes where the drive train(s) need {expected}: {why}; every analysis will show the extra zero-frequency modes"
    ))
}

fn print_table(s: &Summary) {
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
        None => println!("  rigid-body modes: not counted above {COUNT_RIGID_MAX_DOF} DOF"),
    }
}

/// Models up to this many DOF get their rigid-body modes counted (a dense symmetric
/// eigenvalue problem: ≈ 0.1 s at 1000 DOF).
const COUNT_RIGID_MAX_DOF: usize = 1500;

/// Drive trains: shafts connected through gear sets (union–find); each turns freely
/// as a whole, which is one rigid-body mode a supported model must have.
fn drive_trains(model: &Model) -> usize {
    let mut parent: Vec<usize> = (0..model.shafts.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for gs in &model.gear_sets {
        let (a, b) = (root(&mut parent, gs.shaft_a), root(&mut parent, gs.shaft_b));
        parent[a] = b;
    }
    (0..parent.len())
        .filter(|&i| root(&mut parent, i) == i)
        .count()
}
