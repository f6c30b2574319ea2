//! A generated multi-stage gearbox for the large-model benchmarks and tests: four
//! shafts in a chain, a double-helical first stage and two helical stages (four
//! meshes), journal bearings with a thrust bearing per shaft and couplings at both
//! ends. Each shaft's six elements are split `subdivide` times, so the model has
//! 4 · (6 · subdivide + 1) nodes, six DOF each: `subdivide = 14` gives 2,040 DOF.
//!
//! The model is written as YAML text and read by the same parser and validation as
//! a user's file. Dimensions are plausible for an industrial gearbox, not a real one.
#![allow(dead_code)]

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use std::fmt::Write;
use std::path::Path;

/// `subdivide` of the full-size benchmark gearbox (2,040 DOF).
pub const FULL_SIZE_SUBDIVIDE: usize = 14;

/// DOF count of the gearbox built with `subdivide`.
pub fn dof_count(subdivide: usize) -> usize {
    6 * 4 * (6 * subdivide + 1)
}

/// The gearbox as machine-description YAML.
pub fn gearbox_yaml(subdivide: usize) -> String {
    let mut y = String::new();
    let _ = writeln!(
        y,
        "name: generated four-shaft gearbox (subdivide {subdivide})"
    );
    y.push_str(
        "reference_shaft: input\nmaterials:\n  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }\nshafts:\n",
    );
    // File nodes of every shaft: 0 end, 1 bearing, 2-3 first gear (two helices on the
    // input and first intermediate shaft), 4 second gear, 5 bearing, 6 end.
    let shafts = [
        ("input", 45.0, [80.0, 120.0, 60.0, 90.0, 120.0, 60.0]),
        (
            "intermediate_1",
            60.0,
            [60.0, 110.0, 70.0, 100.0, 110.0, 60.0],
        ),
        (
            "intermediate_2",
            80.0,
            [60.0, 120.0, 90.0, 80.0, 120.0, 60.0],
        ),
        ("output", 110.0, [60.0, 130.0, 100.0, 90.0, 130.0, 90.0]),
    ];
    for (name, diameter, lengths) in shafts {
        let _ = writeln!(y, "  - name: {name}\n    material: steel\n    elements:");
        for l in lengths {
            let _ = writeln!(
                y,
                "      - {{ length_mm: {l}, outer_diameter_mm: {diameter}, inner_diameter_mm: {}, subdivide: {subdivide} }}",
                0.4 * diameter
            );
        }
    }
    y.push_str("disks:\n");
    let _ = writeln!(y, "  - {{ name: motor coupling, at: {{ shaft: input, node: 0 }}, width_mm: 40, outer_diameter_mm: 140, inner_diameter_mm: 45 }}");
    let _ = writeln!(y, "  - {{ name: load coupling, at: {{ shaft: output, node: 6 }}, width_mm: 60, outer_diameter_mm: 260, inner_diameter_mm: 110 }}");
    y.push_str("bearings:\n");
    for (si, (name, diameter, _)) in shafts.iter().enumerate() {
        // Stiffer, larger bearings on the slower, heavier shafts; viscous damping of a
        // few 1e3 N·s/m, a small cross-coupled stiffness, and one thrust bearing a shaft.
        let k = 1.5e8 * (1.0 + si as f64) * diameter / 45.0;
        for (node, thrust) in [(1, true), (5, false)] {
            let axial = if thrust {
                format!(", z_z: {:e}", 2.0 * k)
            } else {
                String::new()
            };
            let _ = writeln!(
                y,
                "  - name: {name} bearing {node}\n    at: {{ shaft: {name}, node: {node} }}\n    stiffness: {{ x_x: {k:e}, y_y: {:e}, x_y: {:e}, y_x: {:e}, rx_rx: 2.0e3, ry_ry: 2.0e3{axial} }}\n    damping: {{ x_x: {:e}, y_y: {:e}, z_z: {:e}, rx_rx: 0.5, ry_ry: 0.5 }}",
                1.1 * k,
                0.05 * k,
                -0.05 * k,
                2.0e-5 * k,
                2.0e-5 * k,
                1.0e-5 * k,
            );
        }
    }
    y.push_str("gear_sets:\n");
    let stages = [
        // (name, kind, shaft a, nodes a, teeth a, shaft b, nodes b, teeth b, module, helix, angle)
        (
            "stage 1",
            "double_helical",
            "input",
            "[2, 3]",
            29,
            "intermediate_1",
            "[2, 3]",
            71,
            3.0,
            28.0,
            0.0,
        ),
        (
            "stage 2",
            "helical",
            "intermediate_1",
            "[4]",
            23,
            "intermediate_2",
            "[2]",
            67,
            4.0,
            15.0,
            70.0,
        ),
        (
            "stage 3",
            "helical",
            "intermediate_2",
            "[4]",
            21,
            "output",
            "[2]",
            79,
            5.0,
            12.0,
            -40.0,
        ),
    ];
    for (name, kind, sa, na, ta, sb, nb, tb, module, helix, angle) in stages {
        let _ = writeln!(
            y,
            "  - name: {name}\n    type: {kind}\n    gear_a: {{ shaft: {sa}, teeth: {ta}, nodes: {na}, body_bore_diameter_mm: 40 }}\n    gear_b: {{ shaft: {sb}, teeth: {tb}, nodes: {nb}, body_bore_diameter_mm: 60 }}\n    normal_module_mm: {module}\n    normal_pressure_angle_deg: 20.0\n    helix_angle_deg: {helix}\n    hand_a: right\n    face_width_mm: 40.0\n    center_line_angle_deg: {angle}\n    stiffness: {{ model: iso6336 }}\n    damping: {{ ratio: 0.04 }}"
        );
    }
    y.push_str(
        "operating:\n  min_speed_rpm: 1000\n  max_continuous_speed_rpm: 3000\n  trip_speed_rpm: 3300\n  rated_load_nm: 400\nexcitation:\n  mesh_harmonics: [1, 2]\n  shaft_orders: [1, 2]\n",
    );
    y
}

/// The gearbox assembled.
pub fn gearbox(subdivide: usize) -> System {
    let text = gearbox_yaml(subdivide);
    let model = match Model::from_yaml_str(&text, Path::new("generated_gearbox.yaml")) {
        Ok(m) => m,
        Err(e) => panic!("generated gearbox does not validate: {e}\n{text}"),
    };
    match System::new(&model) {
        Ok(s) => s,
        Err(e) => panic!("generated gearbox does not assemble: {e}"),
    }
}
