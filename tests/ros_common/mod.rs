//! Shared pieces of the node's end-to-end tests: a fake engine port, a node
//! started in its own thread, a loopback-only DDS test peer, and waits with
//! timeouts. Every participant here is restricted to 127.0.0.1 and each
//! test passes its own domain id.
#![allow(dead_code)]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::params::MonitorParams;
use geared_rotor_monitor::ros::player::{self, PlaySummary, PlayerOptions};
use geared_rotor_monitor::ros::{qos, run_node_until, DdsEnv, NodeError};
use geared_rotor_monitor::session::{MonitorPort, PortOutput, PortStatus};
use ros2_client::{
    MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};

/// Speed above which the fake port raises WARN, rpm.
pub const WARN_ABOVE_RPM: f64 = 3000.0;

/// Echoes inputs: every speed gives a ModalState (one mode at speed/60 Hz)
/// and margins for order "input 1x" (WARN above [`WARN_ABOVE_RPM`]); a level
/// change also gives alerts. Every load gives a ModalState with that load.
pub struct FakePort {
    speed_rpm: f64,
    load_nm: f64,
    solves: u32,
    level: u8,
    calls: Arc<AtomicU64>,
}

impl FakePort {
    pub fn new() -> FakePort {
        FakePort {
            speed_rpm: 0.0,
            load_nm: 0.0,
            solves: 0,
            level: LEVEL_OK,
            calls: Arc::new(AtomicU64::new(0)),
        }
    }

    fn modal(&mut self, stamp_ns: i64) -> ModalState {
        self.solves += 1;
        ModalState {
            header: Header {
                stamp: Time::from_nanos(stamp_ns),
                frame_id: String::new(),
            },
            speed_rpm: self.speed_rpm,
            load_nm: self.load_nm,
            mesh_stiffness_n_per_m: vec![1.0e9],
            solve_ok: true,
            solve_count: self.solves,
            modes: vec![Mode {
                index: 0,
                frequency_hz: self.speed_rpm / 60.0,
                whirl: "forward".into(),
                kind: "lateral".into(),
                ..Default::default()
            }],
        }
    }
}

impl MonitorPort for FakePort {
    fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.speed_rpm = speed_rpm;
        let level = if speed_rpm > WARN_ABOVE_RPM {
            LEVEL_WARN
        } else {
            LEVEL_OK
        };
        let header = Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        };
        let margins = CriticalSpeedMargins {
            header: header.clone(),
            speed_rpm,
            load_nm: self.load_nm,
            worst_level: level,
            margins: vec![CriticalSpeedMargin {
                order: "input 1x".into(),
                excitation_frequency_hz: speed_rpm / 60.0,
                mode_index: 0,
                mode_frequency_hz: 50.0,
                frequency_separation_percent: 10.0,
                critical_speed_rpm: 3300.0,
                speed_margin_percent: (3300.0 - speed_rpm) / speed_rpm * 100.0,
                required_margin_percent: 8.0,
                has_critical_speed: true,
                level,
                ..Default::default()
            }],
            ..Default::default()
        };
        let alerts = (level != self.level).then(|| CriticalSpeedAlerts {
            header,
            worst_level: level,
            alerts: vec![CriticalSpeedAlert {
                order: "input 1x".into(),
                mode_index: 0,
                level,
                previous_level: self.level,
                changed: true,
                speed_rpm,
                critical_speed_rpm: 3300.0,
                message: format!("speed {speed_rpm:.0} rpm"),
                ..Default::default()
            }],
        });
        self.level = level;
        PortOutput {
            modal_state: Some(self.modal(stamp_ns)),
            margins: Some(margins),
            alerts,
        }
    }

    fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> PortOutput {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.load_nm = load_nm;
        PortOutput {
            modal_state: Some(self.modal(stamp_ns)),
            ..Default::default()
        }
    }

    fn on_tick(&mut self, _now_ns: i64) -> PortOutput {
        PortOutput::default()
    }

    fn diagnostics(&self) -> PortStatus {
        PortStatus {
            values: vec![(
                "fake_calls".into(),
                self.calls.load(Ordering::Relaxed).to_string(),
            )],
            problems: Vec::new(),
        }
    }
}

/// A node running `run_node_until` in its own thread and runtime.
pub struct RunningNode {
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<Result<(), NodeError>>>,
}

pub fn start_node(domain_id: u16, argv: &[&str]) -> RunningNode {
    start_node_with(domain_id, argv, |_params| {
        Ok(Box::new(FakePort::new()) as Box<dyn MonitorPort>)
    })
}

