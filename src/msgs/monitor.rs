//! Our messages (ROS package `geared_rotor_monitor`): mirrors of `msg/*.msg`.
//!
//! The `.msg` files are the contract; field docs here are copied from their
//! comments. `tests/ros/ros_msgs.rs` checks names, order and types against them.

use serde::{Deserialize, Serialize};

use super::Header;

/// `LEVEL_OK` of `CriticalSpeedMargin.msg` / `CriticalSpeedAlert.msg`.
pub const LEVEL_OK: u8 = 0;
/// `LEVEL_WARN`.
pub const LEVEL_WARN: u8 = 1;
/// `LEVEL_ERROR`.
pub const LEVEL_ERROR: u8 = 2;
/// `LEVEL_STALE`.
pub const LEVEL_STALE: u8 = 3;

/// `EXCITATION_UNKNOWN` of `CriticalSpeedMargin.msg`: the margin alone decides.
pub const EXCITATION_UNKNOWN: u8 = 0;
/// `EXCITATION_EXCITED`: judged by its margin.
pub const EXCITATION_EXCITED: u8 = 1;
/// `EXCITATION_NOT_EXCITED`: reported, never alerted.
pub const EXCITATION_NOT_EXCITED: u8 = 2;

/// `Mode.msg`: one natural mode at the current operating point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Position in the list, sorted by `frequency_hz`.
    pub index: u32,
    /// Undamped natural frequency |λ|/(2π), Hz.
    pub frequency_hz: f64,
    /// |Im(λ)|/(2π), Hz; 0 for an overdamped root.
    pub damped_frequency_hz: f64,
    /// −Re(λ)/|λ|; 1 for an overdamped root.
    pub damping_ratio: f64,
    /// 2πζ/√(1−ζ²); +Inf when overdamped.
    pub log_dec: f64,
    /// Real eigenvalue.
    pub overdamped: bool,
    /// forward | backward | mixed | none.
    pub whirl: String,
    /// Share of the lateral orbit that whirls forward, 0..1.
    pub forward_fraction: f64,
    /// lateral | axial | torsional | coupled | rigid_body.
    pub kind: String,
    /// Kinetic-energy share in x, y, θx, θy.
    pub lateral_energy: f64,
    /// Share in z.
    pub axial_energy: f64,
    /// Share in θz.
    pub torsional_energy: f64,
}
super::ros_message!(Mode, "geared_rotor_monitor_msgs", "Mode");

/// `ModalState.msg`: modes at the operating point last solved.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModalState {
    /// Stamp = time of the input sample that triggered the solve.
    pub header: Header,
    /// Reference (input) shaft speed used for the solve, rpm.
    pub speed_rpm: f64,
    /// Input torque used for the solve, N·m.
    pub load_nm: f64,
    /// Mean mesh stiffness per helix at this load, model order, N/m.
    pub mesh_stiffness_n_per_m: Vec<f64>,
    /// False: the last solve failed and these modes are the last good ones.
    pub solve_ok: bool,
    /// Solves since start.
    pub solve_count: u32,
    /// The modes, by frequency.
    pub modes: Vec<Mode>,
}
super::ros_message!(ModalState, "geared_rotor_monitor_msgs", "ModalState");

