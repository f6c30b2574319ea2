//! The monitor session: what the live node and the offline replay do alike
//! between their inputs and their outputs.
//!
//! Owns: the names and QoS of the monitor's topics ([`topics`],
//! [`OutputTopic`]), the tick period, decoding an input sample by its
//! declared type ([`InputMsg`]), the input rules ([`super::input`]) and the
//! input counters, the latest outputs and the `/diagnostics` rule
//! ([`DiagnosticsState`], [`InputWatch`]), the node-status values both shells
//! report (in one order, under one set of keys), and the log lines of alert
//! changes — all written to an [`OutputSink`]: the node's sink publishes over
//! DDS, the replay's writes a bag.
//!
//! A shell's own loop is what differs: the node receives over DDS, feeds the
//! engine thread through its queue and ticks on a timer; the replay reads a
//! bag, calls the port directly and synthesises the ticks on bag time.
//!
//! Must not: touch DDS, files or clocks; the shell passes the times in and
//! decides what a failed write means (the node counts it, the replay stops).

use super::diagnostics::{transition_lines, DiagnosticsState, InputWatch, NodeHealth};
use super::input;
use super::port::{PortOutput, PortStatus};
use crate::bag::cdr;
use crate::bag::QosProfile;
use crate::msgs::{
    CriticalSpeedAlerts, CriticalSpeedMargins, DiagnosticArray, Float64, JointState, ModalState,
    WrenchStamped, LEVEL_ERROR, LEVEL_STALE,
};
use crate::params::{LoadTopicType, MonitorParams, SpeedTopicType};

/// Period of the engine ticks (STALE, idle re-checks), ns: the node's 10 Hz timer,
/// and the grid the replay synthesises on bag time.
pub const TICK_PERIOD_NS: i64 = 100_000_000;

/// Relative topic names of the inputs and outputs (before remapping).
pub mod topics {
    /// Shaft speed input.
    pub const SHAFT_SPEED: &str = "shaft_speed";
    /// Mesh load input.
    pub const MESH_LOAD: &str = "mesh_load";
    /// `ModalState` output.
    pub const MODAL_STATE: &str = "modal_state";
    /// `CriticalSpeedMargins` output.
    pub const MARGINS: &str = "critical_speed_margins";
    /// `CriticalSpeedAlerts` output (transient-local).
    pub const ALERTS: &str = "critical_speed_alerts";
    /// `/diagnostics` (absolute).
    pub const DIAGNOSTICS: &str = "/diagnostics";
}

/// The monitor's outputs, each with its topic and QoS (the one declaration the
/// node's publishers and the replay's bag topics both take).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputTopic {
    /// `modal_state`.
    ModalState,
    /// `critical_speed_margins`.
    Margins,
    /// `critical_speed_alerts`.
    Alerts,
    /// `/diagnostics`.
    Diagnostics,
}

impl OutputTopic {
    /// Every output.
    pub const ALL: [OutputTopic; 4] = [
        OutputTopic::ModalState,
        OutputTopic::Margins,
        OutputTopic::Alerts,
        OutputTopic::Diagnostics,
    ];

    /// Topic name before remapping (relative but `/diagnostics`).
    pub fn name(self) -> &'static str {
        match self {
            OutputTopic::ModalState => topics::MODAL_STATE,
            OutputTopic::Margins => topics::MARGINS,
            OutputTopic::Alerts => topics::ALERTS,
            OutputTopic::Diagnostics => topics::DIAGNOSTICS,
        }
    }

    /// QoS: reliable and volatile, keep last 10 — but the alert state, which is
    /// transient-local keep last 1 so a late subscriber gets the current state.
    /// `/diagnostics` is what `diagnostic_updater` offers.
    pub fn qos(self) -> QosProfile {
        match self {
            OutputTopic::Alerts => QosProfile::reliable_transient_local(1),
            _ => QosProfile::reliable_volatile(10),
        }
    }
}

/// Which input a sample belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// `shaft_speed`.
    Speed,
    /// `mesh_load`.
    Load,
}

/// One input message, decoded by its declared type.
#[derive(Clone, Debug)]
pub enum InputMsg {
    /// Speed as `std_msgs/msg/Float64` in `speed_unit`.
    SpeedFloat64(Float64),
    /// Speed as the velocity of `speed_joint`.
    SpeedJoints(JointState),
    /// Load as `std_msgs/msg/Float64` in N·m.
    LoadFloat64(Float64),
    /// Load as `wrench.torque.z`.
    LoadWrench(WrenchStamped),
    /// Load as the effort of `load_joint`.
    LoadJoints(JointState),
}

impl InputMsg {
    /// The input it belongs to.
    pub fn kind(&self) -> InputKind {
        match self {
            InputMsg::SpeedFloat64(_) | InputMsg::SpeedJoints(_) => InputKind::Speed,
            _ => InputKind::Load,
        }
    }

    /// The stamp the engine will give this sample: its header stamp, or the receipt
    /// time where it has none (as [`input`] decides).
    pub fn stamp_ns(&self, receipt_ns: i64) -> i64 {
        match self {
            InputMsg::SpeedFloat64(_) | InputMsg::LoadFloat64(_) => receipt_ns,
            InputMsg::SpeedJoints(m) | InputMsg::LoadJoints(m) => {
                input::stamp_or(&m.header, receipt_ns)
            }
            InputMsg::LoadWrench(m) => input::stamp_or(&m.header, receipt_ns),
        }
    }

    /// `(stamp_ns, value)` (rpm or N·m) as the session reads it with `params`, or why
    /// it has none (a missing joint).
    pub fn sample(
        &self,
        params: &MonitorParams,
        receipt_ns: i64,
    ) -> Result<(i64, f64), input::SampleError> {
        match self {
            InputMsg::SpeedFloat64(m) => {
                Ok(input::speed_from_float64(m, params.speed_unit, receipt_ns))
            }
            InputMsg::SpeedJoints(m) => {
                input::speed_from_joint_state(m, &params.speed_joint, receipt_ns)
            }
            InputMsg::LoadFloat64(m) => Ok(input::load_from_float64(m, receipt_ns)),
            InputMsg::LoadWrench(m) => Ok(input::load_from_wrench(m, receipt_ns)),
            InputMsg::LoadJoints(m) => {
                input::load_from_joint_state(m, &params.load_joint, receipt_ns)
            }
        }
    }

    /// A recorded CDR payload of `kind`, decoded as the type `params` declares for it.
    pub fn decode_cdr(
        kind: InputKind,
        params: &MonitorParams,
        data: &[u8],
    ) -> Result<InputMsg, String> {
        let text = |e: cdr::CdrError| e.to_string();
        match kind {
            InputKind::Speed => match params.speed_topic_type {
                SpeedTopicType::Float64 => cdr::decode(data).map(InputMsg::SpeedFloat64),
                SpeedTopicType::JointState => cdr::decode(data).map(InputMsg::SpeedJoints),
            },
            InputKind::Load => match params.load_topic_type {
                LoadTopicType::Float64 => cdr::decode(data).map(InputMsg::LoadFloat64),
                LoadTopicType::WrenchStamped => cdr::decode(data).map(InputMsg::LoadWrench),
                LoadTopicType::JointState => cdr::decode(data).map(InputMsg::LoadJoints),
            },
        }
        .map_err(text)
    }
}

/// A sample for the engine: which input, its stamp, its value (rpm or N·m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Speed or load.
    pub kind: InputKind,
    /// Stamp, ns.
    pub stamp_ns: i64,
    /// rpm (speed) or N·m (load).
    pub value: f64,
}

/// Severity of a log line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Something to look at.
    Warn,
    /// Something wrong.
    Error,
}

/// Where a session's outputs go. Every message is passed at the time it belongs to
/// (`log_ns`: the node's time, or the bag time of the input or tick that made it).
pub trait OutputSink {
    /// What a failed write is.
    type Error;
    /// A `modal_state` message.
    fn modal_state(&mut self, log_ns: i64, m: &ModalState) -> Result<(), Self::Error>;
    /// A `critical_speed_margins` message.
    fn margins(&mut self, log_ns: i64, m: &CriticalSpeedMargins) -> Result<(), Self::Error>;
    /// A `critical_speed_alerts` message.
    fn alerts(&mut self, log_ns: i64, a: &CriticalSpeedAlerts) -> Result<(), Self::Error>;
    /// A `/diagnostics` array.
    fn diagnostics(&mut self, log_ns: i64, d: DiagnosticArray) -> Result<(), Self::Error>;
    /// A log line; `kind` names its family (for rate limiting).
    fn log(&mut self, severity: Severity, kind: &'static str, now_ns: i64, text: &str);
}

/// A second receiver of every output beside the shell's own sink (a live
/// dashboard). It sees what the sink sees, in the same order, and cannot fail
/// the shell: a mirror that cannot deliver drops the message itself.
pub trait OutputMirror: Send + Sync {
    /// A `modal_state` message.
    fn modal_state(&self, log_ns: i64, m: &ModalState);
    /// A `critical_speed_margins` message.
    fn margins(&self, log_ns: i64, m: &CriticalSpeedMargins);
    /// A `critical_speed_alerts` message.
    fn alerts(&self, log_ns: i64, a: &CriticalSpeedAlerts);
    /// A `/diagnostics` array.
    fn diagnostics(&self, log_ns: i64, d: &DiagnosticArray);
}

/// A shell's sink with an optional [`OutputMirror`] beside it.
pub struct Mirrored<'a, S> {
    /// The shell's own sink: its errors are the shell's.
    pub sink: S,
    /// Receives every message the sink takes.
    pub mirror: Option<&'a dyn OutputMirror>,
}

impl<S: OutputSink + ?Sized> OutputSink for &mut S {
    type Error = S::Error;

    fn modal_state(&mut self, log_ns: i64, m: &ModalState) -> Result<(), Self::Error> {
        (**self).modal_state(log_ns, m)
    }

    fn margins(&mut self, log_ns: i64, m: &CriticalSpeedMargins) -> Result<(), Self::Error> {
        (**self).margins(log_ns, m)
    }

    fn alerts(&mut self, log_ns: i64, a: &CriticalSpeedAlerts) -> Result<(), Self::Error> {
        (**self).alerts(log_ns, a)
    }

    fn diagnostics(&mut self, log_ns: i64, d: DiagnosticArray) -> Result<(), Self::Error> {
        (**self).diagnostics(log_ns, d)
    }

    fn log(&mut self, severity: Severity, kind: &'static str, now_ns: i64, text: &str) {
        (**self).log(severity, kind, now_ns, text)
    }
}

impl<S: OutputSink> OutputSink for Mirrored<'_, S> {
    type Error = S::Error;

    fn modal_state(&mut self, log_ns: i64, m: &ModalState) -> Result<(), Self::Error> {
        self.sink.modal_state(log_ns, m)?;
        if let Some(mirror) = self.mirror {
            mirror.modal_state(log_ns, m);
        }
        Ok(())
    }

    fn margins(&mut self, log_ns: i64, m: &CriticalSpeedMargins) -> Result<(), Self::Error> {
        self.sink.margins(log_ns, m)?;
        if let Some(mirror) = self.mirror {
            mirror.margins(log_ns, m);
        }
        Ok(())
    }

    fn alerts(&mut self, log_ns: i64, a: &CriticalSpeedAlerts) -> Result<(), Self::Error> {
        self.sink.alerts(log_ns, a)?;
        if let Some(mirror) = self.mirror {
            mirror.alerts(log_ns, a);
        }
        Ok(())
    }

    fn diagnostics(&mut self, log_ns: i64, d: DiagnosticArray) -> Result<(), Self::Error> {
        if let Some(mirror) = self.mirror {
            mirror.diagnostics(log_ns, &d);
        }
        self.sink.diagnostics(log_ns, d)
    }

    fn log(&mut self, severity: Severity, kind: &'static str, now_ns: i64, text: &str) {
        self.sink.log(severity, kind, now_ns, text);
    }
}

/// What only the shell knows of its own health, for the node status.
#[derive(Clone, Debug, Default)]
pub struct ShellHealth {
    /// Why the engine stopped, if it did.
    pub engine_failure: Option<String>,
    /// Samples dropped before the engine saw them (cumulative).
    pub dropped_samples: u64,
    /// The shell's own input warning (e.g. who feeds the inputs), if any.
    pub warning: Option<String>,
    /// The shell's key/values, listed after the session's and before the port's.
    pub values: Vec<(String, String)>,
}

/// Input counters both shells report under these keys.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InputCounters {
    /// Speed samples given to the engine.
    pub speed_samples: u64,
    /// Load samples given to the engine.
    pub load_samples: u64,
    /// Speed messages that did not decode.
    pub speed_decode_failures: u64,
    /// Load messages that did not decode.
    pub load_decode_failures: u64,
    /// Speed `JointState`s without the configured joint's velocity.
    pub speed_missing_joint: u64,
    /// Load `JointState`s without the configured joint's effort.
    pub load_missing_joint: u64,
}

impl InputCounters {
    /// Messages that gave no sample.
    pub fn unusable(&self) -> u64 {
        self.speed_decode_failures
            + self.load_decode_failures
            + self.speed_missing_joint
            + self.load_missing_joint
    }

