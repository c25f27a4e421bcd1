# Every target bootstraps .venv when it is missing, so a fresh clone needs nothing else.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SPEC ?= search_spaces/fetchreach.yaml
SCALE ?= laptop
RESULTS ?= results
export RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER := 0

.PHONY: install test test-all smoke sweep ablation tables figures report bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first: this exact pin is the CPU wheel on disk; an unpinned torch pulls a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not ray"

test-all: $(STAMP)
	$(PY) -m pytest -q

smoke: $(STAMP)
	$(PY) -m cher_sweep.train --env FetchReach-v4 --method her --scale smoke --epochs 2 --seed 0

clean:
	rm -rf $(VENV) .pytest_cache
