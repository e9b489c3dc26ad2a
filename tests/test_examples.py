"""The student exercises in examples/: the reference passes, wrong code fails, stubs say so.

Each exercise's ``main(argv)`` runs in-process on a short scenario. Solutions a student might
hand in are written to files and loaded with ``--solution`` (which also tests that option).
"""

import importlib.util
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: Short, fast settings per exercise (the tracker needs the 10 s the background trains).
FAST = {
    "median": ["--duration", "1", "--every", "5"],
    "split_and_merge": ["--duration", "1", "--every", "15"],
    "icp": ["--duration", "4", "--pairs", "8"],
    "tracker": ["--duration", "14"],
}

#: Deliberately wrong solutions, and the figure their verdict must fail on.
WRONG = {
    "median": ("identity filter", "outliers repaired", """
        def median_filter(ranges, wsize):
            return ranges.copy()
    """),
    "split_and_merge": ("one segment per scan, no split", "true positive rate", """
        import numpy as np

        def split_and_merge(points, max_dist, max_sigma, min_points):
            return np.array([[*points[0], *points[-1]]])
    """),
    "icp": ("returns its guess", "success rate", """
        def icp(reference, current, guess):
            return guess
    """),
    "tracker": ("no association: a detection's index is its id", "ID switches", """
        class Tracker:
            def update(self, detections, stamp):
                return [(k, x, y) for k, (x, y) in enumerate(detections.positions)]
    """),
}

#: Straightforward solutions written from the exercise sheets (not the reference's code).
SHEET = {
    "median": """
        import numpy as np

        def median_filter(ranges, wsize):
            h, out = wsize // 2, np.array(ranges, dtype=float)
            for i in range(len(ranges)):
                window = ranges[max(0, i - h): i + h + 1]
                valid = window[np.isfinite(window)]
                if 2 * valid.size >= window.size:
                    out[i] = np.median(valid)
            return out
    """,
    "split_and_merge": """
        import numpy as np

        def fit(p):
            c = p.mean(axis=0)
            w, v = np.linalg.eigh((p - c).T @ (p - c))
            return c, v[:, 1], np.sqrt(max(w[0], 0.0) / len(p))

        def split(p, max_sigma, min_points, out):
            if len(p) < min_points:
                return
            if fit(p)[2] <= max_sigma:
                out.append(p)
                return
            a, b = p[0], p[-1]
            u = (b - a) / np.linalg.norm(b - a)
            d = np.abs((p[:, 0] - a[0]) * u[1] - (p[:, 1] - a[1]) * u[0])
            k = int(np.argmax(d[1:-1])) + 1
            split(p[: k + 1], max_sigma, min_points, out)
            split(p[k + 1:], max_sigma, min_points, out)

        def split_and_merge(points, max_dist, max_sigma, min_points):
            cuts = np.flatnonzero(np.hypot(*np.diff(points, axis=0).T) > max_dist) + 1
            lines = []
            for group in np.split(points, cuts):
                pieces = []
                split(group, max_sigma, min_points, pieces)
                for piece in pieces:
                    if lines and lines[-1][1] is group:
                        both = np.vstack((lines[-1][0], piece))
                        if fit(both)[2] <= max_sigma:
                            lines[-1] = (both, group)
                            continue
                    lines.append((piece, group))
            out = []
            for p, _ in lines:
                c, d, _ = fit(p)
                out.append([*(c + (p[0] - c) @ d * d), *(c + (p[-1] - c) @ d * d)])
            return np.array(out).reshape(-1, 4)
    """,
    "icp": """
        import numpy as np
        from scipy.spatial import cKDTree

        def icp(reference, current, guess):
            tree = cKDTree(reference)
            x, y, th = guess
            for _ in range(50):
                c, s = np.cos(th), np.sin(th)
                q = current @ np.array([[c, s], [-s, c]]) + [x, y]
                d, j = tree.query(q, distance_upper_bound=0.3)
                ok = np.isfinite(d)
                a, b = q[ok], reference[j[ok]]
                A, B = a - a.mean(0), b - b.mean(0)
                dth = np.arctan2(np.sum(A[:, 0] * B[:, 1] - A[:, 1] * B[:, 0]), np.sum(A * B))
                cd, sd = np.cos(dth), np.sin(dth)
                dx, dy = b.mean(0) - np.array([[cd, -sd], [sd, cd]]) @ a.mean(0)
                x, y, th = cd * x - sd * y + dx, sd * x + cd * y + dy, th + dth
                if np.hypot(dx, dy) < 1e-5 and abs(dth) < 1e-5:
                    break
            return np.array([x, y, th])
    """,
    "tracker": """
        import numpy as np
        from scipy.optimize import linear_sum_assignment

        class Tracker:
            def __init__(self):
                self.tracks, self.next_id, self.stamp = [], 1, None

            def update(self, detections, stamp):
                z = np.asarray(detections.positions).reshape(-1, 2)
                r = np.where(np.asarray(detections.n_legs) >= 2, 0.12, 0.3)
                dt = 0.0 if self.stamp is None else stamp - self.stamp
                self.stamp = stamp
                F, I, H = np.eye(4), np.eye(2), np.eye(2, 4)
                F[0, 2] = F[1, 3] = dt
                Q = 0.3 * np.block([[dt**3 / 3 * I, dt**2 / 2 * I], [dt**2 / 2 * I, dt * I]])
                for t in self.tracks:
                    t["x"], t["P"] = F @ t["x"], F @ t["P"] @ F.T + Q
                cost = np.full((len(self.tracks), len(z)), 1e9)
                for i, t in enumerate(self.tracks):
                    for j in range(len(z)):
                        S = H @ t["P"] @ H.T + r[j] ** 2 * I
                        y = z[j] - t["x"][:2]
                        if y @ np.linalg.solve(S, y) <= 9.21:
                            cost[i, j] = y @ np.linalg.solve(S, y) + np.log(np.linalg.det(S))
                used = set()
                for i, j in zip(*linear_sum_assignment(cost)):
                    if cost[i, j] < 1e9:
                        t = self.tracks[i]
                        K = t["P"] @ H.T @ np.linalg.inv(H @ t["P"] @ H.T + r[j] ** 2 * I)
                        t["x"] = t["x"] + K @ (z[j] - t["x"][:2])
                        t["P"] = (np.eye(4) - K @ H) @ t["P"]
                        t["hits"], t["misses"] = t["hits"] + 1, -1
                        used.add(j)
                for t in self.tracks:
                    t["age"], t["misses"] = t["age"] + 1, t["misses"] + 1
                    t["ok"] = t["ok"] or (t["hits"] >= 4 and t["age"] <= 6)
                self.tracks = [t for t in self.tracks
                               if (t["misses"] <= 10 if t["ok"] else t["age"] < 6)]
                for j in sorted(set(range(len(z))) - used):
                    if all(np.hypot(*(t["x"][:2] - z[j])) > 0.7 for t in self.tracks):
                        self.tracks.append({"id": self.next_id, "x": np.r_[z[j], 0, 0],
                                            "P": np.diag([r[j] ** 2, r[j] ** 2, 1, 1]),
                                            "hits": 1, "misses": 0, "age": 1, "ok": False})
                        self.next_id += 1
                return [(t["id"], *t["x"][:2]) for t in self.tracks if t["ok"]]
    """,
}


