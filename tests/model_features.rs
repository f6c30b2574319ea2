//! Model features beyond the element matrices: speed-dependent bearing tables,
//! damping as a factor of stiffness, mesh stiffness tables, derived gear bodies,
//! refinement keeping the stations, and gear-train speed ratios.

mod common;
use common::*;
use geared_rotor_monitor::fem::{mesh::interpolate_clamped, System};
use geared_rotor_monitor::model::MeshStiffness;

const TABLE_MODEL: &str = r#"
name: table rotor
reference_shaft: a
materials:
  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }
shafts:
  - name: a
    material: steel
    elements: [ { length_mm: 100, outer_diameter_mm: 40, subdivide: 2 }, { length_mm: 100, outer_diameter_mm: 40 } ]
  - name: b
    material: steel
    elements: [ { length_mm: 100, outer_diameter_mm: 40 }, { length_mm: 100, outer_diameter_mm: 40 } ]
  - name: c
    material: steel
    elements: [ { length_mm: 100, outer_diameter_mm: 40 } ]
bearings:
  - name: journal
    at: { shaft: a, node: 0 }
    speed_table:
      - { speed_rpm: 1000, stiffness: { x_x: 1.0e8, y_y: 2.0e8 }, damping: { factor_of_stiffness_s: 1.0e-4 } }
      - { speed_rpm: 3000, stiffness: { x_x: 3.0e8, y_y: 4.0e8 }, damping: { x_x: 5.0e4 } }
  - { name: b0, at: { shaft: b, node: 0 }, stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 }, damping: { factor_of_stiffness_s: 2.0e-5 } }
  - { name: c0, at: { shaft: c, node: 0 }, stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 } }
gear_sets:
  - name: AB
    type: spur
    gear_a: { shaft: a, teeth: 20, nodes: [1], body_bore_diameter_mm: 20 }
    gear_b: { shaft: b, teeth: 40, nodes: [1], body_bore_diameter_mm: 20 }
    normal_module_mm: 2
    face_width_mm: 20
    stiffness: { model: table, points: [ { load_nm: 0, stiffness_n_per_m: 1.0e8 }, { load_nm: 100, stiffness_n_per_m: 3.0e8 } ] }
    damping: { coefficient_n_s_per_m: 500 }
  - name: BC
    type: spur
    gear_a: { shaft: b, teeth: 30, nodes: [2] }
    gear_b: { shaft: c, teeth: 15, nodes: [1] }
    normal_module_mm: 2
    face_width_mm: 20
    stiffness: { model: constant, stiffness_n_per_m: 2.0e8 }
    damping: { ratio: 0.05 }
operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }
"#;

#[test]
fn bearing_table_interpolates_and_clamps() {
    let m = model_from_yaml(TABLE_MODEL);
    let b = &m.bearings[0];
    assert!(b.is_speed_dependent());
    assert_eq!(b.at(500.0).0[0][0], 1.0e8, "clamped below the table");
    assert_eq!(b.at(5000.0).0[1][1], 4.0e8, "clamped above");
    let (k, c) = b.at(2000.0);
    assert!((k[0][0] - 2.0e8).abs() < 1.0, "midway: {}", k[0][0]);
    assert!((k[1][1] - 3.0e8).abs() < 1.0);
    // Damping: row 1 is 1e-4 s × k (1e4 and 2e4), row 2 is 5e4 and 0: halfway 3e4 and 1e4.
    assert!((c[0][0] - 3.0e4).abs() < 1e-6 && (c[1][1] - 1.0e4).abs() < 1e-6);
    // A negative speed (the shaft turning the other way) reads the table by magnitude.
    assert_eq!(b.at(-2000.0), b.at(2000.0));
    // Factor of stiffness on a constant bearing.
    let (k_b, c_b) = m.bearings[1].at(0.0);
    assert!((c_b[2][2] - 2.0e-5 * k_b[2][2]).abs() < 1e-9);
}

