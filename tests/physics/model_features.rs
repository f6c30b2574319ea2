//! Model features beyond the element matrices: speed-dependent bearing tables,
//! damping as a factor of stiffness, mesh stiffness tables, derived gear bodies,
//! refinement keeping the stations, and gear-train speed ratios.

use crate::common::*;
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

/// A shaft with a hollow cone (`subdivide`d), a steel sleeve that stiffens, and a bronze
/// hub that adds mass only or (`hub_adds_stiffness`) stiffness too, on two bearings.
fn stacked_model(hub_adds_stiffness: bool, subdivide: usize) -> String {
    format!(
        r#"
name: cone and layers
reference_shaft: s
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
  bronze: {{ youngs_modulus_pa: 1.1e11, poisson_ratio: 0.34, density_kg_m3: 8800 }}
shafts:
  - name: s
    material: steel
    elements:
      - {{ length_mm: 90, outer_diameter_mm: 80, inner_diameter_mm: 20, outer_diameter_end_mm: 50, inner_diameter_end_mm: 14, subdivide: {subdivide} }}
      - {{ length_mm: 60, outer_diameter_mm: 50, layers: [ {{ outer_diameter_mm: 60, inner_diameter_mm: 50, adds_stiffness: true }} ] }}
      - {{ length_mm: 40, outer_diameter_mm: 50, layers: [ {{ outer_diameter_mm: 140, inner_diameter_mm: 50, material: bronze, adds_stiffness: {hub_adds_stiffness} }} ] }}
bearings:
  - {{ name: a, at: {{ shaft: s, node: 0 }}, stiffness: {{ x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 }} }}
  - {{ name: b, at: {{ shaft: s, node: 3 }}, stiffness: {{ x_x: 1.0e8, y_y: 1.0e8 }} }}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }}
"#
    )
}

