//! Monitor engine benchmarks on the paper rig (config/double_helical_rig.yaml):
//! - input-to-published-margins latency through the port (a speed sample in,
//!   `CriticalSpeedMargins` out), steady (no solve) and with a solve;
//! - the highest speed-sample rate the engine keeps up with on a run-up
//!   (21.7 rpm/s, default deadbands: solves as they come);
//! - offline replay of tests/data/runup as a multiple of real time, with the online
//!   (continuation) solver and, as the baseline in the same run, with every modal
//!   solve dense;
//! - near standstill (issue 13: once 0.3 s of critical search per sample): 600 s
//!   bags at 0 and 1 rpm, 100 Hz speed and 10 Hz load, replayed with the shipped
//!   `margins_rate_hz` (20) and with a margins message per sample (0), as a
//!   multiple of real time (target ≥ 100× with the shipped parameters), and the
//!   share of the one cold critical-speed search.
//!
//! - what the severity of each crossing costs: the online update and a load's
//!   critical-speed search, with and without it, in the same run.
//!
//! Run: `GRM_BENCH=monitor cargo bench --bench benches` (the figures print on stdout).
//! No DDS here.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::ratio;
use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::params::args::ParamValue;
use geared_rotor_monitor::params::MonitorParams;
use geared_rotor_monitor::session::replay::{replay, ReplayOptions};
use geared_rotor_monitor::session::EnginePort;
use geared_rotor_monitor::session::MonitorPort;

const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn params() -> MonitorParams {
    MonitorParams::load(
        "/geared_rotor_monitor",
        &[root().join("config/monitor.params.yaml")],
        &[("modes".into(), ParamValue::Integer(40))],
    )
    .expect("params")
}

fn warm_port() -> EnginePort {
    // A margins message for every sample (the latency is input to output; the shipped
    // 20 Hz thinning would drop most of them).
    let mut p = params();
    p.margins_rate_hz = 0.0;
    let mut port = EnginePort::from_params_cold(&p).expect("port");
    port.prewarm(&[400.0]);
    port.on_load(T0, 400.0);
    port.on_speed(T0 + 1, 3000.0);
    port
}

fn latency(c: &mut Criterion) {
    let mut port = warm_port();
    let mut k: i64 = 0;
    c.bench_function("speed sample -> margins (no solve)", |b| {
        b.iter(|| {
            k += 1;
            let out = port.on_speed(T0 + k * 20_000_000, 3000.0 + (k % 3) as f64);
            assert!(out.margins.is_some());
        })
    });
    let mut port = warm_port();
    let mut k: i64 = 0;
    c.bench_function("speed sample -> margins (with a modal solve)", |b| {
        b.iter(|| {
            k += 1;
            // 100 ms apart, 10 rpm apart: every sample solves.
            let out = port.on_speed(T0 + k * 100_000_000, 3000.0 + 10.0 * (k % 50) as f64);
            assert!(out.margins.is_some() && out.modal_state.is_some());
        })
    });
}

fn throughput_and_replay(_c: &mut Criterion) {
    // Highest input rate kept up with: a 60 s run-up at 50 Hz of stamp time,
    // fed as fast as possible; rate = samples / wall time.
    let mut port = warm_port();
    let n = 3000;
    let start = Instant::now();
    for k in 0..n {
        let t = T0 + S + k * 20_000_000;
        port.on_speed(t, 2500.0 + 21.7 * k as f64 * 0.02);
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "engine throughput on a 21.7 rpm/s run-up (deadband 5 rpm, <= 20 solves/s): {:.0} samples/s ({:.1}x the 50 Hz input)",
        n as f64 / wall,
        n as f64 / wall / 50.0
    );
    let mut port = warm_port();
    let start = Instant::now();
    let n = 20000;
    for k in 0..n {
        port.on_speed(T0 + S + k * 1_000_000, 3000.0 + (k % 5) as f64);
    }
    println!(
        "engine throughput at a steady point (no solves): {:.0} samples/s",
        n as f64 / start.elapsed().as_secs_f64()
    );

    let p = params();
    for (name, dense) in [("dense baseline", true), ("online", false)] {
        let dir = tempfile::tempdir().expect("tmp");
        let port = if dense {
            EnginePort::from_params_cold_dense(&p)
        } else {
            EnginePort::from_params_cold(&p)
        }
        .expect("port");
        let start = Instant::now();
        let r = replay(
            &root().join("tests/data/runup"),
            &p,
            Box::new(port),
            &dir.path().join("out"),
            &ReplayOptions::default(),
            &mut |_, _| {},
        )
        .expect("replay");
        let wall = start.elapsed().as_secs_f64();
        let bag_s = (r.bag_end_ns - r.bag_start_ns) as f64 * 1e-9;
        let get = |k: &str| {
            r.final_diagnostics
                .iter()
                .find(|(key, _)| key == k)
                .map(|(_, v)| v.clone())
                .unwrap_or_default()
        };
        println!(
            "replay of tests/data/runup ({name}): {bag_s:.1} s of bag in {wall:.2} s = {:.1}x real time ({} solves, {} critical-speed searches, last search {} ms)",
            bag_s / wall,
            get("solves"),
            get("critical_searches"),
            get("last_critical_search_ms")
        );
    }
}

