//! Arguments and helpers shared by the analysis commands (campbell, critical-speeds,
//! mesh-map, convergence): model + load + format, the speed sweep, the order filter
//! and the progress bar. No physics here.

use super::format::{Format, SolverArg};
use crate::analysis::{excitation_orders, select_orders, ExcitationOrder};
use crate::fem::System;
use crate::model::Model;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `--model`, `--load-nm`, `--format`, `--quiet`.
#[derive(Debug, clap::Args)]
pub struct CommonArgs {
    /// Machine description file (YAML).
    #[arg(long)]
    pub model: PathBuf,
    /// Input torque on the reference shaft, N·m [default: the model's rated load].
    #[arg(long, allow_negative_numbers = true)]
    pub load_nm: Option<f64>,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// No progress bar (it is also off when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
}

/// `--from-rpm`, `--to-rpm`, `--steps`.
#[derive(Debug, clap::Args)]
pub struct SpeedSweepArgs {
    /// First reference shaft speed [default: half the minimum operating speed].
    #[arg(long, allow_negative_numbers = true)]
    pub from_rpm: Option<f64>,
    /// Last reference shaft speed [default: 1.3 × the trip speed].
    #[arg(long, allow_negative_numbers = true)]
    pub to_rpm: Option<f64>,
    /// Number of speeds (modal solves) of the sweep.
    #[arg(long, default_value_t = 101)]
    pub steps: usize,
}

/// `--solver dense|fast` of the sweeping commands.
#[derive(Debug, clap::Args)]
pub struct SolverArgs {
    /// `fast`: the lowest modes only, continued from speed to speed (small models) or
    /// by shift-invert Arnoldi (large ones), each equal to `dense` to 1e-6 on every
    /// mode reported; `dense`: the full state-space solve at every speed.
    #[arg(long, value_enum, default_value_t = SolverArg::Fast)]
    pub solver: SolverArg,
}

/// `--order NAME` (repeatable).
#[derive(Debug, clap::Args)]
pub struct OrderArgs {
    /// Only this excitation order, e.g. "mesh A 1×" ("x" for "×" is fine); repeatable
    /// [default: every order of the model's excitation section].
    #[arg(long = "order")]
    pub orders: Vec<String>,
}

/// The model, its assembled system and the load to use.
pub struct Loaded {
    pub model: Model,
    pub system: System,
    pub load_nm: f64,
}

impl CommonArgs {
    pub fn load(&self) -> anyhow::Result<Loaded> {
        let model = super::format::load_model(&self.model)?;
        let system =
            System::new(&model).with_context(|| format!("assembling {}", self.model.display()))?;
        let load_nm = self.load_nm.unwrap_or(model.operating.rated_load_nm);
        if !load_nm.is_finite() {
            anyhow::bail!("--load-nm {load_nm} is not a finite number");
        }
        Ok(Loaded {
            model,
            system,
            load_nm,
        })
    }
}

impl SpeedSweepArgs {
    /// (from, to) with the defaults filled in from the envelope.
    pub fn range(&self, model: &Model) -> anyhow::Result<(f64, f64)> {
        let from = self.from_rpm.unwrap_or(0.5 * model.operating.min_speed_rpm);
        let to = self.to_rpm.unwrap_or(1.3 * model.operating.trip_speed_rpm);
        if !(from.is_finite() && to.is_finite() && to > from) {
            anyhow::bail!(
                "speed range --from-rpm {from} --to-rpm {to}: need finite values with to > from"
            );
        }
        if self.steps < 2 {
            anyhow::bail!("--steps {}: need at least 2", self.steps);
        }
        Ok((from, to))
    }
}

impl OrderArgs {
    pub fn select(&self, model: &Model) -> anyhow::Result<Vec<ExcitationOrder>> {
        let all = excitation_orders(model);
        if self.orders.is_empty() {
            Ok(all)
        } else {
            Ok(select_orders(&all, &self.orders)?)
        }
    }
}

/// Upper edge of the band by default: 5 % above the highest order frequency at `to_rpm`.
pub fn default_band_hz(orders: &[ExcitationOrder], to_rpm: f64) -> f64 {
    let top = orders
        .iter()
        .map(|o| o.frequency_hz(to_rpm).abs())
        .fold(0.0, f64::max);
    if top > 0.0 {
        1.05 * top
    } else {
        1000.0
    }
}

/// A progress bar on stderr that appears only once a sweep has run for a second,
/// and never when stderr is not a terminal or `--quiet` is given.
pub struct Progress {
    bar: Option<ProgressBar>,
    start: Instant,
    shown: AtomicBool,
}

impl Progress {
    pub fn new(len: u64, quiet: bool, what: &str) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
            if let Ok(style) =
                ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta} left)")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_message(what.to_string());
            b
        });
        Self {
            bar,
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }

    pub fn tick(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
            if self.start.elapsed() > Duration::from_secs(1)
                && !self.shown.swap(true, Ordering::Relaxed)
            {
                b.set_draw_target(ProgressDrawTarget::stderr());
            }
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// "12.3" or "-" for non-finite numbers in tables.
pub fn num(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "-".into()
    }
}
