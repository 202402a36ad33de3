"""`DIR/campaign.sqlite`: one row per finished run, written as each run ends (DESIGN.md contract).

Table `runs` holds the contract's columns (`seed`, `params_json`, `exit_code`, `success`, `abort_kind`,
`aborted_reason`, `summary_json`, `wall_s`) plus where and when the run flew. Each row is its own
transaction in WAL mode, so a campaign killed at any moment keeps every run that finished and a
reader (the report, `sqlite3`) never blocks the writer. Table `campaign` holds what the runs were drawn
from (mission file and text, specs, seed) so `--resume` refuses to mix two different campaigns.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Any

from gcs.campaign.runner import RunResult

__all__ = ["CampaignStore", "StoredRun"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    seed INTEGER PRIMARY KEY,
    run_index INTEGER NOT NULL,
    params_json TEXT NOT NULL,
    exit_code INTEGER NOT NULL,
    success INTEGER NOT NULL,
    abort_kind TEXT,
    aborted_reason TEXT,
    summary_json TEXT,
    wall_s REAL NOT NULL,
    run_dir TEXT NOT NULL,
    host TEXT NOT NULL,
    finished_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS campaign (key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""

StoredRun = dict[str, Any]


class CampaignStore:
    """The campaign database (one connection, used by the driver thread only)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(path, isolation_level=None)  # autocommit; explicit BEGIN per row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)

    def close(self) -> None:
        self._db.close()

    # ------------------------------------------------------------------------------- campaign identity
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM campaign")}

    def set_meta(self, meta: dict[str, Any]) -> None:
        with self._tx():
            for k, v in meta.items():
                self._db.execute("INSERT OR REPLACE INTO campaign VALUES (?, ?)", (k, json.dumps(v)))

    # ------------------------------------------------------------------------------- runs
    def add(self, r: RunResult) -> None:
        row = (r.seed, r.index, json.dumps(r.params), r.exit_code, int(r.success), r.abort_kind,
               r.aborted_reason, json.dumps(r.summary) if r.summary is not None else None, r.wall_s,
               r.run_dir, r.host, time.time())
        with self._tx():
            self._db.execute("INSERT OR REPLACE INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", row)

    def finished_seeds(self) -> set[int]:
        return {int(s) for (s,) in self._db.execute("SELECT seed FROM runs")}

    def runs(self) -> list[StoredRun]:
        cur = self._db.execute("SELECT * FROM runs ORDER BY run_index")
        cols = [c[0] for c in cur.description]
        out = []
        for values in cur:
            row = dict(zip(cols, values, strict=True))
            row["params"] = json.loads(row["params_json"])
            row["summary"] = json.loads(row["summary_json"]) if row["summary_json"] else None
            out.append(row)
        return out

    def _tx(self) -> _Tx:
        return _Tx(self._db)


class _Tx:
    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def __enter__(self) -> None:
        self.db.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: object, *_: object) -> None:
        self.db.execute("ROLLBACK" if exc_type else "COMMIT")
