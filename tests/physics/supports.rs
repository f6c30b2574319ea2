//! Support features of the bearing section against closed forms and small systems
//! assembled by hand in the test: negative direct stiffness (accepted while K stays
//! positive semi-definite, rejected naming the bearing when not), bearing added mass
//! (constant and on a speed table), bearings on pedestals, and gears whose base
//! radii are given outright.
//!
//! The rotor of the lateral checks is a 0.2 m long, 0.2 m diameter steel shaft with
//! a 100 kg disk at its centre: bending stiffness ~2e10 N/m, 5e4 times the supports',
//! so it is rigid to ~2e-5 and the rigid-body closed forms hold to the stated 1e-4.

use crate::common::*;
use geared_rotor_monitor::analysis::shapes::pedestal_shapes;
use geared_rotor_monitor::fem::{AssemblyError, Dof, System};
use geared_rotor_monitor::modal::{self, rigid_body_count, ModalOptions};
use geared_rotor_monitor::model::{Model, NodeId};
use nalgebra::DMatrix;
use std::f64::consts::PI;
use std::path::Path;

const DISK_KG: f64 = 100.0;
/// Relative tolerance of the rigid-rotor closed forms (the shaft's flexibility: 2e-5).
const RIGID_ROTOR: f64 = 1e-4;

/// The rigid rotor's total mass: disk plus shaft.
fn rotor_kg() -> f64 {
    DISK_KG + 7800.0 * PI * 0.01 * 0.2
}

/// The rotor with bearing `a` at node 0 and `b` at node 2 (YAML flow mappings after
/// the name and node), and optional further bearing lines.
fn rotor(a: &str, b: &str, more: &str) -> String {
    format!(
        r#"
name: rigid rotor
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
  - {{ name: disk, at: {{ shaft: s, node: 1 }}, mass_kg: {DISK_KG}, diametral_inertia_kg_m2: 0.5, polar_inertia_kg_m2: 1.0 }}
bearings:
  - {{ name: a, at: {{ shaft: s, node: 0 }}, {a} }}
  - {{ name: b, at: {{ shaft: s, node: 2 }}, {b} }}
{more}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }}
excitation: {{ mesh_harmonics: [], shaft_orders: [1] }}
"#
    )
}

/// Natural frequencies (Hz) of the non-rigid modes at `speed_rpm`.
fn frequencies(system: &System, speed_rpm: f64) -> Vec<f64> {
    let op = system.operating_point(speed_rpm, 0.0).unwrap();
    modal::solve(system, &op, &ModalOptions::default())
        .unwrap()
        .modes
        .iter()
        .filter(|m| !m.rigid_body)
        .map(|m| m.frequency_hz)
        .collect()
}

/// Asserts some mode lies within `rel` of `hz`.
fn assert_has(freqs: &[f64], hz: f64, rel: f64, what: &str) {
    let nearest = freqs
        .iter()
        .copied()
        .min_by(|a, b| (a - hz).abs().total_cmp(&(b - hz).abs()))
        .unwrap();
    assert!(
        ((nearest - hz) / hz).abs() < rel,
        "{what}: closed form {hz} Hz, nearest mode {nearest} Hz"
    );
}

/// Eigenvalues ω² of K (symmetric part) against M, ascending: L⁻¹ K L⁻ᵀ, M = L Lᵀ.
fn omega2(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().expect("M positive definite").l();
    let li = l.try_inverse().unwrap();
    let ks = (k + k.transpose()) * 0.5;
    let a = &li * ks * li.transpose();
    let mut v: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    v
}

fn dense(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

const K_BEARING: f64 = 2.0e5;

/// Bearings a and b: k in x and y, a holds z too.
fn plain_bearings() -> (String, String) {
    (
        format!("stiffness: {{ x_x: {K_BEARING}, y_y: {K_BEARING}, z_z: 1.0e8 }}"),
        format!("stiffness: {{ x_x: {K_BEARING}, y_y: {K_BEARING} }}"),
    )
}

/// A seal at the disk node with y_y = `k_seal`.
fn seal(k_seal: f64) -> String {
    format!("  - {{ name: seal, at: {{ shaft: s, node: 1 }}, stiffness: {{ y_y: {k_seal} }} }}")
}

/// The seal's K: the model's with the seal at zero stiffness plus k_seal at (y, y) of
/// node 1, added here by hand; its M, and the ω² of that K.
fn hand_assembled(k_seal: f64) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
    let (a, b) = plain_bearings();
    let free = System::new(&model_from_yaml(&rotor(&a, &b, &seal(0.0)))).unwrap();
    let op = free.operating_point(0.0, 0.0).unwrap();
    let mats = free.matrices(&op);
    let (m, mut k) = (dense(&mats.mass), dense(&mats.stiffness));
    let y1 = NodeId(1).dof(Dof::Y);
    k[(y1, y1)] += k_seal;
    let w2 = omega2(&m, &k);
    (m, k, w2)
}

