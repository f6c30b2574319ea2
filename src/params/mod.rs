//! The monitor's parameters — of the node, `replay` and campaigns alike: names,
//! defaults, meaning, loading and validation, and the `--ros-args` command line
//! ([`args`]).
//!
//! Owns: [`MonitorParams`] (one field per ROS parameter, same name), reading
//! ROS 2 parameter YAML files (`<node pattern>: {ros__parameters: {...}}`,
//! patterns `/ns/node`, `node`, `/**`, `/**/node`, `*` for one name token,
//! namespaces also as nested mappings, nested parameter mappings flattened
//! with `.`), applying `-p` overrides after the files, validating, and
//! producing the list of parameters the node declares. Each parameter is
//! spelled once, in [`PARAMETERS`] (name, description, how it is read and
//! written, its choices); the struct field and its default are the only other
//! places, and a test checks every entry touches its own field only.
//!
//! Precedence: files in command-line order, within a file blocks in document
//! order, then `-p` overrides in order; a later value wins. A bare node name
//! as a block key (`geared_rotor_monitor:`) matches that node in any
//! namespace (more lenient than `rcl`, which reads it as `/geared_rotor_monitor`).
//!
//! All parameters are read-only at run time in this version: the node
//! declares them so `ros2 param list/get/describe` work, and rejects `set`.
//!
//! Bounds: a params file is read within the YAML budget of [`crate::yaml`] (an
//! alias bomb ends there, with an error), and what it gives is in proportion to
//! that tree; a node pattern is matched in O(pattern tokens × name tokens),
//! whatever its `**`s (each `**` once tried every split of the name: 2000 of them
//! were ~1e9 steps). Nothing is sized by a number in the file.
//!
//! Must not: talk to DDS or name a DDS type: this module is below every shell
//! (node, replay, campaigns) and builds without the `ros` feature; the
//! conversion to `ros2_client` parameter values lives in `ros::params`.

use std::path::{Path, PathBuf};

use thiserror::Error;

pub mod args;

/// The node name of the monitor when no `__node` remap gives another; also the
/// name `replay` records in its output bag's `/rosout` and `/diagnostics`.
pub const DEFAULT_NODE_NAME: &str = "geared_rotor_monitor";

use crate::yaml::{self, Map, Value};
use args::{param_value_from_yaml, ParamValue};

/// A parameter whose value is one of a few names: [`Choice::ALL`] with the type's
/// `as_str` is its only spelling (parsing, errors, declaration, tests).
pub trait Choice: Copy + PartialEq + 'static {
    /// Every value, in the order errors list them.
    const ALL: &'static [Self];
    /// The parameter spelling.
    fn name(self) -> &'static str;
}

macro_rules! choice {
    ($t:ident: $($v:ident),+) => {
        impl Choice for $t {
            const ALL: &'static [Self] = &[$($t::$v),+];
            fn name(self) -> &'static str {
                self.as_str()
            }
        }
    };
}

choice!(SpeedTopicType: Float64, JointState);
choice!(LoadTopicType: Float64, WrenchStamped, JointState);
choice!(SpeedUnit: Rpm, RadPerS, Hz);
choice!(InputQos: SensorData, Reliable);
choice!(MultiplePublishers: KeepFirst, Refuse);

/// The spellings of `T`.
fn names<T: Choice>() -> Vec<&'static str> {
    T::ALL.iter().map(|c| c.name()).collect()
}

/// For parameters that are not a choice.
fn no_names() -> Vec<&'static str> {
    Vec::new()
}

/// Message type of the speed input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeedTopicType {
    /// `std_msgs/msg/Float64`, unit from `speed_unit`.
    Float64,
    /// `sensor_msgs/msg/JointState`, velocity of `speed_joint` in rad/s.
    JointState,
}

impl SpeedTopicType {
    /// The ROS type string.
    pub fn as_str(self) -> &'static str {
        match self {
            SpeedTopicType::Float64 => "std_msgs/msg/Float64",
            SpeedTopicType::JointState => "sensor_msgs/msg/JointState",
        }
    }
}

/// Message type of the load (input torque) input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadTopicType {
    /// `std_msgs/msg/Float64`, N·m.
    Float64,
    /// `geometry_msgs/msg/WrenchStamped`, `wrench.torque.z` in N·m.
    WrenchStamped,
    /// `sensor_msgs/msg/JointState`, effort of `load_joint` in N·m.
    JointState,
}

impl LoadTopicType {
    /// The ROS type string.
    pub fn as_str(self) -> &'static str {
        match self {
            LoadTopicType::Float64 => "std_msgs/msg/Float64",
            LoadTopicType::WrenchStamped => "geometry_msgs/msg/WrenchStamped",
            LoadTopicType::JointState => "sensor_msgs/msg/JointState",
        }
    }
}

/// Unit of a `Float64` speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeedUnit {
    /// Revolutions per minute.
    Rpm,
    /// Radians per second.
    RadPerS,
    /// Revolutions per second.
    Hz,
}

impl SpeedUnit {
    /// The parameter spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            SpeedUnit::Rpm => "rpm",
            SpeedUnit::RadPerS => "rad_per_s",
            SpeedUnit::Hz => "hz",
        }
    }

    /// Converts a speed in this unit to rpm.
    pub fn to_rpm(self, value: f64) -> f64 {
        match self {
            SpeedUnit::Rpm => value,
            SpeedUnit::RadPerS => value * 60.0 / std::f64::consts::TAU,
            SpeedUnit::Hz => value * 60.0,
        }
    }
}

/// QoS of the two input subscriptions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputQos {
    /// Best effort, volatile, keep last 5 (`rclcpp::SensorDataQoS`): matches
    /// both best-effort and reliable publishers.
    SensorData,
    /// Reliable, volatile, keep last 10: matches reliable publishers only.
    Reliable,
}

impl InputQos {
    /// The parameter spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            InputQos::SensorData => "sensor_data",
            InputQos::Reliable => "reliable",
        }
    }
}

/// What reaches the engine when more than one writer feeds an input
/// (the node applies it where it tracks the writers of each input, `ros::sources`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultiplePublishers {
    /// The samples of the writer that fed the input first, until it is silent for
    /// `stale_timeout_s`.
    KeepFirst,
    /// None while more than one writer feeds the input.
    Refuse,
}

