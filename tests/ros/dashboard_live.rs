//! The live Foxglove dashboard of `replay --live`, read by a WebSocket client
//! speaking the Foxglove protocol (`foxglove.sdk.v1`): every channel is
//! advertised with its schema, the CDR messages decode to exactly what the
//! replay wrote into its output bag, and the Campbell diagram equals the dense
//! `campbell` command's sweep at the same load, with the operating point of the
//! margins it was sent with.
//!
//! The node's dashboard (`dashboard_port`) carries what the node publishes
//! over DDS (domain 77, loopback only).
//!
//! The server binds 127.0.0.1 only.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use geared_rotor_monitor::bag::{cdr, Bag};
use geared_rotor_monitor::msgs::{CriticalSpeedAlerts, CriticalSpeedMargins, ModalState};
use serde_json::Value;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

type Socket = WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

/// What the client received, per topic: (log time ns, payload).
type Received = BTreeMap<String, Vec<(u64, Vec<u8>)>>;

/// Starts `replay --live 0` and returns the child and the URL it prints.
fn start_live_replay(out: &std::path::Path, rate: &str) -> (Child, String) {
    let mut child = crate::common::bin()
        .args([
            "replay",
            "tests/data/runup",
            "--params",
            "config/monitor.params.yaml",
        ])
        .arg("--out")
        .arg(out)
        .args(["--live", "0", "--live-rate", rate, "--live-wait-s", "60"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("replay starts");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(url) = line.split("Foxglove dashboard on ").nth(1) {
                let _ = tx.send(url.trim().to_string());
            }
        }
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("replay prints the dashboard URL");
    (child, url)
}

fn connect(url: &str) -> Socket {
    let mut request = url.into_client_request().expect("request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("header"),
    );
    let (socket, response) = tungstenite::connect(request).expect("connects");
    assert_eq!(
        response
            .headers()
            .get("Sec-WebSocket-Protocol")
            .map(|v| v.to_str().unwrap()),
        Some("foxglove.sdk.v1")
    );
    socket
}

/// Subscribes to every advertised channel; returns the channels by id.
fn subscribe_all(socket: &mut Socket, expected: usize) -> BTreeMap<u64, Value> {
    let mut channels = BTreeMap::new();
    let until = Instant::now() + Duration::from_secs(30);
    while channels.len() < expected {
        assert!(Instant::now() < until, "advertised only {channels:?}");
        if let Message::Text(text) = socket.read().expect("server message") {
            let v: Value = serde_json::from_str(&text).expect("JSON");
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().expect("channels") {
                    channels.insert(c["id"].as_u64().expect("id"), c.clone());
                }
            }
        }
    }
    let subscriptions: Vec<Value> = channels
        .keys()
        .map(|id| serde_json::json!({"id": id, "channelId": id}))
        .collect();
    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    socket
        .send(Message::Text(subscribe.to_string().into()))
        .expect("subscribe");
    channels
}

/// Reads message data until the server closes (the replay ended).
fn read_until_closed(socket: &mut Socket, channels: &BTreeMap<u64, Value>) -> Received {
    let mut received = Received::new();
    loop {
        match socket.read() {
            Ok(Message::Binary(data)) => {
                assert_eq!(data[0], 1, "opcode of message data");
                let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
                let log_time = u64::from_le_bytes(data[5..13].try_into().unwrap());
                let topic = channels[&u64::from(sub)]["topic"]
                    .as_str()
                    .unwrap()
                    .to_string();
                received
                    .entry(topic)
                    .or_default()
                    .push((log_time, data[13..].to_vec()));
            }
            Ok(_) => {}
            Err(_) => return received,
        }
    }
}

/// Every message of `topic` in the output bag, (log time, CDR payload).
fn bag_messages(bag: &std::path::Path, topic: &str) -> Vec<(u64, Vec<u8>)> {
    Bag::open(bag)
        .expect("output bag")
        .messages()
        .map(|m| m.expect("message"))
        .filter(|m| *m.topic == *topic)
        .map(|m| (m.log_time_ns as u64, m.data.to_vec()))
        .collect()
}

#[test]
fn live_replay_serves_what_the_bag_gets_and_a_campbell_equal_to_the_dense_sweep() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    // 120 s of run-up at 40× bag time: about 3 s of wall time.
    let (mut child, url) = start_live_replay(&out, "40");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut socket = connect(&url);
    let channels = subscribe_all(&mut socket, 5);
    let received = read_until_closed(&mut socket, &channels);
    let status = child.wait().expect("replay exits");
    assert!(status.success(), "replay --live failed: {status}");

    // Channels: the ROS types with their ros2msg schemas, and the Campbell JSON.
    let by_topic: BTreeMap<&str, &Value> = channels
        .values()
        .map(|c| (c["topic"].as_str().unwrap(), c))
        .collect();
    for (topic, schema_name) in [
        (
            "/rig/modal_state",
            "geared_rotor_monitor_msgs/msg/ModalState",
        ),
        (
            "/rig/critical_speed_margins",
            "geared_rotor_monitor_msgs/msg/CriticalSpeedMargins",
        ),
        (
            "/rig/critical_speed_alerts",
            "geared_rotor_monitor_msgs/msg/CriticalSpeedAlerts",
        ),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ] {
        let c = by_topic
            .get(topic)
            .unwrap_or_else(|| panic!("no {topic} in {by_topic:?}"));
        assert_eq!(c["encoding"], "cdr", "{topic}");
        assert_eq!(c["schemaName"], schema_name, "{topic}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{topic}");
        assert!(c["schema"].as_str().unwrap().contains("float64") || topic == "/diagnostics");
    }
    assert_eq!(by_topic["/rig/campbell"]["encoding"], "json");
    assert_eq!(by_topic["/rig/campbell"]["schemaEncoding"], "jsonschema");

    // The outputs the client got are the outputs the bag got, byte for byte, in order.
    for topic in [
        "/rig/modal_state",
        "/rig/critical_speed_margins",
        "/rig/critical_speed_alerts",
    ] {
        let bag = bag_messages(&out, topic);
        let live = received.get(topic).cloned().unwrap_or_default();
        assert!(!bag.is_empty(), "{topic}: nothing in the bag");
        assert_eq!(live.len(), bag.len(), "{topic}: live vs bag message count");
        assert!(live == bag, "{topic}: live messages differ from the bag's");
    }
    // And they decode as our types (the first and the last of each).
    let margins: Vec<CriticalSpeedMargins> = received["/rig/critical_speed_margins"]
        .iter()
        .map(|(_, d)| cdr::decode(d).expect("margins decode"))
        .collect();
    let modal: ModalState = cdr::decode(&received["/rig/modal_state"][0].1).expect("modal");
    let modes = modal.modes.len();
    assert!(modes >= 20, "{modes} modes");
    let alerts: CriticalSpeedAlerts =
        cdr::decode(&received["/rig/critical_speed_alerts"].last().unwrap().1).expect("alerts");
    assert!(!alerts.alerts.is_empty());

    // The Campbell diagram: at least one message, its operating point that of a
    // margins message, its tracks those of the dense `campbell` command.
    let campbells: Vec<Value> = received["/rig/campbell"]
        .iter()
        .map(|(_, d)| serde_json::from_slice(d).expect("Campbell JSON"))
        .collect();
    let last = campbells.last().expect("a Campbell message");
    let speed = last["speed_rpm"].as_f64().unwrap();
    let at = margins
        .iter()
        .rev()
        .find(|m| m.speed_rpm == speed)
        .expect("the operating point is a margins message's speed");
    assert_eq!(last["load_nm"].as_f64().unwrap(), at.load_nm);
    for order in last["orders"].as_array().unwrap() {
        let name = order["name"].as_str().unwrap();
        let f = order["frequency_hz"].as_f64().unwrap();
        if let Some(m) = at.margins.iter().find(|m| m.order == name) {
            assert!(
                (f - m.excitation_frequency_hz).abs() <= 1e-9 * f.max(1.0),
                "{name}: {f} vs margins {}",
                m.excitation_frequency_hz
            );
        }
    }
    let speeds: Vec<f64> = serde_json::from_value(last["speeds_rpm"].clone()).unwrap();
    let sweep_load = last["sweep_load_nm"].as_f64().unwrap();
    let top = *speeds.last().unwrap();
    let band = {
        // The band the dashboard uses: 1.2 × the highest order at the top speed.
        let orders = last["orders"].as_array().unwrap();
        1.2 * orders
            .iter()
            .map(|o| o["frequency_hz"].as_f64().unwrap() * top / speed)
            .fold(0.0, f64::max)
    };
    let dense = crate::common::bin()
        .args([
            "campbell",
            "--model",
            "config/double_helical_rig.yaml",
            "--format",
            "json",
        ])
        .args(["--solver", "dense"])
        .arg(format!("--load-nm={sweep_load}"))
        .arg(format!("--from-rpm={}", speeds[0]))
        .arg(format!("--to-rpm={top}"))
        .arg(format!("--steps={}", speeds.len()))
        .arg(format!("--max-frequency-hz={band}"))
        .output()
        .expect("campbell runs");
    assert!(
        dense.status.success(),
        "{}",
        String::from_utf8_lossy(&dense.stderr)
    );
    let dense: Value = serde_json::from_slice(&dense.stdout).expect("campbell JSON");
    let dense_speeds: Vec<f64> = serde_json::from_value(dense["speeds_rpm"].clone()).unwrap();
    assert_eq!(dense_speeds.len(), speeds.len());
    for (a, b) in dense_speeds.iter().zip(&speeds) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0));
    }
    let live_tracks = last["tracks"].as_array().unwrap();
    let dense_tracks = dense["tracks"].as_array().unwrap();
    assert_eq!(live_tracks.len(), dense_tracks.len(), "track count");
    let mut compared = 0;
    for (l, d) in live_tracks.iter().zip(dense_tracks) {
        let lf: Vec<Option<f64>> = serde_json::from_value(l["frequency_hz"].clone()).unwrap();
        let df: Vec<Option<f64>> = serde_json::from_value(d["frequencies_hz"].clone()).unwrap();
        for (a, b) in lf.iter().zip(&df) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs dense {b}");
                    compared += 1;
                }
                (None, None) => {}
                _ => panic!("track presence differs: {a:?} vs dense {b:?}"),
            }
        }
    }
    // Every oscillating track of the band, over the whole sweep.
    assert!(
        compared >= 5 * speeds.len(),
        "only {compared} points compared"
    );
    // One set of modes: every mode a margins message alerts is drawn, by its own mode
    // number, at the sweep speed nearest its critical speed, in every margins message
    // within the load deadband (20 N·m) of the sweep's load.
    let mut alerted = 0;
    for m in margins
        .iter()
        .filter(|m| (m.load_nm - sweep_load).abs() <= 20.0)
    {
        for p in m
            .margins
            .iter()
            .filter(|p| p.has_critical_speed && p.level >= 1)
        {
            let k = speeds
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    (a.1 - p.critical_speed_rpm)
                        .abs()
                        .total_cmp(&(b.1 - p.critical_speed_rpm).abs())
                })
                .map(|(k, _)| k)
                .unwrap();
            let drawn = live_tracks.iter().any(|t| {
                let near = |j: usize| t["mode_index"][j].as_u64() == Some(p.mode_index as u64);
                (k.saturating_sub(1)..=(k + 1).min(speeds.len() - 1)).any(near)
            });
            assert!(
                drawn,
                "{} × mode {} at {:.0} rpm ({:.1} Hz) is alerted but no track draws mode {}",
                p.order, p.mode_index, p.critical_speed_rpm, p.mode_frequency_hz, p.mode_index
            );
            alerted += 1;
        }
    }
    assert!(alerted > 0, "no alerted pair at the sweep's load to check");
    for t in live_tracks {
        let label = t["label"].as_str().unwrap();
        assert!(label.starts_with("mode"), "track label {label:?}");
    }
    // The plot series share one x array.
    let plot = &last["plot"];
    let n = plot["x_rpm"].as_array().unwrap().len();
    for s in ["modes_hz", "orders_hz", "operating_point_hz"] {
        assert_eq!(plot[s].as_array().unwrap().len(), n, "{s}");
    }
}

