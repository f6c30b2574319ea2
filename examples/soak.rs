//! Soak bench (issue 25): the node binary fed for a long time over loopback DDS,
//! and a campaign replay of many generated bags, each with its resident memory
//! sampled; exits non-zero when memory grows, a sample is dropped or lost, or a
//! process does not exit 0.
//!
//! 1. **Campaign**: `--bags N` small bags (1–2 s of `std_msgs/msg/Float64` speed
//!    at 100 Hz on `/rig/shaft_speed`, load at 10 Hz on `/rig/mesh_load`, each bag
//!    its own speed range and load) written with our `BagWriter` into a temporary
//!    directory, replayed as one campaign (`geared_rotor_monitor replay DIR
//!    --params config/monitor.params.yaml --out OUT/campaign`); the child's VmRSS
//!    is read every 0.25 s. Prints the peak in each quarter of the run and
//!    overall, and the wall time. Fails unless it exits 0 (every bag judged) and
//!    the last quarter's peak is within [`CAMPAIGN_MARGIN_MB`] or
//!    [`CAMPAIGN_MARGIN_FRACTION`] (whichever is larger) of the first quarter's.
//! 2. **Node**: the `geared_rotor_monitor node` binary (namespace `/soak`, the
//!    shipped parameters with `JointState` speed, `WrenchStamped` load and
//!    `input_qos:=reliable`, domain `--domain`, discovery on localhost, stderr to
//!    `OUT/node.log`) fed by a DDS peer of this process (127.0.0.1 only): speed at
//!    1 kHz in a triangle 0 → 4600 → 0 rpm (10 min, or the whole run when shorter),
//!    load 100/200/300 N·m in 20 s steps at 100 Hz, and every 30 s a burst of 50
//!    NaN, 50 negative and 50 absurd speeds in place of good ones. Every
//!    `critical_speed_margins`, `modal_state`, `critical_speed_alerts` and
//!    `/diagnostics` message is counted; every 10 s the node's VmRSS is printed
//!    and recorded in `OUT/soak_node.csv`. At the end: SIGINT, and the last node
//!    status of `/diagnostics`. Fails when a sample was dropped or lost on the way,
//!    the rejected counts differ from the bad samples sent (by kind), the node
//!    does not exit 0, its log has a WARN/ERROR line that is not an alert change
//!    the run caused, or (runs of ≥ 10 min) the RSS slope after the first 20 % of
//!    the run exceeds [`RSS_SLOPE_BOUND_MB_PER_H`].
//!
//! Run (it starts the `geared_rotor_monitor` binary of its own profile, so build
//! both; `cargo test --no-run` builds both in the dev profile, as CI does):
//!
//! ```sh
//! cargo build --bin geared_rotor_monitor --example soak
//! target/debug/examples/soak --duration 120 --bags 30    # CI's 2-minute version
//! nice -n 5 target/debug/examples/soak                   # 1 h and 1000 bags
//! ```
//!
//! Options: `--duration SECONDS` (default 3600), `--bags N` (default 1000),
//! `--domain ID` (default 93), `--out DIR` (default `target/soak`).

#[path = "../tests/ros_common/mod.rs"]
mod ros_common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use geared_rotor_monitor::bag::{BagWriter, QosProfile as BagQos};
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::qos;
use ros2_client::qos::History;
use ros_common::{status, Peer};

/// Bound on the node's RSS slope, MB per hour, applied to runs of at least
/// [`SLOPE_CHECKED_FROM_S`] (shorter runs are too noisy; the slope is printed always).
const RSS_SLOPE_BOUND_MB_PER_H: f64 = 5.0;
const SLOPE_CHECKED_FROM_S: f64 = 600.0;
/// The campaign's last-quarter peak may exceed the first quarter's by this much…
const CAMPAIGN_MARGIN_MB: f64 = 30.0;
/// …or by this fraction of it, whichever is larger.
const CAMPAIGN_MARGIN_FRACTION: f64 = 0.2;

