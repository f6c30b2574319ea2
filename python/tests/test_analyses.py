"""Every analysis from Python equals the CLI's --format json for the same model and
arguments (the same code runs: equal number for number, not within a tolerance)."""

import json
import math

import numpy as np
import pytest

import geared_rotor_monitor as grm

RIG = "config/double_helical_rig.yaml"


def same(ours, cli, path="$"):
    """ours (Result / numpy) equals cli (plain JSON): arrays element for element, NaN
    for null; timing fields skipped (wall times)."""
    if isinstance(cli, dict):
        assert isinstance(ours, dict), path
        keys = set(cli) - {"timing"}
        assert set(ours) - {"timing"} == keys, (path, set(ours) ^ keys)
        for k in keys:
            same(ours[k], cli[k], f"{path}.{k}")
    elif isinstance(cli, list):
        if isinstance(ours, np.ndarray):
            want = np.array([math.nan if v is None else v for v in np.ravel(cli).tolist()]
                            if ours.ndim == 1 else cli, dtype=float)
            assert ours.shape == np.shape(cli), path
            assert np.array_equal(ours, want, equal_nan=True), path
        else:
            assert len(ours) == len(cli), path
            for i, (a, b) in enumerate(zip(ours, cli)):
                same(a, b, f"{path}[{i}]")
    else:
        assert ours == cli or (cli is None and isinstance(ours, float) and math.isnan(ours)), (path, ours, cli)


@pytest.fixture(scope="module")
def rig():
    return grm.Model.from_file(RIG)


def cli_json(run_cli, *args):
    return json.loads(run_cli(*args, "--format", "json").stdout)


def test_modal_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "modal", "--model", RIG, "--speed-rpm", "3000", "--modes", "12")
    ours = rig.modal(3000, modes=12)
    same(ours, cli)
    assert len(ours.modes) == 12
    assert ours.modes[6].frequency_hz > 0


def test_modal_with_shapes_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "modal", "--model", RIG, "--speed-rpm", "1500", "--load-nm", "100",
                   "--up-to-hz", "400", "--shapes")
    same(rig.modal(1500, load_nm=100, up_to_hz=400, shapes=True), cli)


def test_modal_dense_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "modal", "--model", RIG, "--speed-rpm", "0", "--solver", "dense")
    same(rig.modal(0, solver="dense"), cli)


def test_campbell_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "campbell", "--model", RIG, "--from-rpm", "0", "--to-rpm", "6000",
                   "--steps", "13", "--modes", "16")
    ours = rig.campbell(0, 6000, 13, modes=16)
    same(ours, cli)
    assert ours.speeds_rpm.shape == (13,)
    assert isinstance(ours.tracks[0].frequencies_hz, np.ndarray)


def test_critical_speeds_equal_the_cli(rig, run_cli):
    r = run_cli("critical-speeds", "--model", RIG, "--from-rpm", "1000", "--to-rpm", "5000",
                "--steps", "21", "--format", "json", check=False)
    assert r.returncode in (0, 2), r.stderr
    ours = rig.critical_speeds(1000, 5000, 21)
    same(ours, json.loads(r.stdout))


def test_changed_model_equals_the_cli_on_the_changed_file(rig, run_cli, tmp_path):
    stiffer = rig.with_changes({"bearings[0].stiffness.x_x": 4e8, "bearings[0].stiffness.y_y": 4e8})
    path = tmp_path / "stiffer.yaml"
    path.write_text(stiffer.to_yaml())
    cli = cli_json(run_cli, "modal", "--model", str(path), "--speed-rpm", "3000", "--modes", "12")
    same(stiffer.modal(3000, modes=12), cli)
    assert stiffer.modal(3000, modes=12).modes[6].frequency_hz != rig.modal(3000, modes=12).modes[6].frequency_hz


def test_bad_requests_raise_analysis_errors_with_the_cli_text(rig, run_cli):
    with pytest.raises(grm.AnalysisError) as e:
        rig.modal(3000, up_to_hz=-1)
    r = run_cli("modal", "--model", RIG, "--speed-rpm", "3000", "--up-to-hz=-1", check=False)
    assert r.returncode == 1
    assert r.stderr.strip() == f"error: {e.value}"
    with pytest.raises(grm.AnalysisError, match="no_such_order"):
        rig.campbell(0, 1000, 3, orders=["no_such_order"])
    with pytest.raises(grm.AnalysisError, match="solver"):
        rig.modal(3000, solver="magic")