/// [`start_node`] with the port `make_port` builds from the node's parameters
/// (the real engine, say).
pub fn start_node_with(
    domain_id: u16,
    argv: &[&str],
    make_port: impl FnOnce(&MonitorParams) -> anyhow::Result<Box<dyn MonitorPort>> + Send + 'static,
) -> RunningNode {
    let argv: Vec<String> = argv.iter().map(|s| s.to_string()).collect();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(run_node_until(
            &argv,
            DdsEnv::localhost(domain_id),
            make_port,
            async {
                let _ = rx.await;
            },
        ))
    });
    RunningNode {
        stop: Some(tx),
        thread: Some(thread),
    }
}

impl RunningNode {
    /// Asks the node to stop; returns its result and how long it took.
    pub fn stop(mut self) -> (Result<(), NodeError>, Duration) {
        let start = Instant::now();
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        let thread = self.thread.take().expect("thread");
        while !thread.is_finished() {
            assert!(
                start.elapsed() < Duration::from_secs(5),
                "node did not stop within 5 s"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let result = thread.join().expect("node thread panicked");
        (result, start.elapsed())
    }

    /// True while the node thread runs.
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for RunningNode {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

/// Plays `bag` over loopback DDS on `domain_id` with `options` in a thread of its own.
pub fn play_bag(
    domain_id: u16,
    bag: &std::path::Path,
    options: PlayerOptions,
) -> JoinHandle<PlaySummary> {
    let bag = bag.to_path_buf();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(player::play(
            &bag,
            DdsEnv::localhost(domain_id),
            &options,
            std::future::pending(),
        ))
        .expect("play")
    })
}

/// A loopback-only ros2-client participant acting as the rig and the dashboard.
pub struct Peer {
    pub node: ros2_client::Node,
    _context: ros2_client::Context,
}

impl Peer {
    pub fn new(domain_id: u16, name: &str) -> Peer {
        let context =
            geared_rotor_monitor::ros::context::create_context(DdsEnv::localhost(domain_id))
                .expect("peer context");
        let node = context
            .new_node(
                NodeName::new("/", name).expect("name"),
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .expect("peer node");
        Peer {
            node,
            _context: context,
        }
    }

    fn topic<M: RosMessage>(&mut self, name: &str, qos: &QosProfile) -> rustdds::Topic {
        self.node
            .create_topic(
                &Name::parse(name).expect("topic name"),
                MessageTypeName::new(M::PACKAGE, M::NAME),
                qos,
            )
            .expect("topic")
    }

    pub fn publisher<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> Publisher<M> {
        let topic = self.topic::<M>(name, &qos);
        self.node
            .create_publisher(&topic, Some(qos))
            .expect("publisher")
    }

    /// A publisher of raw CDR bodies on a topic of type `M`.
    pub fn raw_publisher<M: RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Publisher<RawCdr> {
        let topic = self.topic::<M>(name, &qos);
        self.node
            .create_publisher(&topic, Some(qos))
            .expect("raw publisher")
    }

    pub fn subscription<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> Subscription<M> {
        let topic = self.topic::<M>(name, &qos);
        self.node
            .create_subscription(&topic, Some(qos))
            .expect("subscription")
    }
}

/// Bytes sent as they are (serialized as a tuple: no length prefix).
pub struct RawCdr(pub Vec<u8>);

impl serde::Serialize for RawCdr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(self.0.len())?;
        for b in &self.0 {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

/// Reliable, volatile, keep last 10: what the peer publishes inputs with.
pub fn reliable() -> QosProfile {
    qos::reliable()
}

/// Calls `step` every `period` until it returns `Some`, failing after `timeout`.
pub fn wait_for<T>(
    what: &str,
    timeout: Duration,
    period: Duration,
    mut step: impl FnMut() -> Option<T>,
) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = step() {
            return v;
        }
        assert!(
            start.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(period);
    }
}

/// All samples waiting in `sub`.
pub fn drain<M: RosMessage>(sub: &Subscription<M>) -> Vec<M> {
    let mut out = Vec::new();
    while let Ok(Some((m, _))) = sub.take() {
        out.push(m);
    }
    out
}

/// The status named `name` in `array`.
pub fn status<'a>(array: &'a DiagnosticArray, name: &str) -> Option<&'a DiagnosticStatus> {
    array.status.iter().find(|s| s.name == name)
}

/// The value of `key` in `status`.
pub fn value<'a>(status: &'a DiagnosticStatus, key: &str) -> Option<&'a str> {
    status
        .values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.as_str())
}

/// Sends SIGTERM to `child` and waits up to 10 s for it to exit; its exit status.
pub fn stop_with_sigterm(child: &mut std::process::Child) -> std::process::ExitStatus {
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no exit within 10 s of SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
