//! Nonlinear time-domain response of the geared rotor (issue 7): backlash,
//! time-varying mesh stiffness and static transmission error (paper §2.4–2.5,
//! eqs. 27–30, 33, 38).
//!
//! Owns the per-helix mesh force law ([`mesh_force`]), the implicit integrator
//! with its static loaded state and contact-event step control ([`integrate`]),
//! spectra with order labels ([`spectrum`]) and the run summary ([`report`]).
//! It reads matrices from `fem` and must not change them, read files, print,
//! plot or write bags: `report::simulate` runs it for a request and `cli::simulate`
//! is the shell.

pub mod integrate;
pub mod mesh_force;
pub mod report;
pub mod spectrum;

pub use integrate::{
    simulate, BearingTrace, ContactEvent, HelixTrace, ProbeTrace, SimError, SimOptions, SimResult,
    Simulation, SpeedProfile, State, StepStats, VariationModel,
};
pub use mesh_force::{
    Contact, HelixLaw, MeshForce, SteHarmonic, StiffnessVariation, TransmissionError,
};
pub use report::{summarize, Summary};
