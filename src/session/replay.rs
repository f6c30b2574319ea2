//! Offline replay behind `geared_rotor_monitor replay`: a bag through a
//! [`MonitorPort`] (the same engine the node runs), as fast as the CPU
//! allows, into an output bag and a CSV.
//!
//! Owns: the replay's loop — picking the input topics, reading the bag in
//! log-time order (skipping implausible log times), synthesising the node's
//! ticks on bag time (never through a gap longer than the stale timeout),
//! calling the port in-line — and its sink (`BagSink`): the input topics
//! and the outputs (`<ns>/modal_state`, `<ns>/critical_speed_margins`,
//! `<ns>/critical_speed_alerts`, `/diagnostics`) written to an MCAP bag
//! directory, `margins.csv` beside it, and the report (alert transitions,
//! minimum margin per critical speed). With a vibration topic
//! ([`ReplayOptions::vibration`]) it also pairs each amplitude sample with the
//! latest speed (and load) accepted before it, bins them
//! ([`crate::analysis::resonance_peaks`] finds the peaks) and writes
//! `resonances.csv`. Everything between an input and an
//! output — decoding by declared type, the stamp rule (header stamp when
//! present, else the message's log time standing in for the node's receipt
//! time), counters, `/diagnostics` — is the node's, in [`MonitorSession`].
//!
//! Output messages are logged at the log time of the input (or tick) that
//! produced them. A damaged bag is replayed as far as it could be read and
//! its error returned in the report.
//!
//! Must not: use DDS or clocks for anything that decides (the wall time in
//! the report is measured by the caller).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::live::Pacer;
use super::live::{LiveReplay, LiveView};
use super::monitor_session::{
    topics, InputKind, InputMsg, Mirrored, MonitorSession, OutputMirror, OutputSink, OutputTopic,
    Severity, ShellHealth, TICK_PERIOD_NS,
};
use super::port::{MonitorPort, PortOutput};
use crate::analysis::resonance_peaks::{PeakRule, ResonancePeak, RunUp, RunUpBins};
use crate::bag::reader::Bag;
use crate::bag::writer::{BagWriter, TopicId};
use crate::bag::BagError;
use crate::msgs::{
    CriticalSpeedAlerts, CriticalSpeedMargins, DiagnosticArray, Float32, Float64, ModalState,
    RosMessage,
};
use crate::params::MonitorParams;

/// Replay settings.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// Bag topic of the speed input; `None`: the one topic named `…/shaft_speed`
    /// of the configured speed type (see [`pick_topic`]).
    pub speed_topic: Option<String>,
    /// Bag topic of the load input; `None`: the one topic named `…/mesh_load` of
    /// the configured load type (in the speed topic's namespace when several).
    pub load_topic: Option<String>,
    /// Namespace of the output topics; `None`: the speed topic's namespace.
    pub output_namespace: Option<String>,
    /// Node name used in `/diagnostics` status names.
    pub node_name: String,
    /// A live view of the outputs while the bag is replayed (`replay --live`).
    pub live: Option<LiveReplay>,
    /// A vibration amplitude topic whose resonance peaks against speed go to
    /// `resonances.csv` (`replay --vibration-topic`).
    pub vibration: Option<VibrationInput>,
    /// Read the bag's loads first and let the port run their critical-speed searches
    /// ahead, beside the samples before them ([`MonitorPort::search_ahead`]); the
    /// outputs are the same either way. Default true.
    pub search_ahead: bool,
}

/// The vibration amplitude input of a run-up and how its peaks are reported.
#[derive(Clone, Debug, PartialEq)]
pub struct VibrationInput {
    /// Bag topic of the amplitude: one of [`VIBRATION_TYPES`].
    pub topic: String,
    /// Excitation order written as each peak's `critical_order` (a name of the
    /// model's orders, checked by the caller).
    pub order: String,
    /// Width of the speed bins, rpm.
    pub bin_width_rpm: f64,
}

/// Message types a vibration amplitude topic may have.
pub const VIBRATION_TYPES: [&str; 2] = ["std_msgs/msg/Float64", "std_msgs/msg/Float32"];

/// The resonance peaks of a replay's vibration topic.
#[derive(Clone, Debug)]
pub struct ResonanceReport {
    /// The vibration topic.
    pub topic: String,
    /// The order written as `critical_order`.
    pub order: String,
    /// Bin width, rpm.
    pub bin_width_rpm: f64,
    /// `resonances.csv`.
    pub csv_path: PathBuf,
    /// Vibration messages read.
    pub messages: u64,
    /// Of those, before the first speed sample (no speed to pair with).
    pub before_speed: u64,
    /// Of those, undecodable, or not a finite amplitude ≥ 0.
    pub unusable: u64,
    /// The run-up: sweep, background and peaks.
    pub run_up: RunUp,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            speed_topic: None,
            load_topic: None,
            output_namespace: None,
            node_name: crate::params::DEFAULT_NODE_NAME.into(),
            live: None,
            vibration: None,
            search_ahead: true,
        }
    }
}

/// One alert level change.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// Stamp of the change, ns.
    pub stamp_ns: i64,
    /// Seconds since the bag start.
    pub bag_time_s: f64,
    /// Order name.
    pub order: String,
    /// Mode index.
    pub mode_index: u32,
    /// Level before.
    pub previous_level: u8,
    /// Level now.
    pub level: u8,
    /// Speed at the change, rpm.
    pub speed_rpm: f64,
    /// Margin at the change, %.
    pub speed_margin_percent: f64,
    /// The alert's line.
    pub message: String,
}

/// The changes carried by one alerts message.
pub fn transitions_of(alerts: &CriticalSpeedAlerts, bag_start_ns: i64) -> Vec<Transition> {
    let stamp_ns = alerts.header.stamp.to_nanos();
    alerts
        .alerts
        .iter()
        .filter(|a| a.changed)
        .map(|a| Transition {
            stamp_ns,
            bag_time_s: stamp_ns.saturating_sub(bag_start_ns) as f64 * 1e-9,
            order: a.order.clone(),
            mode_index: a.mode_index,
            previous_level: a.previous_level,
            level: a.level,
            speed_rpm: a.speed_rpm,
            speed_margin_percent: a.speed_margin_percent,
            message: a.message.clone(),
        })
        .collect()
}

