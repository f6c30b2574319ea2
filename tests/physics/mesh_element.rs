//! The helical mesh element (paper eq. 27): rank 1, symmetric positive
//! semidefinite, unit tooth-normal direction, no deflection under rigid motions
//! that keep the teeth in contact, the spur limit, and double-helical axial
//! force cancellation under torque.

use crate::common::*;
use faer::linalg::solvers::Solve;
use geared_rotor_monitor::fem::{mesh, Dof, System};
use geared_rotor_monitor::model::Model;

/// Two parallel shafts, a gear set between their node 1 (and node 2 for double helical).
fn pair_yaml(
    kind: &str,
    helix_deg: f64,
    hand: &str,
    centre_deg: f64,
    nodes: &str,
    elements: &str,
) -> String {
    format!(
        r#"
name: gear pair
reference_shaft: a
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: a
    material: steel
    elements: {elements}
  - name: b
    material: steel
    elements: {elements}
bearings:
  - {{ name: a0, at: {{ shaft: a, node: 0 }}, stiffness: {{ x_x: 1.0e9, y_y: 1.0e9, z_z: 1.0e9 }} }}
  - {{ name: b0, at: {{ shaft: b, node: 0 }}, stiffness: {{ x_x: 1.0e9, y_y: 1.0e9 }} }}
gear_sets:
  - name: G
    type: {kind}
    gear_a: {{ shaft: a, teeth: 23, nodes: {nodes}, body_bore_diameter_mm: 20 }}
    gear_b: {{ shaft: b, teeth: 47, nodes: {nodes}, body_bore_diameter_mm: 20 }}
    normal_module_mm: 3
    normal_pressure_angle_deg: 20
    helix_angle_deg: {helix_deg}
    {hand}
    face_width_mm: 25
    center_line_angle_deg: {centre_deg}
    stiffness: {{ model: constant, stiffness_n_per_m: 5.0e8 }}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }}
"#
    )
}

const TWO_ELEMENTS: &str =
    "[ { length_mm: 100, outer_diameter_mm: 40 }, { length_mm: 100, outer_diameter_mm: 40 } ]";

fn helical(centre_deg: f64, hand: &str) -> Model {
    model_from_yaml(&pair_yaml(
        "helical",
        22.0,
        &format!("hand_a: {hand}"),
        centre_deg,
        "[1]",
        TWO_ELEMENTS,
    ))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[test]
fn tooth_normal_is_a_unit_vector_for_any_orientation_and_hand() {
    for centre in [0.0, 37.0, 90.0, 200.0] {
        for hand in ["right", "left"] {
            let m = helical(centre, hand);
            let n = mesh::normal_direction(&m.meshes[0]);
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-14, "|n| = {len}");
            // Its axial component is sin β_b, with the hand's sign.
            let beta_b = m.meshes[0].geometry.base_helix_angle_rad();
            let sign = if hand == "right" { 1.0 } else { -1.0 };
            assert!((n[2] - sign * beta_b.sin()).abs() < 1e-14);
        }
    }
}

#[test]
fn mesh_matrix_is_rank_one_symmetric_positive_semidefinite() {
    let m = helical(30.0, "right");
    let g = mesh::line_of_action(&m.meshes[0]);
    let k = 5.0e8;
    let km = nalgebra::SMatrix::<f64, 12, 12>::from_fn(|i, j| k * g[i] * g[j]);
    assert!((km - km.transpose()).abs().max() <= 1e-15 * km.abs().max());
    let mut ev: Vec<f64> = km.symmetric_eigen().eigenvalues.iter().copied().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    assert!(
        (ev[0] - k * dot(&g, &g)).abs() < 1e-9 * ev[0],
        "the one non-zero eigenvalue is k|g|²"
    );
    for v in &ev[1..] {
        assert!(
            v.abs() < 1e-9 * ev[0],
            "rank 1: other eigenvalues vanish, got {v}"
        );
    }
}

#[test]
fn no_deflection_under_common_translation_or_kinematic_rotation_pair() {
    let m = helical(55.0, "left");
    let h = &m.meshes[0];
    let g = mesh::line_of_action(h);
    for (dx, dy, dz) in [
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0),
        (0.3, -0.7, 0.2),
    ] {
        let mut q = [0.0; 12];
        q[0] = dx;
        q[1] = dy;
        q[2] = dz;
        q[6] = dx;
        q[7] = dy;
        q[8] = dz;
        assert!(
            dot(&g, &q).abs() < 1e-15,
            "common translation deflects the mesh"
        );
    }
    // Gear b turns back by r_a/r_b for a turn of gear a (external mesh).
    let (ra, rb) = (h.geometry.base_radius_a_m(), h.geometry.base_radius_b_m());
    let mut q = [0.0; 12];
    q[5] = 1e-3;
    q[11] = -1e-3 * ra / rb;
    assert!(dot(&g, &q).abs() < 1e-18);
    // ... while turning both the same way does deflect it, by (r_a + r_b) cos β_b per radian.
    q[11] = 1e-3;
    let expect = 1e-3 * (ra + rb) * h.geometry.base_helix_angle_rad().cos();
    assert!((dot(&g, &q) - expect).abs() < 1e-15);
}

