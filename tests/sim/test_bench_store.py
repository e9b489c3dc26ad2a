"""The results database: layout, one transaction per cell, refusal of foreign files, exports."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import sqlite3
import sys

import pytest

from sim.bench_store import (
    APPLICATION_ID,
    EXPORT_FORMAT,
    Store,
    StoreError,
    decode_metrics,
    encode_metrics,
    export_rows,
)
from sim.bench_suite import loads_suite
from sim.bench_worker import CellResult, execute_cell

SUITE = """\
version: 1
duration: 1.0
worlds: [corridor]
noise: [none, high]
seeds: 2
tasks:
  "tests.sim.bench_tasks_fixture:TOY":
    algorithms: [good, broken]
"""


@pytest.fixture(scope="module")
def results():
    suite = loads_suite(SUITE, source="toy.yaml")
    return suite, [execute_cell(c) for c in suite.cells()]


def digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_results_round_trip(tmp_path, results):
    suite, res = results
    db = tmp_path / "r.sqlite"
    with Store(db) as store:
        store.record_suite(suite.describe())
        for r in res:
            store.put(r, git_revision="abc", backend="inline")
    with Store(db, readonly=True) as store:
        rows = store.rows("toy")
        assert store.suites()["toy"]["metrics"] == {
            "tests.sim.bench_tasks_fixture:TOY": ["err", "score", "seconds"]}
        assert store.status("toy") == {r.cell.key: r.status for r in res}
    assert len(rows) == len(res) == 8
    by_key = {r["cell_key"]: r for r in rows}
    for r in res:
        row = by_key[r.cell.key]
        assert row["status"] == r.status and row["algorithm"] == r.cell.algorithm
        assert row["params"] == json.loads(json.dumps(r.cell.params()))
        assert row["metrics"] == r.metrics
        assert row["git_revision"] == "abc" and row["backend"] == "inline"
        assert row["noise_scale"] == r.cell.noise.scale and row["seed"] == r.cell.seed
        assert row["versions"]["numpy"]
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 4 and all("RuntimeError: broken on seed" in r["error"] for r in failed)
    assert all("Traceback" in r["traceback"] for r in failed)
    # the long metrics table holds every metric of the successful cells
    con = sqlite3.connect(db)
    assert con.execute("SELECT count(*) FROM metrics").fetchone()[0] == 4 * 3
    assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    con.close()


def test_rewriting_a_cell_replaces_its_row(tmp_path, results):
    _, res = results
    db = tmp_path / "r.sqlite"
    with Store(db) as store:
        store.put(res[0])
        store.put(res[0])
        assert len(store.rows()) == 1
        n = store.conn.execute("SELECT count(*) FROM metrics").fetchone()[0]
        assert n == len(res[0].metrics)


def test_a_failed_write_leaves_no_row(tmp_path, results):
    _, res = results
    db = tmp_path / "r.sqlite"
    bad = CellResult(cell=res[0].cell, status="weird")  # violates the status CHECK
    with Store(db) as store:
        with pytest.raises(sqlite3.IntegrityError):
            store.put(bad)
        assert store.rows() == []
        assert store.conn.execute("SELECT count(*) FROM metrics").fetchone()[0] == 0


def test_readonly_store_refuses_writes_and_missing_files(tmp_path, results):
    _, res = results
    with pytest.raises(StoreError, match="no such results database"):
        Store(tmp_path / "none.sqlite", readonly=True)
    (tmp_path / "empty.sqlite").touch()
    with pytest.raises(StoreError, match="an empty file, not a results database"):
        Store(tmp_path / "empty.sqlite", readonly=True)
    db = tmp_path / "r.sqlite"
    Store(db).close()
    with Store(db, readonly=True) as store, pytest.raises(StoreError, match="read-only"):
        store.put(res[0])
    with pytest.raises(StoreError, match="is a directory"):
        Store(tmp_path)


def test_non_sqlite_file_is_refused_untouched(tmp_path):
    path = tmp_path / "notes.sqlite"
    path.write_text("my precious notes\n" * 100)
    before = digest(path)
    with pytest.raises(StoreError, match="not a scanbench results database \\(not an SQLite"):
        Store(path)
    assert digest(path) == before


def test_foreign_sqlite_database_is_refused_untouched(tmp_path):
    path = tmp_path / "other.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE accounts (name TEXT, balance REAL)")
    con.execute("INSERT INTO accounts VALUES ('a', 1.0)")
    con.commit()
    con.close()
    before = digest(path)
    with pytest.raises(StoreError, match="of another application \\(application_id 0x0\\)"):
        Store(path)
    assert digest(path) == before


def test_other_schema_version_is_refused(tmp_path):
    path = tmp_path / "r.sqlite"
    Store(path).close()
    con = sqlite3.connect(path)
    con.execute("PRAGMA user_version = 99")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="schema version 99; this scanbench reads version 1"):
        Store(path)


def test_corrupt_database_is_refused_untouched(tmp_path, results):
    suite, res = results
    path = tmp_path / "r.sqlite"
    with Store(path) as store:
        store.record_suite(suite.describe())
        for r in res:
            store.put(r)
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) > 3 * page
    data[page + 16: 2 * page] = b"\xa5" * (page - 16)  # garble the second page
    path.write_bytes(bytes(data))
    before = digest(path)
    with pytest.raises(StoreError, match="corrupt"):
        Store(path)
    assert digest(path) == before


def test_metrics_json_has_no_infinities():
    enc = encode_metrics({"a": math.inf, "b": math.nan, "c": 2.0})
    assert json.dumps(enc, allow_nan=False) == '{"a": "inf", "b": null, "c": 2.0}'
    dec = decode_metrics(enc)
    assert dec["a"] == math.inf and math.isnan(dec["b"]) and dec["c"] == 2.0


def test_exports(tmp_path, results):
    _, res = results
    db = tmp_path / "r.sqlite"
    with Store(db) as store:
        for r in res:
            store.put(r)
        rows = store.rows()
    out = export_rows(rows, tmp_path / "r.csv")
    table = list(csv.DictReader(out.open()))
    assert len(table) == 8 and {"suite", "cell_key", "err", "score", "seconds"} <= set(table[0])
    ok = [t for t in table if t["status"] == "ok"]
    assert all(float(t["score"]) == pytest.approx(1 - float(t["err"])) for t in ok)

    data = json.loads(export_rows(rows, tmp_path / "r.json").read_text())
    assert data["format"] == EXPORT_FORMAT and len(data["rows"]) == 8
    assert "traceback" not in data["rows"][0]

    pq = pytest.importorskip("pyarrow.parquet")
    t = pq.read_table(export_rows(rows, tmp_path / "r.parquet"))
    assert t.num_rows == 8 and "err" in t.column_names

    with pytest.raises(StoreError, match="cannot tell the export format"):
        export_rows(rows, tmp_path / "r.xlsx")


def test_parquet_without_pyarrow_is_a_clear_error(tmp_path, monkeypatch, results):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(StoreError, match="Parquet export needs pyarrow"):
        export_rows([], tmp_path / "r.parquet")
    assert not (tmp_path / "r.parquet").exists()