/// Smallest |margin| seen for one (order, mode) with a critical speed.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MinimumMargin {
    /// Order name.
    pub order: String,
    /// Mode index.
    pub mode_index: u32,
    /// The critical speed then, rpm.
    pub critical_speed_rpm: f64,
    /// Signed margin of smallest magnitude, %.
    pub speed_margin_percent: f64,
    /// Required margin then, %.
    pub required_margin_percent: f64,
    /// When, s since the bag start.
    pub bag_time_s: f64,
    /// Speed then, rpm.
    pub speed_rpm: f64,
    /// Worst level the pair reached over the run (`LEVEL_*`).
    pub worst_level: u8,
    /// `EXCITATION_*` of the crossing at the closest approach.
    pub excitation: u8,
    /// Its severity over the reference then (NaN when unknown).
    pub severity_ratio: f64,
    /// Its severity in words then (empty when unknown).
    pub severity: String,
}

/// What a replay did.
#[derive(Clone, Debug, Default)]
pub struct ReplayReport {
    /// First log time of the bag, ns.
    pub bag_start_ns: i64,
    /// Last log time processed, ns.
    pub bag_end_ns: i64,
    /// Messages read.
    pub messages_read: u64,
    /// Speed and load samples given to the port.
    pub speed_samples: u64,
    /// Load samples given to the port.
    pub load_samples: u64,
    /// Input messages that could not be decoded (or lacked the joint).
    pub decode_failures: u64,
    /// Output messages written.
    pub outputs_written: u64,
    /// Every alert change, in order.
    pub transitions: Vec<Transition>,
    /// Per (order, mode) with a critical speed.
    pub minimum_margins: Vec<MinimumMargin>,
    /// The bag could only be read in part.
    pub bag_error: Option<String>,
    /// Output bag directory.
    pub out_dir: PathBuf,
    /// The CSV.
    pub csv_path: PathBuf,
    /// Notes (e.g. input topics missing from the bag).
    pub notes: Vec<String>,
    /// The port's diagnostics key/values at the end.
    pub final_diagnostics: Vec<(String, String)>,
    /// The bag topic read as the speed input.
    pub speed_topic: String,
    /// The bag topic read as the load input, if the bag has one.
    pub load_topic: Option<String>,
    /// Messages skipped because their log time lies before an earlier one's.
    pub skipped_out_of_order: u64,
    /// Messages skipped because their log time is implausible (negative, or an
    /// isolated message more than [`PLAUSIBLE_GAP_NS`] away from its neighbours).
    pub skipped_implausible: u64,
    /// Silences longer than the stale timeout that the ticks jumped over.
    pub gaps_skipped: u64,
    /// The resonance peaks, when a vibration topic was given.
    pub resonances: Option<ResonanceReport>,
    /// Stamp time at each committed worst level (`LEVEL_*` index: OK, WARN, ERROR,
    /// STALE), s: from each alerts message to the next, the last to the bag's end.
    pub time_at_level_s: [f64; 4],
    /// Margins messages by their worst level (`LEVEL_*` index).
    pub margins_at_level: [u64; 4],
}

impl ReplayReport {
    /// Why the engine never judged the run (no margins message at all), in words;
    /// None when it did. A run without a verdict is never a pass.
    pub fn no_verdict(&self) -> Option<String> {
        if self.margins_at_level.iter().sum::<u64>() > 0 {
            return None;
        }
        let load = self.load_topic.as_deref().unwrap_or("(none)");
        Some(if self.speed_samples == 0 {
            format!("no speed sample on {}", self.speed_topic)
        } else if self.load_topic.is_none() || self.load_samples == 0 {
            format!(
                "{} speed samples on {} but no load sample on {load}: no assessment without a load",
                self.speed_samples, self.speed_topic
            )
        } else {
            format!(
                "{} speed samples on {} and {} load samples on {load}, but the engine judged \
                 none of them (no sample it accepted as a valid operating point; see the \
                 input counters)",
                self.speed_samples, self.speed_topic, self.load_samples
            )
        })
    }
}

/// A message farther than this (1 day) from both its neighbours in log time is
/// taken for a corrupt timestamp and skipped: no recording pauses a day for one
/// message. Two parts of a bag a day apart, each of more than one message, are kept
/// (and the gap between them costs nothing: ticks never run through a gap).
pub const PLAUSIBLE_GAP_NS: i64 = 86_400_000_000_000;

/// What [`time_check`] says about one message's log time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeCheck {
    /// In order and plausible.
    Accept,
    /// Before the last accepted message.
    OutOfOrder,
    /// Negative, or isolated by more than [`PLAUSIBLE_GAP_NS`] on both sides.
    Implausible,
}

/// Judges the log time `t` of a message given the last accepted one and the next
/// message's (bag order).
pub fn time_check(t: i64, last_accepted: Option<i64>, next: Option<i64>) -> TimeCheck {
    if t < 0 {
        return TimeCheck::Implausible;
    }
    if last_accepted.is_some_and(|p| t < p) {
        return TimeCheck::OutOfOrder;
    }
    let far = |other: i64| t.abs_diff(other) > PLAUSIBLE_GAP_NS as u64;
    let isolated = match (last_accepted, next) {
        (None, None) => false,
        (Some(p), None) => far(p),
        (None, Some(n)) => far(n),
        (Some(p), Some(n)) => far(p) && far(n),
    };
    if isolated {
        TimeCheck::Implausible
    } else {
        TimeCheck::Accept
    }
}

fn secs_to_ns(s: f64) -> i64 {
    // Parameters are validated finite and positive; `as` saturates anyway.
    (s * 1e9).round() as i64
}

/// Why a replay could not run.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// Opening the input or writing the output bag.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// The live view (`--live`) could not be started.
    #[error("live view: {0}")]
    Live(String),
    /// Writing margins.csv.
    #[error("cannot write {}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The bag has no speed topic of that name.
    #[error("the bag {} has no topic {topic} (topics: {known})", bag.display())]
    MissingTopic {
        /// Bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// Its topics.
        known: String,
    },
    /// The speed and the load input are one topic (a mapping mistake: one signal
    /// would be read as both).
    #[error(
        "no verdict possible: in the bag {} {topic} is picked as both the speed and the load \
         input; name the other \
         one with --speed-topic / --load-topic (topics: {known})",
        bag.display()
    )]
    SameTopic {
        /// Bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// Its topics.
        known: String,
    },
    /// An input topic's declared type is not the configured input type.
    #[error(
        "the bag {} declares topic {topic} as {found}, but the monitor is configured for {expected} ({parameter}); \
         set -p {parameter}:=<type> or pick another topic"
    , bag.display())]
    WrongType {
        /// Bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// Its declared type.
        found: String,
        /// The configured type.
        expected: String,
        /// The parameter that configures it.
        parameter: &'static str,
    },
    /// The vibration topic's declared type is not an amplitude type.
    #[error(
        "the bag {} declares the vibration topic {topic} as {found}, but --vibration-topic takes {expected}",
        bag.display()
    )]
    VibrationType {
        /// Bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// Its declared type.
        found: String,
        /// The accepted types.
        expected: String,
    },
    /// The vibration topic is one of the monitor's inputs.
    #[error("the vibration topic {topic} of {} is the monitor's {input} input; name the amplitude topic", bag.display())]
    VibrationIsInput {
        /// Bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// `speed` or `load`.
        input: &'static str,
    },
    /// A setting of the vibration input is not usable.
    #[error("--vibration-topic: {0}")]
    Vibration(String),
    /// Several topics fit an input and none was named.
    #[error(
        "the bag {} has several {expected} topics named …/{relative}: {candidates}; name one with --{flag}",
        bag.display()
    )]
    Ambiguous {
        /// Bag.
        bag: PathBuf,
        /// Relative name looked for.
        relative: &'static str,
        /// The configured type.
        expected: String,
        /// The fitting topics.
        candidates: String,
        /// The command-line flag that names one.
        flag: &'static str,
    },
}

