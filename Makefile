# Set-up is part of every target: the first call creates .venv and installs the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl

.PHONY: sweep test test-slow bench clean

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --no-cache-dir --upgrade pip
	# torch first, the tested release's CPU build: the package asks only for a range (torch>=2.4,<3),
	# which on its own may resolve to a newer CUDA build of several GB
	$(BIN)/pip install --quiet --no-cache-dir torch==2.13.0
	$(BIN)/pip install --quiet --no-cache-dir -e '.[test]'
	touch $(STAMP)

sweep: $(STAMP)  ## the main job: one simulated sweep, outputs in runs/sweep/
	$(BIN)/lwr run --out runs/sweep --overwrite

test: $(STAMP)   ## the default test run (fast checks)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)  ## the long checks kept out of the default run
	$(BIN)/python -m pytest -q -s -m slow

bench: $(STAMP)  ## latency benchmarks (measure and print)
	$(BIN)/lwr bench
	$(BIN)/python bench/bench_dmp.py
	$(BIN)/python bench/bench_safety.py

clean:
	rm -rf $(VENV) runs *.egg-info
