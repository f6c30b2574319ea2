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


def test_response_unbalance_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "response", "--model", RIG, "--unbalance", "input:2:100",
                   "--probe", "input:2:major", "--probe", "output:3:major",
                   "--from-rpm", "1000", "--to-rpm", "8000", "--steps", "36")
    same(rig.response(1000, 8000, 36, unbalances=["input:2:100"],
                      probes=["input:2:major", "output:3:major"]), cli)


def test_response_mesh_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "response", "--model", RIG, "--excitation", "mesh", "--ste-um", "1",
                   "--from-rpm", "2000", "--to-rpm", "6000", "--steps", "21")
    same(rig.response(2000, 6000, 21, excitation="mesh", ste_um=["1"]), cli)


def test_stability_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "stability", "--model", RIG, "--speed-rpm", "4000", "--node", "input:3",
                   "--q-max", "5e6", "--steps", "6")
    ours = rig.stability(4000, "input:3", q_max=5e6, steps=6)
    same(ours, cli)


def test_simulate_equals_the_cli_and_its_csv(rig, run_cli, tmp_path):
    csv_path = tmp_path / "sim.csv"
    cli = cli_json(run_cli, "simulate", "--model", RIG, "--speed-rpm", "5000", "--duration-s", "0.02",
                   "--ste-um", "1", "--probe", "input:2:x", "--out", str(csv_path))
    ours = rig.simulate(5000, 0.02, ste_um=1.0, probes=["input:2:x"])
    traces = ours.pop("traces")
    same(ours, cli)
    # The traces are the CSV's columns, which the CLI prints with fixed decimals (time
    # 9, force 4, DTE and probe 6, in µm): equal to half a unit of the last one.
    columns = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert np.all(np.abs(traces.time_s - columns["time_s"]) <= 0.5e-9 * (1 + 1e-6))
    helix = traces.helices["A.1"]
    assert np.all(np.abs(helix.force_n - columns["A1_mesh_force_n"]) <= 0.5e-4 * (1 + 1e-6))
    assert np.all(np.abs(helix.dte_m * 1e6 - columns["A1_dte_um"]) <= 0.5e-6 * (1 + 1e-6))
    probe = next(iter(traces.probes.values()))
    assert np.all(np.abs(probe * 1e6 - columns["probe_node2_x_um"]) <= 0.5e-6 * (1 + 1e-6))


def test_mesh_map_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "mesh-map", "--model", RIG, "--from-factor", "0.5", "--to-factor", "2",
                   "--factor-steps", "3", "--order", "mesh A 1x", "--from-rpm", "2000", "--to-rpm", "5000",
                   "--steps", "21")
    same(rig.mesh_map(2000, 5000, 21, orders=["mesh A 1x"], from_factor=0.5, to_factor=2.0,
                      factor_steps=3), cli)


def test_convergence_equals_the_cli(rig, run_cli):
    cli = cli_json(run_cli, "convergence", "--model", RIG, "--refinements", "1,2")
    ours = rig.convergence([1, 2])
    same(ours, cli)
    assert list(ours.keys()) == list(cli.keys())


def test_check_equals_check_model(rig, run_cli):
    cli = cli_json(run_cli, "check-model", RIG)
    ours = rig.check()
    same(ours, cli)
    assert ours.valid is True
    # Printed from a struct by the CLI: the same key order here.
    assert list(ours.keys()) == list(cli.keys())


def test_calibrate_finds_the_tap_test_bearings_as_the_cli(run_cli, tmp_path):
    model = "config/single_shaft_rotor.yaml"
    targets = "config/calibration/single_shaft_rotor.taptest.yaml"
    cli = cli_json(run_cli, "calibrate", "--model", model, "--targets", targets)
    ours = grm.Model.from_file(model).calibrate(targets)
    # The CLI names its input file where ours names the temporary copy it fitted.
    for j in (ours, cli):
        j.pop("model_file", None)
        j.pop("machine_file", None)
    ours_model = ours.pop("model")
    same(ours, cli)
    fitted = ours_model.to_dict()["bearings"][0]["stiffness"]
    assert fitted["x_x"] == pytest.approx(6.5e7, rel=1e-3)
    assert fitted["y_y"] == pytest.approx(8.4e7, rel=1e-3)
