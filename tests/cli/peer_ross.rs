//! Agreement with ROSS (ross-rotordynamics): `benches/peer/ross_compare.py --check`
//! builds the same single-shaft rotor and spur gear pair in both codes and fails
//! when any natural frequency of the 12-mode modal solve or of the 21-speed
//! Campbell differs by more than 1e-4 relative. Correctness only: the times it
//! prints come from one run each and are not checked.
//!
//! Needs a Python with `benches/peer/requirements.txt` in `$GRM_PEER_PYTHON`
//! (`.ci/run` makes `.venv-peer` and sets it). Unset: the test FAILS under CI
//! (`CI` set) and is skipped with a message otherwise.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

const SETUP: &str =
    "python3 -m venv .venv-peer && .venv-peer/bin/pip install -r benches/peer/requirements.txt \
     && export GRM_PEER_PYTHON=$PWD/.venv-peer/bin/python";

fn peer_python() -> Option<PathBuf> {
    match std::env::var_os("GRM_PEER_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => {
            let p = PathBuf::from(p);
            assert!(p.exists(), "GRM_PEER_PYTHON={} does not exist", p.display());
            Some(p)
        }
        None => {
            let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty());
            assert!(
                !ci,
                "CI is set but GRM_PEER_PYTHON is not: the ROSS comparison cannot run. \
                 Make the venv and point GRM_PEER_PYTHON at it:\n  {SETUP}"
            );
            // Straight to the stderr handle: libtest captures eprintln! of passing tests,
            // and a skip has to be seen.
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED peer_ross: GRM_PEER_PYTHON is not set (no Python with ROSS). To run it:\n  {SETUP}"
            );
            None
        }
    }
}

#[test]
fn ross_and_we_agree_on_modal_and_campbell_frequencies() {
    let Some(python) = peer_python() else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peer/ross_compare.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg("--bin")
        .arg(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("--check")
        .output()
        .expect("run the ROSS comparison script");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "ross_compare.py --check failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    // The script's own verdict line, so a silently empty run cannot pass.
    assert!(
        stdout.contains("agreement: largest relative frequency difference")
            && stdout.contains("(within 1e-04)"),
        "no agreement verdict in the output:\n{stdout}\n{stderr}"
    );
    for model in ["single-shaft rotor", "spur gear pair"] {
        for task in ["modal", "campbell"] {
            assert!(
                stdout
                    .lines()
                    .any(|l| l.starts_with(model) && l.split_whitespace().any(|w| w == task)),
                "no {model} {task} row in the table:\n{stdout}"
            );
        }
    }
}

/// `--timing`, which the comparison reads, adds a `timing` object and keeps every other key.
#[test]
fn timing_flag_adds_in_process_times_to_modal_and_campbell_json() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/single_shaft_rotor.yaml");
    let run = |args: &[&str]| -> serde_json::Value {
        let out = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
            .arg(args[0])
            .arg("--model")
            .arg(&model)
            .args(&args[1..])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let modal = [
        "modal",
        "--speed-rpm",
        "3000",
        "--modes",
        "6",
        "--format",
        "json",
    ];
    let plain = run(&modal);
    let timed = run(&[&modal[..], &["--timing"]].concat());
    assert!(plain.get("timing").is_none());
    let t = &timed["timing"];
    for key in ["model_ms", "solve_ms"] {
        assert!(t[key].as_f64().is_some_and(|v| v >= 0.0), "{key}: {t}");
    }
    let mut stripped = timed.clone();
    stripped.as_object_mut().unwrap().remove("timing");
    assert_eq!(stripped, plain, "--timing changed the modal result");

    let campbell = [
        "campbell",
        "--from-rpm",
        "1000",
        "--to-rpm",
        "5000",
        "--steps",
        "3",
        "--format",
        "json",
        "--timing",
    ];
    let c = run(&campbell);
    for key in ["speeds_rpm", "tracks", "veerings", "critical_speeds"] {
        assert!(c.get(key).is_some(), "campbell JSON lost {key}");
    }
    for key in ["model_ms", "solve_ms", "critical_speeds_ms"] {
        assert!(
            c["timing"][key].as_f64().is_some_and(|v| v >= 0.0),
            "{key}: {}",
            c["timing"]
        );
    }
}