/// One input of the monitor, as [`pick_topic`] looks for it.
#[derive(Clone, Copy, Debug)]
pub struct InputSpec {
    /// Relative topic name of the node's subscription (`shaft_speed`).
    pub relative: &'static str,
    /// Configured message type (`std_msgs/msg/Float64`).
    pub expected_type: &'static str,
    /// Parameter configuring the type (`speed_topic_type`).
    pub parameter: &'static str,
    /// Command-line flag naming the topic (`speed-topic`).
    pub flag: &'static str,
}

/// The bag topic an input reads, checked by declared type.
///
/// `named`: the caller's topic; it must exist and every entry of that name must
/// declare `spec.expected_type`. `None`: the topics whose last name segment is
/// `spec.relative`; of those with the expected type, the only one — or the only one
/// in `prefer_namespace` — is picked. `Ok(None)` when nothing of that relative name
/// exists (the caller decides whether the input is required); a mismatching type is
/// always an error, never a decode.
pub fn pick_topic(
    bag: &Bag,
    bag_path: &Path,
    named: Option<&str>,
    spec: InputSpec,
    prefer_namespace: Option<&str>,
) -> Result<Option<String>, ReplayError> {
    let wrong = |topic: &str, found: &str| ReplayError::WrongType {
        bag: bag_path.to_path_buf(),
        topic: topic.to_string(),
        found: found.to_string(),
        expected: spec.expected_type.to_string(),
        parameter: spec.parameter,
    };
    if let Some(name) = named {
        let entries: Vec<_> = bag.topics().iter().filter(|t| t.name == name).collect();
        if let Some(t) = entries.iter().find(|t| t.type_name != spec.expected_type) {
            return Err(wrong(name, &t.type_name));
        }
        return Ok((!entries.is_empty()).then(|| name.to_string()));
    }
    let relative: Vec<_> = bag
        .topics()
        .iter()
        .filter(|t| t.name.rsplit('/').next() == Some(spec.relative))
        .collect();
    let fitting: Vec<&str> = relative
        .iter()
        .filter(|t| t.type_name == spec.expected_type)
        .map(|t| t.name.as_str())
        .collect();
    match fitting.as_slice() {
        [] => match relative.first() {
            Some(t) => Err(wrong(&t.name, &t.type_name)),
            None => Ok(None),
        },
        [one] => Ok(Some((*one).to_string())),
        several => {
            let preferred: Vec<&&str> = several
                .iter()
                .filter(|n| Some(namespace_of(n).as_str()) == prefer_namespace)
                .collect();
            match preferred.as_slice() {
                [one] => Ok(Some((**one).to_string())),
                _ => Err(ReplayError::Ambiguous {
                    bag: bag_path.to_path_buf(),
                    relative: spec.relative,
                    expected: spec.expected_type.to_string(),
                    candidates: several.join(", "),
                    flag: spec.flag,
                }),
            }
        }
    }
}

fn namespace_of(topic: &str) -> String {
    match topic.rfind('/') {
        Some(0) | None => String::new(),
        Some(i) => topic[..i].to_string(),
    }
}

struct Outputs {
    modal: TopicId,
    margins: TopicId,
    alerts: TopicId,
    diagnostics: TopicId,
}

/// A map keyed by (order, mode index) in that order, looked up by `&str`: the
/// margins of every sample are looked up, and a key is built only for a new pair.
struct PairMap<V> {
    /// Sorted by order name.
    by_order: Vec<(String, BTreeMap<u32, V>)>,
    len: usize,
}

impl<V> Default for PairMap<V> {
    fn default() -> Self {
        PairMap {
            by_order: Vec::new(),
            len: 0,
        }
    }
}

impl<V> PairMap<V> {
    fn len(&self) -> usize {
        self.len
    }

    fn get_or_insert_with(&mut self, order: &str, mode: u32, make: impl FnOnce() -> V) -> &mut V {
        let i = match (self.by_order).binary_search_by(|(o, _)| o.as_str().cmp(order)) {
            Ok(i) => i,
            Err(i) => {
                self.by_order
                    .insert(i, (order.to_string(), BTreeMap::new()));
                i
            }
        };
        let modes = &mut self.by_order[i].1;
        if !modes.contains_key(&mode) {
            self.len += 1;
        }
        modes.entry(mode).or_insert_with(make)
    }

    fn iter(&self) -> impl Iterator<Item = ((&str, u32), &V)> {
        (self.by_order.iter())
            .flat_map(|(o, modes)| modes.iter().map(move |(m, v)| ((o.as_str(), *m), v)))
    }

    fn into_values(self) -> impl Iterator<Item = V> {
        (self.by_order.into_iter()).flat_map(|(_, modes)| modes.into_values())
    }
}

/// margins.csv, built in two passes so memory stays flat however long the
/// bag: its columns (one per (order, mode) with a critical speed) are known
/// only at the end, so each row goes first to a spool file beside it as
/// `stamp speed load worst col:margin:level ...` (Rust's shortest exact
/// float text), and [`Csv::write`] turns the spool into the table.
struct Csv {
    columns: PairMap<usize>,
    spool_path: PathBuf,
    spool: Option<std::io::BufWriter<std::fs::File>>,
    error: Option<std::io::Error>,
}

impl Csv {
    fn new(spool_path: PathBuf) -> Csv {
        Csv {
            columns: PairMap::default(),
            spool_path,
            spool: None,
            error: None,
        }
    }

