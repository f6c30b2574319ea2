"""Shared fixtures: the repository root (tests run from anywhere) and the CLI binary
the results are compared with (GRM_BIN, default target/debug/geared_rotor_monitor,
which `cargo test --no-run` or `cargo build` leaves)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> Path:
    path = Path(os.environ.get("GRM_BIN", ROOT / "target/debug/geared_rotor_monitor"))
    if not path.exists():
        pytest.fail(f"no CLI binary at {path}: run `cargo build` (or set GRM_BIN)")
    return path


@pytest.fixture(scope="session")
def run_cli(cli, root):
    """Runs the CLI from the repository root; returns the CompletedProcess."""

    def run(*args: str, check: bool = True) -> subprocess.CompletedProcess:
        r = subprocess.run([str(cli), *args], cwd=root, capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"{cli} {' '.join(args)} exited {r.returncode}:\n{r.stderr}")
        return r

    return run


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    # The bundled params file names its model relative to the repository root.
    monkeypatch.chdir(ROOT)
