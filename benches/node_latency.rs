//! The node end to end over DDS on loopback (domain 91, 127.0.0.1 only): a
//! peer publishes a header-stamped `JointState` speed on `/rig/shaft_speed`
//! and waits for the `critical_speed_margins` carrying that stamp.
//!
//! - `node latency/fake port`: the node with an echoing port — DDS and the
//!   node shell alone, the baseline of the same run;
//! - `node latency/engine, no solve`: the paper rig's engine, speed inside the
//!   deadband (margins from the last solve);
//! - `node latency/engine, solve per sample`: every sample 10 rpm from the
//!   last and 100 ms later (deadband and rate limit passed), so each one
//!   re-solves the modes.
//!
//! These nodes publish a margins message per sample (`margins_rate_hz:=0`).
//!
//! Then two 1 kHz runs, 5 s of samples published every millisecond: a 21.7 rpm/s
//! run-up (default deadbands: a solve every 5 rpm, at most 20 Hz by stamp) to the
//! node above, and 0 rpm (standstill, issue 13) to a node with the shipped
//! parameters (margins thinned to 20 Hz); each prints the samples sent, margins
//! received, the lag of a margins message behind its sample and the node's
//! dropped-sample counter (target at 0 rpm: nothing dropped).
//!
//! Run: `GRM_BENCH=node_latency cargo bench --bench benches`.

#[path = "../tests/ros_common/mod.rs"]
mod ros_common;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::{qos, run_node_until, DdsEnv};
use geared_rotor_monitor::session::EnginePort;
use geared_rotor_monitor::session::MonitorPort;
use ros_common::{drain, status, value, Peer};

const DOMAIN: u16 = 91;
const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs a node in its own thread until the returned sender is dropped.
fn start_node(
    fake: bool,
    margins_every_sample: bool,
) -> (
    tokio::sync::oneshot::Sender<()>,
    std::thread::JoinHandle<()>,
) {
    let argv: Vec<String> = [
        "--ros-args",
        "-r",
        "__ns:=/rig",
        "--params-file",
        &root()
            .join("config/monitor.params.yaml")
            .display()
            .to_string(),
        "-p",
        "speed_topic_type:=sensor_msgs/msg/JointState",
        "-p",
        "load_topic_type:=geometry_msgs/msg/WrenchStamped",
        "-p",
        "input_qos:=reliable",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(
        margins_every_sample
            .then(|| ["-p".to_string(), "margins_rate_hz:=0.0".to_string()])
            .into_iter()
            .flatten(),
    )
    .collect();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        let result = rt.block_on(run_node_until(
            &argv,
            DdsEnv::localhost(DOMAIN),
            move |p| {
                if fake {
                    return Ok(Box::new(ros_common::FakePort::new()) as Box<dyn MonitorPort>);
                }
                let mut port = EnginePort::from_params_cold(p)?;
                port.prewarm(&[600.0]);
                Ok(Box::new(port) as Box<dyn MonitorPort>)
            },
            async {
                let _ = rx.await;
            },
        ));
        if let Err(e) = result {
            eprintln!("node failed: {e}");
        }
    });
    (tx, thread)
}

fn joint_state(stamp_ns: i64, rpm: f64) -> JointState {
    JointState {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        name: vec!["input_shaft".into()],
        position: vec![0.0],
        velocity: vec![rpm * std::f64::consts::TAU / 60.0],
        effort: vec![0.0],
    }
}

/// Margins received, by stamp, with their arrival time.
type Arrivals = Arc<Mutex<HashMap<i64, Instant>>>;

struct Rig {
    peer: Peer,
    speed: ros2_client::Publisher<JointState>,
    load: ros2_client::Publisher<WrenchStamped>,
    arrivals: Arrivals,
    diags: ros2_client::Subscription<DiagnosticArray>,
    stop_collect: Arc<std::sync::atomic::AtomicBool>,
}