    fn add(&mut self, m: &CriticalSpeedMargins) {
        use std::fmt::Write as _;
        if self.error.is_some() {
            return;
        }
        let mut line = format!(
            "{} {} {} {}",
            m.header.stamp.to_nanos(),
            m.speed_rpm,
            m.load_nm,
            m.worst_level
        );
        // Critical-speed pairs and coverage pairs (no mode: the order is not covered).
        for p in m
            .margins
            .iter()
            .filter(|p| p.has_critical_speed || p.mode_index == super::engine_port::NO_MODE)
        {
            let n = self.columns.len();
            let col = *self
                .columns
                .get_or_insert_with(&p.order, p.mode_index, || n);
            let _ = write!(
                line,
                " {col}:{}:{}:{}",
                p.speed_margin_percent, p.level, p.severity_ratio
            );
        }
        let result = (|| {
            if self.spool.is_none() {
                self.spool = Some(std::io::BufWriter::new(std::fs::File::create(
                    &self.spool_path,
                )?));
            }
            match self.spool.as_mut() {
                Some(f) => writeln!(f, "{line}"),
                None => Ok(()),
            }
        })();
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn write(mut self, path: &Path, bag_start_ns: i64) -> std::io::Result<()> {
        use std::io::BufRead;
        if let Some(e) = self.error.take() {
            let _ = std::fs::remove_file(&self.spool_path);
            return Err(e);
        }
        if let Some(mut spool) = self.spool.take() {
            spool.flush()?;
        }
        let bad =
            |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_string());
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        // Columns in (order, mode) order; cells refer to first-seen positions.
        let order: Vec<((&str, u32), &usize)> = self.columns.iter().collect();
        let mut position = vec![0usize; self.columns.len()];
        write!(f, "time_s,stamp_ns,speed_rpm,load_nm,worst_level")?;
        for (i, ((o, mode), col)) in order.iter().enumerate() {
            position[**col] = i;
            let name = if *mode == super::engine_port::NO_MODE {
                format!("{o} coverage")
            } else {
                format!("{o} mode {mode}")
            }
            .replace(',', " ");
            write!(
                f,
                ",{name} margin_percent,{name} level,{name} severity_ratio"
            )?;
        }
        writeln!(f)?;
        let rows = match std::fs::File::open(&self.spool_path) {
            Ok(file) => Some(std::io::BufReader::new(file)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(e),
        };
        let mut line = vec![(f64::NAN, None::<u8>, f64::NAN); order.len()];
        for text in rows.into_iter().flat_map(|r| r.lines()) {
            let text = text?;
            let mut fields = text.split(' ');
            let mut next = || fields.next().ok_or_else(|| bad("short margins spool row"));
            let stamp: i64 = next()?.parse().map_err(|_| bad("spool stamp"))?;
            let speed: f64 = next()?.parse().map_err(|_| bad("spool speed"))?;
            let load: f64 = next()?.parse().map_err(|_| bad("spool load"))?;
            let worst: u8 = next()?.parse().map_err(|_| bad("spool level"))?;
            line.iter_mut()
                .for_each(|c| *c = (f64::NAN, None, f64::NAN));
            for cell in fields {
                let mut parts = cell.split(':');
                let mut part = || parts.next().ok_or_else(|| bad("short spool cell"));
                let col: usize = part()?.parse().map_err(|_| bad("spool column"))?;
                let margin: f64 = part()?.parse().map_err(|_| bad("spool margin"))?;
                let level: u8 = part()?.parse().map_err(|_| bad("spool cell level"))?;
                let severity: f64 = part()?.parse().map_err(|_| bad("spool severity"))?;
                let at = position
                    .get(col)
                    .copied()
                    .ok_or_else(|| bad("spool column out of range"))?;
                line[at] = (margin, Some(level), severity);
            }
            write!(
                f,
                "{:.6},{stamp},{speed:.6},{load:.6},{worst}",
                stamp.saturating_sub(bag_start_ns) as f64 * 1e-9
            )?;
            let number = |v: f64| {
                if v.is_finite() {
                    format!("{v:.6}")
                } else {
                    String::new()
                }
            };
            for (margin, level, severity) in &line {
                match level {
                    Some(l) => write!(f, ",{},{l},{}", number(*margin), number(*severity))?,
                    None => write!(f, ",,,")?,
                }
            }
            writeln!(f)?;
        }
        f.flush()?;
        let _ = std::fs::remove_file(&self.spool_path);
        Ok(())
    }
}

/// The replay's [`OutputSink`]: the output bag, margins.csv and the report's
/// bookkeeping of what went out (alert transitions, minimum margins).
struct BagSink {
    writer: BagWriter,
    outputs: Outputs,
    outputs_written: u64,
    csv: Csv,
    transitions: Vec<Transition>,
    minimum: PairMap<MinimumMargin>,
    /// First log time of the bag, ns (set once the first message is accepted).
    bag_start_ns: i64,
    /// Stamp and worst level of the last alerts message: the committed worst level
    /// holds from one alerts message to the next.
    last_worst: Option<(i64, u8)>,
    /// Stamp time spent at each worst level (`LEVEL_*` index), ns.
    time_at_level_ns: [i64; 4],
    /// Margins messages by their worst level.
    margins_at_level: [u64; 4],
}

impl BagSink {
    /// Charges the time since the last alerts message to its worst level.
    fn charge_level_time(&mut self, until_ns: i64) {
        if let Some((since, level)) = self.last_worst {
            if let Some(slot) = self.time_at_level_ns.get_mut(usize::from(level)) {
                *slot += until_ns.saturating_sub(since).max(0);
            }
        }
    }

    fn write<M: RosMessage>(&mut self, topic: TopicId, log_ns: i64, m: &M) -> Result<(), BagError> {
        self.writer.write(topic, log_ns, m)?;
        self.outputs_written += 1;
        Ok(())
    }

    /// Keeps the smallest |margin| of every critical-speed and coverage pair of `m`.
    fn track_minimum(&mut self, m: &CriticalSpeedMargins) {
        let t = m.header.stamp.to_nanos().saturating_sub(self.bag_start_ns) as f64 * 1e-9;
        // Critical-speed pairs and coverage pairs (no mode: the order is not covered).
        for p in m
            .margins
            .iter()
            .filter(|p| p.has_critical_speed || p.mode_index == super::engine_port::NO_MODE)
        {
            let at = |p: &crate::msgs::CriticalSpeedMargin, margin_percent: f64| MinimumMargin {
                order: p.order.clone(),
                mode_index: p.mode_index,
                critical_speed_rpm: p.critical_speed_rpm,
                speed_margin_percent: margin_percent,
                required_margin_percent: p.required_margin_percent,
                bag_time_s: t,
                speed_rpm: m.speed_rpm,
                worst_level: p.level,
                excitation: p.excitation,
                severity_ratio: p.severity_ratio,
                severity: String::new(),
            };
            let entry =
                (self.minimum).get_or_insert_with(&p.order, p.mode_index, || at(p, f64::INFINITY));
            let worst = entry.worst_level.max(p.level);
            if p.speed_margin_percent.abs() < entry.speed_margin_percent.abs() {
                *entry = at(p, p.speed_margin_percent);
            }
            entry.worst_level = worst;
        }
    }
}

impl OutputSink for BagSink {
    type Error = BagError;

