//! Shaft element against analytic solutions: Timoshenko pinned–pinned bending
//! (slender and thick), free–free axial and torsional rods, and an overhung disk
//! whose whirl frequencies split with speed (gyroscopics). Tolerance 0.5 % at
//! modest mesh sizes, and the error must fall as the mesh is refined.

use crate::common::*;
use geared_rotor_monitor::modal::{ModeKind, Whirl};

const E: f64 = 2.1e11;
const RHO: f64 = 7800.0;
const NU: f64 = 0.3;

/// Pinned–pinned Timoshenko beam, mode n: smaller root of
/// (κGAk² − ρAω²)(EIk² + κGA − ρIω²) = (κGAk)², k = nπ/L.
fn timoshenko_pinned_hz(n: usize, length: f64, d: f64) -> f64 {
    let g = E / (2.0 * (1.0 + NU));
    let a = std::f64::consts::PI * d * d / 4.0;
    let i = std::f64::consts::PI * d.powi(4) / 64.0;
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let k = n as f64 * std::f64::consts::PI / length;
    let (p, q, r) = (
        kappa * g * a * k * k,
        E * i * k * k + kappa * g * a,
        (kappa * g * a * k).powi(2),
    );
    let (qa, qb, qc) = (RHO * a * RHO * i, p * RHO * i + q * RHO * a, p * q - r);
    let s = (qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    s.sqrt() / (2.0 * std::f64::consts::PI)
}

fn pinned_supports(last_node: usize) -> String {
    format!(
        r#"bearings:
  - {{ name: left, at: {{ shaft: s, node: 0 }}, stiffness: {{ x_x: 1.0e14, y_y: 1.0e14, z_z: 1.0e12 }} }}
  - {{ name: right, at: {{ shaft: s, node: {last_node} }}, stiffness: {{ x_x: 1.0e14, y_y: 1.0e14 }} }}"#
    )
}

fn fe_bending(length_mm: f64, d_mm: f64, elements: usize) -> Vec<f64> {
    // The file has one element subdivided, so its last file node is 1.
    let m = model_from_yaml(&uniform_shaft_yaml(
        length_mm,
        d_mm,
        elements,
        &pinned_supports(1),
        "",
    ));
    let r = modes_at(&m, 0.0, 0.0);
    distinct(
        &r,
        |m| m.kind == ModeKind::Lateral && !m.overdamped && m.frequency_hz > 1.0,
        1e-6,
    )
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b
}

#[test]
fn slender_pinned_beam_matches_timoshenko_and_converges() {
    let (l, d): (f64, f64) = (1.0, 0.05);
    let coarse = fe_bending(1000.0, 50.0, 10);
    let fine = fe_bending(1000.0, 50.0, 20);
    for n in 1..=3 {
        let exact = timoshenko_pinned_hz(n, l, d);
        let (ec, ef) = (rel(coarse[n - 1], exact), rel(fine[n - 1], exact));
        assert!(
            ec < 5e-3,
            "mode {n}: {} vs {exact} Hz ({:.4} %)",
            coarse[n - 1],
            100.0 * ec
        );
        assert!(
            ef <= ec,
            "mode {n}: refinement must not move away ({ec} -> {ef})"
        );
    }
    // Sanity of the reference itself: for L/d = 20 it sits within 0.5 % of Euler–Bernoulli.
    let eb = (std::f64::consts::PI / l).powi(2) * (E * d * d / 16.0 / RHO).sqrt()
        / (2.0 * std::f64::consts::PI);
    assert!(rel(timoshenko_pinned_hz(1, l, d), eb) < 5e-3);
}

#[test]
fn thick_pinned_beam_needs_shear_and_matches_timoshenko() {
    // L/d = 2.5: shear and rotary inertia lower the frequencies well below Euler–Bernoulli.
    let (l, d): (f64, f64) = (0.375, 0.15);
    let coarse = fe_bending(375.0, 150.0, 16);
    let fine = fe_bending(375.0, 150.0, 32);
    for n in 1..=2 {
        let exact = timoshenko_pinned_hz(n, l, d);
        let eb = (n as f64 * std::f64::consts::PI / l).powi(2) * (E * d * d / 16.0 / RHO).sqrt()
            / (2.0 * std::f64::consts::PI);
        assert!(
            eb > 1.1 * exact,
            "mode {n}: shear must matter here ({eb} vs {exact})"
        );
        let (ec, ef) = (rel(coarse[n - 1], exact), rel(fine[n - 1], exact));
        assert!(
            ec < 5e-3,
            "mode {n}: {} vs {exact} Hz ({:.4} %)",
            coarse[n - 1],
            100.0 * ec
        );
        assert!(ef <= ec + 1e-9, "mode {n}: {ec} -> {ef}");
    }
}

fn free_free(elements: usize, kind: ModeKind) -> Vec<f64> {
    let m = model_from_yaml(&uniform_shaft_yaml(1000.0, 50.0, elements, "", ""));
    let r = modes_at(&m, 0.0, 0.0);
    distinct(&r, |m| m.kind == kind && !m.rigid_body, 1e-6)
}

#[test]
fn free_free_axial_rod_matches_n_c_over_2l() {
    let c = (E / RHO).sqrt();
    let (coarse, fine) = (
        free_free(20, ModeKind::Axial),
        free_free(40, ModeKind::Axial),
    );
    for n in 1..=2 {
        let exact = n as f64 * c / 2.0;
        let (ec, ef) = (rel(coarse[n - 1], exact), rel(fine[n - 1], exact));
        assert!(
            ec < 5e-3,
            "axial mode {n}: {} vs {exact} ({:.4} %)",
            coarse[n - 1],
            100.0 * ec
        );
        assert!(ef < ec, "axial mode {n} must converge: {ec} -> {ef}");
    }
}

#[test]
fn free_free_torsion_matches_n_over_2l_sqrt_g_over_rho() {
    let c = (E / (2.0 * (1.0 + NU)) / RHO).sqrt();
    let (coarse, fine) = (
        free_free(20, ModeKind::Torsional),
        free_free(40, ModeKind::Torsional),
    );
    for n in 1..=2 {
        let exact = n as f64 * c / 2.0;
        let (ec, ef) = (rel(coarse[n - 1], exact), rel(fine[n - 1], exact));
        assert!(
            ec < 5e-3,
            "torsion mode {n}: {} vs {exact} ({:.4} %)",
            coarse[n - 1],
            100.0 * ec
        );
        assert!(ef < ec);
    }
    // A free shaft has six rigid-body motions: three translations, three rotations.
    let m = model_from_yaml(&uniform_shaft_yaml(1000.0, 50.0, 10, "", ""));
    let r = modes_at(&m, 0.0, 0.0);
    assert_eq!(r.modes.iter().filter(|m| m.rigid_body).count(), 6);
    assert!(r.modes.iter().all(|m| m.frequency_hz.is_finite()));
}

/// Disk on a massless Timoshenko cantilever: tip stiffness is the inverse of the
/// flexibility [[L³/3EI + L/κGA, L²/2EI], [L²/2EI, L/EI]]; circular whirl r = R e^{iωt}
/// gives (k11 − mω²)(k22 − J_d ω² + J_p Ω ω) = k12², forward roots ω > 0, backward ω < 0.
fn overhung_analytic_hz(omega_spin: f64, m: f64, jd: f64, jp: f64) -> (Vec<f64>, Vec<f64>) {
    let (l, d): (f64, f64) = (0.3, 0.02);
    let g = E / (2.0 * (1.0 + NU));
    let a = std::f64::consts::PI * d * d / 4.0;
    let i = std::f64::consts::PI * d.powi(4) / 64.0;
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let (fa, fb, fc) = (
        l.powi(3) / (3.0 * E * i) + l / (kappa * g * a),
        l * l / (2.0 * E * i),
        l / (E * i),
    );
    let det = fa * fc - fb * fb;
    let (k11, k12, k22) = (fc / det, -fb / det, fa / det);
    let f = |w: f64| (k11 - m * w * w) * (k22 - jd * w * w + jp * omega_spin * w) - k12 * k12;
    // Bracket sign changes on a fine grid, then bisect.
    let roots = |sign: f64| {
        let mut out = Vec::new();
        let (mut prev_w, mut prev) = (0.0, f(0.0));
        let mut w = 0.5;
        while w < 2.0e4 {
            let val = f(sign * w);
            if val.signum() != prev.signum() {
                let (mut lo, mut hi) = (prev_w, w);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if f(sign * mid).signum() == f(sign * lo).signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                out.push(0.5 * (lo + hi) / (2.0 * std::f64::consts::PI));
            }
            prev_w = w;
            prev = val;
            w += 0.5;
        }
        out
    };
    (roots(1.0), roots(-1.0))
}

#[test]
fn overhung_disk_forward_whirl_rises_backward_falls_as_analytic() {
    let (m, jd, jp) = (5.0, 0.02, 0.04);
    // Nearly massless shaft (ρ/1000), clamped at node 0 by a stiff mount carrying a heavy
    // fixture so the clamp's own modes sit far above the disk's.
    let yaml = format!(
        r#"
name: overhung disk
reference_shaft: s
materials:
  light: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7.8 }}
shafts:
  - name: s
    material: light
    elements:
      - {{ length_mm: 300, outer_diameter_mm: 20, subdivide: 4 }}
disks:
  - {{ name: fixture, at: {{ shaft: s, node: 0 }}, mass_kg: 1000, diametral_inertia_kg_m2: 100, polar_inertia_kg_m2: 100 }}
  - {{ name: disk, at: {{ shaft: s, node: 1 }}, mass_kg: {m}, diametral_inertia_kg_m2: {jd}, polar_inertia_kg_m2: {jp} }}
bearings:
  - {{ name: clamp, at: {{ shaft: s, node: 0 }}, stiffness: {{ x_x: 1.0e13, y_y: 1.0e13, z_z: 1.0e13, rx_rx: 1.0e13, ry_ry: 1.0e13 }} }}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 30000, trip_speed_rpm: 33000 }}
