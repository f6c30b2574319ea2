//! `calibrate`: named parameters of a machine file fitted to modal targets (mode
//! frequencies, damping ratios, critical speeds, clear bands), the updated file's
//! text, and the fit's JSON (its own serialisation). Writing the updated file is the
//! caller's.

use super::ReportError;
use crate::analysis::calibrate::{
    calibration_from_yaml, fit_with_progress, parameter_from_arg, targets_from_csv,
    updated_machine_file, Calibration, Fit, FitOptions, Pairing, Problem,
};
use std::path::{Path, PathBuf};

/// What `calibrate` fits.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateRequest {
    /// Targets: a YAML file (`operating`, `parameters`, `targets`, `options`) or a CSV
    /// (by its `.csv` extension) of tap-test frequencies or of critical speeds.
    pub targets: PathBuf,
    /// Parameters to fit, `PATH=LOWER..UPPER` (e.g.
    /// `bearings[0].stiffness.x_x=1e7..1e9`), added to the targets file's.
    pub params: Vec<String>,
    /// Default speed of the targets (a CSV, or a YAML file without `operating`), rpm.
    pub speed_rpm: f64,
    /// Default input torque of the targets, N·m.
    pub load_nm: f64,
    /// Overrides the file's iteration limit.
    pub max_iterations: Option<usize>,
    /// Fit from N ≥ 1 starts (the file's values and N − 1 Latin-hypercube samples).
    pub starts: Option<usize>,
    /// Seed of the multi-start samples.
    pub seed: Option<u64>,
    /// Overrides the file's pairing of targets with modes.
    pub pairing: Option<Pairing>,
    /// Solve every point densely (all modes) instead of the session's fast choice.
    pub dense: bool,
}

impl CalibrateRequest {
    /// The targets file with the CLI's defaults (standstill, no load, the file's
    /// options).
    pub fn new(targets: impl Into<PathBuf>) -> Self {
        Self {
            targets: targets.into(),
            params: Vec::new(),
            speed_rpm: 0.0,
            load_nm: 0.0,
            max_iterations: None,
            starts: None,
            seed: None,
            pairing: None,
            dense: false,
        }
    }
}

/// A calibration read and checked, ready to fit: the caller learns the number of
/// starts (for a progress bar) before the fit.
#[derive(Debug)]
pub struct CalibrationRun {
    model: PathBuf,
    targets: PathBuf,
    problem: Problem,
}

impl CalibrationRun {
    /// Reads the machine file `model` and the targets, and checks every parameter path
    /// and target against the file.
    pub fn prepare(model: &Path, req: &CalibrateRequest) -> Result<Self, ReportError> {
        let read = |path: &Path| {
            std::fs::read_to_string(path).map_err(|source| ReportError::Io {
                context: format!("reading {}", path.display()),
                source,
            })
        };
        let model_text = read(model)?;
        let targets_text = read(&req.targets)?;
        let default_op = (req.speed_rpm, req.load_nm);
        let is_csv = req
            .targets
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let mut cal = if is_csv {
            Calibration {
                parameters: Vec::new(),
                targets: targets_from_csv(&targets_text, &req.targets, default_op)?,
                options: FitOptions::default(),
            }
        } else {
            calibration_from_yaml(&targets_text, &req.targets, Some(default_op))?
        };
        for p in &req.params {
            cal.parameters.push(parameter_from_arg(p)?);
        }
        if let Some(n) = req.max_iterations {
            cal.options.max_iterations = n;
        }
        if let Some(n) = req.starts {
            if n == 0 {
                return Err(ReportError::Request("--starts must be at least 1".into()));
            }
            cal.options.starts = n;
        }
        if let Some(s) = req.seed {
            cal.options.seed = s;
        }
        if let Some(p) = req.pairing {
            cal.options.pairing = p;
        }
        cal.options.solver_dense |= req.dense;
        let problem = Problem::new(&model_text, model, cal)?;
        Ok(Self {
            model: model.to_path_buf(),
            targets: req.targets.clone(),
            problem,
        })
    }

