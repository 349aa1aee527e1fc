# Two entry points on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
WARM   := $(VENV)/.kernels-compiled

.PHONY: demo test test-fast lint docs install bench clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e '.[test,dask]'
	touch $(STAMP)

# Compile the numba kernels once, at install, into their on-disk cache (src/airdrop/core/__pycache__),
# so the first command runs at full speed; again whenever a core source changes
$(WARM): $(STAMP) $(wildcard src/airdrop/core/*.py)
	$(BIN)/python -m airdrop.warmup
	touch $(WARM)

install: $(STAMP) $(WARM)

demo: install
	$(BIN)/airdrop simulate --out results/demo --overwrite --plots
	@echo "Results are in results/demo (trajectory.parquet, summary.json, *.png)"

# two pytest-xdist workers (the CI machine's two cores); the tests that share an expensive module fixture
# run on one worker (tests/conftest.py); --durations lists the slowest tests. Tiers and times: docs/development.md
PYTEST_WORKERS ?= 2
test: install
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup --durations=25

# The documentation site into site/; --strict makes every warning (a broken link, a missing docstring
# reference) an error. The references are generated from the code at build time (docs/gen_reference.py).
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install -q -e '.[test,dask,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict

# the edit loop: every test but the slow ones (CLI subprocess runs, long flights); CI runs `make test`
test-fast: install
	$(BIN)/python -m pytest -q -m "not slow" -n $(PYTEST_WORKERS) --dist loadgroup --durations=10

# ruff (pyflakes, pycodestyle, bugbear, imports) and the import-linter layer contracts in pyproject.toml
lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/lint-imports

bench: install
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_startup.py
	$(BIN)/python benchmarks/bench_montecarlo.py
	$(BIN)/python benchmarks/bench_identify.py
	$(BIN)/python benchmarks/bench_diagnose.py
	$(BIN)/python benchmarks/bench_plan.py
	$(BIN)/python benchmarks/bench_export.py
	$(BIN)/python benchmarks/bench_terrain.py
	$(BIN)/python benchmarks/validation_table.py

# numba caches are keyed per source file; airdrop.core drops them when any core source changes
clean-cache:
	find src -name '*.nbi' -delete; find src -name '*.nbc' -delete; rm -f $(WARM)

clean:
	rm -rf $(VENV) results site .pytest_cache
