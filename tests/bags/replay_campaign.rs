//! `replay` of a test campaign: a folder of bags replayed in parallel into one
//! directory per bag, with a summary (CSV and JSON) per bag — each bag's outputs
//! identical to those of replaying it alone, a broken bag reported without stopping
//! the others.

use std::path::Path;

fn replay(args: &[&Path], out: &Path, extra: &[&str]) -> std::process::Output {
    let mut cmd = crate::common::bin();
    cmd.arg("replay").args(args);
    cmd.arg("--params")
        .arg(crate::common::repo_path("config/monitor.params.yaml"))
        .args(["-p", "modes:=20", "--out"])
        .arg(out)
        .args(extra);
    cmd.output().expect("run replay")
}

#[test]
fn a_folder_of_bags_is_replayed_in_parallel_each_as_alone_with_one_summary() {
    let dir = tempfile::tempdir().expect("temp dir");
    let campaign = dir.path().join("campaign");
    std::fs::create_dir_all(&campaign).expect("mkdir");
    for name in ["coastdown.mcap", "steady.mcap"] {
        std::fs::copy(
            crate::common::repo_path(&format!("tests/data/{name}")),
            campaign.join(name),
        )
        .expect("copy");
    }
    let sqlite = campaign.join("steady_sqlite3");
    std::fs::create_dir_all(&sqlite).expect("mkdir");
    for name in ["metadata.yaml", "steady_sqlite3.db3"] {
        std::fs::copy(
            crate::common::repo_path(&format!("tests/data/steady_sqlite3/{name}")),
            sqlite.join(name),
        )
        .expect("copy");
    }
    std::fs::write(campaign.join("broken.mcap"), b"not an mcap file at all").expect("write");
    std::fs::write(campaign.join("README.txt"), b"not a bag").expect("write");

    let out = dir.path().join("out");
    let run = replay(&[&campaign], &out, &["--jobs", "2"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(
        run.status.code(),
        Some(1),
        "a broken bag fails the campaign: {stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("campaign of 4 bags"),
        "README.txt is no bag: {stdout}"
    );

    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let bags = json["bags"].as_array().expect("bags");
    let names: Vec<String> = bags
        .iter()
        .map(|b| {
            Path::new(b["bag"].as_str().unwrap_or(""))
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    assert_eq!(
        names,
        [
            "broken.mcap",
            "coastdown.mcap",
            "steady.mcap",
            "steady_sqlite3"
        ],
        "plan order, whatever order the threads finished in"
    );
    assert_eq!(bags[0]["status"], "failed");
    assert!(
        bags[0]["error"]
            .as_str()
            .unwrap_or("")
            .contains("broken.mcap"),
        "the error names the bag: {}",
        bags[0]
    );
    for b in &bags[1..] {
        assert_eq!(b["status"], "ok", "{b}");
        let t = &b["level_times"];
        let total: f64 = ["ok_s", "warn_s", "error_s", "stale_s"]
            .iter()
            .map(|k| t[k].as_f64().unwrap_or(f64::NAN))
            .sum();
        let duration = b["duration_s"].as_f64().unwrap_or(f64::NAN);
        assert!(
            (total - duration).abs() < 1e-6 && duration > 1.0,
            "time at each level adds up to the bag: {total} vs {duration}"
        );
    }

    // Each bag's outputs are those of replaying it alone.
    let alone = dir.path().join("alone");
    let single = replay(&[&campaign.join("coastdown.mcap")], &alone, &[]);
    assert!(
        single.status.success(),
        "{}",
        String::from_utf8_lossy(&single.stderr)
    );
    let read = |p: &Path| std::fs::read_to_string(p).expect("margins.csv");
    assert_eq!(
        read(&out.join("coastdown/margins.csv")),
        read(&alone.join("margins.csv")),
        "campaign == alone"
    );
    let single_out = String::from_utf8_lossy(&single.stdout);
    let raised_alone = single_out
        .lines()
        .filter(|l| l.contains(" -> WARN") || l.contains(" -> ERROR"))
        .count() as u64;
    let coast = &bags[1];
    let raised = coast["to_warn"].as_u64().unwrap_or(0) + coast["to_error"].as_u64().unwrap_or(0);
    assert_eq!(raised, raised_alone, "{coast}\n{single_out}");
    assert!(
        raised > 0,
        "the coastdown passes critical speeds: {single_out}"
    );

    // The CSVs: one row per bag, one per bag and critical speed.
    let summary = read(&out.join("summary.csv"));
    assert_eq!(summary.lines().count(), 1 + 4, "{summary}");
    assert!(summary.lines().nth(1).unwrap_or("").contains(",failed,"));
    let margins = read(&out.join("minimum_margins.csv"));
    let coast_rows = margins
        .lines()
        .filter(|l| l.contains("coastdown.mcap"))
        .count();
    assert_eq!(
        coast_rows,
        coast["minimum_margins"].as_array().map_or(0, Vec::len),
        "{margins}"
    );
    assert!(coast_rows > 0);

    // A campaign does not write into a directory that has something in it.
    let again = replay(&[&campaign], &out, &[]);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("must not exist or be empty"));
}