"#
    );
    let model = model_from_yaml(&yaml);
    let mut last: Option<(f64, f64)> = None;
    for speed_rpm in [0.0, 10_000.0, 30_000.0] {
        let spin = speed_rpm * std::f64::consts::PI / 30.0;
        let (fwd, bwd) = overhung_analytic_hz(spin, m, jd, jp);
        let r = modes_at(&model, speed_rpm, 0.0);
        let lateral: Vec<_> = r
            .modes
            .iter()
            .filter(|md| md.kind == ModeKind::Lateral && !md.rigid_body && md.frequency_hz < 2000.0)
            .collect();
        // The second (tilt-dominated) pair: the gyroscopic effect acts on it most.
        let fe_fwd: Vec<f64> = lateral
            .iter()
            .filter(|md| md.whirl == Whirl::Forward)
            .map(|md| md.damped_frequency_hz)
            .collect();
        let fe_bwd: Vec<f64> = lateral
            .iter()
            .filter(|md| md.whirl == Whirl::Backward)
            .map(|md| md.damped_frequency_hz)
            .collect();
        if speed_rpm == 0.0 {
            // At standstill x and y motions are degenerate: compare the distinct frequencies.
            let all = distinct(
                &r,
                |md| md.kind == ModeKind::Lateral && !md.rigid_body && md.frequency_hz < 2000.0,
                1e-6,
            );
            for (k, exact) in fwd.iter().take(2).enumerate() {
                assert!(
                    rel(all[k], *exact) < 5e-3,
                    "0 rpm mode {k}: {} vs {exact}",
                    all[k]
                );
            }
            continue;
        }
        for k in 0..2 {
            assert!(
                rel(fe_fwd[k], fwd[k]) < 5e-3,
                "{speed_rpm} rpm forward {k}: {} vs {}",
                fe_fwd[k],
                fwd[k]
            );
            assert!(
                rel(fe_bwd[k], bwd[k]) < 5e-3,
                "{speed_rpm} rpm backward {k}: {} vs {}",
                fe_bwd[k],
                bwd[k]
            );
        }
        if let Some((f_prev, b_prev)) = last {
            assert!(fe_fwd[1] > f_prev, "forward whirl must rise with speed");
            assert!(fe_bwd[1] < b_prev, "backward whirl must fall with speed");
        }
        last = Some((fe_fwd[1], fe_bwd[1]));
    }
}