impl Rig {
    fn new() -> Rig {
        let mut peer = Peer::new(DOMAIN, "latency_rig");
        let speed = peer.publisher::<JointState>("/rig/shaft_speed", qos::reliable());
        let load = peer.publisher::<WrenchStamped>("/rig/mesh_load", qos::reliable());
        let margins = peer
            .subscription::<CriticalSpeedMargins>("/rig/critical_speed_margins", qos::outputs());
        let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
        let arrivals: Arrivals = Arc::default();
        let stop_collect = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (a, stop) = (arrivals.clone(), stop_collect.clone());
        std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let mut got = false;
                while let Ok(Some((m, _))) = margins.take() {
                    got = true;
                    if let Ok(mut map) = a.lock() {
                        map.insert(m.header.stamp.to_nanos(), Instant::now());
                    }
                }
                if !got {
                    std::thread::sleep(Duration::from_micros(50));
                }
            }
        });
        Rig {
            peer,
            speed,
            load,
            arrivals,
            diags,
            stop_collect,
        }
    }

    /// Publishes one sample and waits (≤ 5 s) for its margins; the round trip.
    fn round_trip(&self, stamp_ns: i64, rpm: f64) -> Duration {
        let sent = Instant::now();
        if self.speed.publish(joint_state(stamp_ns, rpm)).is_err() {
            return Duration::from_secs(5);
        }
        loop {
            if let Some(t) = self
                .arrivals
                .lock()
                .ok()
                .and_then(|m| m.get(&stamp_ns).copied())
            {
                return t.saturating_duration_since(sent);
            }
            if sent.elapsed() > Duration::from_secs(5) {
                return Duration::from_secs(5);
            }
            std::thread::yield_now();
        }
    }

    /// Sends the rated 600 N·m load (stamped before every speed sample) and
    /// waits until the node answers at all (discovery done).
    fn wait_ready(&self, stamp_ns: i64, rpm: f64) {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            let load = WrenchStamped {
                header: Header {
                    stamp: Time::from_nanos(T0 - S),
                    frame_id: String::new(),
                },
                wrench: Wrench {
                    force: Vector3::default(),
                    torque: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: 600.0,
                    },
                },
            };
            let _ = self.load.publish(load);
            if self.round_trip(stamp_ns, rpm) < Duration::from_secs(5) {
                return;
            }
        }
        panic!("the node never answered");
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.stop_collect
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = &self.peer;
    }
}

fn latency(c: &mut Criterion) {
    let mut group = c.benchmark_group("node latency");
    group.sample_size(200);
    group.measurement_time(Duration::from_secs(8));
    for (name, fake) in [("fake port", true), ("engine, no solve", false)] {
        let (stop, thread) = start_node(fake, true);
        let rig = Rig::new();
        let mut stamp = T0;
        rig.wait_ready(stamp, 1200.0);
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    stamp += 1_000_000;
                    // Inside the 5 rpm deadband: no solve.
                    total += rig.round_trip(stamp, 1200.0 + (stamp / 1_000_000 % 3) as f64);
                }
                total
            })
        });
        drop(rig);
        drop(stop);
        let _ = thread.join();
    }
    let (stop, thread) = start_node(false, true);
    let rig = Rig::new();
    let mut stamp = T0;
    rig.wait_ready(stamp, 1200.0);
    let mut high = false;
    group.sample_size(50);
    group.bench_function("engine, solve per sample", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                stamp += 100_000_000;
                high = !high;
                total += rig.round_trip(stamp, if high { 1210.0 } else { 1200.0 });
            }
            total
        })
    });
    group.finish();

    kilohertz(&rig, stamp + S, "run-up", |k| {
        2000.0 + 21.7 * (k as f64 * 1e-3)
    });
    drop(rig);
    drop(stop);
    let _ = thread.join();

    let (stop, thread) = start_node(false, false);
    let rig = Rig::new();
    rig.wait_ready(T0, 0.0);
    kilohertz(
        &rig,
        T0 + S,
        "standstill (0 rpm, shipped parameters)",
        |_| 0.0,
    );
    drop(rig);
    drop(stop);
    let _ = thread.join();
}

/// 5 s of samples at 1 kHz of wall time, speed `rpm_at(k)`; prints what arrived.
fn kilohertz(rig: &Rig, start_stamp: i64, label: &str, rpm_at: impl Fn(usize) -> f64) {
    let n = 5000;
    let began = Instant::now();
    let mut sent_at = Vec::with_capacity(n);
    for k in 0..n {
        let due = began + Duration::from_micros(1000 * k as u64);
        while Instant::now() < due {
            std::hint::spin_loop();
        }
        let t = start_stamp + k as i64 * 1_000_000;
        let _ = rig.speed.publish(joint_state(t, rpm_at(k)));
        sent_at.push((t, Instant::now()));
    }
    let publish_s = began.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_secs(3));
    let arrivals = rig.arrivals.lock().map(|m| m.clone()).unwrap_or_default();
    let mut lags: Vec<f64> = sent_at
        .iter()
        .filter_map(|(t, at)| {
            arrivals
                .get(t)
                .map(|r| r.saturating_duration_since(*at).as_secs_f64() * 1e3)
        })
        .collect();
    lags.sort_by(f64::total_cmp);
    let pick = |q: f64| {
        lags.get(((lags.len() as f64 - 1.0) * q) as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    let node_status = drain(&rig.diags)
        .into_iter()
        .rev()
        .find_map(|a| status(&a, "/rig/geared_rotor_monitor: node").cloned());
    let counter = |k: &str| {
        node_status
            .as_ref()
            .and_then(|s| value(s, k))
            .unwrap_or("?")
            .to_string()
    };
    println!(
        "1 kHz {label}: {n} samples in {publish_s:.2} s, margins for {} of them; lag median {:.2} ms, p99 {:.2} ms, max {:.2} ms; deepest input queue {}, dropped {}",
        lags.len(),
        pick(0.5),
        pick(0.99),
        pick(1.0),
        counter("input_queue_depth_max"),
        counter("dropped_speed_samples"),
    );
}

criterion_group!(benches, latency);
