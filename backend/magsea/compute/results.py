"""Sweep rows in a columnar file (Parquet, pyarrow): written chunk by chunk, read a page
or a batch at a time, so neither side holds a large sweep in memory.

One row group per written chunk (a few thousand rows); a page is read from the row
groups it spans only. The file appears under its name once complete: it is written as
``<name>.part`` and renamed by :meth:`ParquetRowWriter.close`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from magsea.core.sweep import SweepSpec, SweepTally, column_types

_TYPES = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "str": pa.string()}


def sweep_schema(spec: SweepSpec) -> pa.Schema:
    """The Arrow schema of a sweep's rows (columns in row order, every one nullable)."""
    return pa.schema([(name, _TYPES[kind]) for name, kind in column_types(spec).items()])


class ParquetRowWriter:
    """Writes a sweep's rows to ``path``, one row group per :meth:`write`.

    Use as a context manager: leaving the block normally renames the finished file into
    place, an exception removes the partial one.
    """

    def __init__(self, path: str | os.PathLike[str], spec: SweepSpec) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._part = self.path.with_name(self.path.name + ".part")
        self._schema = sweep_schema(spec)
        self._writer: pq.ParquetWriter | None = pq.ParquetWriter(
            self._part, self._schema, compression="zstd"
        )
        self.tally = SweepTally()

    def write(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Append a chunk of rows (dicts with the schema's columns)."""
        if not rows:
            return
        assert self._writer is not None, "the writer is closed"
        self._writer.write_table(pa.Table.from_pylist(list(rows), schema=self._schema))
        self.tally.add(rows)

    def close(self) -> SweepTally:
        """Finish the file and move it into place; returns what was written."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            os.replace(self._part, self.path)
        return self.tally

    def abort(self) -> None:
        """Drop the partial file."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        self._part.unlink(missing_ok=True)

    def __enter__(self) -> ParquetRowWriter:
        return self

    def __exit__(self, exc_type: object, *_: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_rows(
    path: str | os.PathLike[str], spec: SweepSpec, chunks: Iterator[Sequence[Mapping[str, Any]]]
) -> SweepTally:
    """Write every chunk of rows to a Parquet file at ``path``; returns the tally."""
    with ParquetRowWriter(path, spec) as writer:
        for rows in chunks:
            writer.write(rows)
    return writer.tally


def count_rows(path: str | os.PathLike[str]) -> int:
    """Number of rows in the file (from its footer)."""
    return int(pq.ParquetFile(path).metadata.num_rows)


def read_rows(path: str | os.PathLike[str], *, offset: int, limit: int) -> list[dict[str, Any]]:
    """Rows ``offset`` to ``offset + limit`` (fewer at the end), reading only the row
    groups they lie in."""
    file = pq.ParquetFile(path)
    meta = file.metadata
    groups, skip, start = [], 0, 0
    for g in range(meta.num_row_groups):
        n = meta.row_group(g).num_rows
        if start + n > offset and start < offset + limit:
            if not groups:
                skip = offset - start
            groups.append(g)
        start += n
    if not groups:
        return []
    table = file.read_row_groups(groups)
    return table.slice(skip, limit).to_pylist()  # type: ignore[no-any-return]


def iter_rows(
    path: str | os.PathLike[str], *, batch_size: int = 4096
) -> Iterator[list[dict[str, Any]]]:
    """Every row of the file in order, ``batch_size`` at a time."""
    file = pq.ParquetFile(path)
    for batch in file.iter_batches(batch_size=batch_size):
        yield batch.to_pylist()


__all__ = (
    "ParquetRowWriter", "count_rows", "iter_rows", "read_rows", "sweep_schema", "write_rows",
)  # fmt: skip