/// A solid steel shaft tapering linearly from 60 to 30 mm over 1 m, pinned at both ends
/// (stiff x/y springs; axial held at the left end, torsion free), described by `elements`
/// (YAML lines) whose last file node is `last_node`.
fn tapered_yaml(elements: &str, last_node: usize) -> String {
    format!(
        r#"
name: tapered shaft
reference_shaft: s
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: s
    material: steel
    elements:
{elements}
{supports}
operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: 1000, trip_speed_rpm: 1100 }}
"#,
        supports = pinned_supports(last_node)
    )
}

/// The taper as `n` conical elements (one file element, `subdivide: n`).
fn tapered_cones(n: usize) -> String {
    tapered_yaml(
        &format!("      - {{ length_mm: 1000, outer_diameter_mm: 60, outer_diameter_end_mm: 30, subdivide: {n} }}"),
        1,
    )
}

/// The taper as `n` cylindrical steps, each with the diameter at its middle.
fn tapered_steps(n: usize) -> String {
    let lines: Vec<String> = (0..n)
        .map(|k| {
            let d = 60.0 - 30.0 * (k as f64 + 0.5) / n as f64;
            format!(
                "      - {{ length_mm: {}, outer_diameter_mm: {d} }}",
                1000.0 / n as f64
            )
        })
        .collect();
    tapered_yaml(&lines.join("\n"), n)
}