#[test]
fn subdivide_cuts_a_cone_into_cones_with_interpolated_diameters() {
    let m = model_from_yaml(&stacked_model(false, 3));
    let s = &m.shafts[0];
    assert_eq!(s.elements.len(), 3 + 2);
    assert_eq!(
        s.file_nodes.iter().map(|n| n.0).collect::<Vec<_>>(),
        vec![0, 3, 4, 5]
    );
    // Outer 80 → 50 mm and inner 20 → 14 mm over 90 mm: cuts at 30 and 60 mm.
    let expect_outer = [80.0, 70.0, 60.0, 50.0];
    let expect_inner = [20.0, 18.0, 16.0, 14.0];
    for (k, e) in s.elements[..3].iter().enumerate() {
        assert_eq!(e.layers.len(), 1);
        let a = &e.layers[0];
        assert!(a.is_conical());
        for end in 0..2 {
            assert!((a.outer_diameter_m[end] * 1e3 - expect_outer[k + end]).abs() < 1e-9);
            assert!((a.inner_diameter_m[end] * 1e3 - expect_inner[k + end]).abs() < 1e-9);
        }
        assert!((e.length_m - 0.03).abs() < 1e-15);
    }
    // Neighbouring cones meet exactly.
    for w in s.elements[..3].windows(2) {
        assert_eq!(
            w[0].layers[0].outer_diameter_m[1],
            w[1].layers[0].outer_diameter_m[0]
        );
        assert_eq!(
            w[0].layers[0].inner_diameter_m[1],
            w[1].layers[0].inner_diameter_m[0]
        );
    }
    // The file's three explicit cones are the same model, matrix for matrix.
    let explicit = stacked_model(false, 1).replace(
        "      - { length_mm: 90, outer_diameter_mm: 80, inner_diameter_mm: 20, outer_diameter_end_mm: 50, inner_diameter_end_mm: 14, subdivide: 1 }\n",
        "      - { length_mm: 30, outer_diameter_mm: 80, inner_diameter_mm: 20, outer_diameter_end_mm: 70, inner_diameter_end_mm: 18 }\n      \
         - { length_mm: 30, outer_diameter_mm: 70, inner_diameter_mm: 18, outer_diameter_end_mm: 60, inner_diameter_end_mm: 16 }\n      \
         - { length_mm: 30, outer_diameter_mm: 60, inner_diameter_mm: 16, outer_diameter_end_mm: 50, inner_diameter_end_mm: 14 }\n",
    );
    let e = model_from_yaml(&explicit);
    // Both number their nodes alike, but "file node 3" names another station in each: put
    // the explicit model's bearings on the same global nodes.
    let mut e_bearings = e.clone();
    e_bearings.bearings = m.bearings.clone();
    let op = |sys: &System| sys.operating_point(1000.0, 0.0).unwrap();
    let (a, b) = (System::new(&m).unwrap(), System::new(&e_bearings).unwrap());
    let (ma, mb) = (a.matrices(&op(&a)), b.matrices(&op(&b)));
    let close = |x: &faer::Mat<f64>, y: &faer::Mat<f64>| {
        let scale = (0..y.nrows())
            .flat_map(|i| (0..y.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| y[(i, j)].abs())
            .fold(0.0, f64::max);
        (0..y.nrows())
            .flat_map(|i| (0..y.ncols()).map(move |j| (i, j)))
            .all(|(i, j)| (x[(i, j)] - y[(i, j)]).abs() <= 1e-12 * scale)
    };
    assert!(
        close(&ma.mass, &mb.mass)
            && close(&ma.stiffness, &mb.stiffness)
            && close(&ma.damping, &mb.damping)
    );
}

#[test]
fn refinement_keeps_cones_and_layers() {
    let m = model_from_yaml(&stacked_model(false, 1));
    let fine = m.refined(2);
    let s = &fine.shafts[0];
    assert_eq!(s.elements.len(), 6);
    // The cone's halves meet at 65/17 mm; the sleeve and the hub stay on their halves.
    assert!((s.elements[0].layers[0].outer_diameter_m[1] - 0.065).abs() < 1e-15);
    assert!((s.elements[1].layers[0].inner_diameter_m[0] - 0.017).abs() < 1e-15);
    for e in &s.elements[2..] {
        assert_eq!(e.layers.len(), 2);
        assert!(!e.layers[1].is_conical());
    }
    assert!(!s.elements[5].layers[1].adds_stiffness);
    // Refined twice as finely as the file's own subdivide: the same model.
    let sub = model_from_yaml(&stacked_model(false, 2));
    assert_eq!(sub.shafts[0].elements[..2], s.elements[..2]);
}

#[test]
fn a_mass_only_hub_changes_the_mass_matrix_and_not_the_stiffness() {
    let (soft, stiff) = (
        model_from_yaml(&stacked_model(false, 2)),
        model_from_yaml(&stacked_model(true, 2)),
    );
    let bare = model_from_yaml(&stacked_model(false, 2).replace(
        ", layers: [ { outer_diameter_mm: 140, inner_diameter_mm: 50, material: bronze, adds_stiffness: false } ]",
        "",
    ));
    let dense = |m: &geared_rotor_monitor::model::Model| {
        let sys = System::new(m).unwrap();
        let op = sys.operating_point(0.0, 0.0).unwrap();
        sys.matrices(&op)
    };
    let (s, t, b) = (dense(&soft), dense(&stiff), dense(&bare));
    let n = s.mass.nrows();
    let same = |x: &faer::Mat<f64>, y: &faer::Mat<f64>| {
        (0..n).all(|i| (0..n).all(|j| x[(i, j)] == y[(i, j)]))
    };
    assert!(
        same(&s.stiffness, &b.stiffness),
        "a mass-only hub must leave K as it was"
    );
    assert!(
        !same(&t.stiffness, &b.stiffness),
        "a stiffening one must not"
    );
    // The hub's mass: bronze ring 50/140 mm × 40 mm, seen by a rigid x translation.
    let ring = 8800.0 * std::f64::consts::PI * (0.14f64.powi(2) - 0.05f64.powi(2)) / 4.0 * 0.04;
    let rigid_x = |m: &faer::Mat<f64>| {
        let mut total = 0.0;
        for i in (0..n).step_by(6) {
            for j in (0..n).step_by(6) {
                total += m[(i, j)];
            }
        }
        total
    };
    // The flag changes K, and M only through the shape functions' φ: the mass a rigid
    // translation sees is the same.
    assert!((rigid_x(&s.mass) - rigid_x(&t.mass)).abs() < 1e-12 * rigid_x(&t.mass));
    let added = rigid_x(&s.mass) - rigid_x(&b.mass);
    assert!(
        (added - ring).abs() < 1e-9 * ring,
        "hub mass {added} vs {ring}"
    );
}

#[test]
fn nodes_are_named_as_the_machine_file_names_them() {
    let model = geared_rotor_monitor::model::Model::from_file(&crate::common::repo_path(
        "config/double_helical_rig.yaml",
    ))
    .unwrap();
    // Global node 11 is the output shaft's file node 5 (the output coupling).
    let out = &model.shafts[1];
    assert_eq!(model.node_name(out.node(5)), "output:5");
    assert_eq!(model.node_name(model.shafts[0].node(0)), "input:0");
    // Refined twice, the new node between file nodes 2 and 3 of the input shaft.
    let fine = model.refined(2);
    let input = &fine.shafts[0];
    let (a, b) = (input.file_node(2).unwrap(), input.file_node(3).unwrap());
    assert_eq!(b.0 - a.0, 2);
    assert_eq!(fine.node_name(a), "input:2");
    assert_eq!(
        fine.node_name(geared_rotor_monitor::model::NodeId(a.0 + 1)),
        "input:2+1/2"
    );
}
