# The README's commands. `make run` and `make test` set up .venv on a fresh machine themselves.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: help run test test-fast lint docs figures docs-figures bench clean
.DEFAULT_GOAL := help

## This list.
help:
	@awk '/^## /{doc=substr($$0, 4); next} /^[a-z-]+:/{if (doc) {sub(/:.*/, "", $$1); printf "  make %-13s %s\n", $$1, doc}; doc=""}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

## The main job: the paper's section V experiment from its config (results/paper_hitting/).
run: $(STAMP)
	$(VENV)/bin/sfcore run configs/paper_hitting.toml

## The tests and the notebooks (what CI runs).
test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest --nbmake tests notebooks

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
figures: $(STAMP)
	$(VENV)/bin/sfcore figures --out results/figures

## Refresh the README's pictures in docs/figures.
docs-figures: $(STAMP)
	$(VENV)/bin/sfcore figures --out results/docs-figures --no-html
	mkdir -p docs/figures && cp results/docs-figures/*.png docs/figures/

## Monte Carlo (against the ABA ceiling and MuJoCo), planning and prediction benchmarks.
bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[bench]"
	$(PY) benchmarks/bench_monte_carlo.py
	$(PY) benchmarks/bench_prediction.py

## Remove .venv and results.
clean:
	rm -rf $(VENV) results site .pytest_cache