    fn modal_state(&mut self, log_ns: i64, m: &ModalState) -> Result<(), BagError> {
        self.write(self.outputs.modal, log_ns, m)
    }

    fn margins(&mut self, log_ns: i64, m: &CriticalSpeedMargins) -> Result<(), BagError> {
        self.write(self.outputs.margins, log_ns, m)?;
        if let Some(n) = self.margins_at_level.get_mut(usize::from(m.worst_level)) {
            *n += 1;
        }
        self.csv.add(m);
        self.track_minimum(m);
        Ok(())
    }

    fn alerts(&mut self, log_ns: i64, a: &CriticalSpeedAlerts) -> Result<(), BagError> {
        self.write(self.outputs.alerts, log_ns, a)?;
        let stamp = a.header.stamp.to_nanos();
        self.charge_level_time(stamp);
        self.last_worst = Some((stamp, a.worst_level));
        (self.transitions).extend(transitions_of(a, self.bag_start_ns));
        Ok(())
    }

    fn diagnostics(&mut self, log_ns: i64, d: DiagnosticArray) -> Result<(), BagError> {
        self.write(self.outputs.diagnostics, log_ns, &d)
    }

    /// Offline, the report counts what the node would log; the lines go to debug.
    fn log(&mut self, _: Severity, kind: &'static str, now_ns: i64, text: &str) {
        tracing::debug!("{kind} at {now_ns} ns: {text}");
    }
}

struct Run {
    port: Box<dyn MonitorPort>,
    /// The node's rules between inputs and outputs.
    session: MonitorSession,
    sink: BagSink,
    /// `replay --live`: sees every output the bag gets.
    live: Option<Box<dyn LiveView>>,
    /// `replay --vibration-topic`: the run-up's amplitude against speed.
    run_up: Option<RunUpRecorder>,
    report: ReplayReport,
}

/// The vibration samples of a replay, each paired with the latest speed and load
/// accepted before it (in the bag's log-time order), into speed bins.
struct RunUpRecorder {
    input: VibrationInput,
    /// The topic carries `Float32` (else `Float64`).
    float32: bool,
    bins: RunUpBins,
    speed_rpm: Option<f64>,
    load_nm: Option<f64>,
    messages: u64,
    before_speed: u64,
    unusable: u64,
    /// The first unusable sample, said once in the notes.
    first_unusable: Option<String>,
}

impl RunUpRecorder {
    fn new(input: VibrationInput, float32: bool) -> Result<RunUpRecorder, ReplayError> {
        let bins = RunUpBins::new(input.bin_width_rpm)
            .map_err(|e| ReplayError::Vibration(e.to_string()))?;
        Ok(RunUpRecorder {
            input,
            float32,
            bins,
            speed_rpm: None,
            load_nm: None,
            messages: 0,
            before_speed: 0,
            unusable: 0,
            first_unusable: None,
        })
    }

    /// A speed or load sample the session accepted (the engine judges its value;
    /// here only a finite one is paired).
    fn on_input(&mut self, kind: InputKind, value: f64) {
        if !value.is_finite() {
            return;
        }
        match kind {
            InputKind::Speed => self.speed_rpm = Some(value),
            InputKind::Load => self.load_nm = Some(value),
        }
    }

    /// One vibration message logged at `t`.
    fn on_vibration(&mut self, data: &[u8], t: i64) {
        self.messages += 1;
        let amplitude = if self.float32 {
            crate::bag::cdr::decode::<Float32>(data).map(|m| f64::from(m.data))
        } else {
            crate::bag::cdr::decode::<Float64>(data).map(|m| m.data)
        };
        let Some(speed_rpm) = self.speed_rpm else {
            self.before_speed += 1;
            return;
        };
        let why = match amplitude {
            Ok(a) if self.bins.add(speed_rpm, a, self.load_nm) => return,
            Ok(a) => format!("amplitude {a} is not a finite number ≥ 0"),
            Err(e) => e.to_string(),
        };
        self.unusable += 1;
        if self.first_unusable.is_none() {
            self.first_unusable = Some(format!(
                "vibration topic {}: a sample at {t} ns is unusable ({why}); further ones are counted",
                self.input.topic
            ));
        }
    }

    /// The peaks, written to `path` (the header alone when there are none).
    fn finish(self, path: &Path, notes: &mut Vec<String>) -> Result<ResonanceReport, ReplayError> {
        let run_up = self.bins.peaks(&PeakRule::default());
        notes.extend(self.first_unusable);
        write_resonances_csv(path, &self.input.order, &run_up.peaks).map_err(|source| {
            ReplayError::Csv {
                path: path.to_path_buf(),
                source,
            }
        })?;
        Ok(ResonanceReport {
            topic: self.input.topic,
            order: self.input.order,
            bin_width_rpm: self.input.bin_width_rpm,
            csv_path: path.to_path_buf(),
            messages: self.messages,
            before_speed: self.before_speed,
            unusable: self.unusable,
            run_up,
        })
    }
}

/// Name of the `k`-th peak (from 1) in `resonances.csv`.
pub fn resonance_peak_name(k: usize) -> String {
    format!("run-up peak {k}")
}

/// `resonances.csv`: `name,critical_order,critical_speed_rpm,damping_ratio,load_nm,amplitude`,
/// one peak a line (the columns `calibrate --targets` reads; an unknown ζ or load
/// is an empty cell).
fn write_resonances_csv(path: &Path, order: &str, peaks: &[ResonancePeak]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "name,critical_order,critical_speed_rpm,damping_ratio,load_nm,amplitude"
    )?;
    let cell = |v: Option<f64>, digits: usize| v.map_or(String::new(), |v| format!("{v:.digits$}"));
    for (k, p) in peaks.iter().enumerate() {
        writeln!(
            f,
            "{},{order},{:.3},{},{},{}",
            resonance_peak_name(k + 1),
            p.speed_rpm,
            cell(p.damping_ratio, 6),
            cell(p.load_nm, 3),
            p.amplitude
        )?;
    }
    f.flush()
}

/// The bag sink with the live view (if any) beside it.
fn mirrored<'a>(
    sink: &'a mut BagSink,
    live: &'a Option<Box<dyn LiveView>>,
) -> Mirrored<'a, &'a mut BagSink> {
    Mirrored {
        sink,
        mirror: live.as_deref().map(|l| l as &dyn OutputMirror),
    }
}

