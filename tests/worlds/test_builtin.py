"""The built-in worlds: they load, validate, round-trip and have what their purpose needs."""

import re
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

import worlds
from worlds.clearance import Solids

BUILTINS = ["corridor", "hall", "junction", "loop", "office"]
README = Path(worlds.__file__).with_name("README.md")


def test_available_lists_the_builtins():
    assert worlds.available() == BUILTINS


def test_catalog_gives_one_line_purposes():
    catalog = worlds.catalog()
    assert list(catalog) == BUILTINS
    assert all(p and "\n" not in p for p in catalog.values())


@pytest.fixture(scope="module", params=BUILTINS)
def spec(request):
    return worlds.load(request.param)


def test_loads_with_its_name_and_source(spec):
    assert spec.name in BUILTINS
    assert spec.source.endswith(f"{spec.name}.yaml")
    assert list(worlds.issues(spec)) == []


def test_has_a_route_and_a_people_graph_with_entrances_and_exits(spec):
    assert len(spec.robot.route) >= (3 if spec.robot.loop else 2)
    kinds = {n.kind for n in spec.route_graph.nodes.values()}
    assert {"entrance", "exit"} <= kinds
    assert all(n.region in spec.regions for n in spec.route_graph.nodes.values() if n.region)
    assert spec.route_graph.clearance > 0


def test_route_keeps_the_footprint_clear(spec):
    solids = Solids.of(spec)
    points = [(spec.robot.start.x, spec.robot.start.y), *spec.robot.route]
    if spec.robot.loop:
        points.append(spec.robot.route[0])
    for a, b in pairwise(points):
        assert solids.nearest((*a, *b))[0] >= spec.robot.footprint_radius


def test_round_trip_through_yaml(spec, tmp_path):
    again = worlds.load(spec.dump(tmp_path / "copy.yaml"))
    assert again == spec
    assert hash(again) == hash(spec)
    assert again.geometry() == spec.geometry()


def test_geometry_arrays(spec):
    g = spec.geometry()
    m, k = len(g.segments), len(g.circles)
    expected = {
        "segments": ((m, 4), np.float64),
        "segment_kind": ((m,), np.int8),
        "segment_owner": ((m,), np.int32),
        "segment_reflectivity": ((m,), np.float64),
        "circles": ((k, 3), np.float64),
        "circle_owner": ((k,), np.int32),
        "circle_reflectivity": ((k,), np.float64),
    }
    for name, (shape, dtype) in expected.items():
        a = getattr(g, name)
        assert a.shape == shape and a.dtype == dtype, name
        assert not a.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0
    assert m > 0
    walls = g.segment_kind == 0
    assert set(g.segment_owner[walls]) == set(range(len(spec.walls)))
    assert np.all((g.segment_reflectivity >= 0) & (g.segment_reflectivity <= 1))
    assert np.all(g.circles[:, 2] > 0)


def test_geometry_owners_and_reflectivity_match_the_spec(spec):
    g = spec.geometry()
    for kind, owner, refl in zip(g.segment_kind, g.segment_owner, g.segment_reflectivity,
                                 strict=True):
        shape = spec.walls[owner] if kind == 0 else spec.obstacles[owner]
        assert refl == spec.materials[shape.material or "default"]
    for owner, circle, refl in zip(g.circle_owner, g.circles, g.circle_reflectivity, strict=True):
        ob = spec.obstacles[owner]
        assert isinstance(ob, worlds.Circle)
        assert tuple(circle) == (*ob.center, ob.radius)
        assert refl == spec.materials[ob.material or "default"]


def test_bounds(spec):
    gx0, gy0, gx1, gy1 = spec.geometry().bounds
    x0, y0, x1, y1 = spec.bounds
    assert x0 <= gx0 < gx1 <= x1 and y0 <= gy0 < gy1 <= y1
    nodes = np.array([n.position for n in spec.route_graph.nodes.values()])
    assert np.all(nodes >= (x0, y0)) and np.all(nodes <= (x1, y1))


@pytest.mark.parametrize(
    ("name", "size"), [("office", (20, 15)), ("hall", (20, 15)), ("loop", (24, 16))]
)
def test_realistic_scale(name, size):
    x0, y0, x1, y1 = worlds.load(name).geometry().bounds
    assert abs((x1 - x0) - size[0]) < 1.5 and abs((y1 - y0) - size[1]) < 1.5