    fn values(&self) -> [(&'static str, u64); 6] {
        [
            ("speed_samples", self.speed_samples),
            ("load_samples", self.load_samples),
            ("speed_decode_failures", self.speed_decode_failures),
            ("load_decode_failures", self.load_decode_failures),
            ("speed_missing_joint", self.speed_missing_joint),
            ("load_missing_joint", self.load_missing_joint),
        ]
    }
}

/// The state one shell keeps around the engine port.
#[derive(Debug)]
pub struct MonitorSession {
    params: MonitorParams,
    /// Resolved input topic names (speed, load), for messages.
    input_topics: (String, String),
    counters: InputCounters,
    /// Receipt time (ns) of the last speed / load sample taken.
    last_speed_ns: Option<i64>,
    last_load_ns: Option<i64>,
    /// Valid-speed age and the input-problem WARN window.
    watch: InputWatch,
    /// Latest outputs and the `/diagnostics` publication rule.
    diagnostics: DiagnosticsState,
    port_diagnostics: PortStatus,
    last_diagnostics_ns: Option<i64>,
}

impl MonitorSession {
    /// A session of the node `node_fqn` with `params`, reading `input_topics`
    /// (speed, load; resolved names, used in messages).
    pub fn new(
        params: &MonitorParams,
        node_fqn: &str,
        input_topics: (String, String),
    ) -> MonitorSession {
        MonitorSession {
            params: params.clone(),
            input_topics,
            counters: InputCounters::default(),
            last_speed_ns: None,
            last_load_ns: None,
            watch: InputWatch::default(),
            diagnostics: DiagnosticsState::new(node_fqn, &params.hardware_id),
            port_diagnostics: PortStatus::default(),
            last_diagnostics_ns: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &MonitorParams {
        &self.params
    }

    /// The input counters so far.
    pub fn counters(&self) -> &InputCounters {
        &self.counters
    }

    /// The port's status as last given.
    pub fn port_diagnostics(&self) -> &PortStatus {
        &self.port_diagnostics
    }

    /// Takes the port's status (after a tick).
    pub fn set_port_diagnostics(&mut self, status: PortStatus) {
        self.port_diagnostics = status;
    }

    /// One received message of `kind` (or why it did not decode), at `receipt_ns`:
    /// the sample to give the engine, or `None` (counted and logged).
    pub fn accept<S: OutputSink>(
        &mut self,
        kind: InputKind,
        msg: Result<InputMsg, String>,
        receipt_ns: i64,
        sink: &mut S,
    ) -> Option<Sample> {
        let p = &self.params;
        let (speed_topic, load_topic) = &self.input_topics;
        let decoded = match msg {
            Ok(m) => m,
            Err(e) => {
                let (counter, family, topic) = match kind {
                    InputKind::Speed => (
                        &mut self.counters.speed_decode_failures,
                        "speed_decode",
                        speed_topic,
                    ),
                    InputKind::Load => (
                        &mut self.counters.load_decode_failures,
                        "load_decode",
                        load_topic,
                    ),
                };
                *counter += 1;
                let text = format!("{topic}: cannot decode a sample: {e}");
                sink.log(Severity::Warn, family, receipt_ns, &text);
                return None;
            }
        };
        match (decoded.sample(p, receipt_ns), kind) {
            (Ok((stamp_ns, value)), InputKind::Speed) => {
                self.counters.speed_samples += 1;
                self.last_speed_ns = Some(receipt_ns);
                Some(Sample {
                    kind,
                    stamp_ns,
                    value,
                })
            }
            (Ok((stamp_ns, value)), InputKind::Load) => {
                self.counters.load_samples += 1;
                self.last_load_ns = Some(receipt_ns);
                Some(Sample {
                    kind,
                    stamp_ns,
                    value,
                })
            }
            (Err(e), InputKind::Speed) => {
                self.counters.speed_missing_joint += 1;
                let text = format!("{speed_topic}: {e}");
                sink.log(Severity::Warn, "speed_joint", receipt_ns, &text);
                None
            }
            (Err(e), InputKind::Load) => {
                self.counters.load_missing_joint += 1;
                let text = format!("{load_topic}: {e}");
                sink.log(Severity::Warn, "load_joint", receipt_ns, &text);
                None
            }
        }
    }

    /// One port output at `now_ns`: written to `sink` (alert changes to WARN, ERROR or
    /// STALE also as log lines at that severity) and kept for `/diagnostics`. True when
    /// anything was written: the shell then sends [`MonitorSession::diagnostics`] (not
    /// due), after its own bookkeeping of the writes, so a level change goes out at once.
    pub fn on_output<S: OutputSink>(
        &mut self,
        out: PortOutput,
        now_ns: i64,
        sink: &mut S,
    ) -> Result<bool, S::Error> {
        if out.is_empty() {
            return Ok(false);
        }
        if let Some(m) = out.modal_state {
            sink.modal_state(now_ns, &m)?;
            self.diagnostics.modal = Some(m);
        }
        if let Some(m) = out.margins {
            sink.margins(now_ns, &m)?;
            self.diagnostics.margins = Some(m);
        }
        if let Some(a) = out.alerts {
            for (level, text) in transition_lines(&a) {
                let (severity, family) = match level {
                    LEVEL_ERROR => (Severity::Error, "alert_error"),
                    LEVEL_STALE => (Severity::Warn, "alert_stale"),
                    _ => (Severity::Warn, "alert_warn"),
                };
                sink.log(severity, family, now_ns, &text);
            }
            sink.alerts(now_ns, &a)?;
            self.diagnostics.alerts = Some(a);
        }
        Ok(true)
    }

    /// Whether the periodic `/diagnostics` is due at `now_ns`: one
    /// `diagnostics_period_s` (at least a tick) after the last one sent.
    pub fn diagnostics_due(&self, now_ns: i64) -> bool {
        let period_ns = (self.params.diagnostics_period_s * 1e9) as i64;
        self.last_diagnostics_ns
            .is_none_or(|t| now_ns.saturating_sub(t) >= period_ns.max(TICK_PERIOD_NS))
    }

    /// The node status at `now_ns`: the session's counters, then the shell's values,
    /// then the port's.
    pub fn health(&mut self, now_ns: i64, shell: ShellHealth) -> NodeHealth {
        let mut values: Vec<(String, String)> = (self.counters.values().into_iter())
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        values.extend(shell.values);
        values.extend(self.port_diagnostics.values.iter().cloned());
        self.watch.update(now_ns, &values);
        let input_warning = match (
            self.watch.warning(now_ns, self.params.input_warn_window_s),
            shell.warning,
        ) {
            (Some(a), Some(b)) => Some(format!("{b}; {a}")),
            (a, b) => b.or(a),
        };
        let age = |t: Option<i64>| t.map(|t| now_ns.saturating_sub(t) as f64 * 1e-9);
        NodeHealth {
            engine_failure: shell.engine_failure,
            dropped_samples: shell.dropped_samples,
            speed_age_s: self.watch.valid_speed_age_s(now_ns),
            received_speed_age_s: age(self.last_speed_ns),
            load_age_s: age(self.last_load_ns),
            stale_timeout_s: self.params.stale_timeout_s,
            input_warning,
            problems: self.port_diagnostics.problems.clone(),
            values,
        }
    }

    /// `/diagnostics` at `now_ns` to `sink`: always when `due`, else only when a
    /// status's level changed since the last one sent.
    pub fn diagnostics<S: OutputSink>(
        &mut self,
        now_ns: i64,
        due: bool,
        shell: ShellHealth,
        sink: &mut S,
    ) -> Result<(), S::Error> {
        let health = self.health(now_ns, shell);
        let Some(array) = self.diagnostics.to_publish(&health, now_ns, due) else {
            return Ok(());
        };
        self.last_diagnostics_ns = Some(now_ns);
        sink.diagnostics(now_ns, array)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time};

    /// Everything a sink was given, in order.
    #[derive(Default)]
    struct Recorder {
        written: Vec<(i64, &'static str)>,
        logged: Vec<(Severity, &'static str, String)>,
        last_diagnostics: Option<DiagnosticArray>,
    }

    impl OutputSink for Recorder {
        type Error = ();
        fn modal_state(&mut self, t: i64, _: &ModalState) -> Result<(), ()> {
            self.written.push((t, "modal_state"));
            Ok(())
        }
        fn margins(&mut self, t: i64, _: &CriticalSpeedMargins) -> Result<(), ()> {
            self.written.push((t, "margins"));
            Ok(())
        }
        fn alerts(&mut self, t: i64, _: &CriticalSpeedAlerts) -> Result<(), ()> {
            self.written.push((t, "alerts"));
            Ok(())
        }
        fn diagnostics(&mut self, t: i64, d: DiagnosticArray) -> Result<(), ()> {
            self.written.push((t, "diagnostics"));
            self.last_diagnostics = Some(d);
            Ok(())
        }
        fn log(&mut self, s: Severity, kind: &'static str, _: i64, text: &str) {
            self.logged.push((s, kind, text.to_string()));
        }
    }

    fn session(params: &MonitorParams) -> MonitorSession {
        MonitorSession::new(
            params,
            "/rig/geared_rotor_monitor",
            ("/rig/shaft_speed".into(), "/rig/mesh_load".into()),
        )
    }

    fn value<'a>(d: &'a DiagnosticArray, key: &str) -> Option<&'a str> {
        (d.status.iter().flat_map(|s| s.values.iter()))
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.as_str())
    }

    #[test]
    fn samples_are_decoded_by_the_declared_type_and_failures_counted_under_the_nodes_keys() {
        let params = MonitorParams {
            speed_topic_type: SpeedTopicType::JointState,
            speed_joint: "input_shaft".into(),
            ..MonitorParams::default()
        };
        let mut s = session(&params);
        let mut sink = Recorder::default();
        let joints = JointState {
            header: Header {
                stamp: Time::from_nanos(5_000),
                frame_id: String::new(),
            },
            name: vec!["input_shaft".into()],
            position: vec![],
            velocity: vec![2.0 * std::f64::consts::PI],
            effort: vec![],
        };
        let data = cdr::encode(&joints).expect("encodes");
        let msg = InputMsg::decode_cdr(InputKind::Speed, &params, &data);
        let sample = s.accept(InputKind::Speed, msg, 9_000, &mut sink);
        let sample = sample.expect("a speed sample");
        assert_eq!(sample.stamp_ns, 5_000, "the header stamp, not the receipt");
        assert!((sample.value - 60.0).abs() < 1e-12, "1 rev/s = 60 rpm");

        let other = JointState {
            name: vec!["output_shaft".into()],
            ..joints.clone()
        };
        let msg = InputMsg::decode_cdr(
            InputKind::Speed,
            &params,
            &cdr::encode(&other).expect("encodes"),
        );
        assert_eq!(s.accept(InputKind::Speed, msg, 9_100, &mut sink), None);
        let msg = InputMsg::decode_cdr(InputKind::Speed, &params, &[1, 2, 3]);
        assert!(msg.is_err(), "a truncated payload does not decode");
        assert_eq!(s.accept(InputKind::Speed, msg, 9_200, &mut sink), None);
        assert_eq!(
            *s.counters(),
            InputCounters {
                speed_samples: 1,
                speed_missing_joint: 1,
                speed_decode_failures: 1,
                ..InputCounters::default()
            }
        );
        let kinds: Vec<&str> = sink.logged.iter().map(|(_, k, _)| *k).collect();
        assert_eq!(kinds, ["speed_joint", "speed_decode"]);
        assert!(sink.logged[0]
            .2
            .starts_with("/rig/shaft_speed: joint 'input_shaft'"));

        s.diagnostics(10_000, true, ShellHealth::default(), &mut sink)
            .expect("records");
        let d = sink.last_diagnostics.as_ref().expect("diagnostics");
        assert_eq!(value(d, "speed_samples"), Some("1"));
        assert_eq!(value(d, "speed_decode_failures"), Some("1"));
        assert_eq!(value(d, "speed_missing_joint"), Some("1"));
    }

    #[test]
    fn periodic_diagnostics_follow_the_period_and_a_level_change_goes_out_at_once() {
        let params = MonitorParams {
            diagnostics_period_s: 1.0,
            ..MonitorParams::default()
        };
        let mut s = session(&params);
        let mut sink = Recorder::default();
        assert!(s.diagnostics_due(0), "nothing sent yet");
        s.diagnostics(0, true, ShellHealth::default(), &mut sink)
            .expect("records");
        assert!(!s.diagnostics_due(999_999_999));
        assert!(s.diagnostics_due(1_000_000_000));
        // Not due and no level changed: nothing.
        s.diagnostics(500_000_000, false, ShellHealth::default(), &mut sink)
            .expect("records");
        assert_eq!(sink.written.len(), 1);
        // The engine stopping turns the node status ERROR: out at once.
        let failed = ShellHealth {
            engine_failure: Some("panicked".into()),
            ..ShellHealth::default()
        };
        s.diagnostics(600_000_000, false, failed, &mut sink)
            .expect("records");
        assert_eq!(
            sink.written,
            [(0, "diagnostics"), (600_000_000, "diagnostics")]
        );
        assert!(!s.diagnostics_due(1_000_000_000), "the period restarts");
    }

    #[test]
    fn output_qos_is_reliable_and_the_alert_state_latched() {
        for o in OutputTopic::ALL {
            let q = o.qos();
            assert_eq!(q.reliability, crate::bag::Reliability::Reliable);
            let latched = q.durability == crate::bag::Durability::TransientLocal;
            assert_eq!(latched, o == OutputTopic::Alerts, "{o:?}");
            assert_eq!(q.depth, if latched { 1 } else { 10 });
        }
    }
}
