"""Tests of ``scanbench run`` as the episodic evaluation command (sim.cli, sim.evaluate).

The user algorithms below are what the tests plug in by import path
(``tests.sim.test_cli_run:Name``), as a user plugs in ``mypkg.mod:MyLocalizer``.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from processing.localization import Estimate
from processing.types import Pose2D, Scan
from sim import evaluate as ev
from sim.cli import _FILTER_NAMES, _LOCALIZER_NAMES, _parser, _run_scenario, main
from sim.score_features import FILTERS
from sim.score_localization import LOCALIZERS

HERE = "tests.sim.test_cli_run"
#: A short office tour: a 360-beam sensor at 5.5 Hz gives 11 scans in 2 s.
SHORT = ["run", "--duration", "2", "--sensor", "rplidar_a1", "--people", "3", "--no-progress"]


# -- user algorithms ----------------------------------------------------------------------------


class OdometryLocalizer:
    """A minimal user localiser: integrates the odometry from the initial pose."""

    def __init__(self, ctx) -> None:
        self.offset = ctx.sensor_offset
        self._estimate = Estimate(Pose2D(), np.eye(3))

    @property
    def estimate(self) -> Estimate:
        return self._estimate

    def reset(self, map, initial=None, initial_cov=None) -> None:
        self._estimate = Estimate(initial or Pose2D(), np.eye(3) * 1e-4)

    def update(self, scan: Scan, odometry_delta: Pose2D) -> Estimate:
        pose = self._estimate.pose @ odometry_delta
        self._estimate = Estimate(pose, np.eye(3) * 1e-4, scan.stamp)
        return self._estimate


class RaisingLocalizer(OdometryLocalizer):
    """Raises at its third update."""

    def update(self, scan, odometry_delta):
        if scan.stamp > 0 and getattr(self, "n", 0) >= 2:
            raise RuntimeError("lost the map")
        self.n = getattr(self, "n", 0) + 1
        return super().update(scan, odometry_delta)


class TupleLocalizer(OdometryLocalizer):
    """Returns a bare tuple instead of an Estimate."""

    def update(self, scan, odometry_delta):
        return (1.0, 2.0, 0.0)


class NanLocalizer(OdometryLocalizer):
    """Returns an Estimate whose pose is NaN (built past Pose2D's checks)."""

    def update(self, scan, odometry_delta):
        return Estimate(Pose2D._trusted(math.nan, 0.0, 0.0), np.eye(3), scan.stamp)


class NearestTracker:
    """A minimal user tracker: one track at the nearest valid reading (sensor frame)."""

    def __init__(self) -> None:
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def update(self, scan, pose=None):
        ok = np.flatnonzero(scan.valid)
        if ok.size == 0:
            return []
        i = ok[np.argmin(scan.ranges[ok])]
        r, a = scan.ranges[i], scan.angles[i]
        return [SimpleNamespace(id=7, position=(r * np.cos(a), r * np.sin(a)))]


class RaisingTracker:
    def update(self, scan, pose=None):
        raise KeyError("no legs")


class NanTracker:
    def update(self, scan, pose=None):
        return [SimpleNamespace(id=1, position=(math.nan, 0.0))]


def keep_all(scan: Scan) -> Scan:
    """A user filter that removes nothing."""
    return scan


def ranges_only(scan: Scan):
    """A broken filter: returns the ranges array, not a Scan."""
    return scan.ranges


NOT_CALLABLE = 42


# -- runs ---------------------------------------------------------------------------------------


def test_user_localizer_and_tracker_over_two_seeds_with_json(tmp_path, capsys):
    out_json = tmp_path / "scores.json"
    code = main([*SHORT, "--localizer", "dead_reckoning", "--localizer",
                 f"{HERE}:OdometryLocalizer", "--tracker", f"{HERE}:NearestTracker",
                 "--seeds", "2", "--json", str(out_json)])
    assert code == 0
    out = capsys.readouterr().out
    assert "world office, sensor rplidar_a1, seed 0" in out  # the summary comes first
    assert "seed 1: steps 200" in out
    assert "scores over 2 seeds (0, 1)" in out
    assert "failures" not in out
    for name in ("dead_reckoning", f"{HERE}:OdometryLocalizer", f"{HERE}:NearestTracker"):
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert "2/2" in line and "±" in line
    doc = json.loads(out_json.read_text())
    assert doc["seeds"] == [0, 1]
    assert doc["scenario"]["world"] == "office" and doc["scenario"]["duration"] == 2.0
    assert {"numpy", "scipy", "numba", "pymunk", "gymnasium", "rerun-sdk", "scanbench",
            "python"} <= set(doc["versions"])
    assert [r["seed"] for r in doc["runs"]] == [0, 1]
    algs = {(a["kind"], a["name"]): a for a in doc["algorithms"]}
    user = algs[("localizer", f"{HERE}:OdometryLocalizer")]
    assert user["source"] == "import path" and user["seeds_completed"] == 2
    ate = user["metrics"]["ate_position_rmse_m"]
    assert len(ate["values"]) == 2 and ate["n"] == 2
    assert ate["mean"] == pytest.approx(np.mean(ate["values"]))
    # The user localiser integrates the same odometry as dead reckoning.
    ref = algs[("localizer", "dead_reckoning")]["metrics"]["ate_position_rmse_m"]
    assert ate["mean"] == pytest.approx(ref["mean"], rel=1e-6)
    tracker = algs[("tracker", f"{HERE}:NearestTracker")]["metrics"]
    assert tracker["frames"]["values"] == [11.0, 11.0]
    assert "person_ap_0.5" not in tracker  # a user tracker reports no detections
    assert doc["failures"] == []


def test_the_builtin_particle_tracker_is_scored_with_its_detections(tmp_path, capsys):
    out_json = tmp_path / "scores.json"
    # 30 s: the background trains on the first 150 scans (27 s at 5.5 Hz).
    argv = ["run", "--duration", "30", "--sensor", "rplidar_a1", "--people", "3",
            "--no-progress", "--tracker", "particle", "--json", str(out_json)]  # fmt: skip
    assert main(argv) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("particle"))
    assert "1/1" in line
    (alg,) = [a for a in json.loads(out_json.read_text())["algorithms"] if a["kind"] == "tracker"]
    assert alg["name"] == "particle" and alg["source"] == "built-in"
    m = alg["metrics"]
    assert m["frames"]["values"][0] > 0 and math.isfinite(m["mota"]["values"][0])
    assert "person_ap_0.5" in m  # the pipeline's detections are scored with it


