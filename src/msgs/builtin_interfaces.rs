//! `builtin_interfaces/msg/Time`.
//!
//! Our own struct rather than ros2-client's `Time`: this one has public
//! `sec`/`nanosec` fields and `Default`, which the message structs need;
//! conversions to and from ros2-client's type and nanoseconds are provided.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the Unix epoch
/// (or since the start of simulated time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds; negative before the epoch.
    pub sec: i32,
    /// Sub-second part, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Time {
    /// Time from nanoseconds since the epoch; the seconds saturate at the
    /// `i32` range (year 2038), as ROS does.
    pub fn from_nanos(stamp_ns: i64) -> Self {
        let sec = stamp_ns.div_euclid(1_000_000_000);
        let nanosec = stamp_ns.rem_euclid(1_000_000_000) as u32;
        let sec = sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        Time { sec, nanosec }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// True for the all-zero stamp publishers leave when they do not stamp.
    pub fn is_zero(self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}

#[cfg(feature = "ros")]
impl From<ros2_client::builtin_interfaces::Time> for Time {
    fn from(t: ros2_client::builtin_interfaces::Time) -> Self {
        Time::from_nanos(t.to_nanos())
    }
}

#[cfg(feature = "ros")]
impl From<Time> for ros2_client::builtin_interfaces::Time {
    fn from(t: Time) -> Self {
        ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
    }
}

super::ros_message!(Time, "builtin_interfaces", "Time");

#[cfg(test)]
mod tests {
    use super::Time;

    #[test]
    fn nanos_round_trip_including_negative() {
        for ns in [
            0_i64,
            1,
            999_999_999,
            1_700_000_000_123_456_789,
            -1,
            -1_500_000_000,
        ] {
            assert_eq!(Time::from_nanos(ns).to_nanos(), ns);
        }
        assert_eq!(
            Time::from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
    }
}
