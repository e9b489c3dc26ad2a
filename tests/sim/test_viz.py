"""Tests of sim.viz: .rrd files written headless and read back with rerun's own reader."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rerun.chunk import RrdReader

import worlds
from sim import viz
from sim.errors import RecordingError
from sim.lidar import BeamTruth, Corruption, HitKind
from sim.recording import Recording

T, S, N = 11, 3, 8  # records, scans, beams
DT = 0.1
RANGE_MIN, RANGE_MAX = 0.05, 10.0


def make_spec() -> worlds.WorldSpec:
    return worlds.WorldSpec(
        name="vizbox",
        purpose="a box room for the viz tests",
        walls=(worlds.Wall([(0, 0), (6, 0), (6, 4), (0, 4)], closed=True),),
        obstacles=(worlds.Box((2.0, 2.0), (0.5, 0.5)), worlds.Circle((4.0, 1.0), 0.3)),
        regions={"door": worlds.Region("entrance", [(0.2, 0.2), (1, 0.2), (1, 1), (0.2, 1)])},
        robot=worlds.Robot(
            start=worlds.Pose(1.0, 2.0, 0.0), footprint_radius=0.25,
            route=((5.0, 2.0), (5.0, 3.0), (1.0, 3.0)), loop=True,
        ),
        route_graph=worlds.RouteGraph(
            {"a": worlds.RouteNode((0.5, 0.5), "entrance", "door"),
             "b": worlds.RouteNode((5.5, 3.5), "exit")},
            [("a", "b")],
        ),
        sensor_mount=worlds.Pose(0.1, 0.0, 0.0),
    )


def make_recording(num_scans: int = S) -> Recording:
    rng = np.random.default_rng(7)
    times = DT * np.arange(T)
    true_poses = np.column_stack((1.0 + 0.3 * times, 2.0 + 0.1 * times, 0.2 * times))
    # Odometry: the truth seen from another frame plus a slow drift in x.
    c, s = math.cos(0.5), math.sin(0.5)
    odometry = np.column_stack((
        c * true_poses[:, 0] - s * true_poses[:, 1] + 0.01 * times - 3.0,
        s * true_poses[:, 0] + c * true_poses[:, 1] + 1.0,
        true_poses[:, 2] + 0.5,
    ))
    angles = np.linspace(-np.pi / 2, np.pi / 2, N)
    stamps = np.array([0.1, 0.4, 0.7])[:num_scans]
    ranges = rng.uniform(0.5, 4.0, (num_scans, N))
    ranges[:, 1] = np.inf
    if num_scans:
        ranges[0, 2] = np.nan
        ranges[-1, 3] = -np.inf
    true_range = rng.uniform(0.5, 4.0, (num_scans, N))
    true_range[:, 1] = np.inf
    # Each beam has its own sensor pose: the robot moves during the sweep.
    beam_time = stamps[:, None] + 0.01 * np.arange(N)
    sensor_pose = np.stack([
        np.interp(beam_time, times, true_poses[:, k]) for k in range(3)
    ], axis=-1)
    truth = {
        "true_range": true_range,
        "hit_kind": np.where(np.isfinite(true_range), int(HitKind.WALL), 0).astype(np.int8),
        "hit_id": np.zeros((num_scans, N), np.int32),
        "hit_part": np.full((num_scans, N), -1, np.int8),
        "incidence": np.zeros((num_scans, N)),
        "beam_time": beam_time,
        "sensor_pose": sensor_pose,
        "corruption": (np.arange(num_scans * N).reshape(num_scans, N) % 8).astype(np.int8),
        "angle_error": rng.normal(0.0, 0.01, (num_scans, N)),
    }
    for f in dataclasses.fields(BeamTruth):  # fields added to BeamTruth later
        truth.setdefault(f.name, np.zeros((num_scans, N)))
    meta = {
        "world_name": "vizbox",
        "sensor": {"name": "test-lidar"},
        "noise": {"stages": []},
        "scan": {"time_increment": 0.01, "scan_time": 0.1, "range_min": RANGE_MIN,
                 "range_max": RANGE_MAX, "frame_id": "laser"},
    }
    return Recording(
        metadata=meta, times=times, true_poses=true_poses, odometry=odometry,
        commands=np.column_stack((np.full(T, 0.3), np.full(T, 0.2))),
        collisions=np.minimum(np.arange(T) // 5, 1), beam_angles=angles,
        scan_stamps=stamps, scan_ranges=ranges, truth=truth,
    )


@pytest.fixture(scope="module")
def spec():
    return make_spec()


@pytest.fixture(scope="module")
def recording():
    return make_recording()


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, recording, spec) -> Path:
    path = tmp_path_factory.mktemp("viz") / "episode.rrd"
    out = viz.write_rrd(recording, spec, path, recording_id="test-episode")
    assert out == path
    return path


@pytest.fixture(scope="module")
def chunks(rrd):
    by_entity: dict[str, list] = {}
    for chunk in RrdReader(rrd).stream():
        by_entity.setdefault(chunk.entity_path, []).append(chunk)
    return by_entity


def temporal_rows(chunks, entity: str) -> int:
    return sum(c.num_rows for c in chunks[entity] if not c.is_static)


def column(chunks, entity: str, component: str, *, static: bool = False) -> list:
    """All rows of one component, in sim_time order (static: the static rows)."""
    rows = []
    for c in chunks[entity]:
        if c.is_static != static:
            continue
        batch = c.to_record_batch()
        if component not in batch.schema.names:
            continue
        values = batch.column(component).to_pylist()
        keys = [0] * len(values) if static else batch.column(viz.TIMELINE).to_pylist()
        rows += list(zip(keys, values, strict=True))
    rows.sort(key=lambda kv: kv[0])
    return [v for _, v in rows]


def scan_points_expected(recording, truth_hits: bool = False):
    t = recording.truth
    if truth_hits:
        r, a = t["true_range"], recording.beam_angles + t["angle_error"]
        keep, cls = np.isfinite(r), t["hit_kind"]
    else:
        r, a = recording.scan_ranges, np.broadcast_to(recording.beam_angles, (S, N))
        with np.errstate(invalid="ignore"):
            keep = np.isfinite(r) & (r > 0)
        cls = t["corruption"]
    p = t["sensor_pose"]
    out = []
    for i in range(r.shape[0]):
        k = keep[i]
        phi = p[i, k, 2] + a[i, k]
        xy = np.column_stack((p[i, k, 0] + r[i, k] * np.cos(phi),
                              p[i, k, 1] + r[i, k] * np.sin(phi)))
        out.append((xy, cls[i, k]))
    return out


# -- the file and its entities -------------------------------------------------------------


def test_file_holds_one_recording_and_a_blueprint(rrd):
    reader = RrdReader(rrd)
    (store,) = reader.recordings()
    assert store.application_id == "scanbench"
    assert store.recording_id == "test-episode"
    assert len(reader.blueprints()) == 1
    assert not rrd.with_name(rrd.name + ".part").exists()


STATIC = [
    "/map", "/map/world/walls", "/map/world/obstacles", "/map/world/circles",
    "/map/world/regions", "/map/world/route", "/map/world/route_graph",
    "/map/world/route_graph/nodes", "/map/robot/footprint", "/map/robot/heading",
    "/map/robot/sensor", "/map/scan", "/map/scan/legend", "/episode",
]
PER_RECORD = [
    "/map/robot", "/map/truth/trail", "/map/odometry/pose", "/map/odometry/trail",
    "/metrics/collisions", "/metrics/odometry_error", "/metrics/command/linear",
    "/metrics/command/angular",
]
PER_SCAN = [
    "/map/scan/points", "/map/scan/truth_hits", "/metrics/valid_beam_fraction",
    "/metrics/beam_kinds",
]


def test_entity_paths_exist(chunks):
    missing = set(STATIC + PER_RECORD + PER_SCAN) - set(chunks)
    assert not missing


@pytest.mark.parametrize("entity", STATIC)
def test_static_entities_have_no_timeline(chunks, entity):
    assert all(c.is_static for c in chunks[entity])


@pytest.mark.parametrize("entity", PER_RECORD)
def test_one_row_per_record(chunks, entity):
    assert temporal_rows(chunks, entity) == T


@pytest.mark.parametrize("entity", PER_SCAN)
def test_one_row_per_scan(chunks, entity):
    assert temporal_rows(chunks, entity) == S


def test_rows_are_on_the_sim_time_timeline(chunks, recording):
    for c in chunks["/map/scan/points"]:
        if not c.is_static:
            assert c.timeline_names == [viz.TIMELINE]
    stamps = []
    for c in chunks["/map/scan/points"]:
        if not c.is_static:
            stamps += c.to_record_batch().column(viz.TIMELINE).to_pylist()
    seconds = sorted(d.total_seconds() for d in stamps)
    np.testing.assert_allclose(seconds, recording.scan_stamps, atol=1e-9)


def test_map_carries_the_y_flip(chunks):
    ((mat,),) = column(chunks, "/map", "Transform3D:mat3x3", static=True)
    np.testing.assert_array_equal(np.reshape(mat, -1), np.reshape(viz.MAP_FLIP, -1))


def test_scan_points_are_world_frame_per_beam_and_classed_by_corruption(chunks, recording):
    positions = column(chunks, "/map/scan/points", "Points2D:positions")
    class_ids = column(chunks, "/map/scan/points", "Points2D:class_ids")
    expected = scan_points_expected(recording)
    assert [len(p) for p in positions] == [len(xy) for xy, _ in expected]
    for got, ids, (xy, cls) in zip(positions, class_ids, expected, strict=True):
        np.testing.assert_allclose(np.array(got), xy, atol=1e-5)  # stored as float32
        assert ids == cls.tolist()


def test_truth_hits_follow_the_cast_angle_and_hit_kind(chunks, recording):
    positions = column(chunks, "/map/scan/truth_hits", "Points2D:positions")
    class_ids = column(chunks, "/map/scan/truth_hits", "Points2D:class_ids")
    for got, ids, (xy, cls) in zip(positions, class_ids,
                                   scan_points_expected(recording, truth_hits=True),
                                   strict=True):
        np.testing.assert_allclose(np.array(got), xy, atol=1e-5)
        assert ids == cls.tolist()


def test_robot_pose_rows_match_the_truth(chunks, recording):
    translations = np.array(
        [row[0] for row in column(chunks, "/map/robot", "Transform3D:translation")])
    np.testing.assert_allclose(translations[:, :2], recording.true_poses[:, :2], atol=1e-5)
    quats = np.array([row[0] for row in column(chunks, "/map/robot", "Transform3D:quaternion")])
    theta = 2 * np.arctan2(quats[:, 2], quats[:, 3])
    np.testing.assert_allclose(np.cos(theta - recording.true_poses[:, 2]), 1.0, atol=1e-6)


def test_odometry_trail_starts_on_the_truth(chunks, recording):
    trail = column(chunks, "/map/odometry/trail", "Points2D:positions")
    np.testing.assert_allclose(trail[0][0], recording.true_poses[0, :2], atol=1e-5)
    # The test odometry drifts by 0.01 m/s in its own frame.
    error = [row[0] for row in column(chunks, "/metrics/odometry_error", "Scalars:scalars")]
    np.testing.assert_allclose(error, 0.01 * recording.times, atol=1e-9)


def test_beam_metrics(chunks, recording):
    kinds = np.array(column(chunks, "/metrics/beam_kinds", "Scalars:scalars"))
    assert kinds.shape == (S, len(viz.CORRUPTION_CLASSES))
    np.testing.assert_allclose(kinds.sum(axis=1), 1.0)
    valid = [row[0] for row in column(chunks, "/metrics/valid_beam_fraction", "Scalars:scalars")]
    r = recording.scan_ranges
    with np.errstate(invalid="ignore"):
        expected = (np.isfinite(r) & (r >= RANGE_MIN) & (r < RANGE_MAX)).mean(axis=1)
    np.testing.assert_allclose(valid, expected)
    collisions = [row[0] for row in column(chunks, "/metrics/collisions", "Scalars:scalars")]
    assert collisions == recording.collisions.tolist()


def test_legend_lists_every_corruption_class(chunks):
    (ids,) = column(chunks, "/map/scan/legend", "Points2D:class_ids", static=True)
    (labels,) = column(chunks, "/map/scan/legend", "Points2D:labels", static=True)
    assert ids == [int(c) for c in Corruption]
    assert len(set(labels)) == len(Corruption)


def test_class_tables_follow_the_lidar_enums():
    assert [c for c, _, _ in viz.CORRUPTION_CLASSES] == [int(c) for c in Corruption]
    assert [k for k, _, _ in viz.HIT_KIND_CLASSES] == [int(k) for k in HitKind]


def test_world_geometry_counts(chunks, spec):
    g = spec.geometry()
    (walls,) = column(chunks, "/map/world/walls", "LineStrips2D:strips", static=True)
    (edges,) = column(chunks, "/map/world/obstacles", "LineStrips2D:strips", static=True)
    (circles,) = column(chunks, "/map/world/circles", "Ellipses2D:centers", static=True)
    assert len(walls) == int((g.segment_kind == 0).sum()) == 4
    assert len(edges) == int((g.segment_kind == 1).sum()) == 4
    assert len(circles) == len(g.circles) == 1
    (route,) = column(chunks, "/map/world/route", "LineStrips2D:strips", static=True)
    assert len(route[0]) == 1 + 3 + 1  # start, three waypoints, back to the first (loop)


def test_blueprint_has_the_map_view_and_trails(rrd):
    reader = RrdReader(rrd)
    summary = reader.store(store=reader.blueprints()[0]).summary()
    assert "VisualBounds2D:range" in summary
    assert "overrides/map/odometry/trail" in summary
    assert "overrides/map/truth/trail" in summary
    assert "TimePanelBlueprint:timeline" in summary


def test_blueprint_frames_the_world_upright(spec):
    bp = viz.blueprint(spec)
    map_view = bp.root_container.contents[0]
    bounds = map_view.properties["VisualBounds2D"]
    (rng,) = bounds.range.as_arrow_array().to_pylist()
    xmin, ymin, xmax, ymax = spec.bounds
    assert rng["x_range"][0] < xmin and rng["x_range"][1] > xmax
    # View coordinates are mirrored: world y in [ymin, ymax] is view y in [-ymax, -ymin].
    assert rng["y_range"][0] < -ymax and rng["y_range"][1] > -ymin


def test_summary_document(chunks):
    ((text,),) = column(chunks, "/episode", "TextDocument:text", static=True)
    assert "vizbox" in text
    assert f"scans: {S} of {N} beams" in text


# -- composition and edge cases ----------------------------------------------------------------


def test_rrd_stream_lets_callers_add_entities(tmp_path, recording, spec):
    import rerun as rr

    path = tmp_path / "composed.rrd"
    with viz.rrd_stream(path, blueprint=viz.blueprint(spec)) as stream:
        viz.log_world(stream, spec)
        viz.log_scans(stream, recording)
        stream.send_columns(
            "map/people/legs",
            indexes=[rr.TimeColumn(viz.TIMELINE, duration=recording.scan_stamps)],
            columns=rr.Points2D.columns(positions=np.zeros((S, 2))),
        )
    entities = {c.entity_path for c in RrdReader(path).stream()}
    assert {"/map", "/map/scan/points", "/map/people/legs"} <= entities
    assert "/map/robot" not in entities


def test_a_failure_inside_rrd_stream_leaves_no_file(tmp_path):
    path = tmp_path / "broken.rrd"
    with pytest.raises(RuntimeError, match="boom"), viz.rrd_stream(path):
        raise RuntimeError("boom")
    assert not path.exists()
    assert not path.with_name(path.name + ".part").exists()


def test_rerun_usage_errors_raise_inside_rrd_stream(tmp_path):
    import rerun as rr

    with pytest.raises(ValueError), viz.rrd_stream(tmp_path / "bad.rrd") as stream:
        stream.log("map/x", rr.Points2D(positions=[[1.0, 2.0, 3.0, 4.0, 5.0]]))


def test_recording_without_scans(tmp_path, spec):
    path = viz.write_rrd(make_recording(num_scans=0), spec, tmp_path / "empty.rrd")
    entities = {c.entity_path for c in RrdReader(path).stream()}
    assert "/map/robot" in entities and "/map/scan/points" not in entities


def test_write_rrd_validates_its_arguments(tmp_path, recording, spec):
    with pytest.raises(ValueError, match="does not exist"):
        viz.write_rrd(recording, spec, tmp_path / "nowhere" / "x.rrd")
    with pytest.raises(TypeError, match="recording must be a sim.recording.Recording"):
        viz.write_rrd("episode.npz", spec, tmp_path / "x.rrd")
    with pytest.raises(TypeError, match="spec must be a worlds.WorldSpec"):
        viz.write_rrd(recording, object(), tmp_path / "x.rrd")
    with pytest.raises(ValueError, match="robot_radius must be a finite number > 0"):
        viz.write_rrd(recording, spec, tmp_path / "x.rrd", robot_radius=0.0)
    with pytest.raises(TypeError, match="robot_radius must be a real number"):
        viz.write_rrd(recording, spec, tmp_path / "x.rrd", robot_radius="big")
    with pytest.raises(ValueError, match="application_id must be a non-empty string"):
        viz.write_rrd(recording, spec, tmp_path / "x.rrd", application_id="")
    with pytest.raises(TypeError, match="stream must be a rerun.RecordingStream"):
        viz.log_world(None, spec)
    assert not list(tmp_path.iterdir())


# -- pure helpers ------------------------------------------------------------------------------


def test_world_points_validates_shapes():
    with pytest.raises(ValueError, match="sensor_pose must have shape"):
        viz.world_points(np.zeros((4, 2)), np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="ranges must have shape"):
        viz.world_points(np.zeros((4, 3)), np.zeros(4), np.zeros(5))
    with pytest.raises(ValueError, match="angles must have shape"):
        viz.world_points(np.zeros((4, 3)), np.zeros(3), np.zeros(4))


def test_world_points_keeps_non_finite_ranges_non_finite():
    p = viz.world_points(np.zeros((3, 3)), np.zeros(3), [np.inf, np.nan, 1.0])
    assert not np.isfinite(p[:2]).all(axis=1).any()
    np.testing.assert_allclose(p[2], [1.0, 0.0])


def test_odometry_in_world_validates_shapes():
    with pytest.raises(ValueError, match="true_poses must have shape"):
        viz.odometry_in_world(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="odometry must have shape"):
        viz.odometry_in_world(np.zeros((3, 3)), np.zeros((2, 3)))
    assert viz.odometry_in_world(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)


coords = st.floats(-50, 50, allow_nan=False)
headings = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(deadline=None, max_examples=50)
@given(st.lists(st.tuples(coords, coords, headings), min_size=1, max_size=20),
       st.tuples(coords, coords, headings))
def test_odometry_in_world_undoes_any_rigid_frame_change(truth, frame):
    """Odometry that is the truth seen from another frame maps back onto the truth."""
    truth = np.array(truth)
    gx, gy, gt = frame
    c, s = math.cos(gt), math.sin(gt)
    odom = np.column_stack((gx + c * truth[:, 0] - s * truth[:, 1],
                            gy + s * truth[:, 0] + c * truth[:, 1],
                            truth[:, 2] + gt))
    out = viz.odometry_in_world(truth, odom)
    np.testing.assert_allclose(out[:, :2], truth[:, :2], atol=1e-8)
    np.testing.assert_allclose(np.cos(out[:, 2] - truth[:, 2]), 1.0, atol=1e-9)
    assert np.all((out[:, 2] > -math.pi) & (out[:, 2] <= math.pi))


# -- the viewer (never started here) -----------------------------------------------------------


def test_viewer_command_opens_the_file_with_this_environments_rerun(rrd):
    cmd = viz.viewer_command(rrd)
    assert cmd[-1] == str(rrd)
    assert Path(cmd[0]).name.startswith("rerun") or cmd[:3] == [sys.executable, "-m",
                                                                 "rerun_cli"]


def test_viewer_command_falls_back_to_the_module(monkeypatch, rrd):
    monkeypatch.setattr(viz.shutil, "which", lambda *a, **k: None)
    assert viz.viewer_command(rrd) == [sys.executable, "-m", "rerun_cli", str(rrd)]


def test_a_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(RecordingError, match="no such rerun recording file"):
        viz.viewer_command(tmp_path / "missing.rrd")
    with pytest.raises(RecordingError, match="no such rerun recording file"):
        viz.open_viewer(tmp_path / "missing.rrd")


def test_open_viewer_runs_the_command(monkeypatch, rrd):
    started = []

    class FakePopen:
        def __init__(self, cmd):
            started.append(cmd)
            self.returncode = None

        def wait(self):
            self.returncode = 0
            return 0

    monkeypatch.setattr(viz.subprocess, "Popen", FakePopen)
    proc = viz.open_viewer(rrd)
    assert started == [viz.viewer_command(rrd)]
    assert proc.returncode == 0


# -- a whole run: write_run_rrd ------------------------------------------------------------------


@pytest.fixture(scope="module")
def run_reports():
    """A 2 s office tour among 3 people, with a localiser, features and tracking scored."""
    from sim.people_spec import CrowdSpec
    from sim.scenario import Scenario, run
    from sim.score_features import score_features
    from sim.score_localization import evaluate_localizers
    from sim.score_tracking import score_tracking

    scenario = Scenario(duration=2.0, sensor="rplidar_a1", seed=2,
                        crowd=CrowdSpec(initial=3, arrival_rate=0.0))
    spec = scenario.world_spec()
    rec = run(scenario.replace(world=spec))
    return {
        "recording": rec, "spec": spec,
        "localization": evaluate_localizers(rec, spec, ["dead_reckoning", "mcl"]),
        "features": score_features(rec, spec, every=4, extractors=("split_and_merge",),
                                   filters=()),
        "tracking": score_tracking(rec, spec=spec),
    }


@pytest.fixture(scope="module")
def run_rrd(tmp_path_factory, run_reports) -> Path:
    r = run_reports
    path = tmp_path_factory.mktemp("run") / "run.rrd"
    out = viz.write_run_rrd(r["recording"], r["spec"], path, localization=r["localization"],
                            features=r["features"], tracking=r["tracking"],
                            scores="localiser  ATE m\nmcl        0.01", recording_id="run")
    assert out == path
    return path


@pytest.fixture(scope="module")
def run_chunks(run_rrd):
    by_entity: dict[str, list] = {}
    for chunk in RrdReader(run_rrd).stream():
        by_entity.setdefault(chunk.entity_path, []).append(chunk)
    return by_entity


def test_run_rrd_holds_everything_on_one_timeline(run_chunks, run_reports):
    rec = run_reports["recording"]
    loc, feat, track = (run_reports[k] for k in ("localization", "features", "tracking"))
    updates, scored, frames = len(loc.truth), len(feat.scans), track.n_frames
    assert updates == rec.num_scans and frames > 0 and scored == -(-rec.num_scans // 4)
    expected = {
        "/map/robot": rec.times.size, "/map/people/centres": rec.times.size,
        "/map/people/legs": rec.times.size, "/map/scan/points": rec.num_scans,
        "/metrics/beam_kinds": rec.num_scans,
        "/map/localization/truth/pose": updates,
        "/map/localization/mcl/pose": updates, "/map/localization/mcl/covariance": updates,
        "/map/localization/mcl/particles": updates,
        "/map/localization/dead_reckoning/covariance": updates,
        "/metrics/localization/mcl/position_error": updates,
        "/map/features/lines/split_and_merge": scored, "/map/features/truth/walls": scored,
        "/metrics/features/split_and_merge/tp_rate": scored,
        "/map/tracking/tracks": frames, "/map/tracking/truth": frames,
        "/metrics/tracking/tracks": frames, "/metrics/tracking/visible_people": frames,
    }
    for entity, rows in expected.items():
        assert temporal_rows(run_chunks, entity) == rows, entity
    for c in run_chunks["/map/localization/mcl/pose"]:
        if not c.is_static:
            assert c.timeline_names == [viz.TIMELINE]
    assert "/map/localization/dead_reckoning/particles" not in run_chunks
    assert {"/map/world/walls", "/episode", "/scores"} <= set(run_chunks)
    ((text,),) = column(run_chunks, "/scores", "TextDocument:text", static=True)
    assert "mcl        0.01" in text


def timed_rows(chunks, entity: str, component: str) -> list:
    """The temporal rows of one component in sim_time order (nanosecond keys)."""
    import pyarrow as pa

    out = []
    for c in chunks[entity]:
        if c.is_static:
            continue
        batch = c.to_record_batch()
        if component in batch.schema.names:
            out += list(zip(batch.column(viz.TIMELINE).cast(pa.int64()).to_pylist(),
                            batch.column(component).to_pylist(), strict=True))
    out.sort(key=lambda kv: kv[0])
    return [v for _, v in out]


def test_run_rrd_tracks_keep_their_id_colours(run_chunks, run_reports):
    ids = timed_rows(run_chunks, "/map/tracking/tracks", "Points2D:labels")
    colors = timed_rows(run_chunks, "/map/tracking/tracks", "Points2D:colors")
    seen = {}
    for frame_ids, frame_colors in zip(ids, colors, strict=True):
        for i, c in zip(frame_ids or [], frame_colors or [], strict=True):
            assert seen.setdefault(i, c) == c
    assert seen  # the tracker confirmed tracks in this run
    counts = timed_rows(run_chunks, "/metrics/tracking/tracks", "Scalars:scalars")
    assert [row[0] for row in counts] == run_reports["tracking"].tracks.counts.tolist()


def test_run_blueprint_has_a_view_per_report(run_rrd, spec):
    reader = RrdReader(run_rrd)
    assert len(reader.blueprints()) == 1
    bp = viz.run_blueprint(spec, localization=True, features=True, tracking=True, scores=True)
    side = bp.root_container.contents[1]
    views = {getattr(v, "name", None): v for v in side.contents}
    for name in ("beams", "metrics", "localisation errors", "features", "tracking"):
        assert name in views
    assert views["tracking"].contents == ["/metrics/tracking/**"]
    assert "- /metrics/tracking/**" in views["metrics"].contents
    assert [d.name for d in side.contents[-1].contents] == ["episode", "scores"]
    plain = viz.run_blueprint(spec).root_container.contents[1]
    assert [getattr(v, "name", None) for v in plain.contents][:-1] == ["beams", "metrics"]


def test_run_rrd_without_reports_is_the_episode(tmp_path, recording, spec):
    path = viz.write_run_rrd(recording, spec, tmp_path / "plain.rrd")
    entities = {c.entity_path for c in RrdReader(path).stream()}
    assert {"/map/robot", "/map/scan/points", "/episode"} <= entities
    assert not any(e.startswith(("/map/localization", "/map/tracking", "/scores"))
                   for e in entities)
    with pytest.raises(TypeError, match="LocalizationReport"):
        viz.write_run_rrd(recording, spec, tmp_path / "x.rrd", localization=object())
    with pytest.raises(TypeError, match="scores must be a str"):
        viz.write_run_rrd(recording, spec, tmp_path / "x.rrd", scores=3)
