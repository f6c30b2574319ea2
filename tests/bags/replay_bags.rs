//! Offline replay of the committed bags through the real engine (paper rig):
//! the output bag, margins.csv, the transitions and the counters; a damaged
//! bag is replayed as far as it reads and the command exits non-zero.

use std::path::{Path, PathBuf};

use geared_rotor_monitor::bag::Bag;
use geared_rotor_monitor::msgs::{LEVEL_ERROR, LEVEL_OK, LEVEL_STALE, LEVEL_WARN};
use geared_rotor_monitor::params::args::ParamValue;
use geared_rotor_monitor::params::MonitorParams;
use geared_rotor_monitor::session::replay::{replay, ReplayOptions, ReplayReport};
use geared_rotor_monitor::session::EnginePort;

fn root() -> PathBuf {
    crate::common::repo_path("")
}

fn params(extra: &[(&str, ParamValue)]) -> MonitorParams {
    let mut overrides = vec![("modes".to_string(), ParamValue::Integer(40))];
    overrides.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
    MonitorParams::load(
        "/rig/geared_rotor_monitor",
        &[root().join("config/monitor.params.yaml")],
        &overrides,
    )
    .expect("params")
}

fn run(bag: &Path, params: &MonitorParams, out: &Path) -> ReplayReport {
    let port = EnginePort::from_params_cold(params).expect("port");
    replay(
        bag,
        params,
        Box::new(port),
        out,
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect("replay")
}

fn diag<'a>(r: &'a ReplayReport, key: &str) -> &'a str {
    r.final_diagnostics
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
        .unwrap_or_else(|| panic!("no {key} in {:?}", r.final_diagnostics))
}

