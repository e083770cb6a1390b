"""Repositories on a migrated database (SQLite file and PostgreSQL)."""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine, text
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from magsea.core.magnets import okken2021_force_curve
from magsea.core.requirements import THESIS_TABLE_2_2
from magsea.db import repo
from magsea.db.migrate import upgrade
from magsea.db.seed import seed_builtins
from magsea.db.session import make_session_factory, session_scope
from magsea.errors import ConflictError, NotFoundError

GAPS = [0.0, 0.001, 0.002, 0.004]
FORCES = [100.0, 80.0, 60.0, 30.0]


@pytest.fixture
def session(engine: Engine, migrations: Path) -> Iterator[Session]:
    upgrade(engine, migrations)
    factory = make_session_factory(engine)
    with session_scope(factory) as s:
        yield s


def _dataset(session: Session, name: str = "pair") -> int:
    return repo.create_magnet_dataset(
        session, name=name, source="points", gaps_m=GAPS, forces_n=FORCES
    ).id


def test_seed_adds_the_builtins_once(session: Session) -> None:
    assert seed_builtins(session) == 3
    assert seed_builtins(session) == 0
    names = [d.name for d in repo.list_magnet_datasets(session)]
    assert names == ["kj-30x12x12-n52", "okken2021-kj-scaled"]
    scaled = repo.get_magnet_dataset_by_name(session, name="okken2021-kj-scaled")
    assert scaled is not None
    assert scaled.scale == 0.5
    assert scaled.forces_n == okken2021_force_curve().forces_n.tolist()
    (reqs,) = repo.list_requirement_sets(session)
    assert reqs.builtin
    assert reqs.requirements == THESIS_TABLE_2_2.to_dict()


def test_dataset_round_trip_and_unique_name(session: Session) -> None:
    dataset_id = _dataset(session)
    got = repo.get_magnet_dataset(session, dataset_id=dataset_id)
    assert got.gaps_m == GAPS and got.forces_n == FORCES
    assert got.created_at.tzinfo is not None
    assert abs(got.created_at - dt.datetime.now(dt.UTC)) < dt.timedelta(minutes=1)
    with pytest.raises(ConflictError) as info:
        _dataset(session)
    assert info.value.field == "name"


def test_dataset_in_use_cannot_be_deleted(session: Session) -> None:
    dataset_id = _dataset(session)
    design = repo.create_design(
        session, name="d", design={"n_arms": 3}, magnet_dataset_id=dataset_id
    )
    with pytest.raises(ConflictError) as info:
        repo.delete_magnet_dataset(session, dataset_id=dataset_id)
    assert info.value.details == {"designs": 1}
    repo.delete_design(session, design_id=design.id)
    repo.delete_magnet_dataset(session, dataset_id=dataset_id)
    with pytest.raises(NotFoundError):
        repo.get_magnet_dataset(session, dataset_id=dataset_id)


def test_the_database_itself_refuses_deleting_a_used_dataset(session: Session) -> None:
    dataset_id = _dataset(session)
    repo.create_design(session, name="d", design={}, magnet_dataset_id=dataset_id)
    session.commit()
    with pytest.raises(IntegrityError):
        session.execute(text("DELETE FROM magnet_datasets WHERE id = :i"), {"i": dataset_id})
    session.rollback()


def test_design_references_must_exist(session: Session) -> None:
    with pytest.raises(NotFoundError):
        repo.create_design(session, name="d", design={}, magnet_dataset_id=12345)
    with pytest.raises(NotFoundError):
        repo.create_design(session, name="d", design={}, requirement_set_id=12345)


def test_update_design_changes_updated_at_only(session: Session) -> None:
    design = repo.create_design(session, name="d", design={"n_arms": 3})
    created = design.created_at
    updated = repo.update_design(session, design_id=design.id, notes="new", design={"n_arms": 4})
    assert updated.design == {"n_arms": 4} and updated.notes == "new"
    assert updated.created_at == created
    assert updated.updated_at >= created


def test_builtin_requirement_set_is_read_only(session: Session) -> None:
    seed_builtins(session)
    (builtin,) = repo.list_requirement_sets(session)
    with pytest.raises(ConflictError):
        repo.update_requirement_set(session, requirement_set_id=builtin.id, notes="x")
    with pytest.raises(ConflictError):
        repo.delete_requirement_set(session, requirement_set_id=builtin.id)


def test_sweep_rows_are_paged_in_order_and_counted(session: Session) -> None:
    sweep = repo.create_sweep(session, spec={"grid": {}}, n_designs=25)
    rows = [{"index": i, "feasible": i % 3 == 0} for i in range(25)]
    repo.add_sweep_rows(session, sweep_id=sweep.id, rows=rows[:10])
    assert repo.add_sweep_rows(session, sweep_id=sweep.id, rows=rows[10:]) == 25
    assert sweep.n_feasible == 9
    page = repo.list_sweep_rows(session, sweep_id=sweep.id, offset=20, limit=10)
    assert [r.data["index"] for r in page] == [20, 21, 22, 23, 24]
    repo.delete_sweep(session, sweep_id=sweep.id)
    assert repo.list_sweep_rows(session, sweep_id=sweep.id) == []


def test_job_status_stamps_times_and_clamps_progress(session: Session) -> None:
    run = repo.create_simulation_run(session, inputs={"a": 1})
    assert run.status == "queued" and run.started_at is None
    repo.set_simulation_status(session, run_id=run.id, status="running", progress=1.7)
    assert run.progress == 1.0 and run.started_at is not None and run.finished_at is None
    repo.set_simulation_status(session, run_id=run.id, status="done", result={"x": [1, 2]})
    assert run.finished_at is not None and run.result == {"x": [1, 2]}


def test_unfinished_jobs_are_marked_interrupted(session: Session) -> None:
    running = repo.create_sweep(session, spec={}, n_designs=1)
    repo.set_sweep_status(session, sweep_id=running.id, status="running", progress=0.4)
    done = repo.create_sweep(session, spec={}, n_designs=1)
    repo.set_sweep_status(session, sweep_id=done.id, status="done")
    queued_run = repo.create_simulation_run(session, inputs={})
    session.commit()
    assert repo.mark_unfinished_jobs_interrupted(session) == 2
    session.expire_all()
    assert repo.get_sweep(session, sweep_id=running.id).status == "interrupted"
    assert repo.get_sweep(session, sweep_id=running.id).progress == pytest.approx(0.4)
    assert repo.get_sweep(session, sweep_id=done.id).status == "done"
    interrupted = repo.get_simulation_run(session, run_id=queued_run.id)
    assert interrupted.status == "interrupted"
    assert interrupted.error is not None and interrupted.error["code"] == "interrupted"
