# The README's commands. `make run` and `make test` set up .venv on a fresh machine themselves.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
#: sfcore alone (what `make run` needs), and with the tests', docs' and linters' tools (`make test`).
RUN_STAMP := $(VENV)/.installed-run
STAMP := $(VENV)/.installed
#: The versions CI tested; every install here takes them (`make lock` rewrites it, `make test-latest` checks newer).
LOCK := constraints.txt
#: The tests that a search's tie or the BLAS kernel could change, rerun on another kernel and one thread (issue 30).
KERNEL_TESTS := tests/test_posture.py tests/test_arms.py tests/test_paper.py tests/test_suite.py

.PHONY: help run test test-fast test-latest lock lint docs figures docs-figures bench clean
.DEFAULT_GOAL := help

## This list.
help:
	@awk '/^## /{doc=substr($$0, 4); next} /^[a-z-]+:/{if (doc) {sub(/:.*/, "", $$1); printf "  make %-13s %s\n", $$1, doc}; doc=""}' $(MAKEFILE_LIST)

$(RUN_STAMP): pyproject.toml $(LOCK)
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c $(LOCK) -e .
	touch $(RUN_STAMP)

$(STAMP): $(RUN_STAMP)
	$(PY) -m pip install --quiet -c $(LOCK) -e ".[dev]"
	touch $(STAMP)

## The main job: the paper's section V experiment from its config (results/paper_hitting/).
run: $(RUN_STAMP)
	$(VENV)/bin/sfcore run configs/paper_hitting.toml

## The tests and the notebooks, then the kernel-sensitive tests on another BLAS kernel and one thread (what CI runs).
test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest --nbmake tests notebooks
	MPLBACKEND=Agg OPENBLAS_CORETYPE=Sandybridge OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=1 \
		$(PY) -m pytest -q -p no:cacheprovider $(KERNEL_TESTS)

## The newest versions that pyproject.toml's ranges allow (dev and bench extras), in .venv-latest: what moved, then the unit tests.
test-latest:
	python3 -m venv .venv-latest
	.venv-latest/bin/pip install --quiet --upgrade pip
	.venv-latest/bin/pip install --quiet --upgrade --upgrade-strategy eager -e ".[dev,bench]"
	@.venv-latest/bin/pip freeze --exclude-editable | grep -v '^sfcore' > .venv-latest/freeze.txt
	@echo "versions that differ from $(LOCK) (< tested, > newest):"
	@diff <(grep -v '^#' $(LOCK) | sort) <(sort .venv-latest/freeze.txt) | grep '^[<>]' || echo "  none"
	MPLBACKEND=Agg .venv-latest/bin/python -m pytest -m "not slow" -q tests

## Rewrite constraints.txt from .venv, after a change of versions has passed `make test`.
lock: $(STAMP)
	{ sed -n '1,3p' $(LOCK); $(PY) -m pip freeze --exclude-editable | grep -v '^sfcore'; } > $(LOCK).new
	mv $(LOCK).new $(LOCK)

## The unit tests only, under a minute (the slow ones, the notebooks and the docs build left out).
test-fast: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -m "not slow" -q tests

## ruff and mypy.
lint: $(STAMP)
	$(VENV)/bin/ruff check sfcore tests benchmarks
	$(VENV)/bin/mypy sfcore

## The documentation site (site/; `mkdocs serve` to browse it while editing).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

## The paper's figures and the meshcat scene (results/figures).
figures: $(RUN_STAMP)
	$(VENV)/bin/sfcore figures --out results/figures

## Refresh the README's pictures in docs/figures.
docs-figures: $(RUN_STAMP)
	$(VENV)/bin/sfcore figures --out results/docs-figures --no-html
	mkdir -p docs/figures && cp results/docs-figures/*.png docs/figures/

## Monte Carlo (against the ABA ceiling and MuJoCo), planning and prediction benchmarks.
bench: $(STAMP)
	$(PY) -m pip install --quiet -c $(LOCK) -e ".[bench]"
	$(PY) benchmarks/bench_monte_carlo.py
	$(PY) benchmarks/bench_prediction.py
	$(PY) benchmarks/bench_best_motion.py --arms sr402dd ur5 panda

## Remove .venv and results.
clean:
	rm -rf $(VENV) .venv-latest results site .pytest_cache