#[test]
fn negative_seal_stiffness_is_accepted_with_a_warning_while_k_stays_semi_definite() {
    let k_seal = -1.0e5;
    let (_, k_hand, w2) = hand_assembled(k_seal);
    // Independent sign check: no negative eigenvalue beyond round-off of the null
    // space (the free torsion, ω² = 0).
    let top = w2.last().copied().unwrap();
    assert!(
        w2[0] > -1e-9 * top,
        "hand-assembled K is indefinite: {}",
        w2[0]
    );
    let (a, b) = plain_bearings();
    let model = model_from_yaml(&rotor(&a, &b, &seal(k_seal)));
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(
        model.warnings[0].starts_with("bearings[2].stiffness.y_y: negative direct stiffness"),
        "{}",
        model.warnings[0]
    );
    let system = System::new(&model).expect("statically stable");
    let op = system.operating_point(0.0, 0.0).unwrap();
    assert_eq!(dense(&system.matrices(&op).stiffness), k_hand);
    // y: ω² = (2 k_b + k_seal) / m (cylindrical mode, the seal at the centre); x untouched.
    let f = frequencies(&system, 0.0);
    let m = rotor_kg();
    assert_has(
        &f,
        ((2.0 * K_BEARING + k_seal) / m).sqrt() / (2.0 * PI),
        RIGID_ROTOR,
        "y",
    );
    assert_has(
        &f,
        (2.0 * K_BEARING / m).sqrt() / (2.0 * PI),
        RIGID_ROTOR,
        "x",
    );
    assert_eq!(rigid_body_count(&system, &op).unwrap(), 1);
}

#[test]
fn negative_seal_stiffness_that_makes_k_indefinite_is_rejected_naming_the_bearing() {
    let k_seal = -5.0e5; // beyond the bearings' 4e5 in y
    let (_, _, w2) = hand_assembled(k_seal);
    // Independent sign check: the cylindrical y motion has ω² = (2 k_b + k_seal)/m < 0.
    let expected = (2.0 * K_BEARING + k_seal) / rotor_kg();
    assert!(
        w2[0] < 0.0 && ((w2[0] - expected) / expected).abs() < RIGID_ROTOR,
        "hand-assembled K: lowest ω² {}, closed form {expected}",
        w2[0]
    );
    let (a, b) = plain_bearings();
    let model = model_from_yaml(&rotor(&a, &b, &seal(k_seal)));
    match System::new(&model) {
        Err(e @ AssemblyError::StaticallyUnstable { .. }) => {
            let s = e.to_string();
            assert!(s.contains("bearing 'seal' (bearings[2])"), "{s}");
            assert!(s.contains("statically unstable"), "{s}");
        }
        other => panic!("expected a statically unstable model, got {other:?}"),
    }
}

