//! `simulate`: the nonlinear time-domain response (backlash, time-varying mesh
//! stiffness, transmission error) at a constant speed or over a run-up, its summary
//! and the summary's JSON. The traces' CSV, the figure and the synthetic bag are the
//! caller's, from [`SimulateReport::result`].

use super::{ModelFile, ReportError};
use crate::fem::{Dof, System};
use crate::model::{Model, NodeId};
use crate::sim::{
    self, SimOptions, SimResult, SpeedProfile, Summary, TransmissionError, VariationModel,
};
use serde_json::json;

/// Which time-varying mesh stiffness a simulation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StiffnessVariation {
    /// Rectangular wave of ε_α with the model's peak-to-peak fraction.
    #[default]
    Model,
    /// Constant mean stiffness.
    Constant,
    /// Rectangular wave of ε_α with peak-to-peak 1/ε_α (contact-ratio model).
    Rectangular,
    /// Contact-line length model in ε_α, ε_β.
    ContactLine,
}

impl StiffnessVariation {
    /// The name in the summary's `run.stiffness_variation`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Model => "Model",
            Self::Constant => "Constant",
            Self::Rectangular => "Rectangular",
            Self::ContactLine => "ContactLine",
        }
    }
}

/// What `simulate` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateRequest {
    /// Reference-shaft speed (at the start of a run-up), rpm.
    pub speed_rpm: f64,
    /// End speed of a linear run-up over the whole duration; `None`: constant speed.
    pub to_rpm: Option<f64>,
    /// Simulated time, s (> 0).
    pub duration_s: f64,
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// Backlash per helix (half play along the tooth normal), µm; `None`: the model's.
    pub backlash_um: Option<f64>,
    /// Static transmission error amplitude at the mesh order on every helix, µm.
    pub ste_um: f64,
    pub stiffness_variation: StiffnessVariation,
    /// Time steps per mesh cycle at the highest speed.
    pub steps_per_mesh_cycle: f64,
    /// Displacements recorded as extra traces: `SHAFT:NODE:DOF` with DOF one of x, y,
    /// z or rx, ry, rz; NODE is the shaft's local node.
    pub probes: Vec<String>,
    /// Fraction of the run left out of the RMS and spectrum; `None`: 0.2 at constant
    /// speed, 0 for a run-up.
    pub settle_fraction: Option<f64>,
}

impl SimulateRequest {
    /// `duration_s` at `speed_rpm` with the CLI's defaults for the rest.
    pub fn new(speed_rpm: f64, duration_s: f64) -> Self {
        Self {
            speed_rpm,
            to_rpm: None,
            duration_s,
            load_nm: None,
            backlash_um: None,
            ste_um: 0.0,
            stiffness_variation: StiffnessVariation::Model,
            steps_per_mesh_cycle: 40.0,
            probes: Vec::new(),
            settle_fraction: None,
        }
    }

    /// The library's options for `model`, every value checked.
    pub fn options(&self, model: &Model) -> Result<SimOptions, ReportError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(ReportError::Request(format!(
                    "--{name} {v} is not a finite number"
                )))
            }
        };
        finite("speed-rpm", self.speed_rpm)?;
        let speed = match self.to_rpm {
            None => SpeedProfile::Constant {
                speed_rpm: self.speed_rpm,
            },
            Some(to) => SpeedProfile::Ramp {
                from_rpm: self.speed_rpm,
                to_rpm: finite("to-rpm", to)?,
                duration_s: self.duration_s,
            },
        };
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(ReportError::Request(format!(
                "--duration-s {} must be > 0",
                self.duration_s
            )));
        }
        let backlash_m = match self.backlash_um {
            Some(b) if b.is_finite() && b >= 0.0 => Some(b * 1e-6),
            Some(b) => {
                return Err(ReportError::Request(format!(
                    "--backlash-um {b} must be ≥ 0"
                )))
            }
            None => None,
        };
        let ste = finite("ste-um", self.ste_um)?;
        let probes = self
            .probes
            .iter()
            .map(|p| parse_probe(model, p))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SimOptions {
            probes,
            speed,
            duration_s: self.duration_s,
            load_nm: finite(
                "load-nm",
                self.load_nm.unwrap_or(model.operating.rated_load_nm),
            )?,
            steps_per_mesh_cycle: self.steps_per_mesh_cycle,
            backlash_m,
            ste: if ste != 0.0 {
                TransmissionError::mesh_order(ste * 1e-6)
            } else {
                TransmissionError::default()
            },
            variation: match self.stiffness_variation {
                StiffnessVariation::Model => VariationModel::FromModel,
                StiffnessVariation::Constant => VariationModel::Constant,
                StiffnessVariation::Rectangular => {
                    VariationModel::Rectangular { peak_to_peak: None }
                }
                StiffnessVariation::ContactLine => {
                    VariationModel::ContactLine { peak_to_peak: None }
                }
            },
            ..Default::default()
        })
    }
}