def test_failing_algorithms_are_named_and_the_others_kept(capsys):
    argv = [*SHORT, "--localizer", "dead_reckoning"]
    for name in ("RaisingLocalizer", "TupleLocalizer", "NanLocalizer"):
        argv += ["--localizer", f"{HERE}:{name}"]
    argv += ["--tracker", f"{HERE}:RaisingTracker"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("dead_reckoning"))
    assert "1/1" in line
    fails = out[out.index("failures (4;"):]
    assert (f"localizer {HERE}:RaisingLocalizer, seed 0: update 2 (t = " in fails
            and "RuntimeError: lost the map" in fails)
    assert f"localizer {HERE}:TupleLocalizer, seed 0: update 0" in fails
    assert "returned tuple (1.0, 2.0, 0.0), expected an Estimate" in fails
    assert (f"localizer {HERE}:NanLocalizer, seed 0: update 0 (t = 0.000 s): ValueError: "
            "returned a non-finite pose [nan, 0.0, 0.0]") in fails
    assert f"tracker {HERE}:RaisingTracker, seed 0: scan 0 (t = 0.000 s): KeyError" in fails
    assert main([*argv, "--strict"]) == 1


def test_garbage_tracker_and_filter_are_reported(capsys):
    argv = [*SHORT, "--localizer", "dead_reckoning", "--tracker", f"{HERE}:NanTracker",
            "--filter", f"{HERE}:ranges_only", "--details"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "localisation in 'office': 11 updates" in out  # --details: the scorer's own table
    assert (f"tracker {HERE}:NanTracker, seed 0: scan 0 (t = 0.000 s): track 1 position must "
            "be 2 finite numbers") in out
    assert (f"filter {HERE}:ranges_only, seed 0: scan 0 (t = 0.000 s): returned ndarray, "
            "expected a Scan; this seed's other algorithms ran on the unfiltered scans") in out
    assert next(ln for ln in out.splitlines() if ln.startswith("dead_reckoning"))


def test_user_filter_and_features_are_scored(tmp_path, capsys):
    out_json = tmp_path / "f.json"
    assert main([*SHORT, "--filter", f"{HERE}:keep_all", "--features", "--json",
                 str(out_json)]) == 0
    out = capsys.readouterr().out
    assert "outliers removed %" in out and "split_and_merge" in out and "corners" in out
    algs = {(a["kind"], a["name"]): a for a in json.loads(out_json.read_text())["algorithms"]}
    kept = algs[("filter", f"{HERE}:keep_all")]["metrics"]
    assert kept["points_kept"]["mean"] == 1.0 and kept["outlier_recall"]["mean"] == 0.0
    # With a chosen filter, the feature scorer does not score the built-in filters.
    assert not any(k == "filter" and n in FILTERS for k, n in algs)
    assert ("features", "split_and_merge") in algs


def test_a_plain_run_prints_only_the_summary(capsys):
    assert main([*SHORT, "--seeds", "3,5"]) == 0
    out = capsys.readouterr().out
    assert "seed 3" in out and "seed 5: steps 200" in out
    assert "scores over" not in out


# -- arguments ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--localizer", "nosuch_module_xyz:Loc"],
         "--localizer nosuch_module_xyz:Loc: no module named 'nosuch_module_xyz'"),
        (["--localizer", f"{HERE}:Nope"], f"--localizer {HERE}:Nope: module "),
        (["--localizer", f"{HERE}:NOT_CALLABLE"], "is not a localiser class, factory or object"),
        (["--localizer", "mcl_fast"], "--localizer mcl_fast: unknown localiser; built-in"),
        (["--localizer", "a:b:c"], "expected an import path module:attribute"),
        (["--localizer", "dead_reckoning", "--localizer", "dead_reckoning"], "given twice"),
        (["--tracker", f"{HERE}:NOT_CALLABLE"], "is not a tracker"),
        (["--tracker", "kalman"], "--tracker kalman: unknown tracker"),
        (["--tracker", f"{HERE}:keep_all"], "must be callable with no arguments"),
        (["--filter", f"{HERE}:NOT_CALLABLE"], "--filter tests.sim.test_cli_run:NOT_CALLABLE: "
                                               "a int is not callable"),
        (["--filter", "gauss"], "--filter gauss: unknown filter"),
        (["--tracker", "default", "--people", "0"], "no people to track"),
        (["--seeds", "0"], "expected a count >= 1"),
        (["--seeds", "1,1"], "expected distinct seeds"),
        # a missing parent directory is created; one that is a file is refused up front
        (["--json", f"{__file__}/s.json"], f"--json {__file__}/s.json: {__file__} is not a "
                                           "directory"),
    ],
)
def test_bad_algorithm_arguments_are_one_line_usage_errors(argv, match, capsys):
    assert main(["run", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_the_tracker_alone_picks_the_tracking_scenario():
    from sim.score_tracking import TRACKING_SCENARIO

    args = _parser().parse_args(["run", "--tracker", "default"])
    s = _run_scenario(args, tracking=True)
    assert s.world == "hall" and s.stationary and s.sensor == TRACKING_SCENARIO.sensor
    assert s.duration == 60.0 and s.crowd == TRACKING_SCENARIO.crowd
    args = _parser().parse_args(["run", "--tracker", "default", "--localizer", "mcl"])
    s = _run_scenario(args, tracking=False)
    assert s.world == "office" and not s.stationary and s.crowd is not None


def test_help_lists_the_builtin_names_of_the_scorers():
    assert _LOCALIZER_NAMES == tuple(LOCALIZERS)
    assert _FILTER_NAMES == FILTERS


def test_choices_build_factories_for_classes():
    alg = ev.localizer_choice(f"{HERE}:OdometryLocalizer")
    assert not alg.builtin and callable(alg.value)
    tr = ev.tracker_choice(f"{HERE}:NearestTracker")
    assert tr.per_seed
    assert ev.filter_choice("median").builtin
    with pytest.raises(ev.PluginError, match="--filter x:y: no module named 'x'"):
        ev.filter_choice("x:y")


# -- score_tracking with a user's tracker ---------------------------------------------------------


@pytest.fixture(scope="module")
def short_recording():
    from sim.people_spec import CrowdSpec
    from sim.scenario import Scenario, run

    return run(Scenario(duration=1.0, sensor="rplidar_a1",
                        crowd=CrowdSpec(initial=2, arrival_rate=0.0)))


class _Returns:
    def __init__(self, value) -> None:
        self.value = value

    def update(self, scan, pose=None):
        return self.value


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (3.0, TypeError, r"scan 0 \(t = 0.000 s\): tracker.update must return a sequence"),
        ([SimpleNamespace(id="a", position=(0, 0))], TypeError, "track 0 must have an int id"),
        ([SimpleNamespace(id=1, position=(0, 0, 0))], ValueError,
         "track 1 position must be 2 finite numbers"),
        ([SimpleNamespace(id=1, position=(0, 0), velocity=(1, math.inf))], ValueError,
         "track 1 velocity must be 2 finite numbers"),
        ([SimpleNamespace(id=1, position=(0, 0))] * 2, ValueError, "ids must be distinct"),
    ],
)
def test_score_tracking_checks_what_a_tracker_returns(short_recording, value, error, match):
    from sim.score_tracking import score_tracking

    with pytest.raises(error, match=match):
        score_tracking(short_recording, tracker=_Returns(value))


def test_score_tracking_scores_a_trackers_confirmed_tracks(short_recording):
    from processing.people import PipelineParams
    from sim.score_tracking import score_tracking

    tracks = [SimpleNamespace(id=1, position=(1.0, 0.0)),
              SimpleNamespace(id=2, position=(2.0, 0.0), confirmed=False)]
    report = score_tracking(short_recording, tracker=_Returns(SimpleNamespace(tracks=tracks)))
    assert report.n_frames == short_recording.num_scans
    assert report.tracks["id"].tolist() == [1] * report.n_frames
    waiting = score_tracking(short_recording,
                             tracker=_Returns(SimpleNamespace(tracks=[], trained=False)))
    assert waiting.n_frames == 0
    with pytest.raises(ValueError, match="params .* or tracker, not both"):
        score_tracking(short_recording, params=PipelineParams(), tracker=_Returns([]))
    with pytest.raises(TypeError, match="tracker must have an update"):
        score_tracking(short_recording, tracker=object())