const NS: &str = "/soak";
const NODE_STATUS: &str = "/soak/geared_rotor_monitor: node";
const S: i64 = 1_000_000_000;
const MS: i64 = 1_000_000;
/// Stamp of the first sample.
const T0: i64 = 1_750_000_000 * S;
const TOP_RPM: f64 = 4600.0;
const LOADS_NM: [f64; 3] = [100.0, 200.0, 300.0];
const LOAD_STEP_S: i64 = 20;
const BURST_EVERY_S: i64 = 30;
/// Per kind in a burst.
const BURST_EACH: i64 = 50;
/// An absurd speed: above the shipped `max_speed_rpm` (100 000).
const ABSURD_RPM: f64 = 250_000.0;

struct Options {
    duration_s: f64,
    bags: usize,
    domain: u16,
    out: PathBuf,
}

fn parse_options() -> Result<Options, String> {
    let mut o = Options {
        duration_s: 3600.0,
        bags: 1000,
        domain: 93,
        out: PathBuf::from("target/soak"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--duration" => {
                o.duration_s = value()?.parse().map_err(|e| format!("--duration: {e}"))?
            }
            "--bags" => o.bags = value()?.parse().map_err(|e| format!("--bags: {e}"))?,
            "--domain" => o.domain = value()?.parse().map_err(|e| format!("--domain: {e}"))?,
            "--out" => o.out = PathBuf::from(value()?),
            "-h" | "--help" => {
                return Err(
                    "usage: soak [--duration SECONDS] [--bags N] [--domain ID] [--out DIR]".into(),
                )
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    if o.duration_s.is_nan() || o.duration_s < 30.0 {
        return Err("--duration: at least 30 s".into());
    }
    if o.bags == 0 {
        return Err("--bags: at least 1".into());
    }
    Ok(o)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `target/<profile>/geared_rotor_monitor`, beside this example's directory.
fn binary() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/examples/soak");
    dir.join("geared_rotor_monitor")
}

/// VmRSS of process `pid`, MB.
fn rss_mb(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Least-squares slope of `(t_s, mb)`, MB per hour.
fn slope_mb_per_h(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    if points.len() < 2 {
        return f64::NAN;
    }
    let mt = points.iter().map(|p| p.0).sum::<f64>() / n;
    let mm = points.iter().map(|p| p.1).sum::<f64>() / n;
    let cov: f64 = points.iter().map(|p| (p.0 - mt) * (p.1 - mm)).sum();
    let var: f64 = points.iter().map(|p| (p.0 - mt).powi(2)).sum();
    cov / var * 3600.0
}

/// Waits up to `timeout` for `child`; `None` when it is still running.
fn wait_exit(child: &mut Child, timeout: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    loop {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        if start.elapsed() > timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(pid: u32, sig: &str) -> bool {
    Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .is_ok_and(|s| s.success())
}

fn main() -> ExitCode {
    let o = match parse_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let bin = binary();
    if !bin.exists() {
        eprintln!(
            "{} is missing: `cargo build` (same profile) first",
            bin.display()
        );
        return ExitCode::from(2);
    }
    if let Err(e) = std::fs::create_dir_all(&o.out) {
        eprintln!("{}: {e}", o.out.display());
        return ExitCode::from(2);
    }
    println!(
        "soak: {} s node run on domain {}, campaign of {} bags, output in {}",
        o.duration_s,
        o.domain,
        o.bags,
        o.out.display()
    );
    let mut failures: Vec<String> = Vec::new();
    campaign_soak(&o, &bin, &mut failures);
    node_soak(&o, &bin, &mut failures);
    if failures.is_empty() {
        println!("soak: PASS");
        ExitCode::SUCCESS
    } else {
        println!("soak: FAIL");
        for f in &failures {
            println!("  - {f}");
        }
        ExitCode::from(1)
    }
}

// ---------------------------------------------------------------- campaign

/// Bag `i`: 1 or 2 s, speed at 100 Hz sweeping a range of its own, load at 10 Hz.
fn write_bag(dir: &Path, i: usize) -> Result<(), String> {
    let mut w =
        BagWriter::create_dir(dir.join(format!("bag_{i:05}"))).map_err(|e| e.to_string())?;
    let q = [BagQos::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &q)
        .map_err(|e| e.to_string())?;
    let load = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &q)
        .map_err(|e| e.to_string())?;
    let seconds = 1 + (i % 2) as i64;
    // Start 0…4500 rpm, sweep 50…500 rpm up or down; load 100…500 N·m.
    let from = ((i * 37) % 46) as f64 * 100.0;
    let span = 50.0 + ((i * 13) % 10) as f64 * 50.0;
    let to = if i.is_multiple_of(3) {
        (from - span).max(0.0)
    } else {
        from + span
    };
    let load_nm = 100.0 + ((i * 7) % 5) as f64 * 100.0;
    let t0 = T0 + i as i64 * 10 * S;
    let n = seconds * 100;
    for k in 0..n {
        let t = t0 + k * 10 * MS;
        if k % 10 == 0 {
            w.write(load, t, &Float64 { data: load_nm })
                .map_err(|e| e.to_string())?;
        }
        let rpm = from + (to - from) * k as f64 / (n - 1) as f64;
        w.write(speed, t + MS, &Float64 { data: rpm })
            .map_err(|e| e.to_string())?;
    }
    w.finish().map_err(|e| e.to_string())?;
    Ok(())
}

fn campaign_soak(o: &Options, bin: &Path, failures: &mut Vec<String>) {
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            failures.push(format!("campaign: temp dir: {e}"));
            return;
        }
    };
    let bags = dir.path().join("bags");
    let gen = Instant::now();
    if let Err(e) = std::fs::create_dir_all(&bags) {
        failures.push(format!("campaign: {}: {e}", bags.display()));
        return;
    }
    for i in 0..o.bags {
        if let Err(e) = write_bag(&bags, i) {
            failures.push(format!("campaign: writing bag {i}: {e}"));
            return;
        }
    }
    println!(
        "campaign: {} bags written in {:.1} s",
        o.bags,
        gen.elapsed().as_secs_f64()
    );
    let out = dir.path().join("out");
    let log_path = o.out.join("campaign.log");
    let log = match std::fs::File::create(&log_path) {
        Ok(f) => f,
        Err(e) => {
            failures.push(format!("campaign: {}: {e}", log_path.display()));
            return;
        }
    };
    let err_log = log.try_clone().expect("log handle");
    let start = Instant::now();
    let mut child = match Command::new(bin)
        .arg("replay")
        .arg(&bags)
        .arg("--params")
        .arg("config/monitor.params.yaml")
        .arg("--out")
        .arg(&out)
        .current_dir(root())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(err_log))
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            failures.push(format!("campaign: cannot start {}: {e}", bin.display()));
            return;
        }
    };
    let pid = child.id();
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let status = loop {
        if let Ok(Some(s)) = child.try_wait() {
            break s;
        }
        if let Some(mb) = rss_mb(pid) {
            samples.push((start.elapsed().as_secs_f64(), mb));
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    let wall = start.elapsed().as_secs_f64();
    if let Ok(mut f) = std::fs::File::create(o.out.join("soak_campaign.csv")) {
        let _ = writeln!(f, "time_s,rss_mb");
        for (t, mb) in &samples {
            let _ = writeln!(f, "{t:.2},{mb:.2}");
        }
    }
    let quarter = |q: usize| {
        samples
            .iter()
            .filter(|(t, _)| ((t / wall * 4.0) as usize).min(3) == q)
            .map(|p| p.1)
            .fold(f64::NAN, f64::max)
    };
    let peaks: Vec<f64> = (0..4).map(quarter).collect();
    let peak = samples.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    let summary = std::fs::read_to_string(&log_path)
        .ok()
        .and_then(|l| {
            l.lines()
                .find(|l| l.starts_with("campaign of "))
                .map(str::to_string)
        })
        .unwrap_or_else(|| "no summary line".into());
    println!(
        "campaign: {} bags in {wall:.1} s, exit {:?}: {summary}",
        o.bags,
        status.code()
    );
    println!(
        "campaign: peak RSS by quarter {:.1} / {:.1} / {:.1} / {:.1} MB, overall {peak:.1} MB ({} samples at 0.25 s)",
        peaks[0],
        peaks[1],
        peaks[2],
        peaks[3],
        samples.len()
    );
    if status.code() != Some(0) {
        failures.push(format!(
            "campaign: exit {:?} (see {})",
            status.code(),
            log_path.display()
        ));
    }
    let allowed = CAMPAIGN_MARGIN_MB.max(CAMPAIGN_MARGIN_FRACTION * peaks[0]);
    let grew = peaks[3] - peaks[0];
    println!(
        "campaign: last quarter − first quarter peak {grew:+.1} MB (allowed {allowed:.1} MB: the larger of {CAMPAIGN_MARGIN_MB} MB and {:.0} %)",
        CAMPAIGN_MARGIN_FRACTION * 100.0
    );
    if grew.is_nan() || grew > allowed {
        failures.push(format!(
            "campaign: memory grew {grew:+.1} MB from the first to the last quarter (allowed {allowed:.1})"
        ));
    }
}

// ---------------------------------------------------------------- node

/// What the peer received, by topic.
#[derive(Default)]
struct Received {
    margins: AtomicU64,
    modal: AtomicU64,
    alerts: AtomicU64,
    diagnostics: AtomicU64,
    last_node_status: Mutex<Option<(Instant, DiagnosticStatus)>>,
}

impl Received {
    fn outputs(&self) -> u64 {
        self.margins.load(Ordering::Relaxed)
            + self.modal.load(Ordering::Relaxed)
            + self.alerts.load(Ordering::Relaxed)
            + self.diagnostics.load(Ordering::Relaxed)
    }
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

fn wrench(stamp_ns: i64, nm: f64) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        wrench: Wrench {
            force: Vector3::default(),
            torque: Vector3 {
                x: 0.0,
                y: 0.0,
                z: nm,
            },
        },
    }
}

