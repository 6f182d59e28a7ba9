"""Strict scenario schema at the boundary: unknown keys with suggestions, bounds, numbers, encodings."""
import copy

import numpy as np
import pytest
import yaml

from pipeline.core.scenario import LIMITS, ScenarioError, load_scenario, scenario_from_dict, scenario_hash
from pipeline.core.schema import check_keys, did_you_mean, load_yaml, unknown_key_message


def test_did_you_mean_helper():
    assert did_you_mean("obstacle", ["obstacles", "start", "goal"]) == "obstacles"
    assert did_you_mean("zzz", ["obstacles", "start"]) is None
    assert unknown_key_message("obstacle", ["obstacles"]) == "unknown key 'obstacle'; did you mean 'obstacles'?"
    assert "did you mean 'kernel.variance'" in unknown_key_message("varaince", ["variance"], "kernel")
    assert "valid keys" in unknown_key_message("zzz", ["a", "b"])
    assert check_keys({"a": 1}, ["a"]) is None


def test_yaml_reads_exponent_numbers(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("a: 1e9\nb: -2E-3\nc: 1.e5\nd: 10\ne: 1e9x\nf: '1e9'\n")
    d = load_yaml(p)
    assert d == {"a": 1e9, "b": -2e-3, "c": 1e5, "d": 10, "e": "1e9x", "f": "1e9"}
    assert isinstance(d["a"], float) and isinstance(d["d"], int)


@pytest.mark.parametrize("where,key,suggest", [
    ("", "obstacle", "obstacles"),
    ("", "crss", "crs"),
    ("", "scael", "scale"),
    ("", "n_measurement", "n_measurements"),
    ("domain", "x_max", "domain.xmax"),
    ("kernel", "lenghtscale", "kernel.lengthscale"),
    ("obstacles.0", "vertice", "obstacles[0].vertices"),
    ("obstacles.1", "radious", "obstacles[1].radius"),
    ("graph", "edge", "graph.edges"),
])
def test_unknown_keys_rejected_with_suggestion(scenario_dict, where, key, suggest):
    d = scenario_dict
    target = d
    for part in [p for p in where.split(".") if p]:
        target = target[int(part)] if isinstance(target, list) else target[part]
    if key == "obstacle":
        d[key] = d.pop("obstacles")
    else:
        target[key] = 1.0
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(d)
    assert f"did you mean '{suggest}'?" in str(exc.value)


def test_misspelled_obstacles_no_longer_plans_through_them(tmp_path, scenario_dict):
    scenario_dict["obstacle"] = scenario_dict.pop("obstacles")
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scenario_dict))
    with pytest.raises(ScenarioError, match=r"s\.yaml: unknown key 'obstacle'; did you mean 'obstacles'\?"):
        load_scenario(p)


@pytest.mark.parametrize("key,value,needle", [
    ("n_measurements", 10**6, f"must lie in [2, {LIMITS['n_measurements']}]"),
    ("n_measurements", True, "must be an integer"),
    ("kernel.variance", 1e300, "must have magnitude"),
    ("kernel.variance", 1e11, "variance / noise_variance"),
    ("kernel.noise_variance", 1e-20, "must lie in"),
    ("budget", float("inf"), "finite number"),
    ("budget", 1e13, "magnitude"),
    ("start", [1e300, 0.0], "magnitude"),
    ("name", "../../etc/x", "file names"),
    ("name", "a/b", "file names"),
    ("crs", "EPSG:99999999", "not a valid CRS"),
    ("crs", "", "proj/EPSG string"),
    ("test_points", [[1.0, 1.0]] * (LIMITS["test_points"] + 1), "at most"),
    ("graph.edges", [[0, "a"]], "index pairs"),
    ("obstacles", "many", "must be a list"),
])
def test_bounds_and_types(scenario_dict, key, value, needle):
    d = scenario_dict
    parts = key.split(".")
    for p in parts[:-1]:
        d = d[p]
    d[parts[-1]] = value
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(scenario_dict)
    msg = str(exc.value)
    assert needle in msg and f"'{key}'" in msg and "\n" not in msg


def test_required_keys_named(scenario_dict):
    del scenario_dict["test_points"]
    with pytest.raises(ScenarioError, match="'test_points': missing"):
        scenario_from_dict(scenario_dict)


