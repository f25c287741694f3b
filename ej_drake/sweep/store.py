"""A sweep's output folder: manifest, the rows as they arrive, the tables.

``DIR/manifest.json`` records which sweep the folder belongs to (the sweep's
content hash: its file, its base scenario file, the ej-drake version and the
size); a different sweep in the same folder is refused, never mixed in.
``DIR/rows.jsonl`` gets one JSON line per finished point, flushed as it arrives,
so an interrupted sweep loses only the points that were running; a resumed sweep
reads it and skips those points (a last line cut short by a kill or a full disk is
dropped; any other line that is not a row is refused, naming the line).
``DIR/table.parquet`` (pyarrow) and ``DIR/table.csv`` hold every row, in expansion
order, one column per axis value, metric and field of
:func:`ej_drake.sweep.run.run_point`; they and the manifest are written whole or
not at all (a temporary file renamed over the old one).
"""

import datetime
import json
import math
import os
from pathlib import Path
from typing import Dict, List

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

import ej_drake
from ej_drake.errors import OutputError
from ej_drake.outputs import atomic_path, atomic_write_text, signals_deferred

MANIFEST, ROWS, PARQUET, CSV = "manifest.json", "rows.jsonl", "table.parquet", "table.csv"


class SweepFolderError(OutputError):
    """The output folder belongs to a different sweep (or is unreadable): bad input
    (exit code 2), as an --out that cannot be written."""


class ResultStore:
    """The output folder of one sweep (module docstring)."""

    def __init__(self, out: Path, loaded):
        self.out = Path(out)
        self.loaded = loaded
        self.out.mkdir(parents=True, exist_ok=True)
        self._check_manifest()
        self.rows: Dict[str, dict] = self._read_rows()

    def _check_manifest(self) -> None:
        path = self.out / MANIFEST
        ld = self.loaded
        if path.is_file():
            try:
                m = json.loads(path.read_text())
            except json.JSONDecodeError as err:
                raise SweepFolderError(f"{path}: unreadable manifest ({err})") from None
            if m.get("hash") != ld.hash:
                raise SweepFolderError(
                    f"{self.out} holds results of a different sweep ({m.get('sweep')}, "
                    f"{m.get('size')} size, ej-drake {m.get('ej_drake')}, hash "
                    f"{str(m.get('hash'))[:12]}); this sweep ({ld.path.name}, "
                    f"{'full' if ld.full else 'default'} size) has hash {ld.hash[:12]}: the "
                    "sweep file, its base scenario, the size or the version changed. Use "
                    "another --out, or delete the folder to start over"
                )
            return
        if (self.out / ROWS).exists():
            raise SweepFolderError(
                f"{self.out} has {ROWS} but no {MANIFEST}; not resuming "
                "rows of an unknown sweep (use another --out)"
            )
        atomic_write_text(
            path,
            json.dumps(
                {
                    "sweep": str(ld.path),
                    "base": str(ld.base_path),
                    "hash": ld.hash,
                    "size": "full" if ld.full else "default",
                    "ej_drake": ej_drake.__version__,
                    "points": len(ld.points()),
                    "created": datetime.datetime.now().isoformat(timespec="seconds"),
                },
                indent=2,
            ),
        )

    def _read_rows(self) -> Dict[str, dict]:
        path = self.out / ROWS
        rows: Dict[str, dict] = {}
        if not path.is_file():
            return rows
        data = path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):  # a line cut by an interruption: drop it before appending
            with open(path, "r+b") as f:
                f.truncate(end)
        for k, line in enumerate(data[:end].decode(errors="replace").splitlines()):
            if line.strip():
                try:
                    row = json.loads(line)
                    rows[row["point_id"]] = row
                except (ValueError, TypeError, KeyError) as err:
                    raise SweepFolderError(
                        f"{path}: line {k + 1} is not a row of a finished point "
                        f"({type(err).__name__}: {err}); not resuming from it (delete the "
                        "line, or the folder to start over)"
                    ) from None
        return rows

    def append(self, row: dict) -> None:
        """Record one finished point (flushed to disk before returning). A stop
        signal waits until both the file and ``rows`` have it: an interruption between
        the two left a point on disk that the FAILED marker's count (from ``rows``)
        missed (seen under load in tests/test_interrupts.py)."""
        line = json.dumps(row) + "\n"
        with signals_deferred():
            with open(self.out / ROWS, "a") as f:
                f.write(line)
                f.flush()
                os.fsync(f.fileno())
            self.rows[row["point_id"]] = row

    def write_tables(
        self, points, metric_columns: List[str], metric_kinds: Dict[str, str], folder=None
    ):
        """Write table.parquet and table.csv (into ``folder``, by default the output
        folder; each file whole or not at all) with the rows of ``points`` that are
        done, in expansion order; returns the pyarrow Table."""
        axes = [a.path for a in self.loaded.spec.axes]
        rows = [self.rows[p.id] for p in points if p.id in self.rows]
        cols = {"point_id": pa.string(), "index": pa.int64(), "case": pa.string()}
        cols.update({a: pa.float64() for a in axes})
        cols.update(
            {m: pa.bool_() if metric_kinds[m] == "bool" else pa.float64() for m in metric_columns}
        )
        cols.update(
            {
                "status": pa.string(),
                "error": pa.string(),
                "sim_time": pa.float64(),
                "wall_time": pa.float64(),
                "worker": pa.string(),
            }
        )
        data = {}
        for name, typ in cols.items():
            values = [r.get(name) for r in rows]
            if typ == pa.float64():
                values = [math.nan if v is None else float(v) for v in values]
            data[name] = pa.array(values, type=typ)
        table = pa.table(data)
        folder = self.out if folder is None else Path(folder)
        with atomic_path(folder / PARQUET) as tmp:
            pq.write_table(table, tmp)
        with atomic_path(folder / CSV) as tmp:
            pacsv.write_csv(table, tmp)
        return table


def read_table(out: Path) -> pa.Table:
    """The Parquet table of a sweep folder."""
    return pq.read_table(Path(out) / PARQUET)
