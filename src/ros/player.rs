//! The DDS bag player behind `geared_rotor_monitor play`.
//!
//! Owns: publishing a bag's recorded messages over DDS with their recorded
//! timing ([`crate::bag::StreamTiming`]: rate, start offset, loop, topic filter;
//! the bag is read as a stream, pass after pass, never held in memory)
//! and each topic's recorded QoS ([`crate::bag::playback_qos`]), remapping topic
//! names, and stopping when the caller's shutdown future resolves (the CLI
//! passes SIGINT/SIGTERM).
//!
//! Payloads go out as recorded: the raw CDR body through a ros2-client
//! publisher of [`RawCdr`] (a serde type that serialises its bytes as a
//! tuple, so no length prefix), and RustDDS adds its own little-endian
//! encapsulation header — so the recorded 4-byte header is stripped. A
//! big-endian payload is decoded and re-encoded little endian when its type
//! is one of ours (see [`to_little_endian_body`]); other big-endian topics
//! are skipped with a note. Malformed bodies are sent as they are, as
//! `ros2 bag play` would.
//!
//! The DDS participant comes from [`crate::ros::context`], so
//! `ROS_DOMAIN_ID` and the loopback restriction apply exactly as for the node.
//!
//! Must not: decode payloads for any other purpose, or touch the engine.

use std::collections::HashMap;
use std::future::Future;
use std::path::Path;
use std::time::Duration;

use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, Publisher};
use thiserror::Error;

use crate::bag::cdr::{self, ByteOrder};
use crate::bag::play_schedule::{playback_qos, PlayError, PlayOptions, StreamTiming};
use crate::bag::reader::Bag;
use crate::bag::schema::TypeName;
use crate::bag::BagError;
use crate::msgs::{self, RosMessage};
use crate::ros::context::{create_context, ContextError, DdsEnv};

/// Bytes published as they are (serialised as a tuple: no length prefix).
#[derive(Clone, Debug, PartialEq, Eq)]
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

/// Player settings.
#[derive(Clone, Debug)]
pub struct PlayerOptions {
    /// Timing and topic selection.
    pub play: PlayOptions,
    /// `from → to` topic renames (exact names).
    pub remaps: Vec<(String, String)>,
    /// Before playing, wait up to this long until every topic has a subscriber.
    pub wait_for_subscribers: Duration,
    /// Then sleep this long before the first message (`ros2 bag play
    /// --delay`). A subscriber seen by our writers may not yet have seen
    /// them; a volatile reader drops what comes before it has.
    pub delay: Duration,
    /// After the last message, keep the publishers this long (reliable
    /// retransmissions).
    pub linger: Duration,
    /// Player node name.
    pub node_name: String,
    /// The monitor's inputs as `(relative name, configured type, parameter)`: a
    /// played topic (after remapping) whose last name segment is one of these must
    /// declare that type, or nothing is played (see [`check_input_types`]).
    pub inputs: Vec<(String, String, String)>,
    /// Publish the bag time on `/clock` (`rosgraph_msgs/msg/Clock`) this many times
    /// per second of wall time while playing (`ros2 bag play --clock`), for nodes
    /// with `use_sim_time`; `None` publishes no clock.
    pub clock_hz: Option<f64>,
}

impl Default for PlayerOptions {
    fn default() -> Self {
        PlayerOptions {
            play: PlayOptions::default(),
            remaps: Vec::new(),
            wait_for_subscribers: Duration::ZERO,
            delay: Duration::ZERO,
            linger: Duration::from_millis(500),
            node_name: "rosbag2_player".into(),
            inputs: Vec::new(),
            clock_hz: None,
        }
    }
}

/// What a playback did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlaySummary {
    /// Messages published.
    pub published: u64,
    /// Publish calls that failed.
    pub publish_failures: u64,
    /// Topics played: (recorded name, published name, type).
    pub topics: Vec<(String, String, String)>,
    /// Notes about topics or messages left out.
    pub notes: Vec<String>,
    /// Passes started (loops + 1).
    pub passes: u64,
    /// Stopped by the shutdown future.
    pub interrupted: bool,
    /// Latest any message went out after its due time, ms.
    pub max_lateness_ms: f64,
    /// `/clock` messages published.
    pub clock_published: u64,
    /// The bag could be read only in part: the error.
    pub bag_error: Option<String>,
    /// Topics that had no subscriber when playback started.
    pub unmatched_topics: Vec<String>,
}

/// Why playback could not run.
#[derive(Debug, Error)]
pub enum PlayerError {
    /// The bag cannot be opened.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// Bad timing options.
    #[error(transparent)]
    Schedule(#[from] PlayError),
    /// DDS environment or participant.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// A bad `--remap`.
    #[error("--remap '{0}': expected FROM:=TO with absolute topic names")]
    Remap(String),
    /// Creating the node, a topic or a publisher failed.
    #[error("cannot create {what}: {reason}")]
    Dds {
        /// What.
        what: String,
        /// ros2-client's message.
        reason: String,
    },
    /// A monitor input topic declares another type than the configured one.
    #[error(
        "the bag declares topic {topic} (played as {published}) as {found}, but the monitor input is configured as {expected} ({parameter}); pass -p {parameter}:=<type> or leave the topic out with --topics"
    )]
    WrongType {
        /// Recorded name.
        topic: String,
        /// Published name.
        published: String,
        /// Declared type.
        found: String,
        /// Configured type.
        expected: String,
        /// The parameter that configures it.
        parameter: String,
    },
}

/// Checks every selected topic of `bag` against `options.inputs` before anything
/// is published: an input topic of another type would be decoded as the wrong
/// message by the monitor (DDS readers do not check type names).
pub fn check_input_types(bag: &Bag, options: &PlayerOptions) -> Result<(), PlayerError> {
    for info in bag.topics() {
        if !options
            .play
            .topics
            .as_ref()
            .is_none_or(|t| t.contains(&info.name))
        {
            continue;
        }
        let published = options
            .remaps
            .iter()
            .find(|(from, _)| *from == info.name)
            .map_or(info.name.as_str(), |(_, to)| to.as_str());
        let relative = published.rsplit('/').next().unwrap_or(published);
        if let Some((_, expected, parameter)) =
            options.inputs.iter().find(|(r, _, _)| r == relative)
        {
            if info.type_name != *expected {
                return Err(PlayerError::WrongType {
                    topic: info.name.clone(),
                    published: published.to_string(),
                    found: info.type_name.clone(),
                    expected: expected.clone(),
                    parameter: parameter.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Parses `from:=to`.
pub fn parse_remap(text: &str) -> Result<(String, String), PlayerError> {
    match text.split_once(":=") {
        Some((from, to)) if from.starts_with('/') && to.starts_with('/') && to.len() > 1 => {
            Ok((from.to_string(), to.to_string()))
        }
        _ => Err(PlayerError::Remap(text.to_string())),
    }
}

fn reencode<T: msgs::RosMessage>(payload: &[u8]) -> Result<Vec<u8>, String> {
    let value: T = cdr::decode(payload).map_err(|e| e.to_string())?;
    let le = cdr::encode(&value).map_err(|e| e.to_string())?;
    Ok(le[cdr::ENCAPSULATION_HEADER_LEN..].to_vec())
}

/// The little-endian CDR body of a recorded payload: the body itself when
/// recorded little endian; a re-encoding for big-endian payloads of the
/// types this crate defines; an error otherwise.
pub fn to_little_endian_body(type_name: &str, payload: &[u8]) -> Result<Vec<u8>, String> {
    let (order, body) = cdr::split_header(payload).map_err(|e| e.to_string())?;
    if order == ByteOrder::LittleEndian {
        return Ok(body.to_vec());
    }
    let t = TypeName::parse(type_name)
        .map(|t| t.ros2_name())
        .unwrap_or_else(|_| type_name.to_string());
    match t.as_str() {
        "std_msgs/msg/Float64" => reencode::<msgs::Float64>(payload),
        "sensor_msgs/msg/JointState" => reencode::<msgs::JointState>(payload),
        "geometry_msgs/msg/WrenchStamped" => reencode::<msgs::WrenchStamped>(payload),
        "diagnostic_msgs/msg/DiagnosticArray" => reencode::<msgs::DiagnosticArray>(payload),
        "geared_rotor_monitor_msgs/msg/ModalState" => reencode::<msgs::ModalState>(payload),
        "geared_rotor_monitor_msgs/msg/CriticalSpeedMargins" => {
            reencode::<msgs::CriticalSpeedMargins>(payload)
        }
        "geared_rotor_monitor_msgs/msg/CriticalSpeedAlerts" => {
            reencode::<msgs::CriticalSpeedAlerts>(payload)
        }
        _ => Err(format!(
            "big-endian CDR of {type_name}, a type this player cannot re-encode"
        )),
    }
}

struct PlayTopic {
    publisher: Publisher<RawCdr>,
}

/// One publisher per played topic (as remapped), with the recorded QoS; topics that
/// cannot be played (a type that is not pkg/msg/Type, a serialization other than CDR)
/// are noted in `summary` and left out.
fn create_publishers(
    node: &mut ros2_client::Node,
    bag: &Bag,
    options: &PlayerOptions,
    remap: &HashMap<&str, &str>,
    summary: &mut PlaySummary,
) -> Result<HashMap<String, PlayTopic>, PlayerError> {
    let mut topics: HashMap<String, PlayTopic> = HashMap::new();
    for info in bag.topics() {
        let selected = options
            .play
            .topics
            .as_ref()
            .is_none_or(|t| t.contains(&info.name));
        if !selected {
            continue;
        }
        let Ok(t) = TypeName::parse(&info.type_name) else {
            summary.notes.push(format!(
                "{}: type '{}' is not pkg/msg/Type, skipped",
                info.name, info.type_name
            ));
            continue;
        };
        if info.serialization_format != "cdr" {
            summary.notes.push(format!(
                "{}: serialization '{}' is not cdr, skipped",
                info.name, info.serialization_format
            ));
            continue;
        }
        let out_name = remap
            .get(info.name.as_str())
            .copied()
            .unwrap_or(&info.name)
            .to_string();
        let qos = crate::ros::qos::from_profile(&playback_qos(&info.offered_qos));
        let name = Name::parse(&out_name).map_err(|e| PlayerError::Dds {
            what: format!("topic name {out_name}"),
            reason: format!("{e:?}"),
        })?;
        let topic = node
            .create_topic(&name, MessageTypeName::new(&t.package, &t.name), &qos)
            .map_err(|e| PlayerError::Dds {
                what: format!("topic {out_name}"),
                reason: e.to_string(),
            })?;
        let publisher = node
            .create_publisher::<RawCdr>(&topic, Some(qos))
            .map_err(|e| PlayerError::Dds {
                what: format!("publisher of {out_name}"),
                reason: e.to_string(),
            })?;
        summary
            .topics
            .push((info.name.clone(), out_name, t.ros2_name()));
        topics.insert(info.name.clone(), PlayTopic { publisher });
    }

    Ok(topics)
}

/// The `/clock` publisher and its period when `clock_hz` is given (> 0).
fn create_clock(
    node: &mut ros2_client::Node,
    clock_hz: Option<f64>,
) -> Result<Option<(Publisher<msgs::Clock>, Duration)>, PlayerError> {
    // `/clock`: reliable keep-last 1 reaches best-effort (sensor-data) readers too.
    let clock = match clock_hz {
        Some(hz) if hz.is_finite() && hz > 0.0 => {
            let qos = crate::ros::qos::clock();
            let topic = node
                .create_topic(
                    &Name::parse("/clock").map_err(|e| PlayerError::Dds {
                        what: "topic name /clock".into(),
                        reason: format!("{e:?}"),
                    })?,
                    MessageTypeName::new(msgs::Clock::PACKAGE, msgs::Clock::NAME),
                    &qos,
                )
                .map_err(|e| PlayerError::Dds {
                    what: "topic /clock".into(),
                    reason: e.to_string(),
                })?;
            let publisher = node
                .create_publisher::<msgs::Clock>(&topic, Some(qos))
                .map_err(|e| PlayerError::Dds {
                    what: "publisher of /clock".into(),
                    reason: e.to_string(),
                })?;
            Some((publisher, Duration::from_secs_f64(1.0 / hz)))
        }
        Some(hz) => {
            return Err(PlayerError::Dds {
                what: "the /clock publisher".into(),
                reason: format!("--clock rate must be > 0 Hz, got {hz}"),
            })
        }
        None => None,
    };
    Ok(clock)
}

/// Waits up to `wait` until every publisher has a subscriber (those still unmatched
/// are listed in `summary`), then half a second more for the readers to match back.
async fn wait_for_subscribers(
    node: &ros2_client::Node,
    topics: &HashMap<String, PlayTopic>,
    wait: Duration,
    shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
    summary: &mut PlaySummary,
) {
    let deadline = tokio::time::Instant::now() + wait;
    loop {
        let unmatched: Vec<String> = topics
            .iter()
            .filter(|(_, t)| t.publisher.get_subscription_count(node) == 0)
            .map(|(n, _)| n.clone())
            .collect();
        if unmatched.is_empty() || tokio::time::Instant::now() >= deadline {
            summary.unmatched_topics = unmatched;
            // Matching is seen from the writer side first; give the
            // readers a moment to match back, or the first samples of a
            // volatile topic can be dropped.
            tokio::select! {
                _ = &mut *shutdown => summary.interrupted = true,
                _ = tokio::time::sleep(Duration::from_millis(500)) => {}
            }
            break;
        }
        tokio::select! {
            _ = &mut *shutdown => {
                summary.interrupted = true;
                break;
            }
            _ = tokio::time::sleep(Duration::from_millis(20)) => {}
        }
    }
    summary.unmatched_topics.sort();
}

/// Plays `bag_path` on the DDS domain of `env` until the bag ends (or, with
/// `loop`, forever) or `shutdown` resolves.
pub async fn play(
    bag_path: &Path,
    env: DdsEnv,
    options: &PlayerOptions,
    shutdown: impl Future<Output = ()>,
) -> Result<PlaySummary, PlayerError> {
    let bag = Bag::open(bag_path)?;
    check_input_types(&bag, options)?;
    let mut summary = PlaySummary::default();
    let mut timing = StreamTiming::new(&options.play)?;
    let remap: HashMap<&str, &str> = options
        .remaps
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();

    let context = create_context(env)?;
    let node_name = NodeName::new("/", &options.node_name).map_err(|e| PlayerError::Dds {
        what: format!("node name {}", options.node_name),
        reason: format!("{e:?}"),
    })?;
    let mut node = context
        .new_node(
            node_name,
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(|e| PlayerError::Dds {
            what: "the player node".into(),
            reason: format!("{e:?}"),
        })?;
    let spinner = node.spinner().map_err(|e| PlayerError::Dds {
        what: "the player spinner".into(),
        reason: e.to_string(),
    })?;
    let spinner_task = tokio::spawn(spinner.spin());

    let topics = create_publishers(&mut node, &bag, options, &remap, &mut summary)?;
    let clock = create_clock(&mut node, options.clock_hz)?;
    let mut next_clock = tokio::time::Instant::now();

    let mut shutdown = std::pin::pin!(shutdown);
    if !options.wait_for_subscribers.is_zero() {
        wait_for_subscribers(
            &node,
            &topics,
            options.wait_for_subscribers,
            &mut shutdown,
            &mut summary,
        )
        .await;
    }

    if !summary.interrupted && !options.delay.is_zero() {
        tokio::select! {
            _ = &mut shutdown => summary.interrupted = true,
            _ = tokio::time::sleep(options.delay) => {}
        }
    }
    // Payloads that cannot go out, by topic (first pass only: a loop repeats them).
    let mut bad_by_topic: HashMap<String, (u64, String)> = HashMap::new();
    if !summary.interrupted {
        let start = tokio::time::Instant::now();
        'passes: loop {
            let mut pass_started = false;
            for item in bag.messages() {
                let m = match item {
                    Ok(m) => m,
                    Err(e) => {
                        if summary.bag_error.is_none() {
                            summary.bag_error = Some(e.to_string());
                        }
                        continue;
                    }
                };
                let Some((due_ns, pass)) = timing.due(&m.topic, m.log_time_ns) else {
                    continue;
                };
                if !pass_started {
                    pass_started = true;
                    summary.passes += 1;
                }
                let Some(topic) = topics.get(&*m.topic) else {
                    continue;
                };
                let body = match to_little_endian_body(&m.type_name, &m.data) {
                    Ok(b) => b,
                    Err(why) => {
                        if pass == 0 {
                            let e = bad_by_topic.entry(m.topic.to_string()).or_insert((0, why));
                            e.0 += 1;
                        }
                        continue;
                    }
                };
                let due = start + Duration::from_nanos(due_ns.max(0) as u64);
                // Until the message is due, the clock ticks with the bag time that
                // corresponds to the wall time: this message's log time less the
                // wall time still to wait, scaled by the rate.
                loop {
                    let wake = match &clock {
                        Some(_) => due.min(next_clock),
                        None => due,
                    };
                    tokio::select! {
                        biased;
                        _ = &mut shutdown => {
                            summary.interrupted = true;
                            break 'passes;
                        }
                        _ = tokio::time::sleep_until(wake) => {}
                    }
                    let now = tokio::time::Instant::now();
                    if let Some((publisher, period)) = &clock {
                        if now >= next_clock {
                            let ahead_ns = due.saturating_duration_since(now).as_nanos() as f64;
                            let bag_ns =
                                m.log_time_ns - (ahead_ns * options.play.rate).round() as i64;
                            let stamp = msgs::Clock {
                                clock: msgs::Time::from_nanos(bag_ns),
                            };
                            match publisher.async_publish(stamp).await {
                                Ok(()) => summary.clock_published += 1,
                                Err(e) => {
                                    summary.publish_failures += 1;
                                    tracing::warn!("cannot publish /clock: {e}");
                                }
                            }
                            next_clock = (next_clock + *period).max(now);
                        }
                    }
                    if now >= due {
                        break;
                    }
                }
                let late_ms = tokio::time::Instant::now()
                    .saturating_duration_since(due)
                    .as_secs_f64()
                    * 1e3;
                summary.max_lateness_ms = summary.max_lateness_ms.max(late_ms);
                match topic.publisher.async_publish(RawCdr(body)).await {
                    Ok(()) => summary.published += 1,
                    Err(e) => {
                        summary.publish_failures += 1;
                        tracing::warn!("cannot publish on {}: {e}", m.topic);
                    }
                }
            }
            if !timing.next_pass() {
                break;
            }
        }
        if !summary.interrupted {
            tokio::select! {
                _ = &mut shutdown => {}
                _ = tokio::time::sleep(options.linger) => {}
            }
        }
    }
    let mut bad: Vec<_> = bad_by_topic.into_iter().collect();
    bad.sort();
    for (topic, (count, why)) in bad {
        summary
            .notes
            .push(format!("{topic}: {count} message(s) not played: {why}"));
    }
    drop(topics);
    node.stop_spinner();
    let _ = tokio::time::timeout(Duration::from_millis(300), spinner_task).await;
    drop(node);
    drop(context);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::qos as bag_qos;

    #[test]
    fn remap_syntax() {
        assert_eq!(
            parse_remap("/rig/shaft_speed:=/rig1/shaft_speed").unwrap(),
            ("/rig/shaft_speed".into(), "/rig1/shaft_speed".into())
        );
        assert!(parse_remap("a:=b").is_err());
        assert!(parse_remap("/a=/b").is_err());
    }

    #[test]
    fn bodies_little_endian_as_is_big_endian_reencoded() {
        let v = msgs::Float64 { data: 1234.5 };
        let le = cdr::encode(&v).unwrap();
        assert_eq!(
            to_little_endian_body("std_msgs/msg/Float64", &le).unwrap(),
            le[4..].to_vec()
        );
        let be = cdr::encode_with(&v, ByteOrder::BigEndian).unwrap();
        assert_ne!(be[4..], le[4..]);
        assert_eq!(
            to_little_endian_body("std_msgs/msg/Float64", &be).unwrap(),
            le[4..].to_vec()
        );
        let err = to_little_endian_body("foo_msgs/msg/Bar", &be).unwrap_err();
        assert!(err.contains("foo_msgs/msg/Bar"), "{err}");
        assert!(to_little_endian_body("std_msgs/msg/Float64", &[0, 1]).is_err());
        // A truncated body with a valid header goes out as it is.
        assert_eq!(
            to_little_endian_body("std_msgs/msg/Float64", &[0, 1, 0, 0, 0xde, 0xad]).unwrap(),
            vec![0xde, 0xad]
        );
    }

    #[test]
    fn recorded_qos_maps_to_dds() {
        use ros2_client::qos::{Durability, History, Reliability};
        let q = crate::ros::qos::from_profile(&bag_qos::QosProfile::reliable_transient_local(3));
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        assert_eq!(q.durability, Durability::TransientLocal);
        assert_eq!(q.history, History::KeepLast { depth: 3 });
        let q = crate::ros::qos::from_profile(&bag_qos::QosProfile::best_effort(5));
        assert_eq!(q.reliability, Reliability::BestEffort);
    }
}
