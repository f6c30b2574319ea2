#!/usr/bin/env python3
"""Picks the committed corpus of a target out of a minimised one: at most N files
(default 40), greedily, each the file that adds the most edges not yet covered
(ties: the smaller file), from libFuzzer's merge control file (per-input COV
lines). Copies them into OUT, named by their SHA-1 as cargo fuzz names corpus
files, and prints how many edges they cover of all the corpus covers.

    python3 fuzz/select_corpus.py BINARY CORPUS OUT [--max N] [--max-bytes B]

BINARY is the built fuzz target (fuzz/target/x86_64-unknown-linux-gnu/release/X),
CORPUS the minimised corpus (`cargo fuzz cmin`), OUT the committed directory
(fuzz/corpus/X), emptied first.
"""

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("corpus")
    ap.add_argument("out")
    ap.add_argument("--max", type=int, default=40)
    ap.add_argument("--max-bytes", type=int, default=100_000)
    a = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        control = os.path.join(tmp, "control")
        empty = os.path.join(tmp, "empty")
        os.mkdir(empty)
        subprocess.run(
            [a.binary, "-merge=1", f"-merge_control_file={control}", "-timeout=10",
             "-rss_limit_mb=2048", empty, a.corpus],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
            env=dict(os.environ, TMPDIR=os.environ.get("TMPDIR", "/dev/shm")),
        )
        with open(control) as f:
            lines = f.read().splitlines()
    # Header: number of files, number in the first corpus, then the file names.
    n = int(lines[0])
    names = lines[2:2 + n]
    cov = {}
    for line in lines[2 + n:]:
        parts = line.split()
        if parts and parts[0] == "COV":
            cov[int(parts[1])] = set(map(int, parts[2:]))
    sizes = {i: os.path.getsize(names[i]) for i in cov}
    candidates = {i for i in cov if sizes[i] <= a.max_bytes}
    total = set().union(*cov.values()) if cov else set()
    covered, chosen = set(), []
    while candidates and len(chosen) < a.max:
        best = max(candidates, key=lambda i: (len(cov[i] - covered), -sizes[i]))
        if not cov[best] - covered:
            break
        chosen.append(best)
        covered |= cov[best]
        candidates.discard(best)

    if os.path.isdir(a.out):
        shutil.rmtree(a.out)
    os.makedirs(a.out)
    for i in chosen:
        data = open(names[i], "rb").read()
        with open(os.path.join(a.out, hashlib.sha1(data).hexdigest()), "wb") as f:
            f.write(data)
    print(f"{os.path.basename(a.binary)}: {len(chosen)} of {len(cov)} files, "
          f"{sum(sizes[i] for i in chosen)} bytes, edges {len(covered)} of {len(total)}")


if __name__ == "__main__":
    sys.exit(main())