/// Kind of a speed sample `ms` milliseconds into the run.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Good,
    NaN,
    Negative,
    Absurd,
}

fn kind_at(ms: i64) -> Kind {
    // A burst starts 15 s into every 30 s (away from the load steps).
    let phase = (ms + 15_000) % (BURST_EVERY_S * 1000);
    match phase {
        p if p < BURST_EACH => Kind::NaN,
        p if p < 2 * BURST_EACH => Kind::Negative,
        p if p < 3 * BURST_EACH => Kind::Absurd,
        _ => Kind::Good,
    }
}

/// Triangle 0 → TOP → 0 of period `period_ms`.
fn rpm_at(ms: i64, period_ms: i64) -> f64 {
    let x = (ms % period_ms) as f64 / period_ms as f64;
    TOP_RPM * (1.0 - (2.0 * x - 1.0).abs())
}

fn load_at(ms: i64) -> f64 {
    LOADS_NM[((ms / (LOAD_STEP_S * 1000)) as usize) % LOADS_NM.len()]
}

/// WARN/ERROR lines of the tracing format (`<time>  LEVEL target: message`).
fn level_of(line: &str) -> Option<&str> {
    let mut w = line.split_whitespace();
    let _time = w.next();
    w.next()
        .filter(|l| matches!(*l, "TRACE" | "DEBUG" | "INFO" | "WARN" | "ERROR"))
}

