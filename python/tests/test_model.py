"""Models from files, dicts and YAML text; field-path changes; errors as the
machine-file loader gives them."""

import json

import pytest

import geared_rotor_monitor as grm

RIG = "config/double_helical_rig.yaml"


def test_from_file_reports_the_model():
    m = grm.Model.from_file(RIG)
    assert m.dof_count == 72  # 12 nodes × 6
    assert m.name.startswith("double-helical rig")
    assert m.source == RIG


def test_dict_round_trip_gives_the_same_model():
    m = grm.Model.from_file(RIG)
    d = m.to_dict()
    assert set(d) >= {"shafts", "bearings", "gear_sets"}
    back = grm.Model.from_dict(d)
    assert back.to_dict() == d
    assert back.dof_count == m.dof_count
    assert back.source == "<dict>"


def test_from_dict_of_a_bad_value_names_the_field_path_as_the_file_loader(tmp_path):
    bad = grm.Model.from_file(RIG).to_dict()
    bad["shafts"][0]["elements"][1]["length_mm"] = -10.0
    with pytest.raises(grm.ModelError) as from_dict:
        grm.Model.from_dict(bad)
    # The same document as a machine file (JSON is YAML), read by the file loader.
    bad_file = tmp_path / "bad.yaml"
    bad_file.write_text(json.dumps(bad, indent=1))
    with pytest.raises(grm.ModelError) as from_file:
        grm.Model.from_file(bad_file)
    dict_msg, file_msg = str(from_dict.value), str(from_file.value)
    assert dict_msg.startswith("<dict>: shafts[0].elements[1]"), dict_msg
    assert file_msg == f"{bad_file}" + dict_msg.removeprefix("<dict>"), (dict_msg, file_msg)


def test_from_dict_of_an_unknown_field_names_it_without_line_numbers():
    d = grm.Model.from_file(RIG).to_dict()
    d["bearings"][0]["kxx"] = 1e8
    with pytest.raises(grm.ModelError) as e:
        grm.Model.from_dict(d)
    msg = str(e.value)
    assert msg.startswith("<dict>: bearings[0]: unknown field `kxx`"), msg
    assert " at line " not in msg


def test_a_yaml_syntax_error_keeps_its_line():
    with pytest.raises(grm.ModelError) as e:
        grm.Model.from_yaml("name: x\nshafts: [\n", source="broken.yaml")
    assert str(e.value).startswith("broken.yaml:")
    assert "line" in str(e.value)


def test_a_missing_file_is_a_model_error_naming_it():
    with pytest.raises(grm.ModelError, match="no_such_file.yaml: cannot read"):
        grm.Model.from_file("no_such_file.yaml")


def test_errors_share_one_base():
    for cls in (grm.ModelError, grm.AnalysisError, grm.ParamsError, grm.BagError):
        assert issubclass(cls, grm.GearedRotorMonitorError)
    assert issubclass(grm.GearedRotorMonitorError, Exception)


def test_with_changes_changes_the_number_and_keeps_the_original():
    m = grm.Model.from_file(RIG)
    path = "bearings[0].stiffness.x_x"
    before = m.to_dict()["bearings"][0]["stiffness"]["x_x"]
    changed = m.with_changes({path: 2.0 * before})
    assert changed.to_dict()["bearings"][0]["stiffness"]["x_x"] == 2.0 * before
    assert m.to_dict()["bearings"][0]["stiffness"]["x_x"] == before


def test_with_changes_of_a_path_without_a_number_says_what_is_there():
    m = grm.Model.from_file(RIG)
    with pytest.raises(grm.ModelError, match=r"no key \"nope\""):
        m.with_changes({"bearings[0].nope": 1.0})
    with pytest.raises(grm.ModelError, match="not a number"):
        m.with_changes({"bearings[0].name": 1.0})