/// A bag of `duration_s` at a constant `speed_rpm` (100 Hz) and 200 N·m (10 Hz).
fn constant_speed_bag(dir: &std::path::Path, speed_rpm: f64, duration_s: i64) -> PathBuf {
    use geared_rotor_monitor::bag::writer::BagWriter;
    use geared_rotor_monitor::bag::QosProfile;
    use geared_rotor_monitor::msgs::Float64;
    let path = dir.join(format!("constant_{speed_rpm}_rpm.mcap"));
    let mut w = BagWriter::create_file(&path).expect("bag");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("topic");
    let load = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)
        .expect("topic");
    for k in 0..=duration_s * 100 {
        let t = T0 + k * 10_000_000;
        if k % 10 == 0 {
            w.write(load, t, &Float64 { data: 200.0 }).expect("write");
        }
        w.write(speed, t, &Float64 { data: speed_rpm })
            .expect("write");
    }
    w.finish().expect("finish");
    path
}

fn near_standstill(_c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tmp");
    for speed_rpm in [0.0, 1.0] {
        let bag = constant_speed_bag(dir.path(), speed_rpm, 600);
        for rate_hz in [20.0, 0.0] {
            let p = MonitorParams::load(
                "/geared_rotor_monitor",
                &[root().join("config/monitor.params.yaml")],
                &[("margins_rate_hz".into(), ParamValue::Double(rate_hz))],
            )
            .expect("params");
            let port = EnginePort::from_params_cold(&p).expect("port");
            let out = dir.path().join(format!("out_{speed_rpm}_{rate_hz}"));
            let start = Instant::now();
            let r = replay(
                &bag,
                &p,
                Box::new(port),
                &out,
                &ReplayOptions::default(),
                &mut |_, _| {},
            )
            .expect("replay");
            let wall = start.elapsed().as_secs_f64();
            let bag_s = (r.bag_end_ns - r.bag_start_ns) as f64 * 1e-9;
            let get = |k: &str| {
                r.final_diagnostics
                    .iter()
                    .find(|(key, _)| key == k)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default()
            };
            println!(
                "replay at {speed_rpm} rpm, margins_rate_hz {rate_hz}: {bag_s:.0} s of bag in {wall:.2} s = {:.0}x real time (target >= 100x; {} critical searches, the cold one {} ms)",
                bag_s / wall,
                get("critical_searches"),
                get("last_critical_search_ms")
            );
        }
    }
}

/// What the severity of each crossing costs (issue 22 item 6), against the same engine
/// computing none, in the same run: the online update with a modal solve per sample
/// (target ≤ 0.5 ms: the severity travels with the cached critical speeds, so the two
/// should not differ) and the critical-speed search of a new load (where it is computed).
fn severity_cost(c: &mut Criterion) {
    use geared_rotor_monitor::fem::System;
    use geared_rotor_monitor::model::Model;
    use geared_rotor_monitor::monitor::analyzer::Analyzer;
    use geared_rotor_monitor::monitor::{Engine, SystemAnalyzer};
    let model = Model::from_file(&root().join("config/double_helical_rig.yaml")).expect("rig");
    let system = System::new(&model).expect("system");
    let config = params().engine_config();
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("severity_online_update");
    for (id, with) in [("without_severity", false), ("with_severity", true)] {
        let analyzer = SystemAnalyzer::new(system.clone()).with_severity(config.severity.clone());
        let analyzer = if with {
            analyzer
        } else {
            analyzer.without_severity()
        };
        let mut engine = Engine::with_analyzer(Box::new(analyzer), config.clone()).expect("engine");
        engine.on_load(T0, 400.0);
        engine.on_speed(T0 + 1, 3000.0);
        let mut k: i64 = 0;
        group.bench_function(id, |b| {
            b.iter(|| {
                k += 1;
                // 100 ms apart, 10 rpm apart: every sample solves.
                engine.on_speed(T0 + k * 100_000_000, 3000.0 + 10.0 * (k % 50) as f64);
                assert!(engine.assessment().is_some());
            })
        });
    }
    group.finish();
    medians.print_ratio(
        "severity_online_update",
        "without_severity",
        "with_severity",
        Some(0.5e6),
    );

    let mut group = c.benchmark_group("severity_critical_search");
    group.sample_size(10);
    for (id, with) in [("without_severity", false), ("with_severity", true)] {
        let analyzer = SystemAnalyzer::new(system.clone());
        let mut analyzer = if with {
            analyzer
        } else {
            analyzer.without_severity()
        };
        let orders = analyzer.orders();
        let hi = 1.1 * model.operating.trip_speed_rpm * (1.0 + config.judged_margin_fraction());
        let band = orders
            .iter()
            .map(|o| o.frequency_hz(hi))
            .fold(0.0, f64::max);
        let mut k = 0;
        group.bench_function(id, |b| {
            b.iter(|| {
                k += 1;
                // A new load each time (no cache between them).
                let search = analyzer
                    .critical_speeds(200.0 + k as f64, hi, band, &orders)
                    .expect("search");
                assert!(!search.criticals.is_empty());
            })
        });
    }
    group.finish();
    medians.print_ratio(
        "severity_critical_search",
        "without_severity",
        "with_severity",
        None,
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(5));
    targets = latency, throughput_and_replay, near_standstill, severity_cost
}
