"""The notebook-style example (python/examples/bearing_sweep.py): a bearing-stiffness
sweep of the bundled rig, and its figure when matplotlib is there."""

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "python/examples"))
import bearing_sweep  # noqa: E402

import geared_rotor_monitor as grm  # noqa: E402


def test_stiffer_bearings_raise_the_lowest_frequencies_until_the_shaft_dominates():
    model = grm.Model.from_file(ROOT / "config/double_helical_rig.yaml")
    k = np.geomspace(2e7, 2e9, 7)
    hz = np.sort(bearing_sweep.sweep(model, k, speed_rpm=0.0, modes=5, quantity="frequency_hz"), axis=1)
    assert hz.shape == (7, 5)
    # The lowest five flexible modes at standstill rise with the bearings' direct
    # stiffness (they are bearing-dominated; higher ones mix with the mesh and the
    # cross-coupled terms and need not), to 1e-5 relative: the 368.9 Hz mode, which
    # the input bearings hardly touch, moves by 5e-7 either way, ...
    assert np.all(np.diff(hz, axis=0) >= -1e-5 * hz[1:]), hz
    assert hz[-1, 0] > hz[0, 0] * 1.03
    # ... and level off once the bearings are stiffer than the shafts.
    first, last = hz[1] - hz[0], hz[-1] - hz[-2]
    assert np.all(last < first), (first, last)


def test_the_example_runs_and_plots_when_matplotlib_is_installed(tmp_path):
    if importlib.util.find_spec("matplotlib") is None:
        pytest.skip("matplotlib is not installed (the sweep itself is tested above)")
    out = tmp_path / "sweep.png"
    r = subprocess.run([sys.executable, str(ROOT / "python/examples/bearing_sweep.py"), "--plot", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
