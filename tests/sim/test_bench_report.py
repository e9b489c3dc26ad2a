"""Leaderboards, Markdown, plots and regression gates of benchmark results."""

from __future__ import annotations

import io
import math

import pytest

from sim.bench_gates import (
    Gate,
    GateError,
    check_baseline,
    check_gates,
    load_baseline,
    parse_gate,
)
from sim.bench_report import leaderboard, metric_specs, render_markdown, render_rich, tables
from sim.bench_store import Store, export_rows
from sim.bench_suite import loads_suite
from sim.bench_worker import execute_cell

TOY = "tests.sim.bench_tasks_fixture:TOY"
SUITE = f"""\
version: 1
duration: 1.0
worlds: [corridor, hall]
noise: [none, default, high]
seeds: 3
tasks:
  "{TOY}":
    algorithms: [good, bad, broken]
    metrics: [err, score]
"""


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    suite = loads_suite(SUITE, source="toy.yaml")
    db = tmp_path_factory.mktemp("report") / "r.sqlite"
    with Store(db) as store:
        store.record_suite(suite.describe())
        for cell in suite.cells():
            store.put(execute_cell(cell))
        return db, store.rows(), store.suites()


def row(alg="good", world="w", noise="none", scale=0.0, seed=0, status="ok", **metrics):
    return {"suite": "s", "task": TOY, "algorithm": alg, "world": world, "sensor": "x",
            "noise": noise, "noise_scale": scale, "crowd": 0, "seed": seed, "status": status,
            "metrics": metrics, "cpu_time": 0.1}


def test_leaderboard_means_and_spread_over_seeds():
    rows = [row(seed=0, err=1.0), row(seed=1, err=3.0), row(seed=2, err=math.nan),
            row(seed=3, status="failed"), row(alg="bad", err=5.0)]
    groups = {g.keys["algorithm"]: g for g in leaderboard(rows)}
    good = groups["good"]
    assert good.keys == {"suite": "s", "task": TOY, "algorithm": "good", "world": "w",
                         "noise": "none"}
    assert (good.cells, good.failed) == (3, 1)
    s = good.stats["err"]
    assert (s.mean, s.std, s.min, s.max, s.n) == (2.0, pytest.approx(math.sqrt(2)), 1.0, 3.0, 2)
    assert groups["bad"].stats["err"].std == 0.0
    assert next(g.keys for g in leaderboard(rows, by=("algorithm",))) == {
        "suite": "s", "task": TOY, "algorithm": "good"}
    with pytest.raises(ValueError, match="by must hold columns of"):
        leaderboard(rows, by=("colour",))


def test_tables_rank_best_first_per_world_and_noise(stored):
    _, rows, suites = stored
    ts = tables(leaderboard(rows), {"toy": suites["toy"]["metrics"]})
    (t,) = ts
    assert t.metrics == ("err", "score") and t.columns == ("algorithm", "world", "noise")
    blocks = [(g.keys["world"], g.keys["noise"], g.keys["algorithm"]) for g in t.groups]
    # worlds in order, noise by scale, and within each block the lower error first
    assert blocks[:3] == [("corridor", "none", "good"), ("corridor", "none", "bad"),
                          ("corridor", "none", "broken")]
    assert [b[1] for b in blocks[::3]] == ["none", "default", "high"] * 2
    best = {(t.groups[i].keys["algorithm"], m) for i, m in t.best}
    assert best == {("good", "err"), ("good", "score")}


def test_render_rich_and_markdown(stored):
    _, rows, suites = stored
    ts = tables(leaderboard(rows), {"toy": suites["toy"]["metrics"]})
    from rich.console import Console

    buf = io.StringIO()
    render_rich(ts, Console(file=buf, width=200))
    text = buf.getvalue()
    assert "toy: tests.sim.bench_tasks_fixture:TOY" in text and "err [m] ↓" in text
    md = render_markdown(ts)
    lines = md.splitlines()
    assert lines[0] == f"### toy: {TOY}"
    header = next(ln for ln in lines if ln.startswith("| algorithm"))
    assert header == "| algorithm | world | noise | cells | err [m] ↓ | score ↑ |"
    good = next(ln for ln in lines if ln.startswith("| good | corridor | none"))
    assert "**" in good and " ±" in good
    broken = next(ln for ln in lines if ln.startswith("| broken | corridor | none"))
    assert "0 (3 failed)" in broken