/// Undamped natural frequencies (Hz, ascending, rigid-body roots below 1 Hz left out) at
/// standstill on the DOFs `local` of every node: K φ = ω² M φ restricted to them. Exact for
/// this shaft: at rest on isotropic supports an axisymmetric shaft's bending in one plane,
/// its axial and its torsional motion decouple. (A generalized symmetric problem through
/// the Cholesky factor of M: the state-space session on 2,400 undamped DOF with stiff
/// penalty supports is slow, and this needs none of its generality.)
fn planar_frequencies(model: &geared_rotor_monitor::model::Model, local: &[usize]) -> Vec<f64> {
    use geared_rotor_monitor::fem::System;
    use nalgebra::DMatrix;
    let system = System::new(model).expect("assembly");
    let op = system.operating_point(0.0, 0.0).expect("operating point");
    let full = system.matrices(&op);
    let idx: Vec<usize> = (0..model.node_count)
        .flat_map(|n| local.iter().map(move |d| 6 * n + d))
        .collect();
    let pick =
        |m: &faer::Mat<f64>| DMatrix::from_fn(idx.len(), idx.len(), |i, j| m[(idx[i], idx[j])]);
    let (k, m) = (pick(&full.stiffness), pick(&full.mass));
    let l = m.cholesky().expect("M is positive definite").l();
    let b = l.solve_lower_triangular(&k).expect("L is nonsingular");
    let a = l
        .solve_lower_triangular(&b.transpose())
        .expect("L is nonsingular");
    let a = (&a + a.transpose()) * 0.5;
    let mut f: Vec<f64> = a
        .symmetric_eigenvalues()
        .iter()
        .map(|&w2| w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .filter(|&f| f > 1.0)
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// (first three lateral, first axial, first elastic torsional) natural frequencies, Hz.
fn taper_frequencies(yaml: &str) -> Vec<f64> {
    let model = model_from_yaml(yaml);
    let mut out = planar_frequencies(&model, &[0, 4])[..3].to_vec();
    out.push(planar_frequencies(&model, &[2])[0]);
    out.push(planar_frequencies(&model, &[5])[0]);
    out
}

#[test]
fn conical_elements_converge_to_the_finely_stepped_taper() {
    // The reference: 400 cylindrical steps (2.5 mm, diameter at mid-step). Its own error
    // against the continuous taper is O(h²) from the steps, ~1e-6 here (see the step
    // refinement below). The cones must approach the same limit as they are refined.
    let reference = taper_frequencies(&tapered_steps(400));
    let finer = taper_frequencies(&tapered_steps(200));
    let names = [
        "lateral 1",
        "lateral 2",
        "lateral 3",
        "axial 1",
        "torsion 1",
    ];
    for (k, name) in names.iter().enumerate() {
        // Stepped models themselves converge: 200 → 400 steps moves each by < 1e-5.
        assert!(
            rel(finer[k], reference[k]) < 1e-5,
            "{name}: steps 200 {} vs 400 {}",
            finer[k],
            reference[k]
        );
    }
    let mut errors: Vec<(usize, Vec<f64>)> = Vec::new();
    for n in [4, 8, 16, 32, 64] {
        let f = taper_frequencies(&tapered_cones(n));
        errors.push((
            n,
            f.iter().zip(&reference).map(|(a, b)| rel(*a, *b)).collect(),
        ));
    }
    println!("cones vs 400 steps (relative): {errors:?}");
    // Measured: lateral 1 2.5e-3, 1.1e-3, 6.7e-4, 2.7e-4, 8.1e-5 for 4…64 cones; axial 1
    // 4.2e-3 … 1.8e-5; torsion 1 2.8e-2 … 1.1e-4. Bending converges only about as h²
    // here, not h⁴: the elements' shear coupling is that of a uniform element (φ from the
    // mean section; see src/fem/shaft.rs), and as they shorten (φ ≫ 1) a taper's
    // constant-curvature field costs spurious shear. Axial and torsion are linear: h².
    for w in errors.windows(2).skip(2) {
        for (name, (a, b)) in names.iter().zip(w[0].1.iter().zip(&w[1].1)) {
            assert!(
                b < &(a / 2.0),
                "{name}: no convergence {a:e} -> {b:e} ({errors:?})"
            );
        }
    }
    let at64 = &errors.last().expect("n = 64").1;
    for k in 0..names.len() {
        assert!(at64[k] < 1.5e-4, "{}: 64 cones {:e}", names[k], at64[k]);
    }
}
