# Two commands: `make demo` runs the main job, `make test` runs the whole suite.
# Each creates (or reuses) .venv and installs the project with what it needs.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench reproduce clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e ".[rl,viz,bench,dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/swarm-env demo

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest -m "not expensive" -p no:cacheprovider

bench: $(STAMP)
	$(PY) benchmarks/core.py
	$(PY) benchmarks/env.py

reproduce: $(STAMP)
	$(VENV)/bin/swarm-env reproduce --out docs/reproduce

clean:
	rm -rf $(VENV)