def _load(name):
    spec = importlib.util.spec_from_file_location(f"examples_{name}",
                                                  EXAMPLES / f"exercise_{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def exercises():
    sys.path.insert(0, str(EXAMPLES))  # the scripts import their neighbour _grading
    try:
        yield {name: _load(name) for name in FAST}
    finally:
        sys.path.remove(str(EXAMPLES))


@pytest.fixture(scope="module")
def grading(exercises):
    return sys.modules["_grading"]


def _solution(tmp_path, source, name="solution.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(source), encoding="utf-8")
    return str(path)


def _run(exercises, capsys, name, *extra):
    rc = exercises[name].main([*FAST[name], *extra])
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert "Traceback" not in captured.out + captured.err
    return rc, lines[-1] if lines else ""


@pytest.mark.parametrize("name", list(FAST))
def test_reference_passes(exercises, capsys, name):
    rc, verdict = _run(exercises, capsys, name, "--reference")
    assert verdict.startswith("PASS: "), verdict
    assert rc == 0


@pytest.mark.parametrize("name", list(FAST))
def test_stub_reports_not_implemented(exercises, capsys, name):
    rc, verdict = _run(exercises, capsys, name)
    assert verdict.startswith("NOT IMPLEMENTED: "), verdict
    assert "NotImplementedError" in verdict
    assert rc == 1


@pytest.mark.parametrize("name", list(WRONG))
def test_wrong_solution_fails(exercises, capsys, tmp_path, name):
    _, figure, source = WRONG[name]
    rc, verdict = _run(exercises, capsys, name, "--solution", _solution(tmp_path, source))
    assert verdict.startswith(f"FAIL: {figure} "), verdict
    assert "need" in verdict.split(",")[1]
    assert rc == 1


@pytest.mark.parametrize("name", list(SHEET))
def test_solution_from_the_sheet_passes(exercises, capsys, tmp_path, name):
    # The grading's tolerances leave room for a plain implementation of the sheet's algorithm.
    settings = {"icp": ["--duration", "10", "--pairs", "20"]}.get(name, [])
    rc, verdict = _run(exercises, capsys, name, *settings, "--solution",
                       _solution(tmp_path, SHEET[name]))
    assert verdict.startswith("PASS: "), verdict
    assert rc == 0


@pytest.mark.parametrize(("source", "message"), [
    ("def median_filter(ranges, wsize):\n    raise ValueError('boom')\n",
     "FAIL: median_filter raised ValueError: boom (at solution.py:2 in median_filter)"),
    ("def median_filter(ranges, wsize):\n    return ranges[1:]\n",
     "FAIL: median_filter's result must have shape (181,), got (180,)"),
    ("def median_filter(ranges, wsize):\n    ranges[0] = 1.0\n    return ranges\n",
     "FAIL: median_filter changed its input ranges; return a new array"),
    ("def median_filter(ranges, wsize):\n    return 'ranges'\n",
     "FAIL: median_filter's result must be numbers, got str"),
    ("def other(ranges, wsize):\n    return ranges\n",
     "defines no 'median_filter'"),
    ("import numpy as np\nnp.nothing_like_this()\n",
     "FAIL: importing"),
])
def test_errors_in_student_code_become_a_verdict(exercises, capsys, tmp_path, source, message):
    rc, verdict = _run(exercises, capsys, "median", "--solution", _solution(tmp_path, source))
    assert message in verdict
    assert rc == 1


def test_missing_solution_file(exercises, capsys, tmp_path):
    rc, verdict = _run(exercises, capsys, "icp", "--solution", str(tmp_path / "none.py"))
    assert verdict == f"FAIL: --solution {tmp_path / 'none.py'}: no such file"
    assert rc == 1


def test_solution_must_be_a_python_file(exercises, capsys, tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("x\n")
    rc, verdict = _run(exercises, capsys, "icp", "--solution", str(notes))
    assert verdict == f"FAIL: --solution {notes}: expected a Python file (.py)"
    assert rc == 1


def test_syntax_error_names_the_students_line(exercises, capsys, tmp_path):
    path = _solution(tmp_path, "def median_filter(ranges, wsize):\n    return (\n")
    rc, verdict = _run(exercises, capsys, "median", "--solution", path)
    assert verdict.startswith("FAIL: importing ") and "SyntaxError" in verdict, verdict
    assert "(at solution.py:2)" in verdict, verdict
    assert rc == 1


@pytest.mark.parametrize("result", ["[1.0]", "None", "[(1, 0.0, 0.0), (1, 1.0, 1.0)]"])
def test_tracker_result_must_be_tracks_with_ids(exercises, capsys, tmp_path, result):
    source = f"""
        class Tracker:
            def update(self, detections, stamp):
                return {result} if len(detections) else []
    """
    rc, verdict = _run(exercises, capsys, "tracker", "--solution", _solution(tmp_path, source))
    assert verdict.startswith("FAIL: update "), verdict
    assert "(track_id, x, y)" in verdict or "repeated ids" in verdict
    assert rc == 1


def test_checks_and_verdict_line(grading):
    ok = grading.at_least("recall", 0.93, 0.95, 0.05)
    bad = grading.at_most("error", 0.05, 0.01, 0.02, "{:.3f} m")
    shown = grading.info("agreement", 0.5)
    assert ok.passed and not bad.passed and shown.passed and not shown.graded
    assert ok.text() == "recall 0.93 (reference 0.95)"
    assert bad.text() == "error 0.050 m (reference 0.010 m, need <= 0.020 m)"
    assert grading.verdict([ok, bad, shown]) == (
        False, "FAIL: error 0.050 m (reference 0.010 m, need <= 0.020 m), "
               "recall 0.93 (reference 0.95), agreement 0.50")
    assert grading.verdict([ok, shown])[0]
    assert not grading.at_least("recall", math.nan, 0.95, 0.05).passed


def test_script_runs_from_the_command_line():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "exercise_median.py"), "--reference", "--duration", "0.5"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("PASS: ")
