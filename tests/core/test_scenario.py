import numpy as np
import pytest
import yaml

from pipeline.core.geometry import Circle, Polygon, segments_collide
from pipeline.core.scenario import ScenarioError, load_scenario, save_scenario, scenario_from_dict, scenario_to_dict


def test_valid_scenario_loads(scenario):
    assert scenario.name == "tiny" and len(scenario.obstacles) == 2
    assert scenario.graph.edges.shape == (7, 2)


def test_round_trip(tmp_path, scenario):
    save_scenario(scenario, tmp_path / "s.yaml")
    again = load_scenario(tmp_path / "s.yaml")
    assert scenario_to_dict(again) == scenario_to_dict(scenario)


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if isinstance(d, list) else d[k]
    last = keys[-1]
    if value is KeyError:
        del d[last]
    elif isinstance(d, list):
        d[int(last)] = value
    else:
        d[last] = value


INVALID = [
    ("name", "", "name"),
    ("domain.xmax", -1.0, "domain"),
    ("domain.ymin", "zero", "domain.ymin"),
    ("obstacles.0.vertices", [[1.5, 1.5], [1.5, 2.5], [2.5, 2.5], [2.5, 1.5]], "counter-clockwise"),
    ("obstacles.0.vertices", [[1.5, 1.5], [2.5, 1.5], [2.0, 1.8], [2.5, 2.5], [1.5, 2.5]], "not convex"),
    ("obstacles.0.vertices", [[1.5, 1.5], [2.5, 1.5]], "obstacles[0].vertices"),
    ("obstacles.1.radius", -0.3, "obstacles[1].radius"),
    ("obstacles.1.type", "blob", "obstacles[1].type"),
    ("kernel.lengthscale", 0.0, "kernel.lengthscale"),
    ("kernel.variance", -1.0, "kernel.variance"),
    ("kernel.noise_variance", KeyError, "kernel.noise_variance"),
    ("test_points", [[1.0, 2.0, 3.0]], "test_points"),
    ("test_points", [[9.0, 9.0]], "test_points"),
    ("start", [2.0, 2.0], "start"),
    ("start", [-1.0, 0.5], "start"),
    ("goal", [3.2, 0.8], "goal"),
    ("goal", "north", "goal"),
    ("budget", 1.0, "budget"),
    ("budget", KeyError, "budget"),
    ("n_measurements", 1, "n_measurements"),
    ("n_measurements", 2.5, "n_measurements"),
    ("graph.edges", [[0, 9]], "graph.edges"),
    ("graph.edges", [[1, 3]], "graph.edges"),          # crosses the square
    ("graph.vertices", [[0.5, 0.5], [5.0, 0.5]], "graph.vertices"),
    ("scale", 0.0, "scale"),
    ("crs", 5, "crs"),
]


@pytest.mark.parametrize("path,value,needle", INVALID)
def test_invalid_fields_are_named(scenario_dict, path, value, needle):
    if path == "graph.vertices":
        scenario_dict["graph"]["edges"] = [[0, 1]]
    _set(scenario_dict, path, value)
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(scenario_dict)
    assert needle in str(exc.value)


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    bad.write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ScenarioError, match="mapping"):
        load_scenario(bad)


def test_segment_penetration_polygon():
    sq = Polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))
    a = np.array([[-1, 0.5], [-1, 0.0], [-1, 1.0], [2, -1], [0.5, 0.5], [-1, -1]])
    b = np.array([[2, 0.5], [2, 0.0], [2, 1.0], [-1, 2], [0.6, 0.6], [-0.5, 3]])
    # through; along bottom edge (touching); along top edge; diagonal; inside; outside
    assert sq.segments_penetrate(a, b).tolist() == [True, False, False, True, True, False]
    # corner-cutting segment whose endpoints are both outside
    assert sq.segments_penetrate(np.array([[-0.2, 0.5]]), np.array([[0.5, -0.2]]))[0]


def test_segment_penetration_circle():
    c = Circle(np.array([0.0, 0.0]), 1.0)
    a = np.array([[-2, 0.0], [-2, 1.0], [-2, 0.99], [0.0, 0.0]])
    b = np.array([[2, 0.0], [2, 1.0], [2, 0.99], [0.0, 0.1]])
    assert c.segments_penetrate(a, b).tolist() == [True, False, True, True]


def test_polygon_signed_distance():
    sq = Polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))
    d = sq.signed_distance(np.array([[0.5, 0.5], [2.0, 0.5], [2.0, 2.0], [0.5, 0.9]]))
    np.testing.assert_allclose(d, [-0.5, 1.0, np.sqrt(2), -0.1])


def test_segments_collide_many(scenario, rng):
    a = rng.uniform(0, 4, (200, 2))
    b = rng.uniform(0, 4, (200, 2))
    hit = segments_collide(scenario.obstacles, a, b)
    # brute force by dense sampling
    t = np.linspace(0, 1, 2001)[None, :, None]
    pts = a[:, None, :] + t * (b - a)[:, None, :]
    sdist = np.stack([ob.signed_distance(pts.reshape(-1, 2)).reshape(200, -1).min(axis=1)
                      for ob in scenario.obstacles])      # (n_obstacles, 200)
    sampled_hit = sdist.min(axis=0) < -1e-3
    clear = sdist.min(axis=0) > 1e-3
    assert sampled_hit.any() and np.all(hit[sampled_hit])
    assert not np.any(hit[clear])
