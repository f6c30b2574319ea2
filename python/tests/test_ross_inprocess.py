"""The ROSS comparison in one Python process (benches/peer/ross_inprocess.py): the
same single-shaft rotor and spur pair built in ROSS and here, the frequencies of a
12-mode modal solve and of a 21-speed Campbell diagram agreeing to 1e-4. It runs in the
ROSS venv (GRM_PEER_PYTHON, default .venv-peer/bin/python), where the binding is
installed beside ROSS; the timing table it prints is in the captured output."""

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
    r = subprocess.run([str(peer_python()), str(ROOT / "benches/peer/ross_inprocess.py"), "--check"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    sys.stdout.write(r.stdout)
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    assert "agreement: largest relative frequency difference" in r.stdout
    rows = [l for l in r.stdout.splitlines() if l.startswith(("single-shaft rotor", "spur gear pair"))]
    assert len(rows) == 4, r.stdout
