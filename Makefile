# Two entry points: `make report` (the main job) and `make test` (the whole suite).
# Each creates .venv on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/fivelink: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(MAKE) bytecode
	touch $(BIN)/fivelink

# The package's bytecode, as a wheel install writes it (an editable install under
# PYTHONDONTWRITEBYTECODE=1 would otherwise compile every module of every cold command).
bytecode:
	$(BIN)/python -m compileall -q fivelink

.PHONY: bytecode docs report test lint bench bench-opensim bench-mujoco bench-study golden notebook
report: $(BIN)/fivelink bytecode
	$(BIN)/fivelink report

test: $(BIN)/fivelink
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q -n 2 --dist loadfile tests notebooks --nbmake
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# The documentation site (docs/, API pages from the docstrings) into build/site.
docs: $(BIN)/fivelink
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

bench: $(BIN)/fivelink
	$(BIN)/python benchmarks/bench_solve.py
	$(BIN)/python benchmarks/bench_cmc.py
	$(BIN)/python benchmarks/bench_carpus.py

# A 1e6-sample key-pinch study with 4 scenarios, local vs a 2-worker Dask LocalCluster.
bench-study: $(BIN)/fivelink
	$(BIN)/python benchmarks/bench_study.py

# OpenSim 4.6 in its own venv (its wheel cannot share a process with casadi's).
OSIM := .venv-opensim
$(OSIM)/bin/python:
	$(PY) -m venv $(OSIM)
	$(OSIM)/bin/pip install --quiet opensim numpy

bench-opensim: $(BIN)/fivelink $(OSIM)/bin/python
	OSIM_PYTHON=$(OSIM)/bin/python $(BIN)/python benchmarks/bench_opensim.py

# MuJoCo (the test extra's wheel) in fivelink's process; --write also updates the README.
bench-mujoco: $(BIN)/fivelink
	$(BIN)/python benchmarks/bench_mujoco.py

# Regenerate tests/reference/golden.json: only after a change whose effect on the numbers is
# understood and written in the commit message.
golden: $(BIN)/fivelink
	$(BIN)/python -m tests.golden --write

# Regenerate the README's screenshots (needs Chromium: apt-get install chromium): the four
# task postures, the CMC simulation and the carpus experiment 4 (tools/screenshots.py).
.PHONY: screenshots
screenshots: $(BIN)/fivelink
	$(BIN)/python tools/screenshots.py

# JupyterLab with the explorer's widgets (the `notebook` extra), on the notebooks.
notebook: $(BIN)/fivelink
	$(BIN)/pip install --quiet -e '.[notebook]'
	$(BIN)/jupyter lab notebooks
