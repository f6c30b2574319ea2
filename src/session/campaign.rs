//! A test campaign: many recorded bags replayed in parallel, one summary.
//!
//! Owns: expanding the inputs (bags, or folders of bags) into one output
//! directory per bag ([`plan`]), running [`super::replay::replay`] on each
//! with its own engine on a pool of threads ([`run`]), the per-bag summary
//! ([`BagSummary`]: alert counts, time at each worst level, minimum margin
//! per critical speed, or why the bag failed) and the campaign's CSV files
//! ([`write_csv`]). JSON is the caller's (it has serde_json).
//!
//! Every bag is replayed exactly as `replay` replays it alone: same
//! parameters, a fresh engine, its own output bag; the order of the
//! summaries is the order of the plan, whatever order the threads finish in.
//!
//! Must not: share an engine between bags, or stop the campaign at a bad bag
//! (it is reported and the others go on).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Serialize;

use super::port::MonitorPort;
use super::replay::{self, MinimumMargin, ReplayOptions, ReplayReport, Transition};
use crate::params::MonitorParams;

/// One bag of a campaign and where its outputs go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlannedBag {
    /// The bag (directory, .mcap or .db3).
    pub bag: PathBuf,
    /// Its output bag directory, inside the campaign directory.
    pub out_dir: PathBuf,
}

/// Whether `path` is one bag: a directory with `metadata.yaml`, or an `.mcap` /
/// `.db3` file.
pub fn is_bag(path: &Path) -> bool {
    if path.is_dir() {
        return path.join("metadata.yaml").is_file();
    }
    matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("mcap" | "db3")
    )
}

/// Why a campaign could not be planned.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// An input is neither a bag nor a folder holding any.
    #[error("{0}: not a bag (a directory with metadata.yaml, an .mcap or a .db3 file) nor a folder of bags")]
    NotABag(PathBuf),
    /// A folder could not be listed.
    #[error("cannot list {path}: {source}")]
    List {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The bags of `inputs` (each a bag, or a folder whose entries that are bags are
/// taken, in name order) with an output directory each under `out`, named after the
/// bag (`name`, `name_2`, … when two bags share a name).
pub fn plan(inputs: &[PathBuf], out: &Path) -> Result<Vec<PlannedBag>, PlanError> {
    let mut bags = Vec::new();
    for input in inputs {
        if is_bag(input) {
            bags.push(input.clone());
            continue;
        }
        if !input.is_dir() {
            return Err(PlanError::NotABag(input.clone()));
        }
        let list = |source| PlanError::List {
            path: input.clone(),
            source,
        };
        let mut entries: Vec<PathBuf> = std::fs::read_dir(input)
            .map_err(list)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()
            .map_err(list)?;
        entries.sort();
        let found: Vec<PathBuf> = entries.into_iter().filter(|p| is_bag(p)).collect();
        if found.is_empty() {
            return Err(PlanError::NotABag(input.clone()));
        }
        bags.extend(found);
    }
    let mut used: BTreeMap<String, usize> = BTreeMap::new();
    Ok(bags
        .into_iter()
        .map(|bag| {
            let stem = (bag.file_stem())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "bag".to_string());
            let n = used.entry(stem.clone()).or_insert(0);
            *n += 1;
            let name = if *n == 1 { stem } else { format!("{stem}_{n}") };
            PlannedBag {
                out_dir: out.join(name),
                bag,
            }
        })
        .collect())
}

/// Seconds at each worst level (over every order and mode) between two bag times.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LevelTimes {
    /// Every pair OK.
    pub ok_s: f64,
    /// The worst pair WARN.
    pub warn_s: f64,
    /// The worst pair ERROR.
    pub error_s: f64,
    /// The worst pair STALE.
    pub stale_s: f64,
}

/// The time at each worst level from `start_s` to `end_s` (bag seconds), from the
/// alert `transitions` in time order: a pair is at its first transition's previous
/// level until then, and the worst level is the numeric maximum (STALE 3 above ERROR 2,
/// as in `/diagnostics`).
pub fn time_in_levels(transitions: &[Transition], start_s: f64, end_s: f64) -> LevelTimes {
    let mut levels: BTreeMap<(&str, u32), u8> = BTreeMap::new();
    for t in transitions {
        levels
            .entry((t.order.as_str(), t.mode_index))
            .or_insert(t.previous_level);
    }
    let worst = |levels: &BTreeMap<(&str, u32), u8>| levels.values().copied().max().unwrap_or(0);
    let mut times = LevelTimes::default();
    let mut add = |level: u8, dt: f64| match level {
        0 => times.ok_s += dt,
        1 => times.warn_s += dt,
        2 => times.error_s += dt,
        _ => times.stale_s += dt,
    };
    let mut at = start_s;
    for t in transitions {
        let now = t.bag_time_s.clamp(at, end_s.max(at));
        add(worst(&levels), now - at);
        at = now;
        levels.insert((t.order.as_str(), t.mode_index), t.level);
    }
    add(worst(&levels), (end_s - at).max(0.0));
    times
}

