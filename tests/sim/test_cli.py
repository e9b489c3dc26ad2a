import subprocess
import sys

import pytest

from sim.cli import main
from sim.recording import Recording


def test_worlds_lists_builtins_with_purpose(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out
    for name in ("corridor", "office", "hall", "junction", "loop"):
        assert name in out
    assert "degenerate" in out


def test_sensors_lists_presets(capsys):
    assert main(["sensors"]) == 0
    assert "hokuyo_utm_30lx" in capsys.readouterr().out


def test_run_prints_summary_and_writes_outputs(tmp_path, capsys):
    rrd = tmp_path / "run.rrd"
    code = main(["run", "--world", "loop", "--sensor", "rplidar_a1", "--duration", "2",
                 "--seed", "4", "--out", str(tmp_path / "out"), "--rrd", str(rrd)])
    assert code == 0
    out = capsys.readouterr().out
    for word in ("steps 200", "scans 11", "beams 3960", "simulated s per wall s", "clean",
                 "short", "dropout"):
        assert word in out
    rec = Recording.load(tmp_path / "out" / "recording.npz")
    assert rec.num_scans == 11 and rec.metadata["scenario"]["seed"] == 4
    assert rrd.stat().st_size > 0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["run", "--world", "offce"], "unknown built-in world 'offce'"),
        (["run", "--sensor", "sick"], "unknown lidar preset 'sick'"),
        (["run", "--duration", "-1"], "expected a number > 0"),
        (["run", "--seed", "x"], "expected an integer >= 0"),
        (["run", "--noise", "loud"], "invalid choice"),
        (["frobnicate"], "invalid choice"),
        (["view", "/no/such/file.rrd"], "no such rerun recording file"),
        (["run", "--world", "/no/such/world.yaml"], "world.yaml"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(argv, match, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_console_script_runs_as_module():
    out = subprocess.run([sys.executable, "-m", "sim.cli", "worlds"], capture_output=True,
                         text=True, check=True)
    assert "office" in out.stdout


# -- output paths, corrupt inputs and one-line messages ---------------------------------------

SHORT = ["run", "--world", "loop", "--sensor", "rplidar_a1", "--duration", "0.5", "--people", "0",
         "--no-progress"]

TOY_SUITE = """\
version: 1
duration: 1.0
worlds: [corridor]
noise: [none]
seeds: 2
tasks:
  "tests.sim.bench_tasks_fixture:TOY":
    algorithms: [good]
    metrics: [err]
"""


def one_line_error(capsys, match: str) -> str:
    err = capsys.readouterr().err
    assert match in err, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_missing_output_directories_are_created(tmp_path, monkeypatch, capsys):
    # the README's `scanbench run --noise none --out runs/a --rrd runs/a.rrd`, from scratch
    monkeypatch.chdir(tmp_path)
    argv = [*SHORT, "--noise", "none", "--out", "runs/a", "--rrd", "runs/a.rrd",
            "--json", "scores/s.json", "--localizer", "dead_reckoning"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "rerun: runs/a.rrd" in out and "json: scores/s.json" in out
    assert (tmp_path / "runs" / "a" / "recording.npz").is_file()
    assert (tmp_path / "runs" / "a.rrd").stat().st_size > 0
    assert (tmp_path / "scores" / "s.json").is_file()


@pytest.mark.parametrize(
    ("flag", "target", "match"),
    [
        ("--rrd", "adir", "--rrd {}: is a directory; expected a file name"),
        ("--json", "adir", "--json {}: is a directory; expected a file name"),
        ("--rrd", "afile/x.rrd", "afile is not a directory"),
        ("--out", "afile", "--out {}: exists and is not a directory"),
    ],
)
def test_bad_output_paths_are_refused_before_the_run(flag, target, match, tmp_path, capsys,
                                                     monkeypatch):
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    import sim.evaluate

    monkeypatch.setattr(sim.evaluate, "evaluate", lambda *a, **k: pytest.fail("it ran"))
    path = tmp_path / target
    assert main([*SHORT, flag, str(path)]) == 2
    one_line_error(capsys, match.format(path))


def test_multi_line_errors_are_printed_on_one_line(tmp_path, capsys):
    bad = tmp_path / "nul.yaml"
    bad.write_bytes(b"\x00\x01garbage")
    assert main(["run", "--world", str(bad)]) == 2
    one_line_error(capsys, "invalid YAML: unacceptable character")


def test_a_run_too_short_for_one_scan_names_the_problem(capsys):
    argv = [*SHORT, "--duration", "0.001", "--localizer", "dead_reckoning"]
    assert main(argv) == 2
    one_line_error(capsys, "holds no complete scan")


def test_too_many_people_names_the_flag(capsys):
    assert main(["run", "--people", "1000"]) == 2
    one_line_error(capsys, "--people 1000: ")


def test_view_refuses_a_file_that_is_no_rerun_recording(tmp_path, capsys):
    bad = tmp_path / "garbage.rrd"
    bad.write_bytes(b"\x00\x01garbage")
    assert main(["view", str(bad)]) == 2
    one_line_error(capsys, "not a rerun recording (.rrd) file")


def test_view_reports_a_failing_viewer(tmp_path, capsys, monkeypatch):
    import sim.viz

    rrd = tmp_path / "ok.rrd"
    rrd.write_bytes(b"RRF2" + bytes(12))
    monkeypatch.setattr(sim.viz, "open_viewer",
                        lambda path: subprocess.CompletedProcess([str(path)], 3))
    assert main(["view", str(rrd)]) == 1
    one_line_error(capsys, "the rerun viewer exited with code 3")


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--topic", "/scan"], "--topic /scan: {} is a CARMEN log"),
        (["--odometry-topic", "/odom"], "--odometry-topic /odom: {} is a CARMEN log"),
        (["--tum", "afile"], "--tum afile: exists and is not a directory"),
        (["--png", "adir"], "--png adir: is a directory"),
        (["--summary", "afile/s.json"], "afile is not a directory"),
    ],
)
def test_replay_checks_its_arguments_before_reading(extra, match, tmp_path, capsys,
                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    log = tmp_path / "log.clf"
    log.write_text("")
    import sim.replay

    monkeypatch.setattr(sim.replay, "replay", lambda *a, **k: pytest.fail("it ran"))
    assert main(["replay", str(log), *extra]) == 2
    one_line_error(capsys, match.format(log))


def test_replay_of_a_missing_file(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "nosuch.clf")]) == 2
    one_line_error(capsys, "nosuch.clf: no such log or bag")


