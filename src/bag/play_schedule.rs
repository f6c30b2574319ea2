//! The `ros2 bag play` timing rules as a pure schedule: no DDS, no clocks.
//!
//! Playback starts at bag start + `start_offset_s`; a message logged at
//! `log_time` is due `(log_time - (bag_start + offset)) / rate` after the
//! playback start; messages before the offset are skipped; with `loop` the
//! bag restarts from the offset right after its last message (late messages
//! are sent at once by the player, none are dropped — that is the driver's
//! job). [`PlaySchedule`] applies them to a slice of messages;
//! [`StreamTiming`] applies the same rules to a bag read as a stream in
//! log-time order, one pass after the other, which is what the player does
//! so that a long bag is never held in memory.
//!
//! Also owns the per-topic playback QoS choice.

use std::collections::HashSet;

use super::qos::QosProfile;
use super::reader::RawMessage;

/// What the schedule needs of a message.
pub trait PlayItem {
    /// Topic name.
    fn topic(&self) -> &str;
    /// Log time, ns since epoch.
    fn log_time_ns(&self) -> i64;
}

impl PlayItem for RawMessage {
    fn topic(&self) -> &str {
        &self.topic
    }
    fn log_time_ns(&self) -> i64 {
        self.log_time_ns
    }
}

impl PlayItem for (&str, i64) {
    fn topic(&self) -> &str {
        self.0
    }
    fn log_time_ns(&self) -> i64 {
        self.1
    }
}

/// Options of `ros2 bag play` that shape the timing.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayOptions {
    /// Playback rate (`--rate`), > 0; 2 plays twice as fast.
    pub rate: f64,
    /// Seconds after the bag start to begin (`--start-offset`), >= 0.
    pub start_offset_s: f64,
    /// Restart from the offset after the last message (`--loop`).
    pub loop_playback: bool,
    /// Topics to play (`--topics`); `None` plays all.
    pub topics: Option<HashSet<String>>,
}

impl Default for PlayOptions {
    fn default() -> Self {
        Self {
            rate: 1.0,
            start_offset_s: 0.0,
            loop_playback: false,
            topics: None,
        }
    }
}

/// Why options cannot make a schedule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlayError {
    /// Rate not a finite positive number.
    #[error("play rate must be finite and > 0, got {0}")]
    BadRate(f64),
    /// Offset negative or not finite.
    #[error("start offset must be finite and >= 0 s, got {0} s")]
    BadOffset(f64),
}

/// One message's place in the playback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScheduledMessage {
    /// Index of the message in the slice given to [`PlaySchedule::new`].
    pub index: usize,
    /// When it is due, ns after the playback start (wall clock).
    pub due_ns: i64,
    /// Pass through the bag, 0 for the first (counts loops).
    pub pass: u64,
}

/// Iterator of [`ScheduledMessage`]s in due order; endless with `loop`
/// (unless nothing is left to play).
#[derive(Debug, Clone)]
pub struct PlaySchedule {
    /// (index, log time) of the messages played, sorted by log time.
    selected: Vec<(usize, i64)>,
    start_ns: i64,
    rate: f64,
    pass_length_ns: i64,
    loop_playback: bool,
    position: usize,
    pass: u64,
}

