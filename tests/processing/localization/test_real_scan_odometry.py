"""Scan-to-scan odometry on real data: the MIT CSAIL CARMEN log (SICK, 361 beams over 180 deg).

The log's poses are the robot's raw odometry, not ground truth, so the checks are what can be
said without it: scan odometry follows the logged path over a stretch of it, nearly every
scan is matched, and PL-ICP's matches agree with themselves run backwards. (The rerun
drawing beside the logged poses is ``tests/sim/test_replay.py``.)
"""

import itertools
import math
import statistics
from pathlib import Path

import pytest

from processing.io.carmen import read_carmen
from processing.localization import ScanOdometry
from processing.matching import plicp
from processing.types import Pose2D

LOG = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "real" / "mit-csail.clf"


@pytest.fixture(scope="module")
def lasers():
    if not LOG.is_file():
        pytest.skip(f"real data not available: {LOG} is absent")
    return list(itertools.islice(read_carmen(LOG, kinds="FLASER"), 300))


def test_scan_odometry_follows_the_logged_path(lasers):
    so = ScanOdometry("plicp")
    so.reset(None, lasers[0].pose)
    est = so.update(lasers[0].scan, Pose2D())
    used = {}
    for prev, rec in itertools.pairwise(lasers):
        est = so.update(rec.scan, prev.pose.inverse() @ rec.pose)
        used[est.extras["used"]] = used.get(est.extras["used"], 0) + 1
    assert used.get("match", 0) >= 0.75 * (len(lasers) - 1), used
    path = sum(a.pose.distance(b.pose) for a, b in itertools.pairwise(lasers))
    d = lasers[-1].pose.inverse() @ est.pose
    # 32 m of corridors: the two disagree by metres (both drift), not by tens of metres.
    assert 20.0 < path < 40.0
    assert math.hypot(d.x, d.y) < 0.15 * path and abs(d.theta) < math.radians(35.0)


def test_plicp_agrees_with_itself_backwards(lasers):
    errs = []
    for a, b in itertools.pairwise(lasers[::3]):
        guess = a.pose.inverse() @ b.pose
        fwd, bwd = plicp(a.scan, b.scan, guess), plicp(b.scan, a.scan, guess.inverse())
        if fwd.status == bwd.status == "converged":
            d = fwd.pose @ bwd.pose
            errs.append((math.hypot(d.x, d.y), abs(d.theta)))
    assert len(errs) > 0.8 * (len(lasers[::3]) - 1)
    # Measured: 1.8 cm / 0.24 deg median, 95 of 99 pairs converged both ways (3.0 cm /
    # 1.08 deg and 83 of 99 with Censi's two-point segments, `PLICPParams(line_fit=False)`).
    assert statistics.median(e for e, _ in errs) < 0.04
    assert statistics.median(t for _, t in errs) < math.radians(0.35)
