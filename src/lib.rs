//! geared_rotor_monitor: finite-element rotordynamics of geared multi-shaft
//! rotors (double-helical meshes, Timoshenko shafts, 6×6 bearings) and the
//! shells that put it on a test rig: a CLI, a ROS 2 node and bag tooling.
#![forbid(unsafe_code)]

pub mod analysis;
#[cfg(feature = "bag")]
pub mod bag;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "dashboard")]
pub mod dashboard;
pub mod fem;
pub mod modal;
pub mod model;
pub mod monitor;
pub mod msgs;
#[cfg(feature = "bag")]
pub mod params;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "json")]
pub mod report;
#[cfg(feature = "ros")]
pub mod ros;
#[cfg(feature = "bag")]
pub mod session;
pub mod sim;
pub mod yaml;

#[cfg(test)]
mod layers_test;
