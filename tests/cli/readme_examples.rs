//! Every command example in README.md runs as written. The test reads the README's
//! ```sh blocks, runs each `geared_rotor_monitor …` (or `cargo run --release -- …`)
//! line with this package's binary in a fresh folder that holds only `config/` and
//! `tests/` of the repository (so the examples may write `out/…` as a newcomer's
//! checkout would), checks the exit status (0, or the `# exit N` written after the
//! command) and that every line of the ```text block right after the commands
//! appears, as written, in what they printed (`…` lines stand for left-out output).
//!
//! Not run here, and said so by name when found: the one command marked `# long`
//! (the 96-start paper calibration, ≈ 1 min in the test build), the DDS commands (`node`, `play`,
//! `replay --live`, which need a peer or a client; tests/ros_*.rs and
//! tests/ros/dashboard_live.rs run them on loopback) and the setup lines (`bash .ci/run`,
//! `source …`, `ros2 …`, `launch_scripts/…`), which `.ci/run` itself runs.

use crate::common::{bin, repo_path};
use std::path::Path;

/// One command line of a ```sh block and the block's expected output lines.
#[derive(Debug)]
struct Example {
    /// 1-based line of the README where the command starts.
    line: usize,
    args: Vec<String>,
    expected_status: i32,
}

#[derive(Debug, Default)]
struct Block {
    examples: Vec<Example>,
    /// Lines of the ```text block after the ```sh block, in order.
    excerpt: Vec<String>,
    skipped: Vec<(usize, String)>,
}

/// The analysis and replay commands the README must show an example of.
const COMMANDS_WITH_EXAMPLES: [&str; 11] = [
    "check-model",
    "modal",
    "campbell",
    "critical-speeds",
    "mesh-map",
    "convergence",
    "response",
    "stability",
    "simulate",
    "calibrate",
    "replay",
];

fn parse_readme(text: &str) -> Vec<Block> {
    let lines: Vec<&str> = text.lines().collect();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() != "```sh" {
            i += 1;
            continue;
        }
        let mut block = Block::default();
        i += 1;
        let mut pending = String::new();
        let mut start = 0;
        while i < lines.len() && lines[i].trim() != "```" {
            let line = lines[i];
            if pending.is_empty() {
                start = i + 1;
            }
            if let Some(head) = line.strip_suffix('\\') {
                pending.push_str(head);
                pending.push(' ');
            } else {
                pending.push_str(line);
                command(&pending, start, &mut block);
                pending.clear();
            }
            i += 1;
        }
        i += 1;
        // The output excerpt: a ```text block that starts within a few lines (a
        // sentence saying what it is may come between), up to the next ```sh block.
        let mut j = i;
        while j < lines.len() && j < i + 6 && !matches!(lines[j].trim(), "```text" | "```sh") {
            j += 1;
        }
        if j < lines.len() && lines[j].trim() == "```text" {
            let indent = lines[j].len() - lines[j].trim_start().len();
            j += 1;
            while j < lines.len() && lines[j].trim() != "```" {
                let line = lines[j];
                let strip = line.len() - line.trim_start().len();
                block
                    .excerpt
                    .push(line[strip.min(indent)..].trim_end().to_string());
                j += 1;
            }
            i = j + 1;
        }
        blocks.push(block);
    }
    blocks
}

/// Sorts one (joined) shell line into an example to run or a skipped line.
fn command(line: &str, at: usize, block: &mut Block) {
    let (code, comment) = match line.split_once(" #") {
        Some((c, k)) => (c.trim(), k.trim()),
        None => (line.trim(), ""),
    };
    if code.is_empty() || code.starts_with('#') {
        return;
    }
    let expected_status = comment
        .strip_prefix("exit ")
        .and_then(|n| n.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    let Some(words) = shlex::split(code) else {
        panic!("README.md:{at}: the example does not parse as a shell line: {code}");
    };
    let args: Vec<String> = match words.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["geared_rotor_monitor", ..] => words[1..].to_vec(),
        ["cargo", "run", "--release", "--", ..] => words[4..].to_vec(),
        _ => {
            block.skipped.push((at, code.to_string()));
            return;
        }
    };
    let needs_dds = matches!(args.first().map(String::as_str), Some("node" | "play"))
        || args.iter().any(|a| a == "--live");
    // `# long`: a command the README itself says takes too long for a test (the
    // 96-start paper calibration); there may be only one (checked below).
    if needs_dds || comment.starts_with("long") {
        block.skipped.push((at, code.to_string()));
        return;
    }
    block.examples.push(Example {
        line: at,
        args,
        expected_status,
    });
}

