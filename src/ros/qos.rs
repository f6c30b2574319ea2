//! QoS profiles of the node's topics.
//!
//! Owns: one function per kind of topic, so every publisher and subscriber
//! (and the tests' peers) use the same profiles:
//! - inputs, `sensor_data`: best effort, volatile (`rclcpp::SensorDataQoS`);
//!   a best-effort reader matches reliable and best-effort writers alike;
//! - inputs, `reliable`: reliable, volatile (matches only reliable writers);
//! - both inputs keep the last `input_qos_depth` samples (default 1000, a
//!   second at 1 kHz), not rclcpp's 5 or 10, so a node the machine leaves
//!   unscheduled for a few milliseconds loses nothing;
//! - `modal_state`, `critical_speed_margins`: reliable, volatile, keep last 10;
//! - `critical_speed_alerts`: reliable, transient-local, keep last 1, so a
//!   late subscriber (asking transient-local) gets the current state;
//! - `/diagnostics`: reliable, volatile, keep last 10 — what
//!   `diagnostic_updater` offers and `diagnostic_aggregator` /
//!   `rqt_robot_monitor` (reliable or best-effort readers) accept.
//!
//! `/rosout` and the parameter services get their QoS from ros2-client.

use ros2_client::qos::{Durability, History, QosProfile, WhenFull};

use crate::bag::qos as bag_qos;
use crate::params::InputQos;
use crate::session::OutputTopic;

/// Best effort, volatile, keep last 5.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// Reliable, volatile, keep last 10.
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The inputs' profile for the `input_qos` and `input_qos_depth` parameters: the
/// kind's reliability and durability, keep last `depth` (at least 1).
pub fn input(kind: InputQos, depth: u32) -> QosProfile {
    let base = match kind {
        InputQos::SensorData => sensor_data(),
        InputQos::Reliable => reliable(),
    };
    base.history(History::KeepLast {
        depth: depth.max(1) as usize,
    })
}

/// The DDS profile of a recorded (or declared) one.
pub fn from_profile(p: &bag_qos::QosProfile) -> QosProfile {
    let base = QosProfile::publisher_default();
    let base = match p.reliability {
        bag_qos::Reliability::BestEffort => base.reliability_best_effort(),
        _ => base.reliability_reliable(WhenFull::DEFAULT),
    };
    let base = match p.durability {
        bag_qos::Durability::TransientLocal => base.durability(Durability::TransientLocal),
        _ => base.durability(Durability::Volatile),
    };
    match p.history {
        bag_qos::History::KeepAll => base.history(History::KeepAll),
        _ => base.history(History::KeepLast {
            depth: p.depth.max(1) as usize,
        }),
    }
}

/// The profile of one of the monitor's outputs, as the session declares it (the
/// replay records the same in its bags).
pub fn output(topic: OutputTopic) -> QosProfile {
    from_profile(&topic.qos())
}

/// `modal_state` and `critical_speed_margins`.
pub fn outputs() -> QosProfile {
    output(OutputTopic::Margins)
}

/// `critical_speed_alerts`: reliable, transient-local, keep last 1.
pub fn alerts() -> QosProfile {
    output(OutputTopic::Alerts)
}

/// `/clock` as `play --clock` publishes it: reliable, volatile, keep last 1 (only the
/// latest time matters; a best-effort reader, as the node's, matches it too).
pub fn clock() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// `/diagnostics`: reliable, volatile, keep last 10.
pub fn diagnostics() -> QosProfile {
    output(OutputTopic::Diagnostics)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn profiles() {
        assert_eq!(sensor_data().reliability, Reliability::BestEffort);
        assert_eq!(sensor_data().history, History::KeepLast { depth: 5 });
        assert!(matches!(
            outputs().reliability,
            Reliability::Reliable { .. }
        ));
        assert_eq!(alerts().durability, Durability::TransientLocal);
        assert_eq!(alerts().history, History::KeepLast { depth: 1 });
        assert_eq!(diagnostics().history, History::KeepLast { depth: 10 });
        let reliable_input = input(InputQos::Reliable, 1000);
        assert_eq!(reliable_input.reliability, reliable().reliability);
        assert_eq!(reliable_input.durability, Durability::Volatile);
        assert_eq!(reliable_input.history, History::KeepLast { depth: 1000 });
        let sensor_input = input(InputQos::SensorData, 0);
        assert_eq!(sensor_input.reliability, Reliability::BestEffort);
        assert_eq!(sensor_input.history, History::KeepLast { depth: 1 });
        assert_eq!(outputs(), reliable(), "the declared output profile");
        assert_eq!(diagnostics(), reliable());
        assert_eq!(output(OutputTopic::ModalState), outputs());
    }
}