impl Run {
    /// One port output, then `/diagnostics` if a level changed.
    fn on_output(&mut self, out: PortOutput, log_ns: i64) -> Result<(), BagError> {
        let mut sink = mirrored(&mut self.sink, &self.live);
        if self.session.on_output(out, log_ns, &mut sink)? {
            self.diagnostics(log_ns, false)?;
        }
        Ok(())
    }

    /// `/diagnostics` (offline nothing is dropped and the engine runs in-line, so the
    /// shell adds nothing to the node status).
    fn diagnostics(&mut self, now_ns: i64, due: bool) -> Result<(), BagError> {
        let mut sink = mirrored(&mut self.sink, &self.live);
        (self.session).diagnostics(now_ns, due, ShellHealth::default(), &mut sink)
    }

    /// Counts a message skipped for its log time, with a warning (the first of each
    /// kind; the report gives the totals).
    fn skip(&mut self, why: TimeCheck, topic: &str, t: i64) {
        let (count, what) = match why {
            TimeCheck::OutOfOrder => (&mut self.report.skipped_out_of_order, "out of order"),
            _ => (&mut self.report.skipped_implausible, "implausible"),
        };
        *count += 1;
        if *count == 1 {
            let text = format!(
                "skipped a {topic} message with an {what} log time ({t} ns); further ones are counted"
            );
            tracing::warn!("{text}");
            self.report.notes.push(text);
        }
    }

    /// The node's tick at `now_ns` of bag time.
    fn tick(&mut self, now_ns: i64) -> Result<(), BagError> {
        let out = self.port.on_tick(now_ns);
        self.session.set_port_diagnostics(self.port.diagnostics());
        self.on_output(out, now_ns)?;
        let due = self.session.diagnostics_due(now_ns);
        self.diagnostics(now_ns, due)
    }

    /// One input message of `kind` logged at `t`.
    fn input(&mut self, kind: InputKind, data: &[u8], t: i64) -> Result<(), BagError> {
        let msg = InputMsg::decode_cdr(kind, self.session.params(), data);
        let mut sink = mirrored(&mut self.sink, &self.live);
        let Some(sample) = self.session.accept(kind, msg, t, &mut sink) else {
            return Ok(());
        };
        if let Some(r) = &mut self.run_up {
            r.on_input(kind, sample.value);
        }
        let out = match kind {
            InputKind::Speed => self.port.on_speed(sample.stamp_ns, sample.value),
            InputKind::Load => self.port.on_load(sample.stamp_ns, sample.value),
        };
        self.on_output(out, t)
    }
}

/// The input topics picked in a bag, and what was said about them.
struct PickedInputs {
    speed: String,
    /// Empty when the bag has no load topic.
    load: String,
    /// The vibration topic, when one was asked for.
    vibration: Option<String>,
    notes: Vec<String>,
}

