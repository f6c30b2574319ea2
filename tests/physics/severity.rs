//! The severity of a crossing against the direct forced response
//! (docs/decisions/analysis-0003-crossing-severity.md):
//!
//! - no under-reporting: every peak of the direct mesh-force response (the `response`
//!   command's solver over a fine speed grid) whose prominence above its surroundings
//!   reaches the threshold has an excited crossing of its order within its half-power
//!   band;
//! - no over-reporting: no crossing is excited where the direct response at it is below
//!   half the threshold;
//! - at every isolated resonance standing above its background, the single-mode
//!   estimate from left and right eigenvectors is within 10 % of the direct peak;
//! - a Jeffcott rotor's unbalance severity is its amplification factor 1/(2ζ);
//! - `critical-speeds` and the node's engine give the same severities pair by pair.
//!
//! Over several loads on the bundled rig and on a generated four-shaft gearbox.

use crate::common::*;

use geared_rotor_monitor::analysis::mesh_response::{
    mesh_response, static_mesh_forces_n, MeshExcitation, MeshResponseOptions, RippleShape,
    SteAmplitude,
};
use geared_rotor_monitor::analysis::{
    critical_speeds_in_window, excitation_orders, linspace, severities, CriticalOptions,
    CriticalSpeed, OrderSource, Severity, SeverityKind, SeverityOptions,
};
use geared_rotor_monitor::fem::System;

use crate::common::rig;

/// Critical speeds over [0, `hi`] at `load` with their severities (default options).
fn judged(system: &System, load: f64, hi: f64) -> Vec<(CriticalSpeed, Severity)> {
    let orders = excitation_orders(system.model());
    let found = critical_speeds_in_window(
        system,
        load,
        0.0,
        hi,
        &orders,
        &CriticalOptions {
            coarse_steps: 41,
            ..CriticalOptions::default()
        },
    )
    .expect("critical speeds");
    let s =
        severities(system, load, &found, &orders, &SeverityOptions::default()).expect("severities");
    found.into_iter().zip(s).collect()
}

/// The direct mesh response of one (gear set, harmonic) line on `speeds`, with the
/// severity's sources (the machine file's STE and the cosine ripple).
fn direct_line(system: &System, load: f64, set: usize, h: u32, speeds: &[f64]) -> Vec<f64> {
    let model = system.model();
    let excitation = MeshExcitation {
        ste: vec![SteAmplitude {
            gear_set: set,
            harmonic: h,
            amplitude_m: model.gear_sets[set].transmission_error_m(h),
            phase_rad: 0.0,
        }],
        ripple: Some(RippleShape::Cosine),
    };
    let r = mesh_response(
        system,
        &excitation,
        &[],
        &MeshResponseOptions {
            load_nm: load,
            speeds_rpm: speeds.to_vec(),
            gear_sets: vec![set],
            harmonics: vec![h],
            min_peak_fraction: 0.0,
        },
    )
    .expect("mesh response");
    r.lines[0].set_force_n.clone()
}

/// The property of item 3 on one system at one load; returns (peaks checked,
/// excited crossings checked).
fn agrees_with_direct_response(system: &System, name: &str, load: f64, hi: f64) -> (usize, usize) {
    let model = system.model();
    let orders = excitation_orders(model);
    let all = judged(system, load, hi);
    let threshold = SeverityOptions::default().mesh_force_threshold;
    let speeds = linspace(hi / 400.0, hi, 1200);
    let (mut peaks_checked, mut excited_checked) = (0, 0);
    for o in &orders {
        let OrderSource::Mesh { gear_set, harmonic } = o.source else {
            continue;
        };
        let crossings: Vec<&(CriticalSpeed, Severity)> =
            all.iter().filter(|(c, _)| c.order == o.name).collect();
        let Some(rated) = crossings
            .iter()
            .map(|(_, s)| s.rated_static_force_n)
            .find(|f| f.is_finite() && *f > 0.0)
        else {
            continue;
        };
        let limit = threshold * rated;
        let force = direct_line(system, load, gear_set, harmonic, &speeds);
        // No under-reporting: a prominent direct peak has an excited crossing nearby.
        for (i, prominence) in peaks_with_prominence(&force) {
            if prominence < limit {
                continue;
            }
            let n = speeds[i];
            let near = crossings.iter().find(|(c, s)| {
                s.excited == Some(true)
                    && (c.speed_rpm - n).abs() <= (c.damping_ratio + 0.01) * n + hi / 1200.0
            });
            assert!(
                near.is_some(),
                "{name} at {load} N·m: {} has a direct peak of {:.0} N (prominence {prominence:.0} N ≥ {limit:.0} N) at {n:.0} rpm but no excited crossing near it: {:?}",
                o.name,
                force[i],
                crossings
                    .iter()
                    .filter(|(c, _)| (c.speed_rpm - n).abs() < 0.1 * n)
                    .map(|(c, s)| (c.mode, c.speed_rpm, c.damping_ratio, s.value, s.direct, s.modal_estimate, s.cluster_size, s.excited))
                    .collect::<Vec<_>>()
            );
            peaks_checked += 1;
        }
        // No over-reporting: an excited crossing has a direct response there.
        for (c, s) in crossings.iter().filter(|(_, s)| s.excited == Some(true)) {
            let at = direct_line(system, load, gear_set, harmonic, &[c.speed_rpm])[0];
            assert!(
                at >= 0.5 * limit,
                "{name} at {load} N·m: {} × mode {} at {:.1} rpm is excited (severity {:.0} N) but the direct response there is {at:.0} N < {:.0} N",
                o.name,
                c.mode,
                c.speed_rpm,
                s.value,
                0.5 * limit
            );
            assert!(
                s.value <= at * (1.0 + 1e-9),
                "the severity never exceeds the direct value"
            );
            excited_checked += 1;
        }
    }
    (peaks_checked, excited_checked)
}

#[test]
fn the_rig_never_under_or_over_reports_against_the_direct_response() {
    let system = rig();
    let (mut peaks, mut excited) = (0, 0);
    // Loads over the rig's range (0 … 1000 N·m in its bags), to 1.1 × trip.
    for load in [0.0, 137.0, 420.0, 830.0] {
        let (p, e) = agrees_with_direct_response(&system, "rig", load, 6050.0);
        peaks += p;
        excited += e;
    }
    assert!(peaks >= 8, "{peaks} prominent direct peaks checked");
    assert!(excited >= 20, "{excited} excited crossings checked");
}

#[test]
fn a_generated_gearbox_never_under_or_over_reports_against_the_direct_response() {
    let system = System::new(&model_from_yaml(&crate::gearbox::gearbox_yaml(1))).unwrap();
    let (p, e) = agrees_with_direct_response(&system, "gearbox", 400.0, 4000.0);
    assert!(p >= 2 && e >= 2, "{p} peaks, {e} excited crossings checked");
}

#[test]
fn the_single_mode_estimate_is_within_10_percent_at_isolated_resonances() {
    let gearbox = System::new(&model_from_yaml(&crate::gearbox::gearbox_yaml(1))).unwrap();
    let mut checked = 0;
    for (system, load, hi) in [
        (rig(), 200.0, 6050.0),
        (rig(), 600.0, 6050.0),
        (gearbox, 400.0, 4000.0),
    ] {
        for (c, s) in judged(&system, load, hi) {
            if s.kind != SeverityKind::MeshForce || s.cluster_size != 1 {
                continue;
            }
            let o = excitation_orders(system.model())
                .into_iter()
                .find(|o| o.name == c.order)
                .unwrap();
            let OrderSource::Mesh { gear_set, harmonic } = o.source else {
                unreachable!("a mesh severity comes from a mesh order")
            };
            // The direct response around the crossing, ±3 half-power widths.
            let half = (3.0 * c.damping_ratio * c.speed_rpm).max(2.0);
            let speeds = linspace(c.speed_rpm - half, c.speed_rpm + half, 241);
            let force = direct_line(&system, load, gear_set, harmonic, &speeds);
            let Some((i, prominence)) = peaks_with_prominence(&force)
                .into_iter()
                .max_by(|a, b| force[a.0].total_cmp(&force[b.0]))
            else {
                continue;
            };
            let err = (s.modal_estimate - force[i]) / force[i];
            // A resonance that stands above its background (at least 40 % of the peak
            // is its own) and whose estimate can change a verdict (a peak of at least
            // half the threshold; far below it, as at the rig's 737 rpm 1× crossing of
            // mode 4 — 9 N, 1 % of the threshold, estimate −13 % beside mode 3's tail —
            // the estimate decides nothing).
            if prominence < 0.4 * force[i] || force[i] < 0.5 * s.threshold * s.rated_static_force_n
            {
                continue;
            }
            assert!(
                err.abs() < 0.10,
                "{} × mode {} at {load} N·m, {:.1} rpm: single-mode {:.1} N vs direct peak {:.1} N ({:+.1} %)",
                c.order,
                c.mode,
                c.speed_rpm,
                s.modal_estimate,
                force[i],
                100.0 * err
            );
            checked += 1;
        }
    }
    assert!(checked >= 2, "{checked} isolated resonances checked");
}

#[test]
fn a_jeffcott_rotors_unbalance_severity_is_its_amplification_factor() {
    let (model, m, k, c) = jeffcott();
    let system = System::new(&model).unwrap();
    let zeta = c / (2.0 * (k * m).sqrt());
    let all = judged(
        &system,
        0.0,
        3.0 * 60.0 * (k / m).sqrt() / std::f64::consts::TAU,
    );
    let (crit, s) = all
        .iter()
        .find(|(c, _)| {
            c.order.ends_with("1×")
                && c.kind == geared_rotor_monitor::modal::ModeKind::Lateral
                && c.whirl == geared_rotor_monitor::modal::Whirl::Forward
        })
        .expect("a forward lateral 1× critical speed");
    // The backward mode's crossing: a rotating unbalance of an isotropic rotor drives
    // only forward whirl, so it is not excited.
    let (_, backward) = all
        .iter()
        .find(|(c, _)| {
            c.order.ends_with("1×")
                && c.kind == geared_rotor_monitor::modal::ModeKind::Lateral
                && c.whirl == geared_rotor_monitor::modal::Whirl::Backward
        })
        .expect("a backward lateral 1× critical speed");
    assert_eq!(backward.excited, Some(false), "{backward:?}");
    assert!(
        backward.modal_estimate < 0.1 * s.modal_estimate,
        "{backward:?}"
    );
    assert_eq!(s.kind, SeverityKind::Unbalance);
    // The rotor's mass: the disk and the shaft (what U/W divides by).
    let shaft = geared_rotor_monitor::analysis::severity::shaft_mass_kg(&system, 0);
    assert!((shaft - m).abs() < 1e-9 * m, "shaft mass {shaft} vs {m}");
    // The disk sits at the shaft's centre: the orbit there over U/m is 1/(2ζ) at the
    // critical (to the rotor's small rocking and the damping's shift of the peak).
    let af = 1.0 / (2.0 * crit.damping_ratio);
    assert!(
        (s.ratio - af).abs() < 0.02 * af,
        "severity {} vs AF {af} (ζ {zeta}): {s:?}",
        s.ratio
    );
    assert_eq!(s.excited, Some(af >= 2.5));
    // API 684 analysis unbalance 6350 W / N g·mm.
    let u = 6350.0 * m / model.operating.max_continuous_speed_rpm * 1e-6;
    assert!(
        (s.source_amplitude - u).abs() < 1e-12,
        "{} vs {u}",
        s.source_amplitude
    );
}

/// `critical-speeds --format json` and the engine's search at the same load: the same
/// crossings with the same severities.
#[test]
fn critical_speeds_and_the_engine_agree_pair_by_pair_severity_included() {
    use geared_rotor_monitor::monitor::analyzer::Analyzer;
    use geared_rotor_monitor::monitor::system::SystemAnalyzer;
    let system = rig();
    let load = 200.0;
    let hi = 6000.0;
    let out = bin()
        .args(["critical-speeds", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args([
            "--from-rpm",
            "0",
            "--to-rpm",
            &hi.to_string(),
            "--load-nm",
            "200",
            "--format",
            "json",
            "--quiet",
        ])
        .output()
        .expect("run");
    assert!(
        matches!(out.status.code(), Some(0) | Some(2)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let cli = json["critical_speeds"].as_array().expect("list");
    let mut analyzer = SystemAnalyzer::new(system.clone());
    let orders = analyzer.orders();
    let band = orders
        .iter()
        .map(|o| o.frequency_hz(hi))
        .fold(0.0, f64::max);
    let search = analyzer
        .critical_speeds(load, hi, band, &orders)
        .expect("search");
    let mut compared = 0;
    for c in cli {
        let speed = c["speed_rpm"].as_f64().unwrap();
        let order = c["order"].as_str().unwrap();
        let Some(e) = search
            .criticals
            .iter()
            .find(|e| e.order == order && (e.speed_rpm - speed).abs() < 0.05)
        else {
            continue;
        };
        let s = &c["severity"];
        assert_eq!(
            s["kind"].as_str(),
            Some(e.severity.kind.as_str()),
            "{order} at {speed}"
        );
        assert_eq!(
            s["excited"].as_bool(),
            e.severity.excited,
            "{order} at {speed}"
        );
        if let Some(r) = s["ratio"].as_f64() {
            assert!(
                (r - e.severity.ratio).abs() <= 1e-4 * r.abs().max(1e-6),
                "{order} at {speed}: ratio {r} vs {}",
                e.severity.ratio
            );
        }
        compared += 1;
    }
    assert!(compared >= 30, "{compared} pairs compared of {}", cli.len());
    assert!(
        compared + 2 >= cli.len(),
        "{compared} of {} crossings found in both",
        cli.len()
    );
}

/// The bundled run-up (README command 1), pair by pair: a mesh crossing whose direct
/// forced response at its critical speed is below 1 % of the largest direct peak of its
/// line over the run's 2000–4600 rpm, or below half the threshold, is never alerted and
/// is reported not excited; the
/// line's dominant resonance over the speeds the run held each load at reaches ERROR
/// where it is one the threshold calls a resonance that matters.
#[test]
fn the_bundled_run_up_alerts_the_dominant_resonances_and_never_the_negligible_ones() {
    use geared_rotor_monitor::bag::{cdr, read_all};
    use geared_rotor_monitor::msgs::{CriticalSpeedMargins, EXCITATION_NOT_EXCITED};
    use geared_rotor_monitor::params::MonitorParams;
    use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
    use geared_rotor_monitor::session::EnginePort;
    let system = rig();
    let params = MonitorParams::load(
        "/rig/geared_rotor_monitor",
        &[repo_path("config/monitor.params.yaml")],
        &[],
    )
    .expect("params");
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    let port = EnginePort::from_params_cold(&params).expect("port");
    let report = replay(
        &repo_path("tests/data/runup"),
        &params,
        Box::new(port),
        &out,
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect("replay");
    assert_eq!(report.bag_error, None);
    let (messages, error) = read_all(&out);
    assert!(error.is_none(), "{error:?}");
    // Per (order, mode, load step, critical speed): the worst level and every
    // excitation judgement the run published.
    struct Pair {
        order: String,
        mode: u32,
        load: f64,
        speed_rpm: f64,
        worst: u8,
        excitations: Vec<u8>,
    }
    let mut pairs: Vec<Pair> = Vec::new();
    // The speeds the run covered at each load step.
    let mut covered: Vec<(f64, f64, f64)> = Vec::new();
    for m in messages
        .iter()
        .filter(|m| m.topic.ends_with("critical_speed_margins"))
    {
        let m: CriticalSpeedMargins = cdr::decode(&m.data).expect("margins");
        // The run holds 200, 600 and 1000 N·m (± noise).
        let load = (m.load_nm / 200.0).round() * 200.0;
        match covered.iter_mut().find(|c| c.0 == load) {
            Some(c) => {
                c.1 = c.1.min(m.speed_rpm);
                c.2 = c.2.max(m.speed_rpm);
            }
            None => covered.push((load, m.speed_rpm, m.speed_rpm)),
        }
        for e in m.margins.iter().filter(|e| e.has_critical_speed) {
            let at = pairs.iter().position(|p| {
                p.order == e.order
                    && p.mode == e.mode_index
                    && p.load == load
                    && (p.speed_rpm - e.critical_speed_rpm).abs() < 2.0
            });
            let p = match at {
                Some(i) => &mut pairs[i],
                None => {
                    pairs.push(Pair {
                        order: e.order.clone(),
                        mode: e.mode_index,
                        load,
                        speed_rpm: e.critical_speed_rpm,
                        worst: 0,
                        excitations: Vec::new(),
                    });
                    pairs.last_mut().expect("pushed")
                }
            };
            p.worst = p.worst.max(e.level);
            if !p.excitations.contains(&e.excitation) {
                p.excitations.push(e.excitation);
            }
        }
    }
    let orders = excitation_orders(system.model());
    let speeds = linspace(2000.0, 4600.0, 521);
    let (mut negligible, mut dominant) = (0, 0);
    for o in &orders {
        let OrderSource::Mesh { gear_set, harmonic } = o.source else {
            continue;
        };
        let mut loads: Vec<f64> = pairs
            .iter()
            .filter(|p| p.order == o.name)
            .map(|p| p.load)
            .collect();
        loads.sort_by(f64::total_cmp);
        loads.dedup();
        for load in loads {
            let line = direct_line(&system, load, gear_set, harmonic, &speeds);
            let largest = line.iter().copied().fold(0.0, f64::max);
            let here: Vec<&Pair> = pairs
                .iter()
                .filter(|p| {
                    p.order == o.name && p.load == load && (2000.0..=4600.0).contains(&p.speed_rpm)
                })
                .collect();
            let rated: f64 = {
                let f = static_mesh_forces_n(&system, system.model().operating.rated_load_nm, 0.0)
                    .expect("static forces");
                system.model().gear_sets[gear_set]
                    .helices
                    .iter()
                    .map(|&j| f[j])
                    .sum()
            };
            let threshold = SeverityOptions::default().mesh_force_threshold * rated;
            for p in &here {
                let at = direct_line(&system, load, gear_set, harmonic, &[p.speed_rpm])[0];
                // Below 1 % of the line's largest peak (none on the shipped model: the
                // smallest is ≈ 2 %), or below half the threshold: never alerted.
                if at < 0.01 * largest || at < 0.5 * threshold {
                    assert_eq!(
                        p.worst, 0,
                        "{} × mode {} at {:.0} rpm, {load} N·m: direct {at:.1} N (largest peak {largest:.0} N, threshold {threshold:.0} N), yet alerted",
                        o.name, p.mode, p.speed_rpm
                    );
                    assert_eq!(
                        p.excitations,
                        vec![EXCITATION_NOT_EXCITED],
                        "{} × mode {} at {:.0} rpm: reported as not excited",
                        o.name,
                        p.mode,
                        p.speed_rpm
                    );
                    negligible += 1;
                }
            }
            // The dominant resonance of the speeds the run held this load at: the run's
            // pair nearest the largest peak there (not at the span's ends) reaches ERROR.
            let &(_, lo, hi) = covered.iter().find(|c| c.0 == load).expect("covered");
            let Some((k, peak)) = (1..speeds.len() - 1)
                .filter(|&k| (lo..=hi).contains(&speeds[k]))
                .map(|k| (k, line[k]))
                .max_by(|a, b| a.1.total_cmp(&b.1))
            else {
                continue;
            };
            let peak_rpm = speeds[k];
            // A peak the threshold calls a resonance that matters (5 % of the rated
            // mesh force by default).
            if !(line[k - 1] < peak && line[k + 1] <= peak) || peak < 1.25 * threshold {
                continue;
            }
            let largest = peak;
            let nearest = here
                .iter()
                .min_by(|a, b| (a.speed_rpm - peak_rpm).abs().total_cmp(&(b.speed_rpm - peak_rpm).abs()))
                .unwrap_or_else(|| panic!("{} at {load} N·m: no pair near the {largest:.0} N peak at {peak_rpm:.0} rpm", o.name));
            assert!(
                (nearest.speed_rpm - peak_rpm).abs() < 0.02 * peak_rpm,
                "{} at {load} N·m: the {largest:.0} N peak at {peak_rpm:.0} rpm has no crossing (nearest {:.0} rpm)",
                o.name,
                nearest.speed_rpm
            );
            assert_eq!(
                nearest.worst, 2,
                "{} × mode {} at {:.0} rpm, {load} N·m: the line's dominant resonance ({largest:.0} N) never reached ERROR",
                o.name, nearest.mode, nearest.speed_rpm
            );
            dominant += 1;
        }
    }
    assert!(
        negligible >= 20,
        "{negligible} negligible crossings checked"
    );
    assert!(dominant >= 3, "{dominant} dominant resonances checked");
}