fn node_soak(o: &Options, bin: &Path, failures: &mut Vec<String>) {
    let log_path = o.out.join("node.log");
    let log = match std::fs::File::create(&log_path) {
        Ok(f) => f,
        Err(e) => {
            failures.push(format!("node: {}: {e}", log_path.display()));
            return;
        }
    };
    let mut node = match Command::new(bin)
        .args([
            "node",
            "--ros-args",
            "-r",
            &format!("__ns:={NS}"),
            "--params-file",
            "config/monitor.params.yaml",
            "-p",
            "speed_topic_type:=sensor_msgs/msg/JointState",
            "-p",
            "speed_joint:=input_shaft",
            "-p",
            "load_topic_type:=geometry_msgs/msg/WrenchStamped",
            "-p",
            "input_qos:=reliable",
        ])
        .current_dir(root())
        .env("ROS_DOMAIN_ID", o.domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_STATIC_PEERS")
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::from(log))
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            failures.push(format!("node: cannot start {}: {e}", bin.display()));
            return;
        }
    };
    let pid = node.id();

    let mut peer = Peer::new(o.domain, "soak_rig");
    // The rig's writers keep a second of samples, so a reader that falls behind
    // for a moment is caught up rather than skipped.
    let inputs = qos::reliable().history(History::KeepLast { depth: 1000 });
    let speed = peer.publisher::<JointState>(&format!("{NS}/shaft_speed"), inputs.clone());
    let load = peer.publisher::<WrenchStamped>(&format!("{NS}/mesh_load"), inputs);
    let margins_sub = peer.subscription::<CriticalSpeedMargins>(
        &format!("{NS}/critical_speed_margins"),
        qos::outputs(),
    );
    let modal_sub = peer.subscription::<ModalState>(&format!("{NS}/modal_state"), qos::outputs());
    let alerts_sub = peer
        .subscription::<CriticalSpeedAlerts>(&format!("{NS}/critical_speed_alerts"), qos::alerts());
    let diag_sub = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let received = Arc::new(Received::default());
    let stop = Arc::new(AtomicBool::new(false));
    let collector = {
        let (r, stop) = (received.clone(), stop.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                let mut got = false;
                while let Ok(Some(_)) = margins_sub.take() {
                    r.margins.fetch_add(1, Ordering::Relaxed);
                    got = true;
                }
                while let Ok(Some(_)) = modal_sub.take() {
                    r.modal.fetch_add(1, Ordering::Relaxed);
                    got = true;
                }
                while let Ok(Some(_)) = alerts_sub.take() {
                    r.alerts.fetch_add(1, Ordering::Relaxed);
                    got = true;
                }
                while let Ok(Some((a, _))) = diag_sub.take() {
                    r.diagnostics.fetch_add(1, Ordering::Relaxed);
                    if let Some(s) = status(&a, NODE_STATUS) {
                        if let Ok(mut last) = r.last_node_status.lock() {
                            *last = Some((Instant::now(), s.clone()));
                        }
                    }
                    got = true;
                }
                if !got {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
        })
    };

    // Ready when the node's first margins arrive: a load then standstill until then.
    let ready_by = Instant::now() + Duration::from_secs(120);
    let mut warm_stamp = T0 - 60 * S;
    let ready = loop {
        if received.margins.load(Ordering::Relaxed) > 0 {
            break true;
        }
        if Instant::now() > ready_by || node.try_wait().ok().flatten().is_some() {
            break false;
        }
        let _ = load.publish(wrench(warm_stamp, LOADS_NM[0]));
        let _ = speed.publish(joint_state(warm_stamp + MS, 0.0));
        warm_stamp += 100 * MS;
        std::thread::sleep(Duration::from_millis(100));
    };
    // What the node took of the warm-up (samples sent before discovery are lost):
    // its counters in a status of after the last warm-up sample.
    let warmed = Instant::now();
    let mut warm = (0u64, 0u64);
    while ready && warmed.elapsed() < Duration::from_secs(5) {
        let status = received
            .last_node_status
            .lock()
            .ok()
            .and_then(|l| l.clone());
        if let Some((_, s)) = status.filter(|(at, _)| *at > warmed + Duration::from_millis(200)) {
            let get = |key: &str| ros_common::value(&s, key).and_then(|v| v.parse().ok());
            if let (Some(a), Some(b)) = (get("speed_samples"), get("load_samples")) {
                warm = (a, b);
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    if !ready {
        failures.push(format!("node: never answered (see {})", log_path.display()));
        stop.store(true, Ordering::Relaxed);
        let _ = signal(pid, "-INT");
        let _ = wait_exit(&mut node, Duration::from_secs(10));
        let _ = node.kill();
        return;
    }
    let startup_lines = std::fs::read_to_string(&log_path)
        .map(|l| l.lines().count())
        .unwrap_or(0);
    println!(
        "node: pid {pid} answering; {} warm-up speed and {} load samples taken; feeding {} s",
        warm.0, warm.1, o.duration_s
    );

    let duration_ms = (o.duration_s * 1000.0) as i64;
    let period_ms = duration_ms.min(600_000);
    let (mut good, mut nan, mut negative, mut absurd, mut loads) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut publish_errors = 0u64;
    let mut csv = std::fs::File::create(o.out.join("soak_node.csv")).ok();
    if let Some(f) = csv.as_mut() {
        let _ = writeln!(
            f,
            "time_s,rss_mb,speed_sent,bad_sent,load_sent,margins,modal_state,alerts,diagnostics"
        );
    }
    let mut rss: Vec<(f64, f64)> = Vec::new();
    let began = Instant::now();
    let mut k: i64 = 0;
    let mut next_sample_s = 0.0;
    while k < duration_ms {
        let now_ms = began.elapsed().as_millis() as i64;
        // Every sample due by now (a late wake-up sends the backlog at once).
        while k <= now_ms && k < duration_ms {
            let stamp = T0 + k * MS;
            if k % 10 == 0 {
                loads += 1;
                if load.publish(wrench(stamp, load_at(k))).is_err() {
                    publish_errors += 1;
                }
            }
            let rpm = match kind_at(k) {
                Kind::Good => {
                    good += 1;
                    rpm_at(k, period_ms)
                }
                Kind::NaN => {
                    nan += 1;
                    f64::NAN
                }
                Kind::Negative => {
                    negative += 1;
                    -100.0 - rpm_at(k, period_ms)
                }
                Kind::Absurd => {
                    absurd += 1;
                    ABSURD_RPM
                }
            };
            if speed.publish(joint_state(stamp, rpm)).is_err() {
                publish_errors += 1;
            }
            k += 1;
        }
        let t = began.elapsed().as_secs_f64();
        if t >= next_sample_s {
            next_sample_s += 10.0;
            let mb = rss_mb(pid).unwrap_or(f64::NAN);
            rss.push((t, mb));
            let r = &received;
            let line = (
                r.margins.load(Ordering::Relaxed),
                r.modal.load(Ordering::Relaxed),
                r.alerts.load(Ordering::Relaxed),
                r.diagnostics.load(Ordering::Relaxed),
            );
            let sent = good + nan + negative + absurd;
            println!(
                "node: t {t:7.1} s  RSS {mb:6.1} MB  speed sent {sent}  load sent {loads}  outputs received {} (margins {}, modal {}, alerts {}, diagnostics {})",
                r.outputs(),
                line.0,
                line.1,
                line.2,
                line.3
            );
            if let Some(f) = csv.as_mut() {
                let _ = writeln!(
                    f,
                    "{t:.1},{mb:.2},{sent},{},{loads},{},{},{},{}",
                    nan + negative + absurd,
                    line.0,
                    line.1,
                    line.2,
                    line.3
                );
            }
            if node.try_wait().ok().flatten().is_some() {
                break;
            }
        }
        std::thread::sleep(Duration::from_micros(900));
    }
    let fed_s = began.elapsed().as_secs_f64();
    let sent = good + nan + negative + absurd;
    let bad = nan + negative + absurd;

    // Let the outputs drain and a /diagnostics go out after the last sample.
    let stopped = Instant::now();
    std::thread::sleep(Duration::from_millis(2500));
    let final_rss = rss_mb(pid).unwrap_or(f64::NAN);
    rss.push((began.elapsed().as_secs_f64(), final_rss));
    let last_status = received
        .last_node_status
        .lock()
        .ok()
        .and_then(|l| l.clone())
        .filter(|(at, _)| *at > stopped);

    let shutdown_from = std::fs::read_to_string(&log_path)
        .map(|l| l.lines().count())
        .unwrap_or(0);
    let signalled = signal(pid, "-INT");
    let exit = wait_exit(&mut node, Duration::from_secs(10));
    stop.store(true, Ordering::Relaxed);
    let _ = collector.join();
    if exit.is_none() {
        let _ = node.kill();
        let _ = node.wait();
    }
    let exit_code = exit.and_then(|s| s.code());

    // ---- figures
    let r = &received;
    let first = rss.first().map_or(f64::NAN, |p| p.1);
    let last = rss.last().map_or(f64::NAN, |p| p.1);
    let max = rss.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    let steady: Vec<(f64, f64)> = rss
        .iter()
        .copied()
        .filter(|(t, mb)| *t >= 0.2 * fed_s && mb.is_finite())
        .collect();
    let slope = slope_mb_per_h(&steady);
    println!("node: fed {fed_s:.1} s; {sent} speed samples sent ({good} good, {nan} NaN, {negative} negative, {absurd} absurd), {loads} loads, {publish_errors} publish errors");
    println!(
        "node: RSS first {first:.1} MB, last {last:.1} MB, max {max:.1} MB; slope {slope:+.2} MB/h over {} samples after the first 20 % (bound {RSS_SLOPE_BOUND_MB_PER_H} MB/h, {})",
        steady.len(),
        if o.duration_s >= SLOPE_CHECKED_FROM_S {
            "applied"
        } else {
            "not applied below 10 min"
        }
    );
    println!(
        "node: received margins {}, modal_state {}, alerts {}, diagnostics {}",
        r.margins.load(Ordering::Relaxed),
        r.modal.load(Ordering::Relaxed),
        r.alerts.load(Ordering::Relaxed),
        r.diagnostics.load(Ordering::Relaxed)
    );
    if o.duration_s >= SLOPE_CHECKED_FROM_S && (slope.is_nan() || slope > RSS_SLOPE_BOUND_MB_PER_H)
    {
        failures.push(format!(
            "node: RSS slope {slope:+.2} MB/h above {RSS_SLOPE_BOUND_MB_PER_H} MB/h"
        ));
    }
    if publish_errors > 0 {
        failures.push(format!("node: {publish_errors} publish errors in the peer"));
    }

    match last_status {
        None => failures.push("node: no /diagnostics node status after the last sample".into()),
        Some((_, s)) => {
            let get = |key: &str| -> u64 {
                ros_common::value(&s, key)
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(u64::MAX)
            };
            let dropped = get("dropped_speed_samples") + get("dropped_load_samples");
            let other = get("dropped_speed_other_source") + get("dropped_load_other_source");
            let node_speed = get("speed_samples");
            let node_load = get("load_samples");
            let rejected: Vec<(String, u64)> = s
                .values
                .iter()
                .filter(|kv| kv.key.starts_with("rejected_"))
                .map(|kv| (kv.key.clone(), kv.value.parse().unwrap_or(u64::MAX)))
                .collect();
            let rejected_total: u64 = rejected.iter().map(|p| p.1).sum();
            println!(
                "node: last node status {} \"{}\"; dropped {dropped}, from other sources {other}; speed samples taken {node_speed} of {} sent, loads {node_load} of {} sent; published margins {}, modal_state {}, alerts {}",
                s.level,
                s.message,
                sent + warm.0,
                loads + warm.1,
                get("published_margins"),
                get("published_modal_state"),
                get("published_alerts"),
            );
            println!(
                "node: rejected {rejected_total} of {bad} bad sent: {}",
                rejected
                    .iter()
                    .filter(|p| p.1 > 0)
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            if dropped != 0 {
                failures.push(format!("node: {dropped} samples dropped"));
            }
            if node_speed != sent + warm.0 || node_load != loads + warm.1 {
                failures.push(format!(
                    "node: took {node_speed} speed / {node_load} load samples of {} / {} sent (lost on the way)",
                    sent + warm.0,
                    loads + warm.1
                ));
            }
            let expect = [
                ("rejected_speed_nan", nan),
                ("rejected_speed_negative", negative),
                ("rejected_speed_absurd", absurd),
            ];
            for (key, want) in expect {
                if get(key) != want {
                    failures.push(format!("node: {key} {} ≠ {want} sent", get(key)));
                }
            }
            if rejected_total != bad {
                failures.push(format!(
                    "node: rejected {rejected_total} ≠ {bad} bad samples sent"
                ));
            }
            let published = [
                (
                    "margins",
                    get("published_margins"),
                    r.margins.load(Ordering::Relaxed),
                ),
                (
                    "modal_state",
                    get("published_modal_state"),
                    r.modal.load(Ordering::Relaxed),
                ),
                (
                    "alerts",
                    get("published_alerts"),
                    r.alerts.load(Ordering::Relaxed),
                ),
            ];
            for (topic, p, got) in published {
                if got < p {
                    failures.push(format!("node: {topic}: published {p}, received {got}"));
                }
            }
        }
    }

    // ---- exit and log
    println!(
        "node: SIGINT {}; exit code {exit_code:?}",
        if signalled { "sent" } else { "NOT sent" }
    );
    if exit_code != Some(0) {
        failures.push(format!("node: exit code {exit_code:?} after SIGINT"));
    }
    let text = std::fs::read_to_string(&log_path).unwrap_or_default();
    let mut by_level: std::collections::BTreeMap<&str, u64> = Default::default();
    let mut alert_lines = 0u64;
    let mut loud: Vec<&str> = Vec::new();
    let mut loud_at_shutdown = 0u64;
    for (i, line) in text.lines().enumerate() {
        let level = level_of(line).unwrap_or("(other)");
        *by_level.entry(level).or_default() += 1;
        if i < startup_lines || !matches!(level, "WARN" | "ERROR") {
            continue;
        }
        if i < shutdown_from && is_alert_line(line) {
            alert_lines += 1;
        } else {
            if i >= shutdown_from {
                loud_at_shutdown += 1;
            }
            loud.push(line);
        }
    }
    println!(
        "node: log {} lines by level {:?}; after start-up {alert_lines} alert-change lines of the run, {} other WARN/ERROR ({loud_at_shutdown} from SIGINT on)",
        text.lines().count(),
        by_level,
        loud.len()
    );
    for l in loud.iter().take(10) {
        println!("    {l}");
    }
    if !loud.is_empty() {
        failures.push(format!(
            "node: {} WARN/ERROR lines that are not the run's alert changes (see {})",
            loud.len(),
            log_path.display()
        ));
    }
}

/// A line of an alert change (pairs to WARN, ERROR or STALE) of the run: the
/// node's `/rosout` text starts with the new level.
fn is_alert_line(line: &str) -> bool {
    ["WARN: ", "ERROR: ", "STALE: "]
        .iter()
        .any(|l| line.contains(&format!("(geared_rotor_monitor) {l}")))
}
