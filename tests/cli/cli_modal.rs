//! The `modal` and `check-model` commands as a user runs them.

use crate::common::{bin, repo_path};

#[test]
fn modal_json_has_the_documented_shape_and_matches_the_library() {
    let out = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args([
            "--speed-rpm",
            "5000",
            "--load-nm",
            "600",
            "--modes",
            "25",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["speed_rpm"], 5000.0);
    assert_eq!(v["load_nm"], 600.0);
    assert_eq!(v["dof"], 72);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 25);
    let mut last = -1.0;
    for (i, m) in modes.iter().enumerate() {
        assert_eq!(m["index"], i);
        let f = m["frequency_hz"].as_f64().unwrap();
        assert!(f >= last, "sorted by frequency_hz");
        last = f;
        for key in ["damped_frequency_hz", "damping_ratio", "forward_fraction"] {
            assert!(m[key].is_number(), "{key} in {m}");
        }
        assert!(m["log_dec"].is_number() || m["log_dec"].is_null());
        assert!(m["overdamped"].is_boolean());
        assert!(["forward", "backward", "mixed", "none"].contains(&m["whirl"].as_str().unwrap()));
        assert!(["lateral", "axial", "torsional", "coupled"].contains(&m["kind"].as_str().unwrap()));
        let e = &m["energy"];
        let sum = e["lateral"].as_f64().unwrap()
            + e["axial"].as_f64().unwrap()
            + e["torsional"].as_f64().unwrap();
        assert!((sum - 1.0).abs() < 1e-9);
    }
    assert_eq!(
        modes[0]["frequency_hz"], 0.0,
        "the rigid-body mode is reported at 0 Hz"
    );
    // Same numbers as the library.
    let model =
        geared_rotor_monitor::model::Model::from_file(&repo_path("config/double_helical_rig.yaml"))
            .unwrap();
    let lib = crate::common::modes_at(&model, 5000.0, 600.0);
    for (m, l) in modes.iter().zip(&lib.modes) {
        let f = m["frequency_hz"].as_f64().unwrap();
        assert!((f - l.frequency_hz).abs() <= 1e-9 * l.frequency_hz.max(1.0));
    }
}

