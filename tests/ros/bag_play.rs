//! The `ros2 bag play` schedule: due times with rate, start offset, loop and
//! topic filter, on synthetic times and on a recorded test bag.

use std::collections::HashSet;
use std::path::PathBuf;

use geared_rotor_monitor::bag::{Bag, PlayOptions, PlaySchedule, ScheduledMessage};

const S: i64 = 1_000_000_000;

fn times() -> Vec<(&'static str, i64)> {
    // Bag start at 100 s; speed every 1 s from 100 to 104 s, one load at 102.5 s.
    vec![
        ("/speed", 100 * S),
        ("/speed", 101 * S),
        ("/speed", 102 * S),
        ("/load", 102 * S + S / 2),
        ("/speed", 103 * S),
        ("/speed", 104 * S),
    ]
}

#[test]
fn rate_two_halves_the_due_times() {
    let msgs = times();
    let options = PlayOptions {
        rate: 2.0,
        ..PlayOptions::default()
    };
    let schedule: Vec<ScheduledMessage> = PlaySchedule::new(&msgs, &options)
        .expect("schedule")
        .collect();
    let due: Vec<i64> = schedule.iter().map(|s| s.due_ns).collect();
    assert_eq!(due, [0, S / 2, S, S + S / 4, 3 * S / 2, 2 * S]);
    assert_eq!(
        schedule.iter().map(|s| s.index).collect::<Vec<_>>(),
        [0, 1, 2, 3, 4, 5]
    );
    assert!(schedule.iter().all(|s| s.pass == 0));
}

#[test]
fn offset_skips_earlier_messages_and_shifts_the_start() {
    let msgs = times();
    let options = PlayOptions {
        rate: 2.0,
        start_offset_s: 1.5,
        ..PlayOptions::default()
    };
    let schedule = PlaySchedule::new(&msgs, &options).expect("schedule");
    assert_eq!(schedule.start_log_time_ns(), 101 * S + S / 2);
    assert_eq!(schedule.messages_per_pass(), 4);
    // (log - 101.5 s) / 2
    let got: Vec<(usize, i64)> = schedule.map(|s| (s.index, s.due_ns)).collect();
    assert_eq!(
        got,
        [(2, S / 4), (3, S / 2), (4, 3 * S / 4), (5, 5 * S / 4)]
    );
}

#[test]
fn loop_restarts_from_the_offset() {
    let msgs = times();
    let options = PlayOptions {
        rate: 1.0,
        start_offset_s: 2.0,
        loop_playback: true,
        topics: Some(HashSet::from(["/speed".to_string()])),
    };
    let schedule = PlaySchedule::new(&msgs, &options).expect("schedule");
    // Speed at 102, 103, 104 s; one pass lasts 2 s.
    assert_eq!(schedule.pass_length_ns(), 2 * S);
    let got: Vec<(usize, i64, u64)> = schedule
        .take(7)
        .map(|s| (s.index, s.due_ns, s.pass))
        .collect();
    assert_eq!(
        got,
        [
            (2, 0, 0),
            (4, S, 0),
            (5, 2 * S, 0),
            (2, 2 * S, 1),
            (4, 3 * S, 1),
            (5, 4 * S, 1),
            (2, 4 * S, 2),
        ]
    );
}

#[test]
fn offset_past_the_end_plays_nothing_even_when_looping() {
    let msgs = times();
    let options = PlayOptions {
        start_offset_s: 10.0,
        loop_playback: true,
        ..PlayOptions::default()
    };
    assert_eq!(
        PlaySchedule::new(&msgs, &options)
            .expect("schedule")
            .count(),
        0
    );
}

#[test]
fn schedule_of_a_recorded_bag() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/steady.mcap");
    let (messages, error) = Bag::open(path).expect("open").read_all();
    assert!(error.is_none());
    let options = PlayOptions {
        rate: 2.0,
        start_offset_s: 30.0,
        loop_playback: false,
        topics: Some(HashSet::from(["/rig/mesh_load".to_string()])),
    };
    let schedule: Vec<ScheduledMessage> = PlaySchedule::new(&messages, &options)
        .expect("schedule")
        .collect();
    // Load at 10 Hz from 30 s to 60 s inclusive: 301 messages over 15 s of playback.
    assert_eq!(schedule.len(), 301);
    assert_eq!(schedule[0].due_ns, 0);
    assert_eq!(schedule[1].due_ns, 50_000_000);
    assert_eq!(schedule[300].due_ns, 15 * S);
    assert!(schedule
        .iter()
        .all(|s| &*messages[s.index].topic == "/rig/mesh_load"));
    assert!(schedule.windows(2).all(|w| w[0].due_ns <= w[1].due_ns));
}
