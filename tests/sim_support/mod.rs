//! Shared fixtures of the `sim_*` tests: a two-shaft spur pair with a clear
//! torsional mesh mode, written as a model file, and small signal fits.
#![allow(dead_code)]

use geared_rotor_monitor::model::Model;
use std::path::{Path, PathBuf};

/// Two shafts on journal + thrust bearings, a 20/40 spur pair of constant mesh
/// stiffness 3e8 N/m. `bearing_damping_s`: damping = that many seconds × stiffness
/// on the x, y, z rows (0: undamped); `mesh_damping_ratio` 0 gives no mesh damping.
pub fn spur_yaml(mesh_damping_ratio: f64, bearing_damping_s: f64, backlash_um: f64) -> String {
    let damping = if bearing_damping_s > 0.0 {
        format!(
            "damping: {{ x_x: {c}, y_y: {c}, z_z: {c} }}",
            c = 1.0e8 * bearing_damping_s
        )
    } else {
        String::new()
    };
    let mesh_damping = if mesh_damping_ratio > 0.0 {
        format!("damping: {{ ratio: {mesh_damping_ratio} }}")
    } else {
        String::new()
    };
    format!(
        r#"
name: spur pair (sim tests)
reference_shaft: pinion
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: pinion
    material: steel
    elements:
      - {{ length_mm: 80, outer_diameter_mm: 40 }}
      - {{ length_mm: 60, outer_diameter_mm: 40 }}
      - {{ length_mm: 60, outer_diameter_mm: 40 }}
  - name: wheel
    material: steel
    elements:
      - {{ length_mm: 60, outer_diameter_mm: 50 }}
      - {{ length_mm: 60, outer_diameter_mm: 50 }}
      - {{ length_mm: 80, outer_diameter_mm: 50 }}
disks:
  - {{ name: pinion coupling, at: {{ shaft: pinion, node: 0 }}, width_mm: 20, outer_diameter_mm: 80, inner_diameter_mm: 40 }}
  - {{ name: wheel coupling, at: {{ shaft: wheel, node: 3 }}, width_mm: 20, outer_diameter_mm: 100, inner_diameter_mm: 50 }}
bearings:
  - name: A
    at: {{ shaft: pinion, node: 1 }}
    stiffness: {{ x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8, rx_rx: 1.0e4, ry_ry: 1.0e4 }}
    {damping}
  - name: B
    at: {{ shaft: pinion, node: 3 }}
    stiffness: {{ x_x: 1.0e8, y_y: 1.0e8, rx_rx: 1.0e4, ry_ry: 1.0e4 }}
    {damping}
  - name: C
    at: {{ shaft: wheel, node: 0 }}
    stiffness: {{ x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8, rx_rx: 1.0e4, ry_ry: 1.0e4 }}
    {damping}
  - name: D
    at: {{ shaft: wheel, node: 2 }}
    stiffness: {{ x_x: 1.0e8, y_y: 1.0e8, rx_rx: 1.0e4, ry_ry: 1.0e4 }}
    {damping}
gear_sets:
  - name: S
    type: spur
    gear_a: {{ shaft: pinion, teeth: 20, nodes: [2], body_bore_diameter_mm: 40 }}
    gear_b: {{ shaft: wheel, teeth: 40, nodes: [1], body_bore_diameter_mm: 50 }}
    normal_module_mm: 4.0
    face_width_mm: 30.0
    stiffness: {{ model: constant, stiffness_n_per_m: 3.0e8 }}
    {mesh_damping}
    backlash_um: {backlash_um}
operating:
  min_speed_rpm: 1000
  max_continuous_speed_rpm: 12000
  trip_speed_rpm: 13000
  rated_load_nm: 100
"#
    )
}

/// The spur pair as a validated model.
pub fn spur_model(mesh_damping_ratio: f64, bearing_damping_s: f64, backlash_um: f64) -> Model {
    let text = spur_yaml(mesh_damping_ratio, bearing_damping_s, backlash_um);
    Model::from_yaml_str(&text, Path::new("spur.yaml")).expect("spur fixture is valid")
}

/// The paper rig of `config/`.
pub fn rig_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig.yaml")
}

/// Least-squares fit y ≈ a sin ωt + b cos ωt + c; returns (amplitude, phase of the sine).
pub fn fit_harmonic(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    // Normal equations of the 3-parameter linear fit.
    let mut ata = [[0.0f64; 3]; 3];
    let mut aty = [0.0f64; 3];
    for (&ti, &yi) in t.iter().zip(y) {
        let r = [(omega * ti).sin(), (omega * ti).cos(), 1.0];
        for i in 0..3 {
            aty[i] += r[i] * yi;
            for j in 0..3 {
                ata[i][j] += r[i] * r[j];
            }
        }
    }
    // Cramer's rule on the 3×3 system.
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&ata);
    let mut sol = [0.0; 3];
    for (k, s) in sol.iter_mut().enumerate() {
        let mut m = ata;
        for i in 0..3 {
            m[i][k] = aty[i];
        }
        *s = det(&m) / d;
    }
    (sol[0].hypot(sol[1]), sol[1].atan2(sol[0]))
}
