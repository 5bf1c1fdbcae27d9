# hpcfoul_ros: two commands on a fresh machine -- `make demo` and `make test`.
VENV    ?= .venv
PY      := $(VENV)/bin/python
PYTHON  ?= python3
STAMP   := $(VENV)/.hpcfoul-setup
# DDS stays on loopback; each make run gets its own domain unless one is given.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 41
export AMENT_PREFIX_PATH := $(CURDIR)/install$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH))
export MPLBACKEND := Agg

.PHONY: setup demo test lint bench stress clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-validation.txt setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	$(PY) -m pip install -q --no-deps -r requirements-validation.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $(VENV)/COLCON_IGNORE
	$(VENV)/bin/colcon --log-base log build --merge-install --base-paths . \
	  --build-base build --install-base install
	touch $(STAMP)

demo: setup
	$(PY) -m hpcfoul_ros.cli.demo

# `make test` prints its 15 slowest tests (docs/testing.md: the suite's time budget).
test: setup
	$(VENV)/bin/ruff check -q hpcfoul_ros test bench launch
	$(PY) -m pytest -q --durations=15

lint: setup
	$(VENV)/bin/ruff check hpcfoul_ros test bench launch

bench: setup
	$(PY) bench/bench_chain.py
	$(PY) bench/bench_replay.py
	$(PY) bench/bench_prognostics.py
	$(PY) bench/bench_fleet_replay.py
	$(PY) bench/bench_import.py
	$(PY) bench/bench_writer.py

# The long studies at full size: every test reading HPCFOUL_STRESS (docs/testing.md).
stress: setup
	HPCFOUL_STRESS=1 $(PY) -m pytest -q --durations=15 test/stress test/prognostics

clean:
	rm -rf build install log .pytest_cache .hypothesis