#[test]
fn live_replay_refuses_a_campaign_and_bad_rates() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    let campaign = crate::common::bin()
        .args([
            "replay",
            "tests/data/steady.mcap",
            "tests/data/coastdown.mcap",
        ])
        .args(["--params", "config/monitor.params.yaml", "--out"])
        .arg(&out)
        .args(["--live", "0"])
        .output()
        .expect("runs");
    assert!(!campaign.status.success());
    assert!(String::from_utf8_lossy(&campaign.stderr).contains("--live shows one bag at a time"));
    let rate = crate::common::bin()
        .args([
            "replay",
            "tests/data/steady.mcap",
            "--params",
            "config/monitor.params.yaml",
        ])
        .arg("--out")
        .arg(&out)
        .args(["--live", "0", "--live-rate", "-1"])
        .output()
        .expect("runs");
    assert!(!rate.status.success());
    assert!(String::from_utf8_lossy(&rate.stderr).contains("--live-rate -1"));
}

/// Walks a Foxglove message path (`field.sub[:]{flag==true}.leaf`) through a
/// message as JSON; `Err` names the first segment that does not exist.
fn resolve_path(message: &Value, path: &str) -> Result<(), String> {
    let mut here = message.clone();
    for segment in path.split('.').filter(|s| !s.is_empty()) {
        let name_end = segment.find(['[', '{']).unwrap_or(segment.len());
        let (name, rest) = segment.split_at(name_end);
        here = here
            .get(name)
            .cloned()
            .ok_or_else(|| format!("no field '{name}'"))?;
        if rest.starts_with('[') {
            here = here
                .as_array()
                .and_then(|a| a.first().cloned())
                .ok_or_else(|| format!("'{name}' is not a non-empty array"))?;
        }
        if let Some(filter) = rest.split('{').nth(1) {
            let field = filter.split("==").next().unwrap_or_default();
            if here.get(field).is_none() {
                return Err(format!("filter field '{field}' not in '{name}'"));
            }
        }
    }
    Ok(())
}

