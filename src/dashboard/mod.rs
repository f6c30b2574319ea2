//! Live dashboard: a Foxglove WebSocket server (the Foxglove SDK) beside the
//! node or `replay --live`, mirroring what the monitor publishes.
//!
//! Owns: the server (its own runtime thread, bound to 127.0.0.1 unless told
//! otherwise), one channel per output — `modal_state`, `critical_speed_margins`,
//! `critical_speed_alerts` and `/diagnostics` in CDR with their `ros2msg`
//! schemas (the bytes and schemas of the DDS topics and of our bags), and
//! `campbell`, a JSON message ([`campbell_view`]) with the current operating
//! point — and when the Campbell sweep is (re)computed: in a background thread,
//! at the first load seen and again when the load moves by more than the
//! configured step.
//!
//! Must not: decide anything the monitor decides. It is an [`OutputMirror`]:
//! it sees the session's messages after the shell's own sink, and a message
//! it cannot deliver (no client) is dropped here without touching the shell.

pub mod campbell_view;

use crate::bag::{cdr, schema};
use crate::fem::System;
use crate::model::Model;
use crate::msgs::{
    CriticalSpeedAlerts, CriticalSpeedMargins, DiagnosticArray, ModalState, RosMessage,
};
use crate::params::MonitorParams;
use crate::session::live::LiveView;
use crate::session::OutputMirror;
use campbell_view::{CampbellView, CAMPBELL_JSON_SCHEMA};
use foxglove::{PartialMetadata, RawChannel, Schema};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Relative topic of the Campbell channel (dashboard only; not a DDS topic).
pub const CAMPBELL_TOPIC: &str = "campbell";
/// Default port of the Foxglove WebSocket protocol.
pub const DEFAULT_PORT: u16 = 8765;
/// Least wall time between two Campbell messages (the operating point moves on
/// every margins message; the diagram need not).
pub const CAMPBELL_PERIOD: Duration = Duration::from_millis(500);

/// What went wrong starting the dashboard.
#[derive(Debug, thiserror::Error)]
pub enum DashboardError {
    #[error("Foxglove dashboard on {host}:{port}: {source}")]
    Server {
        host: String,
        port: u16,
        #[source]
        source: foxglove::FoxgloveError,
    },
    #[error("Foxglove dashboard channel {topic}: {why}")]
    Channel { topic: String, why: String },
    #[error("Foxglove dashboard: {0}")]
    Runtime(String),
    #[error("Foxglove dashboard: the Campbell diagram's model")]
    Model(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// The Campbell diagram of the monitor's model (`model_file`), with the
/// monitor's load deadband; `None` without a model file.
pub fn campbell_source(params: &MonitorParams) -> Result<Option<CampbellSource>, DashboardError> {
    let Some(file) = &params.model_file else {
        return Ok(None);
    };
    let model = Model::from_file(file).map_err(|e| DashboardError::Model(Box::new(e)))?;
    let system = System::new(&model).map_err(|e| DashboardError::Model(Box::new(e)))?;
    Ok(Some(CampbellSource {
        system: Arc::new(system),
        load_step_nm: params.load_deadband_nm,
    }))
}

/// Topic names the dashboard shows the outputs under (the node's resolved names,
/// or the replay's output topics).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DashboardTopics {
    pub modal_state: String,
    pub margins: String,
    pub alerts: String,
    pub diagnostics: String,
    pub campbell: String,
}

impl DashboardTopics {
    /// The outputs of a node in namespace `ns` (`""` or `/rig`), unremapped.
    pub fn in_namespace(ns: &str) -> Self {
        use crate::session::topics;
        let ns = ns.trim_end_matches('/');
        DashboardTopics {
            modal_state: format!("{ns}/{}", topics::MODAL_STATE),
            margins: format!("{ns}/{}", topics::MARGINS),
            alerts: format!("{ns}/{}", topics::ALERTS),
            diagnostics: topics::DIAGNOSTICS.to_string(),
            campbell: format!("{ns}/{CAMPBELL_TOPIC}"),
        }
    }
}

/// The Campbell diagram's inputs.
pub struct CampbellSource {
    pub system: Arc<System>,
    /// A load change beyond this recomputes the sweep, N·m.
    pub load_step_nm: f64,
}

/// How to start the dashboard.
pub struct DashboardConfig {
    /// Interface to bind (127.0.0.1 keeps it on this machine).
    pub host: String,
    /// TCP port; 0 = any free port (see [`Dashboard::port`]).
    pub port: u16,
    pub topics: DashboardTopics,
    /// `None`: no Campbell channel.
    pub campbell: Option<CampbellSource>,
}

/// A running dashboard; dropping it stops the server.
pub struct Dashboard {
    /// The channels' and the server's context: the SDK holds it weakly, and
    /// dropping it would unadvertise every channel.
    _context: Arc<foxglove::Context>,
    inner: Arc<Inner>,
    handle: Option<foxglove::WebSocketServerHandle>,
    runtime: Option<tokio::runtime::Runtime>,
    port: u16,
    host: String,
}

struct Inner {
    modal_state: Arc<RawChannel>,
    margins: Arc<RawChannel>,
    alerts: Arc<RawChannel>,
    diagnostics: Arc<RawChannel>,
    campbell: Option<(Arc<RawChannel>, CampbellSource)>,
    state: Mutex<CampbellState>,
    /// Messages that could not be encoded (never expected; counted, not fatal).
    encode_failures: std::sync::atomic::AtomicU64,
}

#[derive(Default)]
struct CampbellState {
    view: Option<Arc<CampbellView>>,
    /// Load of the sweep being computed, if one is.
    computing_for: Option<f64>,
    /// Load of the last sweep that failed: not retried within the load step.
    failed_at: Option<f64>,
    last_sent: Option<Instant>,
    /// Latest (speed rpm, load N·m, log time ns) from the margins.
    operating_point: Option<(f64, f64, i64)>,
}

impl Dashboard {
    /// Binds the server and advertises the channels.
    pub fn start(config: DashboardConfig) -> Result<Self, DashboardError> {
        let context = foxglove::Context::new();
        let ros_channel =
            |topic: &str, type_name: String| -> Result<Arc<RawChannel>, DashboardError> {
                let why = |why: String| DashboardError::Channel {
                    topic: topic.to_string(),
                    why,
                };
                let text = schema::full_schema_text(&type_name).map_err(|e| why(e.to_string()))?;
                context
                    .channel_builder(topic)
                    .message_encoding("cdr")
                    .schema(Schema::new(type_name, "ros2msg", text.into_bytes()))
                    .build_raw()
                    .map_err(|e| why(e.to_string()))
            };
        let t = &config.topics;
        let modal_state = ros_channel(&t.modal_state, ModalState::ros_type())?;
        let margins = ros_channel(&t.margins, CriticalSpeedMargins::ros_type())?;
        let alerts = ros_channel(&t.alerts, CriticalSpeedAlerts::ros_type())?;
        let diagnostics = ros_channel(&t.diagnostics, DiagnosticArray::ros_type())?;
        let campbell = match config.campbell {
            Some(source) => {
                let channel = context
                    .channel_builder(t.campbell.as_str())
                    .message_encoding("json")
                    .schema(Schema::new(
                        "geared_rotor_monitor/Campbell",
                        "jsonschema",
                        CAMPBELL_JSON_SCHEMA.as_bytes().to_vec(),
                    ))
                    .build_raw()
                    .map_err(|e| DashboardError::Channel {
                        topic: t.campbell.clone(),
                        why: e.to_string(),
                    })?;
                Some((channel, source))
            }
            None => None,
        };

        // The server runs on a runtime of its own, started from a thread of its own:
        // the node calls this inside its tokio runtime, the replay outside any.
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove-dashboard")
            .enable_all()
            .build()
            .map_err(|e| DashboardError::Runtime(e.to_string()))?;
        let server = foxglove::WebSocketServer::new()
            .name("geared_rotor_monitor")
            .bind(config.host.clone(), config.port)
            .context(&context)
            .tokio_runtime(runtime.handle());
        let rt = runtime.handle().clone();
        let handle = std::thread::spawn(move || rt.block_on(server.start()))
            .join()
            .map_err(|_| DashboardError::Runtime("the server thread panicked".into()))?
            .map_err(|source| DashboardError::Server {
                host: config.host.clone(),
                port: config.port,
                source,
            })?;
        let port = handle.port();
        Ok(Dashboard {
            _context: context,
            inner: Arc::new(Inner {
                modal_state,
                margins,
                alerts,
                diagnostics,
                campbell,
                state: Mutex::new(CampbellState::default()),
                encode_failures: Default::default(),
            }),
            handle: Some(handle),
            runtime: Some(runtime),
            port,
            host: config.host,
        })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// `ws://host:port`, what the Foxglove app opens.
    pub fn url(&self) -> String {
        format!("ws://{}:{}", self.host, self.port)
    }

    /// Connected clients.
    pub fn client_count(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// True once every channel has a subscriber.
    pub fn all_subscribed(&self) -> bool {
        let i = &self.inner;
        [&i.modal_state, &i.margins, &i.alerts, &i.diagnostics]
            .into_iter()
            .chain(i.campbell.as_ref().map(|(c, _)| c))
            .all(|c| c.has_sinks())
    }

    /// Waits until a client subscribed to every channel, or `timeout` passed;
    /// true if it did.
    pub fn wait_for_subscribers(&self, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        while !self.all_subscribed() {
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }

    /// Waits (at most `timeout`) for a Campbell sweep in progress to finish and be
    /// sent, so the last operating point of a short replay is shown.
    pub fn flush_campbell(&self, timeout: Duration) {
        let until = Instant::now() + timeout;
        while self
            .inner
            .state
            .lock()
            .is_ok_and(|s| s.computing_for.is_some())
            && Instant::now() < until
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        Inner::send_campbell(&self.inner, true);
    }

    /// Messages that failed to encode so far.
    pub fn encode_failures(&self) -> u64 {
        (self.inner.encode_failures).load(std::sync::atomic::Ordering::Relaxed)
    }
}

impl Drop for Dashboard {
    fn drop(&mut self) {
        if let (Some(handle), Some(runtime)) = (self.handle.take(), self.runtime.as_ref()) {
            let shutdown = handle.stop();
            let rt = runtime.handle().clone();
            // Joined on a plain thread for the same reason as at start.
            let _ = std::thread::spawn(move || {
                rt.block_on(async {
                    let _ = tokio::time::timeout(Duration::from_secs(2), shutdown.wait()).await;
                })
            })
            .join();
        }
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }
}

impl Inner {
    fn log<M: RosMessage>(&self, channel: &RawChannel, log_ns: i64, m: &M) {
        if !channel.has_sinks() {
            return;
        }
        match cdr::encode(m) {
            Ok(bytes) => channel.log_with_meta(&bytes, meta(log_ns)),
            Err(_) => {
                (self.encode_failures).fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
    }

    /// Notes the operating point; starts a sweep when none fits the load.
    fn on_margins(self: &Arc<Self>, log_ns: i64, m: &CriticalSpeedMargins) {
        let Some((_, source)) = &self.campbell else {
            return;
        };
        let start = {
            let Ok(mut s) = self.state.lock() else {
                return;
            };
            s.operating_point = Some((m.speed_rpm, m.load_nm, log_ns));
            let near = |load: f64| (load - m.load_nm).abs() <= source.load_step_nm;
            let fits = s.view.as_ref().is_some_and(|v| near(v.load_nm));
            let start = !fits
                && !s.failed_at.is_some_and(near)
                && s.computing_for.is_none()
                && m.load_nm.is_finite();
            if start {
                s.computing_for = Some(m.load_nm);
            }
            start
        };
        if start {
            let me = Arc::clone(self);
            let load = m.load_nm;
            std::thread::spawn(move || me.compute_campbell(load));
        }
        Inner::send_campbell(self, false);
    }

    fn compute_campbell(self: Arc<Self>, load_nm: f64) {
        let Some((_, source)) = &self.campbell else {
            return;
        };
        let result = CampbellView::compute(&source.system, load_nm);
        if let Ok(mut s) = self.state.lock() {
            s.computing_for = None;
            match result {
                Ok(view) => {
                    s.view = Some(Arc::new(view));
                    s.failed_at = None;
                    s.last_sent = None;
                }
                // The previous diagram (if any) stays, labelled with its own load.
                Err(e) => {
                    tracing::warn!("dashboard Campbell sweep at {load_nm} N·m failed: {e}");
                    s.failed_at = Some(load_nm);
                }
            }
        }
        Inner::send_campbell(&self, true);
    }

    /// Sends the diagram at the latest operating point, at most every
    /// [`CAMPBELL_PERIOD`] unless `now`.
    fn send_campbell(self: &Arc<Self>, now: bool) {
        let Some((channel, _)) = &self.campbell else {
            return;
        };
        let (view, (speed, load, log_ns)) = {
            let Ok(mut s) = self.state.lock() else {
                return;
            };
            let due = now || s.last_sent.is_none_or(|t| t.elapsed() >= CAMPBELL_PERIOD);
            match (&s.view, s.operating_point) {
                (Some(v), Some(op)) if due && channel.has_sinks() => {
                    let v = Arc::clone(v);
                    s.last_sent = Some(Instant::now());
                    (v, op)
                }
                _ => return,
            }
        };
        match serde_json::to_vec(&view.message(speed, load)) {
            Ok(bytes) => channel.log_with_meta(&bytes, meta(log_ns)),
            Err(_) => {
                (self.encode_failures).fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
    }
}

fn meta(log_ns: i64) -> PartialMetadata {
    PartialMetadata {
        log_time: u64::try_from(log_ns).ok(),
    }
}

impl OutputMirror for Dashboard {
    fn modal_state(&self, log_ns: i64, m: &ModalState) {
        self.inner.log(&self.inner.modal_state, log_ns, m);
    }

    fn margins(&self, log_ns: i64, m: &CriticalSpeedMargins) {
        self.inner.log(&self.inner.margins, log_ns, m);
        self.inner.on_margins(log_ns, m);
    }

    fn alerts(&self, log_ns: i64, a: &CriticalSpeedAlerts) {
        self.inner.log(&self.inner.alerts, log_ns, a);
    }

    fn diagnostics(&self, log_ns: i64, d: &DiagnosticArray) {
        self.inner.log(&self.inner.diagnostics, log_ns, d);
    }
}

/// The dashboard of `replay --live`: holds the replay until a client subscribed
/// to every channel (at most `wait`), and sends the last Campbell at the end.
pub struct ReplayDashboard {
    pub board: Dashboard,
    pub wait: Duration,
}

impl OutputMirror for ReplayDashboard {
    fn modal_state(&self, log_ns: i64, m: &ModalState) {
        self.board.modal_state(log_ns, m);
    }

    fn margins(&self, log_ns: i64, m: &CriticalSpeedMargins) {
        self.board.margins(log_ns, m);
    }

    fn alerts(&self, log_ns: i64, a: &CriticalSpeedAlerts) {
        self.board.alerts(log_ns, a);
    }

    fn diagnostics(&self, log_ns: i64, d: &DiagnosticArray) {
        self.board.diagnostics(log_ns, d);
    }
}

impl LiveView for ReplayDashboard {
    fn wait_ready(&self) {
        eprintln!(
            "replay: waiting up to {:.0} s for a Foxglove client on {} to subscribe",
            self.wait.as_secs_f64(),
            self.board.url()
        );
        if !self.board.wait_for_subscribers(self.wait) {
            eprintln!(
                "replay: not every channel has a subscriber ({} clients); replaying anyway",
                self.board.client_count()
            );
        }
    }

    fn finish(&self) {
        self.board.flush_campbell(Duration::from_secs(30));
        // The server closes when the replay returns: give the clients' send queues
        // a moment to drain first.
        std::thread::sleep(Duration::from_millis(500));
    }
}