def test_exponent_numbers_in_scenario_accepted(tmp_path, scenario_dict):
    text = yaml.safe_dump(scenario_dict).replace("n_measurements: 12", "n_measurements: 1.2e1")
    text = text.replace("budget: 8.0", "budget: 8e0")
    p = tmp_path / "s.yaml"
    p.write_text(text)
    s = load_scenario(p)
    assert s.n_measurements == 12 and s.budget == 8.0


def test_non_utf8_and_directory(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_bytes(b"name: \xff\xfe bad\n")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)


def test_scenario_hash_tracks_content(scenario_dict):
    a = scenario_from_dict(copy.deepcopy(scenario_dict))
    assert scenario_hash(a) == scenario_hash(scenario_from_dict(copy.deepcopy(scenario_dict)))
    scenario_dict["test_points"][0] = [1.0, 1.1]
    assert scenario_hash(a) != scenario_hash(scenario_from_dict(scenario_dict))


def test_yaml_duplicate_keys_rejected(tmp_path, scenario_dict):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scenario_dict) + "obstacles: []\n")        # a second obstacles list
    with pytest.raises(ScenarioError, match="duplicate key 'obstacles'"):
        load_scenario(p)


def test_yaml_aliases_that_pyyaml_writes_are_read(tmp_path, scenario_dict):
    # PyYAML's safe_dump writes an anchor and an alias for a list that appears twice (here the
    # start is the first roadmap vertex's own list): the file must read as the same scenario
    shared = list(scenario_dict["graph"]["vertices"][0])
    scenario_dict["graph"]["vertices"][0] = shared
    scenario_dict["start"] = shared
    text = yaml.safe_dump(scenario_dict)
    assert "&id001" in text and "*id001" in text
    p = tmp_path / "s.yaml"
    p.write_text(text)
    s = load_scenario(p)
    np.testing.assert_array_equal(s.start, shared)
    np.testing.assert_array_equal(s.graph.vertices[0], shared)


@pytest.mark.parametrize("pure_python", [False, True])
def test_yaml_alias_bombs_and_recursion_rejected(tmp_path, monkeypatch, pure_python):
    from pipeline.core import schema

    if pure_python:
        monkeypatch.setattr(schema, "_CNumberSafeLoader", None)
    p = tmp_path / "s.yaml"
    # nine levels of ten aliases each: about 10**9 nodes from 29 lines' worth
    levels = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8))
    p.write_text(levels)
    with pytest.raises(ScenarioError, match="aliases expand the document to 1,234,567,909 nodes"):
        load_scenario(p)
    p.write_text("a: &a [1, *a]\n")
    with pytest.raises(ScenarioError, match="recursive document"):
        load_scenario(p)
    # a small expansion is fine for the reader (the scenario's own rules then apply)
    assert schema.load_yaml(_write(tmp_path, "a: &a [1, 2]\nb: [*a, *a]\n")) == {"a": [1, 2], "b": [[1, 2], [1, 2]]}


@pytest.mark.parametrize("pure_python", [False, True])
def test_yaml_merge_keys_read_and_own_keys_win(tmp_path, monkeypatch, pure_python):
    # ``<<: *a`` (YAML 1.1 merge) is read; the mapping's own keys override merged ones, and a key
    # written twice by hand is still a duplicate
    from pipeline.core import schema

    if pure_python:
        monkeypatch.setattr(schema, "_CNumberSafeLoader", None)
    text = "a: &a {p: 1, q: 2}\nb:\n  <<: *a\n  q: 3\n"
    assert schema.load_yaml(_write(tmp_path, text)) == {"a": {"p": 1, "q": 2}, "b": {"p": 1, "q": 3}}
    with pytest.raises(ValueError, match="duplicate key 'q'"):
        schema.load_yaml(_write(tmp_path, text + "  q: 4\n"))


def _write(tmp_path, text: str):
    p = tmp_path / "t.yaml"
    p.write_text(text)
    return p


def test_save_scenario_never_writes_aliases(tmp_path, scenario_dict):
    from pipeline.core.scenario import save_scenario

    shared = [1.0, 2.0]
    scenario_dict["meta"] = {"a": shared, "b": shared}
    s = scenario_from_dict(scenario_dict)
    save_scenario(s, tmp_path / "s.yaml")
    assert load_scenario(tmp_path / "s.yaml").meta == {"a": shared, "b": shared}


@pytest.mark.parametrize("ls", [1e-300, 1e-7, 1e8])
def test_lengthscale_relative_to_domain(scenario_dict, ls):
    scenario_dict["kernel"]["lengthscale"] = ls
    with pytest.raises(ScenarioError, match="kernel.lengthscale"):
        scenario_from_dict(scenario_dict)
