# magsea: the same commands on a laptop and in CI.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: run test lint format bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

## run: set up and start the studio (SQLite + the built-in load-cell emulator)
run: $(STAMP)
	$(BIN)/magsea serve --host $(HOST) --port $(PORT)

## test: set up, lint, then run the whole test suite
test: $(STAMP) lint
	$(BIN)/python -m pytest -n 2 --dist loadgroup $(PYTEST_ARGS)

## lint: ruff check, ruff format check, mypy on the numeric core
lint: $(STAMP)
	$(BIN)/ruff check backend tests benchmarks alembic
	$(BIN)/ruff format --check backend tests benchmarks alembic
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff check --fix backend tests benchmarks alembic
	$(BIN)/ruff format backend tests benchmarks alembic

## bench: run every benchmark; each prints its figures and ratios
bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache
