"""The table of a study (``navreach sweep -o``): Parquet (through pyarrow) or CSV.

One row per scenario, in the order of the study, with typed columns (see
:func:`navreach.sweep.row_columns`).  A table is always written whole to a temporary file
and renamed over the old one (:func:`navreach.files.atomic_output`): appending a batch of
rows is replacing the table by one with more rows, so the file on disk is a complete table
at every moment, whatever stops the run.  A Parquet table records ``navreach-type:
sweep`` and the navreach version in its schema metadata; a CSV table is recognized by its
header.  Floats are written in CSV with ``repr``, so that a CSV table reads back bit for
bit, as a Parquet one does.  pyarrow is needed for Parquet only.
"""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import FormatError, NavreachError
from .files import atomic_output

__all__ = ["TABLE_FORMATS", "FLUSH_SECONDS", "BatchWriter", "table_format", "read_table", "read_sweep_table", "write_table"]

#: Table formats by suffix.
TABLE_FORMATS = {".parquet": "parquet", ".csv": "csv"}

#: The least time between two writes of the table during a run (the table is rewritten
#: whole; the interval also grows to ten times the last write, so that writing never
#: takes more than a tenth of a long study's time).
FLUSH_SECONDS = 2.0

_TYPE = "sweep"


def table_format(path: str | os.PathLike[str]) -> str:
    """``"parquet"`` or ``"csv"`` by the suffix of *path*.

    >>> table_format("study.parquet"), table_format("study.CSV")
    ('parquet', 'csv')
    """
    suffix = Path(path).suffix.lower()
    if suffix not in TABLE_FORMATS:
        given = f"suffix {suffix!r}" if suffix else "no suffix"
        raise NavreachError(f"{path}: cannot tell the table format ({given}); name it .parquet or .csv")
    return TABLE_FORMATS[suffix]


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise NavreachError("Parquet tables need pyarrow (pip install 'navreach[cluster]'); or name the table .csv") from None
    return pa, pq


def write_table(path: str | os.PathLike[str], columns: Sequence[tuple[str, str]], rows: Sequence[Mapping[str, Any]]) -> None:
    """Write *rows* (mappings of column name to value or None) as the table *path*,
    atomically; also after an interrupt, so that a stopped run keeps its finished rows."""
    fmt = table_format(path)
    with atomic_output(path, complete_after_interrupt=True) as tmp:
        if fmt == "parquet":
            _write_parquet(tmp, columns, rows)
        else:
            _write_csv(tmp, columns, rows)


def _write_parquet(tmp: Path, columns: Sequence[tuple[str, str]], rows: Sequence[Mapping[str, Any]]) -> None:
    from ._version import __version__

    pa, pq = _pyarrow()
    kinds = {"int": pa.int64(), "float": pa.float64(), "str": pa.string(), "bool": pa.bool_()}
    schema = pa.schema([(name, kinds[kind]) for name, kind in columns], metadata={"navreach-type": _TYPE, "navreach-version": __version__})
    data = {name: [row.get(name) for row in rows] for name, _ in columns}
    pq.write_table(pa.Table.from_pydict(data, schema=schema), str(tmp))


def _write_csv(tmp: Path, columns: Sequence[tuple[str, str]], rows: Sequence[Mapping[str, Any]]) -> None:
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow([name for name, _ in columns])
        for row in rows:
            out.writerow([_cell(row.get(name)) for name, _ in columns])


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_table(path: str | os.PathLike[str], columns: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
    """The rows of the table *path*, which must have exactly *columns*.

    Raises
    ------
    FormatError
        When *path* is not a navreach sweep table, is damaged, or has other columns (a
        table of another study): one line naming the file.
    """
    names, rows = read_sweep_table(path)
    expected = [name for name, _ in columns]
    if names != expected:
        missing = [n for n in expected if n not in names]
        extra = [n for n in names if n not in expected]
        differ = f"missing {', '.join(missing[:3])}" if missing else (f"extra {', '.join(extra[:3])}" if extra else "in another order")
        raise FormatError(f"{path}: a table of another study (its columns differ: {differ}); give another -o or remove it")
    if _is_csv(path):
        kinds = dict(columns)
        return [{name: _parse(path, i + 2, name, kinds[name], value) for name, value in row.items()} for i, row in enumerate(rows)]
    return rows


def _is_csv(path: str | os.PathLike[str]) -> bool:
    return table_format(path) == "csv"


def read_sweep_table(path: str | os.PathLike[str]) -> tuple[list[str], list[dict[str, Any]]]:
    """The column names and rows of a sweep table (CSV cells as text).

    Raises
    ------
    FormatError
        When the file cannot be read or is not a navreach sweep table.
    """
    fmt = table_format(path)
    if not Path(path).is_file():
        raise FormatError(f"{path}: cannot read: no such file")
    if fmt == "parquet":
        pa, pq = _pyarrow()
        try:
            table = pq.read_table(str(path))
        except (OSError, pa.ArrowException) as exc:
            raise FormatError(f"{path}: not a Parquet table: {' '.join(str(exc).split())[:200]}") from None
        meta = table.schema.metadata or {}
        if meta.get(b"navreach-type") != _TYPE.encode():
            raise FormatError(f"{path}: not a navreach sweep table (no navreach-type: sweep in its metadata)")
        return list(table.column_names), table.to_pylist()
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None or header[:1] != ["row"] or "status" not in header or "key" not in header:
                raise FormatError(f"{path}: not a navreach sweep table (its header does not start with row and has no status and key)")
            rows = []
            for lineno, cells in enumerate(reader, start=2):
                if len(cells) != len(header):
                    raise FormatError(f"{path}: line {lineno}: {len(cells)} cells, the header has {len(header)}")
                rows.append(dict(zip(header, cells)))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise FormatError(f"{path}: cannot read the table: {exc}") from None
    return header, rows


def _parse(path: Any, lineno: int, name: str, kind: str, text: Any) -> Any:
    if not isinstance(text, str) or text == "":
        return None if text == "" else text
    try:
        if kind == "int":
            return int(text)
        if kind == "float":
            value = float(text)
            if math.isnan(value):
                raise ValueError
            return value
        if kind == "bool":
            return {"true": True, "false": False}[text]
    except (ValueError, KeyError):
        raise FormatError(f"{path}: line {lineno}: column {name}: not a {kind}: {text[:40]!r}") from None
    return text


class BatchWriter:
    """Writes the table of a running study now and then (at most every *flush_seconds*,
    default :data:`FLUSH_SECONDS`; 0 writes after every row) and once at the end."""

    def __init__(self, path: Path, fmt: str, columns: Sequence[tuple[str, str]], flush_seconds: float | None = None) -> None:
        self.path = path
        self.fmt = fmt
        self.columns = list(columns)
        self.interval = FLUSH_SECONDS if flush_seconds is None else flush_seconds
        self.last = time.perf_counter()
        self.cost = 0.0
        self.written = -1
        self.batches = 0

    def add(self, done: Mapping[int, Mapping[str, Any]]) -> None:
        """Note that rows were added; write if the interval has passed."""
        if time.perf_counter() - self.last >= max(self.interval, 10 * self.cost if self.interval else 0.0):
            self.flush(done)

    def flush(self, done: Mapping[int, Mapping[str, Any]]) -> None:
        """Write every row of *done*, in row order, unless the table already holds them."""
        if len(done) == self.written:
            return
        t0 = time.perf_counter()
        write_table(self.path, self.columns, [done[i] for i in sorted(done)])
        self.last = time.perf_counter()
        self.cost = self.last - t0
        self.written = len(done)
        self.batches += 1
