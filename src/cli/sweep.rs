//! Arguments and helpers shared by the analysis commands (campbell, critical-speeds,
//! mesh-map, convergence, response): model + load + format, the speed sweep, the
//! order filter and the progress bar. Their meaning (defaults from the envelope, the
//! checks) is `report`'s; no physics here.

use super::format::{Format, SolverArg};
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
