//! Alert levels of the monitor: OK < WARN < ERROR < STALE, ordered by severity.
//!
//! Owns the level vocabulary of the engine; the message constants (`LEVEL_*` in
//! `msg/`) and the diagnostics names are its images at the shell boundary, through
//! [`Level::as_u8`] and [`Level::name`].

/// How close an (order, critical speed) pair is, or that nothing can be said.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub enum Level {
    /// Separated by more than the WARN threshold.
    #[default]
    Ok = 0,
    /// Inside warn_factor × the required margin, or not covered by the analysis.
    Warn = 1,
    /// Inside error_factor × the required margin.
    Error = 2,
    /// No valid speed for the stale timeout.
    Stale = 3,
}

impl Level {
    /// The value of the `LEVEL_*` constants in `msg/` and of diagnostic_msgs levels.
    pub fn as_u8(self) -> u8 {
        self as u8
    }

    /// Upper-case name as /diagnostics and /rosout show it.
    pub fn name(self) -> &'static str {
        match self {
            Level::Ok => "OK",
            Level::Warn => "WARN",
            Level::Error => "ERROR",
            Level::Stale => "STALE",
        }
    }

    /// The level of a `LEVEL_*` value (values above 3 are STALE).
    pub fn from_u8(v: u8) -> Level {
        match v {
            0 => Level::Ok,
            1 => Level::Warn,
            2 => Level::Error,
            _ => Level::Stale,
        }
    }
}

impl std::fmt::Display for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
