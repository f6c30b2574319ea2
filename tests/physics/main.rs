//! The physics and the engine against analytic solutions, independent references
//! and the plain (dense, direct) answers: FE elements, modal solvers, analyses,
//! the time-domain simulation, calibration and the monitor verdict.
//!
//! One test binary (one link of the library) for all of these; each module is
//! the former test file of that name.

#[path = "../../benches/support/campbell_steps.rs"]
mod campbell_steps;
#[path = "../common/mod.rs"]
mod common;
#[path = "../../benches/support/gearbox.rs"]
mod gearbox;
#[path = "../sim_support/mod.rs"]
mod sim_support;

mod analysis_critical;
mod analysis_margins;
mod analysis_rig;
mod analysis_veering;
mod analytic_shaft;
mod arnoldi_vs_dense;
mod calibrate;
mod continuation_vs_dense;
mod detached_search;
mod large_model;
mod mesh_element;
mod mesh_response;
mod modal_session;
mod model_errors;
mod model_features;
mod monitor_verdict;
mod paper_calibrated;
mod paper_rig;
mod response;
mod runup_resonances;
mod severity;
mod sim_contact_loss;
mod sim_energy;
mod sim_linear_frf;
mod sim_runup;
mod sim_stagger;
mod stability;
mod supports;
