"""Large sweeps keep their rows in a Parquet file (the database holds the job and a
summary): paging and CSV export read the file; deleting the sweep deletes it. The API's
sweeps run on the engine of the settings, which /api/meta names."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path

import pytest
from tests.conftest import require_optional, wait_until

from magsea.core.encoding import plain
from magsea.core.optimize import optimize, optimize_from_dict
from magsea.core.presets import DEFAULT_PRESET, get_preset
from magsea.core.sweep import SweepSpec, run_sweep

GRID = {
    "n_arms": [2, 3, 4, 6],
    "free_travel_rad": [0.05, 0.1, 0.2, 0.4],
    "magnet_height_m": [0.008, 0.012],
}


def _expected(grid=GRID, **kw):
    return run_sweep(SweepSpec(base=get_preset(DEFAULT_PRESET), grid=grid, **kw))


def test_rows_of_a_large_sweep_are_paged_from_its_parquet_file(
    make_client: Callable, wait_final: Callable, tmp_path: Path
) -> None:
    client = make_client(sweep_parquet_designs=10)
    sweep_id = client.post("/api/sweeps", json={"grid": GRID}).json()["id"]
    done = wait_final(client, f"/api/sweeps/{sweep_id}")
    assert done["status"] == "done", done
    file = tmp_path / "data" / "results" / f"sweep-{sweep_id}.parquet"
    assert file.exists() and not file.with_name(file.name + ".part").exists()
    expected = _expected()
    summary = done["summary"]
    assert summary["storage"] == "parquet" and summary["engine"]["engine"] == "local"
    assert summary["n_rows"] == done["n_rows"] == 32
    assert done["n_feasible"] == summary["n_feasible"] == sum(r["feasible"] for r in expected.rows)
    assert summary["n_passed"] == sum(r["all_passed"] for r in expected.rows)
    assert summary["warnings"] == expected.warnings
    # pages across the file's row groups equal the core's rows (JSON: NaN as null)
    pages = [
        client.get(f"/api/sweeps/{sweep_id}", params={"offset": o, "limit": 7}).json()["rows"]
        for o in range(0, 35, 7)
    ]
    assert [len(p) for p in pages] == [7, 7, 7, 7, 4]
    got = [r for p in pages for r in p]
    assert json.dumps(got) == json.dumps([plain(r) for r in expected.rows])
    assert client.get(f"/api/sweeps/{sweep_id}", params={"offset": 40}).json()["rows"] == []
    exported = client.get(f"/api/sweeps/{sweep_id}/export.csv")
    assert exported.status_code == 200 and exported.text == expected.to_csv()
    assert exported.headers["content-disposition"].endswith(f'sweep-{sweep_id}.csv"')
    assert len(list(csv.DictReader(io.StringIO(exported.text)))) == 32
    # the database holds no rows of it; deleting the sweep deletes the file
    small = client.post("/api/sweeps", json={"grid": {"n_arms": [2, 3]}}).json()["id"]
    small_done = wait_final(client, f"/api/sweeps/{small}")
    assert small_done["summary"]["storage"] == "database" and len(small_done["rows"]) == 2
    assert client.delete(f"/api/sweeps/{sweep_id}").status_code == 204
    assert not file.exists()


def test_a_missing_results_file_is_named(
    make_client: Callable, wait_final: Callable, check_error: Callable, tmp_path: Path
) -> None:
    client = make_client(sweep_parquet_designs=1)
    sweep_id = client.post("/api/sweeps", json={"grid": {"n_arms": [2, 3]}}).json()["id"]
    assert wait_final(client, f"/api/sweeps/{sweep_id}")["status"] == "done"
    (tmp_path / "data" / "results" / f"sweep-{sweep_id}.parquet").unlink()
    response = client.get(f"/api/sweeps/{sweep_id}")
    check_error(response, 404, field="results_file")
    check_error(client.get(f"/api/sweeps/{sweep_id}/export.csv"), 404, field="results_file")


def test_meta_names_the_local_engine(client) -> None:
    compute = client.get("/api/meta").json()["compute"]
    assert compute["engine"] == "local" and compute["cluster"] is None


@pytest.mark.parametrize(
    ("overrides", "field", "says"),
    [
        ({"dask_workers": 2}, "dask_workers", "needs MAGSEA_ENGINE=dask"),
        ({"engine": "dask", "dask_scheduler": "x"}, "dask_scheduler", "received 'x'"),
        ({"engine": "dask", "dask_scheduler": "tcp://h:8786", "dask_workers": 2}, "dask_workers",
         "received 2"),
    ],
)  # fmt: skip
def test_dask_settings_are_checked_at_start(overrides, field, says) -> None:
    from magsea.api.app import create_app
    from magsea.config import Settings
    from magsea.errors import MagseaError

    with pytest.raises(MagseaError) as exc:
        create_app(Settings(**overrides))
    assert exc.value.field == field
    # the message names the environment variable, and what is wrong with it
    assert f"MAGSEA_{field.upper()}" in exc.value.message and says in exc.value.message


@pytest.mark.parametrize(("name", "value"), [("dask_workers", 0), ("dask_workers", -1),
                                             ("engine", "foo")])  # fmt: skip
def test_out_of_range_engine_settings_name_the_setting(name, value) -> None:
    from pydantic import ValidationError

    from magsea.config import Settings

    with pytest.raises(ValidationError) as exc:
        Settings(**{"engine": "dask", name: value})
    [error] = exc.value.errors()
    assert error["loc"] == (name,) and error["input"] == value


@pytest.mark.parametrize("name", ["engine", "workers", "scheduler"])
def test_a_sweep_body_cannot_choose_the_engine(client, check_error, name) -> None:
    # the engine is the server's (MAGSEA_ENGINE), not a request's: the field is refused
    body = {"grid": {"n_arms": [2, 3]}, name: "dask" if name == "engine" else 0}
    error = check_error(client.post("/api/sweeps", json=body), 422, field=name)
    assert name in error["message"]


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_sweep_and_optimisation_jobs_run_on_an_embedded_dask_cluster(
    make_client: Callable, wait_final: Callable
) -> None:
    require_optional("dask distributed", "MAGSEA_REQUIRE_DASK", module="distributed")
    import psutil

    def workers() -> list[psutil.Process]:
        return [
            p for p in psutil.Process().children(recursive=True) if "spawn" in " ".join(p.cmdline())
        ]

    before = {p.pid for p in workers()}
    client = make_client(engine="dask", dask_workers=2, sweep_parquet_designs=20)
    meta = client.get("/api/meta").json()["compute"]
    assert meta == {"engine": "dask", "cluster": "embedded", "workers": 2, "scheduler": None}
    grid = {"n_arms": [2, 3], "free_travel_rad": [0.12, 0.16], "magnet_height_m": [0.008, 0.012]}
    physics = client.post("/api/sweeps", json={"grid": grid, "force_model": "physics"}).json()
    scaled = client.post("/api/sweeps", json={"grid": GRID}).json()
    done = wait_final(client, physics["url"], timeout_s=60)
    assert done["status"] == "done", done
    assert done["summary"]["engine"]["engine"] == "dask"
    assert done["summary"]["engine"]["workers"] == 2 and done["summary"]["storage"] == "database"
    assert json.dumps(done["rows"]) == json.dumps(
        [plain(r) for r in _expected(grid, force_model="physics").rows]
    )
    big = wait_final(client, scaled["url"], timeout_s=60)
    assert big["summary"]["storage"] == "parquet" and big["summary"]["engine"]["engine"] == "dask"
    exported = client.get(f"{scaled['url']}/export.csv").text
    assert exported == _expected().to_csv()
    # an optimisation job on the same cluster: the local engine's front for the seed
    body = {"objectives": ["min:element_mass_kg", "max:torque_range_nm"], "budget": 60,
            "population": 20, "seed": 3, "check_3d": 0}  # fmt: skip
    optimisation = client.post("/api/optimisations", json=body).json()
    result = wait_final(client, optimisation["url"], timeout_s=90)
    assert result["status"] == "done", result
    expected = optimize(optimize_from_dict(get_preset(DEFAULT_PRESET), body)).to_dict()
    for key in ("front", "closest", "history"):
        assert result["result"][key] == json.loads(json.dumps(expected[key])), key
    assert len({p.pid for p in workers()} - before) == 2
    client.__exit__(None, None, None)  # the app's shutdown closes the cluster
    wait_until(lambda: not ({p.pid for p in workers()} - before), timeout_s=15)
