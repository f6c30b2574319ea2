//! Shared builders for the end-to-end tests: small models written as YAML text,
//! so the tests exercise the same parser and validation as users' files.
#![allow(dead_code)]

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, ModalResult};
use geared_rotor_monitor::model::Model;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The command-line binary of this package, as a user runs it.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
}

pub fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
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