#[test]
fn runup_replay_writes_inputs_outputs_csv_and_raises_warn_then_error() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    // A margins message per assessed speed sample (the shipped file thins to 20 Hz).
    let p = params(&[("margins_rate_hz", ParamValue::Double(0.0))]);
    let r = run(&root().join("tests/data/runup"), &p, &out);
    assert_eq!(r.bag_error, None);
    assert_eq!(
        (r.messages_read, r.speed_samples, r.load_samples),
        (7202, 6001, 1201)
    );
    assert_eq!(r.decode_failures, 0);

    let bag = Bag::open(&out).expect("output bag");
    let count = |t: &str| bag.topic(t).map(|t| t.message_count);
    assert_eq!(count("/rig/shaft_speed"), Some(6001));
    assert_eq!(count("/rig/mesh_load"), Some(1201));
    // One margins message per speed sample once a load is known: the first
    // speed (t = 0) comes before the first load of the same stamp.
    assert_eq!(count("/rig/critical_speed_margins"), Some(6000));
    let solves: u64 = diag(&r, "solves").parse().expect("solves");
    assert_eq!(count("/rig/modal_state"), Some(solves));
    assert!(count("/rig/critical_speed_alerts").is_some_and(|n| n >= 10));
    assert!(
        count("/diagnostics").is_some_and(|n| n >= 120),
        "≥ 1 Hz over 120 s"
    );
    // 3 load levels: 200, 600, 1000 N·m → 3 searches (+ none re-searched).
    assert_eq!(diag(&r, "critical_searches"), "3");

    let csv = std::fs::read_to_string(out.join("margins.csv")).expect("csv");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("time_s,stamp_ns,speed_rpm,load_nm,worst_level,"));
    assert!(header.contains(
        "mesh A 2× mode 29 margin_percent,mesh A 2× mode 29 level,mesh A 2× mode 29 severity_ratio"
    ));
    assert_eq!(lines.count(), 6000);

    // The second mesh harmonic meets mode 29 at ≈ 3160 rpm, which it drives hard
    // (≈ 2.4 kN): OK → WARN → ERROR on the way up, then back down to WARN and OK once
    // past it.
    let seq: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.order == "mesh A 2×" && t.mode_index == 29)
        .collect();
    let levels: Vec<u8> = seq.iter().map(|t| t.level).collect();
    assert_eq!(
        levels,
        vec![LEVEL_WARN, LEVEL_ERROR, LEVEL_WARN, LEVEL_OK],
        "{seq:#?}"
    );
    let critical = r
        .minimum_margins
        .iter()
        .find(|m| m.order == "mesh A 2×" && m.mode_index == 29)
        .expect("minimum margin")
        .critical_speed_rpm;
    assert!((critical - 3160.0).abs() < 5.0, "{critical}");
    assert!(seq[0].speed_rpm < seq[1].speed_rpm && seq[1].speed_rpm < critical);
    assert!(seq[2].speed_rpm > critical && seq[3].speed_rpm > seq[2].speed_rpm);
    // Entering: below warn × required, exiting: above it plus the hysteresis.
    assert!(seq[0].speed_margin_percent > 0.0 && seq[3].speed_margin_percent < 0.0);
    println!(
        "mode 29: WARN at {:.0} rpm, ERROR at {:.0}, WARN at {:.0}, OK at {:.0}",
        seq[0].speed_rpm, seq[1].speed_rpm, seq[2].speed_rpm, seq[3].speed_rpm
    );

    // The shipped parameters thin the margins to 20 Hz of stamp time (the bag has
    // 50 Hz of speed): fewer margins messages and CSV rows, every alert transition
    // and the same minimum margins, which are taken over every assessment.
    let out20 = dir.path().join("out20");
    let r20 = run(&root().join("tests/data/runup"), &params(&[]), &out20);
    let margins20 = Bag::open(&out20)
        .expect("output bag")
        .topic("/rig/critical_speed_margins")
        .map(|t| t.message_count)
        .expect("margins topic");
    // 20 ms samples, at least 50 ms apart: every third sample (120 s · 50/3 Hz),
    // plus one per alert change.
    assert!(
        (2000..2100).contains(&margins20),
        "{margins20} margins messages in 120 s at <= 20 Hz plus alert changes"
    );
    assert_eq!(
        format!("{:?}", r20.transitions),
        format!("{:?}", r.transitions)
    );
    assert_eq!(
        format!("{:?}", r20.minimum_margins),
        format!("{:?}", r.minimum_margins)
    );
    let rows20 = std::fs::read_to_string(out20.join("margins.csv"))
        .expect("csv")
        .lines()
        .count();
    assert_eq!(rows20 as u64, margins20 + 1, "a row per margins message");
}

#[test]
fn bad_samples_are_counted_and_the_gap_goes_stale() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    let p = params(&[]);
    let r = run(&root().join("tests/data/bad_samples.mcap"), &p, &out);
    assert_eq!(diag(&r, "rejected_speed_nan"), "1");
    assert_eq!(diag(&r, "rejected_speed_infinite"), "1");
    assert_eq!(diag(&r, "rejected_speed_negative"), "1");
    assert_eq!(diag(&r, "rejected_speed_absurd"), "1");
    assert_eq!(r.decode_failures, 1, "the truncated payload");
    // The gap: no speed from 10 s (last sample 9.98 s) to 15 s: STALE stamped
    // at 9.98 + 2 = 11.98 s, cleared by the first sample at 15 s.
    let stale: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.level == LEVEL_STALE)
        .collect();
    assert!(!stale.is_empty());
    assert!(
        stale.iter().all(|t| (t.bag_time_s - 11.98).abs() < 1e-6),
        "{stale:#?}"
    );
    let back: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.previous_level == LEVEL_STALE)
        .collect();
    assert_eq!(back.len(), stale.len());
    assert!(back.iter().all(|t| (t.bag_time_s - 15.0).abs() < 1e-6));
    assert_eq!(diag(&r, "stale_events"), "1");
}

