"""The results database of the benchmark runner (SQLite), and exports to CSV, Parquet, JSON.

One row per cell in table ``cells``: the suite, the cell key, the indexed parameter columns
(task, algorithm, world, sensor, noise level and scale, crowd, seed, duration), all parameters
as JSON (``params``), every metric as JSON (``metrics``; also one row per metric in table
``metrics`` for SQL), status (``ok`` or ``failed``) with error and traceback, wall and CPU
seconds, start and end times, the versions of the worker's packages, the git revision of the
runner's checkout (when it has one), the host and the backend. Table ``suites`` keeps each
suite's definition (its metrics and gates, for reports).

Each cell is written in its own transaction, so a run that is killed loses nothing already
written and leaves no half-written row; re-running a suite skips the cells already done.

A database is identified by SQLite's ``application_id`` and a schema version in its header
(``PRAGMA user_version``) and table ``meta``. A file that is not SQLite, belongs to another
application, has another schema version or fails SQLite's integrity check is refused with a
message, and never written to.

JSON has no infinities: in ``metrics`` JSON and in exports, ``nan`` is ``null`` and
``+-inf`` is the string ``"inf"`` / ``"-inf"``.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import os
import sqlite3
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from sim.bench_cell import canonical_json
from sim.bench_tasks import RESERVED_COLUMNS
from sim.errors import ScanbenchError

__all__ = ["APPLICATION_ID", "EXPORT_FORMAT", "SCHEMA_VERSION", "Store", "StoreError",
           "decode_metrics", "encode_metrics", "export_rows"]

#: ``PRAGMA application_id`` of a scanbench results database ("SBRS").
APPLICATION_ID = 0x53425253
#: Version of the table layout.
SCHEMA_VERSION = 1
#: ``format`` of a JSON export.
EXPORT_FORMAT = "scanbench-bench-results/1"

_SQLITE_MAGIC = b"SQLite format 3\x00"
_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE suites (name TEXT PRIMARY KEY, definition TEXT NOT NULL, updated TEXT NOT NULL);
CREATE TABLE cells (
    suite TEXT NOT NULL,
    cell_key TEXT NOT NULL,
    task TEXT NOT NULL,
    algorithm TEXT NOT NULL,
    world TEXT NOT NULL,
    sensor TEXT NOT NULL,
    noise TEXT NOT NULL,
    noise_scale REAL NOT NULL,
    crowd INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    duration REAL NOT NULL,
    params TEXT NOT NULL,
    metrics TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    error TEXT,
    traceback TEXT,
    wall_time REAL,
    cpu_time REAL,
    started TEXT,
    finished TEXT,
    versions TEXT NOT NULL,
    git_revision TEXT,
    host TEXT,
    backend TEXT,
    PRIMARY KEY (suite, cell_key)
);
CREATE INDEX cells_by_algorithm ON cells (suite, task, algorithm);
CREATE INDEX cells_by_world ON cells (suite, world, noise);
CREATE INDEX cells_by_status ON cells (suite, status);
CREATE TABLE metrics (
    suite TEXT NOT NULL,
    cell_key TEXT NOT NULL,
    metric TEXT NOT NULL,
    value REAL,
    PRIMARY KEY (suite, cell_key, metric)
);
"""
_COLUMNS = ("suite", "cell_key", "task", "algorithm", "world", "sensor", "noise",
            "noise_scale", "crowd", "seed", "duration", "params", "metrics", "status", "error",
            "traceback", "wall_time", "cpu_time", "started", "finished", "versions",
            "git_revision", "host", "backend")
#: The scalar columns of an export, in order (then one column per metric).
EXPORT_COLUMNS = tuple(c for c in RESERVED_COLUMNS if c in _COLUMNS)


class StoreError(ScanbenchError, ValueError):
    """The results database is missing, foreign, of another version or corrupt."""


def encode_metrics(metrics: dict[str, float]) -> dict[str, Any]:
    """Metrics as strict JSON values (``nan`` -> None, ``inf`` -> ``"inf"``).

    Examples
    --------
    >>> encode_metrics({"a": 1.5, "b": float("nan"), "c": float("-inf")})
    {'a': 1.5, 'b': None, 'c': '-inf'}
    """
    out = {}
    for k, v in metrics.items():
        v = float(v)
        out[k] = None if math.isnan(v) else (("inf" if v > 0 else "-inf") if math.isinf(v)
                                               else v)
    return out


