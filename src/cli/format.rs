//! Output formats shared by the analysis commands.

use clap::ValueEnum;

/// How results are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// Aligned columns for people.
    #[default]
    Table,
    Json,
    Csv,
}

/// How the commands whose results are not a single table print them
/// (check-model, simulate, calibrate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum TableOrJson {
    /// Lines for people.
    #[default]
    Table,
    Json,
}

/// Reads a machine file for a report and prints its model warnings (accepted but
/// unusual values) to stderr, one `warning: FILE: PATH: what` line each.
pub fn read_model(
    path: &std::path::Path,
) -> Result<crate::report::ModelFile, crate::report::ReportError> {
    let file = crate::report::ModelFile::read(path)?;
    for w in &file.model.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(file)
}

/// Which eigen-solver computes the modes (`--solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Full dense state-space eigen-solution at every point (all modes).
    Dense,
    /// The lowest modes only: continuation from point to point on small models,
    /// shift-invert Arnoldi on large ones; equal to dense to 1e-6 (checked in the tests).
    Fast,
}

impl From<SolverArg> for crate::modal::Solver {
    fn from(s: SolverArg) -> Self {
        match s {
            SolverArg::Dense => Self::Dense,
            SolverArg::Fast => Self::Fast,
        }
    }
}

/// Creates the folders of an output file's path, so `--out out/run.csv` works in a
/// fresh checkout as `replay --out` does.
pub fn create_parent(path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the folder {}", dir.display())),
        _ => Ok(()),
    }
}
