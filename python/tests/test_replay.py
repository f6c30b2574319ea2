"""The monitor offline from Python equals the CLI's `replay`: margins.csv byte for
byte and the same alert transitions, on the bundled bags; the engine fed sample by
sample."""

import math
from pathlib import Path

import numpy as np
import pytest

import geared_rotor_monitor as grm

PARAMS = "config/monitor.params.yaml"
LEVELS = ["OK", "WARN", "ERROR", "STALE"]


def cli_transition_lines(stdout: str) -> list[str]:
    lines = stdout.splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("alert transitions: "))
    count = int(lines[start].split(": ")[1])
    return lines[start + 1 : start + 1 + count]


def our_transition_lines(result) -> list[str]:
    # The CLI's line format (src/cli/replay.rs), from the Python transitions.
    out = []
    for t in result.transitions:
        if t.level == t.previous_level:
            continue
        out.append(
            f"  {t.bag_time_s:9.3f} s  {t.order:<18} mode {t.mode_index:>3}  "
            f"{LEVELS[t.previous_level]:>5} -> {LEVELS[t.level]:<5} at {t.speed_rpm:.0f} rpm, "
            f"margin {t.speed_margin_percent:.2f} %"
        )
    return out


BUNDLED_BAGS = [
    "tests/data/steady.mcap", "tests/data/runup", "tests/data/coastdown.mcap", "tests/data/steady_sqlite3",
    "tests/data/bad_samples.mcap", "tests/data/joint_states.mcap", "tests/data/steady_humble",
    "tests/data/steady_zstd_file", "tests/data/steady_zstd_message",
]


@pytest.mark.parametrize("bag", BUNDLED_BAGS)
def test_replay_equals_the_cli(bag, run_cli, tmp_path):
    cli_out = tmp_path / "cli"
    r = run_cli("replay", bag, "--params", PARAMS, "--out", str(cli_out), check=False)
    assert r.returncode in (0, 3), r.stderr
    ours = grm.replay(bag, PARAMS, tmp_path / "py", dataframe=False)
    assert (tmp_path / "py" / "margins.csv").read_bytes() == (cli_out / "margins.csv").read_bytes()
    assert our_transition_lines(ours) == cli_transition_lines(r.stdout)
    assert ours.speed_samples > 0
    # margins.csv as numpy columns, one row per margins message.
    assert ours.margins["stamp_ns"].dtype == np.int64
    assert len(ours.margins["speed_rpm"]) == sum(ours.margins_at_level.values())
    assert np.all(np.isfinite(ours.margins["speed_rpm"]))


def test_replay_overrides_are_parameters(run_cli, tmp_path):
    bag = "tests/data/steady.mcap"
    r = run_cli("replay", bag, "--params", PARAMS, "--out", str(tmp_path / "cli"),
                "-p", "warn_margin_factor:=1.5")
    ours = grm.replay(bag, PARAMS, tmp_path / "py", warn_margin_factor=1.5, dataframe=False)
    assert (tmp_path / "py" / "margins.csv").read_bytes() == (tmp_path / "cli" / "margins.csv").read_bytes()
    assert our_transition_lines(ours) == cli_transition_lines(r.stdout)


def test_replay_minimum_margins_are_records():
    ours = grm.replay("tests/data/runup", PARAMS)
    assert ours.minimum_margins, "the run-up passes critical speeds"
    worst = min(ours.minimum_margins, key=lambda m: abs(m.speed_margin_percent))
    assert abs(worst.speed_margin_percent) < worst.required_margin_percent
    assert Path(ours.out_dir).is_dir()


def test_bad_parameter_and_bad_bag_raise_their_kind(tmp_path):
    with pytest.raises(grm.ParamsError, match="no_such_parameter"):
        grm.replay("tests/data/steady.mcap", PARAMS, tmp_path / "a", no_such_parameter=1)
    with pytest.raises(grm.ParamsError, match="cannot read params file"):
        grm.replay("tests/data/steady.mcap", "no_such.params.yaml", tmp_path / "b")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    with pytest.raises(grm.BagError, match="junk.mcap"):
        grm.replay(junk, PARAMS, tmp_path / "c")


def test_engine_sample_by_sample_judges_a_speed():
    engine = grm.Engine(PARAMS)
    out = engine.on_load(1_000_000_000, 200.0)
    assert out.modal_state is None or out.modal_state["load_nm"] == pytest.approx(200.0)
    out = engine.on_speed(1_010_000_000, 3000.0)
    assert out.margins is not None, "a speed with a load gives margins"
    assert out.margins["worst_level"] in (0, 1, 2)
    assert any(math.isfinite(m["speed_margin_percent"]) for m in out.margins["margins"])
    diag = engine.diagnostics()
    assert any(k == "solves" for k, _ in diag["values"])


def test_engine_rejects_nan_and_counts_it():
    engine = grm.Engine(PARAMS)
    engine.on_load(1_000_000_000, 200.0)
    out = engine.on_speed(1_010_000_000, float("nan"))
    assert out.margins is None
    values = dict(engine.diagnostics()["values"])
    assert values["rejected_speed_nan"] == "1"
    assert values["rejected_speed_negative"] == "0"


def test_margins_are_a_dataframe_when_pandas_is_installed(tmp_path):
    ours = grm.replay("tests/data/steady.mcap", PARAMS, tmp_path / "a")
    try:
        import pandas as pd
    except ImportError:
        assert isinstance(ours.margins, dict) and isinstance(ours.margins["speed_rpm"], np.ndarray)
        with pytest.raises(grm.GearedRotorMonitorError, match="pandas"):
            grm.replay("tests/data/steady.mcap", PARAMS, tmp_path / "b", dataframe=True)
    else:
        assert isinstance(ours.margins, pd.DataFrame)
        assert list(ours.margins.columns[:3]) == ["time_s", "stamp_ns", "speed_rpm"]