def decode_metrics(values: dict[str, Any]) -> dict[str, float]:
    """The inverse of `encode_metrics`."""
    return {k: math.nan if v is None else float(v) for k, v in values.items()}


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class Store:
    """A results database, opened (and created when new) with its checks.

    Parameters
    ----------
    path : str or Path
        The SQLite file.
    readonly : bool
        Open for reading only; the file must exist.

    Raises
    ------
    StoreError
        When the file is not a scanbench results database (see the module docstring).
    """

    def __init__(self, path: str | os.PathLike, *, readonly: bool = False) -> None:
        self.path = Path(path)
        self.readonly = readonly
        if self.path.is_dir():
            raise StoreError(f"{self.path}: is a directory, not a results database")
        new = not self.path.exists() or self.path.stat().st_size == 0
        if new and readonly:
            if self.path.exists():
                raise StoreError(f"{self.path}: an empty file, not a results database")
            raise StoreError(f"{self.path}: no such results database")
        if not new:
            self._check_magic()
        try:
            if readonly:
                uri = self.path.resolve().as_uri() + "?mode=ro"
                self.conn = sqlite3.connect(uri, uri=True, timeout=30.0,
                                            isolation_level=None)
            else:
                self.conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: cannot open the database ({exc})") from None
        try:
            if new:
                self._create()
            else:
                self._check()
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            raise StoreError(f"{self.path}: corrupt or unreadable database ({exc}); "
                             "refusing to use it") from None
        except StoreError:
            self.conn.close()
            raise

    # -- opening ----------------------------------------------------------------------------

    def _check_magic(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                head = fh.read(len(_SQLITE_MAGIC))
        except OSError as exc:
            raise StoreError(f"{self.path}: cannot read ({exc})") from None
        if head != _SQLITE_MAGIC:
            raise StoreError(f"{self.path}: not a scanbench results database (not an SQLite "
                             "file); refusing to touch it")

    def _create(self) -> None:
        c = self.conn
        c.execute("BEGIN IMMEDIATE")
        try:
            c.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            c.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    c.execute(statement)
            from sim.recording import versions

            c.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("application", "scanbench-bench"), ("schema_version", str(SCHEMA_VERSION)),
                ("created", _now()), ("scanbench", str(versions().get("scanbench"))),
            ])
            c.execute("COMMIT")
        except BaseException:
            c.execute("ROLLBACK")
            raise

    def _check(self) -> None:
        c = self.conn
        app = c.execute("PRAGMA application_id").fetchone()[0]
        if app != APPLICATION_ID:
            raise StoreError(f"{self.path}: an SQLite database of another application "
                             f"(application_id {app:#x}), not scanbench results; refusing to "
                             "touch it")
        version = c.execute("PRAGMA user_version").fetchone()[0]
        if version != SCHEMA_VERSION:
            raise StoreError(f"{self.path}: results database schema version {version}; this "
                             f"scanbench reads version {SCHEMA_VERSION}")
        check = [r[0] for r in c.execute("PRAGMA quick_check").fetchall()]
        if check != ["ok"]:
            raise StoreError(f"{self.path}: the database is corrupt ({'; '.join(check[:3])}); "
                             "refusing to use it")
        tables = {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        missing = {"meta", "suites", "cells", "metrics"} - tables
        if missing:
            raise StoreError(f"{self.path}: the results database lacks tables "
                             f"{sorted(missing)}; refusing to use it")

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writing ----------------------------------------------------------------------------

    def record_suite(self, definition: dict[str, Any]) -> None:
        """Store (or update) a suite's definition (`sim.bench_suite.Suite.describe`)."""
        self._write([("INSERT OR REPLACE INTO suites VALUES (?, ?, ?)",
                      (definition["name"], canonical_json(definition), _now()))])

    def put(self, result, *, git_revision: str | None = None, backend: str = "") -> None:
        """Write one cell's result (`sim.bench_worker.CellResult`) in one transaction."""
        cell = result.cell
        key = cell.key
        row = (
            cell.suite, key, cell.task, cell.algorithm, cell.world.label, cell.sensor,
            cell.noise.name, cell.noise.scale, cell.crowd, cell.seed, cell.duration,
            canonical_json(cell.params()), json.dumps(encode_metrics(result.metrics)),
            result.status, result.error, result.traceback, result.wall_time, result.cpu_time,
            result.started, result.finished, json.dumps(result.versions, sort_keys=True),
            git_revision, result.host, backend,
        )
        self._write([
            ("DELETE FROM metrics WHERE suite = ? AND cell_key = ?", (cell.suite, key)),
            (f"INSERT OR REPLACE INTO cells VALUES ({', '.join('?' * len(_COLUMNS))})", row),
            *(("INSERT INTO metrics VALUES (?, ?, ?, ?)", (cell.suite, key, m, float(v)))
              for m, v in result.metrics.items()),
        ])

    def _write(self, statements: Iterable[tuple[str, tuple]]) -> None:
        if self.readonly:
            raise StoreError(f"{self.path}: opened read-only")
        c = self.conn
        c.execute("BEGIN IMMEDIATE")
        try:
            for sql, args in statements:
                c.execute(sql, args)
            c.execute("COMMIT")
        except BaseException:
            c.execute("ROLLBACK")
            raise

    # -- reading ----------------------------------------------------------------------------

    def status(self, suite: str) -> dict[str, str]:
        """Cell key -> status of the cells of ``suite`` stored so far."""
        cur = self.conn.execute("SELECT cell_key, status FROM cells WHERE suite = ?", (suite,))
        return dict(cur.fetchall())

    def suites(self) -> dict[str, dict[str, Any]]:
        """Suite name -> its stored definition."""
        cur = self.conn.execute("SELECT name, definition FROM suites ORDER BY name")
        return {n: json.loads(d) for n, d in cur.fetchall()}

    def rows(self, suite: str | None = None) -> list[dict[str, Any]]:
        """The stored cells (of one suite, or all), parameters and metrics decoded."""
        sql = f"SELECT {', '.join(_COLUMNS)} FROM cells"
        args: tuple = ()
        if suite is not None:
            sql, args = sql + " WHERE suite = ?", (suite,)
        out = []
        for values in self.conn.execute(sql + " ORDER BY suite, task, cell_key", args):
            row = dict(zip(_COLUMNS, values, strict=True))
            row["params"] = json.loads(row["params"])
            row["metrics"] = decode_metrics(json.loads(row["metrics"]))
            row["versions"] = json.loads(row["versions"])
            out.append(row)
        return out


# -- exports ----------------------------------------------------------------------------------


_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".json": "json"}


