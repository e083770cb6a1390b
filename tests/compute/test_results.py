"""Parquet rows: one row group per chunk, pages read across row groups, missing values
(NaN metrics, None counts) and every column kind kept."""

from __future__ import annotations

import json
import math

import pyarrow.parquet as pq
import pytest

from magsea.compute.results import ParquetRowWriter, count_rows, iter_rows, read_rows, write_rows
from magsea.core.presets import get_preset
from magsea.core.sweep import SweepSpec, iter_sweep, iter_values, run_sweep

SPEC = SweepSpec(
    base=get_preset("okken2021-prototype"),
    grid={"n_arms": [2, 3, 9], "free_travel_rad": iter_values(0.05, 0.3, 7)},
)


def _json(rows):
    return json.dumps(rows)  # NaN spelled alike on both sides


def test_pages_across_row_groups_equal_the_rows(tmp_path):
    path = tmp_path / "r.parquet"
    tally = write_rows(path, SPEC, iter_sweep(SPEC, chunk_size=5))
    rows = run_sweep(SPEC).rows
    assert tally.rows == count_rows(path) == len(rows) == 21
    assert pq.ParquetFile(path).metadata.num_row_groups == 5
    assert tally.feasible == sum(r["feasible"] for r in rows)
    for offset, limit in [(0, 21), (3, 4), (4, 2), (9, 100), (20, 1), (21, 5)]:
        assert _json(read_rows(path, offset=offset, limit=limit)) == _json(
            rows[offset : offset + limit]
        )
    assert _json([r for batch in iter_rows(path, batch_size=8) for r in batch]) == _json(rows)
    infeasible = next(r for r in read_rows(path, offset=0, limit=21) if not r["feasible"])
    assert infeasible["magnet_count"] is None and math.isnan(infeasible["torque_range_nm"])
    assert infeasible["reason"]


def test_a_failed_write_leaves_no_file(tmp_path):
    path = tmp_path / "r.parquet"
    with pytest.raises(RuntimeError), ParquetRowWriter(path, SPEC) as writer:
        writer.write(run_sweep(SPEC).rows[:3])
        raise RuntimeError("the sweep failed")
    assert list(tmp_path.iterdir()) == []
