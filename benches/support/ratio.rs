//! Ratios of criterion medians measured in the same run (the baseline beside the fast
//! path), printed after a group, with the target where the issue sets one. Reads the
//! estimates criterion has just written; an estimate not rewritten by this run (a
//! filtered `cargo bench`) is not used.

use std::path::PathBuf;
use std::time::SystemTime;

/// Where criterion writes: `$CRITERION_HOME`, else `$CARGO_TARGET_DIR/criterion`, else
/// the package's `target/criterion` (criterion's own order of preference).
fn criterion_dir() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    if let Some(target) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(target).join("criterion");
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/criterion")
}

/// Criterion's directory name for an id: these characters become `_`.
fn safe(name: &str) -> String {
    name.replace(['?', '"', '/', '\\', '*', '<', '>', ':', '|', '^'], "_")
}

/// Milliseconds, in the unit that reads best.
pub fn show_ns(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.2} s", ns * 1e-9)
    } else if ns >= 1e6 {
        format!("{:.2} ms", ns * 1e-6)
    } else {
        format!("{:.1} µs", ns * 1e-3)
    }
}

pub struct Medians {
    since: SystemTime,
}

impl Medians {
    /// Only estimates written after this call count.
    pub fn new() -> Self {
        Self {
            since: SystemTime::now(),
        }
    }

    /// The median (ns) of `group`/`id` from this run, if criterion wrote it.
    pub fn median_ns(&self, group: &str, id: &str) -> Option<f64> {
        let path = criterion_dir()
            .join(safe(group))
            .join(safe(id))
            .join("new/estimates.json");
        let fresh = std::fs::metadata(&path)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t >= self.since);
        if !fresh {
            return None;
        }
        let text = std::fs::read_to_string(&path).ok()?;
        let json: serde_json::Value = serde_json::from_str(&text).ok()?;
        json["median"]["point_estimate"].as_f64()
    }

    /// Prints `baseline / fast` for two ids of `group`, and the fast median against
    /// `target_ns` when given.
    pub fn print_ratio(
        &self,
        group: &str,
        baseline_id: &str,
        fast_id: &str,
        target_ns: Option<f64>,
    ) {
        let (Some(base), Some(fast)) = (
            self.median_ns(group, baseline_id),
            self.median_ns(group, fast_id),
        ) else {
            println!("ratio {group}: {baseline_id} / {fast_id} not measured in this run");
            return;
        };
        self.print_line(group, baseline_id, base, fast_id, fast, target_ns);
    }

    /// As [`Self::print_ratio`] with a baseline timed outside criterion.
    pub fn print_ratio_to(
        &self,
        group: &str,
        baseline: &str,
        baseline_ns: f64,
        fast_id: &str,
        target_ns: Option<f64>,
    ) {
        let Some(fast) = self.median_ns(group, fast_id) else {
            println!("ratio {group}: {fast_id} not measured in this run");
            return;
        };
        self.print_line(group, baseline, baseline_ns, fast_id, fast, target_ns);
    }

    /// The median of `group`/`id` against `target_ns`, when there is no baseline.
    pub fn print_target(&self, group: &str, id: &str, target_ns: f64) {
        match self.median_ns(group, id) {
            Some(t) => println!(
                "target {group}: {id} {} (median); target ≤ {}: {}",
                show_ns(t),
                show_ns(target_ns),
                if t <= target_ns { "met" } else { "missed" }
            ),
            None => println!("target {group}: {id} not measured in this run"),
        }
    }

    fn print_line(
        &self,
        group: &str,
        baseline: &str,
        base: f64,
        fast_id: &str,
        fast: f64,
        target_ns: Option<f64>,
    ) {
        let target = target_ns.map_or(String::new(), |t| {
            format!(
                "; target ≤ {}: {}",
                show_ns(t),
                if fast <= t { "met" } else { "missed" }
            )
        });
        println!(
            "ratio {group}: {baseline} {} / {fast_id} {} = {:.1}× (medians){target}",
            show_ns(base),
            show_ns(fast),
            base / fast
        );
    }
}