/// What one bag of a campaign gave.
#[derive(Clone, Debug, Serialize)]
pub struct BagSummary {
    /// The bag.
    pub bag: PathBuf,
    /// Its output bag directory (with margins.csv).
    pub out_dir: PathBuf,
    /// `ok`, `partial` (the bag could be read only in part) or `failed`.
    pub status: &'static str,
    /// Why it failed or was read only in part.
    pub error: Option<String>,
    /// Bag time covered, s.
    pub duration_s: f64,
    /// Messages read.
    pub messages: u64,
    /// Speed samples given to the engine.
    pub speed_samples: u64,
    /// Input messages that gave no sample.
    pub decode_failures: u64,
    /// Alert changes to WARN, to ERROR, to STALE.
    pub to_warn: u64,
    /// Changes to ERROR.
    pub to_error: u64,
    /// Changes to STALE.
    pub to_stale: u64,
    /// Time at each worst level.
    pub level_times: LevelTimes,
    /// Minimum |margin| per critical speed (and per uncovered order).
    pub minimum_margins: Vec<MinimumMargin>,
}

impl BagSummary {
    /// The summary of a replay of `planned` that gave `report`.
    pub fn of_report(planned: &PlannedBag, report: &ReplayReport) -> BagSummary {
        let count = |level: u8| {
            (report.transitions.iter())
                .filter(|t| t.level == level && t.previous_level != level)
                .count() as u64
        };
        let duration_s = report.bag_end_ns.saturating_sub(report.bag_start_ns) as f64 * 1e-9;
        BagSummary {
            bag: planned.bag.clone(),
            out_dir: planned.out_dir.clone(),
            status: if report.bag_error.is_some() {
                "partial"
            } else if report.no_verdict().is_some() {
                "no verdict"
            } else {
                "ok"
            },
            error: report
                .bag_error
                .clone()
                .or_else(|| report.no_verdict().map(|why| format!("no verdict: {why}"))),
            duration_s,
            messages: report.messages_read,
            speed_samples: report.speed_samples,
            decode_failures: report.decode_failures,
            to_warn: count(1),
            to_error: count(2),
            to_stale: count(3),
            level_times: time_in_levels(&report.transitions, 0.0, duration_s),
            minimum_margins: report.minimum_margins.clone(),
        }
    }

    /// The summary of a bag that could not be replayed.
    pub fn failed(planned: &PlannedBag, error: String) -> BagSummary {
        BagSummary {
            bag: planned.bag.clone(),
            out_dir: planned.out_dir.clone(),
            status: "failed",
            error: Some(error),
            duration_s: 0.0,
            messages: 0,
            speed_samples: 0,
            decode_failures: 0,
            to_warn: 0,
            to_error: 0,
            to_stale: 0,
            level_times: LevelTimes::default(),
            minimum_margins: Vec::new(),
        }
    }

    /// The closest approach of the bag: the minimum margin of smallest magnitude.
    pub fn closest(&self) -> Option<&MinimumMargin> {
        (self.minimum_margins.iter())
            .filter(|m| m.speed_margin_percent.is_finite())
            .min_by(|a, b| (a.speed_margin_percent.abs()).total_cmp(&b.speed_margin_percent.abs()))
    }
}

/// Replays every planned bag, `jobs` at a time, each with a port from `make_port`;
/// `done` is called (from the worker threads, one at a time) as each bag finishes.
/// The summaries come back in plan order.
pub fn run(
    bags: &[PlannedBag],
    params: &MonitorParams,
    options: &ReplayOptions,
    jobs: usize,
    make_port: &(dyn Fn(&MonitorParams) -> anyhow::Result<Box<dyn MonitorPort>> + Sync),
    done: &(dyn Fn(&BagSummary) + Sync),
) -> Vec<BagSummary> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<BagSummary>>> = Mutex::new(vec![None; bags.len()]);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, bags.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(planned) = bags.get(i) else { return };
                let summary = match make_port(params) {
                    Err(e) => BagSummary::failed(planned, format!("{e:#}")),
                    Ok(port) => match replay::replay(
                        &planned.bag,
                        params,
                        port,
                        &planned.out_dir,
                        options,
                        &mut |_, _| {},
                    ) {
                        Ok(report) => BagSummary::of_report(planned, &report),
                        Err(e) => BagSummary::failed(planned, e.to_string()),
                    },
                };
                // One lock: `done` is called one bag at a time, then the summary is kept.
                let mut r = results.lock().unwrap_or_else(|p| p.into_inner());
                done(&summary);
                r[i] = Some(summary);
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    (results.into_iter().zip(bags))
        .map(|(s, planned)| {
            s.unwrap_or_else(|| BagSummary::failed(planned, "not replayed".to_string()))
        })
        .collect()
}

fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6}")
    } else {
        String::new()
    }
}