def test_corridor_is_long_and_two_metres_wide():
    spec = worlds.load("corridor")
    xs = [x for x, _ in spec.robot.route]
    assert max(xs) - min(xs) >= 30
    centre_line = (min(xs), 0.0, max(xs), 0.0)
    assert Solids.of(spec).nearest(centre_line)[0] == pytest.approx(1.0)


def test_junction_branch_probabilities_are_the_documented_ones():
    branch = worlds.load("junction").route_graph.branch
    assert dict(branch["X"]) == {"W_out": 0.2, "XN_out": 0.3, "XS_out": 0.2, "T": 0.3}
    assert dict(branch["T"]) == {"E_out": 0.5, "TN_out": 0.3, "X": 0.2}


def test_loop_is_symmetric_but_for_one_cabinet():
    spec = worlds.load("loop")
    g = spec.geometry()
    walls = g.segments[g.segment_kind == 0]
    turned = np.array([24.0, 16.0, 24.0, 16.0]) - walls  # half turn about (12, 8)

    def undirected(segments):
        return {frozenset([tuple(s[:2]), tuple(s[2:])]) for s in np.round(segments, 9)}

    assert undirected(turned) == undirected(walls)
    assert len(spec.obstacles) == 1


def test_hall_start_is_a_stationary_sensor_inside_the_hall():
    spec = worlds.load("hall")
    x0, y0, x1, y1 = spec.geometry().bounds
    assert x0 < spec.robot.start.x < x1 and y0 < spec.robot.start.y < y1
    assert sum(n.kind == "entrance" for n in spec.route_graph.nodes.values()) == 5


def test_readme_example_loads_and_uses_every_key():
    text = README.read_text(encoding="utf-8")
    example = re.search(r"## A complete example.*?```yaml\n(.*?)```", text, re.S).group(1)
    spec = worlds.loads(example, source="README.md")
    assert spec.name == "example"
    assert {type(o).__name__ for o in spec.obstacles} == {"Circle", "Box", "Polygon"}
    assert {r.kind for r in spec.regions.values()} == {"spawn", "goal", "entrance", "exit"}
    assert any(w.closed for w in spec.walls) and any(not w.closed for w in spec.walls)
    assert spec.robot.start.theta == pytest.approx(np.pi / 2)
    for key in ("version:", "materials:", "walls:", "obstacles:", "regions:", "robot:",
                "sensor_mount:", "route_graph:", "clearance:", "branch:", "material:",
                "theta_deg:", "theta:", "closed:", "loop:", "footprint_radius:", "region:"):
        assert key in example, key


def _blocked(a, b, segments) -> bool:
    """Whether the segment a-b crosses one of ``segments`` (M, 4)."""
    p, r = np.asarray(a, float), np.asarray(b, float) - np.asarray(a, float)
    q, s = segments[:, :2], segments[:, 2:] - segments[:, :2]
    den = r[0] * s[:, 1] - r[1] * s[:, 0]
    qp = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / den
        u = (qp[:, 0] * r[1] - qp[:, 1] * r[0]) / den
    return bool(np.any((den != 0) & (t > 0) & (t < 1) & (u >= 0) & (u <= 1)))


def test_hall_people_enter_and_leave_out_of_the_sensors_sight():
    # People appear and vanish at the entrance and exit regions: the walls must hide every
    # corner of them from the stationary sensor at the robot start (they walk into view).
    spec = worlds.load("hall")
    walls = spec.geometry().segments
    start = (spec.robot.start.x, spec.robot.start.y)
    ends = [r for r in spec.regions.values() if r.kind in ("entrance", "exit")]
    assert len(ends) == 10
    for region in ends:
        pts = np.array(region.points)
        for corner in (*pts, pts.mean(axis=0)):
            assert _blocked(start, corner, walls), (region, corner)
    # ...while the old regions, 1.2 m outside the doors, were in plain view.
    assert not _blocked(start, (9.5, -1.2), walls) and not _blocked(start, (-1.0, 7.0), walls)
