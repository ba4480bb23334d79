"""A campaign's folder: what it is (``campaign.json``), the points it runs (``plan.parquet``)
and the rows of the runs that finished (``rows/part-*.parquet``, docs/sweep.md, "Results that survive faults").

Rows are appended in small batches, each written to a temporary file in ``rows/`` and
renamed into place, so a killed campaign leaves only whole files: every row on disk is a
finished run, and ``--resume`` runs the plan's other points."""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

CAMPAIGN = "campaign.json"
PLAN = "plan.parquet"
ROWS = "rows"
FORMAT = 1


def write_bytes_atomically(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _table_bytes(table) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def has_campaign(directory) -> bool:
    return (Path(directory) / CAMPAIGN).is_file()


def create(directory, campaign: dict, plan: dict) -> None:
    """Write campaign.json and plan.parquet (each atomically) into a new or empty folder."""
    import pyarrow as pa

    d = Path(directory)
    (d / ROWS).mkdir(parents=True, exist_ok=True)
    columns = {"run": list(range(plan["count"])), **plan["columns"], "seed": plan["seed"]}
    write_bytes_atomically(d / PLAN, _table_bytes(pa.table(columns)))
    text = json.dumps({"format": FORMAT, **campaign}, indent=2, sort_keys=True) + "\n"
    write_bytes_atomically(d / CAMPAIGN, text.encode())


def read_campaign(directory) -> dict:
    return json.loads((Path(directory) / CAMPAIGN).read_text())


def read_plan(directory) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(Path(directory) / PLAN).to_pylist()


def row_files(directory) -> list[Path]:
    return sorted((Path(directory) / ROWS).glob("part-*.parquet"))


def read_rows(directory):
    """Every finished row as one pyarrow Table (the union of the files' columns; a column
    missing from a file is null there), sorted by run; the first row of a run wins."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    tables = [pq.read_table(p) for p in row_files(directory)]
    if not tables:
        return pa.table({"run": pa.array([], pa.int64())})
    table = pa.concat_tables(tables, promote_options="permissive")
    table = table.take(pc.sort_indices(table, [("run", "ascending")]))
    runs = table.column("run").to_pylist()
    keep = [i for i, r in enumerate(runs) if i == 0 or runs[i - 1] != r]
    return table.take(pa.array(keep, pa.int64())) if len(keep) < len(runs) else table


def finished_runs(directory) -> set[int]:
    import pyarrow.parquet as pq

    done: set[int] = set()
    for p in row_files(directory):
        done.update(pq.read_table(p, columns=["run"]).column("run").to_pylist())
    return done


class RowWriter:
    """Collects finished rows; ``add`` writes a batch file when ``batch`` rows are waiting
    or ``seconds`` have passed since the last write; ``close`` writes the rest."""

    def __init__(self, directory, batch: int = 16, seconds: float = 2.0):
        self.dir = Path(directory) / ROWS
        self.dir.mkdir(parents=True, exist_ok=True)
        self.batch, self.seconds = batch, seconds
        self.pending: list[dict] = []
        self.last = time.monotonic()
        self.written = 0

    def add(self, row: dict) -> None:
        self.pending.append(row)
        if len(self.pending) >= self.batch or time.monotonic() - self.last >= self.seconds:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if not self.pending:
            return
        rows, self.pending = self.pending, []
        first = min(r["run"] for r in rows)
        # the name says which runs it holds first; the time and pid keep names unique across resumes
        name = f"part-{first:08d}-{time.time_ns():x}-{os.getpid()}.parquet"
        write_bytes_atomically(self.dir / name, _table_bytes(pa.Table.from_pylist(_uniform(rows))))
        self.written += len(rows)
        self.last = time.monotonic()

    def close(self) -> None:
        self.flush()


def _uniform(rows: list[dict]) -> list[dict]:
    """Every row with every key (None where a run has no such metric: a failed run's
    missing summary); int columns that also hold floats become floats."""
    keys: dict = {}
    for r in rows:
        for k in r:
            keys.setdefault(k, None)
    floats = {k for k in keys if any(isinstance(r.get(k), float) for r in rows)}
    out = []
    for r in rows:
        row = {}
        for k in keys:
            v = r.get(k)
            row[k] = float(v) if (k in floats and isinstance(v, int) and not isinstance(v, bool)) else v
        out.append(row)
    return out


__all__ = ["create", "read_campaign", "read_plan", "read_rows", "finished_runs", "row_files", "RowWriter",
           "has_campaign", "CAMPAIGN", "PLAN", "ROWS"]
