//! The DDS context, configured from the standard ROS 2 environment.
//!
//! Owns: reading `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and
//! `ROS_LOCALHOST_ONLY` (ros2-client and RustDDS ignore them), and building
//! the RustDDS participant and ros2-client `Context` from them. With a
//! LOCALHOST (or OFF) range, or `ROS_LOCALHOST_ONLY=1`, the participant is
//! restricted to 127.0.0.1 for multicast and advertised locators. RustDDS's
//! `same_host_loopback` stays on (it is what lets same-host peers meet).
//!
//! Must not: read anything else from the environment, or create topics.

use std::net::{IpAddr, Ipv4Addr};

use thiserror::Error;

/// DDS settings taken from the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DdsEnv {
    /// `ROS_DOMAIN_ID`, 0..=232 (default 0).
    pub domain_id: u16,
    /// Restrict discovery and traffic to 127.0.0.1.
    pub localhost_only: bool,
}

/// What is wrong with the DDS environment, or why the participant failed.
#[derive(Debug, Error)]
pub enum ContextError {
    /// `ROS_DOMAIN_ID` is not an integer in 0..=232.
    #[error("ROS_DOMAIN_ID='{0}' is not an integer in 0..=232")]
    DomainId(String),
    /// Unknown `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE='{0}' is not one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT"
    )]
    DiscoveryRange(String),
    /// RustDDS or ros2-client refused to create the participant.
    #[error("cannot create the DDS participant on domain {domain_id}: {reason}")]
    Create {
        /// Domain id.
        domain_id: u16,
        /// RustDDS' message.
        reason: String,
    },
}

impl DdsEnv {
    /// Loopback only on `domain_id`: what every test should use.
    pub fn localhost(domain_id: u16) -> DdsEnv {
        DdsEnv {
            domain_id,
            localhost_only: true,
        }
    }

    /// From the process environment.
    pub fn from_env() -> Result<DdsEnv, ContextError> {
        DdsEnv::from_lookup(|k| std::env::var(k).ok())
    }

    /// From any lookup of environment variables (pure; for tests).
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> Result<DdsEnv, ContextError> {
        let domain_id = match lookup("ROS_DOMAIN_ID") {
            None => 0,
            Some(s) if s.trim().is_empty() => 0,
            Some(s) => match s.trim().parse::<u16>() {
                Ok(id) if id <= 232 => id,
                _ => return Err(ContextError::DomainId(s)),
            },
        };
        let range_localhost = match lookup("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            None => false,
            Some(s) => match s.trim() {
                "" | "SYSTEM_DEFAULT" | "SUBNET" => false,
                // OFF would mean "no automatic discovery at all"; RustDDS
                // cannot do that, so take the most restrictive thing it can.
                "LOCALHOST" | "OFF" => true,
                _ => return Err(ContextError::DiscoveryRange(s)),
            },
        };
        let legacy_localhost = lookup("ROS_LOCALHOST_ONLY").is_some_and(|s| s.trim() == "1");
        Ok(DdsEnv {
            domain_id,
            localhost_only: range_localhost || legacy_localhost,
        })
    }
}

/// The RustDDS participant for `env`.
pub fn domain_participant(env: DdsEnv) -> Result<rustdds::DomainParticipant, ContextError> {
    let mut builder = rustdds::DomainParticipantBuilder::new(env.domain_id);
    if env.localhost_only {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    builder.build().map_err(|e| ContextError::Create {
        domain_id: env.domain_id,
        reason: e.to_string(),
    })
}

/// A ros2-client context on the participant for `env`.
pub fn create_context(env: DdsEnv) -> Result<ros2_client::Context, ContextError> {
    let dp = domain_participant(env)?;
    ros2_client::Context::from_domain_participant(dp).map_err(|e| ContextError::Create {
        domain_id: env.domain_id,
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Result<DdsEnv, ContextError> {
        let map: std::collections::HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        DdsEnv::from_lookup(|k| map.get(k).cloned())
    }

    #[test]
    fn defaults_and_switches() {
        assert_eq!(
            env(&[]).unwrap(),
            DdsEnv {
                domain_id: 0,
                localhost_only: false
            }
        );
        assert_eq!(
            env(&[
                ("ROS_DOMAIN_ID", "42"),
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            ])
            .unwrap(),
            DdsEnv::localhost(42)
        );
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().localhost_only);
        assert!(!env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().localhost_only);
        assert!(
            env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")])
                .unwrap()
                .localhost_only
        );
        assert!(
            !env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])
                .unwrap()
                .localhost_only
        );
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
    }

    #[test]
    fn bad_values_are_named() {
        for bad in ["233", "-1", "x", "1.5"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert!(e.to_string().contains(bad), "{e}");
        }
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).unwrap_err();
        assert!(e.to_string().contains("LAN"), "{e}");
    }
}
