//! Bad machine description files: each gets an error naming the file, the field
//! path and the reason — never a panic.

use geared_rotor_monitor::model::{Model, ModelError};
use std::path::Path;

const GOOD: &str = r#"
name: pair
reference_shaft: a
materials:
  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }
shafts:
  - name: a
    material: steel
    elements: [ { length_mm: 100, outer_diameter_mm: 40 }, { length_mm: 100, outer_diameter_mm: 40 } ]
  - name: b
    material: steel
    elements: [ { length_mm: 100, outer_diameter_mm: 40 }, { length_mm: 100, outer_diameter_mm: 40 } ]
bearings:
  - { name: a0, at: { shaft: a, node: 0 }, stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 } }
  - { name: b0, at: { shaft: b, node: 0 }, stiffness: { x_x: 1.0e8, y_y: 1.0e8 } }
gear_sets:
  - name: G
    type: helical
    gear_a: { shaft: a, teeth: 23, nodes: [1] }
    gear_b: { shaft: b, teeth: 47, nodes: [1] }
    normal_module_mm: 3
    helix_angle_deg: 20
    hand_a: right
    face_width_mm: 25
    stiffness: { model: constant, stiffness_n_per_m: 5.0e8 }
operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }
"#;

fn error_of(text: &str) -> String {
    match Model::from_yaml_str(text, Path::new("models/bad.yaml")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => {
            let s = e.to_string();
            assert!(
                s.starts_with("models/bad.yaml: "),
                "error must name the file: {s}"
            );
            s
        }
    }
}

fn assert_error(text: &str, path: &str, reason: &str) {
    let e = error_of(text);
    assert!(e.contains(path), "error should name '{path}': {e}");
    assert!(e.contains(reason), "error should say '{reason}': {e}");
}

#[test]
fn the_good_file_is_valid() {
    let m = Model::from_yaml_str(GOOD, Path::new("good.yaml")).unwrap();
    assert_eq!(m.node_count, 6);
    assert!(
        (m.shafts[1].speed_ratio + 23.0 / 47.0).abs() < 1e-15,
        "external mesh reverses: {}",
        m.shafts[1].speed_ratio
    );
}

#[test]
fn missing_field() {
    let text = GOOD.replace("    normal_module_mm: 3\n", "");
    let e = error_of(&text);
    assert!(e.contains("missing field `normal_module_mm`"), "{e}");
    assert!(e.contains("line"), "syntax errors carry the line: {e}");
}

#[test]
fn negative_length() {
    let text = GOOD.replacen("length_mm: 100", "length_mm: -100", 1);
    assert_error(
        &text,
        "shafts[0].elements[0].length_mm",
        "positive finite number",
    );
}

#[test]
fn inner_diameter_not_below_outer() {
    let text = GOOD.replacen(
        "outer_diameter_mm: 40 }",
        "outer_diameter_mm: 40, inner_diameter_mm: 40 }",
        1,
    );
    assert_error(
        &text,
        "shafts[0].elements[0].inner_diameter_mm",
        "smaller than outer_diameter_mm",
    );
}

#[test]
fn zero_size_or_ragged_bearing_matrix() {
    let text = GOOD.replace(
        "stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 }",
        "stiffness: { matrix: [] }",
    );
    assert_error(&text, "bearings[0].stiffness.matrix", "must be 6×6");
    let text = GOOD.replace(
        "stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 }",
        "stiffness: { matrix: [[1,0,0,0,0,0],[0,1,0,0,0,0],[0,0,1,0,0,0],[0,0,0,1,0,0],[0,0,0,0,1,0],[0,0,0,0,0]] }",
    );
    assert_error(&text, "bearings[0].stiffness.matrix", "must be 6×6");
}

#[test]
fn bearing_must_leave_torsion_free() {
    let text = GOOD.replace(
        "stiffness: { x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8 }",
        "stiffness: { matrix: [[1,0,0,0,0,0],[0,1,0,0,0,0],[0,0,1,0,0,0],[0,0,0,1,0,0],[0,0,0,0,1,0],[0,0,0,0,0,5]] }",
    );
    assert_error(
        &text,
        "bearings[0].stiffness",
        "θz row and column must be zero",
    );
    let text = GOOD.replace(
        "x_x: 1.0e8, y_y: 1.0e8, z_z: 1.0e8",
        "x_x: 1.0e8, rz_rz: 1.0e8",
    );
    assert_error(&text, "bearings[0].stiffness.rz_rz", "unknown coefficient");
}

