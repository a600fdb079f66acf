# Two commands set everything up on a fresh machine with Python 3.11:
#   make run    optimises configs/default.toml (results in results/default)
#   make test   runs the linters (ruff, mypy) and the test suite (two worker processes, a test
#               file per worker at a time: pytest-xdist)
#   make bench  runs the performance benchmarks (table on stdout, benchmarks/results.json)
#   make docs   builds the documentation site into site/ (offline; warnings are errors)
#   make notebooks  opens notebooks/ in JupyterLab (right-click a .py: Open With > Notebook)
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CONFIG ?= configs/default.toml
OUT ?= results/default

.PHONY: run test test-all lint bench docs notebooks venv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/vswim run $(CONFIG) --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests notebooks benchmarks
	$(BIN)/mypy src
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --durations=15

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m ''

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/compile.py --json benchmarks/compile.json --plot benchmarks/compile.png
	$(BIN)/python benchmarks/linesearch.py --json benchmarks/linesearch.json

notebooks: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[notebooks]'
	$(BIN)/jupyter lab notebooks

docs: $(STAMP)
	$(BIN)/python -m mkdocs build --strict --site-dir site

lint: $(STAMP)
	$(BIN)/ruff check src tests notebooks benchmarks
	$(BIN)/mypy src
	$(BIN)/ruff format --check src tests

clean:
	rm -rf $(VENV) results site .pytest_cache
