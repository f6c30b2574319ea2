//! Shared builders for the end-to-end tests: small models written as YAML text,
//! so the tests exercise the same parser and validation as users' files.
#![allow(dead_code)]

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, ModalResult};
use geared_rotor_monitor::model::Model;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The command-line binary of this package, as a user runs it.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
}

pub fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The assembled system of a machine file of the repository (`config/…`).
pub fn system_of(file: &str) -> System {
    let model =
        Model::from_file(&repo_path(file)).unwrap_or_else(|e| panic!("{file} does not load: {e}"));
    System::new(&model).unwrap_or_else(|e| panic!("{file} does not assemble: {e}"))
}

/// The bundled example rig (`config/double_helical_rig.yaml`), assembled.
pub fn rig() -> System {
    system_of("config/double_helical_rig.yaml")
}

/// The Python of the tests' venv: `GRM_PYTHON`, else `.venv/bin/python` at the
/// crate root (what `.ci/run` creates), with the command to create it when missing.
pub fn python() -> PathBuf {
    let p = match std::env::var("GRM_PYTHON") {
        Ok(p) => PathBuf::from(p),
        Err(_) => repo_path(".venv/bin/python"),
    };
    assert!(
        p.exists(),
        "no Python for the tests at {}: set GRM_PYTHON, or create the venv at the crate root:\n  \
         python3.11 -m venv .venv && .venv/bin/pip install -r tests/py/requirements.txt \
         -r tests/py/requirements-ros.txt -r tests/py/requirements-ros-build.txt",
        p.display()
    );
    p
}

pub fn model_from_yaml(text: &str) -> Model {
    match Model::from_yaml_str(text, Path::new("test.yaml")) {
        Ok(m) => m,
        Err(e) => panic!("test model does not validate: {e}\n{text}"),
    }
}

pub fn modes_at(model: &Model, speed_rpm: f64, load_nm: f64) -> ModalResult {
    let system = System::new(model).expect("assembly");
    let op = system
        .operating_point(speed_rpm, load_nm)
        .expect("operating point");
    modal::solve(&system, &op, &ModalOptions::default()).expect("modal solve")
}

/// A uniform steel shaft of `elements` equal elements, optional supports at both ends.
pub fn uniform_shaft_yaml(
    length_mm: f64,
    diameter_mm: f64,
    elements: usize,
    supports: &str,
    extra: &str,
) -> String {
    format!(
        r#"
name: uniform shaft
reference_shaft: s
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: s
    material: steel
    elements:
      - {{ length_mm: {length_mm}, outer_diameter_mm: {diameter_mm}, subdivide: {elements} }}
{supports}
{extra}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 1000, trip_speed_rpm: 1100 }}
"#
    )
}

/// Distinct frequencies (Hz) of modes passing `keep`, merging repeated roots within `rel`.
pub fn distinct(
    result: &ModalResult,
    keep: impl Fn(&geared_rotor_monitor::modal::Mode) -> bool,
    rel: f64,
) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for m in result.modes.iter().filter(|m| keep(m)) {
        if out
            .last()
            .is_none_or(|&l| (m.frequency_hz - l).abs() > rel * l)
        {
            out.push(m.frequency_hz);
        }
    }
    out
}

/// Bearing stiffness of [`jeffcott`] (each bearing, x and y), N/m.
pub const JEFFCOTT_K_BEARING_N_PER_M: f64 = 2.0e5;
/// Damping ratio of [`jeffcott`]'s cylindrical mode.
pub const JEFFCOTT_ZETA: f64 = 0.05;
/// Disk mass of [`jeffcott`], kg.
pub const JEFFCOTT_DISK_KG: f64 = 100.0;

/// A 0.2 m long, 0.2 m diameter steel shaft (bending + shear stiffness ~2e10 N/m,
/// 5e4 times the bearings': rigid to ~2e-5) with a disk at its centre, on two isotropic
/// bearings with the damping that gives the cylindrical mode ζ = [`JEFFCOTT_ZETA`].
/// Returns the model and the rigid-shaft Jeffcott m, k, c (kg, N/m, N·s/m).
pub fn jeffcott() -> (Model, f64, f64, f64) {
    let shaft_kg = 7800.0 * PI * 0.01 * 0.2;
    let m = JEFFCOTT_DISK_KG + shaft_kg;
    let k = 2.0 * JEFFCOTT_K_BEARING_N_PER_M;
    let c = 2.0 * JEFFCOTT_ZETA * (k * m).sqrt();
    let yaml = format!(
        r#"
name: jeffcott
reference_shaft: s
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: s
    material: steel
    elements:
      - {{ length_mm: 100, outer_diameter_mm: 200 }}
      - {{ length_mm: 100, outer_diameter_mm: 200 }}
disks:
  - {{ name: disk, at: {{ shaft: s, node: 1 }}, mass_kg: {JEFFCOTT_DISK_KG}, diametral_inertia_kg_m2: 0.5, polar_inertia_kg_m2: 1.0 }}
bearings:
  - {{ name: a, at: {{ shaft: s, node: 0 }}, stiffness: {{ x_x: {JEFFCOTT_K_BEARING_N_PER_M}, y_y: {JEFFCOTT_K_BEARING_N_PER_M}, z_z: 1.0e8 }}, damping: {{ x_x: {cb}, y_y: {cb} }} }}
  - {{ name: b, at: {{ shaft: s, node: 2 }}, stiffness: {{ x_x: {JEFFCOTT_K_BEARING_N_PER_M}, y_y: {JEFFCOTT_K_BEARING_N_PER_M} }}, damping: {{ x_x: {cb}, y_y: {cb} }} }}
operating: {{ min_speed_rpm: 1500, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }}
excitation: {{ mesh_harmonics: [], shaft_orders: [1] }}
"#,
        cb = c / 2.0
    );
    (model_from_yaml(&yaml), m, k, c)
}

/// A machine file's text with every bearing's stiffness zero and its damping kept:
/// each free direction is then held by a damper alone (one zero root, not two).
pub fn without_bearing_stiffness(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        match line.find("stiffness: {") {
            Some(at) if line.trim_start().starts_with("stiffness") => {
                out.push_str(&line[..at]);
                out.push_str("stiffness: { x_x: 0 }");
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

/// Interior local maxima of `y` with their prominence: the height above the higher of
/// the two lowest points between the peak and the next higher point (or the end of
/// the grid) on either side.
pub fn peaks_with_prominence(y: &[f64]) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    for i in 1..y.len().saturating_sub(1) {
        if !(y[i] > y[i - 1] && y[i] >= y[i + 1]) {
            continue;
        }
        let low = |range: &mut dyn Iterator<Item = usize>| {
            let mut m = y[i];
            for j in range {
                if y[j] > y[i] {
                    break;
                }
                m = m.min(y[j]);
            }
            m
        };
        let left = low(&mut (0..i).rev());
        let right = low(&mut (i + 1..y.len()));
        out.push((i, y[i] - left.max(right)));
    }
    out
}