#[test]
fn zero_helix_angle_gives_the_spur_mesh() {
    let spur = model_from_yaml(&pair_yaml("spur", 0.0, "", 0.0, "[1]", TWO_ELEMENTS));
    let g = mesh::line_of_action(&spur.meshes[0]);
    // No axial or tilt coupling; transverse line of action at the pressure angle.
    for i in [2, 3, 4, 8, 9, 10] {
        assert_eq!(g[i], 0.0, "entry {i} of a spur mesh");
    }
    let alpha = 20f64.to_radians();
    // Centre line along +x: d = (sin α, cos α) for gear a driving positive.
    assert!((g[0] - alpha.sin()).abs() < 1e-15 && (g[1] - alpha.cos()).abs() < 1e-15);
    assert!((g[5] - spur.meshes[0].geometry.base_radius_a_m()).abs() < 1e-15);
}

#[test]
fn double_helical_axial_mesh_forces_cancel_under_torque() {
    // Symmetric shafts: helices at nodes 1 and 3, torque applied at the middle node 2 of
    // shaft a and reacted at node 2 of shaft b, so both helices carry the same load.
    let four = "[ { length_mm: 60, outer_diameter_mm: 40 }, { length_mm: 30, outer_diameter_mm: 40 }, { length_mm: 30, outer_diameter_mm: 40 }, { length_mm: 60, outer_diameter_mm: 40 } ]";
    let yaml = pair_yaml("double_helical", 25.0, "hand_a: right", 0.0, "[1, 3]", four)
        .replace(
            "bearings:\n  - { name: a0, at: { shaft: a, node: 0 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9, z_z: 1.0e9 } }\n  - { name: b0, at: { shaft: b, node: 0 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9 } }",
            "bearings:\n  - { name: a0, at: { shaft: a, node: 0 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9 } }\n  - { name: a4, at: { shaft: a, node: 4 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9 } }\n  - { name: b0, at: { shaft: b, node: 0 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9 } }\n  - { name: b4, at: { shaft: b, node: 4 }, stiffness: { x_x: 1.0e9, y_y: 1.0e9 } }",
        );
    let model = model_from_yaml(&yaml);
    assert_eq!(model.meshes.len(), 2);
    assert_eq!(model.meshes[0].hand_sign, -model.meshes[1].hand_sign);
    let system = System::new(&model).unwrap();
    let op = system.operating_point(0.0, 0.0).unwrap();
    let mats = system.matrices(&op);
    let n = system.dof_count();
    // Ground θz at the reaction node of shaft b (it carries the output torque) and the
    // axial motion of shaft a's middle node (no thrust bearing elsewhere): a static problem.
    let b_mid = model.shafts[1].node(2);
    let a_mid = model.shafts[0].node(2);
    let grounded = [b_mid.dof(Dof::ThetaZ), a_mid.dof(Dof::Z)];
    let keep: Vec<usize> = (0..n).filter(|i| !grounded.contains(i)).collect();
    let k = faer::Mat::<f64>::from_fn(keep.len(), keep.len(), |i, j| {
        mats.stiffness[(keep[i], keep[j])]
    });
    let mut f = faer::Mat::<f64>::zeros(keep.len(), 1);
    let torque_nm = 200.0;
    let row = keep
        .iter()
        .position(|&i| i == a_mid.dof(Dof::ThetaZ))
        .unwrap();
    f[(row, 0)] = torque_nm;
    let x = k.partial_piv_lu().solve(&f);
    let mut q = vec![0.0; n];
    for (r, &i) in keep.iter().enumerate() {
        q[i] = x[(r, 0)];
    }
    let axial: Vec<f64> = system
        .couplings()
        .iter()
        .map(|c| {
            let delta: f64 = c
                .dofs
                .iter()
                .zip(&c.direction)
                .map(|(&i, g)| g * q[i])
                .sum();
            // Force on gear a along z: −k δ g_z.
            -5.0e8 * delta * c.direction[2]
        })
        .collect();
    let scale = axial[0].abs();
    assert!(
        scale > 100.0,
        "each helix carries a real axial force, got {scale} N"
    );
    assert!(
        (axial[0] + axial[1]).abs() < 1e-9 * scale,
        "axial forces {axial:?} must cancel"
    );
    // The torque is carried by the mesh: Σ F r_b cos β_b = T.
    let carried: f64 = system
        .couplings()
        .iter()
        .zip(&model.meshes)
        .map(|(c, m)| {
            let delta: f64 = c
                .dofs
                .iter()
                .zip(&c.direction)
                .map(|(&i, g)| g * q[i])
                .sum();
            5.0e8 * delta * m.geometry.base_radius_a_m() * m.geometry.base_helix_angle_rad().cos()
        })
        .sum();
    assert!(
        (carried - torque_nm).abs() < 1e-6 * torque_nm,
        "mesh carries {carried} N·m of {torque_nm}"
    );
}
