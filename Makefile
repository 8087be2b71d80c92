# Two entry points: `make report` (the main job) and `make test` (the whole suite).
# Each creates .venv on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/fivelink: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(BIN)/fivelink

.PHONY: report test lint bench
report: $(BIN)/fivelink
	$(BIN)/fivelink report

test: $(BIN)/fivelink
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(BIN)/fivelink
	$(BIN)/python benchmarks/bench_solve.py
