# pioneer_push_predictor — the entry points a newcomer needs.
#
#   make demo    setup, then the main job: the node chain on novel objects (pioneer-push demo)
#   make setup   create .venv with everything (idempotent; seconds when up to date)
#   make setup-ray   setup, plus the optional Ray backend (pip install '.[ray]', pinned)
#   make test    setup (with the Ray backend), lint, type check, then the whole test suite
#   make study   the paper's study (Table I, Fig. 4, flat + curved, calibration) -> RESULTS.md
#   make bench   benchmarks -> bench/results/ (summary.md: latency, features/s, rollouts/s)
#
# Each step leaves a stamp in .venv/.stamps and reruns only when its inputs change.

PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMPS := $(VENV)/.stamps
PYTEST_ARGS ?=
DEMO_ARGS ?=

INTERFACE_FILES := $(shell find interfaces -type f -not -name '*~')

.PHONY: setup setup-ray demo test lint typecheck bench model study clean help

help:
	@sed -n '3,9p' Makefile

setup: $(STAMPS)/package

$(STAMPS)/system: scripts/system-deps.sh
	@bash scripts/system-deps.sh
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/venv: | $(STAMPS)/system
	@command -v $(PYTHON) >/dev/null || { echo "setup: $(PYTHON) not found (need Python 3.11)" >&2; exit 1; }
	@echo "setup: creating $(VENV) with $$($(PYTHON) --version)"
	@$(PYTHON) -m venv $(VENV)
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/requirements: requirements.txt $(STAMPS)/venv
	@echo "setup: installing pinned packages (requirements.txt); a few minutes the first time"
	@$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	@touch $@

$(STAMPS)/interfaces: $(INTERFACE_FILES) scripts/build-interfaces.sh $(STAMPS)/requirements
	@echo "setup: building pioneer_push_predictor_interfaces into $(VENV)"
	@bash scripts/build-interfaces.sh $(VENV)
	@touch $@

$(STAMPS)/package: setup.py setup.cfg package.xml $(STAMPS)/interfaces
	@echo "setup: installing pioneer_push_predictor (editable)"
	@$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@
	@echo "setup: done. Activate with: source $(VENV)/bin/activate"

# The Ray backend (--backend ray): the package's [ray] extra, at the version pinned in
# requirements-ray.txt (an 81 MB wheel, ~290 MB installed; about a minute).
setup-ray: $(STAMPS)/ray

$(STAMPS)/ray: requirements-ray.txt $(STAMPS)/package
	@echo "setup: installing the Ray backend (pip install '.[ray]', requirements-ray.txt)"
	@$(PY) -m pip install --quiet --disable-pip-version-check --no-build-isolation \
		-c requirements-ray.txt -e '.[ray]'
	@touch $@

demo: setup
	@$(PY) -m pioneer_push_predictor.cli demo $(DEMO_ARGS)

lint: setup
	@$(VENV)/bin/ruff check .

# mypy over the package (settings in pyproject.toml: strict on geometry, density, features).
typecheck: setup
	@$(VENV)/bin/mypy

# The Ray backend is installed too, so that its tests (test/experiments/test_ray_backend.py) run.
test: setup-ray lint typecheck
	@$(PY) -m pytest $(PYTEST_ARGS)

bench: setup
	@for f in bench/*.py; do echo "bench: $$f"; PYTHONPATH=$(CURDIR) $(PY) $$f || exit 1; done

# The shipped model: training + validation sets (build/datasets), 500 pushes, seed 0,
# bandwidths tuned on the validation set (a few minutes on 2 cores).
model: setup
	PYTHONPATH=$(CURDIR) $(PY) -m pioneer_push_predictor.cli train --default --workers 2

# The study: datasets, 100/200/500-push cube models + a cylinder model, the full
# protocol (5 objects x 1,000 pushes), the real-robot rows in simulation, plots, pictures,
# results/study/summary.json and the generated part of RESULTS.md (~35 min on 2 cores).
STUDY_ARGS ?=
study: setup
	PYTHONPATH=$(CURDIR) $(PY) scripts/study.py --workers 2 $(STUDY_ARGS)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
