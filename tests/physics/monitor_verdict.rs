//! The live engine never says OK where the offline analysis finds a critical speed:
//! the level the engine settles on for each (order, critical speed), with the shipped
//! parameters (config/monitor.params.yaml), equals the level the plain offline answer
//! gives against the same thresholds — over the whole envelope in fine speed steps, at
//! several loads, on the bundled rig and on a generated multi-mesh gearbox, through the
//! engine directly and through `replay` of a generated bag.
//!
//! The offline side shares none of the engine's path: a full dense solve (every mode)
//! on a fine speed grid, the modes of neighbouring speeds matched by frequency, and each
//! sign change of f_mode − f_order located by linear interpolation (±0.5 rpm on a 10 rpm
//! grid: the comparison skips margins that close to a threshold, and those within the
//! hysteresis band above one, where the settled level depends on the way there). The
//! required margins are API 684 / 617 written out here again.
//!
//! The severity rule (docs/decisions/analysis-0003-crossing-severity.md) is checked
//! against the direct forced response, the `response` command's solver, at each
//! offline critical speed: a crossing whose direct response there is below 0.4 × its
//! threshold must be judged not excited and be OK; one above 1.25 × its threshold must
//! be judged excited unless no resonance peak of that size stands there (the response
//! is the background of other modes, checked by a local direct sweep); an order the
//! model has no source for is judged by its margin alone. Between those bands the
//! engine's own judgement decides, and the level must follow it: margin levels when
//! excited, OK when not.

use crate::common::*;

use geared_rotor_monitor::analysis::mesh_response::{
    mesh_response_at, static_mesh_forces_n, MeshExcitation, RippleShape, SteAmplitude,
};
use geared_rotor_monitor::analysis::response::{
    probe_reading, response_at, Probe, ProbeDirection, Unbalance,
};
use geared_rotor_monitor::analysis::severity::{analysis_unbalance_kg_m, shaft_mass_kg};
use geared_rotor_monitor::analysis::{excitation_orders, linspace, OrderSource};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, ModeKind};
use geared_rotor_monitor::monitor::{Engine, EngineConfig, Level, PairTarget};
use geared_rotor_monitor::params::MonitorParams;

const S: i64 = 1_000_000_000;
const MS: i64 = 1_000_000;
const T0: i64 = 1_700_000_000 * S;

/// A critical speed found offline.
#[derive(Debug, Clone)]
struct Offline {
    order: String,
    speed_rpm: f64,
    damping_ratio: f64,
    kind: ModeKind,
    source: OrderSource,
    /// Where the direct forced response at the crossing puts it against its threshold.
    drive: Drive,
}

/// The direct forced response at an offline critical speed against the severity
/// threshold (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    /// No source in the model: the margin alone decides.
    Unknown,
    /// Below 0.4 × the threshold: must not be excited.
    Below,
    /// Above 1.25 × the threshold (mesh orders): excited unless no peak stands there.
    Above,
    /// In between, or an upper bound above it (unbalance): the engine's judgement.
    Between,
}

/// Critical speeds of every order over [0, `hi`] at `load`, by dense solves on a
/// `step`-rpm grid (see the module docs). Modes of ζ ≥ 0.6 make none (as the engine:
/// no resonance peak to speak of).
fn offline_criticals(system: &System, load: f64, hi: f64, step: f64) -> Vec<Offline> {
    let orders = excitation_orders(system.model());
    let speeds: Vec<f64> = (0..)
        .map(|k| k as f64 * step)
        .take_while(|&n| n <= hi + step)
        .collect();
    // (damped Hz, ζ, kind) of the resonant oscillating modes at each speed.
    let modes: Vec<Vec<(f64, f64, ModeKind)>> = speeds
        .iter()
        .map(|&n| {
            let op = system.operating_point(n, load).expect("op");
            modal::solve(system, &op, &ModalOptions::default())
                .expect("dense")
                .modes
                .iter()
                .filter(|m| !m.rigid_body && !m.overdamped && m.damping_ratio < 0.6)
                .map(|m| (m.damped_frequency_hz, m.damping_ratio, m.kind))
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for o in &orders {
        for k in 0..speeds.len() - 1 {
            let (n0, n1) = (speeds[k], speeds[k + 1]);
            let (f0, f1) = (o.frequency_hz(n0), o.frequency_hz(n1));
            for &(m0, z0, kind) in &modes[k] {
                // The same mode a step later: nearest in frequency (modes move far less
                // than 0.5 % in 10 rpm; crossings of two modes are the rare exception).
                let Some(&(m1, z1, _)) = modes[k + 1]
                    .iter()
                    .min_by(|a, b| (a.0 - m0).abs().total_cmp(&(b.0 - m0).abs()))
                else {
                    continue;
                };
                if (m1 - m0).abs() > 0.005 * m0 {
                    continue;
                }
                let (g0, g1) = (m0 - f0, m1 - f1);
                if g0 > 0.0 && g1 <= 0.0 || g0 < 0.0 && g1 >= 0.0 {
                    let t = g0 / (g0 - g1);
                    out.push(Offline {
                        order: o.name.clone(),
                        speed_rpm: n0 + t * (n1 - n0),
                        damping_ratio: z0 + t * (z1 - z0),
                        kind,
                        source: o.source,
                        drive: Drive::Unknown,
                    });
                }
            }
        }
    }
    let config = shipped_config();
    for c in &mut out {
        c.drive = drive(system, load, c, &config);
    }
    out
}

/// The mesh excitation a severity of (`set`, `h`) is judged with: the machine file's
/// transmission error (times the parameter's scale) and the cosine stiffness ripple.
fn mesh_excitation(system: &System, set: usize, h: u32, config: &EngineConfig) -> MeshExcitation {
    MeshExcitation {
        ste: vec![SteAmplitude {
            gear_set: set,
            harmonic: h,
            amplitude_m: config.severity.transmission_error_m(system.model(), set, h),
            phase_rad: 0.0,
        }],
        ripple: Some(RippleShape::Cosine),
    }
}

/// The rated static force of gear set `set` (summed over its helices), N.
fn rated_set_force_n(system: &System, load: f64, set: usize) -> f64 {
    let model = system.model();
    // As the engine: the rated load, or the operating load where none is given.
    let rated = model.operating.rated_load_nm;
    let rated = if rated > 0.0 { rated } else { load };
    let forces = static_mesh_forces_n(system, rated, 0.0).expect("static mesh forces");
    model.gear_sets[set]
        .helices
        .iter()
        .map(|&j| forces[j])
        .sum()
}

/// The direct response at `c` against its threshold: the set force of the `response`
/// solver for mesh orders; for shaft 1× the largest orbit on the shaft over U/W, with
/// the unbalance at whichever node of the shaft drives it most (an upper bound of the
/// engine's placement at the mode's largest lateral motion).
fn drive(system: &System, load: f64, c: &Offline, config: &EngineConfig) -> Drive {
    let model = system.model();
    let (ratio, threshold, is_bound) = match c.source {
        OrderSource::Mesh { gear_set, harmonic } => {
            let at = mesh_response_at(
                system,
                load,
                c.speed_rpm,
                &mesh_excitation(system, gear_set, harmonic, config),
                &[(gear_set, harmonic)],
                &[],
            )
            .expect("direct mesh response");
            (
                at[0].set_force.norm() / rated_set_force_n(system, load, gear_set),
                config.severity.mesh_force_threshold,
                false,
            )
        }
        OrderSource::Shaft { shaft, multiple: 1 } => {
            let s = &model.shafts[shaft];
            let nodes: Vec<_> = (0..s.node_count()).map(|k| s.node(k)).collect();
            let u = analysis_unbalance_kg_m(system, shaft);
            let e = u / shaft_mass_kg(system, shaft);
            let probes: Vec<Probe> = nodes
                .iter()
                .flat_map(|&node| {
                    [ProbeDirection::X, ProbeDirection::Y].map(|direction| Probe {
                        name: String::new(),
                        node,
                        direction,
                    })
                })
                .collect();
            let mut largest = 0.0f64;
            for &at in &nodes {
                let unbalance = Unbalance {
                    shaft,
                    node: at,
                    mass_eccentricity_kg_m: u,
                    phase_deg: 0.0,
                };
                let r = response_at(system, load, c.speed_rpm, &[unbalance], &probes)
                    .expect("direct unbalance response");
                for xy in r.chunks(2) {
                    let q = |(a, p): (f64, f64)| {
                        num_complex::Complex64::from_polar(a, if p.is_finite() { p } else { 0.0 })
                    };
                    largest =
                        largest.max(probe_reading(ProbeDirection::Major, q(xy[0]), q(xy[1])).0);
                }
            }
            (
                largest / e,
                config.severity.unbalance_amplification_threshold,
                true,
            )
        }
        _ => return Drive::Unknown,
    };
    if ratio < 0.4 * threshold {
        Drive::Below
    } else if ratio >= 1.25 * threshold && !is_bound {
        Drive::Above
    } else {
        Drive::Between
    }
}

/// The direct mesh-force peaks (speed rpm, prominence N) within the half-power band of
/// `c`, from a local sweep over ±3 half-power widths.
fn local_peaks(system: &System, load: f64, c: &Offline, config: &EngineConfig) -> Vec<(f64, f64)> {
    let OrderSource::Mesh { gear_set, harmonic } = c.source else {
        return Vec::new();
    };
    let half = (3.0 * c.damping_ratio * c.speed_rpm).max(3.0);
    let speeds = linspace(c.speed_rpm - half, c.speed_rpm + half, 121);
    let excitation = mesh_excitation(system, gear_set, harmonic, config);
    let force: Vec<f64> = speeds
        .iter()
        .map(|&n| {
            mesh_response_at(system, load, n, &excitation, &[(gear_set, harmonic)], &[])
                .expect("direct mesh response")[0]
                .set_force
                .norm()
        })
        .collect();
    let band = c.damping_ratio * c.speed_rpm + 1.0;
    peaks_with_prominence(&force)
        .into_iter()
        .filter(|&(i, _)| (speeds[i] - c.speed_rpm).abs() <= band)
        .map(|(i, prominence)| (speeds[i], prominence))
        .collect()
}

/// API 684 (lateral, axial, coupled) or API 617 (torsional) required margin, %.
fn required(c: &Offline, above: bool) -> f64 {
    if c.kind == ModeKind::Torsional {
        return 10.0;
    }
    let af = 1.0 / (2.0 * c.damping_ratio);
    if af < 2.5 {
        return 0.0;
    }
    let t = 17.0 * (1.0 - 1.0 / (af - 1.5));
    if above {
        (10.0 + t).min(26.0)
    } else {
        t.min(16.0)
    }
}

/// The level the thresholds give `c` at speed `n`, or `None` when the margin is too
/// close to a threshold for the offline answer's ±0.5 rpm, or inside the hysteresis
/// band above one (the settled level depends on the way there).
fn expected(c: &Offline, n: f64, config: &EngineConfig, rpm_uncertainty: f64) -> Option<Level> {
    if n <= 0.0 {
        return Some(Level::Ok);
    }
    let margin = ((c.speed_rpm - n) / n * 100.0).abs();
    let uncertainty = rpm_uncertainty / n * 100.0 + 1e-6;
    let req = required(c, c.speed_rpm > n).max(config.required_margin_floor_percent);
    let (error, warn) = (
        config.error_margin_factor * req,
        config.warn_margin_factor * req,
    );
    for t in [error, warn] {
        if margin > t - uncertainty && margin < t + config.hysteresis_percent + uncertainty {
            return None;
        }
    }
    Some(if margin < error {
        Level::Error
    } else if margin < warn {
        Level::Warn
    } else {
        Level::Ok
    })
}

fn shipped_config() -> EngineConfig {
    MonitorParams::load(
        "/geared_rotor_monitor",
        &[repo_path("config/monitor.params.yaml")],
        &[],
    )
    .expect("shipped params")
    .engine_config()
}

/// Holds each speed of `speeds` for 0.7 s at 50 Hz (longer than the dwell) at `load`
/// and compares the engine's pairs with the offline critical speeds at the end of each
/// hold. Returns the number of (speed, critical) verdicts compared.
fn engine_agrees(
    system: &System,
    name: &str,
    load: f64,
    speeds: &[f64],
    offline: &[Offline],
) -> usize {
    let config = shipped_config();
    assert_eq!(
        config.modes, 30,
        "the shipped parameters: `modes` must not limit the verdicts"
    );
    let mut engine = Engine::new(system.clone(), config.clone()).expect("engine");
    let mut t = T0;
    engine.on_load(t, load);
    let mut compared = 0;
    let mut background_checked = std::collections::HashMap::new();
    for &n in speeds {
        for _ in 0..35 {
            t += 20 * MS;
            engine.on_speed(t, n);
        }
        let a = engine.assessment().expect("assessment");
        let what = format!("{name} at {n} rpm, {load} N·m");
        assert!(
            a.pairs.iter().all(|p| p.target != PairTarget::Coverage),
            "{what}: not covered: {:?}",
            a.pairs
                .iter()
                .filter(|p| p.uncovered.is_some())
                .map(|p| (&p.order, &p.uncovered))
                .collect::<Vec<_>>()
        );
        let hi = a.window_rpm.1;
        for c in offline.iter().filter(|c| c.speed_rpm <= hi) {
            // The engine's critical of this order nearest in speed and damping (two modes
            // may meet the line a fraction of an rpm apart).
            let score = |k: &geared_rotor_monitor::monitor::CriticalCrossing| {
                (k.speed_rpm - c.speed_rpm).abs()
                    + (k.damping_ratio - c.damping_ratio).abs() / c.damping_ratio.max(1e-6)
            };
            let pair = a
                .pairs
                .iter()
                .filter(|p| p.order == c.order)
                .filter_map(|p| p.critical.as_ref().map(|k| (p, k)))
                .filter(|(_, k)| (k.speed_rpm - c.speed_rpm).abs() <= 1.0)
                .min_by(|x, y| score(x.1).total_cmp(&score(y.1)))
                .map(|(p, _)| p);
            let Some(p) = pair else {
                panic!(
                    "{what}: the engine has no pair for the critical speed of {} at {:.1} rpm (ζ {:.4}, {:?}) the offline analysis finds",
                    c.order, c.speed_rpm, c.damping_ratio, c.kind
                );
            };
            let severity = &p.critical.as_ref().expect("critical").severity;
            let judged = format!(
                "{what}: {} × critical {:.1} rpm (ζ {:.4}, {:?}), direct response {:?}: {}",
                c.order,
                c.speed_rpm,
                c.damping_ratio,
                c.kind,
                c.drive,
                severity.describe()
            );
            match (c.drive, severity.excited) {
                (Drive::Unknown, e) => assert_eq!(e, None, "{judged}"),
                (Drive::Below, e) => assert_eq!(e, Some(false), "{judged}: over-reported"),
                (Drive::Above, Some(false)) => {
                    // The response there is large but this crossing's own resonance is
                    // not: every prominent direct peak around it must belong to an excited
                    // crossing of the order (within that crossing's half-power band).
                    let key = (c.order.clone(), c.speed_rpm.to_bits());
                    let peaks = background_checked
                        .entry(key)
                        .or_insert_with(|| local_peaks(system, load, c, &config));
                    let limit = severity.threshold * severity.rated_static_force_n;
                    for &(at, prominence) in peaks.iter().filter(|p| p.1 >= 1.25 * limit) {
                        let owner = a.pairs.iter().filter(|q| q.order == c.order).find(|q| {
                            q.critical.as_ref().is_some_and(|k| {
                                k.severity.excited == Some(true)
                                    && (k.speed_rpm - at).abs()
                                        <= k.damping_ratio * k.speed_rpm + 0.01 * at
                            })
                        });
                        assert!(
                            owner.is_some(),
                            "{judged}: under-reported, a direct peak of prominence {prominence:.0} N ≥ {:.0} N at {at:.0} rpm has no excited crossing",
                            1.25 * limit
                        );
                    }
                }
                _ => {}
            }
            let want = if severity.not_excited() {
                Level::Ok
            } else {
                let Some(want) = expected(c, n, &config, 0.5) else {
                    continue;
                };
                want
            };
            assert_eq!(
                p.level, want,
                "{judged}: margin {:.2} %, required {:.2} %",
                p.speed_margin_percent, p.required_margin_percent
            );
            compared += 1;
        }
        // And no critical of the engine's that the offline analysis does not have.
        for p in a.pairs.iter().filter(|p| p.critical.is_some()) {
            let k = p.critical.as_ref().expect("critical");
            assert!(
                offline.iter().any(|c| c.order == p.order && (c.speed_rpm - k.speed_rpm).abs() <= 1.0),
                "{what}: the engine's critical speed of {} at {:.2} rpm is not in the offline analysis",
                p.order,
                k.speed_rpm
            );
        }
    }
    compared
}

use crate::common::rig;

#[test]
fn the_rig_at_four_loads_over_the_envelope() {
    let system = rig();
    let config = shipped_config();
    // Up to 6 000 rpm (the trip speed is 5 500), in 25 rpm steps.
    let speeds: Vec<f64> = (0..=240).map(|k| 25.0 * k as f64).collect();
    let hi = 1.1 * 6000.0 * (1.0 + config.judged_margin_fraction());
    let mut compared = 0;
    for load in [0.0, 200.0, 600.0, 1000.0] {
        let offline = offline_criticals(&system, load, hi, 10.0);
        assert!(
            offline.len() > 20,
            "{} critical speeds at {load} N·m",
            offline.len()
        );
        compared += engine_agrees(&system, "rig", load, &speeds, &offline);
    }
    assert!(compared > 20_000, "{compared} verdicts compared");
}

#[test]
fn a_generated_four_shaft_gearbox_over_its_envelope() {
    // 168 DOF, four meshes; 16 orders.
    let system = System::new(&model_from_yaml(&crate::gearbox::gearbox_yaml(1))).unwrap();
    let config = shipped_config();
    let speeds: Vec<f64> = (0..=72).map(|k| 50.0 * k as f64).collect();
    let hi = 1.1 * 3600.0 * (1.0 + config.judged_margin_fraction());
    let offline = offline_criticals(&system, 400.0, hi, 10.0);
    assert!(offline.len() > 20, "{} critical speeds", offline.len());
    let compared = engine_agrees(&system, "gearbox", 400.0, &speeds, &offline);
    assert!(compared > 1_000, "{compared} verdicts compared");
}

#[test]
fn mesh_2x_on_the_torsional_mode_near_3984_rpm_is_error_with_the_shipped_parameters() {
    // The case the `modes: 30` blind spot used to miss: at 200 N·m the second mesh
    // harmonic meets a lightly damped torsional mode (≈ mode 45, AF ≈ 430) near
    // 3984 rpm, far above the 30th mode.
    let system = rig();
    let config = shipped_config();
    let mut engine = Engine::new(system, config).expect("engine");
    let mut t = T0;
    engine.on_load(t, 200.0);
    for _ in 0..50 {
        t += 20 * MS;
        engine.on_speed(t, 3984.0);
    }
    let a = engine.assessment().expect("assessment");
    let p = a
        .pairs
        .iter()
        .filter(|p| p.order == "mesh A 2×")
        .filter_map(|p| p.critical.as_ref().map(|c| (p, c)))
        .find(|(_, c)| c.kind == ModeKind::Torsional && (c.speed_rpm - 3984.0).abs() < 60.0)
        .map(|(p, _)| p)
        .unwrap_or_else(|| {
            panic!(
                "no mesh A 2× torsional critical near 3984 rpm: {:?}",
                a.pairs
            )
        });
    let c = p.critical.as_ref().expect("critical");
    assert!(c.mode_index > 30, "mode {}", c.mode_index);
    assert!(
        c.amplification_factor > 100.0,
        "AF {}",
        c.amplification_factor
    );
    assert_eq!(p.level, Level::Error, "{p:?}");
    assert_eq!(a.worst_level, Level::Error);
}

/// Every (order, critical speed, excited) the engine judges while holding `speeds` at
/// `load`.
fn engine_judgements(
    system: &System,
    load: f64,
    speeds: &[f64],
) -> Vec<(String, f64, Option<bool>)> {
    let mut engine = Engine::new(system.clone(), shipped_config()).expect("engine");
    let mut t = T0;
    engine.on_load(t, load);
    let mut out: Vec<(String, f64, Option<bool>)> = Vec::new();
    for &n in speeds {
        for _ in 0..35 {
            t += 20 * MS;
            engine.on_speed(t, n);
        }
        let a = engine.assessment().expect("assessment");
        for k in a.pairs.iter().filter_map(|p| p.critical.as_ref()) {
            if !out
                .iter()
                .any(|(o, s, _)| *o == k.order && *s == k.speed_rpm)
            {
                out.push((k.order.clone(), k.speed_rpm, k.severity.excited));
            }
        }
    }
    out
}

/// The same staircase as a recorded bag (Float64 speed and load, log-time stamped) for
/// `replay`: each speed held 0.7 s at 50 Hz.
fn staircase_bag(dir: &std::path::Path, load: f64, speeds: &[f64]) -> std::path::PathBuf {
    use geared_rotor_monitor::bag::{BagWriter, QosProfile};
    use geared_rotor_monitor::msgs::Float64;
    let out = dir.join("staircase");
    let mut w = BagWriter::create_dir(&out).expect("writer");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("speed topic");
    let load_topic = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)
        .expect("load topic");
    let mut t = T0;
    w.write(load_topic, t, &Float64 { data: load })
        .expect("load");
    for &n in speeds {
        for _ in 0..35 {
            t += 20 * MS;
            w.write(speed, t, &Float64 { data: n }).expect("speed");
        }
    }
    w.finish().expect("finish");
    out
}

#[test]
fn replay_of_a_recorded_staircase_gives_the_offline_verdicts() {
    use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
    use geared_rotor_monitor::session::EnginePort;
    let system = rig();
    let config = shipped_config();
    let load = 200.0;
    let speeds: Vec<f64> = (0..=120).map(|k| 50.0 * k as f64).collect();
    let hi = 1.1 * 6000.0 * (1.0 + config.judged_margin_fraction());
    let offline = offline_criticals(&system, load, hi, 10.0);
    let dir = tempfile::tempdir().expect("tmp");
    let bag = staircase_bag(dir.path(), load, &speeds);
    let params = MonitorParams::load(
        "/rig/geared_rotor_monitor",
        &[repo_path("config/monitor.params.yaml")],
        &[],
    )
    .expect("params");
    let port = EnginePort::from_params_cold(&params).expect("port");
    let out = dir.path().join("out");
    let report = replay(
        &bag,
        &params,
        Box::new(port),
        &out,
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect("replay");
    assert_eq!(report.bag_error, None);
    // margins.csv: the last row of each hold, per order the worst level of its
    // critical-speed columns, against the offline worst level of that order.
    let csv = std::fs::read_to_string(out.join("margins.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let speed_col = header
        .iter()
        .position(|h| *h == "speed_rpm")
        .expect("speed column");
    let orders = excitation_orders(system.model());
    let judged = engine_judgements(&system, load, &speeds);
    let excited = |c: &Offline| -> Option<bool> {
        match c.drive {
            Drive::Unknown => None,
            Drive::Below => Some(false),
            // The engine's judgement, which `engine_agrees` checks against the direct
            // response.
            _ => judged
                .iter()
                .filter(|(o, k, _)| *o == c.order && (k - c.speed_rpm).abs() <= 1.0)
                .min_by(|a, b| {
                    (a.1 - c.speed_rpm)
                        .abs()
                        .total_cmp(&(b.1 - c.speed_rpm).abs())
                })
                // Beyond every window the staircase reached the engine has no pair
                // (and margins.csv no column): the margin level, OK that far away.
                .and_then(|j| j.2),
        }
    };
    let mut compared = 0;
    for &n in &speeds {
        let Some(row) = rows
            .iter()
            .rev()
            .find(|r| r[speed_col].parse::<f64>().ok() == Some(n))
        else {
            panic!("no margins row at {n} rpm");
        };
        for o in &orders {
            let levels: Vec<Option<Level>> = offline
                .iter()
                .filter(|c| c.order == o.name && c.speed_rpm <= hi)
                .map(|c| {
                    if excited(c) == Some(false) {
                        Some(Level::Ok)
                    } else {
                        expected(c, n, &config, 0.5)
                    }
                })
                .collect();
            if levels.iter().any(Option::is_none) {
                continue;
            }
            let want = levels.into_iter().flatten().max().unwrap_or(Level::Ok);
            let got = header
                .iter()
                .enumerate()
                .filter(|(_, h)| h.starts_with(&format!("{} ", o.name)) && h.ends_with(" level"))
                .filter_map(|(i, _)| row[i].parse::<u8>().ok())
                .map(Level::from_u8)
                .max()
                .unwrap_or(Level::Ok);
            assert_eq!(
                got, want,
                "replay at {n} rpm, {load} N·m: worst level of {}",
                o.name
            );
            compared += 1;
        }
    }
    assert!(compared > 300, "{compared} verdicts compared");
}

/// A bag at each of `loads` in turn: speed (10 Hz, Float64) from 0 rpm up to `top` and
/// back down to 0 in 100 rpm steps, the load sent once before each sweep.
fn up_and_down_bag(dir: &std::path::Path, loads: &[f64], top: f64) -> std::path::PathBuf {
    use geared_rotor_monitor::bag::{BagWriter, QosProfile};
    use geared_rotor_monitor::msgs::Float64;
    let out = dir.join("up_and_down");
    let mut w = BagWriter::create_dir(&out).expect("writer");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("speed topic");
    let load_topic = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)
        .expect("load topic");
    let steps = (top / 100.0).round() as i64;
    let mut t = T0;
    for &load in loads {
        w.write(load_topic, t, &Float64 { data: load })
            .expect("load");
        for k in (0..=steps).chain((0..steps).rev()) {
            t += 100 * MS;
            let data = 100.0 * k as f64;
            w.write(speed, t, &Float64 { data }).expect("speed");
        }
    }
    w.finish().expect("finish");
    out
}

/// Searches run ahead (`replay`'s default) against each search run when its sample
/// needs it, over the envelope: from 0 rpm up past the trip speed and back down to 0,
/// at four loads, on the bundled 12-node rig, the 42-node rig and a generated gearbox —
/// the same alert transitions, minimum margins, `margins.csv` and searches.
#[test]
fn searches_run_ahead_equal_inline_ones_over_the_envelope_on_three_models() {
    use geared_rotor_monitor::params::args::ParamValue;
    use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
    use geared_rotor_monitor::session::EnginePort;
    let dir = tempfile::tempdir().expect("tmp");
    let gearbox_file = dir.path().join("gearbox.yaml");
    std::fs::write(&gearbox_file, crate::gearbox::gearbox_yaml(1)).expect("gearbox.yaml");
    let models = [
        (repo_path("config/double_helical_rig.yaml"), 6000.0),
        (repo_path("config/double_helical_rig_fine.yaml"), 6000.0),
        (gearbox_file, 3600.0),
    ];
    for (i, (model, top)) in models.iter().enumerate() {
        let case = dir.path().join(format!("model{i}"));
        std::fs::create_dir_all(&case).expect("dir");
        let bag = up_and_down_bag(&case, &[0.0, 200.0, 600.0, 1000.0], *top);
        let params = MonitorParams::load(
            "/rig/geared_rotor_monitor",
            &[repo_path("config/monitor.params.yaml")],
            &[(
                "model_file".to_string(),
                ParamValue::String(model.display().to_string()),
            )],
        )
        .expect("params");
        let run = |search_ahead: bool, out: &std::path::Path| {
            let port = EnginePort::from_params_cold(&params).expect("port");
            let options = ReplayOptions {
                search_ahead,
                ..ReplayOptions::default()
            };
            replay(&bag, &params, Box::new(port), out, &options, &mut |_, _| {}).expect("replay")
        };
        let (ahead_dir, inline_dir) = (case.join("ahead"), case.join("inline"));
        let ahead = run(true, &ahead_dir);
        let inline = run(false, &inline_dir);
        let name = model.display();
        assert!(!inline.transitions.is_empty(), "{name}: alerts raised");
        assert!(
            ahead.transitions == inline.transitions,
            "{name}: transitions differ with searches run ahead"
        );
        // Debug text: an unknown severity is NaN, which equals nothing.
        assert!(
            format!("{:?}", ahead.minimum_margins) == format!("{:?}", inline.minimum_margins),
            "{name}: minimum margins differ"
        );
        let csv = |d: &std::path::Path| std::fs::read(d.join("margins.csv")).expect("csv");
        assert!(
            csv(&ahead_dir) == csv(&inline_dir),
            "{name}: margins.csv differs"
        );
        let searches = |r: &geared_rotor_monitor::session::replay::ReplayReport| {
            r.final_diagnostics
                .iter()
                .find(|(k, _)| k == "critical_searches")
                .map(|(_, v)| v.clone())
        };
        assert_eq!(
            searches(&ahead),
            Some("4".to_string()),
            "{name}: one search a load"
        );
        assert_eq!(searches(&ahead), searches(&inline), "{name}");
    }
}