@pytest.fixture
def toy_suite(tmp_path):
    suite = tmp_path / "toy.yaml"
    suite.write_text(TOY_SUITE)
    return suite


def test_bench_checks_baseline_and_outputs_before_running(toy_suite, tmp_path, capsys,
                                                          monkeypatch):
    import sim.bench

    monkeypatch.setattr(sim.bench, "run_suite", lambda *a, **k: pytest.fail("it ran"))
    garbage = tmp_path / "garbage.json"
    garbage.write_text("not json")
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    db = ["--db", str(tmp_path / "b.sqlite")]
    for extra, match in [(["--baseline", str(garbage)], "not a readable JSON baseline"),
                         (["--baseline", str(tmp_path / "no.json")], "no such baseline file"),
                         (["--markdown", str(tmp_path / "adir")], "--markdown"),
                         (["--plots", str(tmp_path / "afile")], "exists and is not a directory"),
                         (["--db", str(tmp_path / "adir")], "--db")]:
        assert main(["bench", str(toy_suite), *db, *extra]) == 2
        one_line_error(capsys, match)


def test_bench_report_and_export_create_missing_directories(toy_suite, tmp_path, capsys):
    db = tmp_path / "new" / "dir" / "b.sqlite"
    assert main(["bench", str(toy_suite), "--backend", "inline", "--db", str(db),
                 "--no-progress", "--markdown", str(tmp_path / "md" / "board.md")]) == 0
    assert db.is_file() and (tmp_path / "md" / "board.md").is_file()
    out = tmp_path / "exports" / "r.json"
    assert main(["export", str(db), str(out)]) == 0
    assert out.is_file()
    capsys.readouterr()
    (tmp_path / "adir.csv").mkdir()
    assert main(["export", str(db), str(tmp_path / "adir.csv")]) == 2
    one_line_error(capsys, "is a directory; expected a file name")
    garbage = tmp_path / "garbage.json"
    garbage.write_text("[]")
    assert main(["report", str(db), "--baseline", str(garbage)]) == 2
    one_line_error(capsys, "not a scanbench results export")


@pytest.mark.parametrize("content", [b"hello\n", b"\x00\x01garbage", b""])
def test_report_on_a_non_database(content, tmp_path, capsys):
    db = tmp_path / "x.sqlite"
    db.write_bytes(content)
    assert main(["report", str(db)]) == 2
    one_line_error(capsys, "x.sqlite")
    assert db.read_bytes() == content