#[test]
fn a_damaged_bag_is_replayed_as_far_as_it_reads_and_the_command_fails() {
    let dir = tempfile::tempdir().expect("tmp");
    let src = std::fs::read(root().join("tests/data/coastdown.mcap")).expect("bag");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &src[..src.len() * 6 / 10]).expect("write");
    let p = params(&[]);
    let r = run(&cut, &p, &dir.path().join("out"));
    assert!(r.bag_error.is_some());
    assert!(
        r.speed_samples > 1000 && r.speed_samples < 4501,
        "{}",
        r.speed_samples
    );

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("replay")
        .arg(&cut)
        .arg("--params")
        .arg(root().join("config/monitor.params.yaml"))
        .args(["-p", "modes:=20", "--out"])
        .arg(dir.path().join("out2"))
        .output()
        .expect("run replay");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("error: the bag could only be read in part"),
        "{stderr}"
    );
    assert!(
        stderr.contains("cut.mcap"),
        "the error names the file: {stderr}"
    );
    assert!(stdout.contains("alert transitions:"), "{stdout}");
    assert!(dir.path().join("out2/margins.csv").exists());
    let _ = LEVEL_ERROR;
}

/// A copy of the steady sqlite3 run as a lone `.db3` in `dir`, edited by `sql`
/// (rosbag2 schema: `topics(id, name, type, …)`, `messages(id, topic_id, timestamp, data)`).
fn edited_db3(dir: &Path, sql: &str) -> PathBuf {
    let path = dir.join("edited.db3");
    std::fs::copy(
        root().join("tests/data/steady_sqlite3/steady_sqlite3.db3"),
        &path,
    )
    .expect("copy");
    let conn = rusqlite::Connection::open(&path).expect("open db3");
    conn.execute_batch(sql).expect("edit db3");
    path
}

fn replay_cli(bag: &Path, out: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("replay")
        .arg(bag)
        .arg("--params")
        .arg(root().join("config/monitor.params.yaml"))
        .args(["-p", "modes:=20", "--out"])
        .arg(out)
        .output()
        .expect("run replay")
}

#[test]
fn a_speed_topic_declared_as_another_type_is_refused_never_decoded() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = edited_db3(
        dir.path(),
        "UPDATE topics SET type = 'std_msgs/msg/String' WHERE name = '/rig/shaft_speed';",
    );
    let p = params(&[]);
    let port = EnginePort::from_params_cold(&p).expect("port");
    let e = replay(
        &bag,
        &p,
        Box::new(port),
        &dir.path().join("out"),
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect_err("a String speed topic must not be replayed");
    let text = e.to_string();
    for part in [
        "/rig/shaft_speed",
        "std_msgs/msg/String",
        "std_msgs/msg/Float64",
        "speed_topic_type",
    ] {
        assert!(text.contains(part), "{part} missing from: {text}");
    }
    // Named explicitly, the same check applies; the command exits non-zero.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("replay")
        .arg(&bag)
        .args(["--speed-topic", "/rig/shaft_speed", "--out"])
        .arg(dir.path().join("out2"))
        .arg("--params")
        .arg(root().join("config/monitor.params.yaml"))
        .output()
        .expect("run replay");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("declares topic /rig/shaft_speed as std_msgs/msg/String"),
        "{stderr}"
    );
    assert!(!dir.path().join("out2/margins.csv").exists());
}

#[test]
fn a_bag_recorded_in_the_root_namespace_is_picked_by_relative_name_and_type() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = edited_db3(
        dir.path(),
        "UPDATE topics SET name = '/shaft_speed' WHERE name = '/rig/shaft_speed';
         UPDATE topics SET name = '/mesh_load' WHERE name = '/rig/mesh_load';",
    );
    let out = dir.path().join("out");
    let output = replay_cli(&bag, &out);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("speed input: picked /shaft_speed [std_msgs/msg/Float64]"),
        "{stdout}"
    );
    assert!(
        stdout.contains("load input: picked /mesh_load [std_msgs/msg/Float64]"),
        "{stdout}"
    );
    let written = Bag::open(&out).expect("output bag");
    assert_eq!(
        written.topic("/shaft_speed").map(|t| t.message_count),
        Some(3001)
    );
    // In the root namespace too; thinned to 20 Hz (every third 50 Hz sample).
    assert!(written
        .topic("/critical_speed_margins")
        .is_some_and(|t| (990..1100).contains(&t.message_count)));
}

