"""The ROSS comparison in one Python process (benches/peer/ross_inprocess.py): the
same single-shaft rotor and spur pair built in ROSS and here, the frequencies of a
12-mode modal solve and of a 21-speed Campbell diagram agreeing to 1e-4. It runs in the
ROSS venv (GRM_PEER_PYTHON, default .venv-peer/bin/python), where the binding is
installed beside ROSS; the timing table it prints is in the captured output.

With GRM_ROSS_RUNS=N the same call times each task (medians of N runs after a warm-up,
the agreement still checked) and GRM_ROSS_REPORT=PATH keeps the table in a file:
`.ci/run` prints the timing ratios this way, from the one ROSS process the comparison
needs."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT


def peer_python() -> Path:
    p = Path(os.environ.get("GRM_PEER_PYTHON", ROOT / ".venv-peer/bin/python"))
    if not p.exists():
        pytest.fail(f"no ROSS venv at {p}: python3 -m venv .venv-peer && .venv-peer/bin/pip install "
                    "-r benches/peer/requirements.txt ./python (or set GRM_PEER_PYTHON)")
    return p


def test_ross_and_the_binding_agree_in_one_process():
    runs = os.environ.get("GRM_ROSS_RUNS")
    how = ["--runs", str(int(runs))] if runs else ["--check"]
    r = subprocess.run([str(peer_python()), str(ROOT / "benches/peer/ross_inprocess.py"), *how],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    sys.stdout.write(r.stdout)
    report = os.environ.get("GRM_ROSS_REPORT")
    if report:
        Path(report).write_text(r.stdout + r.stderr)
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    assert "agreement: largest relative frequency difference" in r.stdout
    rows = [l for l in r.stdout.splitlines() if l.startswith(("single-shaft rotor", "spur gear pair"))]
    assert len(rows) == 4, r.stdout