#[test]
fn check_model_prints_the_warning_and_rejects_the_unstable_seal() {
    let dir = std::env::temp_dir().join(format!("grm_supports_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = plain_bearings();
    for (k_seal, ok) in [(-1.0e5, true), (-5.0e5, false)] {
        let file = dir.join(format!("seal_{}.yaml", -k_seal as i64));
        std::fs::write(&file, rotor(&a, &b, &seal(k_seal))).unwrap();
        let out = bin().arg("check-model").arg(&file).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.success(), ok, "{stderr}");
        if ok {
            assert!(
                stderr.contains("warning:") && stderr.contains("bearings[2].stiffness.y_y"),
                "{stderr}"
            );
        } else {
            assert!(
                stderr.contains("invalid:") && stderr.contains("bearing 'seal' (bearings[2])"),
                "{stderr}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bearing_added_mass_lowers_the_rigid_mode_as_the_closed_form() {
    let m_b = 7.5; // at each bearing, x and y
    let (k_x, k_y) = (2.0e5, 3.0e5);
    let bearing = |z: &str| {
        format!("stiffness: {{ x_x: {k_x}, y_y: {k_y}{z} }}, mass: {{ x_x: {m_b}, y_y: {m_b} }}")
    };
    let system = System::new(&model_from_yaml(&rotor(
        &bearing(", z_z: 1.0e8"),
        &bearing(""),
        "",
    )))
    .unwrap();
    let f = frequencies(&system, 0.0);
    let m = rotor_kg() + 2.0 * m_b;
    // ω = √(k / (m + m_b)) per direction, both bearings' k and m_b.
    assert_has(&f, (2.0 * k_x / m).sqrt() / (2.0 * PI), RIGID_ROTOR, "x");
    assert_has(&f, (2.0 * k_y / m).sqrt() / (2.0 * PI), RIGID_ROTOR, "y");
}

#[test]
fn bearing_added_mass_on_a_speed_table_interpolates() {
    let (m0, m1) = (5.0, 15.0); // at 0 and 2000 rpm, x and y, at each bearing
    let k = 2.0e5;
    let table = |z: &str| {
        format!(
            "speed_table: [ {{ speed_rpm: 0, stiffness: {{ x_x: {k}, y_y: {k}{z} }}, mass: {{ x_x: {m0}, y_y: {m0} }} }}, {{ speed_rpm: 2000, stiffness: {{ x_x: {k}, y_y: {k}{z} }}, mass: {{ x_x: {m1}, y_y: {m1} }} }} ]"
        )
    };
    let model = model_from_yaml(&rotor(&table(", z_z: 1.0e8"), &table(""), ""));
    let system = System::new(&model).unwrap();
    let bare = System::new(&model_from_yaml(&rotor(
        &format!("stiffness: {{ x_x: {k}, y_y: {k}, z_z: 1.0e8 }}"),
        &format!("stiffness: {{ x_x: {k}, y_y: {k} }}"),
        "",
    )))
    .unwrap();
    let x0 = NodeId(0).dof(Dof::X);
    for (rpm, expected) in [
        (0.0, m0),
        (500.0, 0.75 * m0 + 0.25 * m1),
        (1000.0, 0.5 * (m0 + m1)),
        (4000.0, m1),
    ] {
        let op = system.operating_point(rpm, 0.0).unwrap();
        let added = system.matrices(&op).mass[(x0, x0)]
            - bare.matrices(&bare.operating_point(rpm, 0.0).unwrap()).mass[(x0, x0)];
        assert!(
            (added - expected).abs() < 1e-12,
            "{rpm} rpm: m_b {added}, want {expected}"
        );
        let m = rotor_kg() + 2.0 * expected;
        // The cylindrical mode has no tilt, so spin leaves it alone.
        assert_has(
            &frequencies(&system, rpm),
            (2.0 * k / m).sqrt() / (2.0 * PI),
            RIGID_ROTOR,
            &format!("{rpm} rpm"),
        );
    }
}

/// Roots ω² of the two-DOF rotor-on-pedestal system, per direction:
/// [m 0; 0 m_p] q̈ + [k₁ −k₁; −k₁ k₁+k₂] q = 0.
fn two_dof_hz(m: f64, k1: f64, mp: f64, k2: f64) -> [f64; 2] {
    let (a, b, c) = (m * mp, -(k1 * mp + (k1 + k2) * m), k1 * k2);
    let disc = (b * b - 4.0 * a * c).sqrt();
    [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)].map(|w2| w2.sqrt() / (2.0 * PI))
}

#[test]
fn rotor_on_pedestals_has_the_two_dof_frequencies_per_direction() {
    // Each bearing carries half the rotor: k₁ and k₂ per bearing, m_p per pedestal.
    let (k1x, k1y, k2x, k2y, mp) = (2.0e5, 3.0e5, 4.0e5, 9.0e5, 30.0);
    let bearing = |z: &str| {
        format!(
            "stiffness: {{ x_x: {k1x}, y_y: {k1y}{z} }}, pedestal: {{ mass_kg: {mp}, stiffness: {{ x_x: {k2x}, y_y: {k2y} }} }}"
        )
    };
    let model = model_from_yaml(&rotor(&bearing(", z_z: 1.0e8"), &bearing(""), ""));
    assert_eq!(model.pedestal_count(), 2);
    assert_eq!(model.dof_count(), 6 * 3 + 4);
    let system = System::new(&model).unwrap();
    assert_eq!(system.dof_count(), 22);
    let f = frequencies(&system, 0.0);
    let m = rotor_kg();
    for (dir, k1, k2) in [("x", k1x, k2x), ("y", k1y, k2y)] {
        for hz in two_dof_hz(m, 2.0 * k1, 2.0 * mp, 2.0 * k2) {
            assert_has(&f, hz, RIGID_ROTOR, dir);
        }
    }
    // No spurious rigid-body mode from the pedestal DOFs: only the free torsion.
    let op = system.operating_point(0.0, 0.0).unwrap();
    assert_eq!(rigid_body_count(&system, &op).unwrap(), 1);
    // The modes on the pedestals are lateral, and the pedestal moves in the
    // out-of-phase one: its amplitude against the rotor's is k₁/(k₁ + k₂ − ω² m_p).
    let result = modal::solve(&system, &op, &ModalOptions::default()).unwrap();
    let [_, high] = two_dof_hz(m, 2.0 * k1x, 2.0 * mp, 2.0 * k2x);
    let mode = result
        .modes
        .iter()
        .min_by(|a, b| {
            (a.frequency_hz - high)
                .abs()
                .total_cmp(&(b.frequency_hz - high).abs())
        })
        .unwrap();
    assert_eq!(mode.kind.as_str(), "lateral");
    let w2 = (2.0 * PI * mode.frequency_hz).powi(2);
    let expected_ratio = k1x / (k1x + k2x - w2 * mp);
    let ped = pedestal_shapes(&model, &mode.shape);
    assert_eq!(ped.len(), 2);
    let rotor_x = mode.shape[NodeId(1).dof(Dof::X)];
    let ratio = (ped[0].dofs[0] / rotor_x).re;
    assert!(
        ((ratio - expected_ratio) / expected_ratio).abs() < 1e-3,
        "pedestal/rotor {ratio}, want {expected_ratio}"
    );
}

#[test]
fn pedestal_errors_name_the_field() {
    let (a, _) = plain_bearings();
    for (pedestal, path, reason) in [
        (
            "{ mass_kg: 0, stiffness: { x_x: 1.0e6, y_y: 1.0e6 } }",
            "bearings[1].pedestal.mass_kg",
            "positive",
        ),
        (
            "{ mass_kg: 10, stiffness: { x_x: 1.0e6, z_z: 1.0e6 } }",
            "bearings[1].pedestal.stiffness",
            "x and y only",
        ),
        (
            "{ mass_kg: 10, stiffness: { x_x: 1.0e6 } }",
            "bearings[1].pedestal.stiffness",
            "must be positive",
        ),
    ] {
        let text = rotor(
            &a,
            &format!("stiffness: {{ x_x: 1.0e5 }}, pedestal: {pedestal}"),
            "",
        );
        let e = Model::from_yaml_str(&text, Path::new("bad.yaml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(path) && e.contains(reason), "{e}");
    }
    let text = rotor(&a, "stiffness: { x_x: 1.0e5 }, mass: { x_x: -1 }", "");
    let e = Model::from_yaml_str(&text, Path::new("bad.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bearings[1].mass") && e.contains("negative"),
        "{e}"
    );
}

/// A spur pair 20/40 teeth, module 3 mm, whose base diameters are given outright
/// (not in the teeth's ratio), each gear a rigid body at node 0 of a short stiff
/// shaft held laterally, axially and in tilt by stiff bearings at both nodes.
fn overridden_pair(speed_ratio_b: Option<f64>) -> String {
    let ratio = speed_ratio_b.map_or(String::new(), |r| format!("    speed_ratio: {r}\n"));
    let stiff =
        "stiffness: { x_x: 1.0e13, y_y: 1.0e13, z_z: 1.0e13, rx_rx: 1.0e11, ry_ry: 1.0e11 }";
    format!(
        r#"
name: equivalent pair
reference_shaft: a
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: a
    material: steel
    elements: [ {{ length_mm: 10, outer_diameter_mm: 60 }} ]
  - name: b
    material: steel
{ratio}    elements: [ {{ length_mm: 10, outer_diameter_mm: 60 }} ]
disks:
  - {{ name: gear a, at: {{ shaft: a, node: 0 }}, mass_kg: 2.0, diametral_inertia_kg_m2: 0.002, polar_inertia_kg_m2: {J_A} }}
  - {{ name: gear b, at: {{ shaft: b, node: 0 }}, mass_kg: 8.0, diametral_inertia_kg_m2: 0.02, polar_inertia_kg_m2: {J_B} }}
bearings:
  - {{ name: a0, at: {{ shaft: a, node: 0 }}, {stiff} }}
  - {{ name: a1, at: {{ shaft: a, node: 1 }}, {stiff} }}
  - {{ name: b0, at: {{ shaft: b, node: 0 }}, {stiff} }}
  - {{ name: b1, at: {{ shaft: b, node: 1 }}, {stiff} }}
gear_sets:
  - name: G
    type: spur
    gear_a: {{ shaft: a, teeth: 20, nodes: [0], base_diameter_mm: {DB_A} }}
    gear_b: {{ shaft: b, teeth: 40, nodes: [0], base_diameter_mm: {DB_B} }}
    normal_module_mm: 3
    face_width_mm: 20
    stiffness: {{ model: constant, stiffness_n_per_m: {K_MESH} }}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 3000, trip_speed_rpm: 3300 }}
"#
    )
}

const J_A: f64 = 0.004;
const J_B: f64 = 0.05;
const DB_A: f64 = 50.0;
const DB_B: f64 = 130.0;
const K_MESH: f64 = 2.0e8;

#[test]
fn overridden_base_radii_set_the_speed_ratio_and_the_mesh_mode() {
    let model = model_from_yaml(&overridden_pair(None));
    let (ra, rb) = (DB_A / 2e3, DB_B / 2e3);
    assert!((model.shafts[1].speed_ratio + ra / rb).abs() < 1e-15);
    assert!(
        model
            .warnings
            .iter()
            .any(|w| w.starts_with("gear_sets[0]: the base radii give")),
        "{:?}",
        model.warnings
    );
    let g = &model.meshes[0].geometry;
    assert!((g.base_radius_a_m() - ra).abs() < 1e-15 && (g.base_radius_b_m() - rb).abs() < 1e-15);
    // Hand-assembled torsional model on (θ_a0, θ_a1, θ_b0, θ_b1): each shaft a torsion
    // element GJ/l with consistent inertia ρJl/6 [[2, 1], [1, 2]], each gear's J_p at
    // node 0, and the mesh k (r_a θ_a0 + r_b θ_b0)² (spur, δ = r_a θ_az + r_b θ_bz).
    let (g_mod, rho, l) = (2.1e11 / 2.6, 7800.0, 0.01);
    let jpolar = PI * 0.06f64.powi(4) / 32.0;
    let kt = g_mod * jpolar / l;
    let js = rho * jpolar * l / 6.0;
    let mut m = DMatrix::<f64>::zeros(4, 4);
    let mut k = DMatrix::<f64>::zeros(4, 4);
    for s in [0, 2] {
        m[(s, s)] += 2.0 * js;
        m[(s + 1, s + 1)] += 2.0 * js;
        m[(s, s + 1)] += js;
        m[(s + 1, s)] += js;
        k[(s, s)] += kt;
        k[(s + 1, s + 1)] += kt;
        k[(s, s + 1)] -= kt;
        k[(s + 1, s)] -= kt;
    }
    m[(0, 0)] += J_A;
    m[(2, 2)] += J_B;
    let g = [ra, 0.0, rb, 0.0];
    for i in 0..4 {
        for j in 0..4 {
            k[(i, j)] += K_MESH * g[i] * g[j];
        }
    }
    let w2 = omega2(&m, &k);
    // The lowest nonzero root is the mesh mode; with perfectly rigid shafts it is
    // ω² = k (r_a²/J_a + r_b²/J_b) with J the gear's plus its shaft's inertia.
    let mesh_hz = w2[1].sqrt() / (2.0 * PI);
    let rigid_shafts =
        (K_MESH * (ra * ra / (J_A + 6.0 * js) + rb * rb / (J_B + 6.0 * js))).sqrt() / (2.0 * PI);
    assert!(
        ((mesh_hz - rigid_shafts) / rigid_shafts).abs() < 0.05,
        "{mesh_hz} vs {rigid_shafts}"
    );
    let system = System::new(&model).unwrap();
    let f = frequencies(&system, 0.0);
    // Lateral coupling through the stiff bearings (k_mesh / k_bearing = 2e-5) is the
    // difference left.
    assert_has(&f, mesh_hz, 1e-4, "mesh mode");
    assert_has(&f, w2[2].sqrt() / (2.0 * PI), 1e-4, "shaft torsion a");
    assert_has(&f, w2[3].sqrt() / (2.0 * PI), 1e-4, "shaft torsion b");
}

#[test]
fn a_declared_speed_ratio_is_checked_against_the_base_radii() {
    let by_radii = -(DB_A / DB_B);
    model_from_yaml(&overridden_pair(Some(by_radii)));
    let text = overridden_pair(Some(-0.5)); // the teeth's ratio, not the base radii's
    let e = Model::from_yaml_str(&text, Path::new("bad.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("shafts[1].speed_ratio") && e.contains("base radii") && e.contains("-0.384615"),
        "{e}"
    );
    let text = overridden_pair(None).replace("base_diameter_mm: 50", "base_diameter_mm: -5");
    let e = Model::from_yaml_str(&text, Path::new("bad.yaml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("gear_sets[0].gear_a.base_diameter_mm"), "{e}");
}