impl PlaySchedule {
    /// Builds the schedule of `messages` (any order; the bag start is their
    /// earliest log time over all topics, as in the bag's metadata).
    pub fn new<M: PlayItem>(messages: &[M], options: &PlayOptions) -> Result<Self, PlayError> {
        if !(options.rate.is_finite() && options.rate > 0.0) {
            return Err(PlayError::BadRate(options.rate));
        }
        if !(options.start_offset_s.is_finite() && options.start_offset_s >= 0.0) {
            return Err(PlayError::BadOffset(options.start_offset_s));
        }
        let bag_start_ns = messages
            .iter()
            .map(PlayItem::log_time_ns)
            .min()
            .unwrap_or(0);
        // Offset in ns; saturating so a huge offset skips everything.
        let offset_ns = (options.start_offset_s * 1e9).round();
        let offset_ns = if offset_ns >= i64::MAX as f64 {
            i64::MAX
        } else {
            offset_ns as i64
        };
        let start_ns = bag_start_ns.saturating_add(offset_ns);
        let mut selected: Vec<(usize, i64)> = messages
            .iter()
            .enumerate()
            .filter(|(_, m)| m.log_time_ns() >= start_ns)
            .filter(|(_, m)| {
                options
                    .topics
                    .as_ref()
                    .is_none_or(|topics| topics.contains(m.topic()))
            })
            .map(|(i, m)| (i, m.log_time_ns()))
            .collect();
        selected.sort_by_key(|&(i, t)| (t, i));
        let last_ns = selected.last().map_or(start_ns, |&(_, t)| t);
        let mut schedule = Self {
            selected,
            start_ns,
            rate: options.rate,
            pass_length_ns: 0,
            loop_playback: options.loop_playback,
            position: 0,
            pass: 0,
        };
        schedule.pass_length_ns = schedule.due_in_pass(last_ns);
        Ok(schedule)
    }

    fn due_in_pass(&self, log_time_ns: i64) -> i64 {
        let since_start = (i128::from(log_time_ns) - i128::from(self.start_ns)) as f64;
        (since_start / self.rate).round() as i64
    }

    /// Number of messages in one pass.
    pub fn messages_per_pass(&self) -> usize {
        self.selected.len()
    }

    /// Playback length of one pass, ns (start to last message).
    pub fn pass_length_ns(&self) -> i64 {
        self.pass_length_ns
    }

    /// Bag time where playback starts (bag start + offset), ns since epoch.
    pub fn start_log_time_ns(&self) -> i64 {
        self.start_ns
    }
}

impl Iterator for PlaySchedule {
    type Item = ScheduledMessage;

    fn next(&mut self) -> Option<ScheduledMessage> {
        if self.selected.is_empty() {
            return None;
        }
        if self.position == self.selected.len() {
            if !self.loop_playback {
                return None;
            }
            self.position = 0;
            self.pass += 1;
        }
        let (index, log_time_ns) = self.selected[self.position];
        self.position += 1;
        let pass_offset = i64::try_from(self.pass)
            .unwrap_or(i64::MAX)
            .saturating_mul(self.pass_length_ns);
        Some(ScheduledMessage {
            index,
            due_ns: pass_offset.saturating_add(self.due_in_pass(log_time_ns)),
            pass: self.pass,
        })
    }
}

/// The rules of [`PlaySchedule`] for messages arriving one by one in
/// log-time order, pass after pass (the caller re-reads the bag for each):
/// the first message of the first pass fixes the bag start.
#[derive(Debug, Clone)]
pub struct StreamTiming {
    rate: f64,
    offset_ns: i64,
    topics: Option<HashSet<String>>,
    loop_playback: bool,
    start_ns: Option<i64>,
    pass: u64,
    pass_offset_ns: i64,
    last_due_in_pass_ns: Option<i64>,
}

impl StreamTiming {
    /// Checks the options as [`PlaySchedule::new`] does.
    pub fn new(options: &PlayOptions) -> Result<Self, PlayError> {
        if !(options.rate.is_finite() && options.rate > 0.0) {
            return Err(PlayError::BadRate(options.rate));
        }
        if !(options.start_offset_s.is_finite() && options.start_offset_s >= 0.0) {
            return Err(PlayError::BadOffset(options.start_offset_s));
        }
        let offset_ns = (options.start_offset_s * 1e9).round();
        Ok(StreamTiming {
            rate: options.rate,
            offset_ns: if offset_ns >= i64::MAX as f64 {
                i64::MAX
            } else {
                offset_ns as i64
            },
            topics: options.topics.clone(),
            loop_playback: options.loop_playback,
            start_ns: None,
            pass: 0,
            pass_offset_ns: 0,
            last_due_in_pass_ns: None,
        })
    }

