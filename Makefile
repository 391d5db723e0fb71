# gmss_ros developer entry points.  `make test` and `make demo` work from a fresh clone:
# the first call creates .venv (Python 3.11) from the pinned requirement files.
# Another interpreter gets a venv of its own from the same files: `make test PYTHON=python3.12` (Ubuntu 24.04's
# Python, the one an apt-installed Jazzy runs) creates and uses .venv-python3.12; VENV= names another directory.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV ?= $(if $(filter python3.11,$(PYTHON)),.venv,.venv-$(notdir $(PYTHON)))
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
REQUIREMENTS := requirements.txt requirements-ros.txt requirements-stand.txt requirements-test.txt
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_LOG_DIR := $(CURDIR)/log/ros
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: venv test test-cpu demo bench campaign clean

$(STAMP): $(REQUIREMENTS) setup.py
	@$(PYTHON) -c '' || { echo "make: $(PYTHON) does not run: install it, or name one that does with PYTHON= (default python3.11; e.g. PYTHON=python3.12)"; exit 1; }
	@if [ -x $(PY) ] && [ "$$($(PY) -c 'import sys; print(sys.version_info[:2])')" != "$$($(PYTHON) -c 'import sys; print(sys.version_info[:2])')" ]; then \
	    echo "make: $(VENV) was made by another Python than $(PYTHON): remove it, or name another one with VENV="; exit 1; fi
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade "pip>=24" 
	$(PY) -m pip install --quiet -r requirements-test.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	@mkdir -p $(ROS_LOG_DIR)
	$(PY) -m pytest -q test

# the numerically sensitive tests again with another CPU's arithmetic (AVX2 and SSE4 variants)
test-cpu: $(STAMP)
	@mkdir -p $(ROS_LOG_DIR)
	@bash tools/cpu_variants.sh $(PY) test

demo: $(STAMP)
	@mkdir -p $(ROS_LOG_DIR)
	$(VENV)/bin/gmss demo

bench: $(STAMP)
	$(PY) bench/run_all.py

# the example load campaign: 20 scattered Galileo liftoff events x 2 payloads (nominal, stiffness +10 %),
# on a local Dask cluster (one worker process per core); build/campaign/results/report.html
CAMPAIGN_DIR := build/campaign
# (the events are generated once: a second `make campaign` reuses every finished case)
$(CAMPAIGN_DIR)/campaign.yaml: | $(STAMP)
	$(PY) -m tools.examples.campaign $(CAMPAIGN_DIR) --events 20 --seed 17 --stiffness 0.10

campaign: $(STAMP) $(CAMPAIGN_DIR)/campaign.yaml
	$(VENV)/bin/gmss campaign $(CAMPAIGN_DIR)/campaign.yaml -o $(CAMPAIGN_DIR)/results

clean:
	rm -rf build install log .pytest_cache