#[test]
fn two_fitting_speed_topics_are_ambiguous_and_named() {
    let dir = tempfile::tempdir().expect("tmp");
    // A second Float64 topic named …/shaft_speed in another namespace.
    let bag = edited_db3(
        dir.path(),
        "UPDATE topics SET name = '/rig2/shaft_speed' WHERE name = '/rig/mesh_load';",
    );
    let p = params(&[]);
    let port = EnginePort::from_params_cold(&p).expect("port");
    let e = replay(
        &bag,
        &p,
        Box::new(port),
        &dir.path().join("out"),
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect_err("ambiguous");
    let text = e.to_string();
    assert!(
        text.contains("/rig/shaft_speed, /rig2/shaft_speed") && text.contains("--speed-topic"),
        "{text}"
    );
}

/// Ten years of nanoseconds.
const TEN_YEARS_NS: i64 = 10 * 365 * 86_400 * 1_000_000_000;

#[test]
fn one_timestamp_ten_years_ahead_is_skipped_and_a_real_gap_is_jumped_not_ticked() {
    let dir = tempfile::tempdir().expect("tmp");
    // Message 1000 (≈ 16 s into the run) is stamped 10 years ahead: isolated, skipped.
    let bag = edited_db3(
        dir.path(),
        &format!("UPDATE messages SET timestamp = timestamp + {TEN_YEARS_NS} WHERE id = 1000;"),
    );
    let p = params(&[]);
    let r = run(&bag, &p, &dir.path().join("out"));
    assert_eq!(r.skipped_implausible, 1);
    assert_eq!(r.gaps_skipped, 0);
    assert_eq!(r.messages_read, 3602);
    assert!(
        r.notes.iter().any(|n| n.contains("implausible log time")),
        "{:?}",
        r.notes
    );
    assert!(
        (r.bag_end_ns - r.bag_start_ns) < 61_000_000_000,
        "the corrupt time is not the bag's end"
    );
    assert!(r.transitions.iter().all(|t| t.level != LEVEL_STALE));

    // Every message after id 1800 (≈ 30 s) moved 10 years on: a real gap of many
    // messages on both sides. STALE goes out once, the replay resumes at the next
    // message, and the output stays the size of the input (no tick per 100 ms of
    // the gap: that would be 3e9 diagnostics).
    let bag2 = {
        let d = dir.path().join("gap");
        std::fs::create_dir(&d).expect("dir");
        edited_db3(
            &d,
            &format!("UPDATE messages SET timestamp = timestamp + {TEN_YEARS_NS} WHERE id > 1800;"),
        )
    };
    let r = run(&bag2, &p, &dir.path().join("out2"));
    assert_eq!(r.skipped_implausible, 0);
    assert_eq!(r.gaps_skipped, 1);
    assert_eq!(diag(&r, "stale_events"), "1");
    let stale: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.level == LEVEL_STALE)
        .collect();
    assert!(!stale.is_empty());
    let resumed: Vec<_> = r
        .transitions
        .iter()
        .filter(|t| t.previous_level == LEVEL_STALE)
        .collect();
    assert_eq!(
        resumed.len(),
        stale.len(),
        "every pair resumes after the gap"
    );
    assert!(resumed.iter().all(|t| t.bag_time_s > 3e8));
    let written = Bag::open(dir.path().join("out2")).expect("output bag");
    let diagnostics = written.topic("/diagnostics").map_or(0, |t| t.message_count);
    assert!(
        (60..200).contains(&diagnostics),
        "≈ 1 Hz over 60 s of data, none in the gap: {diagnostics}"
    );
}