#[test]
fn gear_train_ratios_chain_through_two_meshes() {
    let m = model_from_yaml(TABLE_MODEL);
    assert_eq!(m.shafts[0].speed_ratio, 1.0);
    assert!(
        (m.shafts[1].speed_ratio + 0.5).abs() < 1e-15,
        "20/40 external: −0.5"
    );
    assert!(
        (m.shafts[2].speed_ratio - 1.0).abs() < 1e-15,
        "then 30/15 external: +1.0"
    );
    // Bearing stiffness in the assembled matrices follows the shaft's own speed.
    let system = System::new(&m).unwrap();
    let op = system.operating_point(2000.0, 0.0).unwrap();
    let mats = system.matrices(&op);
    let shaft_k = system.shaft_stiffness_matrix()[(0, 0)];
    assert!((mats.stiffness[(0, 0)] - shaft_k - 2.0e8).abs() < 1.0);
}

#[test]
fn mesh_stiffness_table_and_damping_laws() {
    let m = model_from_yaml(TABLE_MODEL);
    assert!(matches!(m.meshes[0].stiffness, MeshStiffness::Table(_)));
    let system = System::new(&m).unwrap();
    let op = system.operating_point(1000.0, 50.0).unwrap();
    assert!(
        (op.mesh_stiffness_n_per_m[0] - 2.0e8).abs() < 1e-6,
        "table midway"
    );
    assert_eq!(
        system
            .operating_point(1000.0, 500.0)
            .unwrap()
            .mesh_stiffness_n_per_m[0],
        3.0e8,
        "clamped"
    );
    assert_eq!(op.mesh_damping_n_s_per_m[0], 500.0);
    // Ratio damping: c = 2ζ√(k m_e).
    let me = system.couplings()[1].equivalent_mass_kg;
    assert!(me > 0.0 && me.is_finite());
    assert!((op.mesh_damping_n_s_per_m[1] - 2.0 * 0.05 * (2.0e8 * me).sqrt()).abs() < 1e-9);
    assert_eq!(interpolate_clamped(&[(0.0, 1.0), (2.0, 3.0)], 1.5), 2.5);
}

#[test]
fn derived_gear_bodies_and_refinement_keep_stations() {
    let m = model_from_yaml(TABLE_MODEL);
    // 20 teeth × 2 mm: pitch diameter 40 mm, bore 20 mm, 20 mm wide ring.
    let body = m
        .rigid_bodies
        .iter()
        .find(|b| b.name.contains("AB helix 1 on a"))
        .unwrap();
    let expect_mass = 7800.0 * std::f64::consts::PI * (0.02f64.powi(2) - 0.01f64.powi(2)) * 0.02;
    assert!((body.mass_kg - expect_mass).abs() < 1e-12);
    assert!(
        (body.polar_inertia_kg_m2 - expect_mass * (0.02f64.powi(2) + 0.01f64.powi(2)) / 2.0).abs()
            < 1e-15
    );
    // File node 1 of shaft a is global node 2 (its first element is subdivided in two).
    assert_eq!(m.meshes[0].node_a.0, 2);
    let fine = m.refined(3);
    assert_eq!(fine.node_count, 3 * (m.node_count - 3) + 3);
    let pos = |model: &geared_rotor_monitor::model::Model,
               node: geared_rotor_monitor::model::NodeId| {
        let s = model.shaft_of(node);
        model.shafts[s].node_positions_m[node.0 - model.shafts[s].first_node.0]
    };
    for (a, b) in m.meshes.iter().zip(&fine.meshes) {
        assert!((pos(&m, a.node_a) - pos(&fine, b.node_a)).abs() < 1e-12);
        assert!((pos(&m, a.node_b) - pos(&fine, b.node_b)).abs() < 1e-12);
    }
    // Refinement does not change the low frequencies by much and does not lose mass.
    let (coarse, refined) = (modes_at(&m, 1000.0, 50.0), modes_at(&fine, 1000.0, 50.0));
    let f = |r: &geared_rotor_monitor::modal::ModalResult| {
        r.modes
            .iter()
            .find(|x| !x.rigid_body && x.frequency_hz > 10.0)
            .unwrap()
            .frequency_hz
    };
    assert!((f(&coarse) - f(&refined)).abs() / f(&refined) < 0.01);
}