#[test]
fn unknown_node_and_unknown_shaft() {
    let text = GOOD.replace("at: { shaft: a, node: 0 }", "at: { shaft: a, node: 7 }");
    assert_error(&text, "bearings[0].at.node", "has nodes 0..=2, not 7");
    let text = GOOD.replace("at: { shaft: b, node: 0 }", "at: { shaft: c, node: 0 }");
    assert_error(&text, "bearings[1].at.shaft", "unknown shaft 'c'");
}

#[test]
fn mesh_between_nodes_of_one_shaft() {
    let text = GOOD.replace("gear_b: { shaft: b,", "gear_b: { shaft: a,");
    assert_error(&text, "gear_sets[0]", "both on shaft 'a'");
}

#[test]
fn double_helical_needs_two_distinct_nodes_per_gear() {
    let text = GOOD.replace("type: helical", "type: double_helical");
    assert_error(
        &text,
        "gear_sets[0].gear_a.nodes",
        "needs 2 node(s) per gear",
    );
    let text = text.replace("nodes: [1] }", "nodes: [1, 1] }");
    assert_error(&text, "gear_sets[0]", "two different nodes");
}

#[test]
fn helix_angle_and_hand_are_checked() {
    let text = GOOD.replace("helix_angle_deg: 20", "helix_angle_deg: 75");
    assert_error(&text, "gear_sets[0].helix_angle_deg", "(0, 60)");
    let text = GOOD.replace("    hand_a: right\n", "");
    assert_error(&text, "gear_sets[0].hand_a", "needs hand_a");
    let text = GOOD.replace("type: helical", "type: spur");
    assert_error(
        &text,
        "gear_sets[0].helix_angle_deg",
        "spur set has helix angle 0",
    );
}

#[test]
fn unknown_material_and_bad_poisson_ratio() {
    let text = GOOD.replacen("material: steel", "material: titanium", 1);
    assert_error(&text, "shafts[0].material", "unknown material 'titanium'");
    let text = GOOD.replace("poisson_ratio: 0.3", "poisson_ratio: 0.7");
    assert_error(&text, "materials.steel.poisson_ratio", "(-1, 0.5)");
}

#[test]
fn disconnected_shaft_needs_a_speed_ratio() {
    let start = GOOD.find("gear_sets:").unwrap();
    let end = GOOD.find("operating:").unwrap();
    let text = format!("{}{}", &GOOD[..start], &GOOD[end..]);
    assert_error(
        &text,
        "shafts[1].speed_ratio",
        "not connected to the reference shaft",
    );
}

#[test]
fn inconsistent_speed_ratio() {
    let text = GOOD.replace(
        "  - name: b\n    material: steel\n",
        "  - name: b\n    material: steel\n    speed_ratio: -0.5\n",
    );
    assert_error(&text, "shafts[1].speed_ratio", "the gear train gives");
}

#[test]
fn envelope_order() {
    let text = GOOD.replace("trip_speed_rpm: 3300", "trip_speed_rpm: 2000");
    assert_error(
        &text,
        "operating.trip_speed_rpm",
        "must not be below max_continuous_speed_rpm",
    );
}

#[test]
fn non_finite_values_and_unknown_fields() {
    let text = GOOD.replace("youngs_modulus_pa: 2.1e11", "youngs_modulus_pa: .nan");
    assert_error(
        &text,
        "materials.steel.youngs_modulus_pa",
        "positive finite number",
    );
    let text = GOOD.replace("name: pair", "name: pair\ncolour: red");
    let e = error_of(&text);
    assert!(e.contains("unknown field `colour`"), "{e}");
}

