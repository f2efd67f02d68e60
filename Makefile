# Two commands: `make demo` runs the main job, `make test` runs the whole suite.
# Each creates (or reuses) .venv and installs what it needs, pinned by constraints.txt:
#   make demo   the core + the viz extra (numpy, gymnasium, pettingzoo, matplotlib, imageio,
#               pygame): no torch; a fresh .venv of about 250 MB (`du -sm .venv` after `make demo`
#               on a fresh clone: 252), the demo itself prints its time (`done in ... s`)
#   make test   adds the rl, video, bench, ray, torchrl and dev extras (torch CPU, Stable-Baselines3,
#               tensorboard, imageio-ffmpeg, rliable, ray[rllib], torchrl, pytest, ...): about 2.2 GB
#               (`du -sm .venv`: 2246)
# pip prints what it collects and installs (no -q), so a first install shows its progress.
# `make test` runs pytest on 2 worker processes (pytest-xdist, `-n 2`: CI's machine has 2 cores);
# `pytest -m "not expensive"` alone runs the same tests in one process.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# the constraints also apply inside pip's isolated build of the editable install
export PIP_CONSTRAINT := $(CURDIR)/constraints.txt
PIP := $(PY) -m pip install --progress-bar on -c constraints.txt
CORE := $(VENV)/.installed-core-viz
FULL := $(VENV)/.installed-all

.PHONY: demo test lint bench reproduce docs clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip

$(CORE): pyproject.toml constraints.txt | $(PY)
	@echo "== installing swarm-formation-env with the viz extra (no torch) =="
	$(PIP) -e ".[viz]"
	touch $@

$(FULL): $(CORE)
	@echo "== installing the rl, video, bench, ray, torchrl and dev extras (torch CPU, SB3, ffmpeg, rliable, ray[rllib], torchrl, pytest, pytest-xdist) =="
	$(PIP) -e ".[rl,video,bench,ray,torchrl,dev]"
	touch $@

demo: $(CORE)
	$(VENV)/bin/swarm-env demo

test: $(FULL)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy swarm_env
	$(PY) -m mypy agents/runs agents/sb3 agents/torchrl agents/rllib agents/bench --follow-imports=silent
	$(PY) -m pytest -m "not expensive" -p no:cacheprovider -n 2 --dist loadgroup

lint: $(FULL)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

bench: $(FULL)
	$(PY) benchmarks/core.py
	$(PY) benchmarks/env.py

# writes results/reproduce (git-ignored); `make docs` regenerates the committed docs/ results
reproduce: $(CORE)
	$(VENV)/bin/swarm-env reproduce

# also rewrites the numbers of docs/speed.md, docs/rllib.md and docs/rllib/README.md from the
# benchmarks' committed JSON (docs/speed/, docs/rllib/; benchmarks/doc_tables.py, stdlib only)
docs: $(CORE)
	$(VENV)/bin/swarm-env reproduce --out docs/reproduce
	$(PY) benchmarks/doc_tables.py

clean:
	rm -rf $(VENV)