#[test]
fn the_bundled_layout_reads_only_fields_the_dashboard_publishes() {
    use geared_rotor_monitor::msgs::DiagnosticArray;
    let dir = tempfile::tempdir().expect("tmp");
    let (mut child, url) = start_live_replay(&dir.path().join("out"), "0");
    let mut socket = connect(&url);
    let channels = subscribe_all(&mut socket, 5);
    let received = read_until_closed(&mut socket, &channels);
    assert!(child.wait().expect("exits").success());
    let last = |topic: &str| -> Value {
        let data = &received[topic].last().expect("a message").1;
        match topic {
            "/rig/campbell" => serde_json::from_slice(data).unwrap(),
            "/rig/critical_speed_margins" => {
                serde_json::to_value(cdr::decode::<CriticalSpeedMargins>(data).unwrap()).unwrap()
            }
            "/rig/critical_speed_alerts" => {
                serde_json::to_value(cdr::decode::<CriticalSpeedAlerts>(data).unwrap()).unwrap()
            }
            "/rig/modal_state" => {
                serde_json::to_value(cdr::decode::<ModalState>(data).unwrap()).unwrap()
            }
            "/diagnostics" => {
                serde_json::to_value(cdr::decode::<DiagnosticArray>(data).unwrap()).unwrap()
            }
            other => panic!("unexpected topic {other}"),
        }
    };
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(crate::common::repo_path("config/foxglove_layout.json")).unwrap(),
    )
    .expect("the layout is JSON");
    let mut paths = Vec::new();
    fn collect(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(map) => {
                for (k, v) in map {
                    match (k.as_str(), v) {
                        ("value" | "path" | "topicPath" | "topicToRender", Value::String(s)) => {
                            out.push(s.clone())
                        }
                        _ => collect(v, out),
                    }
                }
            }
            Value::Array(a) => a.iter().for_each(|v| collect(v, out)),
            _ => {}
        }
    }
    collect(&layout["configById"], &mut paths);
    assert!(paths.len() >= 9, "{paths:?}");
    let mut topics: Vec<&str> = received.keys().map(String::as_str).collect();
    // Longest topic first, so `/rig/campbell` is not taken for a prefix of another.
    topics.sort_by_key(|t| std::cmp::Reverse(t.len()));
    for path in &paths {
        let topic = topics
            .iter()
            .find(|t| path.starts_with(**t))
            .unwrap_or_else(|| panic!("{path}: no dashboard topic"));
        resolve_path(&last(topic), &path[topic.len()..]).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    // Every panel of the tree is configured.
    let tree = layout["layout"].to_string();
    for id in layout["configById"].as_object().unwrap().keys() {
        assert!(
            tree.contains(id.as_str()),
            "{id} is not placed in the layout"
        );
    }
}

