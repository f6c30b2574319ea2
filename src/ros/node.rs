//! The monitor node: DDS in → engine port → DDS out.
//!
//! Owns: the node's life — parse `--ros-args`, load parameters, build the
//! port, create the context (loopback-restricted per the environment) and
//! the node (rosout, declared read-only parameters, spinner on tokio),
//! subscribe `shaft_speed` and `mesh_load` (relative, after remaps) with the
//! configured type and QoS, feed the engine thread through the ordered
//! queue, publish `modal_state`, `critical_speed_margins`,
//! `critical_speed_alerts` and `/diagnostics`, tick the port at 10 Hz, and
//! stop cleanly on SIGINT/SIGTERM (or a caller's shutdown future).
//!
//! One async loop owns the subscriptions, publishers and state; only the
//! port runs elsewhere (its own thread), so a slow solve never delays
//! receiving or publishing.
//!
//! Must not: contain engine logic or block on the port.

use std::collections::{BTreeMap, VecDeque};
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::time::Duration;

use futures::{Stream, StreamExt};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, Publisher, Subscription};
use thiserror::Error;

use super::context::{create_context, ContextError, DdsEnv};
use super::log::NodeLog;
use super::param_services::ParameterServices;
use super::qos;
use super::sources::{self, Gid, InputSources, OtherType};
use super::worker::{Worker, WorkerEvent};
use crate::msgs::{
    Clock, CriticalSpeedAlerts, CriticalSpeedMargins, DiagnosticArray, Float64, JointState,
    ModalState, RosMessage, WrenchStamped,
};
use crate::params::args::{ArgsError, RosArgs};
use crate::params::{LoadTopicType, MonitorParams, ParamsError, SpeedTopicType};
use crate::session::monitor_session::{InputKind, InputMsg, Sample, Severity};
use crate::session::{
    topics, Mirrored, MonitorPort, MonitorSession, OutputMirror, OutputSink, OutputTopic,
    PortOutput, ShellHealth, TICK_PERIOD_NS,
};

/// Node name unless remapped with `-r __node:=...`.
pub use crate::params::DEFAULT_NODE_NAME;

/// Why the node could not start or stopped with an error.
#[derive(Debug, Error)]
pub enum NodeError {
    /// Bad command line (the reason is the source: `{:#}` prints it once).
    #[error("command line")]
    Args(#[from] ArgsError),
    /// Arguments outside `--ros-args`.
    #[error(
        "unexpected arguments {0:?}: the node takes only ROS arguments (put them after --ros-args)"
    )]
    UnexpectedArgs(Vec<String>),
    /// Bad node name or namespace.
    #[error("node name '{name}' in namespace '{namespace}' is not a valid ROS name: {reason}")]
    NodeName {
        /// Name.
        name: String,
        /// Namespace.
        namespace: String,
        /// Why.
        reason: String,
    },
    /// Bad parameters.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The engine factory failed.
    #[error("cannot create the monitor engine: {0}")]
    Engine(String),
    /// DDS environment or participant.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// Creating a node, topic, reader or writer failed.
    #[error("cannot create {what}: {reason}")]
    Dds {
        /// What was being created.
        what: String,
        /// ros2-client's message.
        reason: String,
    },
    /// The engine thread could not be started.
    #[error("cannot start the engine thread")]
    Thread(#[from] std::io::Error),
    /// The live dashboard the parameters ask for could not be started.
    #[error("cannot start the dashboard (dashboard_port {port}): {reason}")]
    Dashboard {
        /// The `dashboard_port` parameter.
        port: i64,
        /// Why.
        reason: String,
    },
}

fn dds_err(what: impl Into<String>) -> impl FnOnce(String) -> NodeError {
    let what = what.into();
    move |reason| NodeError::Dds { what, reason }
}

/// Runs the node until SIGINT or SIGTERM, with the DDS settings of the
/// environment. `argv` is what follows the `node` subcommand. Builds its
/// own tokio runtime; returns `Ok(())` on a signal.
pub fn run_node(
    argv: &[String],
    make_port: impl FnOnce(&MonitorParams) -> anyhow::Result<Box<dyn MonitorPort>>,
) -> anyhow::Result<()> {
    init_tracing(argv);
    let env = DdsEnv::from_env()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let result = runtime.block_on(async {
        let shutdown = shutdown_signal()?;
        run_node_until(argv, env, make_port, shutdown).await?;
        anyhow::Ok(())
    });
    runtime.shutdown_timeout(Duration::from_millis(300));
    result
}

/// A tracing subscriber, unless the program already installed one: our
/// crate and rosout lines at `--log-level` (default info), other crates
/// (RustDDS warns many times a second where loopback has no multicast flag)
/// at error; `RUST_LOG` (a `target=level` list) replaces this when set and no
/// `--log-level` is given. Colour only when stderr is a terminal.
fn init_tracing(argv: &[String]) {
    use std::io::IsTerminal;
    use tracing_subscriber::filter::Targets;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::Layer;
    let level = RosArgs::parse(argv).ok().and_then(|a| a.log_level);
    let default_filter = |level: &str| -> Targets {
        log_filter(level)
            .parse()
            .unwrap_or_else(|_| Targets::new().with_default(tracing::Level::INFO))
    };
    let filter = match (level, std::env::var("RUST_LOG")) {
        (Some(l), _) => default_filter(l.as_filter()),
        (None, Ok(text)) => {
            match text.parse::<Targets>() {
                Ok(targets) => targets,
                Err(e) => {
                    // No subscriber exists yet to log through: the one line goes to stderr.
                    eprintln!("RUST_LOG={text:?} is not a target=level list ({e}); using the default filter");
                    default_filter("info")
                }
            }
        }
        (None, Err(_)) => default_filter("info"),
    };
    let layer = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .with_filter(filter);
    let _ = tracing_subscriber::registry().with(layer).try_init();
}

/// The default `tracing` filter: `level` for our crate and `/rosout` lines, error
/// for every other crate.
pub fn log_filter(level: &str) -> String {
    // RustDDS logs an ERROR when a socket leaves its multicast group at shutdown on
    // a loopback without multicast; nothing is wrong then, so that target is off.
    format!(
        "error,rustdds::network::udp_listener=off,geared_rotor_monitor={level},ros2_client::rosout={level}"
    )
}

/// Resolves on SIGINT or SIGTERM.
fn shutdown_signal() -> std::io::Result<impl Future<Output = ()>> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut term = signal(SignalKind::terminate())?;
        let mut int = signal(SignalKind::interrupt())?;
        Ok(async move {
            tokio::select! {
                _ = term.recv() => tracing::info!("SIGTERM: shutting down"),
                _ = int.recv() => tracing::info!("SIGINT: shutting down"),
            }
        })
    }
    #[cfg(not(unix))]
    {
        Ok(async {
            let _ = tokio::signal::ctrl_c().await;
        })
    }
}

/// A decoded sample and the GID of the writer that sent it, or why it did not decode.
type InputItem = Result<(InputMsg, Gid), String>;
type InputStream = Pin<Box<dyn Stream<Item = InputItem> + Send>>;

/// Most samples taken from the inputs in one go, so a flood cannot starve the loop's
/// other work (outputs, ticks, shutdown).
const MAX_READY_BATCH: usize = 1024;

/// `first` and every sample already waiting on either input, merged by stamp. Each
/// input keeps its own order; between them the earlier stamp goes first (speed on a
/// tie). Samples that arrive together over DDS would otherwise be taken in whatever
/// order the select loop polls them, and a load overtaking an earlier speed could move
/// a solve; the offline replay takes them in bag order, which this reproduces when the
/// stamps follow the recording. A sample that failed to decode keeps its place in its
/// input's order.
fn ready_batch(
    first: (InputKind, InputItem),
    speed: &mut InputStream,
    load: &mut InputStream,
    receipt_ns: i64,
) -> Vec<(InputKind, InputItem)> {
    use futures::FutureExt;
    let mut speeds: VecDeque<(i64, InputItem)> = VecDeque::new();
    let mut loads: VecDeque<(i64, InputItem)> = VecDeque::new();
    let push = |queue: &mut VecDeque<(i64, InputItem)>, item: InputItem| {
        let key = match &item {
            Ok((m, _)) => m.stamp_ns(receipt_ns),
            Err(_) => queue.back().map_or(i64::MIN, |(k, _)| *k),
        };
        queue.push_back((key, item));
    };
    match first {
        (InputKind::Speed, item) => push(&mut speeds, item),
        (InputKind::Load, item) => push(&mut loads, item),
    }
    let mut open = (true, true);
    while (open.0 || open.1) && speeds.len() + loads.len() < MAX_READY_BATCH {
        if open.0 {
            match speed.next().now_or_never() {
                Some(Some(item)) => push(&mut speeds, item),
                _ => open.0 = false,
            }
        }
        if open.1 {
            match load.next().now_or_never() {
                Some(Some(item)) => push(&mut loads, item),
                _ => open.1 = false,
            }
        }
    }
    let mut out = Vec::with_capacity(speeds.len() + loads.len());
    loop {
        let take_speed = match (speeds.front(), loads.front()) {
            (Some((s, _)), Some((l, _))) => s <= l,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        let (source, queue) = if take_speed {
            (InputKind::Speed, &mut speeds)
        } else {
            (InputKind::Load, &mut loads)
        };
        if let Some((_, item)) = queue.pop_front() {
            out.push((source, item));
        }
    }
    out
}

/// A stream that owns its subscription.
fn input_stream<M>(sub: Subscription<M>, wrap: fn(M) -> InputMsg) -> InputStream
where
    M: RosMessage,
{
    Box::pin(futures::stream::unfold(sub, move |sub| async move {
        let item = sub
            .async_take()
            .await
            .map(|(m, info)| (wrap(m), info.publisher_gid().to_bytes16()))
            .map_err(|e| e.to_string());
        Some((item, sub))
    }))
}

type ClockStream = Pin<Box<dyn Stream<Item = i64> + Send>>;

/// With `use_sim_time`: the stamps (ns) of `rosgraph_msgs/msg/Clock` on `/clock`
/// (what `ros2 bag play --clock` and simulators publish; ros2-client's own sim
/// time listens for `builtin_interfaces/msg/Time`, which they never match).
/// Without: a stream that never yields.
fn clock_stream(
    node: &mut ros2_client::Node,
    use_sim_time: bool,
) -> Result<ClockStream, NodeError> {
    if !use_sim_time {
        return Ok(Box::pin(futures::stream::pending()));
    }
    let qos = qos::sensor_data();
    let topic = node
        .create_topic(
            &topic_name("/clock")?,
            MessageTypeName::new(Clock::PACKAGE, Clock::NAME),
            &qos,
        )
        .map_err(|e| dds_err("topic /clock")(e.to_string()))?;
    let sub = node
        .create_subscription::<Clock>(&topic, Some(qos))
        .map_err(|e| dds_err("subscription to /clock")(e.to_string()))?;
    Ok(Box::pin(futures::stream::unfold(sub, |sub| async move {
        loop {
            if let Ok((m, _)) = sub.async_take().await {
                return Some((m.clock.to_nanos(), sub));
            }
        }
    })))
}

fn topic_name(resolved: &str) -> Result<Name, NodeError> {
    Name::parse(resolved).map_err(|e| NodeError::Dds {
        what: format!("topic name '{resolved}'"),
        reason: format!("{e:?}"),
    })
}

fn subscribe<M: RosMessage>(
    node: &mut ros2_client::Node,
    name: &str,
    qos: &ros2_client::QosProfile,
    wrap: fn(M) -> InputMsg,
) -> Result<InputStream, NodeError> {
    let topic = node
        .create_topic(
            &topic_name(name)?,
            MessageTypeName::new(M::PACKAGE, M::NAME),
            qos,
        )
        .map_err(|e| NodeError::Dds {
            what: format!("topic {name}"),
            reason: e.to_string(),
        })?;
    let sub = node
        .create_subscription::<M>(&topic, Some(qos.clone()))
        .map_err(|e| NodeError::Dds {
            what: format!("subscription to {name}"),
            reason: e.to_string(),
        })?;
    Ok(input_stream(sub, wrap))
}

fn publisher<M: RosMessage>(
    node: &mut ros2_client::Node,
    name: &str,
    qos: &ros2_client::QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let topic = node
        .create_topic(
            &topic_name(name)?,
            MessageTypeName::new(M::PACKAGE, M::NAME),
            qos,
        )
        .map_err(|e| dds_err(format!("topic {name}"))(e.to_string()))?;
    node.create_publisher::<M>(&topic, Some(qos.clone()))
        .map_err(|e| dds_err(format!("publisher of {name}"))(e.to_string()))
}

/// What the node counts of its own publications.
#[derive(Debug, Default)]
struct Counters {
    published_modal_state: u64,
    published_margins: u64,
    published_alerts: u64,
    publish_failures: u64,
}

/// Who feeds the two inputs, and what discovery shows on their topics.
struct Feeds {
    speed: InputSources,
    load: InputSources,
    /// Resolved input topic names (speed, load).
    topics: (String, String),
    /// Publishers on the input topics with another type (speed, load).
    speed_other_types: Vec<OtherType>,
    load_other_types: Vec<OtherType>,
    /// Publishers on the input topics with the configured type (speed, load).
    speed_publishers: usize,
    load_publishers: usize,
    /// Node names per participant GUID prefix, from `ros_discovery_info`.
    participant_nodes: BTreeMap<[u8; 12], Vec<String>>,
}

impl Feeds {
    /// The node(s) of the participant `gid` belongs to, where discovery gave them.
    fn node_of(&self, gid: &Gid) -> Option<String> {
        let mut prefix = [0u8; 12];
        prefix.copy_from_slice(&gid[..12]);
        self.participant_nodes
            .get(&prefix)
            .filter(|n| !n.is_empty())
            .map(|n| n.join(" or "))
    }

    /// Re-reads the discovered writers of the input topics (`(gid, topic, type)`).
    fn rediscover(&mut self, writers: &[(Gid, String, String)], topics: [(&str, &str); 2]) {
        let nodes: BTreeMap<Gid, String> = writers
            .iter()
            .filter_map(|(g, _, _)| self.node_of(g).map(|n| (*g, n)))
            .collect();
        let list = || {
            writers
                .iter()
                .map(|(g, t, ty)| (*g, t.as_str(), ty.as_str()))
        };
        let count = |topic: &str, ty: &str| {
            writers
                .iter()
                .filter(|(_, t, y)| t == topic && y == ty)
                .count()
        };
        let [(speed_topic, speed_type), (load_topic, load_type)] = topics;
        self.speed_other_types = sources::other_types(list(), speed_topic, speed_type, &nodes);
        self.load_other_types = sources::other_types(list(), load_topic, load_type, &nodes);
        self.speed_publishers = count(speed_topic, speed_type);
        self.load_publishers = count(load_topic, load_type);
    }

    /// The WARN text of the feeds, if any.
    fn warning(&self, now_ns: i64) -> Option<String> {
        let topics = (self.topics.0.as_str(), self.topics.1.as_str());
        let name = |g: &Gid| self.node_of(g);
        let mut parts: Vec<String> = [
            self.speed.warning(topics.0, now_ns, &name),
            self.load.warning(topics.1, now_ns, &name),
        ]
        .into_iter()
        .flatten()
        .collect();
        for (topic, others) in [
            (topics.0, &self.speed_other_types),
            (topics.1, &self.load_other_types),
        ] {
            if !others.is_empty() {
                parts.push(format!(
                    "{topic} also has publishers of another type, never read: {}",
                    others
                        .iter()
                        .map(OtherType::text)
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }
}

struct Outputs {
    modal: Publisher<ModalState>,
    margins: Publisher<CriticalSpeedMargins>,
    alerts: Publisher<CriticalSpeedAlerts>,
    diagnostics: Publisher<DiagnosticArray>,
}

/// A message waiting for its (async) publication.
enum Outgoing {
    Modal(ModalState),
    Margins(CriticalSpeedMargins),
    Alerts(CriticalSpeedAlerts),
    Diagnostics(DiagnosticArray),
}

/// The node's [`OutputSink`]: messages wait in `pending` until the loop publishes
/// them without blocking; log lines go to `/rosout` at once (rate-limited).
struct Outbox<'a> {
    pending: &'a mut Vec<Outgoing>,
    log: &'a mut NodeLog,
}

impl OutputSink for Outbox<'_> {
    type Error = std::convert::Infallible;

    fn modal_state(&mut self, _: i64, m: &ModalState) -> Result<(), Self::Error> {
        self.pending.push(Outgoing::Modal(m.clone()));
        Ok(())
    }

    fn margins(&mut self, _: i64, m: &CriticalSpeedMargins) -> Result<(), Self::Error> {
        self.pending.push(Outgoing::Margins(m.clone()));
        Ok(())
    }

    fn alerts(&mut self, _: i64, a: &CriticalSpeedAlerts) -> Result<(), Self::Error> {
        self.pending.push(Outgoing::Alerts(a.clone()));
        Ok(())
    }

    fn diagnostics(&mut self, _: i64, d: DiagnosticArray) -> Result<(), Self::Error> {
        self.pending.push(Outgoing::Diagnostics(d));
        Ok(())
    }

    fn log(&mut self, severity: Severity, kind: &'static str, now_ns: i64, text: &str) {
        match severity {
            Severity::Error => self.log.error(kind, now_ns, text),
            Severity::Warn => self.log.warn(kind, now_ns, text),
        }
    }
}

/// Everything the loop keeps between events.
struct State {
    /// What the node shares with the replay: input rules and counters, `/diagnostics`.
    session: MonitorSession,
    counters: Counters,
    engine_failure: Option<String>,
    log: NodeLog,
    feeds: Feeds,
    /// Messages the session produced, published by [`State::flush`].
    pending: Vec<Outgoing>,
    /// The live dashboard, when `dashboard_port` asks for one.
    mirror: Option<Box<dyn OutputMirror>>,
}

impl State {
    /// The session and the node's sink, borrowed together.
    fn parts(&mut self) -> (&mut MonitorSession, Mirrored<'_, Outbox<'_>>) {
        let sink = Mirrored {
            sink: Outbox {
                pending: &mut self.pending,
                log: &mut self.log,
            },
            mirror: self.mirror.as_deref(),
        };
        (&mut self.session, sink)
    }

    /// What only the node knows of its health: the engine thread, the queue, the
    /// publications and who feeds the inputs.
    fn shell_health(&self, worker: &Worker, now_ns: i64) -> ShellHealth {
        let c = &self.counters;
        let s = worker.stats();
        let mut values: Vec<(String, String)> = [
            (
                "dropped_speed_samples",
                s.dropped_speed.load(Ordering::Relaxed),
            ),
            (
                "dropped_load_samples",
                s.dropped_load.load(Ordering::Relaxed),
            ),
            (
                "input_queue_depth_max",
                s.queue_depth_max.load(Ordering::Relaxed),
            ),
            ("port_calls", s.port_calls.load(Ordering::Relaxed)),
            ("published_modal_state", c.published_modal_state),
            ("published_margins", c.published_margins),
            ("published_alerts", c.published_alerts),
            ("publish_failures", c.publish_failures),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        let ms = |us: u64| format!("{:.3}", us as f64 / 1000.0);
        values.push((
            "port_call_last_ms".into(),
            ms(s.port_call_last_us.load(Ordering::Relaxed)),
        ));
        values.push((
            "port_call_max_ms".into(),
            ms(s.port_call_max_us.load(Ordering::Relaxed)),
        ));
        let f = &self.feeds;
        values.extend([
            (
                "speed_publishers".to_string(),
                f.speed_publishers.to_string(),
            ),
            ("load_publishers".to_string(), f.load_publishers.to_string()),
            (
                "speed_writers_feeding".to_string(),
                f.speed.feeding(now_ns).count().to_string(),
            ),
            (
                "load_writers_feeding".to_string(),
                f.load.feeding(now_ns).count().to_string(),
            ),
            (
                "dropped_speed_other_source".to_string(),
                f.speed.refused().to_string(),
            ),
            (
                "dropped_load_other_source".to_string(),
                f.load.refused().to_string(),
            ),
            (
                "speed_other_type_publishers".to_string(),
                f.speed_other_types.len().to_string(),
            ),
            (
                "load_other_type_publishers".to_string(),
                f.load_other_types.len().to_string(),
            ),
        ]);
        ShellHealth {
            engine_failure: self.engine_failure.clone(),
            dropped_samples: s.dropped_speed.load(Ordering::Relaxed)
                + s.dropped_load.load(Ordering::Relaxed),
            warning: self.feeds.warning(now_ns),
            values,
        }
    }

    /// `/diagnostics` if `always` or when any level changed.
    async fn publish_diagnostics(
        &mut self,
        out: &Outputs,
        worker: &Worker,
        now_ns: i64,
        always: bool,
    ) {
        let shell = self.shell_health(worker, now_ns);
        let (session, mut sink) = self.parts();
        let Ok(()) = session.diagnostics(now_ns, always, shell, &mut sink);
        self.flush(out, now_ns).await;
    }

    /// Publishes what the session produced, counting each publication.
    async fn flush(&mut self, pubs: &Outputs, now_ns: i64) {
        for message in std::mem::take(&mut self.pending) {
            let (topic, result) = match message {
                Outgoing::Modal(m) => (
                    OutputTopic::ModalState,
                    pubs.modal.async_publish(m).await.map_err(|e| e.to_string()),
                ),
                Outgoing::Margins(m) => (
                    OutputTopic::Margins,
                    pubs.margins
                        .async_publish(m)
                        .await
                        .map_err(|e| e.to_string()),
                ),
                Outgoing::Alerts(a) => (
                    OutputTopic::Alerts,
                    pubs.alerts
                        .async_publish(a)
                        .await
                        .map_err(|e| e.to_string()),
                ),
                Outgoing::Diagnostics(d) => (
                    OutputTopic::Diagnostics,
                    pubs.diagnostics
                        .async_publish(d)
                        .await
                        .map_err(|e| e.to_string()),
                ),
            };
            let c = &mut self.counters;
            match (result, topic) {
                (Ok(()), OutputTopic::ModalState) => c.published_modal_state += 1,
                (Ok(()), OutputTopic::Margins) => c.published_margins += 1,
                (Ok(()), OutputTopic::Alerts) => c.published_alerts += 1,
                (Ok(()), OutputTopic::Diagnostics) => {}
                (Err(why), _) => {
                    c.publish_failures += 1;
                    let text = format!("cannot publish {}: {why}", topic.name());
                    self.log.warn("publish", now_ns, &text);
                }
            }
        }
    }

    /// One sample of `kind` from the writer it names (or why it did not decode).
    fn on_input_item(&mut self, kind: InputKind, item: InputItem, now_ns: i64, worker: &Worker) {
        let msg = match item {
            Ok((msg, writer)) => {
                let (feed, topic) = match kind {
                    InputKind::Speed => (&mut self.feeds.speed, &self.feeds.topics.0),
                    InputKind::Load => (&mut self.feeds.load, &self.feeds.topics.1),
                };
                if !feed.admit(writer, now_ns) {
                    self.log.warn(
                        "other_source",
                        now_ns,
                        &format!(
                            "{topic}: more than one writer feeds it; a sample of {} not used (multiple_publishers: {})",
                            sources::gid_text(&writer),
                            self.session.params().multiple_publishers.as_str()
                        ),
                    );
                    return;
                }
                Ok(msg)
            }
            Err(e) => Err(e),
        };
        let (session, mut sink) = self.parts();
        let Some(Sample {
            kind,
            stamp_ns,
            value,
        }) = session.accept(kind, msg, now_ns, &mut sink)
        else {
            return;
        };
        match kind {
            InputKind::Speed => worker.queue().push_speed(stamp_ns, value),
            InputKind::Load => worker.queue().push_load(stamp_ns, value),
        }
    }

    /// One output of the engine thread: published, then `/diagnostics` if a level changed.
    async fn on_output(&mut self, out: PortOutput, pubs: &Outputs, worker: &Worker, now_ns: i64) {
        let (session, mut sink) = self.parts();
        let Ok(written) = session.on_output(out, now_ns, &mut sink);
        self.flush(pubs, now_ns).await;
        if written {
            self.publish_diagnostics(pubs, worker, now_ns, false).await;
        }
    }
}

/// The two input subscriptions, of the declared types and the input QoS.
fn subscribe_inputs(
    node: &mut ros2_client::Node,
    params: &MonitorParams,
    speed_topic: &str,
    load_topic: &str,
) -> Result<(InputStream, InputStream), NodeError> {
    let input_qos = qos::input(params.input_qos, params.input_qos_depth);
    let speed_stream = match params.speed_topic_type {
        SpeedTopicType::Float64 => {
            subscribe::<Float64>(node, speed_topic, &input_qos, InputMsg::SpeedFloat64)?
        }
        SpeedTopicType::JointState => {
            subscribe::<JointState>(node, speed_topic, &input_qos, InputMsg::SpeedJoints)?
        }
    };
    let load_stream = match params.load_topic_type {
        LoadTopicType::Float64 => {
            subscribe::<Float64>(node, load_topic, &input_qos, InputMsg::LoadFloat64)?
        }
        LoadTopicType::WrenchStamped => {
            subscribe::<WrenchStamped>(node, load_topic, &input_qos, InputMsg::LoadWrench)?
        }
        LoadTopicType::JointState => {
            subscribe::<JointState>(node, load_topic, &input_qos, InputMsg::LoadJoints)?
        }
    };
    Ok((speed_stream, load_stream))
}

/// The four publishers, each with its declared QoS, named by `resolve` (remaps and
/// namespace applied).
fn create_outputs(
    node: &mut ros2_client::Node,
    resolve: &dyn Fn(&str) -> String,
) -> Result<Outputs, NodeError> {
    let create = |topic: OutputTopic| (resolve(topic.name()), qos::output(topic));
    let (name, q) = create(OutputTopic::ModalState);
    let modal = publisher(node, &name, &q)?;
    let (name, q) = create(OutputTopic::Margins);
    let margins = publisher(node, &name, &q)?;
    let (name, q) = create(OutputTopic::Alerts);
    let alerts = publisher(node, &name, &q)?;
    let (name, q) = create(OutputTopic::Diagnostics);
    let diagnostics = publisher(node, &name, &q)?;
    Ok(Outputs {
        modal,
        margins,
        alerts,
        diagnostics,
    })
}

/// The live dashboard `dashboard_port` asks for (≥ 0), showing the node's
/// resolved output topics; its address goes to the log.
#[cfg(feature = "dashboard")]
fn start_dashboard(
    params: &MonitorParams,
    resolve: &dyn Fn(&str) -> String,
) -> Result<Option<Box<dyn OutputMirror>>, NodeError> {
    use crate::dashboard::{self, Dashboard, DashboardConfig, DashboardTopics};
    let Ok(port) = u16::try_from(params.dashboard_port) else {
        return Ok(None);
    };
    let failed = |reason: String| NodeError::Dashboard {
        port: params.dashboard_port,
        reason,
    };
    let topics = DashboardTopics {
        modal_state: resolve(topics::MODAL_STATE),
        margins: resolve(topics::MARGINS),
        alerts: resolve(topics::ALERTS),
        diagnostics: topics::DIAGNOSTICS.to_string(),
        campbell: resolve(dashboard::CAMPBELL_TOPIC),
    };
    let board = Dashboard::start(DashboardConfig {
        host: params.dashboard_host.clone(),
        port,
        topics,
        campbell: dashboard::campbell_source(params).map_err(|e| failed(e.to_string()))?,
    })
    .map_err(|e| failed(e.to_string()))?;
    tracing::info!("Foxglove dashboard on {}", board.url());
    Ok(Some(Box::new(board)))
}

/// Without the `dashboard` feature a requested dashboard is an error, not a silence.
#[cfg(not(feature = "dashboard"))]
fn start_dashboard(
    params: &MonitorParams,
    _: &dyn Fn(&str) -> String,
) -> Result<Option<Box<dyn OutputMirror>>, NodeError> {
    match params.dashboard_port {
        -1 => Ok(None),
        port => Err(NodeError::Dashboard {
            port,
            reason: "this build has no dashboard (cargo feature `dashboard`)".into(),
        }),
    }
}

/// Runs the node until `shutdown` resolves. `env` gives the domain and the
/// loopback restriction (tests pass their own, so parallel tests in one
/// process do not share environment variables).
pub async fn run_node_until(
    argv: &[String],
    env: DdsEnv,
    make_port: impl FnOnce(&MonitorParams) -> anyhow::Result<Box<dyn MonitorPort>>,
    shutdown: impl Future<Output = ()>,
) -> Result<(), NodeError> {
    let args = RosArgs::parse(argv)?;
    if !args.app_args.is_empty() {
        return Err(NodeError::UnexpectedArgs(args.app_args.clone()));
    }
    let (name, namespace) = args.node_identity(DEFAULT_NODE_NAME);
    let node_name = NodeName::new(&namespace, &name).map_err(|e| NodeError::NodeName {
        name: name.clone(),
        namespace: namespace.clone(),
        reason: format!("{e:?}"),
    })?;
    let node_fqn = node_name.fully_qualified_name();
    let params = MonitorParams::load(&node_fqn, &args.params_files, &args.params)?;
    let port = make_port(&params).map_err(|e| NodeError::Engine(format!("{e:#}")))?;

    let context = create_context(env)?;
    let rosout = args.rosout_logs.unwrap_or(true);
    let declared = super::params::declared_parameters(&params);
    // ros2-client's parameter services describe nothing; ours answer from the table.
    let mut options = NodeOptions::new()
        .enable_rosout(rosout)
        .start_parameter_services(false);
    for p in &declared {
        options = options.declare_parameter(&p.name, p.value.clone());
    }
    let mut node = context
        .new_node(node_name, options)
        .map_err(|e| dds_err("the node")(format!("{e:?}")))?;
    let parameter_services = ParameterServices::create(&mut node, &declared)
        .map_err(dds_err("the parameter services"))?;
    let parameter_task = tokio::spawn(parameter_services.serve());
    let spinner = node
        .spinner()
        .map_err(|e| dds_err("the spinner")(e.to_string()))?;
    let spinner_task = tokio::spawn(spinner.spin());

    let resolve = |t: &str| args.resolve_topic(t, &name, &namespace);
    let speed_topic = resolve(topics::SHAFT_SPEED);
    let load_topic = resolve(topics::MESH_LOAD);
    let (mut speed_stream, mut load_stream) =
        subscribe_inputs(&mut node, &params, &speed_topic, &load_topic)?;
    let outputs = create_outputs(&mut node, &resolve)?;

    let (events_tx, mut events) = tokio::sync::mpsc::unbounded_channel();
    let worker = Worker::spawn(port, params.input_queue_depth as usize, events_tx)?;

    let mut state = State {
        session: MonitorSession::new(
            &params,
            &node_fqn,
            (speed_topic.clone(), load_topic.clone()),
        ),
        counters: Counters::default(),
        engine_failure: None,
        log: NodeLog::new(node.logging_handle(), rosout),
        feeds: Feeds {
            speed: InputSources::new(params.multiple_publishers, params.stale_timeout_s),
            load: InputSources::new(params.multiple_publishers, params.stale_timeout_s),
            topics: (speed_topic.clone(), load_topic.clone()),
            speed_other_types: Vec::new(),
            load_other_types: Vec::new(),
            speed_publishers: 0,
            load_publishers: 0,
            participant_nodes: BTreeMap::new(),
        },
        pending: Vec::new(),
        mirror: start_dashboard(&params, &resolve)?,
    };
    // Discovery, for the node status: the writers on the input topics (types, GUIDs)
    // and which nodes each participant hosts.
    let dds_topics = (
        sources::dds_topic_name(&speed_topic),
        sources::dds_topic_name(&load_topic),
    );
    let dds_types = (
        sources::dds_type_name(params.speed_topic_type.as_str()),
        sources::dds_type_name(params.load_topic_type.as_str()),
    );
    let participant = context.domain_participant();
    let discovered = || -> Vec<(Gid, String, String)> {
        participant
            .discovered_writers()
            .into_iter()
            .map(|w| {
                let t = w.publication_topic_data;
                (
                    ros2_client::Gid::from(t.key).to_bytes16(),
                    t.topic_name,
                    t.type_name,
                )
            })
            .filter(|(_, topic, _)| *topic == dds_topics.0 || *topic == dds_topics.1)
            .collect()
    };
    let mut node_events: Pin<Box<dyn Stream<Item = ros2_client::NodeEvent> + Send>> =
        match node.status_receiver() {
            Some(r) => Box::pin(r),
            None => Box::pin(futures::stream::pending()),
        };
    state.log.info(&format!(
        "{node_fqn} on domain {} ({}): listening to speed on {} [{}] and load on {} [{}]",
        env.domain_id,
        if env.localhost_only {
            "localhost only"
        } else {
            "all interfaces"
        },
        speed_topic,
        params.speed_topic_type.as_str(),
        load_topic,
        params.load_topic_type.as_str()
    ));

    // Node time: with `use_sim_time` the last `/clock` (0 before the first), so
    // receipt stamps, ticks (STALE) and every age in /diagnostics follow it.
    let mut clock = clock_stream(&mut node, params.use_sim_time)?;
    let mut sim_now_ns: Option<i64> = params.use_sim_time.then_some(0);
    let now = |sim: Option<i64>| sim.unwrap_or_else(|| node.time_now().to_nanos());

    let mut tick = tokio::time::interval(Duration::from_nanos(TICK_PERIOD_NS as u64));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut diag_timer =
        tokio::time::interval(Duration::from_secs_f64(params.diagnostics_period_s));
    diag_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut shutdown = std::pin::pin!(shutdown);

    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(t) = clock.next() => sim_now_ns = Some(t),
            Some(item) = speed_stream.next() => {
                let now_ns = now(sim_now_ns);
                let batch = ready_batch((InputKind::Speed, item), &mut speed_stream, &mut load_stream, now_ns);
                for (source, item) in batch {
                    state.on_input_item(source, item, now_ns, &worker);
                }
            }
            Some(item) = load_stream.next() => {
                let now_ns = now(sim_now_ns);
                let batch = ready_batch((InputKind::Load, item), &mut speed_stream, &mut load_stream, now_ns);
                for (source, item) in batch {
                    state.on_input_item(source, item, now_ns, &worker);
                }
            }
            Some(event) = events.recv() => {
                let now_ns = now(sim_now_ns);
                match event {
                    WorkerEvent::Output(out) => {
                        state.on_output(*out, &outputs, &worker, now_ns).await;
                    }
                    WorkerEvent::Diagnostics(d) => state.session.set_port_diagnostics(d),
                    WorkerEvent::Failed(why) => {
                        state.log.error("engine", now_ns, &format!("monitor engine failed and was stopped: {why}"));
                        state.engine_failure = Some(why);
                        state.publish_diagnostics(&outputs, &worker, now_ns, false).await;
                    }
                }
            }
            Some(event) = node_events.next() => {
                if let ros2_client::NodeEvent::ParticipantEntities(info) = event {
                    let mut prefix = [0u8; 12];
                    prefix.copy_from_slice(&info.gid().to_bytes16()[..12]);
                    let names = info.nodes().iter().map(|n| n.fully_qualified_name()).collect();
                    state.feeds.participant_nodes.insert(prefix, names);
                }
            }
            _ = tick.tick() => {
                let now_ns = now(sim_now_ns);
                worker.queue().push_tick(now_ns);
                // Node-status level changes (e.g. input going stale).
                state.publish_diagnostics(&outputs, &worker, now_ns, false).await;
            }
            _ = diag_timer.tick() => {
                let now_ns = now(sim_now_ns);
                // Discovery changes slowly: re-read it once per diagnostics period.
                state.feeds.rediscover(
                    &discovered(),
                    [(&dds_topics.0, &dds_types.0), (&dds_topics.1, &dds_types.1)],
                );
                state.publish_diagnostics(&outputs, &worker, now_ns, true).await;
            }
        }
    }

    state.log.info(&format!("{node_fqn}: shutting down"));
    drop(speed_stream);
    drop(load_stream);
    if !worker.stop(Duration::from_millis(400)) {
        // Not a fault: the process is ending, and the search's result is not needed.
        tracing::info!("engine thread still busy at shutdown; leaving it to finish");
    }
    // Every DDS reader and writer goes before the participant: one dropped after the
    // participant's event loop has stopped makes RustDDS log "Cannot remove Writer
    // GUID … Disconnected" at ERROR. The parameter services' writers live in their
    // task, so the task is cancelled and awaited (its future dropped) first.
    drop(outputs);
    drop(state);
    parameter_task.abort();
    let _ = tokio::time::timeout(Duration::from_millis(500), parameter_task).await;
    drop(node);
    let _ = tokio::time::timeout(Duration::from_millis(300), spinner_task).await;
    drop(context);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time};

    const WRITER: Gid = [7; 16];

    #[test]
    fn the_default_log_filter_is_a_target_list_for_every_level() {
        use tracing::level_filters::LevelFilter;
        use tracing_subscriber::filter::Targets;
        for (level, ours) in [
            ("debug", LevelFilter::DEBUG),
            ("info", LevelFilter::INFO),
            ("warn", LevelFilter::WARN),
        ] {
            let targets: Targets = log_filter(level).parse().expect("log_filter parses");
            let of = |t: &str| targets.iter().find(|(name, _)| *name == t).map(|(_, l)| l);
            assert_eq!(of("geared_rotor_monitor"), Some(ours), "{level}");
            assert_eq!(of("ros2_client::rosout"), Some(ours), "{level}");
            assert_eq!(of("rustdds::network::udp_listener"), Some(LevelFilter::OFF));
            assert_eq!(targets.default_level(), Some(LevelFilter::ERROR));
        }
    }

    fn joints(stamp_ns: i64) -> InputItem {
        Ok((
            InputMsg::SpeedJoints(JointState {
                header: Header {
                    stamp: Time::from_nanos(stamp_ns),
                    frame_id: String::new(),
                },
                ..Default::default()
            }),
            WRITER,
        ))
    }

    fn wrench(stamp_ns: i64) -> InputItem {
        Ok((
            InputMsg::LoadWrench(WrenchStamped {
                header: Header {
                    stamp: Time::from_nanos(stamp_ns),
                    frame_id: String::new(),
                },
                ..Default::default()
            }),
            WRITER,
        ))
    }

    fn stream(items: Vec<InputItem>) -> InputStream {
        Box::pin(futures::stream::iter(items))
    }

    /// (source, stamp or -1 for a decode failure) of a batch.
    fn order(batch: &[(InputKind, InputItem)]) -> Vec<(InputKind, i64)> {
        batch
            .iter()
            .map(|(s, item)| (*s, item.as_ref().map_or(-1, |(m, _)| m.stamp_ns(0))))
            .collect()
    }

    #[test]
    fn ready_samples_are_merged_by_stamp_keeping_each_inputs_order() {
        use InputKind::{Load, Speed};
        let mut speeds = stream(vec![joints(30), joints(50)]);
        let mut loads = stream(vec![wrench(20), wrench(25), Err("bad".into()), wrench(60)]);
        let batch = ready_batch((Speed, joints(10)), &mut speeds, &mut loads, 0);
        assert_eq!(
            order(&batch),
            vec![
                (Speed, 10),
                (Load, 20),
                (Load, 25),
                (Load, -1),
                (Speed, 30),
                (Speed, 50),
                (Load, 60)
            ]
        );
        // Ties go to speed; a Float64 sample carries the receipt time (40 here), and
        // each input's own order is kept.
        let mut speeds = stream(vec![joints(5), joints(40)]);
        let mut loads = stream(vec![Ok((
            InputMsg::LoadFloat64(Float64 { data: 1.0 }),
            WRITER,
        ))]);
        let batch = ready_batch((Load, wrench(40)), &mut speeds, &mut loads, 40);
        // (The Float64 load shows as 0 here: `order` reads stamps at receipt time 0.)
        assert_eq!(
            order(&batch),
            vec![(Speed, 5), (Speed, 40), (Load, 40), (Load, 0)]
        );
    }
}