fn link(from: &Path, to: &Path) {
    #[cfg(unix)]
    std::os::unix::fs::symlink(from, to).expect("symlink into the example folder");
}

#[test]
fn every_readme_example_runs_as_written() {
    let readme = std::fs::read_to_string(repo_path("README.md")).expect("README.md");
    let blocks = parse_readme(&readme);
    let dir = tempfile::tempdir().expect("tempdir");
    link(&repo_path("config"), &dir.path().join("config"));
    link(&repo_path("tests"), &dir.path().join("tests"));
    let mut shown: Vec<String> = Vec::new();
    let mut ran = 0;
    for block in &blocks {
        for (at, line) in &block.skipped {
            eprintln!("README.md:{at}: not run here (DDS or setup): {line}");
        }
        let mut printed = String::new();
        for ex in &block.examples {
            let out = bin()
                .args(&ex.args)
                .current_dir(dir.path())
                .env("NO_COLOR", "1")
                .output()
                .expect("run the binary");
            let stdout = String::from_utf8_lossy(&out.stdout);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(ex.expected_status),
                "README.md:{}: `geared_rotor_monitor {}` exited {:?}, the README says {}\nstdout:\n{stdout}\nstderr:\n{stderr}",
                ex.line,
                ex.args.join(" "),
                out.status.code(),
                ex.expected_status
            );
            printed.push_str(&stdout);
            printed.push_str(&stderr);
            shown.push(ex.args[0].clone());
            ran += 1;
        }
        let lines: Vec<&str> = printed.lines().map(str::trim_end).collect();
        for want in block
            .excerpt
            .iter()
            .filter(|l| !l.trim().is_empty() && l.trim() != "…")
        {
            assert!(
                lines.contains(&want.as_str()),
                "README.md: the output excerpt after the example at line {} has a line the commands did not print:\n{want}\n--- printed:\n{printed}",
                block.examples.first().map_or(0, |e| e.line)
            );
        }
    }
    let long: Vec<&(usize, String)> = blocks
        .iter()
        .flat_map(|b| &b.skipped)
        .filter(|(_, line)| line.contains("calibrate"))
        .collect();
    assert!(
        long.len() <= 1,
        "more than one README command left out as long: {long:?}"
    );
    for cmd in COMMANDS_WITH_EXAMPLES {
        assert!(
            shown.iter().any(|s| s == cmd),
            "README.md has no runnable example of `{cmd}`"
        );
    }
    assert!(ran >= COMMANDS_WITH_EXAMPLES.len());
}

#[test]
fn the_parser_reads_continuations_exit_comments_and_excerpts() {
    let text = "intro\n```sh\n# a comment\ngeared_rotor_monitor modal --model \"a b.yaml\" \\\n  --modes 3   # exit 2\nbash .ci/run\n```\nprints:\n```text\nline one\n…\n```\n- item\n  ```sh\n  geared_rotor_monitor campbell\n  ```\n  ```text\n    indented\n  ```\n";
    let blocks = parse_readme(text);
    let b = &blocks[0];
    assert_eq!(b.examples.len(), 1);
    assert_eq!(
        b.examples[0].args,
        ["modal", "--model", "a b.yaml", "--modes", "3"]
    );
    assert_eq!(b.examples[0].expected_status, 2);
    assert_eq!(b.examples[0].line, 4);
    assert_eq!(b.skipped.len(), 1);
    assert_eq!(b.excerpt, ["line one", "…"]);
    // A block inside a list item: the item's indentation is not part of the text.
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[1].examples[0].args, ["campbell"]);
    assert_eq!(blocks[1].excerpt, ["  indented"]);
}