    /// The fit's starts (at least 1): how often [`Self::run`] calls `progress`.
    pub fn starts(&self) -> usize {
        self.problem.options.starts.max(1)
    }

    /// The checked problem: parameters, targets, options.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// Fits. `progress` is called as each start finishes.
    pub fn run(self, progress: &(dyn Fn() + Sync)) -> Result<CalibrateReport, ReportError> {
        let fit = fit_with_progress(&self.problem, progress)?;
        Ok(CalibrateReport {
            fit,
            problem: self.problem,
            model: self.model,
            targets: self.targets,
        })
    }
}

/// What `calibrate` found.
#[derive(Debug)]
pub struct CalibrateReport {
    pub fit: Fit,
    /// The problem fitted (its options: the iteration limit the fit ran under).
    pub problem: Problem,
    /// The machine file and the targets, as given.
    pub model: PathBuf,
    pub targets: PathBuf,
}

/// The calibration of the machine file `model`: [`CalibrationRun::prepare`], then
/// [`CalibrationRun::run`].
pub fn calibrate(
    model: &Path,
    req: &CalibrateRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<CalibrateReport, ReportError> {
    CalibrationRun::prepare(model, req)?.run(progress)
}

impl CalibrateReport {
    /// Whether a parameter is unidentifiable from these targets (the CLI's exit
    /// status 2).
    pub fn any_unidentifiable(&self) -> bool {
        self.fit.parameters.iter().any(|p| !p.identifiable)
    }

    /// The updated machine file (each calibrated value marked by a comment), with the
    /// header `calibrate --output` writes.
    pub fn updated_machine_file(&self) -> Result<String, ReportError> {
        let f = &self.fit;
        let header = vec![
            format!(
                "Calibrated by `geared_rotor_monitor calibrate` from {} with targets {}.",
                file_name(&self.model),
                file_name(&self.targets)
            ),
            format!(
                "Cost {:.3e} (from {:.3e}) after {} iterations{}; see the residual table of the run.",
                f.cost,
                f.initial_cost,
                f.iterations,
                if f.converged { ", converged" } else { ", NOT converged" }
            ),
            "Comments of the source file are not carried over; calibrated values are marked."
                .into(),
        ];
        Ok(updated_machine_file(&self.problem, f, &header)?)
    }

    /// The JSON of `calibrate --format json` as a value (keys in a `Value`'s order; the
    /// printed text keeps the fit's field order: [`Self::to_json_pretty`]).
    pub fn to_json(&self) -> serde_json::Value {
        super::value_of(&self.fit)
    }

    /// The text `calibrate --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.fit)
    }
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_json_has_a_residual_per_target_and_the_file_names_its_sources() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let req = CalibrateRequest {
            max_iterations: Some(2),
            ..CalibrateRequest::new(root.join("config/calibration/single_shaft_rotor.taptest.yaml"))
        };
        let run = CalibrationRun::prepare(&root.join("config/single_shaft_rotor.yaml"), &req)
            .expect("the bundled calibration");
        assert_eq!(run.starts(), 1);
        let targets = run.problem().targets.len();
        let report = run.run(&|| {}).expect("fit");
        let json = report.to_json();
        assert_eq!(json["residuals"].as_array().map(Vec::len), Some(targets));
        assert_eq!(json["parameters"].as_array().map(Vec::len), Some(2));
        let text = report.updated_machine_file().expect("updated file");
        assert!(text
            .contains("from single_shaft_rotor.yaml with targets single_shaft_rotor.taptest.yaml"));
        let zero = CalibrateRequest {
            starts: Some(0),
            ..req.clone()
        };
        let e = calibrate(&root.join("config/single_shaft_rotor.yaml"), &zero, &|| {})
            .expect_err("no start");
        assert_eq!(e.to_string(), "--starts must be at least 1");
    }
}
