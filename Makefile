# magsea: the same commands on a laptop and in CI.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
HOST ?= 127.0.0.1
PORT ?= 8000
# The optional parts (CAD kernel, Dask) are installed by default; EXTRAS=dev skips them.
EXTRAS ?= dev,cad,dask

.PHONY: run test lint lint-js format bench clean

# The JavaScript formatter and linter (Prettier, ESLint) come from the npm registry,
# pinned in package-lock.json. They run when node and npm are present; MAGSEA_REQUIRE_JS=1
# (set by .ci/run) makes a missing node a failure.
NPM := $(shell command -v npm 2>/dev/null)
NODE_STAMP := node_modules/.installed

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

## run: set up and start the studio (SQLite + the built-in load-cell emulator)
run: $(STAMP)
	$(BIN)/magsea serve --host $(HOST) --port $(PORT)

## test: set up, lint, then run the whole test suite
test: $(STAMP) lint
	$(BIN)/python -m pytest -n 2 --dist loadgroup $(PYTEST_ARGS)

$(NODE_STAMP): package.json package-lock.json
	npm ci --no-audit --no-fund --loglevel=error
	touch $(NODE_STAMP)

## lint: ruff check, ruff format check, mypy on the numeric core, the import contracts,
##       ESLint + Prettier on the frontend
lint: $(STAMP) lint-js
	$(BIN)/ruff check backend tests benchmarks alembic
	$(BIN)/ruff format --check backend tests benchmarks alembic
	$(BIN)/mypy
	PYTHONPATH=backend $(BIN)/lint-imports

## lint-js: ESLint and Prettier (check) on frontend/js and frontend/css
ifneq ($(NPM),)
lint-js: $(NODE_STAMP)
	npm run --silent lint
else
lint-js:
	@if [ "$(MAGSEA_REQUIRE_JS)" = "1" ]; then \
		echo "node and npm are needed for the JavaScript lint (MAGSEA_REQUIRE_JS=1)"; exit 1; \
	else echo "node/npm not found: skipping the JavaScript lint"; fi
endif

format: $(STAMP)
	$(BIN)/ruff check --fix backend tests benchmarks alembic
	$(BIN)/ruff format backend tests benchmarks alembic
	@if [ -n "$(NPM)" ]; then $(MAKE) --no-print-directory $(NODE_STAMP) && npm run --silent format; fi

## bench: run every benchmark; each prints its figures and ratios
bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache node_modules