def export_rows(rows: Sequence[dict[str, Any]], path: str | os.PathLike,
                fmt: str | None = None) -> Path:
    """Write result rows (`Store.rows`) as CSV, Parquet or JSON.

    CSV and Parquet have the scalar columns (`EXPORT_COLUMNS`) then one column per metric;
    JSON keeps every row whole (parameters, metrics, versions), as baselines read it. The
    file is written under a temporary name and renamed.

    Parameters
    ----------
    rows : sequence of dict
    path : str or Path
    fmt : {"csv", "parquet", "json"}, optional
        Default: from the suffix of ``path``.

    Raises
    ------
    StoreError
        For an unknown format, or Parquet without pyarrow.
    """
    path = Path(path)
    fmt = fmt or _FORMATS.get(path.suffix.lower())
    if fmt not in ("csv", "parquet", "json"):
        raise StoreError(f"{path}: cannot tell the export format; use a .csv, .parquet or "
                         ".json name, or give the format")
    metric_names = sorted({m for r in rows for m in r["metrics"]})
    tmp = path.with_name(path.name + ".part")
    if fmt == "json":
        data = {"format": EXPORT_FORMAT, "exported": _now(),
                "rows": [{k: v for k, v in r.items() if k != "traceback"}
                         | {"metrics": encode_metrics(r["metrics"])} for r in rows]}
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n",
                       encoding="utf-8")
    elif fmt == "csv":
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([*EXPORT_COLUMNS, *metric_names])
            for r in rows:
                w.writerow([*("" if r[c] is None else r[c] for c in EXPORT_COLUMNS),
                            *(r["metrics"].get(m, math.nan) for m in metric_names)])
    else:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise StoreError("Parquet export needs pyarrow (pip install pyarrow); export to "
                             ".csv or .json instead") from None
        cols = {c: [r[c] for r in rows] for c in EXPORT_COLUMNS}
        cols |= {m: [r["metrics"].get(m, math.nan) for r in rows] for m in metric_names}
        pq.write_table(pa.table(cols), tmp)
    tmp.replace(path)
    return path