/// `SHAFT:NODE:DOF` → the global node and DOF.
pub fn parse_probe(model: &Model, text: &str) -> Result<(NodeId, Dof), ReportError> {
    let bad = |what: String| ReportError::Request(format!("--probe {text}: {what}"));
    let parts: Vec<&str> = text.rsplitn(3, ':').collect();
    let [dof, node, shaft] = parts.as_slice() else {
        return Err(bad("expected SHAFT:NODE:DOF".into()));
    };
    let s = model
        .shafts
        .iter()
        .find(|s| s.name == *shaft)
        .ok_or_else(|| bad(format!("no shaft named '{shaft}'")))?;
    let k: usize = node
        .parse()
        .map_err(|_| bad(format!("node '{node}' is not a number")))?;
    if k >= s.node_count() {
        return Err(bad(format!(
            "shaft '{shaft}' has nodes 0..={}",
            s.node_count() - 1
        )));
    }
    let dof = match *dof {
        "x" => Dof::X,
        "y" => Dof::Y,
        "z" => Dof::Z,
        "rx" => Dof::ThetaX,
        "ry" => Dof::ThetaY,
        "rz" => Dof::ThetaZ,
        other => return Err(bad(format!("DOF '{other}' is not x, y, z, rx, ry or rz"))),
    };
    Ok((s.node(k), dof))
}

/// A simulation checked and ready to run: the model assembled and the options
/// validated, so a caller can check its own inputs (the CLI's bag rate) in between,
/// as the command does.
#[derive(Debug)]
pub struct SimulationRun<'a> {
    file: &'a ModelFile,
    req: &'a SimulateRequest,
    system: System,
    options: SimOptions,
}

impl<'a> SimulationRun<'a> {
    /// Assembles `file`'s model and checks the request.
    pub fn prepare(file: &'a ModelFile, req: &'a SimulateRequest) -> Result<Self, ReportError> {
        let system =
            System::new(&file.model).map_err(ReportError::assembly("assembling the model"))?;
        let options = req.options(&file.model)?;
        Ok(Self {
            file,
            req,
            system,
            options,
        })
    }

    /// The library's options of the run.
    pub fn options(&self) -> &SimOptions {
        &self.options
    }

    /// Runs the simulation and summarises it. `progress(done, total)` is called every
    /// 1024 steps and at the end.
    pub fn run(self, progress: &mut dyn FnMut(u64, u64)) -> Result<SimulateReport, ReportError> {
        let load_nm = self.options.load_nm;
        let speed = self.options.speed;
        let sim = sim::Simulation::new(&self.system, self.options.clone()).map_err(|source| {
            ReportError::Simulation {
                context: format!("setting up the simulation of {}", self.file.path.display()),
                source,
            }
        })?;
        let result = sim
            .run(progress)
            .map_err(|source| ReportError::Simulation {
                context: "running the simulation".into(),
                source,
            })?;
        let settle_fraction = self
            .req
            .settle_fraction
            .unwrap_or(if self.req.to_rpm.is_some() { 0.0 } else { 0.2 });
        let summary = sim::summarize(&self.file.model, &result, settle_fraction, 8);
        Ok(SimulateReport {
            result,
            summary,
            settle_fraction,
            speed,
            load_nm,
            model_name: self.file.model.name.clone(),
            request: self.req.clone(),
        })
    }
}

/// What `simulate` found.
#[derive(Debug, Clone)]
pub struct SimulateReport {
    /// The traces.
    pub result: SimResult,
    pub summary: Summary,
    /// The fraction left out of the RMS and spectrum.
    pub settle_fraction: f64,
    /// The speed over the run.
    pub speed: SpeedProfile,
    /// The load, N·m.
    pub load_nm: f64,
    pub model_name: String,
    /// What was asked (the summary's `run`).
    pub request: SimulateRequest,
}

/// The simulation of `file`'s model: [`SimulationRun::prepare`], then
/// [`SimulationRun::run`].
pub fn simulate(
    file: &ModelFile,
    req: &SimulateRequest,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<SimulateReport, ReportError> {
    SimulationRun::prepare(file, req)?.run(progress)
}

impl SimulateReport {
    /// The JSON of `simulate --format json` (and of `--summary-json`): the summary
    /// and the `run` it describes.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = super::value_of(&self.summary);
        let req = &self.request;
        if let Some(obj) = v.as_object_mut() {
            obj.insert(
                "run".to_string(),
                json!({
                    "model": self.model_name,
                    "speed_rpm": req.speed_rpm,
                    "to_rpm": req.to_rpm,
                    "duration_s": req.duration_s,
                    "load_nm": self.load_nm,
                    "backlash_um": req.backlash_um,
                    "ste_um": req.ste_um,
                    "stiffness_variation": req.stiffness_variation.as_str(),
                    "steps": self.result.stats.output_steps,
                    "substeps": self.result.stats.substeps,
                    "factorizations": self.result.stats.factorizations,
                }),
            );
        }
        v
    }

    /// The text `simulate --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_json_carries_the_run_and_counts_its_steps() {
        let file = super::super::tests::rig();
        let req = SimulateRequest {
            probes: vec!["input:2:x".into()],
            stiffness_variation: StiffnessVariation::ContactLine,
            ..SimulateRequest::new(3000.0, 0.005)
        };
        let mut calls = 0;
        let report = simulate(&file, &req, &mut |done, total| {
            calls += 1;
            assert!(done <= total);
        })
        .expect("simulation");
        assert!(calls >= 1);
        let json = report.to_json();
        assert_eq!(json["run"]["stiffness_variation"], "ContactLine");
        assert_eq!(json["run"]["speed_rpm"], 3000.0);
        assert_eq!(json["run"]["to_rpm"], serde_json::Value::Null);
        assert_eq!(json["run"]["steps"], report.result.stats.output_steps);
        assert!(!report.result.time_s.is_empty());
        assert_eq!(report.result.probes.len(), 1);
        assert_eq!(report.settle_fraction, 0.2);
        let e = SimulationRun::prepare(&file, &SimulateRequest::new(3000.0, 0.0))
            .expect_err("no duration");
        assert_eq!(e.to_string(), "--duration-s 0 must be > 0");
    }
}