#[test]
fn play_refuses_a_speed_topic_declared_as_another_type_before_publishing() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = edited_db3(
        dir.path(),
        "UPDATE topics SET type = 'std_msgs/msg/String' WHERE name = '/rig/shaft_speed';",
    );
    // The check runs before any DDS participant exists; the environment still
    // keeps anything that would start on loopback.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("play")
        .arg(&bag)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DOMAIN_ID", "187")
        .output()
        .expect("run play");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    for part in [
        "/rig/shaft_speed",
        "std_msgs/msg/String",
        "std_msgs/msg/Float64",
        "speed_topic_type",
    ] {
        assert!(stderr.contains(part), "{part} missing from: {stderr}");
    }
}

/// The bundled run-up replayed with `extra` arguments into `out`.
fn replay_runup_with(extra: &[&str], out: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("replay")
        .arg(root().join("tests/data/runup"))
        .arg("--params")
        .arg(root().join("config/monitor.params.yaml"))
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run replay")
}

#[test]
fn no_verdict_is_never_a_pass() {
    let dir = tempfile::tempdir().expect("tmp");
    // The mapping mistake: the load topic named as the speed input, so the load picked
    // beside it is the same topic.
    let out = replay_runup_with(&["--speed-topic", "/rig/mesh_load"], &dir.path().join("a"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no verdict possible") && err.contains("/rig/mesh_load is picked as both"),
        "{err}"
    );
    // A load topic the bag does not have: the run goes through, judges nothing, and
    // exits 3 with the reason.
    let out = replay_runup_with(&["--load-topic", "/rig/torque"], &dir.path().join("b"));
    let (stdout, err) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(3), "{stdout}\n{err}");
    assert!(
        err.contains("no verdict: 6001 speed samples on /rig/shaft_speed but no load sample"),
        "{err}"
    );
    assert!(stdout.contains("verdict: NONE"), "{stdout}");
    // A second run into the same directory says how to go on.
    let again = replay_runup_with(&[], &dir.path().join("b"));
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{err}");
    assert!(
        err.contains("remove it, or write to another directory"),
        "{err}"
    );
}

/// The run-up's three loads (200, 600, 1000 N·m) searched ahead on a thread of their
/// own give every output the replay gives with each search run when a sample needs it.
#[test]
fn searches_run_ahead_change_no_output() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = params(&[]);
    let bag = root().join("tests/data/runup");
    let replay_with = |search_ahead: bool, out: &Path| {
        let port = EnginePort::from_params_cold(&p).expect("port");
        let options = ReplayOptions {
            search_ahead,
            ..ReplayOptions::default()
        };
        replay(&bag, &p, Box::new(port), out, &options, &mut |_, _| {}).expect("replay")
    };
    let (ahead_dir, inline_dir) = (dir.path().join("ahead"), dir.path().join("inline"));
    let ahead = replay_with(true, &ahead_dir);
    let inline = replay_with(false, &inline_dir);
    assert!(!inline.transitions.is_empty(), "the run-up raises alerts");
    assert!(
        ahead.transitions == inline.transitions,
        "alert transitions differ with searches run ahead"
    );
    // Debug text: an unknown severity is NaN, which equals nothing.
    assert!(
        format!("{:?}", ahead.minimum_margins) == format!("{:?}", inline.minimum_margins),
        "minimum margins differ with searches run ahead"
    );
    let csv = |d: &Path| std::fs::read(d.join("margins.csv")).expect("margins.csv");
    assert!(
        csv(&ahead_dir) == csv(&inline_dir),
        "margins.csv differs with searches run ahead"
    );
    let searches = |r: &ReplayReport| diag(r, "critical_searches").to_string();
    assert_eq!(searches(&ahead), "3", "one search per load");
    assert_eq!(searches(&ahead), searches(&inline));
}
