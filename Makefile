# Every target bootstraps .venv when it is missing, so a fresh clone needs nothing else.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SPEC ?= search_spaces/fetchreach.yaml
SCALE ?= laptop
RESULTS ?= results
# Where `make tables|figures|report|ablation` write: not reports/, which holds the committed results.
OUT ?= $(RESULTS)/analysis
# Where `make ablation` writes: a local folder, or a URI every node reaches (s3://bucket/prefix).
STORAGE ?= $(RESULTS)
# Extra cher_sweep.run options, e.g. ARGS=--resume or ARGS=--overwrite.
ARGS ?=
# No RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER here: cher_sweep.run keeps a local or loopback Ray on
# 127.0.0.1 itself, and must not for a remote cluster (its driver advertises its real address).

.PHONY: install lint test test-all test-heavy mutation bench-sb3 smoke sweep ablation tables figures report bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first: this exact pin is the CPU wheel on disk; an unpinned torch pulls a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not ray and not cluster"

test-all: $(STAMP)
	$(PY) -m pytest -q

# What CI adds to `make test`: the learning (slow), sweep (ray) and two-node S3 (cluster) tests.
test-heavy: $(STAMP)
	$(PY) -m pytest -q -m "slow or ray or cluster"

smoke: $(STAMP)
	$(PY) -m cher_sweep.run search_spaces/smoke.yaml --scale smoke $(ARGS)

sweep: $(STAMP)
	$(PY) -m cher_sweep.run $(SPEC) --scale $(SCALE) $(ARGS)

# The paper's ablations (Fig. 4, 5 and the learning pace η), then their tables, where they learn:
#   ENVS=fetch (the default): on FetchReach, whose laptop budget learns (reports/budgets.md), in about
#     30–40 min on 2 cores;
#   ENVS=hand: on HandReach at laptop scale (the paper's shape for 10 epochs), tens of core-hours: its
#     price (--dry-run) is printed first;
#   ENVS=cluster: the four hand tasks at paper scale (SCALE=paper, required), for a Ray cluster: Block,
#     Egg and Pen learn at no budget a laptop runs, so no default starts them.
# ARGS=--dry-run prices every spec, with a total, and trains nothing. ABLATIONS=... names the specs instead.
ENVS ?= fetch
ABLATIONS_fetch := fetchreach_lambda0 fetchreach_fixed_lambda fetchreach_eta
ABLATIONS_hand := handreach_lambda0 handreach_fixed_lambda handreach_eta
ABLATIONS_cluster := lambda0 fixed_lambda eta
ABLATIONS ?= $(ABLATIONS_$(ENVS))
ABLATION_SCALE := $(if $(filter cluster,$(ENVS)),$(if $(filter paper,$(SCALE)),paper,),$(SCALE))
DRY := $(filter --dry-run,$(ARGS))
ablation: $(STAMP)
	@test -n "$(ABLATIONS)" || { echo "error: make ablation: ENVS=$(ENVS); allowed: fetch, hand, cluster (or ABLATIONS=specs)"; exit 2; }
	@test -n "$(ABLATION_SCALE)" || { echo "error: make ablation ENVS=cluster: SCALE=$(SCALE); allowed: SCALE=paper (the hand tasks learn at paper scale only)"; exit 2; }
	@if [ -n "$(DRY)" ] || [ "$(ENVS)" != fetch ]; then \
	  total=0; for s in $(ABLATIONS); do \
	    out=$$($(PY) -m cher_sweep.run search_spaces/$$s.yaml --scale $(ABLATION_SCALE) --storage $(STORAGE) --dry-run) || exit $$?; \
	    printf '%s\n' "$$out" | grep -E '^(sweep |total:)'; \
	    total=$$(printf '%s\n' "$$out" | sed -n 's/^total:.*≈ \([0-9.]*\) core-hours.*/\1/p' | awk -v t=$$total '{print t + $$1}'); \
	  done; echo "all $(words $(ABLATIONS)) ablations: ≈ $$total core-hours by their --dry-runs"; fi
	@[ -n "$(DRY)" ] || for s in $(ABLATIONS); do \
	  $(PY) -m cher_sweep.run search_spaces/$$s.yaml --scale $(ABLATION_SCALE) --storage $(STORAGE) $(ARGS) || exit $$?; \
	  $(PY) -m analysis $(STORAGE)/$$s --out $(OUT)/$$s --format md,csv,tex --quiet || exit $$?; \
	  echo "tables: $(OUT)/$$s"; \
	done

SWEEPS ?= $(filter-out $(OUT),$(wildcard $(RESULTS)/*))
tables: $(STAMP)
	$(PY) -m analysis $(SWEEPS) --out $(OUT) --tables-only

figures: $(STAMP)
	$(PY) -m analysis $(SWEEPS) --out $(OUT) --figures-only

report: $(STAMP)
	$(PY) -m analysis $(SWEEPS) --out $(OUT) --report

# Mutation testing (mutmut; config: [tool.mutmut] in pyproject.toml), not in CI. MUTANTS picks the
# functions that carry the math and the wiring (fnmatch patterns over mutmut's mutant names; `?` stands
# for mutmut's class separator); MUTANTS='' runs every mutant of the configured files (≈3 400, hours on
# 2 cores). Results are cached in mutants/ (a rerun only redoes what changed); `mutmut results` lists
# the survivors and `mutmut show NAME` prints one. MUTATION_JOBS sets the parallel mutant runs.
MUTATION_JOBS ?= 2
# The mutant-name patterns live in pyproject.toml's [tool.mutmut] `mutants`; MUTANTS=... overrides them.
MUTANTS ?= $(shell $(PYTHON) -c 'import shlex, tomllib; print(" ".join(map(shlex.quote, tomllib.load(open("pyproject.toml", "rb"))["tool"]["mutmut"]["mutants"])))')
mutation: $(STAMP)
	$(PY) -m pip install -q -e '.[dev,mutation]'
	nice -n 10 $(VENV)/bin/mutmut run --max-children $(MUTATION_JOBS) $(MUTANTS)
	$(VENV)/bin/mutmut results

# Stable-Baselines3 is only needed here: the optional `bench` extra.
bench-sb3: $(STAMP)
	$(PY) -m pip install -q -e '.[dev,bench]'
	$(PY) bench/vs_sb3.py

bench: $(STAMP)
	$(PY) bench/throughput.py
	$(PY) bench/selection.py

clean:
	rm -rf $(VENV) .pytest_cache