def test_plots_are_png(stored, tmp_path):
    from sim.bench_plots import write_plots

    _, rows, suites = stored
    files = write_plots(rows, tmp_path / "plots", {"toy": suites["toy"]["metrics"]})
    assert sorted(f.name for f in files) == [
        "toy_tests.sim.bench_tasks_fixture_TOY_noise.png",
        "toy_tests.sim.bench_tasks_fixture_TOY_runtime.png",
        "toy_tests.sim.bench_tasks_fixture_TOY_worlds.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000


def test_parse_gate():
    assert parse_gate("pkg.mod:Name:err=2", "over") == Gate("err", "over", 2.0, "pkg.mod:Name")
    for bad, msg in (("err", "expected \\[ALGORITHM:\\]METRIC=VALUE"),
                     ("err=x", "expected a number after '='"),
                     ("err=inf", "expected a finite number")):
        with pytest.raises(GateError, match=msg):
            parse_gate(bad, "under")


def test_check_gates(stored):
    _, rows, _ = stored
    groups = leaderboard(rows)
    assert check_gates(groups, [parse_gate("good:err=0.5", "over")]) == []
    v = check_gates(groups, [parse_gate("err=0.5", "over")])
    # bad's error is 0.4 (1 + noise scale): over 0.5 at default (0.8) and high (1.6);
    # broken has no value at all in its 2 worlds x 3 noise levels, which fails too
    bad = [x for x in v if "algorithm=bad" in x.row]
    broken = [x for x in v if "algorithm=broken" in x.row]
    assert len(v) == len(bad) + len(broken) and (len(bad), len(broken)) == (2 * 2, 2 * 3)
    assert "err = 0.8" in str(bad[0]) and "(fail-over err=0.5)" in str(bad[0])
    assert "err has no value (0 cells ok, 3 failed" in str(broken[0])
    under = check_gates(groups, [parse_gate("good:score=0.0", "under"),
                                 parse_gate("bad:score=0.0", "under")])
    assert {x.row.split("algorithm=")[1].split()[0] for x in under} == {"bad"}
    with pytest.raises(GateError, match="no result has metric 'scor'; did you mean 'score'"):
        check_gates(groups, [parse_gate("scor=1", "under")])
    with pytest.raises(GateError, match="no result of algorithm 'nope'"):
        check_gates(groups, [parse_gate("nope:score=1", "under")])


def test_baseline_reports_what_got_worse(stored, tmp_path):
    _, rows, _ = stored
    path = export_rows(rows, tmp_path / "old.json")
    old = load_baseline(path)
    specs = metric_specs(TOY)
    same = check_baseline(leaderboard(rows), leaderboard(old), specs)
    assert same == []
    worse = [dict(r) | {"metrics": {k: v * 1.10 if k == "err" else v
                                    for k, v in r["metrics"].items()}}
             if r["algorithm"] == "good" and r["noise"] == "high" else r for r in rows]
    v = check_baseline(leaderboard(worse), leaderboard(old), specs)
    assert len(v) == 2 and all(x.metric == "err" and "lower is better" in x.message for x in v)
    assert check_baseline(leaderboard(worse), leaderboard(old), specs, rel_tol=0.2) == []
    # timing metrics are compared only when asked
    slower = [dict(r) | {"metrics": {k: v * 100 if k == "seconds" else v
                                     for k, v in r["metrics"].items()}} for r in rows]
    assert check_baseline(leaderboard(slower), leaderboard(old), specs) == []
    assert check_baseline(leaderboard(slower), leaderboard(old), specs, timing=True)
    # a group that vanished, or failed more, is a regression
    fewer = [r for r in rows if r["world"] != "hall"]
    v = check_baseline(leaderboard(fewer), leaderboard(old), specs)
    assert v and all("missing from the new results" in x.message for x in v)
    failing = [dict(r) | {"status": "failed"} if r["algorithm"] == "good" and r["seed"] == 0
               else r for r in rows]
    v = check_baseline(leaderboard(failing), leaderboard(old), specs)
    assert any("failed cells 0 -> 1" in x.message for x in v)


def test_baseline_file_errors(tmp_path):
    with pytest.raises(GateError, match="no such baseline file"):
        load_baseline(tmp_path / "none.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(GateError, match="not a readable JSON baseline"):
        load_baseline(tmp_path / "x.json")
    (tmp_path / "y.json").write_text('{"rows": []}')
    with pytest.raises(GateError, match="not a scanbench results export"):
        load_baseline(tmp_path / "y.json")


@pytest.mark.parametrize("value", ['"x"', "[1, 2]", "true"])
def test_baseline_metric_must_be_a_number(tmp_path, value):
    path = tmp_path / "bad.json"
    path.write_text('{"format": "scanbench-bench-results/1", "rows": '
                    f'[{{"metrics": {{"tp_rate": 0.5}}}}, {{"metrics": {{"tp_rate": {value}}}}}]}}')
    with pytest.raises(GateError, match=r"bad.json: row 1: metric 'tp_rate' must be a number"):
        load_baseline(path)