#[test]
fn file_that_does_not_exist() {
    match Model::from_file(Path::new("no/such/model.yaml")) {
        Err(ModelError::Io { file, .. }) => assert_eq!(file, Path::new("no/such/model.yaml")),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

/// GOOD with shaft a's first element's closing `outer_diameter_mm: 40 }` replaced by `with`.
fn first_element(with: &str) -> String {
    GOOD.replacen("outer_diameter_mm: 40 }", with, 1)
}

#[test]
fn conical_end_diameters_are_checked() {
    assert_error(
        &first_element("outer_diameter_mm: 40, outer_diameter_end_mm: -30 }"),
        "shafts[0].elements[0].outer_diameter_end_mm",
        "positive finite number",
    );
    assert_error(
        &first_element("outer_diameter_mm: 40, inner_diameter_end_mm: .nan }"),
        "shafts[0].elements[0].inner_diameter_end_mm",
        "finite number ≥ 0",
    );
    // The bore at the right end reaches the outside there.
    assert_error(
        &first_element(
            "outer_diameter_mm: 40, outer_diameter_end_mm: 30, inner_diameter_end_mm: 30 }",
        ),
        "shafts[0].elements[0].inner_diameter_end_mm",
        "smaller than the outer diameter at the right end (30 ≥ 30)",
    );
    // A constant bore that the narrowing outside cuts through: blamed on the end given.
    assert_error(
        &first_element("outer_diameter_mm: 40, inner_diameter_mm: 20, outer_diameter_end_mm: 18 }"),
        "shafts[0].elements[0].outer_diameter_end_mm",
        "larger than the inner diameter at the right end (18 ≤ 20)",
    );
    let e = error_of(&first_element(
        "outer_diameter_mm: 40, outer_diamter_end_mm: 30 }",
    ));
    assert!(e.contains("unknown field `outer_diamter_end_mm`"), "{e}");
}

#[test]
fn layers_are_checked() {
    let with =
        |layers: &str| first_element(&format!("outer_diameter_mm: 40, layers: [ {layers} ] }}"));
    let hub = "{ outer_diameter_mm: 80, inner_diameter_mm: 40, adds_stiffness: false }";
    let m = Model::from_yaml_str(&with(hub), Path::new("good.yaml"))
        .expect("a hub on the shaft is valid");
    assert_eq!(m.shafts[0].elements[0].layers.len(), 2);
    // Overlapping the element's own section: the layer's inner diameter is blamed, and the
    // message names the shaft and the element.
    assert_error(
        &with("{ outer_diameter_mm: 80, inner_diameter_mm: 38, adds_stiffness: false }"),
        "shafts[0].elements[0].layers[0].inner_diameter_mm",
        "the element's own section and layer 0 of shaft 'a' element 0 overlap radially at the left end (outer diameter 40 mm > inner diameter 38 mm)",
    );
    // Two layers overlapping each other.
    assert_error(
        &with(&format!(
            "{hub}, {{ outer_diameter_mm: 100, inner_diameter_mm: 70, adds_stiffness: true }}"
        )),
        "shafts[0].elements[0].layers[1].inner_diameter_mm",
        "layer 0 and layer 1 of shaft 'a' element 0 overlap radially",
    );
    // A conical layer that clears the shaft at the left end but not at the right.
    assert_error(
        &with("{ outer_diameter_mm: 80, inner_diameter_mm: 40, inner_diameter_end_mm: 36, adds_stiffness: true }"),
        "shafts[0].elements[0].layers[0].inner_diameter_end_mm",
        "overlap radially at the right end (outer diameter 40 mm > inner diameter 36 mm)",
    );
    // A liner in a bore wider than the liner's bore slot: blamed on the liner's outside.
    let hollow = GOOD.replacen(
        "outer_diameter_mm: 40 }",
        "outer_diameter_mm: 40, inner_diameter_mm: 20, layers: [ { outer_diameter_mm: 22, inner_diameter_mm: 10, adds_stiffness: false } ] }",
        1,
    );
    assert_error(
        &hollow,
        "shafts[0].elements[0].layers[0].outer_diameter_mm",
        "layer 0 and the element's own section",
    );
    // Diameters and material.
    assert_error(
        &with("{ outer_diameter_mm: 0, inner_diameter_mm: 40, adds_stiffness: true }"),
        "shafts[0].elements[0].layers[0].outer_diameter_mm",
        "positive finite number",
    );
    assert_error(
        &with("{ outer_diameter_mm: 50, inner_diameter_mm: 60, adds_stiffness: true }"),
        "shafts[0].elements[0].layers[0].inner_diameter_mm",
        "smaller than outer_diameter_mm",
    );
    assert_error(
        &with("{ outer_diameter_mm: 80, inner_diameter_mm: 40, material: bronze, adds_stiffness: true }"),
        "shafts[0].elements[0].layers[0].material",
        "unknown material 'bronze' (known: steel)",
    );
    // The stiffness flag has no default; a misspelt field is refused.
    let e = error_of(&with("{ outer_diameter_mm: 80, inner_diameter_mm: 40 }"));
    assert!(e.contains("missing field `adds_stiffness`"), "{e}");
    let e = error_of(&with(
        "{ outer_diameter_mm: 80, inner_diameter_mm: 40, adds_stifness: true }",
    ));
    assert!(e.contains("unknown field `adds_stifness`"), "{e}");
}

#[test]
fn a_value_with_a_unit_is_echoed() {
    // A number written with its unit: the message quotes what was written.
    let text = GOOD.replace("    normal_module_mm: 3\n", "    normal_module_mm: 3mm\n");
    assert_ne!(text, GOOD);
    assert_error(&text, "normal_module_mm", "(found `3mm`)");
}