impl MultiplePublishers {
    /// The parameter spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            MultiplePublishers::KeepFirst => "keep_first",
            MultiplePublishers::Refuse => "refuse",
        }
    }
}

/// Declares every parameter once: its doc, field, type and default, and its
/// [`Param`] entry (description, how it is read and written, choices, range,
/// constraints). Generates [`MonitorParams`] (one field per entry, in order),
/// its `Default` and [`PARAMETERS`] (the entries in the same order, each named
/// by its field), so no parameter can have a second default or a field without
/// an entry. `$engine` names the engine configuration the defaults may read.
macro_rules! monitor_params {
    (
        $engine:ident = $engine_config:expr;
        $(
            $(#[$doc:meta])*
            $field:ident : $ty:ty = $default:expr => { $($entry:tt)* },
        )*
    ) => {
        /// Parameters of the monitor node. Field names are the ROS parameter names.
        #[derive(Clone, Debug, PartialEq)]
        pub struct MonitorParams {
            $( $(#[$doc])* pub $field: $ty, )*
        }

        impl Default for MonitorParams {
            fn default() -> Self {
                let $engine = $engine_config;
                MonitorParams { $( $field: $default, )* }
            }
        }

        /// Every parameter, in declaration order.
        pub static PARAMETERS: &[Param] = &[
            $( Param { name: stringify!($field), $($entry)* }, )*
        ];
    };
}

monitor_params! {
    // The engine's settings take their defaults from the engine's own configuration
    // (one place); the shell's own parameters have theirs here.
    engine = crate::monitor::EngineConfig::default();
    /// Machine model YAML. Relative paths in a params file are resolved
    /// against that file's directory; from `-p`, against the working
    /// directory. `None` (the empty string) = not given; the engine decides
    /// whether it needs one.
    model_file: Option<PathBuf> = None => {
        description: "machine model YAML (relative to the params file)",
        get: |p| {
            text(&(p.model_file.as_ref()).map(|f| f.display().to_string()).unwrap_or_default())
        },
        set: |p, s| {
            let text = s.string()?;
            p.model_file = if text.is_empty() {
                None
            } else {
                let path = PathBuf::from(&text);
                match s.origin {
                    Origin::File(file) if path.is_relative() => {
                        Some(file.parent().map(|dir| dir.join(&path)).unwrap_or(path))
                    }
                    _ => Some(path),
                }
            };
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: None,
    },
    /// Message type on `shaft_speed`. Default `std_msgs/msg/Float64`.
    speed_topic_type: SpeedTopicType = SpeedTopicType::Float64 => {
        description: "std_msgs/msg/Float64 | sensor_msgs/msg/JointState",
        get: |p| text(p.speed_topic_type.as_str()),
        set: |p, s| {
            p.speed_topic_type = s.choice()?;
            Ok(())
        },
        choices: names::<SpeedTopicType>,
        range: ParamRange::None,
        constraints: None,
    },
    /// Unit of a Float64 speed: `rpm` (default), `rad_per_s`, `hz`.
    /// JointState velocity is always rad/s.
    speed_unit: SpeedUnit = SpeedUnit::Rpm => {
        description: "rpm | rad_per_s | hz (Float64 speed only)",
        get: |p| text(p.speed_unit.as_str()),
        set: |p, s| {
            p.speed_unit = s.choice()?;
            Ok(())
        },
        choices: names::<SpeedUnit>,
        range: ParamRange::None,
        constraints: None,
    },
    /// Joint whose velocity is the reference-shaft speed in a JointState.
    /// Default `input_shaft`.
    speed_joint: String = "input_shaft".to_string() => {
        description: "JointState joint whose velocity (rad/s) is the input-shaft speed",
        get: |p| text(&p.speed_joint),
        set: |p, s| {
            p.speed_joint = s.string()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: Some("not empty"),
    },
    /// Message type on `mesh_load`. Default `std_msgs/msg/Float64`.
    load_topic_type: LoadTopicType = LoadTopicType::Float64 => {
        description: "std_msgs/msg/Float64 | geometry_msgs/msg/WrenchStamped | sensor_msgs/msg/JointState",
        get: |p| text(p.load_topic_type.as_str()),
        set: |p, s| {
            p.load_topic_type = s.choice()?;
            Ok(())
        },
        choices: names::<LoadTopicType>,
        range: ParamRange::None,
        constraints: None,
    },
    /// Joint whose effort is the load in a JointState. Default `input_shaft`.
    load_joint: String = "input_shaft".to_string() => {
        description: "JointState joint whose effort (N·m) is the load",
        get: |p| text(&p.load_joint),
        set: |p, s| {
            p.load_joint = s.string()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: Some("not empty"),
    },
    /// QoS of the inputs: `sensor_data` (default) or `reliable`.
    input_qos: InputQos = InputQos::SensorData => {
        description: "sensor_data | reliable",
        get: |p| text(p.input_qos.as_str()),
        set: |p, s| {
            p.input_qos = s.choice()?;
            Ok(())
        },
        choices: names::<InputQos>,
        range: ParamRange::None,
        constraints: None,
    },
    /// History depth of the two input readers, samples. Default 1000 (1 s at
    /// 1 kHz). The reader keeps this many samples the node has not yet taken;
    /// rclcpp's 5 (`SensorDataQoS`) or 10 are 5–10 ms at 1 kHz, less than a busy
    /// machine may leave the node unscheduled, after which a sample is
    /// overwritten in the reader before the node sees it. Matching ignores depth.
    input_qos_depth: u32 = 1000 => {
        description: "history depth (keep last) of the speed and load readers, samples",
        get: |p| ParamValue::Integer(p.input_qos_depth.into()),
        set: |p, s| {
            p.input_qos_depth = s.u32()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::IntAtLeast(1),
        constraints: None,
    },
    /// Speed change that triggers a new modal solve, rpm. Default 5.
    speed_deadband_rpm: f64 = engine.speed_deadband_rpm => {
        description: "speed change that triggers a new solve, rpm",
        get: |p| ParamValue::Double(p.speed_deadband_rpm),
        set: |p, s| {
            p.speed_deadband_rpm = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// Load change that triggers a new modal solve, N·m. Default 20.
    load_deadband_nm: f64 = engine.load_deadband_nm => {
        description: "load change that triggers a new solve, N·m",
        get: |p| ParamValue::Double(p.load_deadband_nm),
        set: |p, s| {
            p.load_deadband_nm = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// Upper limit on solves per second, Hz. Default 20.
    max_recompute_rate_hz: f64 = engine.max_recompute_rate_hz => {
        description: "upper limit on solves per second",
        get: |p| ParamValue::Double(p.max_recompute_rate_hz),
        set: |p, s| {
            p.max_recompute_rate_hz = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// Without input for this long the outputs go STALE, s. Default 2.
    stale_timeout_s: f64 = engine.stale_timeout_s => {
        description: "no input for this long → STALE, s",
        get: |p| ParamValue::Double(p.stale_timeout_s),
        set: |p, s| {
            p.stale_timeout_s = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// Period of `/diagnostics` when nothing changes, s. Default 1.
    diagnostics_period_s: f64 = 1.0 => {
        description: "period of /diagnostics, s",
        get: |p| ParamValue::Double(p.diagnostics_period_s),
        set: |p, s| {
            p.diagnostics_period_s = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// WARN when the speed margin is below this × the API 684 required
    /// margin. Default 1.5.
    warn_margin_factor: f64 = engine.warn_margin_factor => {
        description: "WARN below this × the API 684 required margin",
        get: |p| ParamValue::Double(p.warn_margin_factor),
        set: |p, s| {
            p.warn_margin_factor = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: Some("≥ error_margin_factor"),
    },
    /// ERROR when the speed margin is below this × the required margin.
    /// Default 1.0.
    error_margin_factor: f64 = engine.error_margin_factor => {
        description: "ERROR below this × the required margin",
        get: |p| ParamValue::Double(p.error_margin_factor),
        set: |p, s| {
            p.error_margin_factor = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// Hysteresis of level changes, margin percentage points. Default 1.
    hysteresis_percent: f64 = engine.hysteresis_percent => {
        description: "hysteresis of level changes, margin percentage points",
        get: |p| ParamValue::Double(p.hysteresis_percent),
        set: |p, s| {
            p.hysteresis_percent = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// A new level must hold this long before it is reported, s. Default 0.5.
    min_dwell_s: f64 = engine.min_dwell_s => {
        description: "a new level must hold this long, s",
        get: |p| ParamValue::Double(p.min_dwell_s),
        set: |p, s| {
            p.min_dwell_s = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// A mesh-order crossing is excited (judged by its margin) when its resonant
    /// dynamic mesh force reaches this × the gear set's static mesh force at the rated
    /// load; below, it is reported and never alerted. Default 0.05.
    mesh_force_threshold: f64 = engine.severity.mesh_force_threshold => {
        description: "a mesh-order crossing is excited (alerted by its margin) when its resonant dynamic mesh force reaches this × the set's static mesh force at the rated load; below: reported, never alerted",
        get: |p| ParamValue::Double(p.mesh_force_threshold),
        set: |p, s| {
            p.mesh_force_threshold = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// A shaft 1× crossing is excited when its unbalance response reaches this × the
    /// unbalance eccentricity U/W. Default 2.5 (API 684's AF without a margin).
    unbalance_amplification_threshold: f64 = engine.severity.unbalance_amplification_threshold => {
        description: "a shaft 1× crossing is excited when its unbalance response reaches this × the unbalance eccentricity U/W (API 684 analysis unbalance)",
        get: |p| ParamValue::Double(p.unbalance_amplification_threshold),
        set: |p, s| {
            p.unbalance_amplification_threshold = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// Factor on the machine file's static transmission error (every gear set and
    /// harmonic) for the mesh severity. Default 1.
    transmission_error_scale: f64 = engine.severity.transmission_error_scale => {
        description: "factor on the machine file's static transmission error of every gear set and harmonic, for the mesh severity",
        get: |p| ParamValue::Double(p.transmission_error_scale),
        set: |p, s| {
            p.transmission_error_scale = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// Excitation orders to watch, by name; empty (default) = all of the model's.
    orders: Vec<String> = engine.orders.clone() => {
        description: "orders to watch by name; empty (or [\"\"] in a params file) = all",
        get: |p| ParamValue::StringArray(p.orders.clone()),
        // `[""]` is the params file's spelling of "none listed": rcl's YAML parser
        // refuses an empty list (`[]`), so empty names are dropped.
        set: |p, s| {
            p.orders = s.strings()?.into_iter().filter(|o| !o.is_empty()).collect();
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: Some("no name twice; [\"\"] (one empty name) is the empty list"),
    },
    /// Number of modes to report. Default 30.
    modes: u32 = u32::try_from(engine.modes).unwrap_or(u32::MAX) => {
        description: "number of modes to report",
        get: |p| ParamValue::Integer(p.modes.into()),
        set: |p, s| {
            p.modes = s.u32()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::IntAtLeast(1),
        constraints: None,
    },
    /// Input samples the engine thread may have waiting before the oldest
    /// is dropped (and counted). Samples are processed in order, every one,
    /// so the live node gives the same alerts as an offline replay; the bound
    /// only matters when the engine falls behind for longer than
    /// depth / input rate. Default 10000 (10 s at 1 kHz).
    input_queue_depth: u32 = 10_000 => {
        description: "input samples waiting for the engine before the oldest is dropped",
        get: |p| ParamValue::Integer(p.input_queue_depth.into()),
        set: |p, s| {
            p.input_queue_depth = s.u32()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::IntAtLeast(1),
        constraints: None,
    },
    /// Speeds above this are absurd input and rejected by the engine, rpm.
    /// Default 100000.
    max_speed_rpm: f64 = engine.max_speed_rpm => {
        description: "absurd-speed limit, rpm",
        get: |p| ParamValue::Double(p.max_speed_rpm),
        set: |p, s| {
            p.max_speed_rpm = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// Loads above this (in magnitude) are rejected, N·m. Default 1e6.
    max_load_nm: f64 = engine.max_load_nm => {
        description: "absurd-load limit, N·m",
        get: |p| ParamValue::Double(p.max_load_nm),
        set: |p, s| {
            p.max_load_nm = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::Positive,
        constraints: None,
    },
    /// `hardware_id` of the `/diagnostics` statuses. Default `geared_rotor`.
    hardware_id: String = "geared_rotor".to_string() => {
        description: "hardware_id of the /diagnostics statuses",
        get: |p| text(&p.hardware_id),
        set: |p, s| {
            p.hardware_id = s.string()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: None,
    },
    /// Standard ROS parameter: take time from `/clock`. Default false.
    use_sim_time: bool = false => {
        description: "take time from /clock",
        get: |p| ParamValue::Bool(p.use_sim_time),
        set: |p, s| {
            p.use_sim_time = s.bool()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: None,
    },
    /// The node status is WARN while an input-problem counter (rejected, dropped,
    /// undecodable samples) rose within this window, s; the counters stay
    /// cumulative. Default 10.
    input_warn_window_s: f64 = 10.0 => {
        description: "node status WARN while a rejected/dropped/undecodable counter rose within this window, s",
        get: |p| ParamValue::Double(p.input_warn_window_s),
        set: |p, s| {
            p.input_warn_window_s = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// Upper limit on `critical_speed_margins` messages per second of stamp time,
    /// Hz; 0 = one per assessed speed sample. Default 20. Alerts are not limited.
    margins_rate_hz: f64 = 20.0 => {
        description: "most critical_speed_margins per second of stamp time, Hz; 0 = every speed sample",
        get: |p| ParamValue::Double(p.margins_rate_hz),
        set: |p, s| {
            p.margins_rate_hz = s.f64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::AtLeast(0.0),
        constraints: None,
    },
    /// More than one writer on an input: `keep_first` (default) or `refuse`. Either
    /// way the node status is WARN naming them.
    multiple_publishers: MultiplePublishers = MultiplePublishers::KeepFirst => {
        description: "keep_first | refuse: what is used while more than one writer feeds an input (WARN either way)",
        get: |p| text(p.multiple_publishers.as_str()),
        set: |p, s| {
            p.multiple_publishers = s.choice()?;
            Ok(())
        },
        choices: names::<MultiplePublishers>,
        range: ParamRange::None,
        constraints: None,
    },
    /// TCP port of the live Foxglove dashboard: −1 (default) = none, 0 = any free
    /// port (logged at start).
    dashboard_port: i64 = -1 => {
        description: "TCP port of the live Foxglove WebSocket dashboard; -1 = none, 0 = any free port",
        get: |p| ParamValue::Integer(p.dashboard_port),
        set: |p, s| {
            p.dashboard_port = s.i64()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::IntBetween(-1, 65535),
        constraints: None,
    },
    /// Interface the dashboard binds. Default `127.0.0.1` (this machine only).
    dashboard_host: String = "127.0.0.1".to_string() => {
        description: "interface the dashboard binds (127.0.0.1 = this machine only)",
        get: |p| text(&p.dashboard_host),
        set: |p, s| {
            p.dashboard_host = s.string()?;
            Ok(())
        },
        choices: no_names,
        range: ParamRange::None,
        constraints: Some("not empty"),
    },
}

/// One ROS parameter of the node: its name, what it means, and how it is read from
/// and written to [`MonitorParams`]. [`PARAMETERS`] is the one list: loading, the
/// unknown-key error, the node's declarations and the tests all go through it.
pub struct Param {
    /// ROS parameter name (= the [`MonitorParams`] field).
    pub name: &'static str,
    /// One line for `ros2 param describe` and the docs.
    pub description: &'static str,
    get: fn(&MonitorParams) -> ParamValue,
    set: fn(&mut MonitorParams, &Setter<'_>) -> Result<(), ParamsError>,
    choices: fn() -> Vec<&'static str>,
    /// The values accepted ([`MonitorParams::validate`] checks them; the node
    /// describes them).
    pub range: ParamRange,
    /// What else a value must satisfy, in words, for `describe_parameters`.
    pub constraints: Option<&'static str>,
}

/// The range of a numeric parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamRange {
    /// Any value of its type.
    None,
    /// A finite number ≥ the bound.
    AtLeast(f64),
    /// A finite number > 0.
    Positive,
    /// An integer ≥ the bound.
    IntAtLeast(i64),
    /// An integer in the closed range.
    IntBetween(i64, i64),
}

impl ParamRange {
    /// Why `value` is outside the range, if it is.
    pub fn check(self, value: &ParamValue) -> Option<String> {
        match (self, value) {
            (ParamRange::AtLeast(min), ParamValue::Double(v)) if !(v.is_finite() && *v >= min) => {
                Some(format!("{v} must be a finite number ≥ {min}"))
            }
            (ParamRange::Positive, ParamValue::Double(v)) if !(v.is_finite() && *v > 0.0) => {
                Some(format!("{v} must be a finite number > 0"))
            }
            (ParamRange::IntAtLeast(min), ParamValue::Integer(v)) if *v < min => {
                Some(format!("must be at least {min}"))
            }
            (ParamRange::IntBetween(min, max), ParamValue::Integer(v))
                if !(min..=max).contains(v) =>
            {
                Some(format!("must be in {min}..={max}"))
            }
            _ => None,
        }
    }
}

impl Param {
    /// The value in `params`, as declared.
    pub fn get(&self, params: &MonitorParams) -> ParamValue {
        (self.get)(params)
    }
    /// The accepted spellings of a choice parameter; empty for the others.
    pub fn choices(&self) -> Vec<&'static str> {
        (self.choices)()
    }
}

fn text(s: &str) -> ParamValue {
    ParamValue::String(s.to_string())
}

/// Where a parameter value came from, for error messages.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A params file.
    File(PathBuf),
    /// A `-p` override.
    CommandLine,
    /// The final values, checked together after files and overrides.
    Merged,
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::File(p) => write!(f, "{}", p.display()),
            Origin::CommandLine => write!(f, "command line (-p)"),
            Origin::Merged => write!(f, "parameters (files and -p merged)"),
        }
    }
}

/// What is wrong with the parameters.
#[derive(Debug, Error)]
pub enum ParamsError {
    /// The file cannot be read.
    #[error("cannot read params file {}: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not YAML.
    #[error("params file {} is not valid YAML: {reason}", file.display())]
    Yaml {
        /// The file.
        file: PathBuf,
        /// Parser message.
        reason: String,
    },
    /// The file's layout is not `node: {ros__parameters: {...}}`.
    #[error("params file {}: at '{key}': {reason}", file.display())]
    Layout {
        /// The file.
        file: PathBuf,
        /// Path of the offending key.
        key: String,
        /// Why.
        reason: String,
    },
    /// A value has the wrong type or is out of range.
    #[error("{origin}: parameter '{key}': {reason}")]
    Value {
        /// File or command line.
        origin: Origin,
        /// Parameter name.
        key: String,
        /// Why.
        reason: String,
    },
    /// The node has no such parameter.
    #[error("{origin}: unknown parameter '{key}'{} (known: {known})", suggestion.as_ref().map(|s| format!("; did you mean '{s}'?")).unwrap_or_default())]
    Unknown {
        /// File or command line.
        origin: Origin,
        /// Parameter name.
        key: String,
        /// The nearest known name, when one is near enough to be a typo.
        suggestion: Option<String>,
        /// The known names.
        known: String,
    },
}

/// Flattened `(name, value)` pairs of one params file that apply to `node_fqn`.
pub fn read_params_file(
    file: &Path,
    node_fqn: &str,
) -> Result<Vec<(String, ParamValue)>, ParamsError> {
    let text = std::fs::read_to_string(file).map_err(|source| ParamsError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    parse_params_text(file, &text, node_fqn)
}

/// As [`read_params_file`], from the file's text (`file` names it in errors).
pub fn parse_params_text(
    file: &Path,
    text: &str,
    node_fqn: &str,
) -> Result<Vec<(String, ParamValue)>, ParamsError> {
    let doc: Value = yaml::from_str(text).map_err(|e| ParamsError::Yaml {
        file: file.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut out = Vec::new();
    match &doc {
        Value::Null => {}
        Value::Map(map) => walk_nodes(file, map, "", node_fqn, &mut out)?,
        _ => {
            return Err(ParamsError::Layout {
                file: file.to_path_buf(),
                key: String::new(),
                reason: "the top level must be a mapping of node names".into(),
            })
        }
    }
    Ok(out)
}

fn key_text(file: &Path, key: &Value, at: &str) -> Result<String, ParamsError> {
    match key {
        Value::String(s) => Ok(s.clone()),
        Value::Int(_) | Value::Float(_) | Value::Bool(_) => {
            Ok(key.scalar_text().unwrap_or_default())
        }
        _ => Err(ParamsError::Layout {
            file: file.to_path_buf(),
            key: at.to_string(),
            reason: "keys must be strings".into(),
        }),
    }
}

/// Walks node-name levels until `ros__parameters`.
fn walk_nodes(
    file: &Path,
    map: &Map,
    pattern: &str,
    node_fqn: &str,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), ParamsError> {
    for (key, value) in map {
        let key = key_text(file, key, pattern)?;
        if key == "ros__parameters" {
            if pattern.is_empty() {
                return Err(ParamsError::Layout {
                    file: file.to_path_buf(),
                    key,
                    reason: "ros__parameters must be under a node name".into(),
                });
            }
            if node_pattern_matches(pattern, node_fqn) {
                match value {
                    Value::Map(params) => {
                        flatten_params(file, params, "", out)?;
                    }
                    Value::Null => {}
                    _ => {
                        return Err(ParamsError::Layout {
                            file: file.to_path_buf(),
                            key: format!("{pattern}.ros__parameters"),
                            reason: "must be a mapping of parameter names".into(),
                        })
                    }
                }
            }
            continue;
        }
        let sub = if pattern.is_empty() {
            key.clone()
        } else {
            format!(
                "{}/{}",
                pattern.trim_end_matches('/'),
                key.trim_start_matches('/')
            )
        };
        match value {
            Value::Map(m) => walk_nodes(file, m, &sub, node_fqn, out)?,
            _ => {
                return Err(ParamsError::Layout {
                    file: file.to_path_buf(),
                    key: sub,
                    reason: "expected a mapping with ros__parameters under a node name".into(),
                })
            }
        }
    }
    Ok(())
}

fn flatten_params(
    file: &Path,
    map: &Map,
    prefix: &str,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), ParamsError> {
    for (key, value) in map {
        let key = key_text(file, key, prefix)?;
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            Value::Map(m) => flatten_params(file, m, &name, out)?,
            v => {
                let pv = param_value_from_yaml(v).map_err(|e| ParamsError::Value {
                    origin: Origin::File(file.to_path_buf()),
                    key: name.clone(),
                    reason: e.to_string(),
                })?;
                out.push((name, pv));
            }
        }
    }
    Ok(())
}

/// Does a params-file node pattern select the node `node_fqn` (`/ns/name`)?
/// A bare name (no `/`) matches the node's base name in any namespace; else
/// the pattern is read as absolute, `*` matching one name token and `**`
/// any number of them (including none).
pub fn node_pattern_matches(pattern: &str, node_fqn: &str) -> bool {
    let fqn: Vec<&str> = node_fqn.split('/').filter(|s| !s.is_empty()).collect();
    if !pattern.contains('/') {
        return match pattern {
            "*" | "**" => true,
            p => fqn.last() == Some(&p),
        };
    }
    let pat: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    glob_tokens(&pat, &fqn)
}

/// One pass over the pattern, O(pattern tokens × name tokens) whatever the `**`s:
/// `prefix[j]` says whether the pattern tokens read so far match `name[..j]`.
fn glob_tokens(pat: &[&str], name: &[&str]) -> bool {
    let mut prefix = vec![false; name.len() + 1];
    prefix[0] = true;
    for p in pat {
        if *p == "**" {
            // Any number of tokens: every j at or after a matched one.
            let mut matched = false;
            for m in prefix.iter_mut() {
                matched |= *m;
                *m = matched;
            }
        } else {
            for j in (1..=name.len()).rev() {
                prefix[j] = prefix[j - 1] && (*p == "*" || *p == name[j - 1]);
            }
            prefix[0] = false;
        }
        if !prefix.contains(&true) {
            return false;
        }
    }
    prefix[name.len()]
}

struct Setter<'a> {
    origin: &'a Origin,
    key: &'a str,
    value: &'a ParamValue,
}

impl Setter<'_> {
    fn err(&self, reason: impl Into<String>) -> ParamsError {
        ParamsError::Value {
            origin: self.origin.clone(),
            key: self.key.to_string(),
            reason: reason.into(),
        }
    }

    fn wrong_type(&self, want: &str) -> ParamsError {
        self.err(format!(
            "expected {want}, got the {} {}",
            self.value.type_name(),
            self.value.as_text()
        ))
    }

    fn f64(&self) -> Result<f64, ParamsError> {
        match self.value {
            ParamValue::Double(v) => Ok(*v),
            // Integers are accepted where a double is wanted (`rcl` would not).
            ParamValue::Integer(v) => Ok(*v as f64),
            _ => Err(self.wrong_type("a number")),
        }
    }

    fn string(&self) -> Result<String, ParamsError> {
        match self.value {
            ParamValue::String(s) => Ok(s.clone()),
            _ => Err(self.wrong_type("a string")),
        }
    }

    fn bool(&self) -> Result<bool, ParamsError> {
        match self.value {
            ParamValue::Bool(b) => Ok(*b),
            _ => Err(self.wrong_type("true or false")),
        }
    }

    fn u32(&self) -> Result<u32, ParamsError> {
        match self.value {
            ParamValue::Integer(v) => {
                u32::try_from(*v).map_err(|_| self.err(format!("{v} is not in 0..=4294967295")))
            }
            _ => Err(self.wrong_type("an integer")),
        }
    }

    fn i64(&self) -> Result<i64, ParamsError> {
        match self.value {
            ParamValue::Integer(v) => Ok(*v),
            _ => Err(self.wrong_type("an integer")),
        }
    }

    fn strings(&self) -> Result<Vec<String>, ParamsError> {
        match self.value {
            ParamValue::StringArray(v) => Ok(v.clone()),
            _ => Err(self.wrong_type("a list of strings")),
        }
    }

    fn choice<T: Choice>(&self) -> Result<T, ParamsError> {
        let text = self.string()?;
        (T::ALL.iter().copied())
            .find(|c| c.name() == text)
            .ok_or_else(|| {
                self.err(format!(
                    "'{text}' is not one of {}",
                    names::<T>().join(", ")
                ))
            })
    }
}

impl MonitorParams {
    /// The engine settings these parameters give (the engine's own defaults for what
    /// is not a parameter).
    pub fn engine_config(&self) -> crate::monitor::EngineConfig {
        crate::monitor::EngineConfig {
            speed_deadband_rpm: self.speed_deadband_rpm,
            load_deadband_nm: self.load_deadband_nm,
            max_recompute_rate_hz: self.max_recompute_rate_hz,
            stale_timeout_s: self.stale_timeout_s,
            warn_margin_factor: self.warn_margin_factor,
            error_margin_factor: self.error_margin_factor,
            hysteresis_percent: self.hysteresis_percent,
            min_dwell_s: self.min_dwell_s,
            orders: self.orders.clone(),
            modes: self.modes as usize,
            max_speed_rpm: self.max_speed_rpm,
            max_load_nm: self.max_load_nm,
            severity: crate::analysis::SeverityOptions {
                transmission_error_scale: self.transmission_error_scale,
                mesh_force_threshold: self.mesh_force_threshold,
                unbalance_amplification_threshold: self.unbalance_amplification_threshold,
                ..crate::analysis::SeverityOptions::default()
            },
            ..crate::monitor::EngineConfig::default()
        }
    }

    /// Defaults, then `files` in order, then `overrides` in order; validated.
    /// `node_fqn` (`/ns/name`) selects the blocks of the files.
    pub fn load(
        node_fqn: &str,
        files: &[PathBuf],
        overrides: &[(String, ParamValue)],
    ) -> Result<MonitorParams, ParamsError> {
        let mut params = MonitorParams::default();
        for file in files {
            let origin = Origin::File(file.clone());
            for (key, value) in read_params_file(file, node_fqn)? {
                params.set(&origin, &key, &value)?;
            }
        }
        for (key, value) in overrides {
            params.set(&Origin::CommandLine, key, value)?;
        }
        params.validate()?;
        Ok(params)
    }

    /// Sets one parameter from `origin`. Relative `model_file` values from a
    /// file are resolved against the file's directory.
    pub fn set(
        &mut self,
        origin: &Origin,
        key: &str,
        value: &ParamValue,
    ) -> Result<(), ParamsError> {
        let s = Setter { origin, key, value };
        match PARAMETERS.iter().find(|p| p.name == key) {
            Some(p) => (p.set)(self, &s),
            None => {
                let known: Vec<&str> = PARAMETERS.iter().map(|p| p.name).collect();
                // Clap's rule for flags: similar enough (Jaro 0.8) to be a typo.
                let suggestion = known
                    .iter()
                    .map(|k| (strsim::jaro(key, k), *k))
                    .filter(|(score, _)| *score > 0.8)
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, k)| k.to_string());
                Err(ParamsError::Unknown {
                    origin: origin.clone(),
                    key: key.to_string(),
                    suggestion,
                    known: known.join(", "),
                })
            }
        }
    }

    /// Checks ranges and cross-field rules.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let bad = |key: &str, reason: String| ParamsError::Value {
            origin: Origin::Merged,
            key: key.to_string(),
            reason,
        };
        for p in PARAMETERS {
            if let Some(reason) = p.range.check(&p.get(self)) {
                return Err(bad(p.name, reason));
            }
        }
        // The engine's own cross-field rule, not a second copy of it.
        crate::monitor::config::check_margin_factors(
            self.warn_margin_factor,
            self.error_margin_factor,
        )
        .map_err(|e| bad(e.key, e.reason))?;
        for (key, joint) in [
            ("speed_joint", &self.speed_joint),
            ("load_joint", &self.load_joint),
            ("dashboard_host", &self.dashboard_host),
        ] {
            if joint.is_empty() {
                return Err(bad(key, "must not be empty".into()));
            }
        }
        if let Some(dup) = self
            .orders
            .iter()
            .enumerate()
            .find(|(i, o)| self.orders[..*i].contains(o))
        {
            return Err(bad("orders", format!("'{}' is listed twice", dup.1)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(text.as_bytes()).unwrap();
        path
    }

    #[test]
    fn defaults_are_the_documented_ones_and_valid() {
        let p = MonitorParams::default();
        assert_eq!(p.speed_deadband_rpm, 5.0);
        assert_eq!(p.load_deadband_nm, 20.0);
        assert_eq!(p.max_recompute_rate_hz, 20.0);
        assert_eq!(p.stale_timeout_s, 2.0);
        assert_eq!(p.warn_margin_factor, 1.5);
        assert_eq!(p.modes, 30);
        assert_eq!(p.max_load_nm, 1e6);
        assert_eq!(p.speed_joint, "input_shaft");
        assert_eq!(p.hardware_id, "geared_rotor");
        p.validate().unwrap();
        assert_eq!(PARAMETERS[8].name, "speed_deadband_rpm");
        assert_eq!(PARAMETERS[8].get(&p), ParamValue::Double(5.0));
    }

    /// A value of the same type as `v` that differs from it and from every other
    /// parameter's (index `i`), valid for `param`.
    fn distinct(param: &Param, v: &ParamValue, i: usize) -> ParamValue {
        let choices = param.choices();
        match v {
            ParamValue::Double(_) => ParamValue::Double(1000.0 + i as f64),
            ParamValue::Integer(_) => ParamValue::Integer(100 + i as i64),
            ParamValue::Bool(b) => ParamValue::Bool(!b),
            ParamValue::StringArray(_) => ParamValue::StringArray(vec![format!("order {i}")]),
            ParamValue::String(s) if !choices.is_empty() => {
                let other = choices.iter().find(|c| *c != s).expect("a second choice");
                ParamValue::String(other.to_string())
            }
            ParamValue::String(_) => ParamValue::String(format!("value{i}")),
            other => panic!("{}: no parameter is a {}", param.name, other.type_name()),
        }
    }

    /// Each entry of the table reads and writes its own field: a value set through
    /// one name reads back through that name and leaves every other parameter as it
    /// was (two fields swapped between entries, of one type or not, fail here), and
    /// every current value reads back unchanged.
    #[test]
    fn every_parameter_round_trips_through_its_own_field_only() {
        let default = MonitorParams::default();
        let mut names: Vec<&str> = PARAMETERS.iter().map(|p| p.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), PARAMETERS.len(), "a name listed twice");
        for (i, param) in PARAMETERS.iter().enumerate() {
            let mut same = default.clone();
            same.set(&Origin::CommandLine, param.name, &param.get(&default))
                .unwrap_or_else(|e| panic!("{}: {e}", param.name));
            assert_eq!(same, default, "{} does not read back", param.name);

            let value = distinct(param, &param.get(&default), i);
            let mut changed = default.clone();
            changed
                .set(&Origin::CommandLine, param.name, &value)
                .unwrap_or_else(|e| panic!("{} = {value:?}: {e}", param.name));
            assert_eq!(param.get(&changed), value, "{}", param.name);
            assert_ne!(changed, default, "{} changes no field", param.name);
            for other in PARAMETERS.iter().filter(|o| o.name != param.name) {
                assert_eq!(
                    other.get(&changed),
                    other.get(&default),
                    "setting {} changed {}",
                    param.name,
                    other.name
                );
            }
        }
    }

    #[test]
    fn the_default_parameters_are_the_engines_defaults() {
        // Every engine setting the parameters carry maps back to the engine's own
        // default: a params file that sets nothing runs the engine as configured
        // by default.
        assert_eq!(
            MonitorParams::default().engine_config(),
            crate::monitor::EngineConfig::default()
        );
    }

    #[test]
    fn a_choice_error_lists_every_spelling() {
        let mut p = MonitorParams::default();
        let e = p
            .set(
                &Origin::CommandLine,
                "multiple_publishers",
                &ParamValue::String("both".into()),
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("'both' is not one of keep_first, refuse"), "{e}");
    }

    #[test]
    fn file_blocks_patterns_nesting_and_precedence() {
        let dir = tempfile::tempdir().unwrap();
        let a = write(
            dir.path(),
            "a.yaml",
            "/**:\n  ros__parameters:\n    modes: 12\n    model_file: models/rig.yaml\n    speed_unit: hz\n\
             /rig1/geared_rotor_monitor:\n  ros__parameters:\n    stale_timeout_s: 3\n\
             /other/geared_rotor_monitor:\n  ros__parameters:\n    modes: 99\n\
             rig1:\n  geared_rotor_monitor:\n    ros__parameters:\n      hardware_id: nested\n",
        );
        let b = write(
            dir.path(),
            "b.yaml",
            "/**/geared_rotor_monitor:\n  ros__parameters:\n    modes: 14\n    orders: [mesh A 1x]\n",
        );
        let p = MonitorParams::load(
            "/rig1/geared_rotor_monitor",
            &[a, b],
            &[("speed_deadband_rpm".into(), ParamValue::Double(7.5))],
        )
        .unwrap();
        assert_eq!(p.modes, 14, "later file wins");
        assert_eq!(p.stale_timeout_s, 3.0, "integer accepted for a double");
        assert_eq!(p.speed_unit, SpeedUnit::Hz);
        assert_eq!(p.hardware_id, "nested");
        assert_eq!(p.orders, vec!["mesh A 1x".to_string()]);
        assert_eq!(p.speed_deadband_rpm, 7.5);
        assert_eq!(p.model_file, Some(dir.path().join("models/rig.yaml")));
    }

    #[test]
    fn overrides_win_over_files_and_model_file_from_cli_is_as_given() {
        let dir = tempfile::tempdir().unwrap();
        let a = write(
            dir.path(),
            "a.yaml",
            "geared_rotor_monitor:\n  ros__parameters:\n    modes: 5\n",
        );
        let p = MonitorParams::load(
            "/x/geared_rotor_monitor",
            &[a],
            &[
                ("modes".into(), ParamValue::Integer(6)),
                ("model_file".into(), ParamValue::String("m.yaml".into())),
            ],
        )
        .unwrap();
        assert_eq!(p.modes, 6);
        assert_eq!(p.model_file, Some(PathBuf::from("m.yaml")));
    }

    #[test]
    fn nested_parameter_maps_are_flattened_with_dots() {
        let out = parse_params_text(
            Path::new("f.yaml"),
            "/**:\n  ros__parameters:\n    a:\n      b: 1\n      c: [x, y]\n",
            "/n",
        )
        .unwrap();
        assert_eq!(
            out,
            vec![
                ("a.b".to_string(), ParamValue::Integer(1)),
                (
                    "a.c".to_string(),
                    ParamValue::StringArray(vec!["x".into(), "y".into()])
                ),
            ]
        );
    }

    #[test]
    fn values_keep_their_yaml_types_and_bad_yaml_names_file_and_line() {
        let out = parse_params_text(
            Path::new("f.yaml"),
            "/**:\n  ros__parameters:\n    i: 1\n    d: 1.0\n    s: \"0.5\"\n    y: yes\n    \
             orders: [\"\"]\n    ns:\n      inner:\n        deep: -2\n",
            "/n",
        )
        .unwrap();
        assert_eq!(
            out,
            vec![
                ("i".to_string(), ParamValue::Integer(1)),
                ("d".to_string(), ParamValue::Double(1.0)),
                ("s".to_string(), ParamValue::String("0.5".into())),
                ("y".to_string(), ParamValue::String("yes".into())),
                (
                    "orders".to_string(),
                    ParamValue::StringArray(vec![String::new()])
                ),
                ("ns.inner.deep".to_string(), ParamValue::Integer(-2)),
            ]
        );
        let e = parse_params_text(
            Path::new("dir/p.yaml"),
            "/**:\n  ros__parameters:\n    a: 1\n    a: 2\n",
            "/n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("params file dir/p.yaml is not valid YAML: ")
                && e.contains("duplicate")
                && e.contains("at line 4 column 5"),
            "{e}"
        );
    }

    #[test]
    fn patterns() {
        assert!(node_pattern_matches("/**", "/a/b/n"));
        assert!(node_pattern_matches("/**/n", "/n"));
        assert!(node_pattern_matches("/**/n", "/a/b/n"));
        assert!(!node_pattern_matches("/**/n", "/a/b/m"));
        assert!(node_pattern_matches("/a/*", "/a/n"));
        assert!(!node_pattern_matches("/a/*", "/a/b/n"));
        assert!(node_pattern_matches("n", "/a/n"));
        assert!(node_pattern_matches("a/n", "/a/n"));
        assert!(!node_pattern_matches("/b/n", "/a/n"));
        assert!(node_pattern_matches("/**/a/**/n", "/a/n"));
        assert!(node_pattern_matches("/**/*/**", "/a/b/n"));
        assert!(!node_pattern_matches("/**/*/*/*/*/**", "/a/b/n"));
        assert!(node_pattern_matches("/a/**/**/n", "/a/n"));
    }

    #[test]
    fn many_double_stars_are_linear_not_exponential() {
        // Each `**` tried every split of the name: 3 tokens and 2000 `**` before a
        // token that never matches were ~1e9 calls (found by the params_file fuzzer).
        let pattern = format!("{}/nope", "/**".repeat(2000));
        let start = std::time::Instant::now();
        assert!(!node_pattern_matches(
            &pattern,
            "/rig/left/geared_rotor_monitor"
        ));
        assert!(node_pattern_matches(
            &format!("{}/geared_rotor_monitor", "/**".repeat(2000)),
            "/rig/left/geared_rotor_monitor"
        ));
        assert!(start.elapsed() < std::time::Duration::from_secs(1));
    }

    #[test]
    fn errors_name_file_key_and_reason() {
        let dir = tempfile::tempdir().unwrap();
        let bad_type = write(
            dir.path(),
            "t.yaml",
            "/**:\n  ros__parameters:\n    modes: lots\n",
        );
        let e = MonitorParams::load("/n", std::slice::from_ref(&bad_type), &[]).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("t.yaml") && text.contains("'modes'") && text.contains("integer"),
            "{text}"
        );

        let unknown = write(
            dir.path(),
            "u.yaml",
            "/**:\n  ros__parameters:\n    mode: 3\n",
        );
        let text = MonitorParams::load("/n", &[unknown], &[])
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("u.yaml")
                && text.contains("unknown parameter 'mode'; did you mean 'modes'?"),
            "{text}"
        );

        let choice = write(
            dir.path(),
            "c.yaml",
            "/**:\n  ros__parameters:\n    speed_unit: furlongs\n",
        );
        let text = MonitorParams::load("/n", &[choice], &[])
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("'furlongs' is not one of rpm, rad_per_s, hz"),
            "{text}"
        );

        let layout = write(dir.path(), "l.yaml", "/**:\n  modes: 3\n");
        let text = MonitorParams::load("/n", &[layout], &[])
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("l.yaml") && text.contains("/**/modes"),
            "{text}"
        );

        let yaml = write(dir.path(), "y.yaml", "/**: [unclosed\n");
        assert!(matches!(
            MonitorParams::load("/n", &[yaml], &[]),
            Err(ParamsError::Yaml { .. })
        ));

        let missing = dir.path().join("missing.yaml");
        let e = MonitorParams::load("/n", &[missing], &[]).unwrap_err();
        assert!(matches!(e, ParamsError::Read { .. }));
        assert!(e.to_string().contains("missing.yaml"));

        let e = MonitorParams::load(
            "/n",
            &[],
            &[("stale_timeout_s".into(), ParamValue::Double(-1.0))],
        )
        .unwrap_err();
        assert!(e.to_string().contains("stale_timeout_s"), "{e}");
        let e = MonitorParams::load(
            "/n",
            &[],
            &[("warn_margin_factor".into(), ParamValue::Double(0.5))],
        )
        .unwrap_err();
        assert!(e.to_string().contains("error_margin_factor"), "{e}");
        let e = MonitorParams::load("/n", &[], &[("modes".into(), ParamValue::Integer(-3))])
            .unwrap_err();
        assert!(e.to_string().contains("command line"), "{e}");
    }

    #[test]
    fn unit_conversion_to_rpm() {
        assert_eq!(SpeedUnit::Rpm.to_rpm(1500.0), 1500.0);
        assert!((SpeedUnit::RadPerS.to_rpm(std::f64::consts::TAU) - 60.0).abs() < 1e-12);
        assert_eq!(SpeedUnit::Hz.to_rpm(25.0), 1500.0);
    }
}
