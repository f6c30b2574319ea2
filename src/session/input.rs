//! Turning received input messages into `(stamp_ns, value)` samples.
//!
//! Owns: unit conversion to rpm and N·m, picking the named joint out of a
//! `JointState`, and the stamp rule (header stamp when the message has one
//! and it is not zero, else the receipt time on the node clock).
//!
//! Must not: judge values — NaN, negative or absurd values pass through to
//! the engine, which validates and counts them.

use thiserror::Error;

use crate::msgs::{Float64, Header, JointState, WrenchStamped};
use crate::params::SpeedUnit;

/// rad/s → rpm.
pub fn rad_per_s_to_rpm(speed_rad_per_s: f64) -> f64 {
    SpeedUnit::RadPerS.to_rpm(speed_rad_per_s)
}

/// Why a message gave no sample.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum SampleError {
    /// The joint is not in `name`.
    #[error("joint '{joint}' not in JointState (names: {names:?})")]
    MissingJoint {
        /// Wanted joint.
        joint: String,
        /// Names present.
        names: Vec<String>,
    },
    /// The joint is there but the velocity/effort array is too short.
    #[error(
        "JointState has joint '{joint}' but no {field} for it ({len} values for {names} names)"
    )]
    MissingValue {
        /// Wanted joint.
        joint: String,
        /// `velocity` or `effort`.
        field: &'static str,
        /// Length of that array.
        len: usize,
        /// Length of `name`.
        names: usize,
    },
}

/// The header stamp, or the receipt time when the header carries none.
pub fn stamp_or(header: &Header, receipt_ns: i64) -> i64 {
    if header.stamp.is_zero() {
        receipt_ns
    } else {
        header.stamp.to_nanos()
    }
}

fn joint_value(
    msg: &JointState,
    joint: &str,
    field: &'static str,
    values: &[f64],
) -> Result<f64, SampleError> {
    let i = msg
        .name
        .iter()
        .position(|n| n == joint)
        .ok_or_else(|| SampleError::MissingJoint {
            joint: joint.to_string(),
            names: msg.name.clone(),
        })?;
    values.get(i).copied().ok_or(SampleError::MissingValue {
        joint: joint.to_string(),
        field,
        len: values.len(),
        names: msg.name.len(),
    })
}

/// Speed sample `(stamp_ns, speed_rpm)` of a Float64 in `unit`, stamped at receipt.
pub fn speed_from_float64(msg: &Float64, unit: SpeedUnit, receipt_ns: i64) -> (i64, f64) {
    (receipt_ns, unit.to_rpm(msg.data))
}

/// Speed sample from the velocity (rad/s) of `joint`.
pub fn speed_from_joint_state(
    msg: &JointState,
    joint: &str,
    receipt_ns: i64,
) -> Result<(i64, f64), SampleError> {
    let v = joint_value(msg, joint, "velocity", &msg.velocity)?;
    Ok((stamp_or(&msg.header, receipt_ns), rad_per_s_to_rpm(v)))
}

/// Load sample `(stamp_ns, load_nm)` of a Float64 in N·m, stamped at receipt.
pub fn load_from_float64(msg: &Float64, receipt_ns: i64) -> (i64, f64) {
    (receipt_ns, msg.data)
}

/// Load sample from `wrench.torque.z`.
pub fn load_from_wrench(msg: &WrenchStamped, receipt_ns: i64) -> (i64, f64) {
    (stamp_or(&msg.header, receipt_ns), msg.wrench.torque.z)
}

/// Load sample from the effort (N·m) of `joint`.
pub fn load_from_joint_state(
    msg: &JointState,
    joint: &str,
    receipt_ns: i64,
) -> Result<(i64, f64), SampleError> {
    let v = joint_value(msg, joint, "effort", &msg.effort)?;
    Ok((stamp_or(&msg.header, receipt_ns), v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Time, Vector3, Wrench};

    fn js(stamp_ns: i64) -> JointState {
        JointState {
            header: Header {
                stamp: Time::from_nanos(stamp_ns),
                frame_id: String::new(),
            },
            name: vec!["output_shaft".into(), "input_shaft".into()],
            position: vec![],
            velocity: vec![1.0, 100.0],
            effort: vec![5.0],
        }
    }

    #[test]
    fn float64_units() {
        let m = Float64 { data: 50.0 };
        assert_eq!(speed_from_float64(&m, SpeedUnit::Rpm, 9), (9, 50.0));
        assert_eq!(speed_from_float64(&m, SpeedUnit::Hz, 9), (9, 3000.0));
        let (_, rpm) = speed_from_float64(&m, SpeedUnit::RadPerS, 9);
        assert!((rpm - 477.464_829_275_686).abs() < 1e-9, "{rpm}");
        // NaN passes through: the engine judges it.
        assert!(
            speed_from_float64(&Float64 { data: f64::NAN }, SpeedUnit::Rpm, 0)
                .1
                .is_nan()
        );
        assert_eq!(load_from_float64(&Float64 { data: -3.0 }, 4), (4, -3.0));
    }

    #[test]
    fn joint_state_picks_the_joint_and_its_stamp() {
        let (t, rpm) = speed_from_joint_state(&js(1_000), "input_shaft", 5).unwrap();
        assert_eq!(t, 1_000);
        assert!((rpm - 100.0 * 60.0 / std::f64::consts::TAU).abs() < 1e-9);
        // A zero stamp falls back to receipt time.
        assert_eq!(
            speed_from_joint_state(&js(0), "input_shaft", 5).unwrap().0,
            5
        );
        assert_eq!(
            load_from_joint_state(&js(7), "output_shaft", 5),
            Ok((7, 5.0))
        );
        assert!(matches!(
            load_from_joint_state(&js(7), "input_shaft", 5),
            Err(SampleError::MissingValue {
                field: "effort",
                len: 1,
                ..
            })
        ));
        assert!(matches!(
            speed_from_joint_state(&js(7), "nope", 5),
            Err(SampleError::MissingJoint { .. })
        ));
    }

    #[test]
    fn wrench_torque_z() {
        let w = WrenchStamped {
            header: Header {
                stamp: Time { sec: 2, nanosec: 5 },
                frame_id: "f".into(),
            },
            wrench: Wrench {
                force: Vector3::default(),
                torque: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 350.0,
                },
            },
        };
        assert_eq!(load_from_wrench(&w, 1), (2_000_000_005, 350.0));
    }
}
