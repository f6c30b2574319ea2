//! `check-model`: validate a machine description and summarise it.

use crate::fem::System;
use crate::model::Model;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CheckModelArgs {
    /// Machine description file (YAML).
    file: PathBuf,
}

pub fn run(args: &CheckModelArgs) -> anyhow::Result<ExitCode> {
    let model = match Model::from_file(&args.file) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("invalid: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    if let Err(e) = System::new(&model) {
        eprintln!("invalid: {}: {e}", args.file.display());
        return Ok(ExitCode::from(1));
    }
    println!("model '{}' ({}): valid", model.name, args.file.display());
    println!(
        "  {} shaft(s), {} nodes, {} DOF",
        model.shafts.len(),
        model.node_count,
        model.dof_count()
    );
    for (i, s) in model.shafts.iter().enumerate() {
        let length: f64 = s.elements.iter().map(|e| e.length_m).sum();
        println!(
            "  shaft '{}': {} elements, nodes {}..={}, length {:.1} mm, speed ratio {:+.6}{}",
            s.name,
            s.elements.len(),
            s.first_node.0,
            s.first_node.0 + s.elements.len(),
            length * 1e3,
            s.speed_ratio,
            if i == model.reference_shaft {
                " (reference)"
            } else {
                ""
            }
        );
    }
    for b in &model.rigid_bodies {
        println!(
            "  body '{}' at node {}: {:.3} kg, J_d {:.4e}, J_p {:.4e} kg·m²",
            b.name, b.node.0, b.mass_kg, b.diametral_inertia_kg_m2, b.polar_inertia_kg_m2
        );
    }
    for b in &model.bearings {
        let (k, _) = b.at(0.0);
        println!(
            "  bearing '{}' at node {}: k_xx {:.3e} N/m, k_zz {:.3e} N/m{}",
            b.name,
            b.node.0,
            k[0][0],
            k[2][2],
            if b.is_speed_dependent() {
                ", speed-dependent"
            } else {
                ""
            }
        );
    }
    for gs in &model.gear_sets {
        let ratio = gs.teeth_b as f64 / gs.teeth_a as f64;
        println!(
            "  gear set '{}': {}/{} teeth ({} → {}), ratio {:.4}, {} helix/helices",
            gs.name,
            gs.teeth_a,
            gs.teeth_b,
            model.shafts[gs.shaft_a].name,
            model.shafts[gs.shaft_b].name,
            ratio,
            gs.helices.len()
        );
        for &h in &gs.helices {
            let m = &model.meshes[h];
            let g = &m.geometry;
            println!(
                "    helix '{}': nodes {}–{}, base radii {:.2}/{:.2} mm, α_t {:.3}°, β_b {:.3}°, ε_α {:.3}, ε_β {:.3}",
                m.name,
                m.node_a.0,
                m.node_b.0,
                g.base_radius_a_m() * 1e3,
                g.base_radius_b_m() * 1e3,
                g.transverse_pressure_angle_rad().to_degrees(),
                g.base_helix_angle_rad().to_degrees(),
                g.transverse_contact_ratio(),
                g.overlap_ratio()
            );
        }
    }
    let o = &model.operating;
    println!(
        "  operating: {:.0}–{:.0} rpm (trip {:.0}), rated load {:.1} N·m",
        o.min_speed_rpm, o.max_continuous_speed_rpm, o.trip_speed_rpm, o.rated_load_nm
    );
    Ok(ExitCode::SUCCESS)
}