#[test]
fn modal_fast_solver_agrees_with_dense_from_the_command_line() {
    let run = |solver: &str| -> serde_json::Value {
        let out = bin()
            .args(["modal", "--model"])
            .arg(repo_path("config/double_helical_rig.yaml"))
            .args([
                "--speed-rpm",
                "3000",
                "--load-nm",
                "400",
                "--modes",
                "30",
                "--format",
                "json",
                "--solver",
                solver,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (dense, fast) = (run("dense"), run("fast"));
    let (d, f) = (
        dense["modes"].as_array().unwrap(),
        fast["modes"].as_array().unwrap(),
    );
    assert_eq!(d.len(), 30);
    assert_eq!(f.len(), 30);
    // The highest of the 30 is a well-separated oscillatory mode: it must agree closely.
    let (fd, ff) = (
        d[29]["frequency_hz"].as_f64().unwrap(),
        f[29]["frequency_hz"].as_f64().unwrap(),
    );
    assert!((fd - ff).abs() < 1e-6 * fd, "{fd} vs {ff}");
}

#[test]
fn modal_csv_and_table() {
    let csv = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/single_shaft_rotor.yaml"))
        .args(["--speed-rpm", "6000", "--modes", "5", "--format", "csv"])
        .output()
        .unwrap();
    assert!(csv.status.success());
    let text = String::from_utf8(csv.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("index,frequency_hz,damped_frequency_hz,damping_ratio"));
    assert_eq!(lines.len(), 6);
    let table = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/single_shaft_rotor.yaml"))
        .args(["--speed-rpm", "6000", "--modes", "3"])
        .output()
        .unwrap();
    assert!(String::from_utf8(table.stdout)
        .unwrap()
        .contains("speed 6000.0 rpm"));
}

#[test]
fn check_model_summarises_a_good_file_and_rejects_a_bad_one() {
    let ok = bin()
        .arg("check-model")
        .arg(repo_path("config/double_helical_rig.yaml"))
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    let text = String::from_utf8(ok.stdout).unwrap();
    assert!(text.contains("2 shaft(s), 12 nodes, 72 DOF"), "{text}");
    assert!(text.contains("31/67 teeth"), "{text}");
    assert!(text.contains("speed ratio -0.462687"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.yaml");
    let good = std::fs::read_to_string(repo_path("config/double_helical_rig.yaml")).unwrap();
    std::fs::write(&bad, good.replacen("length_mm: 80", "length_mm: -80", 1)).unwrap();
    let out = bin().arg("check-model").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("bad.yaml: shafts[0].elements[0].length_mm"),
        "{err}"
    );

    let missing = bin()
        .args(["modal", "--model", "no/such.yaml", "--speed-rpm", "1"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8(missing.stderr)
        .unwrap()
        .contains("no/such.yaml: cannot read"));
}

/// `check-model` counts the rigid-body modes at standstill (the null space of K) and
/// warns when there are more than the drive trains' free rotations: the bundled rig
/// has exactly its one; the single-shaft rotor with every bearing stiffness zero
/// (dampers kept) has the 6 of a free body; the rig with none has 2 × 6 less the
/// two rank-one helix couplings = 10. Still valid (exit 0): free-free models are legal.
#[test]
fn check_model_counts_rigid_body_modes_and_warns_about_missing_support() {
    let run = |path: &std::path::Path| {
        let out = bin().arg("check-model").arg(path).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{path:?}");
        (
            String::from_utf8(out.stdout).unwrap(),
            String::from_utf8(out.stderr).unwrap(),
        )
    };
    let (text, err) = run(&repo_path("config/double_helical_rig.yaml"));
    assert!(
        text.contains("rigid-body modes at standstill: 1 (expected 1"),
        "{text}"
    );
    assert!(!err.contains("warning"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let free = |file: &str, name: &str| {
        let text = std::fs::read_to_string(repo_path(file)).unwrap();
        let out = crate::common::without_bearing_stiffness(&text);
        let path = dir.path().join(name);
        std::fs::write(&path, out).unwrap();
        path
    };
    let (text, err) = run(&free("config/single_shaft_rotor.yaml", "free_rotor.yaml"));
    assert!(
        text.contains("rigid-body modes at standstill: 6 (expected 1"),
        "{text}"
    );
    assert!(
        err.contains("warning: 6 rigid-body modes where the drive train(s) need 1: no bearing has stiffness in x, y, z (axial)"),
        "{err}"
    );
    // `modal` lists the same 6, dense and fast alike: with a damper to ground each free
    // direction is one zero root (and a real root −c/m), not two, so the count comes
    // from the null space of K, not from the zero roots halved (which gave 4).
    let free_rotor = dir.path().join("free_rotor.yaml");
    for solver in ["dense", "fast"] {
        let out = bin()
            .args(["modal", "--model"])
            .arg(&free_rotor)
            .args([
                "--speed-rpm",
                "0",
                "--modes",
                "12",
                "--format",
                "json",
                "--solver",
                solver,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let modes = v["modes"].as_array().unwrap();
        let rigid = modes.iter().filter(|m| m["rigid_body"] == true).count();
        assert_eq!(rigid, 6, "{solver}: {v}");
        assert!(
            modes
                .iter()
                .filter(|m| m["rigid_body"] == true)
                .all(|m| m["frequency_hz"].as_f64() == Some(0.0)),
            "{solver}"
        );
    }
    let (text, err) = run(&free("config/double_helical_rig.yaml", "free_rig.yaml"));
    assert!(
        text.contains("rigid-body modes at standstill: 10 (expected 1"),
        "{text}"
    );
    assert!(err.contains("warning: 10 rigid-body modes"), "{err}");
}

/// `check-model --model F --plot OUT` draws the rotor geometry: an SVG that names every
/// shaft, body, bearing and helix, with one trapezoid outline per annulus per side; a PNG
/// with the PNG signature; a clear error (exit 1, the path and the reason) when the file
/// cannot be written or the type is unknown — after the summary, which still prints.
#[test]
fn check_model_plot_draws_the_geometry_and_reports_an_unwritable_path() {
    let dir = tempfile::tempdir().unwrap();
    let run = |model: &str, out: &std::path::Path| {
        bin()
            .args(["check-model", "--model"])
            .arg(repo_path(model))
            .arg("--plot")
            .arg(out)
            .output()
            .unwrap()
    };
    let svg = dir.path().join("rig.svg");
    let out = run("config/double_helical_rig.yaml", &svg);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("geometry plot: "));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") || text.starts_with("<?xml"),
        "not an SVG"
    );
    for name in [
        "shaft input",
        "shaft output",
        "input coupling",
        "output coupling",
        "output C",
        "A.1 (31 t)",
        "A.2 (67 t)",
    ] {
        assert!(text.contains(name), "the figure should name '{name}'");
    }
    // The tapered rotor: its 19 elements carry 19 + 5 annuli (5 layered), each drawn as a
    // filled polygon above and below the axis.
    let svg = dir.path().join("tapered.svg");
    let out = run("config/tapered_sleeved_rotor.yaml", &svg);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    for name in [
        "shaft rotor",
        "impeller wheel",
        "journal A",
        "journal B",
        "layer adding mass only",
    ] {
        assert!(text.contains(name), "the figure should name '{name}'");
    }
    assert!(
        text.matches("<polygon").count() >= 2 * (19 + 5),
        "annuli drawn"
    );
    let png = dir.path().join("tapered.png");
    let out = run("config/tapered_sleeved_rotor.yaml", &png);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert!(
        bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"),
        "a PNG"
    );
    // The positional FILE still works, and without --plot nothing is drawn.
    let plain = bin()
        .arg("check-model")
        .arg(repo_path("config/tapered_sleeved_rotor.yaml"))
        .output()
        .unwrap();
    assert_eq!(plain.status.code(), Some(0));
    let summary = String::from_utf8(plain.stdout).unwrap();
    assert!(!summary.contains("geometry plot"));
    assert!(
        summary.contains("19 elements (6 conical, 5 with layers)"),
        "{summary}"
    );

    // A folder that does not exist yet is created, as `replay --out` does.
    let fresh = dir.path().join("new/folder/rig.svg");
    let out = run("config/double_helical_rig.yaml", &fresh);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(fresh.is_file());
    // Unwritable: a folder path through a regular file; and an unknown figure type.
    let blocker = dir.path().join("a_file");
    std::fs::write(&blocker, "not a folder").unwrap();
    let nowhere = blocker.join("rig.svg");
    let out = run("config/double_helical_rig.yaml", &nowhere);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("writing the geometry plot") && err.contains("a_file/rig.svg"),
        "{err}"
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("valid"),
        "summary first"
    );
    let out = run(
        "config/double_helical_rig.yaml",
        &dir.path().join("rig.pdf"),
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("unsupported figure type (use .svg or .png)"),
        "{err}"
    );
}