    /// When the next message of the stream is due, ns after the playback
    /// start, and in which pass; `None` when it is not played (before the
    /// offset, or a topic not selected).
    pub fn due(&mut self, topic: &str, log_time_ns: i64) -> Option<(i64, u64)> {
        let start_ns = *self
            .start_ns
            .get_or_insert_with(|| log_time_ns.saturating_add(self.offset_ns));
        if log_time_ns < start_ns || self.topics.as_ref().is_some_and(|t| !t.contains(topic)) {
            return None;
        }
        let since_start = (i128::from(log_time_ns) - i128::from(start_ns)) as f64;
        let due_in_pass = (since_start / self.rate).round() as i64;
        self.last_due_in_pass_ns = Some(due_in_pass);
        Some((self.pass_offset_ns.saturating_add(due_in_pass), self.pass))
    }

    /// The stream of one pass ended: true when another pass follows (with
    /// `loop`, when the pass played something), which then starts right
    /// after this pass's last message.
    pub fn next_pass(&mut self) -> bool {
        let Some(length) = self.last_due_in_pass_ns.take() else {
            return false;
        };
        if !self.loop_playback {
            return false;
        }
        self.pass += 1;
        self.pass_offset_ns = self.pass_offset_ns.saturating_add(length);
        true
    }
}

/// The QoS `ros2 bag play` offers on a topic: the recorded profile when all
/// recorded publishers offered the same one, else reliable, volatile,
/// keep-last 10.
pub fn playback_qos(offered: &[QosProfile]) -> QosProfile {
    match offered.split_first() {
        Some((first, rest)) if rest.iter().all(|p| p == first) => *first,
        _ => QosProfile::reliable_volatile(10),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qos_choice() {
        let latched = QosProfile::reliable_transient_local(1);
        assert_eq!(playback_qos(&[latched, latched]), latched);
        assert_eq!(
            playback_qos(&[latched, QosProfile::best_effort(5)]),
            QosProfile::reliable_volatile(10)
        );
        assert_eq!(playback_qos(&[]), QosProfile::reliable_volatile(10));
    }

    #[test]
    fn rejects_bad_options() {
        let m = [("/a", 0i64)];
        let bad_rate = PlayOptions {
            rate: 0.0,
            ..PlayOptions::default()
        };
        assert_eq!(
            PlaySchedule::new(&m, &bad_rate).unwrap_err(),
            PlayError::BadRate(0.0)
        );
        let bad_offset = PlayOptions {
            start_offset_s: -1.0,
            ..PlayOptions::default()
        };
        assert!(PlaySchedule::new(&m, &bad_offset).is_err());
    }

    #[test]
    fn stream_timing_gives_the_schedule_of_the_whole_bag() {
        let topics = ["/a", "/b", "/c"];
        // Log times in order with ties, three topics, irregular spacing.
        let messages: Vec<(&str, i64)> = (0..200i64)
            .map(|k| {
                (
                    topics[(k * 7 % 3) as usize],
                    1_000 + k * k * 13 % 9_973 + k * 50_000,
                )
            })
            .collect();
        let mut sorted = messages.clone();
        sorted.sort_by_key(|m| m.1);
        for (rate, offset_s, looped, only) in [
            (1.0, 0.0, false, None),
            (2.5, 0.003, true, None),
            (0.5, 0.0015, true, Some("/b")),
            (1.0, 100.0, true, None),
        ] {
            let options = PlayOptions {
                rate,
                start_offset_s: offset_s,
                loop_playback: looped,
                topics: only.map(|t: &str| HashSet::from([t.to_string()])),
            };
            let expected: Vec<(i64, u64)> = PlaySchedule::new(&sorted, &options)
                .unwrap()
                .take(3 * sorted.len())
                .map(|s| (s.due_ns, s.pass))
                .collect();
            let mut timing = StreamTiming::new(&options).unwrap();
            let mut got = Vec::new();
            'passes: loop {
                for (topic, t) in &sorted {
                    if let Some(d) = timing.due(topic, *t) {
                        got.push(d);
                        if got.len() == expected.len() {
                            break 'passes;
                        }
                    }
                }
                if !timing.next_pass() {
                    break;
                }
            }
            assert_eq!(
                got, expected,
                "rate {rate}, offset {offset_s}, loop {looped}"
            );
        }
    }
}
