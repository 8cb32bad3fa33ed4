# Two commands set everything up on a fresh machine:
#   make demo   runs the main job: the simulated museum study (pnpy study)
#   make test   installs every extra, lints (ruff), type-checks (mypy) and runs the whole test suite
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint typecheck install bench clean

$(STAMP): pyproject.toml
	# Graphviz draws plans (pnpy render); installed with apt when missing and we are root.
	command -v dot >/dev/null || { [ "$$(id -u)" = 0 ] && (apt-get update -qq && apt-get install -y -qq graphviz >/dev/null) || echo "warning: Graphviz (dot) is missing: pnpy render will only write .dot files"; }
	# Chromium (headless) drives the viewer's page in its tests (tests/viewer); they skip without it.
	command -v chromium >/dev/null || { [ "$$(id -u)" = 0 ] && (apt-get update -qq && apt-get install -y -qq chromium >/dev/null) || echo "warning: Chromium is missing: the viewer's browser tests will skip"; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU build of torch first: a plain torch requirement would pull a CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[report,vision,ros,gym,bench,view,dev]'
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(PY) -m ruff check .

# What and how strictly: [tool.mypy] in pyproject.toml.
typecheck: $(STAMP)
	$(PY) -m mypy

test: lint typecheck
	$(PY) -m pytest -q -p no:cacheprovider $(PYTEST_ARGS)

demo: $(STAMP)
	$(VENV)/bin/pnpy study --out out/study

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b --quick || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache
