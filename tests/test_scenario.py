"""armbug.scenario: the seeded suites, JSON round trips and input validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

import armbug
from armbug import InputError, Scenario, seed_scenario, wide_scenario
from armbug.core.obstacles import BoxObstacle, PointObstacle, SphereObstacle


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 17, 2**31])
def test_seed_scenario_reproduces_the_draw_order(seed):
    rng = np.random.default_rng(seed)
    sy = rng.uniform(-0.3, -0.2)
    sz = rng.uniform(0.7, 0.8)
    ty = rng.uniform(0.2, 0.3)
    tz = rng.uniform(0.2, 0.3)
    sc = seed_scenario(seed)
    np.testing.assert_array_equal(sc.start, [-0.4, sy, sz])
    np.testing.assert_array_equal(sc.target, [-0.4, ty, tz])
    assert sc.d_min == 0.2
    assert sc.seed == seed
    assert len(sc.obstacles) == 1 and isinstance(sc.obstacles[0], PointObstacle)
    np.testing.assert_allclose(sc.obstacles[0].center_world, [-0.4, (sy + ty) / 2, (sz + tz) / 2], atol=1e-15)
    assert not sc.obstacles[0].moving


@pytest.mark.parametrize("seed", range(40))
def test_wide_scenario_is_in_its_region_and_valid(seed):
    sc = wide_scenario(seed)
    c = sc.obstacles[0].center_world
    for p in (sc.start, sc.target):
        assert p[0] == -0.4
        assert -0.45 <= p[1] <= 0.45 and 0.2 <= p[2] <= 0.85
        assert np.linalg.norm(p - c) >= sc.d_min
    np.testing.assert_allclose(c, (sc.start + sc.target) / 2, atol=1e-15)
    assert np.linalg.norm(sc.target - sc.start) >= 2 * sc.d_min + 0.1 - 1e-12
    in_seed_start = -0.3 <= sc.start[1] <= -0.2 and 0.7 <= sc.start[2] <= 0.8
    in_seed_target = 0.2 <= sc.target[1] <= 0.3 and 0.2 <= sc.target[2] <= 0.3
    assert not (in_seed_start and in_seed_target)
    assert sc.d_min == 0.2 and sc.seed == seed


def test_wide_scenario_is_deterministic_and_varies_with_the_seed():
    a, b, c = wide_scenario(5), wide_scenario(5), wide_scenario(6)
    assert a.to_dict() == b.to_dict()
    assert not np.array_equal(a.start, c.start)


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True, None])
def test_suites_reject_bad_seeds(bad):
    with pytest.raises(InputError, match="seed"):
        seed_scenario(bad)
    with pytest.raises(InputError, match="seed"):
        wide_scenario(bad)


def test_make_scenario_unknown_suite():
    with pytest.raises(InputError, match="suite"):
        armbug.make_scenario("narrow", 0)


# -- JSON ---------------------------------------------------------------------------------------

RICH = {
    "name": "rich", "seed": None, "start": [-0.4, -0.3, 0.8], "target": [-0.4, 0.3, 0.2], "d_min": 0.1,
    "obstacles": [
        {"type": "point", "center": [-0.4, 0.0, 0.5]},
        {"type": "sphere", "center": [0.3, 0.2, 1.2], "radius": 0.1, "velocity": [0.1, 0.0, -0.05]},
        {"type": "box", "center": [0.4, -0.4, 0.3], "half_extents": [0.05, 0.1, 0.02],
         "orientation": [0.0, 0.0, 0.6, 0.8]},
    ],
}


def _assert_same(a: Scenario, b: Scenario):
    assert a.name == b.name and a.seed == b.seed and a.d_min == b.d_min
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.target, b.target)
    assert [type(o) for o in a.obstacles] == [type(o) for o in b.obstacles]
    for oa, ob in zip(a.obstacles, b.obstacles):
        np.testing.assert_array_equal(oa.center_world, ob.center_world)
        np.testing.assert_array_equal(oa.velocity_world, ob.velocity_world)
    assert a.to_dict() == b.to_dict()


@pytest.mark.parametrize("make", [lambda: seed_scenario(3), lambda: wide_scenario(4),
                                  lambda: Scenario.from_dict(RICH)], ids=["seed", "wide", "rich"])
def test_json_round_trip(make, tmp_path):
    sc = make()
    again = Scenario.from_dict(json.loads(sc.to_json()))
    _assert_same(sc, again)
    path = tmp_path / "s.json"
    path.write_text(sc.to_json())
    _assert_same(sc, Scenario.from_json(path))


def test_rich_scenario_builds_the_right_shapes():
    sc = Scenario.from_dict(RICH)
    point, sphere, box = sc.obstacles
    assert isinstance(point, PointObstacle) and isinstance(sphere, SphereObstacle) and isinstance(box, BoxObstacle)
    assert sphere.radius_m == 0.1 and sphere.moving
    np.testing.assert_allclose(box.quat_xyzw, [0.0, 0.0, 0.6, 0.8])
    np.testing.assert_array_equal(box.half_extents_m, [0.05, 0.1, 0.02])
    assert sc.to_dict()["obstacles"][1]["velocity"] == [0.1, 0.0, -0.05]


def test_scenarios_compare_equal_by_value():
    assert seed_scenario(3) == Scenario.from_dict(json.loads(seed_scenario(3).to_json()))
    assert seed_scenario(3) != seed_scenario(4)


# -- validation ---------------------------------------------------------------------------------

def _with(**changes):
    data = json.loads(json.dumps(RICH))
    for key, value in changes.items():
        data[key] = value
    return data


def _obstacle(**fields):
    return {"type": "point", "center": [-0.4, 0.0, 0.5], **fields}


@pytest.mark.parametrize("data, field", [
    (_with(start=[-0.4, "0.1", 0.8]), "start[1]"),
    (_with(d_min="0.2"), "d_min"),
    (_with(start=[-0.4, 0.1]), "start"),
    (_with(target=[-0.4, 0.1, 0.2, 0.0]), "target"),
    (_with(start=[-0.4, True, 0.8]), "start[1]"),
    (_with(color="red"), "color"),
    (_with(d_min=-0.2), "d_min"),
    (_with(d_min=0.0), "d_min"),
    (_with(start=[-0.4, 0.05, 0.5]), "start"),                 # inside obstacles[0]'s d_min sphere
    (_with(target=[-0.4, 0.0, 0.45]), "target"),
    (_with(obstacles=[_obstacle(type="cone")]), "obstacles[0].type"),
    (_with(obstacles=[_obstacle(radius=0.1)]), "obstacles[0].radius"),
    (_with(obstacles=[{"type": "box", "center": [0.4, 0.4, 0.3], "half_extents": [0.1, 0.1, 0.1],
                       "orientation": [0.0, 0.0, 0.5, 0.5]}]), "obstacles[0].orientation"),
    (_with(obstacles=[{"type": "box", "center": [0.4, 0.4, 0.3], "half_extents": [0.1, -0.1, 0.1]}]),
     "obstacles[0].half_extents"),
    (_with(obstacles=[{"type": "sphere", "center": [0.4, 0.4, 0.3]}]), "obstacles[0].radius"),
    (_with(obstacles=[]), "obstacles"),
    (_with(seed=-3), "seed"),
    (_with(name=""), "name"),
    (_with(start=[1e6, 0.0, 0.0]), "start"),
    ({k: v for k, v in RICH.items() if k != "target"}, "target"),
    ([1, 2, 3], "scenario"),
])
def test_validation_names_the_field(data, field):
    with pytest.raises(InputError) as info:
        Scenario.from_dict(data)
    assert info.value.field == field
    assert str(info.value).startswith(field)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_json_literal_is_rejected_naming_its_field(tmp_path, literal):
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(RICH).replace("-0.3", literal, 1))        # start[1]
    assert literal in path.read_text()
    with pytest.raises(InputError) as info:
        Scenario.from_json(path)
    assert info.value.field == "start[1]"
    assert "finite" in str(info.value)


def test_python_nan_is_rejected_with_its_field():
    with pytest.raises(InputError) as info:
        Scenario.from_dict(_with(start=[-0.4, float("nan"), 0.8]))
    assert info.value.field == "start[1]"


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        Scenario.from_json(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(InputError, match="not valid JSON"):
        Scenario.from_json(bad)


def test_quaternion_near_unit_is_normalised():
    data = _with(obstacles=[{"type": "box", "center": [0.4, 0.4, 0.3], "half_extents": [0.1, 0.1, 0.1],
                             "orientation": [0.0, 0.0, 0.6, 0.8005]}])
    box = Scenario.from_dict(data).obstacles[0]
    assert np.linalg.norm(box.quat_xyzw) == pytest.approx(1.0, abs=1e-12)