/// `CriticalSpeedMargin.msg`: one (order, mode) separation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CriticalSpeedMargin {
    /// Readable order name, e.g. "mesh A 1x".
    pub order: String,
    /// Frequency of this order at the current speed, Hz.
    pub excitation_frequency_hz: f64,
    /// The mode's number at the critical speed, as `modal` and `critical-speeds` list
    /// the modes there (not an index into `ModalState.modes`).
    pub mode_index: u32,
    /// Hz.
    pub mode_frequency_hz: f64,
    /// (f_mode − f_order)/f_order·100.
    pub frequency_separation_percent: f64,
    /// The order line meets this mode's curve near the operating point.
    pub has_critical_speed: bool,
    /// Reference shaft speed of that crossing (NaN when none), rpm.
    pub critical_speed_rpm: f64,
    /// (N_c − N)/N·100 (NaN when none).
    pub speed_margin_percent: f64,
    /// API 684 from the mode's amplification factor.
    pub required_margin_percent: f64,
    /// Amplification factor.
    pub amplification_factor: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Whirl of the mode.
    pub whirl: String,
    /// Kind of the mode.
    pub kind: String,
    /// At the current speed trend; +Inf when not approaching, s.
    pub time_to_critical_s: f64,
    /// `LEVEL_*` of this (order, mode).
    pub level: u8,
    /// `EXCITATION_*` of this crossing.
    pub excitation: u8,
    /// The severity over its reference; NaN when unknown.
    pub severity_ratio: f64,
    /// The ratio at which a crossing counts as excited.
    pub severity_threshold: f64,
    /// Mesh orders: resonant dynamic mesh force of the set, N (0-peak); NaN otherwise.
    pub dynamic_mesh_force_n: f64,
    /// Mesh orders: K_v = 1 + F_dyn / F_static at the load; NaN otherwise.
    pub dynamic_factor: f64,
    /// Mesh orders: share of the mode's strain energy in the set's mesh springs.
    pub mesh_energy_share: f64,
    /// Shaft 1×: largest orbit (0-peak) on the shaft from the analysis unbalance, m.
    pub unbalance_response_m: f64,
}
super::ros_message!(
    CriticalSpeedMargin,
    "geared_rotor_monitor_msgs",
    "CriticalSpeedMargin"
);

/// `CriticalSpeedMargins.msg`: all watched separations at the operating point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CriticalSpeedMargins {
    /// Stamp of the operating point.
    pub header: Header,
    /// Reference (input) shaft speed, rpm.
    pub speed_rpm: f64,
    /// Filtered rate of change of `speed_rpm`, rpm/s.
    pub speed_trend_rpm_per_s: f64,
    /// N·m.
    pub load_nm: f64,
    /// Worst `CriticalSpeedMargin.level`.
    pub worst_level: u8,
    /// Load the critical speeds in `margins` were searched at (a load bucket's centre:
    /// this load's, or a neighbour's while this one's search is pending), N·m; NaN
    /// when none judged them.
    pub critical_speeds_load_nm: f64,
    /// The search for this load has not ended: critical speeds from a neighbouring
    /// load, or coverage WARNs, until it does.
    pub critical_search_pending: bool,
    /// The pairs.
    pub margins: Vec<CriticalSpeedMargin>,
}
super::ros_message!(
    CriticalSpeedMargins,
    "geared_rotor_monitor_msgs",
    "CriticalSpeedMargins"
);

/// `CriticalSpeedAlert.msg`: alert state of one (order, mode) pair.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CriticalSpeedAlert {
    /// Order name.
    pub order: String,
    /// Mode index.
    pub mode_index: u32,
    /// `LEVEL_*` now.
    pub level: u8,
    /// `LEVEL_*` before.
    pub previous_level: u8,
    /// This pair's level changed with this message.
    pub changed: bool,
    /// rpm.
    pub speed_rpm: f64,
    /// rpm.
    pub critical_speed_rpm: f64,
    /// Percent.
    pub speed_margin_percent: f64,
    /// Percent.
    pub frequency_separation_percent: f64,
    /// One line a person reads.
    pub message: String,
}
super::ros_message!(
    CriticalSpeedAlert,
    "geared_rotor_monitor_msgs",
    "CriticalSpeedAlert"
);

/// `CriticalSpeedAlerts.msg`: alert state of every watched pair.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CriticalSpeedAlerts {
    /// Stamp of the change.
    pub header: Header,
    /// Worst level among `alerts`.
    pub worst_level: u8,
    /// The pairs.
    pub alerts: Vec<CriticalSpeedAlert>,
}
super::ros_message!(
    CriticalSpeedAlerts,
    "geared_rotor_monitor_msgs",
    "CriticalSpeedAlerts"
);