/// Writes `dir/summary.csv` (one row per bag) and `dir/minimum_margins.csv` (one row
/// per bag and critical speed); returns their paths.
pub fn write_csv(dir: &Path, summaries: &[BagSummary]) -> std::io::Result<(PathBuf, PathBuf)> {
    let summary_path = dir.join("summary.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&summary_path)?);
    writeln!(
        f,
        "bag,status,duration_s,messages,speed_samples,decode_failures,to_warn,to_error,to_stale,time_ok_s,time_warn_s,time_error_s,time_stale_s,closest_order,closest_mode,closest_critical_speed_rpm,closest_margin_percent,closest_required_margin_percent,error"
    )?;
    for s in summaries {
        let t = &s.level_times;
        let (order, mode, critical, margin, required) = match s.closest() {
            Some(m) => (
                csv_text(&m.order),
                m.mode_index.to_string(),
                csv_number(m.critical_speed_rpm),
                csv_number(m.speed_margin_percent),
                csv_number(m.required_margin_percent),
            ),
            None => Default::default(),
        };
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{order},{mode},{critical},{margin},{required},{}",
            csv_text(&s.bag.display().to_string()),
            s.status,
            csv_number(s.duration_s),
            s.messages,
            s.speed_samples,
            s.decode_failures,
            s.to_warn,
            s.to_error,
            s.to_stale,
            csv_number(t.ok_s),
            csv_number(t.warn_s),
            csv_number(t.error_s),
            csv_number(t.stale_s),
            csv_text(s.error.as_deref().unwrap_or("")),
        )?;
    }
    f.flush()?;
    let margins_path = dir.join("minimum_margins.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&margins_path)?);
    writeln!(
        f,
        "bag,order,mode,critical_speed_rpm,min_margin_percent,required_margin_percent,bag_time_s,speed_rpm"
    )?;
    for s in summaries {
        for m in &s.minimum_margins {
            writeln!(
                f,
                "{},{},{},{},{},{},{},{}",
                csv_text(&s.bag.display().to_string()),
                csv_text(&m.order),
                m.mode_index,
                csv_number(m.critical_speed_rpm),
                csv_number(m.speed_margin_percent),
                csv_number(m.required_margin_percent),
                csv_number(m.bag_time_s),
                csv_number(m.speed_rpm),
            )?;
        }
    }
    f.flush()?;
    Ok((summary_path, margins_path))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn change(t_s: f64, order: &str, mode: u32, from: u8, to: u8) -> Transition {
        Transition {
            stamp_ns: 0,
            bag_time_s: t_s,
            order: order.into(),
            mode_index: mode,
            previous_level: from,
            level: to,
            speed_rpm: 0.0,
            speed_margin_percent: 0.0,
            message: String::new(),
        }
    }

    #[test]
    fn time_at_the_worst_level_adds_up_to_the_bag() {
        let t = [
            change(1.0, "mesh 1x", 3, 0, 1),
            change(2.0, "shaft 1x", 1, 0, 2),
            change(3.5, "mesh 1x", 3, 1, 0),
            change(4.0, "shaft 1x", 1, 2, 1),
            change(6.0, "shaft 1x", 1, 1, 0),
        ];
        let times = time_in_levels(&t, 0.0, 10.0);
        assert_eq!(
            times,
            LevelTimes {
                ok_s: 1.0 + 4.0,
                warn_s: 1.0 + 2.0,
                error_s: 2.0,
                stale_s: 0.0,
            }
        );
        assert_eq!(time_in_levels(&[], 0.0, 3.0).ok_s, 3.0);
        // A stream that starts STALE (no speed yet) counts it until the change.
        let stale = [change(0.5, "mesh 1x", 3, 3, 0)];
        assert_eq!(time_in_levels(&stale, 0.0, 2.0).stale_s, 0.5);
    }

    #[test]
    fn plan_takes_bags_and_folders_of_bags_and_names_outputs_uniquely() {
        let dir = tempfile::tempdir().expect("temp dir");
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        for d in [&a, &b] {
            std::fs::create_dir_all(d.join("run")).expect("mkdir");
            std::fs::write(d.join("run/metadata.yaml"), "").expect("write");
            std::fs::write(d.join("steady.mcap"), "").expect("write");
            std::fs::write(d.join("notes.txt"), "").expect("write");
        }
        let out = dir.path().join("out");
        let planned = plan(&[a.clone(), b.join("run")], &out).expect("plans");
        let names: Vec<_> = (planned.iter())
            .map(|p| {
                p.out_dir
                    .strip_prefix(&out)
                    .expect("under out")
                    .to_path_buf()
            })
            .collect();
        assert_eq!(
            names,
            [PathBuf::from("run"), "steady".into(), "run_2".into()]
        );
        assert_eq!(planned[0].bag, a.join("run"));
        let empty = dir.path().join("empty");
        std::fs::create_dir_all(&empty).expect("mkdir");
        let e = plan(std::slice::from_ref(&empty), &out).expect_err("no bags");
        assert!(e.to_string().contains("empty"), "{e}");
    }
}
