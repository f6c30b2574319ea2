#!/usr/bin/env python3
"""Runs one fuzz target (built by `cargo fuzz build -a`) the way
docs/decisions/test-0001-fuzzing.md reports it: nice'd, `-timeout=1`, the memory
limits of the record, from a working corpus seeded with fuzz/seeds/<target> and
fuzz/corpus/<target>, until its coverage (libFuzzer's cov, the edges reached) has not
grown for 120 CPU-seconds or it has used 15 CPU-minutes, whichever comes first. Prints one
line of figures (executions, cov, ft, CPU and wall seconds, findings).

    python3 fuzz/campaign.py TARGET WORKDIR [--cpu-limit S] [--plateau S] [--timeout S]

WORKDIR/<target>/corpus is the working corpus (new inputs land there; minimise it
into fuzz/corpus/<target> with `cargo fuzz cmin`), WORKDIR/<target>/artifacts the
findings, WORKDIR/<target>/log the fuzzer's output.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time

FUZZ = os.path.dirname(os.path.abspath(__file__))

# Longest input per target family, bytes.
MAX_LEN = {"cdr_": 1024, "bag_mcap": 65536, "bag_sqlite": 65536, "engine": 4096}
TEXT_MAX_LEN = 16384

STATUS = re.compile(r"^#(\d+)\s+(\w+)\s+cov: (\d+) ft: (\d+)")


def max_len(target):
    for prefix, n in MAX_LEN.items():
        if target.startswith(prefix):
            return n
    return TEXT_MAX_LEN


def cpu_seconds(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        ticks = int(fields[11]) + int(fields[12])  # utime + stime
        return ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("target")
    ap.add_argument("workdir")
    ap.add_argument("--cpu-limit", type=float, default=900.0)
    ap.add_argument("--plateau", type=float, default=120.0)
    ap.add_argument("--timeout", type=int, default=1,
                    help="libFuzzer's -timeout, wall seconds per input (a longer one is a hang)")
    ap.add_argument("--target-dir", default=os.path.join(FUZZ, "target"),
                    help="cargo fuzz build's --target-dir (fuzz/target by default)")
    a = ap.parse_args()

    work = os.path.join(a.workdir, a.target)
    corpus = os.path.join(work, "corpus")
    artifacts = os.path.join(work, "artifacts")
    os.makedirs(corpus, exist_ok=True)
    os.makedirs(artifacts, exist_ok=True)
    for seeds in (os.path.join(FUZZ, "seeds", a.target), os.path.join(FUZZ, "corpus", a.target)):
        if os.path.isdir(seeds):
            for name in os.listdir(seeds):
                shutil.copy(os.path.join(seeds, name), corpus)

    cmd = [
        "nice", "-n", "19",
        os.path.join(a.target_dir, "x86_64-unknown-linux-gnu", "release", a.target),
        f"-timeout={a.timeout}", "-rss_limit_mb=1024", "-malloc_limit_mb=128",
        f"-max_len={max_len(a.target)}", "-print_final_stats=1",
        f"-artifact_prefix={artifacts}/", corpus,
    ]
    env = dict(os.environ, TMPDIR=os.environ.get("TMPDIR", "/dev/shm"))
    log_path = os.path.join(work, "log")
    log = open(log_path, "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    # `nice` execs the fuzzer: proc.pid is the fuzzer's own process.
    start = time.time()
    best_cov = 0
    last = (0, 0, 0)  # execs, cov, ft
    grown_at = 0.0
    cpu = 0.0
    seen = 0
    stop = None
    while proc.poll() is None:
        time.sleep(2)
        c = cpu_seconds(proc.pid)
        if c is not None:
            cpu = c
        with open(log_path, "rb") as f:
            f.seek(seen)
            chunk = f.read()
            seen += len(chunk)
        for line in chunk.decode(errors="replace").splitlines():
            m = STATUS.match(line)
            if m:
                execs, cov, ft = int(m[1]), int(m[3]), int(m[4])
                last = (execs, cov, ft)
                if cov > best_cov:
                    best_cov = cov
                    grown_at = cpu
        if cpu - grown_at >= a.plateau:
            stop = f"no new coverage for {a.plateau:.0f} CPU-s"
        elif cpu >= a.cpu_limit:
            stop = f"CPU limit {a.cpu_limit:.0f} s"
        if stop:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
            break
    proc.wait()
    log.close()
    text = open(log_path, errors="replace").read()
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", text)
    execs = int(m[1]) if m else last[0]
    found = sorted(os.listdir(artifacts))
    print(
        f"{a.target}: execs {execs}, cov {last[1]}, ft {last[2]}, "
        f"cpu {cpu:.0f} s, wall {time.time() - start:.0f} s, "
        f"stopped: {stop or f'fuzzer exited rc={proc.returncode}'}, "
        f"artifacts: {found}"
    )
    return 0 if not found else 1


if __name__ == "__main__":
    sys.exit(main())