/// A port free on 127.0.0.1 now (the OS picks it; released at once).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

#[test]
fn the_node_mirrors_its_dds_outputs_on_the_dashboard() {
    use geared_rotor_monitor::msgs::Float64;
    use geared_rotor_monitor::ros::qos;
    const DOMAIN: u16 = 77;
    let port = free_port();
    let node = crate::ros_common::start_node(
        DOMAIN,
        &[
            "--ros-args",
            "-r",
            "__ns:=/rig",
            "-p",
            &format!("dashboard_port:={port}"),
        ],
    );
    let url = format!("ws://127.0.0.1:{port}");
    let until = Instant::now() + Duration::from_secs(30);
    let mut socket = loop {
        let mut request = url.as_str().into_client_request().expect("request");
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1".parse().expect("header"),
        );
        match tungstenite::connect(request) {
            Ok((socket, _)) => break socket,
            Err(e) => {
                assert!(Instant::now() < until, "no dashboard on {url}: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    };
    // No model file (a stand-in engine): no Campbell channel, the four outputs.
    let channels = subscribe_all(&mut socket, 4);
    let topics: Vec<&str> = channels
        .values()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    for t in [
        "/rig/modal_state",
        "/rig/critical_speed_margins",
        "/rig/critical_speed_alerts",
        "/diagnostics",
    ] {
        assert!(topics.contains(&t), "{t} not in {topics:?}");
    }
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = socket.get_mut() {
        tcp.set_read_timeout(Some(Duration::from_millis(100)))
            .expect("timeout");
    }
    let mut peer = crate::ros_common::Peer::new(DOMAIN, "dashboard_peer");
    let speed = peer.publisher::<Float64>("/rig/shaft_speed", crate::ros_common::reliable());
    let modal_dds = peer.subscription::<ModalState>("/rig/modal_state", qos::outputs());
    let mut over_dds: Vec<ModalState> = Vec::new();
    let mut over_ws: Vec<ModalState> = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    // Until one modal_state at 1500 rpm arrived both ways.
    while !over_ws.iter().any(|w| over_dds.contains(w)) {
        assert!(
            Instant::now() < until,
            "dashboard {over_ws:?} vs DDS {over_dds:?}"
        );
        speed.publish(Float64 { data: 1500.0 }).ok();
        over_dds.extend(crate::ros_common::drain(&modal_dds));
        if let Ok(Message::Binary(data)) = socket.read() {
            let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
            if channels[&u64::from(sub)]["topic"] == "/rig/modal_state" {
                over_ws.push(cdr::decode(&data[13..]).expect("modal_state decodes"));
            }
        }
    }
    let (result, _) = node.stop();
    result.expect("node ran cleanly");
}