/// The speed and load topics of `bag`: as named in `options`, else the one topic of
/// each input's relative name and declared type (the load in the speed's namespace
/// when several); an error when the speed cannot be found, a note when the load.
fn pick_inputs(
    bag: &Bag,
    bag_path: &Path,
    params: &MonitorParams,
    options: &ReplayOptions,
) -> Result<PickedInputs, ReplayError> {
    let known = || {
        bag.topics()
            .iter()
            .map(|t| format!("{} [{}]", t.name, t.type_name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let speed_spec = InputSpec {
        relative: topics::SHAFT_SPEED,
        expected_type: params.speed_topic_type.as_str(),
        parameter: "speed_topic_type",
        flag: "speed-topic",
    };
    let load_spec = InputSpec {
        relative: topics::MESH_LOAD,
        expected_type: params.load_topic_type.as_str(),
        parameter: "load_topic_type",
        flag: "load-topic",
    };
    let mut notes = Vec::new();
    let speed = pick_topic(
        bag,
        bag_path,
        options.speed_topic.as_deref(),
        speed_spec,
        None,
    )?
    .ok_or_else(|| ReplayError::MissingTopic {
        bag: bag_path.to_path_buf(),
        topic: options
            .speed_topic
            .clone()
            .unwrap_or_else(|| format!("…/{} [{}]", speed_spec.relative, speed_spec.expected_type)),
        known: known(),
    })?;
    let load = pick_topic(
        bag,
        bag_path,
        options.load_topic.as_deref(),
        load_spec,
        Some(&namespace_of(&speed)),
    )?;
    if load.as_deref() == Some(speed.as_str()) {
        return Err(ReplayError::SameTopic {
            bag: bag_path.to_path_buf(),
            topic: speed,
            known: known(),
        });
    }
    if options.speed_topic.is_none() {
        notes.push(format!(
            "speed input: picked {speed} [{}] (the only …/{} of that type)",
            speed_spec.expected_type, speed_spec.relative
        ));
    }
    match (&load, &options.load_topic) {
        (Some(t), None) => notes.push(format!(
            "load input: picked {t} [{}]",
            load_spec.expected_type
        )),
        (Some(_), Some(_)) => {}
        (None, named) => notes.push(format!(
            "the bag has no load topic {} (topics: {}): no assessment without a load",
            named.clone().unwrap_or_else(|| format!(
                "…/{} [{}]",
                load_spec.relative, load_spec.expected_type
            )),
            known()
        )),
    }
    Ok(PickedInputs {
        speed,
        load: load.unwrap_or_default(),
        vibration: None,
        notes,
    })
}

/// Checks the vibration topic of `input` in `bag`: it exists, every entry of that
/// name declares one of [`VIBRATION_TYPES`], and it is not an input of the monitor.
/// Returns whether it carries `Float32`.
fn check_vibration(
    bag: &Bag,
    bag_path: &Path,
    input: &VibrationInput,
    inputs: &PickedInputs,
) -> Result<bool, ReplayError> {
    let name = input.topic.as_str();
    let entries: Vec<_> = bag.topics().iter().filter(|t| t.name == name).collect();
    if entries.is_empty() {
        return Err(ReplayError::MissingTopic {
            bag: bag_path.to_path_buf(),
            topic: format!("{name} [{}]", VIBRATION_TYPES.join(" | ")),
            known: bag
                .topics()
                .iter()
                .map(|t| format!("{} [{}]", t.name, t.type_name))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    if let Some(t) = entries
        .iter()
        .find(|t| !VIBRATION_TYPES.contains(&t.type_name.as_str()))
    {
        return Err(ReplayError::VibrationType {
            bag: bag_path.to_path_buf(),
            topic: name.to_string(),
            found: t.type_name.clone(),
            expected: VIBRATION_TYPES.join(" or "),
        });
    }
    if entries.iter().any(|t| t.type_name != entries[0].type_name) {
        let found: Vec<&str> = entries.iter().map(|t| t.type_name.as_str()).collect();
        return Err(ReplayError::VibrationType {
            bag: bag_path.to_path_buf(),
            topic: name.to_string(),
            found: format!("both {}", found.join(" and ")),
            expected: "one of ".to_string() + &VIBRATION_TYPES.join(" or "),
        });
    }
    for (topic, what) in [(&inputs.speed, "speed"), (&inputs.load, "load")] {
        if topic == name {
            return Err(ReplayError::VibrationIsInput {
                bag: bag_path.to_path_buf(),
                topic: name.to_string(),
                input: what,
            });
        }
    }
    Ok(entries[0].type_name == VIBRATION_TYPES[1])
}

/// The output bag in `out_dir`: the input topics copied as recorded (a topic that
/// cannot be is noted) and the outputs in namespace `ns`, with their declared QoS.
fn open_outputs(
    bag: &Bag,
    out_dir: &Path,
    inputs: &PickedInputs,
    ns: &str,
    notes: &mut Vec<String>,
) -> Result<(BagWriter, BTreeMap<String, TopicId>, Outputs), ReplayError> {
    let mut writer = BagWriter::create_dir(out_dir)?;
    let mut copied: BTreeMap<String, TopicId> = BTreeMap::new();
    for name in [&inputs.speed, &inputs.load]
        .into_iter()
        .chain(inputs.vibration.as_ref())
    {
        let Some(t) = bag.topic(name) else { continue };
        if copied.contains_key(name) {
            continue;
        }
        match writer.add_topic(&t.name, &t.type_name, &t.offered_qos) {
            Ok(id) => {
                copied.insert(t.name.clone(), id);
            }
            Err(e) => notes.push(format!("input topic {} not copied: {e}", t.name)),
        }
    }
    let mut add_output = |topic: OutputTopic, type_name: String| {
        let name = match topic {
            OutputTopic::Diagnostics => topic.name().to_string(),
            _ => format!("{ns}/{}", topic.name()),
        };
        writer.add_topic(&name, &type_name, &[topic.qos()])
    };
    let outputs = Outputs {
        modal: add_output(OutputTopic::ModalState, ModalState::ros_type())?,
        margins: add_output(OutputTopic::Margins, CriticalSpeedMargins::ros_type())?,
        alerts: add_output(OutputTopic::Alerts, CriticalSpeedAlerts::ros_type())?,
        diagnostics: add_output(OutputTopic::Diagnostics, DiagnosticArray::ros_type())?,
    };
    Ok((writer, copied, outputs))
}

/// The node's 10 Hz ticks on bag time, never run through a long silence.
struct TickSchedule {
    next_ns: Option<i64>,
    last_accepted_ns: Option<i64>,
    /// Ticks run through at most this much silence of bag time (enough for STALE and
    /// one more `/diagnostics` period); beyond it the replay jumps to the next message.
    quiet_ns: i64,
}

impl TickSchedule {
    fn new(params: &MonitorParams) -> TickSchedule {
        let period_ns = secs_to_ns(params.diagnostics_period_s).max(TICK_PERIOD_NS);
        TickSchedule {
            next_ns: None,
            last_accepted_ns: None,
            quiet_ns: secs_to_ns(params.stale_timeout_s)
                .saturating_add(period_ns)
                .saturating_add(TICK_PERIOD_NS),
        }
    }

    /// Runs the ticks due up to a message accepted at `t` (through at most
    /// `quiet_ns` of silence after the previous one).
    fn run_up_to(&mut self, t: i64, run: &mut Run) -> Result<(), BagError> {
        let mut tick = self.next_ns.unwrap_or(t);
        let limit = (self.last_accepted_ns).map_or(t, |p| p.saturating_add(self.quiet_ns));
        while tick <= t && tick <= limit {
            run.tick(tick)?;
            tick += TICK_PERIOD_NS;
        }
        if tick <= t {
            // A gap: STALE went out above; resume on the tick grid after this message.
            run.report.gaps_skipped += 1;
            let steps = (t - tick) / TICK_PERIOD_NS + 1;
            tick = tick.saturating_add(steps.saturating_mul(TICK_PERIOD_NS));
        }
        self.next_ns = Some(tick);
        self.last_accepted_ns = Some(t);
        Ok(())
    }
}

impl Run {
    /// The last `/diagnostics`, the output bag and CSV closed, and the report.
    fn finish(mut self) -> Result<ReplayReport, ReplayError> {
        let end = self.report.bag_end_ns;
        self.session.set_port_diagnostics(self.port.diagnostics());
        self.diagnostics(end, true)?;
        if let Some(live) = &self.live {
            live.finish();
        }
        let closest = self.port.closest_approaches();
        let Run {
            session,
            sink,
            run_up,
            mut report,
            ..
        } = self;
        if let Some(r) = run_up {
            let path = report.out_dir.join("resonances.csv");
            report.resonances = Some(r.finish(&path, &mut report.notes)?);
        }
        report.final_diagnostics = session.port_diagnostics().values.clone();
        let counters = session.counters();
        report.speed_samples = counters.speed_samples;
        report.load_samples = counters.load_samples;
        report.decode_failures = counters.unusable();
        report.outputs_written = sink.outputs_written;
        let mut sink = sink;
        sink.charge_level_time(report.bag_end_ns);
        report.time_at_level_s = sink.time_at_level_ns.map(|ns| ns as f64 * 1e-9);
        report.margins_at_level = sink.margins_at_level;
        report.transitions = sink.transitions;
        let BagSink {
            writer,
            csv,
            minimum,
            ..
        } = sink;
        writer.finish()?;
        csv.write(&report.csv_path, report.bag_start_ns)
            .map_err(|source| ReplayError::Csv {
                path: report.csv_path.clone(),
                source,
            })?;
        // Over every assessment where the port tracks them (the margins messages may be
        // thinned), else over the margins messages.
        report.minimum_margins = match closest {
            Some(all) => all
                .into_iter()
                .map(|c| MinimumMargin {
                    order: c.order,
                    mode_index: c.mode_index,
                    critical_speed_rpm: c.critical_speed_rpm,
                    speed_margin_percent: c.speed_margin_percent,
                    required_margin_percent: c.required_margin_percent,
                    bag_time_s: c.stamp_ns.saturating_sub(report.bag_start_ns) as f64 * 1e-9,
                    speed_rpm: c.speed_rpm,
                    worst_level: c.worst_level,
                    excitation: c.excitation,
                    severity_ratio: c.severity_ratio,
                    severity: c.severity,
                })
                .collect(),
            None => minimum.into_values().collect(),
        };
        Ok(report)
    }
}

/// The loads `load_topic` of `bag` carries, in log-time order, as the session reads
/// them (undecodable messages left out: they are counted when played; a repeated
/// value once): what a port runs the critical-speed searches of ahead.
fn bag_loads(bag: &Bag, load_topic: &str, params: &MonitorParams) -> Vec<f64> {
    let mut loads: Vec<f64> = Vec::new();
    for m in bag.messages().flatten() {
        if *m.topic != *load_topic {
            continue;
        }
        let value = InputMsg::decode_cdr(InputKind::Load, params, &m.data)
            .ok()
            .and_then(|msg| msg.sample(params, m.log_time_ns).ok())
            .map(|(_, v)| v);
        if let Some(v) = value {
            if loads.last().is_none_or(|l| l.to_bits() != v.to_bits()) {
                loads.push(v);
            }
        }
    }
    loads
}

/// Replays `bag_path` through `port` into the bag directory `out_dir`
/// (which must not exist or be empty) and `out_dir/margins.csv`.
/// `progress(done, total)` is called every few hundred messages.
pub fn replay(
    bag_path: &Path,
    params: &MonitorParams,
    port: Box<dyn MonitorPort>,
    out_dir: &Path,
    options: &ReplayOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<ReplayReport, ReplayError> {
    let bag = Bag::open(bag_path)?;
    let mut inputs = pick_inputs(&bag, bag_path, params, options)?;
    let run_up = match &options.vibration {
        Some(v) => {
            let float32 = check_vibration(&bag, bag_path, v, &inputs)?;
            inputs.vibration = Some(v.topic.clone());
            Some(RunUpRecorder::new(v.clone(), float32)?)
        }
        None => None,
    };
    let ns = (options.output_namespace.clone())
        .unwrap_or_else(|| namespace_of(&inputs.speed))
        .trim_end_matches('/')
        .to_string();
    let mut notes = std::mem::take(&mut inputs.notes);
    let (writer, copied, outputs) = open_outputs(&bag, out_dir, &inputs, &ns, &mut notes)?;
    let (speed_topic, load_topic) = (inputs.speed, inputs.load);
    let node_fqn = format!("{ns}/{}", options.node_name);
    let mut run = Run {
        port,
        session: MonitorSession::new(params, &node_fqn, (speed_topic.clone(), load_topic.clone())),
        sink: BagSink {
            writer,
            outputs,
            outputs_written: 0,
            csv: Csv::new(out_dir.join(".margins.csv.spool")),
            transitions: Vec::new(),
            minimum: PairMap::default(),
            bag_start_ns: 0,
            last_worst: None,
            time_at_level_ns: [0; 4],
            margins_at_level: [0; 4],
        },
        live: match &options.live {
            Some(live) => Some((live.start)(&ns).map_err(ReplayError::Live)?),
            None => None,
        },
        run_up,
        report: ReplayReport {
            out_dir: out_dir.to_path_buf(),
            csv_path: out_dir.join("margins.csv"),
            speed_topic: speed_topic.clone(),
            load_topic: (!load_topic.is_empty()).then(|| load_topic.clone()),
            notes,
            ..ReplayReport::default()
        },
    };

    if options.search_ahead && !load_topic.is_empty() {
        run.port.search_ahead(&bag_loads(&bag, &load_topic, params));
    }
    let total: u64 = bag.topics().iter().map(|t| t.message_count).sum();
    let mut ticks = TickSchedule::new(params);
    let mut pacer = Pacer::new(options.live.as_ref().map_or(0.0, |l| l.rate));
    if let Some(live) = &run.live {
        live.wait_ready();
    }
    let mut messages = bag.messages().peekable();
    while let Some(item) = messages.next() {
        let m = match item {
            Ok(m) => m,
            Err(e) => {
                if run.report.bag_error.is_none() {
                    run.report.bag_error = Some(e.to_string());
                }
                continue;
            }
        };
        let t = m.log_time_ns;
        run.report.messages_read += 1;
        if run.report.messages_read.is_multiple_of(500) {
            progress(run.report.messages_read, total);
        }
        let next_ns = match messages.peek() {
            Some(Ok(next)) => Some(next.log_time_ns),
            _ => None,
        };
        match time_check(t, ticks.last_accepted_ns, next_ns) {
            TimeCheck::Accept => {}
            skip => {
                run.skip(skip, &m.topic, t);
                continue;
            }
        }
        if ticks.last_accepted_ns.is_none() {
            run.report.bag_start_ns = t;
            run.sink.bag_start_ns = t;
        }
        run.report.bag_end_ns = run.report.bag_end_ns.max(t);
        pacer.wait_until(t);
        ticks.run_up_to(t, &mut run)?;

        let kind = if *m.topic == *speed_topic {
            InputKind::Speed
        } else if !load_topic.is_empty() && *m.topic == *load_topic {
            InputKind::Load
        } else {
            if let Some(r) = (run.run_up.as_mut()).filter(|r| *m.topic == *r.input.topic) {
                if let Some(id) = copied.get(&*m.topic) {
                    run.sink.writer.write_raw(*id, t, &m.data)?;
                }
                r.on_vibration(&m.data, t);
            }
            continue;
        };
        if let Some(id) = copied.get(&*m.topic) {
            run.sink.writer.write_raw(*id, t, &m.data)?;
        }
        run.input(kind, &m.data, t)?;
    }
    progress(run.report.messages_read, total);
    run.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn log_times_out_of_order_negative_or_isolated_by_a_day_are_not_accepted() {
        let t0 = 1_700_000_000 * S;
        assert_eq!(time_check(t0, None, Some(t0 + S)), TimeCheck::Accept);
        assert_eq!(time_check(t0, Some(t0), Some(t0)), TimeCheck::Accept);
        assert_eq!(time_check(t0 - 1, Some(t0), None), TimeCheck::OutOfOrder);
        assert_eq!(time_check(-5, None, Some(0)), TimeCheck::Implausible);
        // One message ten years ahead between two ordinary ones.
        let ahead = t0 + 3650 * 86_400 * S;
        assert_eq!(
            time_check(ahead, Some(t0), Some(t0 + S)),
            TimeCheck::Implausible
        );
        // …and as the last message of the bag, or the first.
        assert_eq!(time_check(ahead, Some(t0), None), TimeCheck::Implausible);
        assert_eq!(time_check(t0, None, Some(ahead)), TimeCheck::Implausible);
        // A second part a year later, with a neighbour of its own, is kept.
        let later = t0 + 365 * 86_400 * S;
        assert_eq!(
            time_check(later, Some(t0), Some(later + S)),
            TimeCheck::Accept
        );
        // A lone message is its own bag.
        assert_eq!(time_check(t0, None, None), TimeCheck::Accept);
    }
}
